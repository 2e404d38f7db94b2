# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Reading and writing rosbag2 bags (no ROS install needed; ``rosbags`` for the types).

Reading (:func:`open_bag`): a bag directory (``metadata.yaml`` plus its storage files), or a
bare ``.mcap`` / ``.db3`` storage file. Everything a tool reports comes from the storage files
themselves, read through their **own** channels and topics (not matched to ``metadata.yaml``
by QoS, as rosbags' ``Reader.messages()`` does: it yields nothing for bags of rosbag2 itself,
``test/fixtures/rosbag2/``); ``metadata.yaml`` names the files and is checked against them
(a disagreement is a warning: stale or corrupt). Reading is checked: every mcap chunk's and
section's CRC-32 (:mod:`stewart_platform.app.bag.mcap_index`), sqlite3's ``quick_check``.

A bag is *incomplete* when its writer did not close it: an mcap file without its end (what
lies before the cut is read), a sqlite3 database with an interrupted transaction (read from a
rolled-back copy, the bag untouched), a bag whose recorder's manifest still says
``recording``. :attr:`Bag.complete` and :attr:`Bag.problems` say so; ``stewart bag info``
shows what is there, the analysis tools refuse it until ``stewart bag reindex`` made it whole.

Every problem is a :class:`BagError` with a one-line message naming the path or the topic (a
missing path, an empty directory, a corrupt file or metadata, a missing topic, an unknown
message type).

Decoding and encoding of the messages is :mod:`stewart_platform.app.bag.cdr` (re-exported here:
:func:`decode`, :func:`float64_arrays`, :func:`pose_arrays`, :func:`clock_ns`, ...).

Writing (:class:`BagWriter`): rosbag2 format version 9, storage ``mcap`` (the Jazzy default) or
``sqlite3``, as rosbag2 Jazzy writes them, with CRCs and bounded losses on a crash
(:mod:`stewart_platform.app.bag.storage`). The bytes written are CDR as it came off the wire
(the recorder subscribes with ``raw=True``) or as :func:`encode` serialises it. ``--force``
replaces only a bag that stewart wrote (its manifest, :data:`stewart_sim.report.MANIFEST`,
lists every file in it), never a regular file or a directory with anything else in it.
"""

import functools
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stewart_platform.app.argtypes import one_line
from stewart_platform.app.bag import BagError, TopicTypeError, mcap_index, storage  # noqa: F401
from stewart_platform.app.bag.cdr import (  # noqa: F401
    array_message,
    clock_message,
    clock_ns,
    decode,
    encode,
    float64_arrays,
    joint_state_arrays,
    joint_state_message,
    known_type,
    pose_arrays,
    pose_message,
    typestore,
)
from stewart_platform.ros.topics import (  # noqa: F401
    CLOCK,
    FLOAT64_ARRAY,
    JOINT_STATE,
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


_QOS_ENUMS = {
    'history': ('QosHistory', {0: 'SYSTEM_DEFAULT', 1: 'KEEP_LAST', 2: 'KEEP_ALL', 3: 'UNKNOWN'}),
    'reliability': ('QosReliability', {0: 'SYSTEM_DEFAULT', 1: 'RELIABLE', 2: 'BEST_EFFORT',
                                       3: 'UNKNOWN', 4: 'BEST_AVAILABLE'}),
    'durability': ('QosDurability', {0: 'SYSTEM_DEFAULT', 1: 'TRANSIENT_LOCAL', 2: 'VOLATILE',
                                     3: 'UNKNOWN', 4: 'BEST_AVAILABLE'}),
    'liveliness': ('QosLiveliness', {0: 'SYSTEM_DEFAULT', 1: 'AUTOMATIC', 2: 'MANUAL_BY_NODE',
                                     3: 'MANUAL_BY_TOPIC', 4: 'UNKNOWN', 5: 'BEST_AVAILABLE'}),
}


def parse_qos(value):
    """Offered QoS profiles as rosbag2 stores them (a YAML text or a list; policies as numbers,
    versions up to 8, or names, version 9) as rosbags ``Qos``; ``None`` when they do not parse.
    """
    if isinstance(value, str):
        return _parse_qos_text(value)
    return _parse_qos(value)


@functools.lru_cache(maxsize=256)
def _parse_qos_text(value):
    return _parse_qos(value)


def _parse_qos(value):
    import rosbags.interfaces as ri

    from stewart_platform.preset import load_yaml_text
    if isinstance(value, str):
        if not value.strip():
            return []
        if len(value) > 100_000:
            return None
        try:
            value = load_yaml_text(value, 'offered_qos_profiles', error=BagError)
        except BagError:
            return None
    if not isinstance(value, list):
        return None
    out = []
    try:
        for d in value:
            kw = {}
            for key, (enum, numbers) in _QOS_ENUMS.items():
                v = d[key]
                name = numbers[v] if isinstance(v, int) and not isinstance(v, bool) else \
                    str(v).upper()
                kw[key] = getattr(ri, enum)[name]
            for key in ('deadline', 'lifespan', 'liveliness_lease_duration'):
                t = d[key]
                kw[key] = ri.QosTime(int(t['sec']), int(t['nsec']))
            depth = d['depth']
            if isinstance(depth, bool) or not isinstance(depth, int) or not 0 <= depth < 2 ** 32:
                return None
            out.append(ri.Qos(depth=depth, avoid_ros_namespace_conventions=bool(
                d['avoid_ros_namespace_conventions']), **kw))
    except (KeyError, TypeError, ValueError, AttributeError):
        return None
    return out


# -- reading --------------------------------------------------------------------------------

@dataclass
class TopicInfo:
    """One topic of a bag.

    :param name: fully qualified topic name.
    :param msgtype: e.g. ``'std_msgs/msg/Float64MultiArray'``.
    :param count: messages stored (counted in the storage files).
    :param qos: offered QoS profiles (rosbags ``Qos``), as recorded in the storage.
    :param known: the typestore can decode ``msgtype``.
    :param type_hash: the RIHS01 type hash recorded with it (``''`` when none).
    """

    name: str
    msgtype: str
    count: int
    qos: list = field(default_factory=list)
    known: bool = True
    type_hash: str = ''


def _corrupt(path, why):
    return BagError(f'bag {path}: cannot open it (truncated or corrupt?): {why}')


class _Storage:
    """One storage file: its topics (``{name: TopicInfo}``), time range, completeness."""

    kind = None

    def __init__(self, path):
        self.path = Path(path)
        self.topics = {}
        self.start_ns = self.end_ns = None
        self.problems, self.warnings = [], []
        self.checked = ''

    def _add(self, name, msgtype, count, qos, digest, first, last):
        info = self.topics.get(name)
        if info is None:
            self.topics[name] = TopicInfo(name, msgtype, int(count), qos or [],
                                          known_type(msgtype), digest or '')
        elif info.msgtype != msgtype:
            raise BagError(f'bag {self.path}: topic {name} has two types, {info.msgtype} and '
                           f'{msgtype}')
        else:
            info.count += int(count)
        if count:
            self.start_ns = first if self.start_ns is None else min(self.start_ns, first)
            self.end_ns = last if self.end_ns is None else max(self.end_ns, last)

    def close(self):
        """Release the file."""


class _McapStorage(_Storage):
    kind = 'mcap'

    def __init__(self, path):
        super().__init__(path)
        try:
            f = mcap_index.scan(self.path)
        except mcap_index.McapError as exc:
            raise _corrupt(self.path, one_line(exc, 300)) from None
        self.file = f
        self.problems += f.problems
        self.warnings += f.warnings
        self.channels = {}
        counts = f.counts()
        for cid, (topic, _, _, meta) in sorted(f.channels.items()):
            msgtype = f.schema_name(cid)
            if not msgtype:
                raise _corrupt(self.path, f'channel {cid} ({topic}) has no schema')
            qos = parse_qos(meta.get('offered_qos_profiles', ''))
            if qos is None:
                self.warnings.append(f'{topic}: its offered QoS profiles do not parse')
            rng = f.time_range(cid) or (None, None)
            self._add(topic, msgtype, counts[cid], qos, meta.get('topic_type_hash', ''), *rng)
            self.channels.setdefault(topic, []).append(cid)
        self.checked = (f'{f.crc_checked} of {len(f.chunks)} chunk CRCs checked'
                        if f.chunks else 'no chunks')

    def read(self, names):
        wanted = {cid: t for t in names for cid in self.channels.get(t, ())}
        got = self.file.messages(list(wanted))
        out = {t: ([], []) for t in names}
        for cid, (times, datas) in got.items():
            out[wanted[cid]][0].append(times)
            out[wanted[cid]][1].extend(datas)
        return out


class _SqliteStorage(_Storage):
    kind = 'sqlite3'

    def __init__(self, path):
        import sqlite3
        import tempfile
        super().__init__(path)
        self._tmp = None
        hot = [Path(f'{self.path}{s}') for s in ('-journal', '-wal')]
        hot = [h for h in hot if h.exists() and h.stat().st_size > 0]
        try:
            if hot:
                # an interrupted transaction: roll it back in a copy, never in the bag itself
                self._tmp = tempfile.TemporaryDirectory(prefix='stewart-bag-')
                copy = Path(self._tmp.name) / self.path.name
                shutil.copyfile(self.path, copy)
                for h in hot:
                    shutil.copyfile(h, Path(self._tmp.name) / h.name)
                self.db = sqlite3.connect(str(copy))
                self.problems.append(f'{hot[0].name} holds an interrupted transaction (the '
                                     'writer did not close the database); the committed '
                                     'messages were read from a rolled-back copy')
            else:
                self.db = sqlite3.connect(f'file:{self.path}?immutable=1', uri=True)
            tables = {r[0] for r in self.db.execute(
                "SELECT name FROM sqlite_master WHERE type='table'")}
            if not {'topics', 'messages'} <= tables:
                raise _corrupt(self.path, 'no topics and messages tables: not a rosbag2 '
                                          'database')
            check = self.db.execute('PRAGMA quick_check').fetchall()
            if check != [('ok',)]:
                raise _corrupt(self.path, f'quick_check: {one_line(check[0][0], 200)}')
            cols = {r[1] for r in self.db.execute('PRAGMA table_info(topics)')}
            digest = 'type_description_hash' if 'type_description_hash' in cols else "''"
            qos = 'offered_qos_profiles' if 'offered_qos_profiles' in cols else "''"
            rows = self.db.execute(f'SELECT id, name, type, {qos}, {digest} FROM topics '
                                   'ORDER BY id').fetchall()
            stats = {r[0]: r[1:] for r in self.db.execute(
                'SELECT topic_id, count(*), min(timestamp), max(timestamp) FROM messages '
                'GROUP BY topic_id')}
        except BagError:
            self.close()
            raise
        except (sqlite3.Error, OSError, ValueError) as exc:
            self.close()
            raise _corrupt(self.path, one_line(exc, 200)) from None
        ids = {r[0] for r in rows}
        stray = sorted(set(stats) - ids)
        if stray:
            self.close()
            raise _corrupt(self.path, f'messages of topic id {stray[0]}, which no topic defines')
        self.ids = {}
        for tid, name, msgtype, qos_text, type_hash in rows:
            q = parse_qos(qos_text or '')
            if q is None:
                self.warnings.append(f'{name}: its offered QoS profiles do not parse')
            n, first, last = stats.get(tid, (0, None, None))
            self._add(name, msgtype, n, q, type_hash, first, last)
            self.ids.setdefault(name, []).append(tid)
        self.checked = 'sqlite3 quick_check ok'

    def read(self, names):
        import sqlite3
        out = {t: ([], []) for t in names}
        by_id = {tid: t for t in names for tid in self.ids.get(t, ())}
        if not by_id:
            return out
        marks = ','.join('?' * len(by_id))
        try:
            rows = self.db.execute(f'SELECT topic_id, timestamp, data FROM messages WHERE '
                                   f'topic_id IN ({marks}) ORDER BY timestamp, id',
                                   list(by_id)).fetchall()
        except sqlite3.Error as exc:
            raise _corrupt(self.path, one_line(exc, 200)) from None
        per = {t: ([], []) for t in names}
        for tid, t_ns, data in rows:
            per[by_id[tid]][0].append(t_ns)
            per[by_id[tid]][1].append(data)
        for t, (times, datas) in per.items():
            out[t][0].append(np.asarray(times, dtype=np.int64))
            out[t][1].extend(datas)
        return out

    def close(self):
        db = getattr(self, 'db', None)
        if db is not None:
            db.close()
            self.db = None
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None


_STORAGE_CLASSES = {'.mcap': _McapStorage, '.db3': _SqliteStorage}


def _metadata(directory):
    """``metadata.yaml`` of a bag directory, checked: ``(info dict, [warnings])``."""
    from stewart_platform.preset import load_yaml_file
    path = Path(directory) / 'metadata.yaml'
    try:
        doc = load_yaml_file(path, 'metadata.yaml', error=BagError)
    except BagError as exc:
        raise BagError(f'bag {directory}: cannot open it: {exc} (corrupt? `stewart bag reindex` '
                       'writes it anew from the storage files)') from None

    def bad(why):
        return BagError(f'bag {directory}: cannot open it: metadata.yaml: {why} (corrupt? '
                        '`stewart bag reindex` writes it anew from the storage files)')
    info = doc.get('rosbag2_bagfile_information') if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise bad('no rosbag2_bagfile_information mapping')
    version = info.get('version')
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= 99:
        raise bad(f'version {version!r} is not a bag format version')
    storage_id = info.get('storage_identifier')
    if storage_id not in ('mcap', 'sqlite3'):
        raise bad(f'storage_identifier {storage_id!r} is not mcap or sqlite3')
    mode = info.get('compression_mode', '')
    if mode == 'message':
        raise BagError(f'bag {directory}: per-message compression is not supported')
    if mode not in ('', None):
        raise BagError(f'bag {directory}: compression mode {mode!r} is not supported')
    files = info.get('relative_file_paths')
    if not isinstance(files, list) or not files or \
            not all(isinstance(f, str) and f and '/' not in f and f not in ('.', '..')
                    for f in files):
        raise bad('relative_file_paths is not a list of file names')
    for name in files:
        if Path(name).suffix != {'mcap': '.mcap', 'sqlite3': '.db3'}[storage_id]:
            raise bad(f'{name} is not a {storage_id} storage file')
        if not (Path(directory) / name).is_file():
            raise BagError(f'bag {directory}: its storage file {name} is missing')
    return info


def _int(value):
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _cross_check(info, bag):
    """What ``metadata.yaml`` says against what the storage files hold: warnings."""
    out = []
    listed = {}
    for entry in info.get('topics_with_message_count') or []:
        try:
            meta = entry['topic_metadata']
            listed[meta['name']] = (meta['type'], _int(entry['message_count']))
        except (KeyError, TypeError):
            out.append('metadata.yaml: a topics_with_message_count entry is malformed')
    for name, t in bag.topics.items():
        if name not in listed:
            if t.count:
                out.append(f'metadata.yaml does not list {name} ({t.count} messages stored)')
            continue
        msgtype, count = listed[name]
        if msgtype != t.msgtype:
            out.append(f'metadata.yaml says {name} is {msgtype}, the storage {t.msgtype}')
        if count != t.count:
            out.append(f'metadata.yaml says {count} messages on {name}, the storage holds '
                       f'{t.count}')
    for name, (_, count) in listed.items():
        if name not in bag.topics and count:
            out.append(f'metadata.yaml lists {name} ({count} messages), the storage has no '
                       'such topic')
    total = _int(info.get('message_count'))
    if total != bag.message_count:
        out.append(f'metadata.yaml says {total} messages in all, the storage holds '
                   f'{bag.message_count}')
    if bag.message_count:
        try:
            start = _int(info['starting_time']['nanoseconds_since_epoch'])
            duration = _int(info['duration']['nanoseconds'])
        except (KeyError, TypeError):
            start = duration = None
        if start != bag.start_ns or duration != bag.end_ns - bag.start_ns:
            out.append('metadata.yaml gives another start or duration than the storage')
    if out:
        out = out[:5] + ([f'... and {len(out) - 5} more'] if len(out) > 5 else [])
        out.append('metadata.yaml disagrees with the storage files (stale or corrupt; '
                   'everything shown comes from the storage; `stewart bag reindex` rewrites it)')
    return out


class Bag:
    """An open rosbag2 bag (use :func:`open_bag`); a context manager.

    :ivar path: the path given.
    :ivar storage: ``'mcap'`` or ``'sqlite3'``.
    :ivar topics: ``{name: TopicInfo}`` in name order.
    :ivar start_ns: first message time [ns] (0 for an empty bag).
    :ivar end_ns: last message time [ns] (0 for an empty bag).
    :ivar message_count: total messages.
    :ivar complete: its writer closed it (see the module docstring).
    :ivar problems: why it is not complete.
    :ivar warnings: disagreements of ``metadata.yaml`` with the storage, summaries that fail
        their CRC: nothing that changes the messages read.
    :ivar checked: what was checked, e.g. ``'12 of 12 chunk CRCs checked'``.
    """

    def __init__(self, path, files, info=None, manifest=None):
        self.path = Path(path)
        self._files = list(files)
        self._rosbags_path = self.path if info is not None else self._files[0]
        self._storages = []
        self._readers = None
        try:
            for f in self._files:
                self._storages.append(_STORAGE_CLASSES[f.suffix](f))
        except BaseException:
            self.close()
            raise
        self.storage = self._storages[0].kind
        topics = {}
        self.problems, self.warnings = [], []
        for st in self._storages:
            self.problems += [f'{st.path.name}: {p}' for p in st.problems]
            self.warnings += [f'{st.path.name}: {w}' for w in st.warnings]
            for name, t in st.topics.items():
                have = topics.get(name)
                if have is None:
                    topics[name] = TopicInfo(t.name, t.msgtype, t.count, list(t.qos), t.known,
                                             t.type_hash)
                elif have.msgtype != t.msgtype:
                    raise BagError(f'bag {path}: topic {name} has two types, {have.msgtype} '
                                   f'and {t.msgtype}')
                else:
                    have.count += t.count
        self.topics = dict(sorted(topics.items()))
        self.message_count = int(sum(t.count for t in self.topics.values()))
        starts = [s.start_ns for s in self._storages if s.start_ns is not None]
        ends = [s.end_ns for s in self._storages if s.end_ns is not None]
        self.start_ns = min(starts) if starts else 0
        self.end_ns = max(ends) if ends else 0
        if manifest is not None and manifest.get('kind') == 'bag' and \
                manifest.get('state') == 'recording' and not self.problems:
            self.problems.append('its recorder never closed it (killed, or stopped by a full '
                                 'disk): metadata.yaml may miss the last messages')
        if info is not None:
            disagree = _cross_check(info, self)
            if disagree and self.problems:
                disagree = ['metadata.yaml is behind the storage files (as expected of a bag '
                            'its writer did not close)']
            self.warnings += disagree
        self.complete = not self.problems
        self.checked = '; '.join(s.checked for s in self._storages)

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
        for st in self._storages:
            try:
                st.close()
            except Exception:     # noqa: BLE001 -- closing a broken file must not mask the error
                pass
        self._storages = []
        if self._readers is not None:
            for r in self._readers:
                try:
                    r.close()
                except Exception:     # noqa: BLE001
                    pass
            self._readers = None

    def require_complete(self, what='this tool'):
        """:class:`BagError` (one line) if the bag is incomplete."""
        if not self.complete:
            raise BagError(f'bag {self.path} is incomplete ({self.problems[0]}); {what} needs a '
                           f'whole bag: `stewart bag reindex {self.path}` makes it readable '
                           '(`stewart bag info` shows what is there)')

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
        text = ', '.join(self.topics) or 'no topics'
        return text if len(text) <= 300 else text[:297] + '...'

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
        """Yield ``(topic, msgtype, t_ns, data)`` in storage order (time order per file), read
        by rosbags' own storage readers (through the storage's connections) of a bag that
        :func:`open_bag` checked whole.

        :param topics: fully qualified names to read (default: all).
        :param start_ns: only messages at or after this time [ns].
        :param stop_ns: only messages before this time [ns].
        :raises BagError: the bag is incomplete, or a storage fails.
        """
        self.require_complete('reading its messages in order')
        wanted = None if topics is None else set(topics)
        try:
            if self._readers is None:
                reader, storages = _rosbags_storages(self._rosbags_path)
                self._readers = [reader]
                self._rosbags = storages
            for st in self._rosbags:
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

    def read(self, topics):
        """All messages of ``topics`` (full names): ``{topic: (t_ns (N,) int64, [bytes])}``,
        each in log-time order (stable: file order at equal times).

        mcap storage is read through the files' chunk and message indexes, with numpy, every
        index checked against its CRC-checked chunk (:mod:`.mcap_index`); sqlite3 with one
        query per file.
        """
        topics = list(topics)
        parts = {t: ([], []) for t in topics}
        for st in self._storages:
            got = st.read(topics)
            for t in topics:
                parts[t][0].extend(got[t][0])
                parts[t][1].extend(got[t][1])
        out = {}
        for t in topics:
            times = np.concatenate(parts[t][0]) if parts[t][0] else np.zeros(0, np.int64)
            datas = parts[t][1]
            if times.size > 1 and np.any(np.diff(times) < 0):
                order = np.argsort(times, kind='stable')
                times = times[order]
                datas = [datas[i] for i in order.tolist()]
            out[t] = (times, datas)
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


def _rosbags_storages(path):
    """The reader of rosbags for a bag (a directory with ``metadata.yaml``, or a storage
    file) and its storage readers, whose connections are each file's own.
    """
    from rosbags.rosbag2 import Reader
    reader = Reader(Path(path))
    reader.open()
    storage = reader.storage
    return reader, list(getattr(storage, 'storages', [storage]))


def open_bag(path):
    """Open and check the bag at ``path`` (a bag directory or a bare ``.mcap`` / ``.db3``
    file).

    :returns: :class:`Bag` (close it, or use it as a context manager).
    :raises BagError: a missing path, an empty directory, a directory without a bag, a corrupt
        bag or ``metadata.yaml``.
    """
    from stewart_sim.report import read_manifest
    p = Path(path)
    if not p.exists():
        raise BagError(f'bag {path}: no such file or directory')
    info = manifest = None
    if p.is_dir():
        try:
            entries = list(p.iterdir())
        except OSError as exc:
            raise BagError(f'bag {path}: cannot list it: {exc.strerror or exc}') from None
        if not entries:
            raise BagError(f'bag {path}: empty directory, not a bag')
        manifest = read_manifest(p)
        if (p / 'metadata.yaml').exists():
            info = _metadata(p)
            files = [p / f for f in info['relative_file_paths']]
        else:
            found = sorted(x for x in entries if x.suffix in _STORAGE_CLASSES and x.is_file())
            if len(found) != 1:
                raise BagError(f'bag {path}: no metadata.yaml and '
                               f'{"no" if not found else len(found)} storage files '
                               '(.mcap, .db3): not a bag')
            files = found
    elif p.suffix in _STORAGE_CLASSES:
        if not p.is_file():
            raise BagError(f'bag {path}: not a regular file')
        files = [p]
    else:
        raise BagError(f'bag {path}: not a bag directory, .mcap or .db3 file')
    try:
        return Bag(path, files, info, manifest)
    except BagError:
        raise
    except OSError as exc:
        raise BagError(f'bag {path}: cannot read it: {exc.strerror or exc}') from None


# -- writing --------------------------------------------------------------------------------

def _bag_files(manifest, entries):
    """The entries of a bag directory that its manifest accounts for (the files it lists, and
    what sqlite3 and the metadata writer leave beside them).
    """
    from stewart_sim.report import MANIFEST
    listed = set(manifest.get('files', []))
    extra = {MANIFEST, MANIFEST + '.tmp', '.metadata.yaml.tmp'}
    for name in list(listed):
        extra |= {name + '-journal', name + '-wal', name + '-shm'}
    return [e for e in entries if e.name in listed | extra]


def prepare_output(path, force=False, create=True):
    """Check (and with ``create`` prepare) ``path`` for a new bag; returns it as a Path.

    A new bag goes into a directory that does not exist yet (its parent must). ``force`` also
    takes an empty directory, and replaces a bag that stewart wrote: a directory whose manifest
    (:data:`stewart_sim.report.MANIFEST`) lists every file in it; its files are removed, nothing
    else. Anything else is never replaced: a regular file, a symbolic link, a directory with
    other files (``ros2 bag record``'s bags included).

    :raises BagError: one line naming the path and why.
    """
    from stewart_sim.report import check_out_path, read_manifest
    p = check_out_path(path, error=BagError, what='bag')
    if p.is_symlink():
        raise BagError(f'{path} is a symbolic link; a bag is never written through one')
    if p.exists():
        if not p.is_dir():
            raise BagError(f'{path} exists and is not a directory (a bag is a directory): it '
                           'is never replaced, --force or not')
        if not force:
            raise BagError(f'{path} exists (use --force to replace a bag that stewart wrote)')
        entries = list(p.iterdir())
        if entries:
            manifest = read_manifest(p)
            if manifest is None or manifest.get('kind') != 'bag':
                raise BagError(f'{path} exists and is not a bag that stewart wrote (no bag '
                               'manifest): never replaced, --force or not')
            ours = _bag_files(manifest, entries)
            foreign = sorted(e.name for e in entries if e not in ours)
            if foreign:
                raise BagError(f'{path} holds {foreign[0]}, which stewart did not write: the bag '
                               'is never replaced while it holds other files')
            if create:
                for e in ours:
                    if e.is_dir() and not e.is_symlink():
                        raise BagError(f'{e} is a directory; not replaced')
                for e in ours:
                    e.unlink()
        return p
    if not p.parent.exists():
        raise BagError(f'{path}: its directory {p.parent} does not exist')
    if create:
        try:
            p.mkdir()
        except OSError as exc:
            raise BagError(f'cannot create {path}: {exc.strerror or exc}') from None
    return p


class BagWriter:
    """A rosbag2 bag being written (format version 9, as rosbag2 Jazzy writes it); a context
    manager.

    :param path: the bag directory to create (see :func:`prepare_output` for ``force``).
    :param storage: ``'mcap'`` (default) or ``'sqlite3'``.
    :param force: replace a bag that stewart wrote.

    ``metadata.yaml`` is written at once and refreshed at most once a second while messages
    are flushed, and at :meth:`close`; the bag's manifest says ``recording`` until then. A
    killed writer loses at most the last chunk or the uncommitted messages
    (:mod:`.storage`); :class:`~stewart_platform.app.bag.storage.StorageFull` when the disk
    fills: what was written before stays readable (:attr:`failed`).
    """

    #: Least time between two refreshes of ``metadata.yaml`` while writing [s].
    METADATA_PERIOD_S = 1.0

    def __init__(self, path, storage='mcap', force=False, chunk_bytes=None, chunk_seconds=None):
        from stewart_sim.report import write_manifest
        if storage not in STORAGES:
            raise BagError(f'storage {storage!r} is not one of {", ".join(STORAGES)}')
        self.path = prepare_output(path, force)
        self.storage = storage
        self.file_name = f'{self.path.name}_0{STORAGES[storage]}'
        self._manifest = {'tool': 'stewart', 'kind': 'bag', 'state': 'recording',
                          'files': ['metadata.yaml', self.file_name]}
        write_manifest(self.path, self._manifest)
        self.connections = {}
        self.counts = {}
        self._topics = {}               # name -> (msgtype, qos, digest, storage id)
        self.failed = None
        self._refreshed = 0.0
        kw = {}
        if chunk_bytes is not None:
            kw['chunk_bytes' if storage == 'mcap' else 'commit_messages'] = chunk_bytes
        if chunk_seconds is not None:
            kw['chunk_seconds' if storage == 'mcap' else 'commit_seconds'] = chunk_seconds
        target = self.path / self.file_name
        if storage == 'mcap':
            self._st = storage_mod.McapWriter(target, on_chunk=self._refresh, **kw)
            self._st.add_metadata('rosbag2', [('serialized_metadata',
                                               storage_mod.yaml_dump(self._document()))])
        else:
            self._st = storage_mod.SqliteWriter(target, on_commit=self._refresh, **kw)
        self._write_metadata()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _document(self):
        st = self._st
        n = st.message_count if st is not None else 0
        files = [(self.file_name, st.start_ns if n else None, st.end_ns if n else None, n)]
        counts = st.counts if st is not None else {}
        topics = [(name, msgtype, qos, digest, counts.get(sid, 0))
                  for name, (msgtype, qos, digest, sid) in self._topics.items()]
        return storage_mod.metadata_document(self.storage, files, topics)

    def _write_metadata(self):
        storage_mod.write_metadata_file(self.path, self._document())
        self._refreshed = time.monotonic()

    def _refresh(self):
        if time.monotonic() - self._refreshed >= self.METADATA_PERIOD_S:
            try:
                self._write_metadata()
            except OSError:
                pass                    # the next refresh (or close) tries again

    def add_topic(self, topic, msgtype, qos=None):
        """Add ``topic`` of ``msgtype``; returns its connection id (for :meth:`write`).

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
        digest = typestore().hash_rihs01(msgtype)
        encoding, definition = storage_mod.message_definition(msgtype)
        qos_text = storage_mod.qos_yaml(profiles)
        st = self._st
        if self.storage == 'mcap':
            sid = st.add_schema(msgtype, encoding, definition)
            cid = st.add_channel(topic, sid, {'offered_qos_profiles': qos_text,
                                              'topic_type_hash': digest})
        else:
            cid = st.add_topic(topic, msgtype, qos_text, digest, encoding, definition)
        self._topics[topic] = (msgtype, profiles, digest, cid)
        self.connections[topic] = cid
        self.counts[topic] = 0
        try:
            self._write_metadata()           # the topic is in metadata.yaml at once
        except OSError:
            pass
        return cid

    def write(self, topic, t_ns, data):
        """Write one message of ``topic`` (added before) at ``t_ns`` [ns].

        :raises storage.StorageFull: the disk is full (the bag keeps what was written).
        """
        try:
            self._st.write(self.connections[topic], int(t_ns), data)
        except OSError as exc:
            self.failed = exc
            raise
        self.counts[topic] += 1

    def poll(self):
        """Flush a chunk (or commit) that is older than the storage's bound; call it while no
        messages arrive.
        """
        if self.failed is None:
            try:
                self._st.poll()
            except OSError as exc:
                self.failed = exc
                raise

    def close(self):
        """Finish the storage file and write ``metadata.yaml``; the manifest says ``closed``
        (or ``recording`` still, when the storage could not be finished).
        """
        from stewart_sim.report import write_manifest
        st = self._st
        if st is None:
            return
        finished = False
        try:
            if self.storage == 'mcap':
                if self.failed is None:
                    try:
                        st.add_metadata('rosbag2', [('serialized_metadata',
                                                     storage_mod.yaml_dump(self._document()))])
                    except OSError as exc:
                        self.failed = exc
                st.close()                   # tries to finish the file even after a full disk
                finished = st.finished
            else:
                st.close(storage_mod.yaml_dump(self._document()) if self.failed is None
                         else None)
                finished = st.failed is None or storage_mod.is_full(st.failed) or \
                    isinstance(st.failed, storage_mod.StorageFull)
        except OSError as exc:
            self.failed = self.failed or exc
            if not storage_mod.is_full(exc) and not isinstance(exc, storage_mod.StorageFull):
                raise
        finally:
            try:
                self._write_metadata()
                if finished:
                    self._manifest['state'] = 'closed'
                    write_manifest(self.path, self._manifest)
            except OSError as exc:
                self.failed = self.failed or exc
            self._st = None


storage_mod = storage


# -- info -----------------------------------------------------------------------------------

def info(bag):
    """``stewart bag info`` as a dict: path, storage, duration, start, counts, topics, and
    whether the bag is complete (its problems, warnings, what was checked).
    """
    return {'path': str(bag.path), 'storage': bag.storage,
            'duration_s': bag.duration_s, 'start_ns': bag.start_ns, 'end_ns': bag.end_ns,
            'messages': bag.message_count, 'complete': bag.complete,
            'problems': list(bag.problems), 'warnings': list(bag.warnings),
            'checked': bag.checked,
            'topics': [{'name': t.name, 'type': t.msgtype, 'count': t.count,
                        'known_type': t.known, 'type_hash': t.type_hash,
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
             f'Checked:           {d["checked"]}',
             'Complete:          ' + ('yes' if d['complete'] else
                                      'NO: ' + '; '.join(d['problems']))]
    lines += [f'Warning:           {w}' for w in d['warnings']]
    lines.append('Topic information:')
    width = max((len(t['name']) for t in d['topics']), default=0)
    for t in d['topics']:
        qos = ', '.join(f'{q["reliability"]}/{q["durability"]}' for q in t['qos']) or '-'
        note = '' if t['known_type'] else '  (type not installed: cannot decode)'
        lines.append(f'  {t["name"]:<{width}}  {t["type"]:<36} {t["count"]:>9} msgs  '
                     f'QoS {qos}{note}')
    return lines
