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
from geometry_msgs.msg import AccelStamped, Point, PoseStamped, TwistStamped
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import ColorRGBA, Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

from stewart_platform.conventions import BASE_FRAME
from stewart_platform.errors import StewartError
from stewart_platform.ros import topics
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


def _clip(text, n=64):
    """``text`` cut to ``n`` characters for a message (a 20,000-character frame_id is garbage,
    not a log line).
    """
    text = str(text)
    return text if len(text) <= n else f'{text[:n]}... ({len(text)} characters)'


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
            have = [(_clip(d.label, 16), d.size, d.stride) for d in got[:4]]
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


def read_stamp(stamp):
    """Integer nanoseconds (>= 0) of an incoming ``builtin_interfaces/Time``.

    :raises MessageError: reason ``'stamp'``: a negative ``sec`` (a time before the epoch, or
        an unsigned value wrapped into the signed field) or ``nanosec`` not below 1e9 (not a
        normalised time).
    """
    if stamp.sec < 0 or stamp.nanosec >= 1_000_000_000:
        raise MessageError(f'stamp sec = {stamp.sec}, nanosec = {stamp.nanosec} is not a time '
                           '(sec >= 0, 0 <= nanosec < 1e9)', 'stamp')
    return stamp_to_ns(stamp)


def read_clock(msg):
    """Integer nanoseconds of a ``rosgraph_msgs/Clock`` (checked as :func:`read_stamp`)."""
    return read_stamp(msg.clock)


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
    :raises MessageError: reason ``'frame'``, ``'nonfinite'``, ``'quaternion'`` or ``'stamp'``.
    """
    if msg.header.frame_id != frame_id:
        raise MessageError(f'frame_id {_clip(msg.header.frame_id)!r} is not {frame_id!r}',
                           'frame')
    p, o = msg.pose.position, msg.pose.orientation
    position = np.array([p.x, p.y, p.z], dtype=np.float64)
    quat = np.array([o.x, o.y, o.z, o.w], dtype=np.float64)
    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(quat))):
        raise MessageError(f'non-finite pose: position {position.tolist()}, orientation '
                           f'{quat.tolist()}', 'nonfinite')
    return normalised_pose(position, quat, tolerance), read_stamp(msg.header.stamp)


# -- markers ------------------------------------------------------------------------------

#: Marker namespaces and ids of :func:`platform_markers` (id within its namespace).
MARKERS = {'base': 0, 'platform': 1, 'joints': 2, 'barrels': 3, 'rods': 4}


def _point(v):
    return Point(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def _marker(kind, name, stamp, frame_id, scale, rgba):
    m = Marker(type=kind, action=Marker.ADD, ns=name, id=MARKERS[name])
    m.header.stamp = stamp
    m.header.frame_id = frame_id
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = scale
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    m.frame_locked = False
    return m


def platform_markers(sc, leg_rgb, stamp_ns, frame_id=BASE_FRAME, leg_diameter_m=0.04):
    """``visualization_msgs/MarkerArray`` of a :class:`stewart_sim.scene.Scene`.

    Markers (namespace = name, one id each): ``base`` and ``platform`` (the joint hexagons,
    LINE_STRIP), ``joints`` (the twelve joints, SPHERE_LIST), ``barrels`` and ``rods`` (the six
    leg cylinders as thick LINE_LISTs with one colour per leg: RViz and Foxglove draw them as
    cylinders of ``scale.x`` width), all in ``frame_id``, stamped ``stamp_ns``.

    :param leg_rgb: colours (6, 3) in [0, 1] (:func:`stewart_sim.scene.leg_colours`).
    :param leg_diameter_m: drawn width of a rod [m]; a barrel is 1.6 times as wide.
    """
    stamp = ns_to_stamp(max(0, int(stamp_ns)))
    out = MarkerArray()
    for name, joints, rgba in (('base', sc.base_joints, (0.6, 0.6, 0.65, 1.0)),
                               ('platform', sc.platform_joints, (0.3, 0.5, 0.9, 1.0))):
        m = _marker(Marker.LINE_STRIP, name, stamp, frame_id, (0.02, 0.0, 0.0), rgba)
        m.points = [_point(v) for v in np.vstack([joints, joints[:1]])]
        out.markers.append(m)
    m = _marker(Marker.SPHERE_LIST, 'joints', stamp, frame_id, (0.05, 0.05, 0.05),
                (0.2, 0.2, 0.2, 1.0))
    m.points = [_point(v) for v in np.vstack([sc.base_joints, sc.platform_joints])]
    out.markers.append(m)
    for name, starts, ends, width, shade in (
            ('barrels', sc.base_joints, sc.barrel_end, 1.6 * leg_diameter_m, 0.8),
            ('rods', sc.platform_joints, sc.rod_end, leg_diameter_m, 1.0)):
        m = _marker(Marker.LINE_LIST, name, stamp, frame_id, (width, 0.0, 0.0),
                    (1.0, 1.0, 1.0, 1.0))
        for i in range(6):
            m.points += [_point(starts[i]), _point(ends[i])]
            rgb = [float(shade * c) for c in leg_rgb[i]]
            colour = ColorRGBA(r=rgb[0], g=rgb[1], b=rgb[2], a=1.0)
            m.colors += [colour, colour]
        out.markers.append(m)
    return out


# -- twists and accelerations (the pose's feed-forward topics) -----------------------------

def _vector3(v):
    return np.array([v.x, v.y, v.z], dtype=np.float64)


def _set_vector3(v, values):
    v.x, v.y, v.z = (float(a) for a in values)


def _read_pair(msg, frame_id, a, b, what):
    if msg.header.frame_id != frame_id:
        raise MessageError(f'frame_id {_clip(msg.header.frame_id)!r} is not {frame_id!r}',
                           'frame')
    out = np.concatenate([_vector3(a), _vector3(b)])
    if not np.all(np.isfinite(out)):
        raise MessageError(f'non-finite {what} {out.tolist()}', 'nonfinite')
    return out, read_stamp(msg.header.stamp)


def read_twist(msg, frame_id=BASE_FRAME):
    """``(twist (6,) = (v [m/s], omega [rad/s]) in {b}, stamp_ns)`` of a ``TwistStamped``.

    :raises MessageError: reason ``'frame'`` or ``'nonfinite'``.
    """
    return _read_pair(msg, frame_id, msg.twist.linear, msg.twist.angular, 'twist')


def read_accel(msg, frame_id=BASE_FRAME):
    """``(twist_dot (6,) = (v_dot [m/s^2], omega_dot [rad/s^2]) in {b}, stamp_ns)`` of an
    ``AccelStamped``.

    :raises MessageError: reason ``'frame'`` or ``'nonfinite'``.
    """
    return _read_pair(msg, frame_id, msg.accel.linear, msg.accel.angular, 'acceleration')


def twist_msg(twist, stamp_ns, frame_id=BASE_FRAME, msg=None):
    """``TwistStamped`` of a twist (6,) (v, omega) [m/s, rad/s] at ``stamp_ns``."""
    msg = TwistStamped() if msg is None else msg
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    _set_vector3(msg.twist.linear, twist[:3])
    _set_vector3(msg.twist.angular, twist[3:])
    return msg


def accel_msg(twist_dot, stamp_ns, frame_id=BASE_FRAME, msg=None):
    """``AccelStamped`` of (v_dot, omega_dot) (6,) [m/s^2, rad/s^2] at ``stamp_ns``."""
    msg = AccelStamped() if msg is None else msg
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    _set_vector3(msg.accel.linear, twist_dot[:3])
    _set_vector3(msg.accel.angular, twist_dot[3:])
    return msg


# -- vehicle motion (the cueing node's input) ------------------------------------------------

def read_imu(msg, frame_ids):
    """``(specific force (3,) [m/s^2], angular velocity (3,) [rad/s], stamp_ns)`` of a
    ``sensor_msgs/Imu`` in one of ``frame_ids`` (the rider's head frame, x forward, y left,
    z up: at rest the specific force is (0, 0, +g)).

    :raises MessageError: reason ``'frame'`` (an empty or unknown frame), ``'missing'`` (a
        covariance of -1: the field is not provided) or ``'nonfinite'``.
    """
    frame = msg.header.frame_id
    if not frame or (frame_ids and frame not in frame_ids):
        raise MessageError(f'frame_id {_clip(frame)!r} is not one of {sorted(frame_ids)} '
                           "(the rider's head frame: x forward, y left, z up)", 'frame')
    if msg.linear_acceleration_covariance[0] == -1.0 or \
            msg.angular_velocity_covariance[0] == -1.0:
        raise MessageError('linear_acceleration or angular_velocity not provided '
                           '(covariance[0] = -1)', 'missing')
    f = _vector3(msg.linear_acceleration)
    w = _vector3(msg.angular_velocity)
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(w))):
        raise MessageError(f'non-finite vehicle motion: specific force {f.tolist()}, angular '
                           f'velocity {w.tolist()}', 'nonfinite')
    return f, w, read_stamp(msg.header.stamp)


def imu_msg(specific_force, angular_velocity, stamp_ns, frame_id, msg=None):
    """``sensor_msgs/Imu`` of a specific force (3,) [m/s^2] and angular velocity (3,)
    [rad/s]; orientation not provided (covariance[0] = -1).
    """
    msg = Imu() if msg is None else msg
    ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id = frame_id
    _set_vector3(msg.linear_acceleration, specific_force)
    _set_vector3(msg.angular_velocity, angular_velocity)
    msg.orientation.w = 1.0
    msg.orientation_covariance[0] = -1.0
    return msg


def read_odometry(msg, frame_ids):
    """``(position (3,) [m], quaternion (x, y, z, w) (4,), velocity (3,) [m/s], angular
    velocity (3,) [rad/s], stamp_ns)`` of a ``nav_msgs/Odometry``: the pose of the vehicle's
    ``child_frame_id`` in ``header.frame_id``, its twist in ``child_frame_id`` (REP 105), which
    must be one of ``frame_ids``.

    :raises MessageError: reason ``'frame'``, ``'quaternion'`` or ``'nonfinite'``.
    """
    child = msg.child_frame_id
    if not child or (frame_ids and child not in frame_ids) or not msg.header.frame_id:
        raise MessageError(f'child_frame_id {_clip(child)!r} (in {_clip(msg.header.frame_id)!r}) '
                           'is not one of '
                           f'{sorted(frame_ids)}', 'frame')
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    pos = np.array([p.x, p.y, p.z], dtype=np.float64)
    quat = np.array([o.x, o.y, o.z, o.w], dtype=np.float64)
    v = _vector3(msg.twist.twist.linear)
    w = _vector3(msg.twist.twist.angular)
    if not all(np.all(np.isfinite(a)) for a in (pos, quat, v, w)):
        raise MessageError('non-finite odometry', 'nonfinite')
    norm = math.sqrt(float(quat @ quat))
    if not abs(norm - 1.0) <= 0.01:
        raise MessageError(f'quaternion norm {norm:.6g} is not within 0.01 of 1', 'quaternion')
    return pos, quat / norm, v, w, read_stamp(msg.header.stamp)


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

#: Joint names of ``joint_states``: one prismatic joint per leg, A..F (written once, in
#: :mod:`stewart_platform.ros.topics`).
LEG_JOINT_NAMES = topics.LEG_JOINT_NAMES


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
