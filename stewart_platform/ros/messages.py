# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The one module that converts between ROS messages and the model's arrays.

Nodes call these functions and nothing else touches message fields. Every reader validates and
raises :class:`MessageError` (a ``ValueError``) naming the problem; the node counts the rejection,
logs it (throttled, :class:`RejectLog`), reports it on ``diagnostics`` and keeps its last safe
output.

Array topics are ``std_msgs/Float64MultiArray`` with labelled dimensions (``msg_docs/``):

=========================  ==================================  ===================================
topic                      ``layout.dim`` (label, size, stride) data
=========================  ==================================  ===================================
``leg_length_setpoint``    ``[('leg', 6, 6)]``                  leg lengths [m], legs A..F
``valve_command``          ``[('leg', 6, 6)]``                  normalised spool command in [-1, 1]
``leg_state``              ``[('leg', 6, 18), ('field', 3, 3)]`` row-major per leg: length [m],
                                                                velocity [m/s], blind-end P_c [Pa]
``leg_force_feedforward``  ``[('leg', 6, 12), ('field', 2, 2)]`` row-major per leg: force [N],
                                                                desired leg velocity [m/s]
=========================  ==================================  ===================================

``layout.data_offset`` must be 0. A message whose ``layout.dim`` is empty but whose data has the
right length is accepted (what ``ros2 topic pub`` gives without a layout); a non-empty layout must
match exactly.

Poses are ``geometry_msgs/PoseStamped`` in the frame {b} (``frame_id`` ``'stewart_base'`` by
default) and convert to the model's pose ``(x, y, z, roll, pitch, yaw)`` [m, rad] with
``R = Rz(yaw) Ry(pitch) Rx(roll)``. A quaternion within :data:`QUATERNION_TOLERANCE` of unit norm
is normalised; one farther off is rejected. Stamps on the wire are integer nanoseconds.

The pure helpers (:func:`pose_to_quaternion`, :func:`normalised_pose`, :func:`roundtrip_pose`)
use only :mod:`stewart_platform.rotations`, so a reference computation can reproduce a node's
arithmetic bit for bit; the message helpers need the ROS message packages.
"""

import math
import time

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from stewart_platform.conventions import BASE_FRAME, LEG_NAMES
from stewart_platform.errors import StewartError
from stewart_platform.ros.topics import FEEDFORWARD_DIMS, LEG_STATE_DIMS, LEG_VECTOR_DIMS
from stewart_platform.rotations import quaternion_from_rpy, quaternion_to_rpy

#: Largest accepted ``|norm(q) - 1|`` of an incoming quaternion (smaller deviations: normalised).
QUATERNION_TOLERANCE = 1e-3


OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE


class MessageError(StewartError, ValueError):
    """An incoming message is malformed (wrong length, layout, frame, non-finite, out of order).

    :param reason: a short key for counting on ``diagnostics`` (e.g. ``'layout'``, ``'frame'``).
    """

    def __init__(self, message, reason='malformed'):
        super().__init__(message)
        self.reason = reason


# -- Float64MultiArray ----------------------------------------------------------------------

def _shape(dims):
    return tuple(size for _, size, _ in dims)


def make_layout(msg, dims):
    """Fill ``msg.layout`` with ``dims`` = ``((label, size, stride), ...)``; returns ``msg``."""
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=stride)
                      for label, size, stride in dims]
    msg.layout.data_offset = 0
    return msg


def to_array_msg(values, dims, msg=None):
    """Build a ``Float64MultiArray`` of ``values`` with the layout ``dims``.

    :param values: array whose size is the product of the dims' sizes (row-major).
    :param dims: e.g. :data:`LEG_STATE_DIMS`.
    :param msg: a message to reuse (its layout is kept if already set); default a new one.
    :returns: the message.
    """
    arr = np.asarray(values, dtype=np.float64).reshape(-1)
    if arr.size != math.prod(_shape(dims)):
        raise MessageError(f'{arr.size} values do not fit the layout {dims}', 'length')
    if msg is None:
        msg = Float64MultiArray()
        make_layout(msg, dims)
    elif len(msg.layout.dim) != len(dims):
        make_layout(msg, dims)
    msg.data = arr.tolist()
    return msg


def from_array_msg(msg, dims, *, allow_nonfinite=False, allow_empty_layout=True):
    """Validate a ``Float64MultiArray`` against ``dims`` and return its data, shaped.

    :param msg: ``std_msgs/Float64MultiArray``.
    :param dims: expected layout, e.g. :data:`LEG_STATE_DIMS`.
    :param allow_nonfinite: keep NaN / inf (a per-leg sensor fault the consumer handles).
    :param allow_empty_layout: accept a message without ``layout.dim`` if the length is right.
    :returns: float64 array of shape ``tuple(size for each dim)``, e.g. (6, 3).
    :raises MessageError: reason ``'length'``, ``'layout'`` or ``'nonfinite'``.
    """
    shape = _shape(dims)
    n = math.prod(shape)
    data = msg.data
    if len(data) != n:
        raise MessageError(f'expected {n} values, got {len(data)}', 'length')
    layout = msg.layout
    if layout.data_offset != 0:
        raise MessageError(f'layout.data_offset = {layout.data_offset} must be 0', 'layout')
    got = layout.dim
    if got or not allow_empty_layout:
        if len(got) != len(dims) or any(
                (d.label, d.size, d.stride) != tuple(want) for d, want in zip(got, dims)):
            have = [(d.label, d.size, d.stride) for d in got]
            raise MessageError(f'layout {have} is not {list(dims)}', 'layout')
    arr = np.array(data, dtype=np.float64).reshape(shape)
    if not allow_nonfinite and not np.all(np.isfinite(arr)):
        idx = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        raise MessageError(f'non-finite value {arr[idx]!r} at index {idx}', 'nonfinite')
    return arr


def leg_vector_msg(values, msg=None):
    """``leg_length_setpoint`` / ``valve_command`` message of 6 values."""
    return to_array_msg(values, LEG_VECTOR_DIMS, msg)


def read_leg_vector(msg):
    """6 finite values (6,) of a ``leg_length_setpoint`` / ``valve_command`` message."""
    return from_array_msg(msg, LEG_VECTOR_DIMS)


def leg_state_msg(leg_state, msg=None):
    """``leg_state`` message of a (6, 3) array: length [m], velocity [m/s], P_c [Pa]."""
    return to_array_msg(leg_state, LEG_STATE_DIMS, msg)


def read_leg_state(msg, *, allow_nonfinite=False):
    """(6, 3) array of a ``leg_state`` message (NaN kept if ``allow_nonfinite``)."""
    return from_array_msg(msg, LEG_STATE_DIMS, allow_nonfinite=allow_nonfinite)


def feedforward_msg(force, leg_velocity, msg=None):
    """``leg_force_feedforward`` message: force (6,) [N] and desired leg velocity (6,) [m/s]."""
    return to_array_msg(np.column_stack([force, leg_velocity]), FEEDFORWARD_DIMS, msg)


def read_feedforward(msg):
    """(6, 2) array of a ``leg_force_feedforward`` message: [:, 0] force [N], [:, 1] [m/s]."""
    return from_array_msg(msg, FEEDFORWARD_DIMS)


# -- stamps ---------------------------------------------------------------------------------

def stamp_to_ns(stamp):
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_stamp(ns, msg=None):
    """``builtin_interfaces/Time`` of integer nanoseconds (>= 0)."""
    ns = int(ns)
    if ns < 0:
        raise MessageError(f'stamp {ns} ns is negative', 'stamp')
    msg = TimeMsg() if msg is None else msg
    msg.sec, msg.nanosec = divmod(ns, 1_000_000_000)
    return msg


# -- poses ----------------------------------------------------------------------------------

def pose_to_quaternion(pose):
    """Position (3,) [m] and unit quaternion (x, y, z, w) (4,) of a pose (6,) [m, rad]."""
    q = np.asarray(pose, dtype=np.float64)
    return q[:3].copy(), quaternion_from_rpy(q[3:])


def normalised_pose(position, quaternion, tolerance=QUATERNION_TOLERANCE):
    """Pose (6,) of a position and a quaternion normalised to unit norm (what subscribers use).

    :raises MessageError: reason ``'quaternion'`` if ``|norm - 1| > tolerance``.
    """
    quat = np.asarray(quaternion, dtype=np.float64)
    norm = math.sqrt(float(quat @ quat))
    if not abs(norm - 1.0) <= tolerance:
        raise MessageError(f'quaternion norm {norm:.6g} is not within {tolerance:g} of 1',
                           'quaternion')
    out = np.empty(6)
    out[:3] = position
    out[3:] = quaternion_to_rpy(quat)
    return out


def roundtrip_pose(pose):
    """Return the pose a subscriber decodes from :func:`pose_msg` of ``pose`` (bit for bit)."""
    pos, quat = pose_to_quaternion(pose)
    return normalised_pose(pos, quat)


def pose_msg(pose, stamp_ns, frame_id=BASE_FRAME, msg=None):
    """``PoseStamped`` of a pose (6,) [m, rad] at ``stamp_ns``."""
    pos, quat = pose_to_quaternion(pose)
    return pose_msg_from_quaternion(pos, quat, stamp_ns, frame_id, msg)


def pose_msg_from_quaternion(position, quaternion, stamp_ns, frame_id=BASE_FRAME, msg=None):
    """``PoseStamped`` of a position (3,) [m] and quaternion (x, y, z, w) at ``stamp_ns``."""
    msg = PoseStamped() if msg is None else msg
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = (float(v) for v in position)
    o.x, o.y, o.z, o.w = (float(v) for v in quaternion)
    return msg


def read_pose(msg, frame_id=BASE_FRAME, *, tolerance=QUATERNION_TOLERANCE):
    """Validate a ``PoseStamped`` and return ``(pose (6,) [m, rad], stamp_ns)``.

    :param frame_id: the required ``header.frame_id``.
    :param tolerance: largest ``|norm(q) - 1|`` accepted (then normalised).
    :raises MessageError: reason ``'frame'``, ``'nonfinite'`` or ``'quaternion'``.
    """
    if msg.header.frame_id != frame_id:
        raise MessageError(f'frame_id {msg.header.frame_id!r} is not {frame_id!r}', 'frame')
    p, o = msg.pose.position, msg.pose.orientation
    position = np.array([p.x, p.y, p.z], dtype=np.float64)
    quat = np.array([o.x, o.y, o.z, o.w], dtype=np.float64)
    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(quat))):
        raise MessageError(f'non-finite pose: position {position.tolist()}, orientation '
                           f'{quat.tolist()}', 'nonfinite')
    return normalised_pose(position, quat, tolerance), stamp_to_ns(msg.header.stamp)


# -- diagnostics ----------------------------------------------------------------------------

def _text(value):
    if isinstance(value, float):
        return f'{value:.6g}'
    if isinstance(value, np.ndarray):
        return '[' + ', '.join(f'{v:.6g}' for v in value.ravel()) + ']'
    return str(value)


def diagnostic_status(name, level, message, values=None, hardware_id=''):
    """One ``DiagnosticStatus``; ``values`` is a mapping shown as key/value text pairs."""
    st = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    st.values = [KeyValue(key=str(k), value=_text(v)) for k, v in (values or {}).items()]
    return st


def diagnostic_array(statuses, stamp_ns):
    """``DiagnosticArray`` of statuses, stamped with ``stamp_ns``."""
    msg = DiagnosticArray()
    ns_to_stamp(max(0, int(stamp_ns)), msg.header.stamp)
    msg.status = list(statuses)
    return msg


class RejectLog:
    """Counts rejected messages per reason, logs them throttled, summarises for diagnostics.

    :param logger: an rclpy logger (anything with ``warning(str)``).
    :param period_s: at most one log line per reason and topic in this wall-clock interval [s].
    """

    def __init__(self, logger, period_s=1.0):
        self._logger = logger
        self._period = float(period_s)
        self._last_log = {}
        self.counts = {}
        self.total = 0
        self.last = ''
        self.last_wall = -math.inf

    def recent(self, window_s, now=None):
        """Whether a message was rejected within the last ``window_s`` [s] (a present event,
        for diagnostics; older rejections are history: counted, not a fault).
        """
        now = time.monotonic() if now is None else now
        return now - self.last_wall < window_s

    def reject(self, topic, error):
        """Record a rejection of a message on ``topic`` (``error``: exception or text)."""
        reason = getattr(error, 'reason', 'malformed')
        key = (topic, reason)
        self.counts[key] = self.counts.get(key, 0) + 1
        self.total += 1
        self.last = f'{topic}: {error}'
        now = time.monotonic()
        self.last_wall = now
        if now - self._last_log.get(key, -math.inf) >= self._period:
            self._last_log[key] = now
            self._logger.warning(f'rejected {topic} ({reason}, {self.counts[key]} so far): '
                                 f'{error}')

    def values(self):
        """Return the counts as diagnostics key/values: ``rejected <topic> <reason>: n``."""
        out = {f'rejected {t} {r}': n for (t, r), n in sorted(self.counts.items())}
        if self.last:
            out['last rejection'] = self.last
        return out


# -- joint_states: the stamped companion of leg_state ----------------------------------------

#: Joint names of ``joint_states``: one prismatic joint per leg, A..F.
LEG_JOINT_NAMES = tuple(f'leg_{c}' for c in LEG_NAMES)


def joint_state_msg(leg_state, forces, stamp_ns, frame_id='', msg=None):
    """``sensor_msgs/JointState`` of a (6, 3) ``leg_state``: position = length [m], velocity
    [m/s], effort = leg force [N] (``forces`` (6,)), stamped ``stamp_ns``.
    """
    y = np.asarray(leg_state, dtype=np.float64)
    msg = JointState() if msg is None else msg
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    if list(msg.name) != list(LEG_JOINT_NAMES):
        msg.name = list(LEG_JOINT_NAMES)
    msg.position = y[:, 0].tolist()
    msg.velocity = y[:, 1].tolist()
    msg.effort = np.asarray(forces, dtype=np.float64).tolist()
    return msg


def read_joint_state(msg):
    """``(stamp_ns, leg_state (6, 3) with P_c NaN, effort (6,))`` of a ``joint_states``
    message; raises :class:`MessageError` for other joint names or lengths.
    """
    if list(msg.name) != list(LEG_JOINT_NAMES):
        raise MessageError(f'joint names {list(msg.name)} are not {list(LEG_JOINT_NAMES)}',
                           'names')
    if not (len(msg.position) == len(msg.velocity) == len(msg.effort) == 6):
        raise MessageError('joint_states needs 6 positions, velocities and efforts', 'length')
    y = np.full((6, 3), np.nan)
    y[:, 0] = msg.position
    y[:, 1] = msg.velocity
    return stamp_to_ns(msg.header.stamp), y, np.array(msg.effort, dtype=np.float64)
