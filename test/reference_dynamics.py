# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Independent plain-numpy reference for the kinematics and dynamics tests.

Nothing here calls :mod:`stewart_platform`'s kinematics or dynamics: positions come from
``scipy.spatial.transform.Rotation``, velocity Jacobians from central differences of positions
along base-frame twists, and time derivatives from five-point stencils along an analytic pose
trajectory. The generalized forces are written by d'Alembert's principle (virtual power) for the
platform and two slender bodies per leg, so they check the library's equations of motion without
sharing any of its algebra.

Conventions (the project's): pose ``(x, y, z, roll, pitch, yaw)``, ``R = Rz Ry Rx`` =
``Rotation.from_euler('xyz', rpy)``; twist ``nu = (v, omega)`` in {b}, ``v`` of the {p} origin.
"""

import numpy as np
from scipy.spatial.transform import Rotation

#: Step of the central differences in twist space [m, rad].
EPS_TWIST = 1e-6
#: Step of the five-point time stencils [s].
H_TIME = 1e-3


def rotation(rpy):
    """``b_R_p`` of roll-pitch-yaw, (3,) -> (3, 3)."""
    return Rotation.from_euler('xyz', rpy).as_matrix()


def pose_to_dr(pose):
    """Split a pose (6,) into the origin ``d`` (3,) and ``R`` (3, 3)."""
    pose = np.asarray(pose, dtype=float)
    return pose[:3].copy(), rotation(pose[3:])


def dr_to_pose(d, rot):
    """Inverse of :func:`pose_to_dr` (angles from scipy's 'xyz' convention)."""
    return np.concatenate([d, Rotation.from_matrix(rot).as_euler('xyz')])


def displace(d, rot, nu, eps):
    """Move a pose along a base-frame twist: ``d + eps v``, ``exp([eps omega]) R``."""
    nu = np.asarray(nu, dtype=float)
    return d + eps * nu[:3], Rotation.from_rotvec(eps * nu[3:]).as_matrix() @ rot


def vee(skew):
    """Axial vector of a (nearly) skew-symmetric 3x3 matrix."""
    return 0.5 * np.array([skew[2, 1] - skew[1, 2], skew[0, 2] - skew[2, 0],
                           skew[1, 0] - skew[0, 1]])


class Points:
    """Positions of every body point of interest at one pose.

    :param b: base joints (6, 3); :param p: platform joints in {p} (6, 3).
    :param l_u: cylinder CoM distance from the base joint; :param l_l: rod CoM distance from the
        platform joint; :param p_com: platform CoM in {p} (3,).
    """

    def __init__(self, b, p, d, rot, l_u=0.0, l_l=0.0, p_com=(0.0, 0.0, 0.0)):
        self.r = p @ rot.T                       # R p_i, (6, 3)
        self.joint = self.r + d                  # platform joints in {b}
        self.a = self.joint - b                  # leg vectors
        self.length = np.linalg.norm(self.a, axis=1)
        self.n = self.a / self.length[:, None]
        self.cyl = b + l_u * self.n              # cylinder CoM
        self.rod = self.joint - l_l * self.n     # rod CoM
        self.r_com = rot @ np.asarray(p_com, dtype=float)
        self.com = d + self.r_com


def twist_jacobian(fun, d, rot, eps=EPS_TWIST):
    """Central-difference Jacobian of ``fun(d, R) -> array`` along the six unit twists.

    :returns: array of shape ``fun(...).shape + (6,)``.
    """
    cols = []
    for j in range(6):
        e = np.zeros(6)
        e[j] = 1.0
        plus = fun(*displace(d, rot, e, eps))
        minus = fun(*displace(d, rot, e, -eps))
        cols.append((plus - minus) / (2.0 * eps))
    return np.stack(cols, axis=-1)


def leg_angular_jacobian(b, p, d, rot, eps=EPS_TWIST):
    """``t_i`` (6, 3, 6): leg angular velocity ``n x n_dot`` per unit twist, by differences."""
    n = Points(b, p, d, rot).n
    n_dot = twist_jacobian(lambda dd, rr: Points(b, p, dd, rr).n, d, rot, eps)  # (6, 3, 6)
    return np.cross(n[:, :, None], n_dot, axis=1)


def d1(fun, t, h=H_TIME):
    """Five-point first derivative of ``fun`` at ``t``."""
    return (fun(t - 2 * h) - 8 * fun(t - h) + 8 * fun(t + h) - fun(t + 2 * h)) / (12 * h)


def d2(fun, t, h=H_TIME):
    """Five-point second derivative of ``fun`` at ``t``."""
    return (-fun(t - 2 * h) + 16 * fun(t - h) - 30 * fun(t) + 16 * fun(t + h)
            - fun(t + 2 * h)) / (12 * h * h)


class Trajectory:
    """A smooth analytic pose trajectory: home plus one sinusoid per axis.

    :param home: (6,) pose; :param amp: (6,) amplitudes [m, rad]; :param freq: (6,) [Hz];
        :param phase: (6,) [rad].
    """

    def __init__(self, home, amp, freq, phase):
        self.home = np.asarray(home, dtype=float)
        self.amp = np.asarray(amp, dtype=float)
        self.w = 2 * np.pi * np.asarray(freq, dtype=float)
        self.phase = np.asarray(phase, dtype=float)

    def pose(self, t):
        return self.home + self.amp * np.sin(self.w * t + self.phase)

    def rate(self, t):
        return self.amp * self.w * np.cos(self.w * t + self.phase)

    def accel(self, t):
        return -self.amp * self.w ** 2 * np.sin(self.w * t + self.phase)

    def dr(self, t):
        return pose_to_dr(self.pose(t))

    def omega(self, t):
        """Platform angular velocity ``vee(R_dot R^T)``, R_dot by a five-point stencil."""
        rot = self.dr(t)[1]
        r_dot = d1(lambda s: self.dr(s)[1], t)
        return vee(r_dot @ rot.T)

    def twist(self, t):
        """(v, omega): v analytic, omega from differences of R."""
        return np.concatenate([self.rate(t)[:3], self.omega(t)])

    def twist_dot(self, t):
        """(a, alpha): a analytic, alpha by differences of :meth:`omega`."""
        return np.concatenate([self.accel(t)[:3], d1(self.omega, t)])


class Bodies:
    """Mass properties in plain numbers (read from a Platform once, then independent)."""

    def __init__(self, platform):
        geo, body, legs = platform.geometry, platform.body, platform.legs
        self.b = np.array(geo.b_b_i, dtype=float)
        self.p = np.array(geo.p_p_i, dtype=float)
        self.m = float(body.mass)
        self.i_p = np.array(body.p_inertia, dtype=float)
        self.p_com = np.array(body.p_com, dtype=float)
        self.g_vec = np.array([0.0, 0.0, -float(platform.gravity)])
        self.m_u, self.l_u, self.i_u = legs.m_u, legs.l_u, legs.i_u
        self.m_l, self.l_l, self.i_l = legs.m_l, legs.l_l, legs.i_l

    def points(self, d, rot):
        return Points(self.b, self.p, d, rot, self.l_u, self.l_l, self.p_com)

    def jacobian(self, d, rot):
        """``J = dl/dnu`` (6, 6) by central differences of the leg lengths."""
        return twist_jacobian(lambda dd, rr: self.points(dd, rr).length, d, rot)


def platform_wrench(bod, traj, t):
    """Newton-Euler of the platform alone, written at the {p} origin: ``[F; tau_c + r_c x F]``.

    ``F = m (a_c - g)`` with ``a_c`` the second difference of the CoM position, and
    ``tau_c = I_b alpha + omega x I_b omega`` with ``I_b = R I_p R^T``.
    """
    d, rot = traj.dr(t)
    pts = bod.points(d, rot)
    a_c = d2(lambda s: bod.points(*traj.dr(s)).com, t)
    omega = traj.omega(t)
    alpha = d1(traj.omega, t)
    i_b = rot @ bod.i_p @ rot.T
    force = bod.m * (a_c - bod.g_vec)
    torque_c = i_b @ alpha + np.cross(omega, i_b @ omega)
    return np.concatenate([force, torque_c + np.cross(pts.r_com, force)])


class LegMotion:
    """Leg kinematics along a trajectory at time ``t``, all from differences of positions."""

    def __init__(self, bod, traj, t):
        def pts(s):
            return bod.points(*traj.dr(s))

        def leg_omega(s):
            return np.cross(pts(s).n, d1(lambda u: pts(u).n, s))

        d, rot = traj.dr(t)
        here = pts(t)
        self.length = here.length
        self.n = here.n
        self.l_dot = d1(lambda s: pts(s).length, t)
        self.l_ddot = d2(lambda s: pts(s).length, t)
        self.omega = leg_omega(t)                          # (6, 3)
        self.alpha = d1(leg_omega, t)                      # (6, 3)
        self.a_cyl = d2(lambda s: pts(s).cyl, t)           # (6, 3)
        self.a_rod = d2(lambda s: pts(s).rod, t)
        self.h_u = twist_jacobian(lambda dd, rr: bod.points(dd, rr).cyl, d, rot)  # (6, 3, 6)
        self.h_l = twist_jacobian(lambda dd, rr: bod.points(dd, rr).rod, d, rot)
        self.t = leg_angular_jacobian(bod.b, bod.p, d, rot)
        self.jac = bod.jacobian(d, rot)


def generalized_force_exact(bod, traj, t, legs=True):
    """D'Alembert generalized force ``Q`` (6,) conjugate to the twist, so that ``J^T f = Q``.

    ``Q = Q_platform + sum_i [m_u h_u^T (a_u - g) + m_l h_l^T (a_l - g)
    + t_i^T (i_u + i_l) alpha_i]``
    with each leg body a slender rod: inertia ``i (I - n n^T)`` about its CoM, angular velocity
    ``omega_i = n x n_dot`` (so ``dL/dt = i alpha_i`` with ``alpha_i`` perpendicular to n).
    """
    q = platform_wrench(bod, traj, t)
    if not legs:
        return q, None
    lm = LegMotion(bod, traj, t)
    g = bod.g_vec
    for i in range(6):
        q = q + bod.m_u * lm.h_u[i].T @ (lm.a_cyl[i] - g)
        q = q + bod.m_l * lm.h_l[i].T @ (lm.a_rod[i] - g)
        q = q + lm.t[i].T @ ((bod.i_u + bod.i_l) * lm.alpha[i])
    return q, lm


def paper_minus_exact_terms(bod, lm):
    """What eq. 13 leaves out, as a generalized force (6,): the rod's axial inertia, centripetal
    and Coriolis terms ``sum_i m_l [J_i^T (l_ddot_i - s_i |omega_i|^2) + 2 s_i l_dot_i t_i^T
    omega_i]`` with ``s_i = l_i - l_l`` (the rod CoM's distance from the base joint).
    """
    out = np.zeros(6)
    for i in range(6):
        s = lm.length[i] - bod.l_l
        out += bod.m_l * (lm.jac[i] * (lm.l_ddot[i] - s * lm.omega[i] @ lm.omega[i])
                          + 2.0 * s * lm.l_dot[i] * lm.t[i].T @ lm.omega[i])
    return out
