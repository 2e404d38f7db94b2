# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Rotations, written once: roll-pitch-yaw, rotation matrices and quaternions.

Conventions: roll-pitch-yaw are REP 103 fixed axes X-Y-Z, ``R = Rz(yaw) Ry(pitch) Rx(roll)``
(``scipy.spatial.transform.Rotation.from_euler('xyz', rpy)``); quaternions are
``(x, y, z, w)`` as in geometry_msgs, Hamilton products. Every function takes one value or a
stack of N (a leading axis) and returns the same.

A pose ``(x, y, z, roll, pitch, yaw)`` (6,) and a pose7 ``(x, y, z, qx, qy, qz, qw)`` (7,)
convert with :func:`pose7_of_poses` and :func:`poses_of_pose7`.
"""

import math

import numpy as np

from stewart_platform import kernels


def _stack(values, width, name):
    arr = np.asarray(values, dtype=np.float64)
    if arr.shape[-1:] != (width,):
        raise ValueError(f'{name} must have shape ({width},) or (N, {width}), got {arr.shape}')
    return arr


def rotation_matrix(rpy):
    """``b_R_p`` of roll-pitch-yaw angles, (3,) -> (3, 3) or (N, 3) -> (N, 3, 3) [rad]."""
    arr = _stack(rpy, 3, 'rpy')
    flat = arr.reshape(-1, 3)
    out = np.empty((flat.shape[0], 3, 3))
    for n in range(flat.shape[0]):
        kernels.rpy_to_matrix(flat[n, 0], flat[n, 1], flat[n, 2], out[n])
    return out.reshape(arr.shape[:-1] + (3, 3))


def matrix_to_rpy(rot):
    """Roll-pitch-yaw of rotation matrices, (3, 3) -> (3,) or (N, 3, 3) -> (N, 3) [rad].

    Pitch is in [-pi/2, pi/2]; roll and yaw in (-pi, pi].
    """
    arr = np.asarray(rot, dtype=np.float64)
    flat = arr.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 3))
    for n in range(flat.shape[0]):
        kernels.matrix_to_rpy(flat[n], out[n])
    return out.reshape(arr.shape[:-2] + (3,))


def quaternion_from_rpy(rpy):
    """Unit quaternion (x, y, z, w) of roll-pitch-yaw [rad]: (3,) -> (4,) or (N, 3) -> (N, 4)."""
    arr = _stack(rpy, 3, 'rpy')
    half = 0.5 * arr
    c, s = np.cos(half), np.sin(half)
    cr, cp, cy = c[..., 0], c[..., 1], c[..., 2]
    sr, sp, sy = s[..., 0], s[..., 1], s[..., 2]
    return np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], axis=-1)


def quaternion_to_matrix(quat):
    """Rotation matrix of unit quaternions (x, y, z, w): (4,) -> (3, 3) or (N, 4) -> (N, 3, 3).

    The quaternion is used as given (not normalised).
    """
    q = _stack(quat, 4, 'quaternion')
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [[1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
            [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
            [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)]]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def quaternion_to_rpy(quat):
    """Roll-pitch-yaw [rad] of quaternions (x, y, z, w), normalised first: (4,) -> (3,), (N, 4).

    The same formulas as :func:`matrix_to_rpy` of :func:`quaternion_to_matrix`.
    """
    q = _stack(quat, 4, 'quaternion')
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r00 = 1.0 - 2.0 * (y * y + z * z)
    r10 = 2.0 * (x * y + z * w)
    r20 = 2.0 * (x * z - y * w)
    r21 = 2.0 * (y * z + x * w)
    r22 = 1.0 - 2.0 * (x * x + y * y)
    return np.stack([np.arctan2(r21, r22), np.arctan2(-r20, np.sqrt(r00 * r00 + r10 * r10)),
                     np.arctan2(r10, r00)], axis=-1)


def pose7_of_poses(poses):
    """Poses (6,) or (N, 6) ``(x, y, z, roll, pitch, yaw)`` -> (7,) or (N, 7) ``(x, y, z, qx,
    qy, qz, qw)``.
    """
    p = _stack(poses, 6, 'pose')
    return np.concatenate([p[..., :3], quaternion_from_rpy(p[..., 3:6])], axis=-1)


def poses_of_pose7(pose7):
    """Pose7s (7,) or (N, 7) -> poses (6,) or (N, 6) (quaternions normalised)."""
    p = _stack(pose7, 7, 'pose7')
    return np.concatenate([p[..., :3], quaternion_to_rpy(p[..., 3:7])], axis=-1)


def wrap_angle(angle):
    """Angles [rad] wrapped to [-pi, pi) (a scalar or an array)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi if np.ndim(angle) else \
        (float(angle) + math.pi) % (2.0 * math.pi) - math.pi


def quaternion_multiply(a, b):
    """Hamilton product ``a b`` of quaternions (x, y, z, w), (4,)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def quaternion_exp(phi):
    """Unit quaternion (x, y, z, w) of the rotation vector ``phi`` (3,) [rad]."""
    angle = float(np.linalg.norm(phi))
    if angle < 1e-12:
        return np.array([0.5 * phi[0], 0.5 * phi[1], 0.5 * phi[2], 1.0])
    axis = np.asarray(phi) / angle
    return np.concatenate([math.sin(0.5 * angle) * axis, [math.cos(0.5 * angle)]])
