# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmarks of the compiled model core against plain numpy / scipy baselines.

Three benchmarks, each returning a JSON-ready dict of absolute figures and ratios against its
baseline, both measured in the same run (see :mod:`timing`):

* :func:`bench_ik`: batched leg lengths ``K.leg_lengths`` vs a per-pose numpy loop.
* :func:`bench_fk`: warm forward-kinematics solves along a 1 kHz trajectory, per call from Python
  and as one batch call, vs ``scipy.optimize.least_squares`` from the same seeds.
* :func:`bench_id`: batched inverse dynamics (``legs='none' | 'paper' | 'exact'``) vs a per-pose
  numpy implementation of eq. 14.

The baselines are deliberately ordinary code, the kind one writes first: they are the yardstick of
the ratios, and each is checked to compute the same numbers as the library.
"""

import time

import numpy as np
from scipy.optimize import least_squares
from timing import compare

from stewart_platform import dynamics as D
from stewart_platform import kernels
from stewart_platform import kinematics as K

# -------------------------------------------------------------------------------------------------
# Baselines: plain numpy, one pose at a time (and one vectorised numpy reference for IK)


def rpy_matrix_np(roll, pitch, yaw):
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` the textbook way: three matrices and two products."""
    cr, sr = np.cos(roll), np.sin(roll)
    cp, sp = np.cos(pitch), np.sin(pitch)
    cy, sy = np.cos(yaw), np.sin(yaw)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return rz @ ry @ rx


def naive_leg_lengths(b, p, pose):
    """Eq. 1 for one pose: ``|R p_i + d - b_i|``, (6,)."""
    rot = rpy_matrix_np(pose[3], pose[4], pose[5])
    return np.linalg.norm(rot @ p.T + pose[:3, None] - b.T, axis=0)


def naive_leg_lengths_loop(b, p, poses):
    out = np.empty((poses.shape[0], 6))
    for n in range(poses.shape[0]):
        out[n] = naive_leg_lengths(b, p, poses[n])
    return out


def numpy_leg_lengths_vectorised(b, p, poses):
    """Eq. 1 for N poses with whole-array numpy operations (a stronger reference than the loop)."""
    cr, sr = np.cos(poses[:, 3]), np.sin(poses[:, 3])
    cp, sp = np.cos(poses[:, 4]), np.sin(poses[:, 4])
    cy, sy = np.cos(poses[:, 5]), np.sin(poses[:, 5])
    rot = np.empty((poses.shape[0], 3, 3))
    rot[:, 0, 0] = cy * cp
    rot[:, 0, 1] = cy * sp * sr - sy * cr
    rot[:, 0, 2] = cy * sp * cr + sy * sr
    rot[:, 1, 0] = sy * cp
    rot[:, 1, 1] = sy * sp * sr + cy * cr
    rot[:, 1, 2] = sy * sp * cr - cy * sr
    rot[:, 2, 0] = -sp
    rot[:, 2, 1] = cp * sr
    rot[:, 2, 2] = cp * cr
    a = np.einsum('nij,kj->nki', rot, p) + poses[:, None, :3] - b[None, :, :]
    return np.sqrt(np.einsum('nki,nki->nk', a, a))


def numpy_eq14(b, p, mass, p_inertia, p_com, gravity, pose, twist, twist_dot):
    """Eq. 14 for one pose, platform only: ``J^T f = [m (a_c - g); I alpha + w x I w + r_c x F]``.

    ``twist`` is (v, omega) of the {p} origin in {b}; the wrench is taken about the {p} origin, so
    a CoM offset ``r_c = R p_com`` adds its moment (zero for a CoM at the origin).
    """
    rot = rpy_matrix_np(pose[3], pose[4], pose[5])
    r = (rot @ p.T).T
    a = r + pose[:3] - b
    n_hat = a / np.linalg.norm(a, axis=1)[:, None]
    jac = np.hstack([n_hat, np.cross(r, n_hat)])
    r_c = rot @ p_com
    i_b = rot @ p_inertia @ rot.T
    w, alpha = twist[3:], twist_dot[3:]
    acc = twist_dot[:3] + np.cross(alpha, r_c) + np.cross(w, np.cross(w, r_c))
    force = mass * (acc - np.array([0.0, 0.0, -gravity]))
    torque = i_b @ alpha + np.cross(w, i_b @ w) + np.cross(r_c, force)
    return np.linalg.solve(jac.T, np.concatenate([force, torque]))


def numpy_eq14_loop(platform, poses, twists, twist_dots):
    body, geo = platform.body, platform.geometry
    out = np.empty((poses.shape[0], 6))
    for n in range(poses.shape[0]):
        out[n] = numpy_eq14(geo.b_b_i, geo.p_p_i, body.mass, body.p_inertia, body.p_com,
                            platform.gravity, poses[n], twists[n], twist_dots[n])
    return out


# -------------------------------------------------------------------------------------------------
# Inputs


def random_poses(geometry, n, rng, span_m=0.1, span_rad=0.15):
    """``n`` poses uniform in a box about home (well inside the stroke of the default preset)."""
    span = np.array([span_m] * 3 + [span_rad] * 3)
    return geometry.home_pose + rng.uniform(-1.0, 1.0, (n, 6)) * span


def sine_trajectory(geometry, n, rate_hz=1000.0, amp_m=0.15, amp_deg=15.0, freq_hz=2.0):
    """``home + A sin(2 pi f t)`` on all six axes at once, sampled at ``rate_hz``: (n, 6)."""
    t = np.arange(n) / rate_hz
    amp = np.array([amp_m] * 3 + [np.radians(amp_deg)] * 3)
    return geometry.home_pose + amp * np.sin(2.0 * np.pi * freq_hz * t)[:, None]


def _pose_errors(est, true):
    err = np.abs(np.asarray(est) - true)
    return float(err[:, :3].max()), float(np.degrees(err[:, 3:].max()))


# -------------------------------------------------------------------------------------------------
# 1. Inverse kinematics throughput


def bench_ik(platform, n_batch, n_loop, repeat, seed=1):
    g = platform.geometry
    rng = np.random.default_rng(seed)
    poses = random_poses(g, n_batch, rng)
    loop_poses = poses[:n_loop].copy()
    b, p = np.asarray(g.b_b_i), np.asarray(g.p_p_i)
    t = compare({
        'batched': (lambda: K.leg_lengths(g, poses), n_batch),
        'vectorised': (lambda: numpy_leg_lengths_vectorised(b, p, poses), n_batch),
        'loop': (lambda: naive_leg_lengths_loop(b, p, loop_poses), n_loop),
    }, repeat)
    ref = K.leg_lengths(g, loop_poses)
    diff_loop = float(np.abs(naive_leg_lengths_loop(b, p, loop_poses) - ref).max())
    diff_vec = float(np.abs(numpy_leg_lengths_vectorised(b, p, loop_poses) - ref).max())

    def rate(tm, stat):
        return 1.0 / getattr(tm, f'{stat}_per_item')

    out = {'n_batch': n_batch, 'n_loop': n_loop, 'max_abs_diff_loop_m': diff_loop,
           'max_abs_diff_vectorised_m': diff_vec, 'cases': {}}
    for name, tm in t.items():
        out['cases'][name] = {
            'poses_per_s_best': rate(tm, 'best'), 'poses_per_s_median': rate(tm, 'median'),
            'us_per_pose_best': tm.best_per_item * 1e6, 'timing': tm.as_dict(1e6, 'us')}
    for name in ('batched', 'vectorised'):
        c = out['cases'][name]
        c['speedup_vs_loop_best'] = t['loop'].best_per_item / t[name].best_per_item
        c['speedup_vs_loop_median'] = t['loop'].median_per_item / t[name].median_per_item
    return out


# -------------------------------------------------------------------------------------------------
# 2. Forward kinematics along a 1 kHz trajectory


def bench_fk(platform, n_samples, ls_stride, repeat):
    g = platform.geometry
    true = sine_trajectory(g, n_samples)
    lengths = K.leg_lengths(g, true)
    # seed of sample n: the previous true pose (home for the first, which is home itself)
    seeds = np.vstack([g.home_pose, true[:-1]])
    ls_idx = np.arange(1, n_samples, ls_stride)
    home = np.ascontiguousarray(g.home_pose, dtype=np.float64)
    fk_results, ls_results = [], []

    def per_call():
        fk_results.clear()
        for n in range(n_samples):
            fk_results.append(K.forward_kinematics(g, lengths[n], guess=seeds[n]))

    batch_result = []

    def batch():
        batch_result[:] = [K.forward_kinematics(g, lengths, guess=g.home_pose)]

    # Diagnostic, not a public path: the same compiled solver called per sample with buffers made
    # once, i.e. per_call minus the Python wrapper (input checks, output arrays, FKResult).
    buf = (np.empty((1, 6)), np.empty(1, np.int64), np.empty(1, np.int64), np.empty(1),
           np.empty(1))

    def kernel_per_call():
        for n in range(n_samples):
            kernels.fk_trajectory(g.b_b_i, g.p_p_i, lengths[n:n + 1], seeds[n], home,
                                  K.FK_TOL, K.FK_MAX_ITER, K.FK_COND_MAX, True, *buf)

    def scipy_ls():
        ls_results.clear()
        for n in ls_idx:
            target = lengths[n]
            ls_results.append(least_squares(lambda x, tg=target: K.leg_lengths(g, x) - tg,
                                            seeds[n], method='lm'))

    cases = {'per_call': (per_call, n_samples), 'batch': (batch, n_samples),
             'kernel_per_call': (kernel_per_call, n_samples),
             'least_squares': (scipy_ls, len(ls_idx))}
    try:  # the diagnostic uses an internal signature: drop it, not the run, if that changes
        kernels.fk_trajectory(g.b_b_i, g.p_p_i, lengths[:1], seeds[0], home, K.FK_TOL,
                              K.FK_MAX_ITER, K.FK_COND_MAX, True, *buf)
    except Exception as exc:  # noqa: BLE001
        print(f'  (diagnostic kernel_per_call skipped: {type(exc).__name__}: {exc})')
        del cases['kernel_per_call']
    t = compare(cases, repeat)

    # latency of single calls (one extra untimed-as-a-whole pass)
    lat = np.empty(n_samples)
    for n in range(n_samples):
        t0 = time.perf_counter()
        K.forward_kinematics(g, lengths[n], guess=seeds[n])
        lat[n] = time.perf_counter() - t0

    per_pose = np.array([r.pose for r in fk_results])
    per_it = np.array([r.iterations for r in fk_results])
    per_ok = np.array([r.converged for r in fk_results])
    per_res = np.array([r.residual for r in fk_results])
    bres = batch_result[0]
    ls_x = np.array([r.x for r in ls_results])
    ls_res = np.abs(K.leg_lengths(g, ls_x) - lengths[ls_idx]).max(axis=1)
    ls_nfev = np.array([r.nfev for r in ls_results])
    ls_ok = np.array([r.success for r in ls_results])

    def accuracy(est, ref, res, conv):
        pos, ang = _pose_errors(est, ref)
        return {'max_pos_err_m': pos, 'max_ang_err_deg': ang, 'max_residual_m': float(np.max(res)),
                'n_not_converged': int(np.size(conv) - np.count_nonzero(conv))}

    ls_t = t['least_squares']
    cases = {}
    for name, tm in t.items():
        cases[name] = {'us_per_solve_best': tm.best_per_item * 1e6,
                       'us_per_solve_median': tm.median_per_item * 1e6,
                       'speedup_vs_least_squares_best': ls_t.best_per_item / tm.best_per_item,
                       'speedup_vs_least_squares_median':
                           ls_t.median_per_item / tm.median_per_item,
                       'timing': tm.as_dict(1e6, 'us')}
    cases['per_call'].update(accuracy(per_pose, true, per_res, per_ok))
    cases['per_call'].update(iterations_mean=float(per_it.mean()),
                             iterations_max=int(per_it.max()),
                             latency_us_p50=float(np.percentile(lat, 50) * 1e6),
                             latency_us_p99=float(np.percentile(lat, 99) * 1e6),
                             latency_us_max=float(lat.max() * 1e6))
    cases['batch'].update(accuracy(bres.pose, true, bres.residual, bres.converged))
    cases['batch'].update(iterations_mean=float(np.mean(bres.iterations)),
                          iterations_max=int(np.max(bres.iterations)))
    cases['least_squares'].update(accuracy(ls_x, true[ls_idx], ls_res, ls_ok))
    cases['least_squares'].update(method='lm', nfev_mean=float(ls_nfev.mean()),
                                  nfev_max=int(ls_nfev.max()))
    return {'n_samples': n_samples, 'rate_hz': 1000.0,
            'amplitude': '0.15 m / 15 deg, 2 Hz, all axes',
            'n_least_squares': int(len(ls_idx)), 'cases': cases}


# -------------------------------------------------------------------------------------------------
# 3. Inverse dynamics per pose


def bench_id(platform, n_batch, n_loop, repeat, seed=3):
    g = platform.geometry
    rng = np.random.default_rng(seed)
    q = random_poses(g, n_batch, rng)
    qd = rng.uniform(-1.0, 1.0, (n_batch, 6)) * [0.5, 0.5, 0.5, 1.0, 1.0, 1.0]
    qdd = rng.uniform(-1.0, 1.0, (n_batch, 6)) * [5.0, 5.0, 5.0, 10.0, 10.0, 10.0]
    nu, nud = D.euler_rates_to_twist(q, qd, qdd)
    lq, lnu, lnud = q[:n_loop].copy(), nu[:n_loop].copy(), nud[:n_loop].copy()
    cases = {f'legs={m}': ((lambda m=m: D.inverse_dynamics(platform, q, nu, nud, legs=m)), n_batch)
             for m in ('none', 'paper', 'exact')}
    cases['numpy_loop'] = (lambda: numpy_eq14_loop(platform, lq, lnu, lnud), n_loop)
    t = compare(cases, repeat)
    ref = D.inverse_dynamics(platform, lq, lnu, lnud, legs='none')
    base = numpy_eq14_loop(platform, lq, lnu, lnud)
    rel = float(np.abs(base - ref).max() / np.abs(ref).max())
    loop = t['numpy_loop']
    out = {'n_batch': n_batch, 'n_loop': n_loop, 'baseline_max_rel_diff_vs_legs_none': rel,
           'cases': {}}
    for name, tm in t.items():
        out['cases'][name] = {
            'us_per_pose_best': tm.best_per_item * 1e6,
            'us_per_pose_median': tm.median_per_item * 1e6,
            'speedup_vs_numpy_loop_best': loop.best_per_item / tm.best_per_item,
            'speedup_vs_numpy_loop_median': loop.median_per_item / tm.median_per_item,
            'timing': tm.as_dict(1e6, 'us')}
    return out
