# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Rigid-body dynamics of the platform and legs (paper eq. 7-14), batched over trajectories.

The equations of motion in the platform twist ``nu = (v, omega)`` (both in {b}, v of the {p}
origin) are written once, in :func:`stewart_platform.kernels.rigid_body_terms`::

    M(q) nu_dot + h(q, nu) = J(q)^T f + w_ext

with ``f`` the six leg forces along the legs [N] (positive extends the leg, tension is negative).
Inverse dynamics solves it for ``f`` (eq. 13, 14); the plant's forward dynamics solves it for
``nu_dot``. Three leg models:

* ``'none'``: eq. 14, the platform alone.
* ``'paper'``: eq. 13 as the paper writes it: leg gravity through ``h_il`` and ``h_iu`` and leg
  rotation as ``t_i^T (I_l(l) + I_u) alpha_i`` with both inertias about the base joint. It neglects
  the rod's inertia along the leg (``m_l l_ddot``), its centripetal term
  ``-m_l (l - l_l) |omega_i|^2`` and the Coriolis torque ``2 m_l (l - l_l) l_dot omega_i`` of the
  rod sliding in the rotating cylinder, and (like every model here) each leg's spin about its axis.
* ``'exact'``: cylinder and rod as two slender rigid bodies with every inertial term (the plant's
  default).
"""

import numpy as np

from stewart_platform import kernels
from stewart_platform.errors import InputError
from stewart_platform.kinematics import as_poses, mean_leg_cosine

LEG_MODELS = {'none': kernels.LEGS_NONE, 'paper': kernels.LEGS_PAPER,
              'exact': kernels.LEGS_EXACT}


def pack_params(platform, payload_mass=0.0):
    """Pack the rigid-body parameters of a preset for the kernels, shape (N_PARAMS,).

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param payload_mass: extra point mass at the platform CoM [kg] (e.g. a rider).
    """
    body, legs = platform.body, platform.legs
    out = np.empty(kernels.N_PARAMS)
    out[kernels.P_MASS] = body.mass + payload_mass
    out[kernels.P_INERTIA:kernels.P_INERTIA + 9] = np.asarray(body.p_inertia).ravel()
    out[kernels.P_COM:kernels.P_COM + 3] = body.p_com
    out[kernels.P_MU] = legs.m_u
    out[kernels.P_LU] = legs.l_u
    out[kernels.P_IU] = legs.i_u
    out[kernels.P_ML] = legs.m_l
    out[kernels.P_LL] = legs.l_l
    out[kernels.P_IL] = legs.i_l
    out[kernels.P_G] = platform.gravity
    return out


def _leg_model(legs):
    try:
        return LEG_MODELS[legs]
    except KeyError:
        raise InputError(f'legs must be one of {sorted(LEG_MODELS)}, got {legs!r}') from None


def euler_rates_to_twist(poses, pose_rates, pose_accels):
    """Convert pose derivatives to the twist and its derivative.

    With ``R = Rz(psi) Ry(theta) Rx(phi)``:
    ``omega = psi_dot z + theta_dot y' + phi_dot x''`` where ``y' = Rz e_y``, ``x'' = Rz Ry e_x``.

    :param poses: (6,) or (N, 6) [m, rad].
    :param pose_rates: first time derivatives, same shape [m/s, rad/s].
    :param pose_accels: second time derivatives, same shape [m/s^2, rad/s^2].
    :returns: ``(twist, twist_dot)``, each the input's shape: (v, omega) and (v_dot, omega_dot).
    """
    q, single = as_poses(poses)
    qd, _ = as_poses(pose_rates, 'pose_rates')
    qdd, _ = as_poses(pose_accels, 'pose_accels')
    if qd.shape != q.shape or qdd.shape != q.shape:
        raise InputError('poses, pose_rates and pose_accels must have the same shape')
    theta, psi = q[:, 4], q[:, 5]
    cth, sth, cps, sps = np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    z = np.broadcast_to([0.0, 0.0, 1.0], (q.shape[0], 3))
    y1 = np.stack([-sps, cps, np.zeros_like(psi)], axis=1)
    x2 = np.stack([cps * cth, sps * cth, -sth], axis=1)
    phid, thd, psid = qd[:, 3:4], qd[:, 4:5], qd[:, 5:6]
    omega = psid * z + thd * y1 + phid * x2
    y1_dot = np.cross(psid * z, y1)
    x2_dot = np.cross(psid * z + thd * y1, x2)
    omega_dot = (qdd[:, 5:6] * z + qdd[:, 4:5] * y1 + thd * y1_dot + qdd[:, 3:4] * x2
                 + phid * x2_dot)
    twist = np.concatenate([qd[:, :3], omega], axis=1)
    twist_dot = np.concatenate([qdd[:, :3], omega_dot], axis=1)
    if single:
        return twist[0], twist_dot[0]
    return twist, twist_dot


def _as_twists(arr, n, name):
    out, _ = as_poses(arr, name)
    if out.shape[0] != n:
        raise InputError(f'{name} must have as many rows as poses ({n}), got {out.shape[0]}')
    return out


def inverse_dynamics(platform, poses, twists, twist_dots, *, legs='paper', payload_mass=0.0,
                     params=None):
    """Leg forces that produce a motion: eq. 14 (``legs='none'``) or eq. 13.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param poses: (6,) or (N, 6) [m, rad].
    :param twists: (v, omega) in {b}, same shape [m/s, rad/s].
    :param twist_dots: (v_dot, omega_dot), same shape [m/s^2, rad/s^2].
    :param legs: ``'none'``, ``'paper'`` or ``'exact'`` (see the module docstring).
    :param payload_mass: extra mass at the platform CoM [kg].
    :param params: pre-packed parameters (:func:`pack_params`), overrides the two above.
    :returns: leg forces (6,) or (N, 6) [N]; positive extends a leg, tension is negative; NaN
        where the Jacobian is exactly singular.
    """
    q, single = as_poses(poses)
    nu = _as_twists(twists, q.shape[0], 'twists')
    nud = _as_twists(twist_dots, q.shape[0], 'twist_dots')
    model = _leg_model(legs)
    if params is None:
        params = pack_params(platform, payload_mass)
    out = np.empty((q.shape[0], 6))
    geo = platform.geometry
    kernels.inverse_dynamics_batch(geo.b_b_i, geo.p_p_i, params, model, q, nu, nud, out)
    return out[0] if single else out


def static_leg_forces(platform, pose=None, *, legs='paper', payload_mass=0.0):
    """Leg forces holding the platform still at ``pose`` (default home), (6,) [N]."""
    pose = platform.geometry.home_pose if pose is None else pose
    zero = np.zeros(6)
    return inverse_dynamics(platform, pose, zero, zero, legs=legs, payload_mass=payload_mass)


def heave_mass(platform, payload_mass=0.0, pose=None):
    """Heave-equivalent mass per leg ``(m_p + m_payload) / (6 cos^2 alpha) + m_rod`` [kg].

    ``docs/preset.md`` section 4.2: the platform (and payload) shared by six legs inclined at
    ``alpha`` to the vertical, plus the rod sliding with each leg; no leg rotation (the plant's
    heave modal mass with ``legs='exact'`` is :func:`stewart_sim.linearize.heave_modal_mass`).

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param payload_mass: extra mass at the platform CoM [kg] (e.g. an 80 kg rider).
    :param pose: pose (6,) [m, rad] of ``cos alpha`` (:func:`.kinematics.mean_leg_cosine`),
        default home.
    """
    cos_a = mean_leg_cosine(platform.geometry, pose)
    return (platform.body.mass + payload_mass) / (6.0 * cos_a ** 2) + platform.legs.m_l


def mass_matrix_and_bias(platform, pose, twist, *, legs='exact', params=None):
    """``M`` (6, 6) and ``h`` (6,) of ``M nu_dot + h = J^T f``, and ``J`` (6, 6), at one state."""
    q, single = as_poses(pose)
    nu, single_nu = as_poses(twist, 'twist')
    if not (single and single_nu):
        raise InputError('mass_matrix_and_bias takes one pose (6,) and one twist (6,)')
    if params is None:
        params = pack_params(platform)
    rot = np.empty((3, 3))
    kernels.rpy_to_matrix(q[0, 3], q[0, 4], q[0, 5], rot)
    mass, bias, jac = np.empty((6, 6)), np.empty(6), np.empty((6, 6))
    geo = platform.geometry
    kernels.rigid_body_terms(geo.b_b_i, geo.p_p_i, params, _leg_model(legs), q[0, :3].copy(),
                             rot, nu[0], mass, bias, jac, np.empty(6), np.empty(6))
    return mass, bias, jac


#: Mass models of the oil-spring hand method (:func:`mode_mass_matrix`).
MASS_MODELS = ('parameters', 'exact', 'paper', 'none')


def mode_mass_matrix(platform, pose=None, *, mass_model='parameters', payload_mass=0.0):
    """Mass matrix ``M`` (6, 6) and Jacobian ``J`` (6, 6) at rest at ``pose`` for the oil-spring
    modes of ``K = k_h J^T J`` (``docs/preset.md`` section 4.2).

    :param pose: (6,) [m, rad], default home.
    :param mass_model: ``'parameters'``: the platform alone plus ``m_rod J^T J`` (the rods move
        with the legs' length, nothing rotates with the legs), as ``docs/preset.md`` does;
        ``'exact'``, ``'paper'``, ``'none'``: :func:`mass_matrix_and_bias` with that leg model.
    :param payload_mass: extra mass at the platform CoM [kg].
    :returns: ``(M [kg, kg m, kg m^2], J [-, m])`` in the twist ``(v, omega)``.
    :raises InputError: for an unknown mass model.
    """
    if mass_model not in MASS_MODELS:
        raise InputError("mass model must be 'parameters', 'exact', 'paper' or 'none', "
                         f'got {mass_model!r}')
    pose = platform.geometry.home_pose if pose is None else pose
    legs = 'none' if mass_model == 'parameters' else mass_model
    m_mat, _, jac = mass_matrix_and_bias(platform, pose, np.zeros(6), legs=legs,
                                         params=pack_params(platform, payload_mass))
    if mass_model == 'parameters':
        m_mat = m_mat + platform.legs.m_l * jac.T @ jac
    return m_mat, jac


def energy(platform, poses, twists, *, legs='exact', payload_mass=0.0):
    """Kinetic and potential energy of platform and legs, each (N,) or scalar [J].

    Written from body positions and velocities directly (not from ``M``), so it is an independent
    check of the equations of motion through the power balance ``sum(f l_dot) = dE/dt``. With
    ``legs='none'`` the legs are massless.
    """
    from stewart_platform.kinematics import (
        inverse_kinematics,
        leg_velocity_jacobians,
        rotation_matrix,
    )
    _leg_model(legs)
    q, single = as_poses(poses)
    nu = _as_twists(twists, q.shape[0], 'twists')
    body, lb, g = platform.body, platform.legs, platform.gravity
    m = body.mass + payload_mass
    rot = rotation_matrix(q[:, 3:])
    r_c = rot @ body.p_com
    omega = nu[:, 3:]
    v_c = nu[:, :3] + np.cross(omega, r_c)
    i_b = rot @ body.p_inertia @ np.swapaxes(rot, 1, 2)
    kinetic = 0.5 * m * np.sum(v_c ** 2, axis=1) + 0.5 * np.einsum('ni,nij,nj->n', omega, i_b,
                                                                 omega)
    potential = m * g * (q[:, 2] + r_c[:, 2])
    if legs != 'none':
        ik = inverse_kinematics(platform.geometry, q)
        n_hat = ik.directions
        jacs = leg_velocity_jacobians(platform.geometry, lb, q)
        w_leg = np.einsum('nikj,nj->nik', jacs.t, nu)
        v_u = np.einsum('nikj,nj->nik', jacs.h_u, nu)
        v_l = np.einsum('nikj,nj->nik', jacs.h_l, nu)
        kinetic = kinetic + np.sum(0.5 * lb.m_u * np.sum(v_u ** 2, axis=2)
                                   + 0.5 * lb.m_l * np.sum(v_l ** 2, axis=2)
                                   + 0.5 * (lb.i_u + lb.i_l) * np.sum(w_leg ** 2, axis=2), axis=1)
        b_z = platform.geometry.b_b_i[:, 2]
        z_u = b_z + lb.l_u * n_hat[..., 2]
        z_l = b_z + ik.vectors[..., 2] - lb.l_l * n_hat[..., 2]
        potential = potential + g * np.sum(lb.m_u * z_u + lb.m_l * z_l, axis=1)
    if single:
        return float(kinetic[0]), float(potential[0])
    return kinetic, potential
