# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Linearisation of the coupled plant and its modes (the 6-DOF "oil-spring" modes).

:func:`linearize` differentiates :meth:`stewart_sim.plant.Plant.rhs` by central finite differences
about an operating point (default: the static equilibrium at home) and returns a
:class:`scipy.signal.StateSpace` in a minimal 30-dimensional tangent state
(:data:`TANGENT_STATE_NAMES`)::

    dx[0:3]    delta d       platform origin offset in {b} [m]
    dx[3:6]    delta theta   small rotation vector in {b} [rad]: R = exp([delta theta]x) R_0
    dx[6:9]    delta v       velocity of the {p} origin in {b} [m/s]
    dx[9:12]   delta omega   angular velocity in {b} [rad/s]
    dx[12:18]  delta p_c     blind-end pressures, legs A..F [Pa]
    dx[18:24]  delta x_v     spool positions [m]
    dx[24:30]  delta xdot_v  spool velocities [m/s]
    dx[30]     delta p_v     manifold pressure, only with the shared supply [Pa]

i.e. the plant state (:mod:`stewart_sim.plant`) with the quaternion ``x[3:7]`` replaced by the
rotation vector (:func:`retract` maps a tangent vector back to a full state). The rotation rate is
``delta theta_dot = J_l(delta theta)^-1 omega`` (the inverse left Jacobian of SO(3)), exact, so the
differences are consistent at any operating point, moving or not. Inputs: the six normalised spool
commands ``u - u_0``; outputs: the six leg lengths ``l - l_0`` [m]; ``D = 0``.

Steps: ``eps`` times a scale per state group (1 m, 1 rad, 1 m/s, 1 rad/s, ``P_s``, ``X_max``,
``omega_e X_max``; inputs 1), i.e. 1 um, 1 urad, 6.9 Pa, 0.5 nm of spool at the default
``eps = 1e-6``: small against the valve's underlap, so the difference stays inside one smooth
branch of the orifice law.

:func:`modes` turns the state matrix into modes: frequency, damping, the state group that owns
the mode (participation factors: ``'oil-spring'``, ``'valve'`` or the slow real ``'leg-drift'``
modes of the leaking valves), and the pose coordinate that dominates the mode's motion
(kinetic-energy shares with :func:`pose_weights`).

:func:`oil_spring_modes` is the hand method of ``docs/preset.md`` section 4.2: the undamped modes
of ``K = k_h J^T J`` (``k_h = beta A^2 / V_0``, :func:`stewart_platform.hydraulics.oil_stiffness`)
against a mass matrix, with proportional damping ``C = B J^T J``; :func:`heave_modal_mass` is the
single-leg mass that the heave mode sees.
"""

import math
from typing import NamedTuple

import numpy as np

from stewart_platform import dynamics, hydraulics
from stewart_platform.conventions import AXES, LEG_NAMES
from stewart_platform.errors import InputError
from stewart_platform.kinematics import leg_lengths, mean_leg_cosine
from stewart_platform.rotations import quaternion_exp, quaternion_multiply
from stewart_sim import plant as plant_mod

TANGENT_SIZE = 30
TANGENT_STATE_NAMES = (
    ('dx', 'dy', 'dz', 'theta_x', 'theta_y', 'theta_z', 'vx', 'vy', 'vz', 'wx', 'wy', 'wz')
    + tuple(f'p_{leg}' for leg in LEG_NAMES) + tuple(f'xv_{leg}' for leg in LEG_NAMES)
    + tuple(f'xvdot_{leg}' for leg in LEG_NAMES))
#: Tangent index ranges of the state groups.
GROUPS = {'pose': slice(0, 6), 'twist': slice(6, 12), 'pressure': slice(12, 18),
          'spool': slice(18, 30)}


# -- SO(3) helpers -----------------------------------------------------------------------------
def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _inv_left_jacobian(phi):
    """``J_l(phi)^-1`` of SO(3): ``d phi / dt = J_l^-1 omega`` for ``R = exp([phi]x) R_0``."""
    angle = float(np.linalg.norm(phi))
    k = _skew(phi)
    if angle < 1e-6:
        return np.eye(3) - 0.5 * k + k @ k / 12.0
    coef = 1.0 / angle ** 2 - (1.0 + math.cos(angle)) / (2.0 * angle * math.sin(angle))
    return np.eye(3) - 0.5 * k + coef * (k @ k)


# -- state maps --------------------------------------------------------------------------------
def retract(x0, dx):
    """Full plant state (n,) of the tangent vector ``dx`` (n - 1,) about ``x0`` (n,); n = 31, or
    32 with the shared supply (its state follows the spool velocities in both).
    """
    x0 = np.asarray(x0, dtype=np.float64)
    dx = np.asarray(dx, dtype=np.float64)
    x = np.empty(x0.size)
    x[0:3] = x0[0:3] + dx[0:3]
    q = quaternion_multiply(quaternion_exp(dx[3:6]), x0[3:7])
    x[3:7] = q / np.linalg.norm(q)
    x[7:31] = x0[7:31] + dx[6:30]
    x[31:] = x0[31:] + dx[30:]
    return x


def tangent_rate(x, xdot, dtheta):
    """Tangent-space rate (30,) of the state rate ``xdot`` (31,) at ``x`` (31,).

    :param dtheta: the rotation vector of ``x`` about the operating point (3,) [rad].
    """
    q, qdot = x[3:7], xdot[3:7]
    conj = np.array([-q[0], -q[1], -q[2], q[3]])
    omega = 2.0 * quaternion_multiply(qdot, conj)[:3]           # q_dot = 1/2 (omega, 0) (x) q
    out = np.empty(x.size - 1)
    out[0:3] = xdot[0:3]
    out[3:6] = _inv_left_jacobian(dtheta) @ omega
    out[6:30] = xdot[7:31]
    out[30:] = xdot[31:]
    return out


def tangent_scales(plant):
    """Characteristic scale of each tangent state (30,), the finite-difference step per ``eps``."""
    act = plant.platform.actuator
    scale = np.empty(plant.state_size - 1)
    scale[0:12] = 1.0
    scale[GROUPS['pressure']] = act.supply_pressure
    scale[18:24] = act.spool_max
    scale[24:30] = act.omega_e * act.spool_max
    scale[30:] = act.supply_pressure
    return scale


def linearize(plant, x0=None, u0=None, eps=1e-6, w_ext=None):
    """Linear model of the plant about ``(x0, u0)`` by central differences of ``plant.rhs``.

    :param plant: :class:`stewart_sim.plant.Plant`.
    :param x0: operating state (31,); default the equilibrium at home (with ``u0``).
    :param u0: operating spool commands (6,) (normalised); default with ``x0``.
    :param eps: relative step; each state's step is ``eps`` times :func:`tangent_scales`.
    :param w_ext: external wrench held during the differentiation (6,), default none.
    :returns: :class:`scipy.signal.StateSpace` with ``A`` (30, 30), ``B`` (30, 6), ``C`` (6, 30),
        ``D`` (6, 6) in the tangent coordinates of the module docstring (31 with the supply).
    :raises InputError: on a non-finite or mis-shaped operating point or step.
    """
    from scipy import signal
    if x0 is None or u0 is None:
        xe, ue = plant.equilibrium()
        x0 = xe if x0 is None else x0
        u0 = ue if u0 is None else u0
    x0 = np.asarray(x0, dtype=np.float64)
    u0 = np.asarray(u0, dtype=np.float64)
    nx = getattr(plant, 'state_size', plant_mod.STATE_SIZE)
    if x0.shape != (nx,) or not np.all(np.isfinite(x0)):
        raise InputError(f'x0 must be {nx} finite values, got shape {x0.shape}')
    if u0.shape != (6,) or not np.all(np.isfinite(u0)):
        raise InputError(f'u0 must be 6 finite values, got {u0!r}')
    if not (math.isfinite(eps) and 0.0 < eps < 1e-2):
        raise InputError(f'eps = {eps!r} must be in (0, 1e-2)')
    scale = tangent_scales(plant)

    def f(dx, u):
        x = retract(x0, dx)
        return tangent_rate(x, plant.rhs(0.0, x, u, w_ext), dx[3:6])

    nt = nx - 1
    a = np.empty((nt, nt))
    c = np.empty((6, nt))
    for j in range(nt):
        dx = np.zeros(nt)
        h = eps * scale[j]
        dx[j] = h
        a[:, j] = (f(dx, u0) - f(-dx, u0)) / (2.0 * h)
        c[:, j] = (plant.leg_outputs(retract(x0, dx))[0]
                   - plant.leg_outputs(retract(x0, -dx))[0]) / (2.0 * h)
    b = np.empty((nt, 6))
    zero = np.zeros(nt)
    for j in range(6):
        du = np.zeros(6)
        du[j] = eps
        b[:, j] = (f(zero, u0 + du) - f(zero, u0 - du)) / (2.0 * eps)
    return signal.StateSpace(a, b, c, np.zeros((6, 6)))


# -- modes -------------------------------------------------------------------------------------
class Mode(NamedTuple):
    """One mode of a linear model (one per conjugate pair, or one real eigenvalue).

    :param frequency_hz: natural frequency ``|lambda| / 2 pi`` [Hz].
    :param damping: damping ratio ``-Re(lambda) / |lambda|`` [-] (1 for a stable real mode).
    :param motion: pose coordinate with the largest kinetic-energy share (``'x'`` .. ``'yaw'``);
        repeated modes are labelled as a group (:func:`label_motions`).
    :param kind: ``'oil-spring'``, ``'valve'`` or ``'leg-drift'`` (see :func:`modes`).
    :param eigenvalue: ``lambda`` [1/s] (the one with ``Im >= 0``).
    :param motion_shares: dict axis -> share of the pose part (sums to 1) [-].
    :param participation: dict group -> participation factor share (sums to 1) [-].
    """

    frequency_hz: float
    damping: float
    motion: str
    kind: str
    eigenvalue: complex
    motion_shares: dict
    participation: dict


def pose_weights(plant, x0=None):
    """``sqrt(diag(M))`` of the plant's mass matrix at ``x0`` (default home), (6,).

    Weighting the pose part of a mode shape ``(delta d, delta theta)`` by these makes its squared
    entries kinetic-energy shares [sqrt(kg), sqrt(kg) m].
    """
    if x0 is None:
        x0, _ = plant.equilibrium()
    pose = plant_mod.pose_of_state(x0)
    mass, _, _ = dynamics.mass_matrix_and_bias(plant.platform, pose, np.zeros(6),
                                               legs=plant.legs, params=plant.params.rb)
    return np.sqrt(np.diag(mass))


def motion_shares(pose_vector, weights=None):
    """Share of each pose axis in a (complex) pose vector (6,), weighted; dict axis -> share."""
    v = np.abs(np.asarray(pose_vector))
    w = np.ones(6) if weights is None else np.asarray(weights, dtype=np.float64)
    e = (v * w) ** 2
    total = e.sum()
    e = e / total if total > 0 else e
    return {axis: float(e[i]) for i, axis in enumerate(AXES)}


def modes(ss, pose_weights=None, include_real=True, cluster_rtol=1e-6):
    """Modes of a linear model from :func:`linearize`, sorted by frequency.

    Classification by participation factors ``|w_k,i v_k,i|`` (left and right eigenvectors, scale
    invariant), summed per state group: ``'valve'`` when the spool states own most of the mode;
    otherwise ``'oil-spring'`` for an oscillatory mode (platform inertia against the oil
    columns) and ``'leg-drift'`` for a real one (the legs creeping through the valve leakage
    ``K_c`` against the weight's small geometric stiffness).

    :param ss: :class:`scipy.signal.StateSpace` (30 states, tangent layout of this module; 31
        with the shared supply, whose mode is ``'supply'``).
    :param pose_weights: weights of the pose part (6,), e.g. :func:`pose_weights`; default 1 m =
        1 rad.
    :param include_real: include the real (non-oscillatory) modes.
    :param cluster_rtol: relative tolerance of repeated frequencies (see :func:`label_motions`).
    :returns: list of :class:`Mode`.
    """
    from scipy import linalg
    a = np.asarray(ss.A, dtype=np.float64)
    if a.shape not in ((TANGENT_SIZE, TANGENT_SIZE), (TANGENT_SIZE + 1, TANGENT_SIZE + 1)):
        raise InputError(f'expected a {TANGENT_SIZE}-state model (or {TANGENT_SIZE + 1} with the '
                         f'supply), got A of shape {a.shape}')
    lam, left, right = linalg.eig(a, left=True, right=True)
    out, vectors = [], []
    for k in range(lam.size):
        s = lam[k]
        if s.imag < 0.0 or (s.imag == 0.0 and not include_real):
            continue
        v, w = right[:, k], left[:, k]
        part = np.abs(np.conj(w) * v)
        part = part / part.sum()
        groups = {'mechanical': float(part[0:12].sum()), 'pressure': float(part[12:18].sum()),
                  'spool': float(part[18:30].sum())}
        if a.shape[0] > TANGENT_SIZE:
            groups['supply'] = float(part[30:].sum())
        if groups['spool'] > 0.5:
            kind = 'valve'
        elif groups.get('supply', 0.0) > 0.5:
            kind = 'supply'
        elif s.imag > 0.0:
            kind = 'oil-spring'
        else:
            kind = 'leg-drift'
        shares = motion_shares(v[0:6], pose_weights)
        mag = abs(s)
        out.append(Mode(float(mag / (2.0 * math.pi)), float(-s.real / mag) if mag > 0 else 0.0,
                        max(shares, key=shares.get), kind, complex(s), shares, groups))
        vectors.append(v[0:6])
    order = sorted(range(len(out)), key=lambda k: (out[k].frequency_hz, out[k].kind))
    out = [out[k] for k in order]
    labels = label_motions([m.frequency_hz for m in out], [vectors[k] for k in order],
                           pose_weights, rtol=cluster_rtol)
    return _cluster_order([m._replace(motion=label) for m, (label, _) in zip(out, labels)],
                          cluster_rtol)


def _cluster_order(mode_list, rtol):
    """Within each group of repeated frequencies, order the modes x, y, z, roll, pitch, yaw."""
    out, k = [], 0
    while k < len(mode_list):
        end = k + 1
        f0 = mode_list[k].frequency_hz
        while end < len(mode_list) and abs(mode_list[end].frequency_hz - f0) <= rtol * abs(f0):
            end += 1
        out += sorted(mode_list[k:end], key=lambda m: (m.kind, AXES.index(m.motion)))
        k = end
    return out


def label_motions(frequencies, pose_vectors, weights=None, rtol=1e-6):
    """Dominant pose axis of each mode, with repeated modes labelled as a group.

    A mode shape's dominant axis is the largest weighted entry of its pose part. Modes of equal
    frequency (within ``rtol``) share an eigenspace whose basis is arbitrary (the x/y and the
    roll/pitch pairs of a symmetric platform): the ``k`` modes of such a cluster get the ``k``
    axes with the largest share of the whole subspace, each mode the free axis it weighs most.

    :param frequencies: (K,) [Hz]; :param pose_vectors: K pose parts (6,) (complex allowed).
    :param weights: pose weights (6,) (see :func:`pose_weights`), default ones.
    :param rtol: relative frequency tolerance of a cluster.
    :returns: list of ``(axis, shares dict)``; for a cluster the shares are the subspace's
        (normalised to 1).
    """
    w = np.ones(6) if weights is None else np.asarray(weights, dtype=np.float64)
    freqs = np.asarray(frequencies, dtype=np.float64)
    vecs = [np.asarray(v) * w for v in pose_vectors]
    out = [None] * len(vecs)
    k = 0
    while k < len(vecs):
        end = k + 1
        while end < len(vecs) and abs(freqs[end] - freqs[k]) <= rtol * max(abs(freqs[k]), 1e-12):
            end += 1
        members = list(range(k, end))
        if len(members) == 1:
            shares = motion_shares(vecs[k])
            out[k] = (max(shares, key=shares.get), shares)
        else:
            mat = np.stack([vecs[j] for j in members], axis=1)
            u, sv, _ = np.linalg.svd(mat, full_matrices=False)
            rank = max(1, int(np.sum(sv > 1e-9 * max(sv[0], 1e-300))))
            axis_share = np.sum(np.abs(u[:, :rank]) ** 2, axis=1)
            total = axis_share.sum()
            sub = {a: float(axis_share[i] / total) if total > 0 else 0.0
                   for i, a in enumerate(AXES)}
            free = list(np.argsort(-axis_share)[:len(members)])
            own = {j: motion_shares(vecs[j]) for j in members}
            pairs = sorted(((own[j][AXES[i]], j, i) for j in members for i in free),
                           reverse=True)
            done = set()
            for _, j, i in pairs:
                if j in done or i not in free:
                    continue
                out[j] = (AXES[i], sub)
                done.add(j)
                free.remove(i)
            for j in members:            # more members than axes (e.g. 6 valves): own label
                if out[j] is None:
                    out[j] = (max(own[j], key=own[j].get), sub)
        k = end
    return out


def pose_jacobian(plant, x0=None):
    """Jacobian ``J`` (6, 6) of the leg lengths in the pose twist at ``x0`` (default home).

    ``l_dot = J nu``; for a small pose change ``(delta d, delta theta)``, ``delta l = J delta``.
    """
    if x0 is None:
        x0, _ = plant.equilibrium()
    pose = plant_mod.pose_of_state(x0)
    _, _, jac = dynamics.mass_matrix_and_bias(plant.platform, pose, np.zeros(6),
                                              legs=plant.legs, params=plant.params.rb)
    return jac


# -- the hand method of docs/preset.md and the heave mass ---------------------------------------
def oil_spring_modes(platform, mass='parameters', pose=None, payload_mass=0.0):
    """Undamped 6-DOF oil-spring modes of ``K = k_h J^T J`` against a mass matrix.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param mass: ``'parameters'``: the platform's own mass matrix plus ``m_rod J^T J`` (the rods
        move with the legs' length), as ``docs/preset.md`` section 4.2 does; ``'exact'``,
        ``'paper'``, ``'none'``: the plant's mass matrix with that leg model
        (:func:`stewart_platform.dynamics.mode_mass_matrix`).
    :param pose: pose (6,) (default home); ``k_h`` (:func:`stewart_platform.hydraulics.
        oil_stiffness`) uses the mean leg length at the pose.
    :param payload_mass: extra mass at the platform CoM [kg].
    :returns: list of :class:`Mode` (kind ``'oil-spring'``); the damping is the proportional
        ``C = B J^T J``, ``xi = B omega / (2 k_h)``.
    """
    from scipy import linalg
    geo = platform.geometry
    pose = geo.home_pose if pose is None else np.asarray(pose, dtype=np.float64)
    m_mat, jac = dynamics.mode_mass_matrix(platform, pose, mass_model=mass,
                                           payload_mass=payload_mass)
    k_h = hydraulics.oil_stiffness(platform, float(np.mean(leg_lengths(geo, pose))))
    w2, vec = linalg.eigh(k_h * jac.T @ jac, m_mat)
    weights = np.sqrt(np.diag(m_mat))
    b = platform.actuator.viscous_friction
    omegas = np.sqrt(np.maximum(w2, 0.0))
    labels = label_motions(omegas / (2.0 * math.pi), [vec[:, k] for k in range(6)], weights)
    out = []
    for k in range(6):
        omega = float(omegas[k])
        shares = motion_shares(vec[:, k], weights)
        xi = b * omega / (2.0 * k_h)
        lam = complex(-xi * omega, omega * math.sqrt(max(1.0 - xi * xi, 0.0)))
        out.append(Mode(omega / (2.0 * math.pi), xi, labels[k][0], 'oil-spring', lam, shares,
                        {'mechanical': 1.0, 'pressure': 0.0, 'spool': 0.0}))
    return _cluster_order(out, 1e-6)


def heave_modal_mass(platform, legs='exact', pose=None, payload_mass=0.0):
    """Single-leg equivalent mass of the heave mode [kg], and the docs/preset.md value.

    The leg-space mass matrix is ``M_l = J^-T M J^-1``; in heave every leg moves by the same
    amount, so each leg carries ``m_eq = 1^T M_l 1 / 6`` (with ``legs='exact'`` this includes the
    legs' rotation about their joints as the platform heaves). ``docs/preset.md`` uses
    ``m_p / (6 cos^2 alpha) + m_rod`` (platform plus sliding rod, no leg rotation:
    :func:`stewart_platform.dynamics.heave_mass`).

    :returns: dict with ``modal`` (the above) [kg], ``parameters`` (the formula) [kg],
        ``cos_alpha`` (:func:`stewart_platform.kinematics.mean_leg_cosine`) and ``legs``.
    """
    geo = platform.geometry
    pose = geo.home_pose if pose is None else np.asarray(pose, dtype=np.float64)
    params = dynamics.pack_params(platform, payload_mass)
    m_mat, _, jac = dynamics.mass_matrix_and_bias(platform, pose, np.zeros(6), legs=legs,
                                                  params=params)
    jinv = np.linalg.inv(jac)
    m_leg = jinv.T @ m_mat @ jinv
    ones = np.ones(6)
    return {'modal': float(ones @ m_leg @ ones / 6.0),
            'parameters': float(dynamics.heave_mass(platform, payload_mass, pose)),
            'cos_alpha': mean_leg_cosine(geo, pose), 'legs': legs}
