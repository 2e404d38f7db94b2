# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Reading and writing rosbag2 bags with the ``rosbags`` library (no ROS install needed).

Reading (:func:`open_bag`): a bag directory (``metadata.yaml`` plus its storage files), or a
bare ``.mcap`` / ``.db3`` storage file. Messages are read through each storage file's **own**
connections, not through ``metadata.yaml``: rosbags' ``Reader.messages()`` matches the two by
their QoS profiles and silently yields nothing when they differ, which is the case for bags
written by rosbag2 itself (``test/fixtures/rosbag2/``). Message counts come from
``metadata.yaml`` when the bag has one.

Every problem is a :class:`BagError` with a one-line message naming the path or the topic (a
missing path, an empty directory, a truncated or corrupt file, a missing topic, an unknown
message type); nothing else escapes :meth:`Bag.messages`.

Decoding: :func:`decode` (any type the ROS 2 Jazzy typestore knows), and vectorised decoders for
the per-sample topics, one numpy view per group of equally long messages, checked against the
first message's layout: :func:`float64_arrays` (std_msgs/Float64MultiArray),
:func:`pose_arrays` (geometry_msgs/PoseStamped), :func:`clock_ns` (rosgraph_msgs/Clock).

Writing (:class:`BagWriter`): rosbag2 format version 9, storage ``mcap`` (the Jazzy default) or
``sqlite3``, with the message definitions, the RIHS01 type hashes and the publishers' offered
QoS profiles in ``metadata.yaml`` as rosbag2 writes them. The bytes written are CDR as it came
off the wire (the recorder subscribes with ``raw=True``) or as :func:`encode` serialises it.
"""

import math
import os
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stewart_platform.errors import StewartError
from stewart_platform.ros.topics import (CLOCK, FLOAT64_ARRAY, POSE_STAMPED,  # noqa: F401
                                         PROJECT_TOPICS, PROJECT_TYPES)

#: Storage plugins of :class:`BagWriter`, and the storage file suffix of each.
STORAGES = {'mcap': '.mcap', 'sqlite3': '.db3'}


_TYPESTORE = None


class BagError(StewartError, ValueError):
    """A bag cannot be read or written as asked; the message is one line naming the problem."""


class TopicTypeError(BagError):
    """A project topic recorded with another message type than the tools need."""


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


def _one_line(exc):
    text = ' '.join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + '...'


# -- QoS ------------------------------------------------------------------------------------

def _qos_time(ns):
    ns = int(ns)
    return (ns // 1_000_000_000, ns % 1_000_000_000)


def qos_profile(reliability='reliable', durability='volatile', history='keep_last', depth=10,
                deadline_ns=0, lifespan_ns=0, liveliness='automatic', lease_ns=0):
    """A rosbags ``Qos`` as rosbag2 stores offered QoS profiles (names as in rclpy's policies)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)
    return Qos(history=QosHistory[history.upper()], depth=int(depth),
               reliability=QosReliability[reliability.upper()],
               durability=QosDurability[durability.upper()],
               deadline=QosTime(*_qos_time(deadline_ns)),
               lifespan=QosTime(*_qos_time(lifespan_ns)),
               liveliness=QosLiveliness[liveliness.upper()],
               liveliness_lease_duration=QosTime(*_qos_time(lease_ns)),
               avoid_ros_namespace_conventions=False)


def qos_from_rclpy(profile):
    """A rosbags ``Qos`` from an rclpy ``QoSProfile`` (duck-typed: no rclpy import here).

    The policy enums of rclpy, rmw and rosbag2 share their numbering.
    """
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def value(policy):
        return int(getattr(policy, 'value', policy))

    def dur(d):
        return QosTime(*_qos_time(getattr(d, 'nanoseconds', 0) or 0))

    return Qos(history=QosHistory(value(profile.history)), depth=int(profile.depth),
               reliability=QosReliability(value(profile.reliability)),
               durability=QosDurability(value(profile.durability)),
               deadline=dur(profile.deadline), lifespan=dur(profile.lifespan),
               liveliness=QosLiveliness(value(profile.liveliness)),
               liveliness_lease_duration=dur(profile.liveliness_lease_duration),
               avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions))


# -- reading --------------------------------------------------------------------------------

@dataclass
class TopicInfo:
    """One topic of a bag.

    :param name: fully qualified topic name.
    :param msgtype: e.g. ``'std_msgs/msg/Float64MultiArray'``.
    :param count: messages stored (from ``metadata.yaml``; else the storage's own count).
    :param qos: offered QoS profiles (rosbags ``Qos``), as recorded.
    :param known: the typestore can decode ``msgtype``.
    """

    name: str
    msgtype: str
    count: int
    qos: list = field(default_factory=list)
    known: bool = True


class Bag:
    """An open rosbag2 bag (use :func:`open_bag`); a context manager.

    :ivar path: the path given.
    :ivar storage: ``'mcap'`` or ``'sqlite3'``.
    :ivar topics: ``{name: TopicInfo}`` in name order.
    :ivar start_ns: first message time [ns] (0 for an empty bag).
    :ivar end_ns: last message time [ns] (0 for an empty bag).
    :ivar message_count: total messages.
    """

    def __init__(self, path, reader):
        self.path = Path(path)
        self._reader = reader
        storage = reader.storage
        self._storages = list(getattr(storage, 'storages', [storage]))
        meta = getattr(storage, 'metadata', None)
        if meta is not None and getattr(meta, 'compression_mode', None) == 'message':
            raise BagError(f'bag {path}: per-message compression is not supported')
        first = self._storages[0] if self._storages else None
        self.storage = 'sqlite3' if type(first).__name__.lower().startswith('sqlite') else 'mcap'
        counts = {c.topic: c.msgcount for c in reader.connections}
        topics = {}
        for st in self._storages:
            for c in st.connections:
                info = topics.get(c.topic)
                if info is None:
                    qos = list(getattr(c.ext, 'offered_qos_profiles', []) or [])
                    topics[c.topic] = TopicInfo(c.topic, c.msgtype, 0, qos,
                                                known_type(c.msgtype))
                elif info.msgtype != c.msgtype:
                    raise BagError(f'bag {path}: topic {c.topic} has two types, '
                                   f'{info.msgtype} and {c.msgtype}')
                if c.topic not in counts:
                    topics[c.topic].count += int(c.msgcount or 0)
        for name, n in counts.items():
            if name in topics:
                topics[name].count = int(n)
        self.topics = dict(sorted(topics.items()))
        self.message_count = int(sum(t.count for t in self.topics.values()))
        if self.message_count:
            self.start_ns = int(reader.start_time)
            self.end_ns = int(reader.end_time)
        else:
            self.start_ns = self.end_ns = 0

    @property
    def duration_s(self):
        """Time from the first to the last message [s]."""
        return max(0, self.end_ns - self.start_ns) * 1e-9

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Close the storage files."""
        if self._reader is not None:
            try:
                self._reader.close()
            except Exception:     # noqa: BLE001 -- closing a broken file must not mask the error
                pass
            self._reader = None

    def resolve(self, name, namespace=''):
        """The bag's topic for ``name``: absolute as given, or relative in ``namespace``.

        A relative name without a namespace also matches one topic ``/<any ns>/<name>`` if it
        is the only one. A topic of :data:`PROJECT_TOPICS` must have its type there.

        :raises BagError: no such topic, several candidates, or a project topic of another
            type (an unknown one included).
        """
        if name.startswith('/'):
            if name in self.topics:
                return self._typed(name, name)
            raise BagError(f'bag {self.path}: no topic {name} (it has: {self._listing()})')
        ns = namespace.strip('/')
        full = f'/{ns}/{name}' if ns else f'/{name}'
        if full in self.topics:
            return self._typed(full, name)
        if not ns:
            matches = [t for t in self.topics if t.endswith('/' + name)]
            if len(matches) == 1:
                return self._typed(matches[0], name)
            if len(matches) > 1:
                raise BagError(f'bag {self.path}: {name} is ambiguous ({", ".join(matches)}); '
                               'give --namespace')
        raise BagError(f'bag {self.path}: no topic {full} (it has: {self._listing()})')

    def _typed(self, full, name):
        expected = PROJECT_TYPES.get(name)
        got = self.topics[full].msgtype
        if expected is not None and got != expected:
            known = '' if self.topics[full].known else ', a type this install does not know'
            raise TopicTypeError(f'bag {self.path}: {full} has type {got}{known}; the tools need '
                           f'{expected}')
        return full

    def _listing(self):
        return ', '.join(self.topics) or 'no topics'

    def require(self, names, namespace=''):
        """Resolve every name of ``names``; :class:`BagError` names all that are missing."""
        found, missing = {}, []
        for name in names:
            try:
                found[name] = self.resolve(name, namespace)
            except TopicTypeError:
                raise
            except BagError:
                missing.append(name)
        if missing:
            raise BagError(f'bag {self.path} has no {", ".join(missing)} topic'
                           f'{"s" if len(missing) > 1 else ""} (it has: {self._listing()})')
        return found

    def messages(self, topics=None, start_ns=None, stop_ns=None):
        """Yield ``(topic, msgtype, t_ns, data)`` in storage order (time order per file).

        :param topics: fully qualified names to read (default: all).
        :param start_ns: only messages at or after this time [ns].
        :param stop_ns: only messages before this time [ns].
        :raises BagError: the storage is truncated or corrupt.
        """
        wanted = None if topics is None else set(topics)
        try:
            for st in self._storages:
                conns = [c for c in st.connections if wanted is None or c.topic in wanted]
                if not conns:
                    continue
                for conn, t_ns, data in st.messages(conns, start_ns, stop_ns):
                    yield conn.topic, conn.msgtype, t_ns, data
        except BagError:
            raise
        except Exception as exc:    # noqa: BLE001 -- any storage failure is one BagError
            raise BagError(f'bag {self.path}: cannot read its messages '
                           f'(truncated or corrupt?): {_one_line(exc)}') from None

    def _storage_files(self):
        if self.path.is_file():
            return [self.path]
        return sorted(self.path.glob('*.mcap'))

    def read(self, topics):
        """All messages of ``topics`` (full names): ``{topic: (t_ns (N,) int64, [bytes])}``,
        each in log-time order.

        mcap storage is read through the files' chunk and message indexes, with numpy (several
        times faster than rosbags' reader, which walks every record of every chunk once per
        pass); sqlite3, an mcap file without indexes, or indexes that do not account for every
        message go through :meth:`messages`.
        """
        topics = list(topics)
        result = None
        if self.storage == 'mcap':
            try:
                result = {t: ([], []) for t in topics}
                for path in self._storage_files():
                    part = _mcap_file_messages(path, set(topics))
                    for t in topics:
                        result[t][0].extend(part[t][0])
                        result[t][1].extend(part[t][1])
                got = {t: sum(len(x) for x in result[t][0]) for t in topics}
                if any(got[t] != self.topics[t].count for t in topics):
                    result = None                # the indexes do not cover every message
            except (_NoFastPath, OSError, ValueError, IndexError):
                result = None
        out = {}
        if result is not None:
            for t in topics:
                times = np.concatenate(result[t][0]) if result[t][0] else np.zeros(0, np.int64)
                datas = result[t][1]
                if times.size > 1 and np.any(np.diff(times) < 0):
                    order = np.argsort(times, kind='stable')
                    times = times[order]
                    datas = [datas[i] for i in order.tolist()]
                out[t] = (times, datas)
            return out
        times = {t: [] for t in topics}
        datas = {t: [] for t in topics}
        for topic, _, t_ns, data in self.messages(topics):
            times[topic].append(t_ns)
            datas[topic].append(data)
        for t in topics:
            tt = np.asarray(times[t], dtype=np.int64)
            order = np.argsort(tt, kind='stable')
            out[t] = (tt[order], [datas[t][i] for i in order.tolist()])
        return out

    def raw(self, topic):
        """All messages of ``topic``: times (N,) int64 [ns] and a list of N ``bytes``
        (:meth:`read` of one topic)."""
        return self.read([topic])[topic]

    def decode(self, topic):
        """All messages of ``topic`` decoded (rosbags message objects); times (N,) [ns]."""
        info = self.topics[topic]
        if not info.known:
            raise BagError(f'bag {self.path}: unknown message type {info.msgtype} on {topic}')
        times, datas = self.raw(topic)
        return times, [decode(info.msgtype, d) for d in datas]


# -- fast reading of mcap storage ----------------------------------------------------------
_MCAP_MAGIC = b'\x89MCAP0\r\n'


class _NoFastPath(Exception):
    """The mcap file lacks what the fast path needs (summary, chunk and message indexes)."""


def _u64(buf, pos):
    return int.from_bytes(buf[pos:pos + 8], 'little')


def _u32(buf, pos):
    return int.from_bytes(buf[pos:pos + 4], 'little')


def _string(buf, pos):
    n = _u32(buf, pos)
    return buf[pos + 4:pos + 4 + n].decode(), pos + 4 + n


def _mcap_file_messages(path, topics):
    """``{topic: (log_ns list-like, [bytes])}`` of one mcap file, through its chunk and message
    indexes (the records of unwanted channels are never looked at).

    :raises _NoFastPath: no summary, no chunk index, no message indexes, or anything
        unexpected (the caller falls back to :meth:`Bag.messages`).
    """
    import mmap
    with open(path, 'rb') as fh:
        size = os.fstat(fh.fileno()).st_size
        if size < 8 + 29 + 8:
            raise _NoFastPath('too short')
        # mapped, not read: messages are sliced out of it (closed when the last view goes)
        data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    if data[:8] != _MCAP_MAGIC or data[-8:] != _MCAP_MAGIC:
        raise _NoFastPath('magic')
    footer = len(data) - 8 - 29
    if data[footer] != 0x02:
        raise _NoFastPath('footer')
    summary_start = _u64(data, footer + 9)
    if not summary_start:
        raise _NoFastPath('no summary')
    channels, chunks = {}, []
    pos = summary_start
    while pos < footer:
        op, length = data[pos], _u64(data, pos + 1)
        body = pos + 9
        if op == 0x04:                                          # Channel
            cid = int.from_bytes(data[body:body + 2], 'little')
            topic, _ = _string(data, body + 4)
            channels[cid] = topic
        elif op == 0x08:                                        # Chunk Index
            start = _u64(data, body + 16)
            map_len = _u32(data, body + 32)
            entries = np.frombuffer(data, dtype=np.uint8, count=map_len, offset=body + 36)
            entries = entries.reshape(-1, 10)
            cids = entries[:, :2].copy().view('<u2')[:, 0]
            offs = entries[:, 2:].copy().view('<u8')[:, 0]
            q = body + 36 + map_len + 8
            compression, q = _string(data, q)
            chunks.append((start, dict(zip(cids.tolist(), offs.tolist())), compression,
                           _u64(data, q), _u64(data, q + 8)))
        pos = body + length
    if not chunks:
        raise _NoFastPath('no chunk index')
    wanted = {cid: t for cid, t in channels.items() if t in topics}
    out = {t: ([], []) for t in topics}
    decompress = None
    for start, index, compression, csize, usize in chunks:
        if data[start] != 0x06:
            raise _NoFastPath('chunk offset')
        body = start + 9
        comp, q = _string(data, body + 28)
        rec_len = _u64(data, q)
        q += 8
        if comp:
            if decompress is None:
                try:
                    from rosbags.rosbag2.storage_mcap import decompress
                except ImportError:
                    raise _NoFastPath('compression') from None
            crc = _u32(data, body + 24)
            recs = decompress(data[q:q + rec_len], comp, _u64(data, body + 16), crc)
        else:
            recs = data[q:q + rec_len]
        arr = np.frombuffer(recs, dtype=np.uint8)
        for cid, topic in wanted.items():
            at = index.get(cid)
            if at is None:
                continue
            if data[at] != 0x07:
                raise _NoFastPath('message index')
            n_bytes = _u32(data, at + 11)
            entries = np.frombuffer(data, dtype='<u8', count=n_bytes // 8,
                                    offset=at + 15).reshape(-1, 2)
            if entries.shape[0] == 0:
                continue
            offs = entries[:, 1].astype(np.int64)
            if np.any(offs + 31 > arr.size) or np.any(arr[offs] != 0x05) or \
                    np.any(arr[offs + 9] + 256 * arr[offs + 10].astype(np.int64) != cid):
                raise _NoFastPath('message offsets')
            lengths = arr[offs[:, None] + np.arange(1, 9)].copy().view('<u8')[:, 0]
            ends = offs + 9 + lengths.astype(np.int64)
            if np.any(ends > arr.size):
                raise _NoFastPath('message length')
            out[topic][0].append(entries[:, 0].astype(np.int64))
            out[topic][1].extend([recs[a:b] for a, b in zip((offs + 31).tolist(),
                                                            ends.tolist())])
    return out


def open_bag(path):
    """Open the bag at ``path`` (a bag directory or a bare ``.mcap`` / ``.db3`` file).

    :returns: :class:`Bag` (close it, or use it as a context manager).
    :raises BagError: a missing path, an empty directory, a directory without a bag, an
        unreadable, truncated or corrupt bag.
    """
    from rosbags.rosbag2 import Reader
    p = Path(path)
    if not p.exists():
        raise BagError(f'bag {path}: no such file or directory')
    if p.is_dir():
        if not any(p.iterdir()):
            raise BagError(f'bag {path}: empty directory, not a bag')
        if not (p / 'metadata.yaml').exists():
            files = sorted(x for x in p.iterdir() if x.suffix in ('.mcap', '.db3'))
            if len(files) != 1:
                raise BagError(f'bag {path}: no metadata.yaml and '
                               f'{"no" if not files else len(files)} storage files '
                               '(.mcap, .db3): not a bag')
            p = files[0]
    elif p.suffix not in ('.mcap', '.db3'):
        raise BagError(f'bag {path}: not a bag directory, .mcap or .db3 file')
    reader = Reader(p)
    try:
        reader.open()
    except Exception as exc:    # noqa: BLE001 -- rosbags raises many kinds for a broken file
        raise BagError(f'bag {path}: cannot open it (truncated or corrupt?): '
                       f'{_one_line(exc)}') from None
    try:
        return Bag(path, reader)
    except BagError:
        reader.close()
        raise
    except Exception as exc:    # noqa: BLE001
        reader.close()
        raise BagError(f'bag {path}: cannot read it: {_one_line(exc)}') from None


def decode(msgtype, data):
    """Deserialise CDR ``data`` of ``msgtype`` with the Jazzy typestore."""
    if not known_type(msgtype):
        raise BagError(f'unknown message type {msgtype}')
    try:
        return typestore().deserialize_cdr(data, msgtype)
    except Exception as exc:    # noqa: BLE001
        raise BagError(f'a {msgtype} message does not decode: {_one_line(exc)}') from None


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


# -- encoders (synthetic bags, tests) -------------------------------------------------------

def array_message(values, dims):
    """CDR bytes of a Float64MultiArray of ``values`` with layout ``dims``
    (``((label, size, stride), ...)``, e.g. :data:`stewart_platform.ros.messages.LEG_STATE_DIMS`)."""
    ts = typestore()
    dim_t = ts.types['std_msgs/msg/MultiArrayDimension']
    layout = ts.types['std_msgs/msg/MultiArrayLayout'](
        dim=[dim_t(label=label, size=int(size), stride=int(stride)) for label, size, stride in dims],
        data_offset=0)
    msg = ts.types[FLOAT64_ARRAY](layout=layout,
                                  data=np.ascontiguousarray(values, dtype=np.float64).ravel())
    return encode(FLOAT64_ARRAY, msg)


def _time(ts, ns):
    ns = int(ns)
    return ts.types['builtin_interfaces/msg/Time'](sec=ns // 1_000_000_000,
                                                    nanosec=ns % 1_000_000_000)


def pose_message(stamp_ns, pose7, frame_id='stewart_base'):
    """CDR bytes of a PoseStamped: ``pose7`` = (x, y, z, qx, qy, qz, qw)."""
    ts = typestore()
    t = ts.types
    x, y, z, qx, qy, qz, qw = (float(v) for v in pose7)
    msg = t[POSE_STAMPED](
        header=t['std_msgs/msg/Header'](stamp=_time(ts, stamp_ns), frame_id=frame_id),
        pose=t['geometry_msgs/msg/Pose'](position=t['geometry_msgs/msg/Point'](x=x, y=y, z=z),
                                         orientation=t['geometry_msgs/msg/Quaternion'](
                                             x=qx, y=qy, z=qz, w=qw)))
    return encode(POSE_STAMPED, msg)


def clock_message(ns):
    """CDR bytes of a rosgraph_msgs/Clock at ``ns``."""
    ts = typestore()
    return encode(CLOCK, ts.types[CLOCK](clock=_time(ts, ns)))


# -- writing --------------------------------------------------------------------------------

def prepare_output(path, force=False):
    """Check that ``path`` may be written: absent, or removed with ``force``.

    :raises BagError: it exists and ``force`` is false.
    """
    p = Path(path)
    if p.exists() or p.is_symlink():
        if not force:
            raise BagError(f'{path} exists (use --force to replace it)')
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()
    if not p.parent.exists():
        raise BagError(f'{path}: its directory {p.parent} does not exist')
    return p


class BagWriter:
    """A rosbag2 bag being written (format version 9); a context manager.

    :param path: the bag directory to create (must not exist, unless ``force``).
    :param storage: ``'mcap'`` (default) or ``'sqlite3'``.
    :param force: replace an existing ``path``.

    ``metadata.yaml`` (and the mcap summary) are written by :meth:`close`: a bag is readable
    only once it is closed.
    """

    def __init__(self, path, storage='mcap', force=False):
        from rosbags.rosbag2 import StoragePlugin, Writer
        if storage not in STORAGES:
            raise BagError(f'storage {storage!r} is not one of {", ".join(STORAGES)}')
        self.path = prepare_output(path, force)
        self.storage = storage
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        self._writer = Writer(self.path, version=9, storage_plugin=plugin)
        self._writer.open()
        self.connections = {}
        self.counts = {}

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def add_topic(self, topic, msgtype, qos=None):
        """Add ``topic`` of ``msgtype``; returns its connection (for :meth:`write`).

        :param qos: offered QoS profiles: a list of rosbags ``Qos`` or rclpy ``QoSProfile``
            (default: one RELIABLE, KEEP_LAST 10, VOLATILE profile).
        :raises BagError: an unknown type or a topic added twice.
        """
        if not known_type(msgtype):
            raise BagError(f'topic {topic}: unknown message type {msgtype}')
        if topic in self.connections:
            raise BagError(f'topic {topic} added twice')
        from rosbags.interfaces import Qos
        profiles = [qos_profile()] if qos is None else \
            [q if isinstance(q, Qos) else qos_from_rclpy(q) for q in qos]
        ts = typestore()
        conn = self._writer.add_connection(topic, msgtype, typestore=ts,
                                           rihs01=ts.hash_rihs01(msgtype),
                                           offered_qos_profiles=profiles)
        self.connections[topic] = conn
        self.counts[topic] = 0
        return conn

    def write(self, topic, t_ns, data):
        """Write one message of ``topic`` (added before) at ``t_ns`` [ns]."""
        self._writer.write(self.connections[topic], int(t_ns), data)
        self.counts[topic] += 1

    def close(self):
        """Finish the storage file and write ``metadata.yaml``."""
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()


# -- info -----------------------------------------------------------------------------------

def info(bag):
    """``stewart bag info`` as a dict: path, storage, duration, start, counts, topics."""
    return {'path': str(bag.path), 'storage': bag.storage,
            'duration_s': bag.duration_s, 'start_ns': bag.start_ns, 'end_ns': bag.end_ns,
            'messages': bag.message_count,
            'topics': [{'name': t.name, 'type': t.msgtype, 'count': t.count,
                        'known_type': t.known,
                        'qos': [{'reliability': q.reliability.name.lower(),
                                 'durability': q.durability.name.lower(),
                                 'history': q.history.name.lower(), 'depth': q.depth}
                                for q in t.qos]}
                       for t in bag.topics.values()]}


def format_info(d):
    """Text lines of :func:`info`, in the manner of ``ros2 bag info``."""
    lines = [f'Files:             {d["path"]}',
             f'Storage id:        {d["storage"]}',
             f'Duration:          {d["duration_s"]:.3f} s',
             f'Start:             {d["start_ns"]} ns',
             f'End:               {d["end_ns"]} ns',
             f'Messages:          {d["messages"]}',
             'Topic information:']
    width = max((len(t['name']) for t in d['topics']), default=0)
    for t in d['topics']:
        qos = ', '.join(f'{q["reliability"]}/{q["durability"]}' for q in t['qos']) or '-'
        note = '' if t['known_type'] else '  (type not installed: cannot decode)'
        lines.append(f'  {t["name"]:<{width}}  {t["type"]:<36} {t["count"]:>9} msgs  '
                     f'QoS {qos}{note}')
    return lines
