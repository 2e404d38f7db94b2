# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Compiled kernels: the one implementation of every kinematic and rigid-body equation.

The public, checked API is in :mod:`stewart_platform.kinematics` and
:mod:`stewart_platform.dynamics`; these functions take raw float64 arrays, do no input checking,
and are called from other kernels (the plant's right-hand side) as well as from Python.

Conventions: a pose is (x, y, z, roll, pitch, yaw) of {p} in {b}, ``R = Rz(yaw) Ry(pitch)
Rx(roll)``; a twist is ``nu = (v, omega)``: velocity of the {p} origin and angular velocity, both
in {b}. ``b`` are the base joints in {b} and ``p`` the platform joints in {p}, shape (6, 3).
"""

import math

import numpy as np
from numba import njit

_OPTS = dict(cache=True, nogil=True, fastmath=False)

#: Leg-dynamics models of :func:`rigid_body_terms`.
LEGS_NONE = 0     # eq. 14: platform only
LEGS_PAPER = 1    # eq. 13: slender legs, torque (I_l(l) + I_u) alpha_i about the base joint
LEGS_EXACT = 2    # two slender bodies per leg, every inertial term

# Layout of the packed dynamics parameter vector (see dynamics.pack_params).
P_MASS, P_INERTIA, P_COM = 0, 1, 10
P_MU, P_LU, P_IU, P_ML, P_LL, P_IL, P_G = 13, 14, 15, 16, 17, 18, 19
N_PARAMS = 20


@njit(**_OPTS)
def rpy_to_matrix(roll, pitch, yaw, out):
    """Write ``R = Rz(yaw) Ry(pitch) Rx(roll)`` into ``out`` (3, 3)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    out[0, 0] = cy * cp
    out[0, 1] = cy * sp * sr - sy * cr
    out[0, 2] = cy * sp * cr + sy * sr
    out[1, 0] = sy * cp
    out[1, 1] = sy * sp * sr + cy * cr
    out[1, 2] = sy * sp * cr - cy * sr
    out[2, 0] = -sp
    out[2, 1] = cp * sr
    out[2, 2] = cp * cr


@njit(**_OPTS)
def matrix_to_rpy(rot, out):
    """Write (roll, pitch, yaw) of ``rot`` into ``out`` (3,); pitch in [-pi/2, pi/2]."""
    out[0] = math.atan2(rot[2, 1], rot[2, 2])
    out[1] = math.atan2(-rot[2, 0], math.sqrt(rot[0, 0] ** 2 + rot[1, 0] ** 2))
    out[2] = math.atan2(rot[1, 0], rot[0, 0])


@njit(**_OPTS)
def rotate_by_vector(rot, wx, wy, wz):
    """Left-multiply ``rot`` in place by ``exp([w]x)`` (Rodrigues), w a rotation vector [rad]."""
    th = math.sqrt(wx * wx + wy * wy + wz * wz)
    if th < 1e-12:
        a, b = 1.0, 0.5
    else:
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / (th * th)
    e00 = 1.0 - b * (wy * wy + wz * wz)
    e01 = -a * wz + b * wx * wy
    e02 = a * wy + b * wx * wz
    e10 = a * wz + b * wx * wy
    e11 = 1.0 - b * (wx * wx + wz * wz)
    e12 = -a * wx + b * wy * wz
    e20 = -a * wy + b * wx * wz
    e21 = a * wx + b * wy * wz
    e22 = 1.0 - b * (wx * wx + wy * wy)
    for j in range(3):
        r0, r1, r2 = rot[0, j], rot[1, j], rot[2, j]
        rot[0, j] = e00 * r0 + e01 * r1 + e02 * r2
        rot[1, j] = e10 * r0 + e11 * r1 + e12 * r2
        rot[2, j] = e20 * r0 + e21 * r1 + e22 * r2


@njit(**_OPTS)
def leg_vectors(b, p, d, rot, r_out, a_out, l_out):
    """Eq. 1: ``a_i = R p_i + d - b_i`` and ``l_i = |a_i|``.

    :param d: platform origin in {b}, (3,) [m].
    :param rot: ``b_R_p``, (3, 3).
    :param r_out: written with ``R p_i``, (6, 3) [m].
    :param a_out: written with the leg vectors, (6, 3) [m].
    :param l_out: written with the leg lengths, (6,) [m].
    """
    for i in range(6):
        s = 0.0
        for k in range(3):
            r = rot[k, 0] * p[i, 0] + rot[k, 1] * p[i, 1] + rot[k, 2] * p[i, 2]
            r_out[i, k] = r
            a = r + d[k] - b[i, k]
            a_out[i, k] = a
            s += a * a
        l_out[i] = math.sqrt(s)


@njit(**_OPTS)
def jacobian_rows(r, a, lengths, jac):
    """Eq. 3: ``J_i = [a_i / l_i, (R p_i) x a_i / l_i]`` into ``jac`` (6, 6).

    ``(R p_i) x a_i = (R p_i) x (d - b_i)``, the paper's form.
    """
    for i in range(6):
        il = 1.0 / lengths[i]
        jac[i, 0] = a[i, 0] * il
        jac[i, 1] = a[i, 1] * il
        jac[i, 2] = a[i, 2] * il
        jac[i, 3] = (r[i, 1] * a[i, 2] - r[i, 2] * a[i, 1]) * il
        jac[i, 4] = (r[i, 2] * a[i, 0] - r[i, 0] * a[i, 2]) * il
        jac[i, 5] = (r[i, 0] * a[i, 1] - r[i, 1] * a[i, 0]) * il


@njit(**_OPTS)
def ik_batch(b, p, poses, lengths_out, vectors_out):
    """Inverse kinematics of N poses (N, 6) into lengths (N, 6) and leg vectors (N, 6, 3)."""
    rot = np.empty((3, 3))
    r = np.empty((6, 3))
    d = np.empty(3)
    for n in range(poses.shape[0]):
        rpy_to_matrix(poses[n, 3], poses[n, 4], poses[n, 5], rot)
        d[0], d[1], d[2] = poses[n, 0], poses[n, 1], poses[n, 2]
        leg_vectors(b, p, d, rot, r, vectors_out[n], lengths_out[n])


@njit(**_OPTS)
def lengths_batch(b, p, poses, lengths_out):
    """Leg lengths only, (N, 6) poses into (N, 6) lengths [m]."""
    rot = np.empty((3, 3))
    r = np.empty((6, 3))
    a = np.empty((6, 3))
    d = np.empty(3)
    for n in range(poses.shape[0]):
        rpy_to_matrix(poses[n, 3], poses[n, 4], poses[n, 5], rot)
        d[0], d[1], d[2] = poses[n, 0], poses[n, 1], poses[n, 2]
        leg_vectors(b, p, d, rot, r, a, lengths_out[n])


@njit(**_OPTS)
def jacobian_batch(b, p, poses, jac_out):
    """Jacobians (N, 6, 6) of N poses (N, 6)."""
    rot = np.empty((3, 3))
    r = np.empty((6, 3))
    a = np.empty((6, 3))
    ln = np.empty(6)
    d = np.empty(3)
    for n in range(poses.shape[0]):
        rpy_to_matrix(poses[n, 3], poses[n, 4], poses[n, 5], rot)
        d[0], d[1], d[2] = poses[n, 0], poses[n, 1], poses[n, 2]
        leg_vectors(b, p, d, rot, r, a, ln)
        jacobian_rows(r, a, ln, jac_out[n])


@njit(**_OPTS)
def lu_factor(mat, lu, piv):
    """LU with partial pivoting of a square matrix into ``lu``/``piv``.

    :returns: ``False`` if a pivot is exactly zero (singular).
    """
    n = mat.shape[0]
    lu[:, :] = mat
    for k in range(n):
        best = k
        vmax = abs(lu[k, k])
        for i in range(k + 1, n):
            if abs(lu[i, k]) > vmax:
                vmax = abs(lu[i, k])
                best = i
        piv[k] = best
        if vmax == 0.0:
            return False
        if best != k:
            for j in range(n):
                tmp = lu[k, j]
                lu[k, j] = lu[best, j]
                lu[best, j] = tmp
        inv = 1.0 / lu[k, k]
        for i in range(k + 1, n):
            lu[i, k] *= inv
            f = lu[i, k]
            for j in range(k + 1, n):
                lu[i, j] -= f * lu[k, j]
    return True


@njit(**_OPTS)
def lu_solve(lu, piv, rhs, x):
    """Solve ``A x = rhs`` from :func:`lu_factor` output (``x`` may alias nothing)."""
    n = lu.shape[0]
    for i in range(n):
        x[i] = rhs[i]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = x[k]
            x[k] = x[p]
            x[p] = tmp
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= lu[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * x[j]
        x[i] = s / lu[i, i]


@njit(**_OPTS)
def lu_solve_transposed(lu, piv, rhs, x):
    """Solve ``A^T x = rhs`` from :func:`lu_factor` output of ``A``."""
    n = lu.shape[0]
    for i in range(n):
        x[i] = rhs[i]
    # A = P^T L U  =>  A^T = U^T L^T P ; solve U^T y = rhs, L^T z = y, x = P^T z.
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= lu[j, i] * x[j]
        x[i] = s / lu[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= lu[j, i] * x[j]
        x[i] = s
    for k in range(n - 1, -1, -1):
        p = piv[k]
        if p != k:
            tmp = x[k]
            x[k] = x[p]
            x[p] = tmp


@njit(**_OPTS)
def cholesky_solve(mat, rhs, x, low):
    """Solve ``mat x = rhs`` for a symmetric positive definite 6x6 ``mat`` (the mass matrix).

    :param low: scratch (6, 6), written with the Cholesky factor.
    :returns: ``False`` if ``mat`` is not positive definite (``x`` untouched).
    """
    n = mat.shape[0]
    for j in range(n):
        s = mat[j, j]
        for k in range(j):
            s -= low[j, k] * low[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        low[j, j] = d
        inv = 1.0 / d
        for i in range(j + 1, n):
            s = mat[i, j]
            for k in range(j):
                s -= low[i, k] * low[j, k]
            low[i, j] = s * inv
    for i in range(n):
        s = rhs[i]
        for k in range(i):
            s -= low[i, k] * x[k]
        x[i] = s / low[i, i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= low[k, i] * x[k]
        x[i] = s / low[i, i]
    return True


@njit(**_OPTS)
def condition_1(mat, lu, piv):
    """Exact 1-norm condition number ``|A|_1 |A^-1|_1`` of a factored 6x6 matrix."""
    n = mat.shape[0]
    norm_a = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += abs(mat[i, j])
        norm_a = max(norm_a, s)
    e = np.zeros(n)
    col = np.empty(n)
    norm_inv = 0.0
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        lu_solve(lu, piv, e, col)
        s = 0.0
        for i in range(n):
            s += abs(col[i])
        norm_inv = max(norm_inv, s)
    return norm_a * norm_inv


@njit(**_OPTS)
def fk_newton(b, p, target, d, rot, tol, max_iter, cond_max, max_step_m, max_step_rad):
    """Newton-Raphson forward kinematics from the seed (``d``, ``rot``), updated in place.

    The pose is iterated as a translation and a rotation matrix (rotation updates by the
    exponential map), so no Euler-angle singularity enters the iteration.

    :param target: measured leg lengths (6,) [m].
    :param tol: convergence when ``max |l(q) - target| <= tol`` [m].
    :param max_iter: iteration cap.
    :param cond_max: give up when the 1-norm condition number of J exceeds this.
    :param max_step_m: cap on the translation step [m] (robustness from poor seeds).
    :param max_step_rad: cap on the rotation step [rad].
    :returns: ``(status, iterations, residual, condition)``; status 0 converged, 1 iteration cap,
        2 near-singular Jacobian.
    """
    r = np.empty((6, 3))
    a = np.empty((6, 3))
    ln = np.empty(6)
    jac = np.empty((6, 6))
    lu = np.empty((6, 6))
    piv = np.empty(6, dtype=np.int64)
    err = np.empty(6)
    step = np.empty(6)
    cond = np.nan
    it = 0
    while True:
        leg_vectors(b, p, d, rot, r, a, ln)
        res = 0.0
        finite = True
        for i in range(6):
            err[i] = target[i] - ln[i]
            if not math.isfinite(err[i]):
                finite = False
            res = max(res, abs(err[i]))
        if not finite:
            return 1, it, np.inf, cond
        jacobian_rows(r, a, ln, jac)
        ok = lu_factor(jac, lu, piv)
        if res <= tol:
            return 0, it, res, (condition_1(jac, lu, piv) if ok else np.inf)
        if not ok:
            return 2, it, res, np.inf
        # cheap screen: the spread of U's diagonal; the exact 1-norm condition only near the limit
        dmax, dmin = 0.0, np.inf
        for k in range(6):
            dmax = max(dmax, abs(lu[k, k]))
            dmin = min(dmin, abs(lu[k, k]))
        if dmax > dmin * cond_max * 1e-3:
            cond = condition_1(jac, lu, piv)
            if cond > cond_max:
                return 2, it, res, cond
        if it >= max_iter:
            return 1, it, res, cond
        lu_solve(lu, piv, err, step)
        tn = math.sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2)
        rn = math.sqrt(step[3] ** 2 + step[4] ** 2 + step[5] ** 2)
        scale = 1.0
        if tn > max_step_m:
            scale = max_step_m / tn
        if rn * scale > max_step_rad:
            scale = max_step_rad / rn
        for k in range(3):
            d[k] += scale * step[k]
        rotate_by_vector(rot, scale * step[3], scale * step[4], scale * step[5])
        it += 1


@njit(**_OPTS)
def fk_robust(b, p, target, seed, home, tol, max_iter, cond_max, restarts, out_pose):
    """Forward kinematics with restarts and assembly-mode check.

    Tries the seed pose, then (if ``restarts``) the home pose and a fixed set of candidates around
    it. A solution counts only in the hanging assembly mode: platform origin below the base plane
    (z < 0) and the platform not turned over (``R[2, 2] > 0``); the mirrored solution above the
    base is never returned.

    :param seed: (6,) starting pose; :param home: (6,) home pose.
    :param out_pose: written with the solution (or the best attempt) (6,).
    :returns: ``(status, iterations, residual, condition)``, iterations summed over attempts;
        status 0 converged, 1 not converged, 2 near-singular, 3 converged to a wrong assembly.
    """
    rot = np.empty((3, 3))
    d = np.empty(3)
    rpy = np.empty(3)
    total = 0
    best_status, best_res, best_cond = 1, np.inf, np.nan
    n_cand = 1 + (9 if restarts else 0)
    cand = np.empty(6)
    for c in range(n_cand):
        if c == 0:
            cand[:] = seed
        else:
            cand[:] = home
            k = c - 1
            if k == 1:
                cand[2] = home[2] * 0.85
            elif k == 2:
                cand[2] = home[2] * 1.15
            elif k == 3:
                cand[5] = home[5] + 0.5
            elif k == 4:
                cand[5] = home[5] - 0.5
            elif k == 5:
                cand[3] = home[3] + 0.3
            elif k == 6:
                cand[3] = home[3] - 0.3
            elif k == 7:
                cand[4] = home[4] + 0.3
            elif k == 8:
                cand[4] = home[4] - 0.3
        d[0], d[1], d[2] = cand[0], cand[1], cand[2]
        rpy_to_matrix(cand[3], cand[4], cand[5], rot)
        status, it, res, cond = fk_newton(b, p, target, d, rot, tol, max_iter, cond_max,
                                          0.25, 0.5)
        total += it
        if status == 0 and not (d[2] < 0.0 and rot[2, 2] > 0.0):
            status = 3
        if status == 0 or c == 0 or res < best_res:
            matrix_to_rpy(rot, rpy)
            out_pose[0], out_pose[1], out_pose[2] = d[0], d[1], d[2]
            out_pose[3], out_pose[4], out_pose[5] = rpy[0], rpy[1], rpy[2]
            best_status, best_res, best_cond = status, res, cond
        if status == 0:
            return 0, total, res, cond
    if best_status == 0:
        best_status = 1
    return best_status, total, best_res, best_cond


@njit(**_OPTS)
def fk_checked(b, p, target, seed, home, tol, max_iter, cond_max, restarts, out_pose):
    """:func:`fk_robust` after checking the inputs: status -1 if a length is not finite and
    positive or the seed is not finite (nothing solved).
    """
    for i in range(6):
        if not (math.isfinite(target[i]) and target[i] > 0.0 and math.isfinite(seed[i])):
            return -1, 0, np.inf, np.nan
    return fk_robust(b, p, target, seed, home, tol, max_iter, cond_max, restarts, out_pose)


@njit(**_OPTS)
def fk_trajectory(b, p, targets, seed, home, tol, max_iter, cond_max, restarts,
                  poses_out, status_out, iters_out, res_out, cond_out):
    """Forward kinematics along N samples (N, 6), each warm-started from the previous solution."""
    guess = seed.copy()
    for n in range(targets.shape[0]):
        st, it, res, cond = fk_robust(b, p, targets[n], guess, home, tol, max_iter, cond_max,
                                      restarts, poses_out[n])
        status_out[n] = st
        iters_out[n] = it
        res_out[n] = res
        cond_out[n] = cond
        if st == 0:
            guess[:] = poses_out[n]


@njit(**_OPTS)
def leg_kinematics(b, p, d, rot, nu, lu_, ll_, r, a, ln, n_hat, ldot, jac, g_mat, n_mat,
                   t_mat, omega_leg, ab_a, ab_n):
    """Leg velocity kinematics (eq. 2-6) and the velocity-product accelerations of one pose.

    For leg i, with ``G_i = [I, -S(R p_i)]`` (so that ``a_i_dot = G_i nu``):

    * ``J_i = n_i^T G_i`` (eq. 3), ``N_i = (I - n_i n_i^T) G_i / l_i`` (so ``n_i_dot = N_i nu``);
    * ``T_i = S(n_i) N_i`` (eq. 4: ``omega_i = T_i nu``);
    * cylinder CoM ``h_iu = l_u N_i`` (eq. 6), rod CoM ``h_il = G_i - l_l N_i`` (eq. 5).

    The bias accelerations are those at ``nu_dot = 0``: ``ab_a`` of ``a_i``, ``ab_n`` of ``n_i``.

    Outputs (written): r, a (6, 3); ln, ldot (6,); n_hat (6, 3); jac (6, 6); g_mat, n_mat, t_mat
    (6, 3, 6); omega_leg (6, 3); ab_a, ab_n (6, 3).
    """
    leg_vectors(b, p, d, rot, r, a, ln)
    jacobian_rows(r, a, ln, jac)
    w0, w1, w2 = nu[3], nu[4], nu[5]
    for i in range(6):
        il = 1.0 / ln[i]
        n0, n1, n2 = a[i, 0] * il, a[i, 1] * il, a[i, 2] * il
        n_hat[i, 0], n_hat[i, 1], n_hat[i, 2] = n0, n1, n2
        r0, r1, r2 = r[i, 0], r[i, 1], r[i, 2]
        # G = [I, -S(r)]
        for k in range(3):
            for j in range(6):
                g_mat[i, k, j] = 0.0
            g_mat[i, k, k] = 1.0
        g_mat[i, 0, 4] = r2
        g_mat[i, 0, 5] = -r1
        g_mat[i, 1, 3] = -r2
        g_mat[i, 1, 5] = r0
        g_mat[i, 2, 3] = r1
        g_mat[i, 2, 4] = -r0
        # N = (I - n n^T) G / l
        for j in range(6):
            dot = n0 * g_mat[i, 0, j] + n1 * g_mat[i, 1, j] + n2 * g_mat[i, 2, j]
            n_mat[i, 0, j] = (g_mat[i, 0, j] - n0 * dot) * il
            n_mat[i, 1, j] = (g_mat[i, 1, j] - n1 * dot) * il
            n_mat[i, 2, j] = (g_mat[i, 2, j] - n2 * dot) * il
        # T = S(n) N
        for j in range(6):
            x0, x1, x2 = n_mat[i, 0, j], n_mat[i, 1, j], n_mat[i, 2, j]
            t_mat[i, 0, j] = n1 * x2 - n2 * x1
            t_mat[i, 1, j] = n2 * x0 - n0 * x2
            t_mat[i, 2, j] = n0 * x1 - n1 * x0
        # velocities
        ad0 = nu[0] + w1 * r2 - w2 * r1
        ad1 = nu[1] + w2 * r0 - w0 * r2
        ad2 = nu[2] + w0 * r1 - w1 * r0
        ld = n0 * ad0 + n1 * ad1 + n2 * ad2
        ldot[i] = ld
        nd0, nd1, nd2 = (ad0 - n0 * ld) * il, (ad1 - n1 * ld) * il, (ad2 - n2 * ld) * il
        omega_leg[i, 0] = n1 * nd2 - n2 * nd1
        omega_leg[i, 1] = n2 * nd0 - n0 * nd2
        omega_leg[i, 2] = n0 * nd1 - n1 * nd0
        # bias acceleration of a_i: omega x (omega x r)
        c0 = w1 * r2 - w2 * r1
        c1 = w2 * r0 - w0 * r2
        c2 = w0 * r1 - w1 * r0
        aa0 = w1 * c2 - w2 * c1
        aa1 = w2 * c0 - w0 * c2
        aa2 = w0 * c1 - w1 * c0
        ab_a[i, 0], ab_a[i, 1], ab_a[i, 2] = aa0, aa1, aa2
        # l_ddot bias = n_dot . a_dot + n . a_ddot_bias;
        # n_ddot = (a_ddot - 2 n_dot l_dot - n l_ddot) / l
        lddb = nd0 * ad0 + nd1 * ad1 + nd2 * ad2 + n0 * aa0 + n1 * aa1 + n2 * aa2
        ab_n[i, 0] = (aa0 - 2.0 * nd0 * ld - n0 * lddb) * il
        ab_n[i, 1] = (aa1 - 2.0 * nd1 * ld - n1 * lddb) * il
        ab_n[i, 2] = (aa2 - 2.0 * nd2 * ld - n2 * lddb) * il


@njit(**_OPTS)
def rigid_body_terms(b, p, params, legs_model, d, rot, nu, mass_out, bias_out, jac_out,
                     len_out, ldot_out):
    """Mass matrix and bias force of the platform (and legs): ``M nu_dot + h = J^T f + w_ext``.

    Platform (eq. 10, 11 about the CoM ``c = d + R p_com``), written at the {p} origin in {b}:
    ``M_p = [[m I, -m S(r_c)], [m S(r_c), I_b - m S(r_c)^2]]``, ``I_b = R I_p R^T``.

    Legs, by ``legs_model``: :data:`LEGS_NONE` (eq. 14), :data:`LEGS_PAPER` (eq. 13: gravity
    through ``h_il``, ``h_iu``; inertia ``t_i^T (I_l(l) + I_u) alpha_i`` about the base joint with
    ``I_l(l) = I_l,cm + m_l (l - l_l)^2`` and ``I_u = I_u,cm + m_u l_u^2``), or :data:`LEGS_EXACT`
    (cylinder and rod as slender rigid bodies: also the rod's axial inertia and Coriolis terms).

    Every leg term has the form ``G_i^T phi`` with ``G_i = [I, -S(R p_i)]`` (``a_i_dot = G_i nu``,
    eq. 4-6: ``h_iu = l_u N_i``, ``h_il = G_i - l_l N_i``, ``t_i = S(n_i) N_i``,
    ``N_i = (I - n n^T) G_i / l_i``), i.e. a force ``phi`` at the platform joint. So the legs add
    ``G_i^T K_i G_i`` to M with ``K_i = c_i I + (m_ax - c_i) n n^T``,
    ``c_i = (m_u l_u^2 + I_u,cm + I_l,cm + m_l (l_i - l_l)^2) / l_i^2`` and ``m_ax = m_l`` (exact)
    or 0 (paper, which neglects the rod's inertia along the leg).

    :param params: packed parameters (see ``dynamics.pack_params``), (N_PARAMS,).
    :param nu: twist (v, omega) in {b}, (6,).
    :param mass_out: written with M (6, 6) [kg, kg m, kg m^2].
    :param bias_out: written with h (6,) [N, N m]: gravity, centrifugal and Coriolis terms.
    :param jac_out: written with J (6, 6) (eq. 3).
    :param len_out: written with the leg lengths (6,) [m].
    :param ldot_out: written with the leg rates ``J nu`` (6,) [m/s].
    """
    m = params[P_MASS]
    g = params[P_G]
    v0, v1, v2, w0, w1, w2 = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    # platform inertia in {b}: ib = R Ip R^T
    for k in range(3):
        for j in range(3):
            acc = 0.0
            for s1 in range(3):
                for s2 in range(3):
                    acc += rot[k, s1] * params[P_INERTIA + 3 * s1 + s2] * rot[j, s2]
            mass_out[3 + k, 3 + j] = acc
    pc0, pc1, pc2 = params[P_COM], params[P_COM + 1], params[P_COM + 2]
    c0 = rot[0, 0] * pc0 + rot[0, 1] * pc1 + rot[0, 2] * pc2
    c1 = rot[1, 0] * pc0 + rot[1, 1] * pc1 + rot[1, 2] * pc2
    c2 = rot[2, 0] * pc0 + rot[2, 1] * pc1 + rot[2, 2] * pc2
    # I_b omega and omega x I_b omega (before the -m S^2 term is added to the block)
    iw0 = mass_out[3, 3] * w0 + mass_out[3, 4] * w1 + mass_out[3, 5] * w2
    iw1 = mass_out[4, 3] * w0 + mass_out[4, 4] * w1 + mass_out[4, 5] * w2
    iw2 = mass_out[5, 3] * w0 + mass_out[5, 4] * w1 + mass_out[5, 5] * w2
    # S(rc) and S(rc)^2
    srow = ((0.0, -c2, c1), (c2, 0.0, -c0), (-c1, c0, 0.0))
    for k in range(3):
        for j in range(3):
            mass_out[k, j] = m if k == j else 0.0
            mass_out[k, 3 + j] = -m * srow[k][j]
            mass_out[3 + k, j] = m * srow[k][j]
            ss = srow[k][0] * srow[0][j] + srow[k][1] * srow[1][j] + srow[k][2] * srow[2][j]
            mass_out[3 + k, 3 + j] -= m * ss
    # force on the CoM at nu_dot = 0, gravity included: m (w x (w x rc)) + m g e_z
    x0, x1, x2 = w1 * c2 - w2 * c1, w2 * c0 - w0 * c2, w0 * c1 - w1 * c0
    f0 = m * (w1 * x2 - w2 * x1)
    f1 = m * (w2 * x0 - w0 * x2)
    f2 = m * (w0 * x1 - w1 * x0) + m * g
    bias_out[0], bias_out[1], bias_out[2] = f0, f1, f2
    bias_out[3] = w1 * iw2 - w2 * iw1 + c1 * f2 - c2 * f1
    bias_out[4] = w2 * iw0 - w0 * iw2 + c2 * f0 - c0 * f2
    bias_out[5] = w0 * iw1 - w1 * iw0 + c0 * f1 - c1 * f0

    mu, lu_, icm = params[P_MU], params[P_LU], params[P_IU] + params[P_IL]
    ml, ll_ = params[P_ML], params[P_LL]
    for i in range(6):
        # eq. 1 and 3
        r0 = rot[0, 0] * p[i, 0] + rot[0, 1] * p[i, 1] + rot[0, 2] * p[i, 2]
        r1 = rot[1, 0] * p[i, 0] + rot[1, 1] * p[i, 1] + rot[1, 2] * p[i, 2]
        r2 = rot[2, 0] * p[i, 0] + rot[2, 1] * p[i, 1] + rot[2, 2] * p[i, 2]
        a0, a1, a2 = r0 + d[0] - b[i, 0], r1 + d[1] - b[i, 1], r2 + d[2] - b[i, 2]
        ln = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        il = 1.0 / ln
        n0, n1, n2 = a0 * il, a1 * il, a2 * il
        len_out[i] = ln
        jac_out[i, 0], jac_out[i, 1], jac_out[i, 2] = n0, n1, n2
        jac_out[i, 3] = r1 * n2 - r2 * n1
        jac_out[i, 4] = r2 * n0 - r0 * n2
        jac_out[i, 5] = r0 * n1 - r1 * n0
        # velocities: a_dot = v + w x r, l_dot = n . a_dot, n_dot = (a_dot - n l_dot) / l
        ad0, ad1, ad2 = v0 + w1 * r2 - w2 * r1, v1 + w2 * r0 - w0 * r2, v2 + w0 * r1 - w1 * r0
        ld = n0 * ad0 + n1 * ad1 + n2 * ad2
        ldot_out[i] = ld
        if legs_model == LEGS_NONE:
            continue
        nd0, nd1, nd2 = (ad0 - n0 * ld) * il, (ad1 - n1 * ld) * il, (ad2 - n2 * ld) * il
        # bias accelerations: a_ddot_b = w x (w x r); l_ddot_b; n_ddot_b; alpha_b = n x n_ddot_b
        y0, y1, y2 = w1 * r2 - w2 * r1, w2 * r0 - w0 * r2, w0 * r1 - w1 * r0
        aa0, aa1, aa2 = w1 * y2 - w2 * y1, w2 * y0 - w0 * y2, w0 * y1 - w1 * y0
        lddb = nd0 * ad0 + nd1 * ad1 + nd2 * ad2 + n0 * aa0 + n1 * aa1 + n2 * aa2
        nn0 = (aa0 - 2.0 * nd0 * ld - n0 * lddb) * il
        nn1 = (aa1 - 2.0 * nd1 * ld - n1 * lddb) * il
        nn2 = (aa2 - 2.0 * nd2 * ld - n2 * lddb) * il
        al0, al1, al2 = n1 * nn2 - n2 * nn1, n2 * nn0 - n0 * nn2, n0 * nn1 - n1 * nn0
        arm = ln - ll_
        cc = (mu * lu_ * lu_ + icm + ml * arm * arm) * il * il
        # phi: the leg's bias force at the platform joint
        if legs_model == LEGS_EXACT:
            m_ax = ml
            # cylinder: P_perp (m_u l_u (l_u n_ddot_b + g e_z)) / l
            yu0, yu1, yu2 = mu * lu_ * lu_ * nn0, mu * lu_ * lu_ * nn1, mu * lu_ * (lu_ * nn2 + g)
            # rod: y - (l_l / l) P_perp y, y = m_l (a_ddot_b - l_l n_ddot_b + g e_z)
            yl0 = ml * (aa0 - ll_ * nn0)
            yl1 = ml * (aa1 - ll_ * nn1)
            yl2 = ml * (aa2 - ll_ * nn2 + g)
            rot_i = icm
        else:
            m_ax = 0.0
            yu0, yu1, yu2 = 0.0, 0.0, mu * lu_ * g
            yl0, yl1, yl2 = 0.0, 0.0, ml * g
            rot_i = mu * lu_ * lu_ + icm + ml * arm * arm
        dotu = n0 * yu0 + n1 * yu1 + n2 * yu2
        dotl = n0 * yl0 + n1 * yl1 + n2 * yl2
        fr = ll_ * il
        ph0 = (yu0 - n0 * dotu) * il + yl0 - fr * (yl0 - n0 * dotl)
        ph1 = (yu1 - n1 * dotu) * il + yl1 - fr * (yl1 - n1 * dotl)
        ph2 = (yu2 - n2 * dotu) * il + yl2 - fr * (yl2 - n2 * dotl)
        # rotation: I (alpha_b x n) / l
        ri = rot_i * il
        ph0 += ri * (al1 * n2 - al2 * n1)
        ph1 += ri * (al2 * n0 - al0 * n2)
        ph2 += ri * (al0 * n1 - al1 * n0)
        bias_out[0] += ph0
        bias_out[1] += ph1
        bias_out[2] += ph2
        bias_out[3] += r1 * ph2 - r2 * ph1
        bias_out[4] += r2 * ph0 - r0 * ph2
        bias_out[5] += r0 * ph1 - r1 * ph0
        # mass: G^T K G = [[K, -K S(r)], [S(r) K, -S(r) K S(r)]], K = c I + (m_ax - c) n n^T,
        # so K S(r) = c S(r) + (m_ax - c) n (n x r)^T.
        dm = m_ax - cc
        nv = (n0, n1, n2)
        nxr = (n1 * r2 - n2 * r1, n2 * r0 - n0 * r2, n0 * r1 - n1 * r0)
        sr = ((0.0, -r2, r1), (r2, 0.0, -r0), (-r1, r0, 0.0))
        for k in range(3):
            for j in range(3):
                kkj = dm * nv[k] * nv[j] + (cc if k == j else 0.0)
                ksj = cc * sr[k][j] + dm * nv[k] * nxr[j]
                mass_out[k, j] += kkj
                mass_out[k, 3 + j] -= ksj
                mass_out[3 + j, k] -= ksj
        # -S(r) K S(r) = -c S(r)^2 - (m_ax - c) (r x n)(n x r)^T = -c S(r)^2 + dm nxr nxr^T
        rr = r0 * r0 + r1 * r1 + r2 * r2
        rv = (r0, r1, r2)
        for k in range(3):
            for j in range(3):
                s2 = rv[k] * rv[j] - (rr if k == j else 0.0)
                mass_out[3 + k, 3 + j] += -cc * s2 + dm * nxr[k] * nxr[j]


@njit(**_OPTS)
def inverse_dynamics_batch(b, p, params, legs_model, poses, twists, twist_dots, forces_out):
    """Eq. 13/14 batched: leg forces ``f = J^-T (M nu_dot + h)`` (N, 6) [N], tension negative."""
    rot = np.empty((3, 3))
    d = np.empty(3)
    mass = np.empty((6, 6))
    bias = np.empty(6)
    jac = np.empty((6, 6))
    lu = np.empty((6, 6))
    piv = np.empty(6, dtype=np.int64)
    q = np.empty(6)
    ln = np.empty(6)
    ld = np.empty(6)
    for n in range(poses.shape[0]):
        rpy_to_matrix(poses[n, 3], poses[n, 4], poses[n, 5], rot)
        d[0], d[1], d[2] = poses[n, 0], poses[n, 1], poses[n, 2]
        rigid_body_terms(b, p, params, legs_model, d, rot, twists[n], mass, bias, jac, ln, ld)
        for k in range(6):
            acc = bias[k]
            for j in range(6):
                acc += mass[k, j] * twist_dots[n, j]
            q[k] = acc
        if lu_factor(jac, lu, piv):
            lu_solve_transposed(lu, piv, q, forces_out[n])
        else:
            forces_out[n, :] = np.nan


@njit(**_OPTS)
def quat_to_matrix(x, i, out):
    """Rotation matrix of the unit quaternion (x, y, z, w) at ``x[i:i + 4]``, into ``out``."""
    qx, qy, qz, qw = x[i], x[i + 1], x[i + 2], x[i + 3]
    out[0, 0] = 1.0 - 2.0 * (qy * qy + qz * qz)
    out[0, 1] = 2.0 * (qx * qy - qz * qw)
    out[0, 2] = 2.0 * (qx * qz + qy * qw)
    out[1, 0] = 2.0 * (qx * qy + qz * qw)
    out[1, 1] = 1.0 - 2.0 * (qx * qx + qz * qz)
    out[1, 2] = 2.0 * (qy * qz - qx * qw)
    out[2, 0] = 2.0 * (qx * qz - qy * qw)
    out[2, 1] = 2.0 * (qy * qz + qx * qw)
    out[2, 2] = 1.0 - 2.0 * (qx * qx + qy * qy)
