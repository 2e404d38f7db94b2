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

mcap storage files are read through their chunk and message indexes
(:mod:`stewart_platform.app.bag.mcap_index`); decoding and encoding of the messages is
:mod:`stewart_platform.app.bag.cdr` (re-exported here: :func:`decode`, :func:`float64_arrays`,
:func:`pose_arrays`, :func:`clock_ns`, ...).

Writing (:class:`BagWriter`): rosbag2 format version 9, storage ``mcap`` (the Jazzy default) or
``sqlite3``, with the message definitions, the RIHS01 type hashes and the publishers' offered
QoS profiles in ``metadata.yaml`` as rosbag2 writes them. The bytes written are CDR as it came
off the wire (the recorder subscribes with ``raw=True``) or as :func:`encode` serialises it.
"""

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stewart_platform.app.argtypes import one_line
from stewart_platform.app.bag import BagError, TopicTypeError, mcap_index  # noqa: F401 (the module's API)
from stewart_platform.app.bag.cdr import (  # noqa: F401
    array_message,
    clock_message,
    clock_ns,
    decode,
    encode,
    float64_arrays,
    known_type,
    pose_arrays,
    pose_message,
    typestore,
)
from stewart_platform.ros.topics import (  # noqa: F401
    CLOCK,
    FLOAT64_ARRAY,
    POSE_STAMPED,
    PROJECT_TOPICS,
    PROJECT_TYPES,
)

#: Storage plugins of :class:`BagWriter`, and the storage file suffix of each.
STORAGES = {'mcap': '.mcap', 'sqlite3': '.db3'}


# -- QoS ------------------------------------------------------------------------------------

def _qos_time(ns):
    ns = int(ns)
    return (ns // 1_000_000_000, ns % 1_000_000_000)


def qos_profile(reliability='reliable', durability='volatile', history='keep_last', depth=10,
                deadline_ns=0, lifespan_ns=0, liveliness='automatic', lease_ns=0):
    """A rosbags ``Qos`` as rosbag2 stores offered QoS profiles (names as in rclpy's policies)."""
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )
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
    from rosbags.interfaces import (
        Qos,
        QosDurability,
        QosHistory,
        QosLiveliness,
        QosReliability,
        QosTime,
    )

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
                           f'(truncated or corrupt?): {one_line(exc, 200)}') from None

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
                    part = mcap_index.file_messages(path, set(topics))
                    for t in topics:
                        result[t][0].extend(part[t][0])
                        result[t][1].extend(part[t][1])
                got = {t: sum(len(x) for x in result[t][0]) for t in topics}
                if any(got[t] != self.topics[t].count for t in topics):
                    result = None                # the indexes do not cover every message
            except (mcap_index.NoFastPath, OSError, ValueError, IndexError):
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
        (:meth:`read` of one topic).
        """
        return self.read([topic])[topic]

    def decode(self, topic):
        """All messages of ``topic`` decoded (rosbags message objects); times (N,) [ns]."""
        info = self.topics[topic]
        if not info.known:
            raise BagError(f'bag {self.path}: unknown message type {info.msgtype} on {topic}')
        times, datas = self.raw(topic)
        return times, [decode(info.msgtype, d) for d in datas]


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
                       f'{one_line(exc, 200)}') from None
    try:
        return Bag(path, reader)
    except BagError:
        reader.close()
        raise
    except Exception as exc:    # noqa: BLE001
        reader.close()
        raise BagError(f'bag {path}: cannot read it: {one_line(exc, 200)}') from None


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
