# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Kinematics of the Stewart platform (paper eq. 1-6), batched over poses.

A pose is ``(x, y, z, roll, pitch, yaw)`` of {p} in {b} [m, rad], ``R = Rz(yaw) Ry(pitch)
Rx(roll)`` (REP 103 fixed axes, as ``scipy.spatial.transform.Rotation.from_euler('xyz', rpy)``). A
twist is ``(v, omega)`` in {b}: velocity of the {p} origin and angular velocity. Functions accept
one pose ``(6,)`` or a batch ``(N, 6)`` and return matching leading shapes.

The arithmetic is in :mod:`stewart_platform.kernels` (compiled); this module checks inputs.
"""

from dataclasses import dataclass

import numpy as np

from stewart_platform import kernels
from stewart_platform.conventions import LEG_NAMES
from stewart_platform.errors import InputError, WorkspaceError
from stewart_platform.rotations import matrix_to_rpy, rotation_matrix  # noqa: F401 (re-exported)

#: Default Newton tolerance on the leg-length residual [m].
FK_TOL = 1e-11
#: Default Newton iteration cap per attempt.
FK_MAX_ITER = 30
#: 1-norm condition number above which the Jacobian counts as singular.
FK_COND_MAX = 1e8


def as_poses(poses, name='pose'):
    """Return ``(poses (N, 6) float64 C-contiguous, single)``; reject bad shapes and non-finite
    values.

    :raises InputError: naming the argument and the problem.
    """
    try:
        arr = np.asarray(poses, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f'{name} must be numeric, got {poses!r}') from None
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 6:
        raise InputError(f'{name} must have shape (6,) or (N, 6), got {np.shape(poses)}')
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f'{name} holds a non-finite value {arr[tuple(bad)]!r} at index '
                         f'{tuple(int(i) for i in bad) if not single else int(bad[1])}')
    return np.ascontiguousarray(arr), single


@dataclass(frozen=True)
class IKResult:
    """Inverse kinematics of one or N poses.

    :param lengths: leg lengths, (6,) or (N, 6) [m].
    :param vectors: leg vectors ``a_i`` in {b}, base joint to platform joint, (6, 3) or (N, 6, 3).
    """

    lengths: np.ndarray
    vectors: np.ndarray

    @property
    def directions(self):
        """Unit leg vectors ``n_i = a_i / l_i``, same shape as ``vectors``."""
        return self.vectors / self.lengths[..., None]


def inverse_kinematics(geometry, poses):
    """Eq. 1: leg vectors and lengths.

    :param geometry: :class:`stewart_platform.preset.Geometry`.
    :param poses: (6,) or (N, 6) [m, rad].
    :returns: :class:`IKResult`.
    """
    arr, single = as_poses(poses)
    lengths = np.empty((arr.shape[0], 6))
    vectors = np.empty((arr.shape[0], 6, 3))
    kernels.ik_batch(geometry.b_b_i, geometry.p_p_i, arr, lengths, vectors)
    if single:
        return IKResult(lengths[0], vectors[0])
    return IKResult(lengths, vectors)


def leg_lengths(geometry, poses):
    """Leg lengths only (the fast path of eq. 1): (6,) -> (6,), (N, 6) -> (N, 6) [m]."""
    arr, single = as_poses(poses)
    lengths = np.empty((arr.shape[0], 6))
    kernels.lengths_batch(geometry.b_b_i, geometry.p_p_i, arr, lengths)
    return lengths[0] if single else lengths


def mean_leg_cosine(geometry, pose=None):
    """Mean ``cos alpha_i = |n_i . z_b|`` of the legs' angles to the vertical at ``pose`` [-].

    :param geometry: :class:`stewart_platform.preset.Geometry`.
    :param pose: one pose (6,) [m, rad], default home.
    :returns: the mean over the six legs of ``|z|`` of the unit leg vectors ``n_i`` (eq. 1).
    """
    pose = geometry.home_pose if pose is None else pose
    return float(np.mean(np.abs(inverse_kinematics(geometry, pose).directions[:, 2])))


def check_workspace(geometry, lengths, margin=0.0):
    """Raise :class:`WorkspaceError` if a leg is outside ``[l_min + margin, l_max - margin]``.

    :param lengths: (6,) or (N, 6) [m].
    :param margin: safety margin inside each end of the stroke [m].
    :raises WorkspaceError: naming the first offending leg, its length and the limits.
    """
    arr = np.asarray(lengths, dtype=np.float64)
    lo, hi = geometry.l_min + margin, geometry.l_max - margin
    bad = ~((arr >= lo) & (arr <= hi))
    if np.any(bad):
        idx = np.argwhere(bad)[0]
        leg = int(idx[-1])
        value = float(arr[tuple(idx)])
        where = f' at sample {int(idx[0])}' if arr.ndim == 2 else ''
        raise WorkspaceError(
            f'leg {LEG_NAMES[leg]} length {value:.6g} m is outside the stroke '
            f'[{lo:g}, {hi:g}] m{where}', leg=leg, length=value, limits=(lo, hi),
            index=int(idx[0]) if arr.ndim == 2 else None)


def in_workspace(geometry, poses, margin=0.0):
    """Boolean mask: every leg inside the stroke, () or (N,)."""
    lengths = leg_lengths(geometry, poses)
    ok = (lengths >= geometry.l_min + margin) & (lengths <= geometry.l_max - margin)
    return np.all(ok, axis=-1)


def jacobian(geometry, poses):
    """Eq. 3: ``l_dot = J (v, omega)``; (6,) -> (6, 6), (N, 6) -> (N, 6, 6)."""
    arr, single = as_poses(poses)
    jac = np.empty((arr.shape[0], 6, 6))
    kernels.jacobian_batch(geometry.b_b_i, geometry.p_p_i, arr, jac)
    return jac[0] if single else jac


@dataclass(frozen=True)
class LegVelocityJacobians:
    """Eq. 4-6 for one or N poses: each maps the platform twist to a per-leg 3-vector.

    :param t: leg angular velocity ``omega_i = t_i nu`` (eq. 4), (6, 3, 6) or (N, 6, 3, 6).
    :param h_u: upper cylinder CoM velocity ``v_iu = h_iu nu`` (eq. 6), same shape.
    :param h_l: lower rod CoM velocity ``v_il = h_il nu`` (eq. 5), same shape.
    """

    t: np.ndarray
    h_u: np.ndarray
    h_l: np.ndarray


def leg_velocity_jacobians(geometry, legs, poses):
    """Eq. 4-6: leg angular velocity and cylinder / rod CoM velocity Jacobians.

    :param legs: :class:`stewart_platform.preset.LegBodies` (for ``l_u`` and ``l_l``).
    :param poses: (6,) or (N, 6).
    """
    arr, single = as_poses(poses)
    n = arr.shape[0]
    t = np.empty((n, 6, 3, 6))
    n_mat = np.empty((n, 6, 3, 6))
    g_mat = np.empty((n, 6, 3, 6))
    scratch = _LegScratch()
    nu = np.zeros(6)
    rot = np.empty((3, 3))
    for k in range(n):
        kernels.rpy_to_matrix(arr[k, 3], arr[k, 4], arr[k, 5], rot)
        scratch.run(geometry, legs, arr[k, :3].copy(), rot, nu, g_mat[k], n_mat[k], t[k])
    h_u = legs.l_u * n_mat
    h_l = g_mat - legs.l_l * n_mat
    if single:
        return LegVelocityJacobians(t[0], h_u[0], h_l[0])
    return LegVelocityJacobians(t, h_u, h_l)


class _LegScratch:
    """Work arrays for :func:`kernels.leg_kinematics`."""

    def __init__(self):
        self.r = np.empty((6, 3))
        self.a = np.empty((6, 3))
        self.ln = np.empty(6)
        self.n_hat = np.empty((6, 3))
        self.ldot = np.empty(6)
        self.jac = np.empty((6, 6))
        self.om = np.empty((6, 3))
        self.ab_a = np.empty((6, 3))
        self.ab_n = np.empty((6, 3))

    def run(self, geometry, legs, d, rot, nu, g_mat, n_mat, t_mat):
        kernels.leg_kinematics(geometry.b_b_i, geometry.p_p_i, d, rot, nu, legs.l_u, legs.l_l,
                               self.r, self.a, self.ln, self.n_hat, self.ldot, self.jac, g_mat,
                               n_mat, t_mat, self.om, self.ab_a, self.ab_n)


@dataclass(frozen=True)
class FKResult:
    """Forward kinematics of one or N samples.

    :param pose: (6,) or (N, 6) [m, rad].
    :param converged: ``bool`` or (N,); ``False`` means ``pose`` is only the best attempt.
    :param iterations: Newton iterations used (summed over restarts), int or (N,).
    :param residual: ``max |l(pose) - lengths|`` [m], float or (N,).
    :param condition: 1-norm condition number of J at the returned pose, float or (N,).
    :param status: 0 converged, 1 not converged, 2 near-singular Jacobian, 3 only the wrong
        (mirrored or turned-over) assembly found; int or (N,).
    """

    pose: np.ndarray
    converged: object
    iterations: object
    residual: object
    condition: object
    status: object

    STATUS_TEXT = {0: 'converged', 1: 'not converged', 2: 'near-singular Jacobian',
                   3: 'only the mirrored / turned-over assembly found'}


def _as_lengths(lengths):
    try:
        arr = np.asarray(lengths, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f'leg lengths must be numeric, got {lengths!r}') from None
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 6:
        raise InputError(f'leg lengths must have shape (6,) or (N, 6), got {np.shape(lengths)}')
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        bad = np.argwhere(~(np.isfinite(arr) & (arr > 0.0)))[0]
        raise InputError(f'leg length {LEG_NAMES[int(bad[1])]} = {arr[tuple(bad)]!r} is not a '
                         'finite positive number')
    return np.ascontiguousarray(arr), single


def forward_kinematics(geometry, lengths, guess=None, *, tol=FK_TOL, max_iter=FK_MAX_ITER,
                       cond_max=FK_COND_MAX, restarts=True):
    """Newton-Raphson forward kinematics: the pose whose leg lengths are ``lengths``.

    For a batch (N, 6) the samples are solved in order, each warm-started from the previous
    solution (a trajectory); ``guess`` seeds the first (default: the home pose).

    :param lengths: measured leg lengths, (6,) or (N, 6) [m].
    :param guess: starting pose (6,) [m, rad].
    :param tol: tolerance on ``max |l(q) - lengths|`` [m].
    :param max_iter: iteration cap per attempt.
    :param cond_max: 1-norm condition number of J treated as singular (the solve stops there
        instead of dividing by nearly zero).
    :param restarts: when the seed fails, restart from home and a fixed set of candidates.
    :returns: :class:`FKResult`. Only the hanging assembly (platform below the base, not turned
        over) is ever reported as converged.
    """
    if not (tol > 0.0 and max_iter >= 0 and cond_max > 1.0):
        raise InputError(f'tol={tol!r} must be > 0, max_iter={max_iter!r} >= 0, '
                         f'cond_max={cond_max!r} > 1')
    home = geometry.home_pose
    if isinstance(lengths, np.ndarray) and lengths.shape == (6,) and lengths.dtype == np.float64:
        # fast path for one sample (a node's per-message call): checks done in the kernel
        seed = home if guess is None else guess
        if isinstance(seed, np.ndarray) and seed.shape == (6,) and seed.dtype == np.float64:
            pose = np.empty(6)
            st, it, res, cond = kernels.fk_checked(
                geometry.b_b_i, geometry.p_p_i, lengths, seed, home, float(tol), int(max_iter),
                float(cond_max), bool(restarts), pose)
            if st >= 0:
                return FKResult(pose, st == 0, it, res, cond, st)
    target, single = _as_lengths(lengths)
    home = np.ascontiguousarray(home, dtype=np.float64)
    seed = home.copy() if guess is None else as_poses(guess, 'guess')[0][0].copy()
    n = target.shape[0]
    poses = np.empty((n, 6))
    status = np.empty(n, dtype=np.int64)
    iters = np.empty(n, dtype=np.int64)
    res = np.empty(n)
    cond = np.empty(n)
    kernels.fk_trajectory(geometry.b_b_i, geometry.p_p_i, target, seed, home, float(tol),
                          int(max_iter), float(cond_max), bool(restarts), poses, status, iters,
                          res, cond)
    if single:
        return FKResult(poses[0], bool(status[0] == 0), int(iters[0]), float(res[0]),
                        float(cond[0]), int(status[0]))
    return FKResult(poses, status == 0, iters, res, cond, status)


def workspace_extents(geometry, *, margin=0.0, step=1e-3, limit=None):
    """Extents of each single axis from home that keep every leg inside the stroke.

    For each axis (x, y, z, roll, pitch, yaw) the pose is moved from home along that axis alone,
    in both directions, until a leg leaves ``[l_min + margin, l_max - margin]``.

    :param step: search resolution before bisection [m or rad].
    :param limit: search bound per axis, default 3 m and pi/2 rad.
    :returns: (6, 2) array of (negative, positive) offsets from home [m, rad], and the (6, 2)
        index of the leg that ends each range (-1 where the search bound ends it).
    :raises WorkspaceError: if home itself is outside the stroke shrunk by ``margin``.
    """
    home = np.asarray(geometry.home_pose, dtype=np.float64)
    check_workspace(geometry, leg_lengths(geometry, home), margin=margin)
    bounds = np.empty((6, 2))
    legs = np.full((6, 2), -1, dtype=np.int64)
    for axis in range(6):
        top = limit if limit is not None else (3.0 if axis < 3 else np.pi / 2)
        for side, sign in enumerate((-1.0, 1.0)):
            offsets = np.arange(0.0, top + step, step)
            poses = np.tile(home, (offsets.size, 1))
            poses[:, axis] += sign * offsets
            lengths = leg_lengths(geometry, poses)
            ok = np.all((lengths >= geometry.l_min + margin) &
                        (lengths <= geometry.l_max - margin), axis=1)
            if ok.all():
                bounds[axis, side] = sign * top
                continue
            first_bad = int(np.argmin(ok))
            lo, hi = offsets[first_bad - 1], offsets[first_bad]
            for _ in range(40):
                mid = 0.5 * (lo + hi)
                pose = home.copy()
                pose[axis] += sign * mid
                ln = leg_lengths(geometry, pose)
                if np.all((ln >= geometry.l_min + margin) & (ln <= geometry.l_max - margin)):
                    lo = mid
                else:
                    hi = mid
            pose = home.copy()
            pose[axis] += sign * hi
            ln = leg_lengths(geometry, pose)
            viol = np.maximum(geometry.l_min + margin - ln, ln - (geometry.l_max - margin))
            legs[axis, side] = int(np.argmax(viol))
            bounds[axis, side] = sign * lo
    return bounds, legs
