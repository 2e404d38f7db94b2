# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""CDR decoding and encoding of the project's messages with the ``rosbags`` typestore.

:func:`decode` and :func:`encode` handle any type the ROS 2 Jazzy typestore knows; the
vectorised decoders read the per-sample topics in bulk, one numpy view per group of equally long
messages, checked against the first message's layout: :func:`float64_arrays`
(std_msgs/Float64MultiArray), :func:`pose_arrays` (geometry_msgs/PoseStamped), :func:`clock_ns`
(rosgraph_msgs/Clock), :func:`joint_state_arrays` (sensor_msgs/JointState). The encoders build
single messages (synthetic bags, tests).
"""

import math

import numpy as np

from stewart_platform.app.argtypes import one_line
from stewart_platform.app.bag import BagError
from stewart_platform.conventions import BASE_FRAME
from stewart_platform.ros.topics import (
    CLOCK,
    FLOAT64_ARRAY,
    JOINT_STATE,
    LEG_JOINT_NAMES,
    POSE_STAMPED,
)

_TYPESTORE = None


def typestore():
    """The ROS 2 Jazzy typestore of ``rosbags`` (made once)."""
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import Stores, get_typestore
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def known_type(msgtype):
    """Whether the typestore can (de)serialise ``msgtype`` (e.g. ``'std_msgs/msg/String'``)."""
    return msgtype in typestore().types


def decode(msgtype, data):
    """Deserialise CDR ``data`` of ``msgtype`` with the Jazzy typestore."""
    if not known_type(msgtype):
        raise BagError(f'unknown message type {msgtype}')
    try:
        return typestore().deserialize_cdr(data, msgtype)
    except Exception as exc:    # noqa: BLE001
        raise BagError(f'a {msgtype} message does not decode: {one_line(exc, 200)}') from None


def encode(msgtype, msg):
    """Serialise a rosbags message object of ``msgtype`` to CDR bytes."""
    return bytes(typestore().serialize_cdr(msg, msgtype))


# -- vectorised decoders --------------------------------------------------------------------

def _align(pos, n):
    """CDR alignment: offsets count from the end of the 4-byte encapsulation header."""
    return 4 + (-(-(pos - 4) // n)) * n


def _array_prefix(msg):
    """(mask of the layout bytes that carry data, start of the data) of a Float64MultiArray.

    The mask covers everything up to and including the data length, except alignment padding
    (Fast CDR leaves padding uninitialised: it differs between messages of one layout).
    """
    spans = [(0, 8)]                                 # encapsulation header, dim count
    pos = 8
    for d in msg.layout.dim:
        pos = _align(pos, 4)
        end = pos + 4 + len(d.label.encode()) + 1
        spans.append((pos, end))
        pos = _align(end, 4)
        spans.append((pos, pos + 8))                 # size, stride
        pos += 8
    pos = _align(pos, 4)
    spans.append((pos, pos + 8))                     # data_offset, data length
    pos += 8
    mask = np.zeros(pos, dtype=bool)
    for a, b in spans:
        mask[a:b] = True
    return mask, _align(pos, 8)


def _groups(datas):
    by_len = {}
    for i, d in enumerate(datas):
        by_len.setdefault(len(d), []).append(i)
    return by_len


def _stack(datas, idx, size):
    return np.frombuffer(b''.join(datas[i] for i in idx), dtype=np.uint8).reshape(len(idx), size)


def float64_arrays(datas, shape=None, topic='messages'):
    """Decode std_msgs/Float64MultiArray messages into one array.

    :param datas: N CDR messages (``bytes``).
    :param shape: the expected shape of each message's data, e.g. ``(6, 3)`` (default: the
        first message's layout sizes, or its data length without a layout).
    :param topic: name used in errors.
    :returns: ``(values (N, *shape) float64, dims)``, ``dims`` the first message's layout
        ``[(label, size, stride), ...]``.
    :raises BagError: a message with a different layout or length, or one that does not decode.
    """
    if not datas:
        return np.zeros((0,) + tuple(shape or (0,))), []
    first = decode(FLOAT64_ARRAY, datas[0])
    dims = [(d.label, int(d.size), int(d.stride)) for d in first.layout.dim]
    if shape is None:
        shape = tuple(s for _, s, _ in dims) if dims else (len(first.data),)
    shape = tuple(int(s) for s in shape)
    n = math.prod(shape)
    if len(first.data) != n:
        raise BagError(f'{topic}: {len(first.data)} values, expected {n} {shape}')
    mask, data_start = _array_prefix(first)
    size = data_start + 8 * n
    ref = np.frombuffer(bytes(datas[0][:mask.size]), dtype=np.uint8)[mask]
    out = np.empty((len(datas), n))
    for length, idx in _groups(datas).items():
        if length != size:
            raise BagError(f'{topic}: message {idx[0]} is {length} bytes, not the {size} of '
                           f'{n} values in the layout of the first')
        block = _stack(datas, idx, size)
        bad = np.flatnonzero(np.any(block[:, :mask.size][:, mask] != ref, axis=1))
        if bad.size:
            raise BagError(f'{topic}: message {idx[bad[0]]} has another layout than the first')
        out[idx] = np.ascontiguousarray(block[:, data_start:]).view('<f8')
    return out.reshape((len(datas),) + shape), dims


def pose_arrays(datas, topic='messages'):
    """Decode geometry_msgs/PoseStamped messages.

    :returns: ``(stamp_ns (N,) int64, pose (N, 7) [x, y, z, qx, qy, qz, qw] [m], frame_ids)``
        with ``frame_ids`` the set of frames seen.
    """
    stamps = np.zeros(len(datas), dtype=np.int64)
    poses = np.zeros((len(datas), 7))
    frames = set()
    for length, idx in _groups(datas).items():
        first = decode(POSE_STAMPED, datas[idx[0]])
        frame = first.header.frame_id
        str_end = 16 + len(frame.encode()) + 1
        if length != _align(str_end, 8) + 56:
            for i in idx:                       # unusual encoding: decode one by one
                m = decode(POSE_STAMPED, datas[i])
                stamps[i] = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
                p, q = m.pose.position, m.pose.orientation
                poses[i] = (p.x, p.y, p.z, q.x, q.y, q.z, q.w)
                frames.add(m.header.frame_id)
            continue
        block = _stack(datas, idx, length)
        ref = np.frombuffer(bytes(datas[idx[0]][12:str_end]), dtype=np.uint8)
        same = np.all(block[:, 12:str_end] == ref, axis=1)
        for i in np.flatnonzero(~same):
            frames.add(decode(POSE_STAMPED, datas[idx[i]]).header.frame_id)
        frames.add(frame)
        sec = np.ascontiguousarray(block[:, 4:8]).view('<i4')[:, 0].astype(np.int64)
        nsec = np.ascontiguousarray(block[:, 8:12]).view('<u4')[:, 0].astype(np.int64)
        stamps[idx] = sec * 1_000_000_000 + nsec
        poses[idx] = np.ascontiguousarray(block[:, length - 56:]).view('<f8')
    return stamps, poses, frames


def clock_ns(datas):
    """Decode rosgraph_msgs/Clock messages: (N,) int64 [ns]."""
    out = np.zeros(len(datas), dtype=np.int64)
    for length, idx in _groups(datas).items():
        if length != 12:
            for i in idx:
                c = decode(CLOCK, datas[i]).clock
                out[i] = c.sec * 1_000_000_000 + c.nanosec
            continue
        block = _stack(datas, idx, 12)
        sec = np.ascontiguousarray(block[:, 4:8]).view('<i4')[:, 0].astype(np.int64)
        nsec = np.ascontiguousarray(block[:, 8:12]).view('<u4')[:, 0].astype(np.int64)
        out[idx] = sec * 1_000_000_000 + nsec
    return out


def _joint_state_layout(msg):
    """(mask of the bytes that must equal the first message's, offsets of position, velocity
    and effort data, size) of a JointState with the frame, names and sequence lengths of
    ``msg`` (padding left out of the mask, as in :func:`_array_prefix`).
    """
    spans = []
    pos = 12                                        # encapsulation header, stamp
    pos_f = pos + 4 + len(msg.header.frame_id.encode()) + 1
    spans.append((pos, pos_f))
    pos = _align(pos_f, 4)
    spans.append((pos, pos + 4))                    # name count
    pos += 4
    for name in msg.name:
        pos = _align(pos, 4)
        end = pos + 4 + len(name.encode()) + 1
        spans.append((pos, end))
        pos = end
    starts = []
    for seq in (msg.position, msg.velocity, msg.effort):
        pos = _align(pos, 4)
        spans.append((pos, pos + 4))                # sequence length
        pos += 4
        if len(seq):
            pos = _align(pos, 8)
        starts.append(pos)
        pos += 8 * len(seq)
    mask = np.zeros(pos, dtype=bool)
    for a, b in spans:
        mask[a:b] = True
    return mask, starts, pos


def joint_state_arrays(datas, topic='joint_states'):
    """Decode sensor_msgs/JointState messages of the legs (:data:`LEG_JOINT_NAMES`).

    :returns: ``(stamp_ns (N,) int64, position (N, 6) [m], velocity (N, 6) [m/s], effort
        (N, 6) [N])``.
    :raises BagError: a message with other joint names, or without 6 positions, velocities and
        efforts; one that does not decode.
    """
    n = len(datas)
    stamps = np.zeros(n, dtype=np.int64)
    arrays = [np.zeros((n, 6)) for _ in range(3)]

    def check(m, i):
        if list(m.name) != list(LEG_JOINT_NAMES):
            raise BagError(f'{topic}: message {i} has the joints {list(m.name)}, not '
                           f'{list(LEG_JOINT_NAMES)}')
        if not (len(m.position) == len(m.velocity) == len(m.effort) == 6):
            raise BagError(f'{topic}: message {i} needs 6 positions, velocities and efforts')

    def one(i):
        m = decode(JOINT_STATE, datas[i])
        check(m, i)
        stamps[i] = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        for a, v in zip(arrays, (m.position, m.velocity, m.effort)):
            a[i] = v

    for length, idx in _groups(datas).items():
        first = decode(JOINT_STATE, datas[idx[0]])
        check(first, idx[0])
        mask, starts, size = _joint_state_layout(first)
        if length != size:
            for i in idx:
                one(i)
            continue
        block = _stack(datas, idx, size)
        ref = block[0][mask]
        same = np.all(block[:, mask] == ref, axis=1)
        for i in np.flatnonzero(~same):                # another frame or names: one by one
            one(idx[i])
        ok = np.asarray(idx)[same]
        b = block[same]
        sec = np.ascontiguousarray(b[:, 4:8]).view('<i4')[:, 0].astype(np.int64)
        nsec = np.ascontiguousarray(b[:, 8:12]).view('<u4')[:, 0].astype(np.int64)
        stamps[ok] = sec * 1_000_000_000 + nsec
        for a, s in zip(arrays, starts):
            a[ok] = np.ascontiguousarray(b[:, s:s + 48]).view('<f8')
    return (stamps, *arrays)


# -- encoders (synthetic bags, tests) -------------------------------------------------------

def array_message(values, dims):
    """CDR bytes of a Float64MultiArray of ``values`` with layout ``dims``
    (``((label, size, stride), ...)``, e.g. :data:`stewart_platform.ros.messages.LEG_STATE_DIMS`).
    """
    ts = typestore()
    dim_t = ts.types['std_msgs/msg/MultiArrayDimension']
    layout = ts.types['std_msgs/msg/MultiArrayLayout'](
        dim=[dim_t(label=label, size=int(size), stride=int(stride))
             for label, size, stride in dims],
        data_offset=0)
    msg = ts.types[FLOAT64_ARRAY](layout=layout,
                                  data=np.ascontiguousarray(values, dtype=np.float64).ravel())
    return encode(FLOAT64_ARRAY, msg)


def time_message(ts, ns):
    """A builtin_interfaces/Time of the typestore ``ts`` at ``ns`` nanoseconds."""
    ns = int(ns)
    return ts.types['builtin_interfaces/msg/Time'](sec=ns // 1_000_000_000,
                                                    nanosec=ns % 1_000_000_000)


def pose_message(stamp_ns, pose7, frame_id=BASE_FRAME):
    """CDR bytes of a PoseStamped: ``pose7`` = (x, y, z, qx, qy, qz, qw)."""
    ts = typestore()
    t = ts.types
    x, y, z, qx, qy, qz, qw = (float(v) for v in pose7)
    msg = t[POSE_STAMPED](
        header=t['std_msgs/msg/Header'](stamp=time_message(ts, stamp_ns), frame_id=frame_id),
        pose=t['geometry_msgs/msg/Pose'](position=t['geometry_msgs/msg/Point'](x=x, y=y, z=z),
                                         orientation=t['geometry_msgs/msg/Quaternion'](
                                             x=qx, y=qy, z=qz, w=qw)))
    return encode(POSE_STAMPED, msg)


def joint_state_message(stamp_ns, position, velocity, effort, frame_id=''):
    """CDR bytes of the legs' JointState (:data:`LEG_JOINT_NAMES`): position = lengths [m],
    velocity [m/s], effort = leg forces [N], each (6,).
    """
    ts = typestore()
    t = ts.types

    def f64(v):
        return np.ascontiguousarray(v, dtype=np.float64).reshape(6)

    msg = t[JOINT_STATE](
        header=t['std_msgs/msg/Header'](stamp=time_message(ts, stamp_ns), frame_id=frame_id),
        name=list(LEG_JOINT_NAMES), position=f64(position), velocity=f64(velocity),
        effort=f64(effort))
    return encode(JOINT_STATE, msg)


def clock_message(ns):
    """CDR bytes of a rosgraph_msgs/Clock at ``ns``."""
    ts = typestore()
    return encode(CLOCK, ts.types[CLOCK](clock=time_message(ts, ns)))
