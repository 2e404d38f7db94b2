# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Feed-forward for the model-based law: the pressure and leg velocity a desired motion needs.

For a desired pose trajectory ``q_d(t)`` with its derivatives, the leg forces that produce it come
from the inverse dynamics (eq. 13/14, :func:`stewart_platform.dynamics.inverse_dynamics`), and the
leg velocities from the Jacobian (eq. 3), ``l_dot_d = J(q_d) nu_d``. The actuator's force along the
leg is (eq. 21, :func:`stewart_platform.hydraulics.leg_force`)::

    F = A P_c - a P_s - F_friction(l_dot)        (F_friction = B l_dot + optional Coulomb)

so the blind-end pressure that delivers the needed force ``f`` while the leg moves at
``l_dot_d`` is::

    P_c,ff = (f + a P_s + F_friction(l_dot_d)) / A

An extending leg (``l_dot_d > 0``) must also push its seal friction, so it needs *more* pressure;
a retracting leg less. At rest this is the static pressure of
:func:`stewart_platform.hydraulics.static_pressures` (3.591 MPa at home for the default preset and
``legs='none'``). The end stops are not included (the desired motion stays inside the stroke).

The result is laid out as the ``feedforward`` argument of
:class:`stewart_control.laws.ModelBasedLaw` and of the closed-loop harness: (N, 6, 2) with
``[..., 0] = P_c,ff`` [Pa] and ``[..., 1] = l_dot_d`` [m/s].
"""

import numpy as np

from stewart_platform import hydraulics
from stewart_platform.dynamics import euler_rates_to_twist, inverse_dynamics
from stewart_platform.errors import InputError
from stewart_platform.kinematics import as_poses, jacobian, leg_lengths


def leg_velocities(platform, poses, twists):
    """Eq. 3: ``l_dot = J(q) nu``, (N, 6) [m/s].

    :param poses: (N, 6) [m, rad]; :param twists: (N, 6) ``(v, omega)`` in {b} [m/s, rad/s].
    """
    jac = jacobian(platform.geometry, poses)
    return np.einsum('nij,nj->ni', jac.reshape(-1, 6, 6), np.reshape(twists, (-1, 6)))


def pose_rates_of_twist(pose, twist):
    """Pose-coordinate rates (6,) [m/s, rad/s] of a twist (v, omega) (6,) in {b} at ``pose``.

    The inverse of :func:`stewart_platform.dynamics.euler_rates_to_twist`'s map:
    ``omega = phi_dot x'' + theta_dot y' + psi_dot z`` (``R = Rz(psi) Ry(theta) Rx(phi)``),
    solved for the roll, pitch and yaw rates (singular at pitch +/-90 deg).

    :raises InputError: on a bad shape or a singular attitude.
    """
    q = np.asarray(pose, dtype=np.float64).reshape(6)
    nu = np.asarray(twist, dtype=np.float64).reshape(6)
    theta, psi = q[4], q[5]
    cth, sth, cps, sps = np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    e = np.column_stack([[cps * cth, sps * cth, -sth], [-sps, cps, 0.0], [0.0, 0.0, 1.0]])
    if abs(cth) < 1e-9:
        raise InputError(f'pitch {theta!r} rad: the Euler rates are singular')
    out = np.empty(6)
    out[:3] = nu[:3]
    out[3:] = np.linalg.solve(e, nu[3:])
    return out


def friction(platform, leg_rates):
    """Friction force the leg must overcome at ``leg_rates`` (N, 6) [N] (eq. 21's friction term).

    Calls the model's own :func:`stewart_platform.hydraulics.friction_force` (viscous ``B l_dot``
    plus the preset's optional Coulomb/Stribeck part).
    """
    rates = np.asarray(leg_rates, dtype=np.float64)
    hp = hydraulics.pack_hydraulics(platform)
    out = np.fromiter((hydraulics.friction_force(v, hp) for v in rates.ravel().tolist()),
                      dtype=np.float64, count=rates.size)
    return out.reshape(rates.shape)


def pressure_feedforward(platform, poses, rates, accels, legs='none', payload_mass=0.0):
    """Feed-forward ``(P_c,ff, l_dot_d)`` per sample and leg for :class:`ModelBasedLaw`.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param poses: desired poses (N, 6) or (6,) [m, rad].
    :param rates: their time derivatives, same shape [m/s, rad/s] (pose-coordinate rates, as
        :mod:`stewart_control.trajectories` returns them).
    :param accels: second derivatives, same shape [m/s^2, rad/s^2].
    :param legs: inverse-dynamics leg model, ``'none'`` (eq. 14), ``'paper'`` (eq. 13) or
        ``'exact'``.
    :param payload_mass: extra mass at the platform CoM [kg].
    :returns: (N, 6, 2) (or (6, 2) for one pose): ``[..., 0]`` the blind-end pressure
        ``P_c,ff = (f + a P_s + B l_dot_d) / A`` [Pa], ``[..., 1]`` the desired leg velocity
        ``l_dot_d`` [m/s].
    :raises InputError: on bad shapes, non-finite values or an unknown leg model.
    """
    q, single = as_poses(poses)
    qd, _ = as_poses(rates, 'rates')
    qdd, _ = as_poses(accels, 'accels')
    if qd.shape != q.shape or qdd.shape != q.shape:
        raise InputError(f'poses, rates and accels must have the same shape, got '
                         f'{np.shape(poses)}, {np.shape(rates)}, {np.shape(accels)}')
    twist, twist_dot = euler_rates_to_twist(q, qd, qdd)
    force = inverse_dynamics(platform, q, twist, twist_dot, legs=legs,
                             payload_mass=payload_mass)
    ldot = leg_velocities(platform, q, twist)
    act = platform.actuator
    p_ff = (force + act.annulus_area * act.supply_pressure + friction(platform, ldot)) \
        / act.bore_area
    out = np.stack([p_ff, ldot], axis=-1)
    return out[0] if single else out


def leg_references(platform, poses, rates, accels, legs='none', payload_mass=0.0):
    """Leg-length setpoints and the feed-forward of a desired pose trajectory.

    :returns: ``(l_d (N, 6) [m], feedforward (N, 6, 2))`` (see :func:`pressure_feedforward`).
    """
    ff = pressure_feedforward(platform, poses, rates, accels, legs=legs,
                              payload_mass=payload_mass)
    return leg_lengths(platform.geometry, poses), ff
