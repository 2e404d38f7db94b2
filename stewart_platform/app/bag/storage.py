# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Writing rosbag2 storage files and ``metadata.yaml`` as rosbag2 Jazzy writes them (no ROS
install needed; ``rosbags`` only for the message types).

What rosbag2 Jazzy writes (its sources: ``rosbag2_storage/yaml.hpp``, ``qos.cpp``,
``rosbag2_storage_mcap/src/mcap_storage.cpp``, ``rosbag2_storage_sqlite3/sqlite_storage.cpp``,
``rosbag2_cpp/.../local_message_definition_source.cpp``), and so what these writers write:

* ``metadata.yaml``: format version 9, yaml-cpp's block style (keys in rosbag2's order, nested
  sequences indented by two, ``custom_data: ~``, no final newline), QoS profiles as a sequence
  of mappings with the policies by name (``keep_last``, ``reliable`` ...), each topic's
  ``type_description_hash`` (RIHS01), ``ros_distro: jazzy``, ``files`` with per-file figures;
* mcap: profile ``ros2``; a Schema per type (``ros2msg``: the ``.msg`` file and its
  dependencies, as rosbag2's local message definition source concatenates them); a Channel per
  topic with the metadata ``offered_qos_profiles`` (the YAML of the profiles) and
  ``topic_type_hash``; a ``rosbag2`` Metadata record with the serialized metadata at the start
  and at the end; uncompressed chunks.
* sqlite3: schema version 4 (tables ``schema``, ``metadata``, ``topics``,
  ``message_definitions``, ``messages``), the serialized metadata in ``metadata`` at the end.

Beyond rosbag2, for a recording that may be killed or run out of disk space:

* every mcap chunk carries its CRC-32 (rosbag2 Jazzy's default writes 0), the data section its
  CRC-32 in DataEnd, the summary its CRC-32 in the Footer; a chunk is closed and flushed to the
  file at most :data:`CHUNK_BYTES` bytes or :data:`CHUNK_SECONDS` seconds after it was opened,
  so a killed recorder loses at most that much;
* sqlite3 commits at most :data:`COMMIT_MESSAGES` messages or :data:`CHUNK_SECONDS` seconds
  after the first uncommitted one (rosbag2 commits once per write call; a killed recorder that
  wrote one long transaction lost everything), with a cache large enough that an uncommitted
  transaction never reaches the database file;
* a write that fails (disk full) leaves the file as it was after the last complete chunk or
  commit (a partial chunk is cut off again), so what was written stays readable.
"""

import json
import os
import re
import struct
import sys
import time
import zlib
from pathlib import Path

ROS_DISTRO = 'jazzy'
METADATA_VERSION = 9
#: Largest uncompressed mcap chunk [bytes] (rosbag2's mcap default is 768 KiB).
CHUNK_BYTES = 768 * 1024
#: Longest time a chunk stays open, or messages stay uncommitted [s].
CHUNK_SECONDS = 1.0
#: Most uncommitted sqlite3 messages.
COMMIT_MESSAGES = 2000
MCAP_MAGIC = b'\x89MCAP0\r\n'
#: ``starting_time`` rosbag2 writes for a bag without messages (INT64_MAX).
NO_START = 2 ** 63 - 1
QOS_KEYS = ('history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
            'liveliness', 'liveliness_lease_duration', 'avoid_ros_namespace_conventions')


class StorageFull(OSError):
    """A write failed for lack of space (``ENOSPC``, ``EFBIG``, ``EDQUOT``); the file holds what
    was complete before it.
    """


_FULL_ERRNOS = {28, 27, 122}           # ENOSPC, EFBIG, EDQUOT


def is_full(exc):
    """Whether ``exc`` means: no room left for the file."""
    return isinstance(exc, OSError) and exc.errno in _FULL_ERRNOS


# -- YAML as yaml-cpp emits it ------------------------------------------------------------------

_PLAIN = re.compile(r'[A-Za-z_/][A-Za-z0-9_./:\-]*')
_NOT_PLAIN = {'true', 'false', 'yes', 'no', 'on', 'off', 'null', 'y', 'n', '~'}


def _scalar(value):
    if value is None:
        return '~'
    if value is True or value is False:
        return 'true' if value else 'false'
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    text = str(value)
    if _PLAIN.fullmatch(text) and text.lower() not in _NOT_PLAIN:
        return text
    return json.dumps(text)


def _emit_map(mapping, indent, out, first=None):
    pad = ' ' * indent
    for i, (key, value) in enumerate(mapping.items()):
        lead = first if (i == 0 and first is not None) else pad
        if isinstance(value, dict) and value:
            out.append(f'{lead}{key}:')
            _emit_map(value, indent + 2, out)
        elif isinstance(value, list):
            out.append(f'{lead}{key}:')
            if value:
                _emit_seq(value, indent + 2, out)
            else:
                out.append(' ' * (indent + 2) + '[]')
        elif isinstance(value, dict):
            out.append(f'{lead}{key}: ~')
        else:
            out.append(f'{lead}{key}: {_scalar(value)}')


def _emit_seq(items, indent, out):
    pad = ' ' * indent
    for item in items:
        if isinstance(item, dict) and item:
            _emit_map(item, indent + 2, out, first=pad + '- ')
        else:
            out.append(f'{pad}- {_scalar(item)}')


def yaml_dump(node):
    """``node`` (dicts in key order, lists, scalars) as yaml-cpp's ``YAML::Dump`` writes it."""
    out = []
    if isinstance(node, dict):
        _emit_map(node, 0, out)
    elif isinstance(node, list):
        if not node:
            return '[]'
        _emit_seq(node, 0, out)
    else:
        return _scalar(node)
    return '\n'.join(out)


# -- QoS, message definitions -------------------------------------------------------------------

def qos_dicts(profiles):
    """The ``Qos`` profiles of rosbags as rosbag2 version-9 mappings (policies by name)."""
    def dur(t):
        return {'sec': int(t.sec), 'nsec': int(t.nsec)}
    out = []
    for q in profiles:
        out.append({'history': q.history.name.lower(), 'depth': int(q.depth),
                    'reliability': q.reliability.name.lower(),
                    'durability': q.durability.name.lower(),
                    'deadline': dur(q.deadline), 'lifespan': dur(q.lifespan),
                    'liveliness': q.liveliness.name.lower(),
                    'liveliness_lease_duration': dur(q.liveliness_lease_duration),
                    'avoid_ros_namespace_conventions':
                        bool(q.avoid_ros_namespace_conventions)})
    return out


def qos_yaml(profiles):
    """The ``offered_qos_profiles`` text of an mcap channel or a sqlite3 topic (version 9)."""
    return yaml_dump(qos_dicts(profiles))


_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PACKAGE_TYPENAME = re.compile(r'([a-zA-Z0-9_]+)/(?:msg/|srv/)?([a-zA-Z0-9_]+)')
_PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
               'int32', 'uint32', 'int64', 'uint64', 'string'}
_DELIMITER = '=' * 80 + '\n'


def _share_dirs():
    dirs = [Path(p) / 'share' for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)
            if p]
    dirs.append(Path(sys.prefix) / 'share')
    return dirs


def _msg_file(type_name):
    m = _PACKAGE_TYPENAME.fullmatch(type_name)
    if m is None:
        return None
    for share in _share_dirs():
        path = share / m.group(1) / 'msg' / f'{m.group(2)}.msg'
        if path.is_file():
            return m.group(1), path.read_text()
    return None


def message_definition(msgtype):
    """``(encoding, text)`` of the schema of ``msgtype``: the installed ``.msg`` file with its
    dependencies, exactly as rosbag2 Jazzy concatenates them (``ros2msg``); without the
    ``.msg`` files, the definition rosbags generates.
    """
    root = _msg_file(msgtype)
    if root is not None:
        seen = set()

        def text_of(pkg, text, depth):
            if depth <= 0:
                raise ValueError(f'definition of {msgtype} nests too deeply')
            deps = set()
            for m in _MSG_FIELD_TYPE.finditer(text):
                name = m.group(1)
                if name in _PRIMITIVES:
                    continue
                deps.add(name if '/' in name else f'{pkg}/{name}')
            out = text
            for dep in sorted(deps):
                if dep in seen:
                    continue
                seen.add(dep)
                found = _msg_file(dep)
                if found is None:
                    raise ValueError(f'no .msg file for {dep}')
                out += '\n' + _DELIMITER + f'MSG: {dep}\n' + text_of(found[0], found[1],
                                                                   depth - 1)
            return out
        try:
            return 'ros2msg', text_of(root[0], root[1], 50)
        except ValueError:
            pass
    from stewart_platform.app.bag.cdr import typestore
    text, _ = typestore().generate_msgdef(msgtype, ros_version=2)
    return ('ros2idl' if text.startswith(_DELIMITER + 'IDL: ') else 'ros2msg'), text


# -- metadata -----------------------------------------------------------------------------------

def metadata_document(storage, files, topics, compression_mode=''):
    """The ``rosbag2_bagfile_information`` mapping (version 9) in rosbag2's key order.

    :param storage: ``'mcap'`` or ``'sqlite3'``.
    :param files: ``[(relative path, start_ns or None, end_ns or None, count), ...]``.
    :param topics: ``[(name, type, qos profiles, type hash, count), ...]``.
    """
    starts = [f[1] for f in files if f[3]]
    ends = [f[2] for f in files if f[3]]
    start = min(starts) if starts else NO_START
    duration = (max(ends) - start) if starts else 0
    total = sum(f[3] for f in files)

    def file_entry(path, s, e, n):
        return {'path': path, 'starting_time': {'nanoseconds_since_epoch': s if n else NO_START},
                'duration': {'nanoseconds': (e - s) if n else 0}, 'message_count': n}
    return {
        'version': METADATA_VERSION,
        'storage_identifier': storage,
        'duration': {'nanoseconds': int(duration)},
        'starting_time': {'nanoseconds_since_epoch': int(start)},
        'message_count': int(total),
        'topics_with_message_count': [
            {'topic_metadata': {'name': name, 'type': msgtype, 'serialization_format': 'cdr',
                                'offered_qos_profiles': qos_dicts(qos),
                                'type_description_hash': digest},
             'message_count': int(count)}
            for name, msgtype, qos, digest, count in topics],
        'compression_format': '',
        'compression_mode': compression_mode,
        'relative_file_paths': [f[0] for f in files],
        'files': [file_entry(*f) for f in files],
        'custom_data': {},
        'ros_distro': ROS_DISTRO,
    }


def metadata_yaml(document):
    """The text of ``metadata.yaml`` (as yaml-cpp writes it: no final newline)."""
    return yaml_dump({'rosbag2_bagfile_information': document})


def write_metadata_file(directory, document):
    """Write ``metadata.yaml`` atomically (a temporary file renamed over it)."""
    path = Path(directory) / 'metadata.yaml'
    tmp = path.with_name('.metadata.yaml.tmp')
    with open(tmp, 'w') as fh:
        fh.write(metadata_yaml(document))
        fh.flush()
    os.replace(tmp, path)
    return path


# -- mcap ---------------------------------------------------------------------------------------

def _u16(v):
    return struct.pack('<H', v)


def _u32(v):
    return struct.pack('<I', v)


def _u64(v):
    return struct.pack('<Q', v)


def _str(text):
    b = text.encode()
    return _u32(len(b)) + b


def _map(pairs):
    body = b''.join(_str(k) + _str(v) for k, v in pairs)
    return _u32(len(body)) + body


_MESSAGE_HEAD = struct.Struct('<BQHIQQ')       # opcode, length, channel, sequence, log, publish


def _record(opcode, body):
    return bytes([opcode]) + _u64(len(body)) + body


class McapWriter:
    """An mcap file being written (see the module docstring); append-only, flushed per chunk.

    :param path: the file to create (must not exist).
    :param chunk_bytes: largest chunk [bytes].
    :param chunk_seconds: longest time a chunk stays open [s].
    :param on_chunk: called after each chunk is flushed (e.g. to refresh ``metadata.yaml``).
    """

    def __init__(self, path, chunk_bytes=CHUNK_BYTES, chunk_seconds=CHUNK_SECONDS,
                 on_chunk=None, library='stewart_platform (rosbag2 Jazzy layout)'):
        self.path = Path(path)
        self._fh = open(self.path, 'xb')
        self.chunk_bytes = int(chunk_bytes)
        self.chunk_seconds = float(chunk_seconds)
        self.on_chunk = on_chunk
        self._data_crc = 0
        self._pos = 0
        self.schemas = {}                     # name -> (id, encoding, data)
        self.channels = {}                    # id -> (topic, schema id, encoding, metadata)
        self.counts = {}                      # channel id -> messages
        self.start_ns = self.end_ns = None
        self.message_count = 0
        self._chunk = bytearray()
        self._chunk_index = {}                # channel id -> [log time, offset, ...]
        self._chunk_t0 = None
        self._chunk_range = None
        self.chunk_indexes = []
        self.metadata_indexes = []
        self.failed = None
        self.finished = False
        self._out(MCAP_MAGIC + _record(0x01, _str('ros2') + _str(library)))
        self._fh.flush()

    def _out(self, data):
        """Write ``data`` at the end; a partial write is cut off again (the file keeps what
        was complete).
        """
        try:
            self._fh.write(data)
            self._fh.flush()
        except OSError as exc:
            self.failed = exc
            try:
                self._fh.truncate(self._pos)
                self._fh.seek(self._pos)
            except (OSError, ValueError):
                pass
            if is_full(exc):
                raise StorageFull(exc.errno, f'{os.strerror(exc.errno)} writing {self.path}',
                                  str(self.path)) from None
            raise
        self._data_crc = zlib.crc32(data, self._data_crc)
        self._pos += len(data)

    def add_schema(self, name, encoding, text):
        """Add a schema (once per type name); returns its id."""
        if name in self.schemas:
            return self.schemas[name][0]
        sid = len(self.schemas) + 1
        data = text.encode()
        self.schemas[name] = (sid, encoding, data)
        self._chunk += _record(0x03, _u16(sid) + _str(name) + _str(encoding) +
                               _u32(len(data)) + data)
        return sid

    def add_channel(self, topic, schema_id, metadata, encoding='cdr'):
        """Add a channel; returns its id."""
        cid = len(self.channels) + 1
        self.channels[cid] = (topic, schema_id, encoding, dict(metadata))
        self.counts[cid] = 0
        self._chunk += _record(0x04, _u16(cid) + _u16(schema_id) + _str(topic) +
                               _str(encoding) + _map(metadata.items()))
        return cid

    def write(self, channel_id, log_ns, data, publish_ns=None):
        """Append one message; closes the chunk when it is full or old enough."""
        if self.failed is not None:
            raise OSError(f'{self.path}: an earlier write failed')
        log_ns = int(log_ns)
        now = time.monotonic()
        chunk = self._chunk
        if self._chunk_t0 is None:
            self._chunk_t0 = now
            self._chunk_range = (log_ns, log_ns)
        else:
            lo, hi = self._chunk_range
            if log_ns < lo or log_ns > hi:
                self._chunk_range = (min(lo, log_ns), max(hi, log_ns))
        offset = len(chunk)
        chunk += _MESSAGE_HEAD.pack(0x05, 22 + len(data), channel_id, 0, log_ns,
                                    log_ns if publish_ns is None else int(publish_ns))
        chunk += data
        index = self._chunk_index.get(channel_id)
        if index is None:
            index = self._chunk_index[channel_id] = []
        index += (log_ns, offset)
        self.counts[channel_id] += 1
        self.message_count += 1
        if self.start_ns is None:
            self.start_ns = self.end_ns = log_ns
        elif log_ns < self.start_ns:
            self.start_ns = log_ns
        elif log_ns > self.end_ns:
            self.end_ns = log_ns
        if len(chunk) >= self.chunk_bytes or now - self._chunk_t0 >= self.chunk_seconds:
            self.flush_chunk()

    def poll(self):
        """Close the open chunk if it is older than ``chunk_seconds`` (call it when idle)."""
        if self._chunk_t0 is not None and self.failed is None and \
                time.monotonic() - self._chunk_t0 >= self.chunk_seconds:
            self.flush_chunk()

    def flush_chunk(self):
        """Write the open chunk and its message indexes to the file."""
        if not self._chunk:
            return
        records = bytes(self._chunk)
        lo, hi = self._chunk_range or (0, 0)
        body = (_u64(lo) + _u64(hi) + _u64(len(records)) + _u32(zlib.crc32(records)) + _str('') +
                _u64(len(records)) + records)
        chunk = _record(0x06, body)
        start = self._pos
        indexes, offsets = [], {}
        pos = start + len(chunk)
        for cid, flat in sorted(self._chunk_index.items()):
            entries = struct.pack(f'<{len(flat)}Q', *flat)
            rec = _record(0x07, _u16(cid) + _u32(len(entries)) + entries)
            offsets[cid] = pos
            pos += len(rec)
            indexes.append(rec)
        index_bytes = b''.join(indexes)
        self._out(chunk + index_bytes)
        self.chunk_indexes.append((lo, hi, start, len(chunk), offsets, len(index_bytes),
                                   len(records), len(records), ''))
        self._chunk = bytearray()
        self._chunk_index = {}
        self._chunk_t0 = None
        self._chunk_range = None
        if self.on_chunk is not None:
            self.on_chunk()

    def add_metadata(self, name, pairs):
        """Write a Metadata record (closes the open chunk first)."""
        self.flush_chunk()
        rec = _record(0x0C, _str(name) + _map(pairs))
        self.metadata_indexes.append((self._pos, len(rec), name))
        self._out(rec)

    def close(self):
        """Write DataEnd, the summary (schemas, channels, statistics, chunk and metadata
        indexes, summary offsets) and the footer; close the file. After a full disk the open
        chunk is lost, but the end is still tried (the failed write was cut off, which may
        have made room): :attr:`finished` says whether the file got its end.
        """
        if self._fh is None:
            return
        try:
            if self.failed is None:
                self.flush_chunk()
                self._finish()
            elif is_full(self.failed) or isinstance(self.failed, StorageFull):
                self._chunk = bytearray()
                self._chunk_index = {}
                self.failed = None
                try:
                    self._finish()
                except OSError:
                    pass                     # no room even for the end: the file stays cut
        finally:
            self.finished = self.failed is None
            self._fh.close()
            self._fh = None

    def _finish(self):
        self._out(_record(0x0F, _u32(self._data_crc)))
        summary_start = self._pos
        groups = []

        def group(opcode, records):
            if records:
                groups.append((opcode, records))
        group(0x03, [_record(0x03, _u16(sid) + _str(name) + _str(enc) + _u32(len(data)) + data)
                     for name, (sid, enc, data) in self.schemas.items()])
        group(0x04, [_record(0x04, _u16(cid) + _u16(sid) + _str(topic) + _str(enc) +
                             _map(meta.items()))
                     for cid, (topic, sid, enc, meta) in self.channels.items()])
        counts = b''.join(_u16(cid) + _u64(n) for cid, n in self.counts.items() if n)
        group(0x0B, [_record(0x0B, _u64(self.message_count) + _u16(len(self.schemas)) +
                             _u32(len(self.channels)) + _u32(0) +
                             _u32(len(self.metadata_indexes)) + _u32(len(self.chunk_indexes)) +
                             _u64(self.start_ns or 0) + _u64(self.end_ns or 0) +
                             _u32(len(counts)) + counts)])
        group(0x08, [_record(0x08, _u64(lo) + _u64(hi) + _u64(start) + _u64(length) +
                             _u32(10 * len(offs)) +
                             b''.join(_u16(c) + _u64(o) for c, o in offs.items()) +
                             _u64(ilen) + _str(comp) + _u64(csize) + _u64(usize))
                     for lo, hi, start, length, offs, ilen, csize, usize, comp
                     in self.chunk_indexes])
        group(0x0D, [_record(0x0D, _u64(off) + _u64(length) + _str(name))
                     for off, length, name in self.metadata_indexes])
        summary = b''
        offsets = []
        for opcode, records in groups:
            data = b''.join(records)
            offsets.append(_record(0x0E, bytes([opcode]) + _u64(summary_start + len(summary)) +
                                   _u64(len(data))))
            summary += data
        offset_start = summary_start + len(summary)
        summary += b''.join(offsets)
        footer_head = bytes([0x02]) + _u64(20) + _u64(summary_start if summary else 0) + \
            _u64(offset_start if offsets else 0)
        crc = zlib.crc32(footer_head, zlib.crc32(summary))
        tail = summary + footer_head + _u32(crc) + MCAP_MAGIC
        try:
            self._fh.write(tail)
            self._fh.flush()
        except OSError as exc:
            self.failed = exc
            self._fh.truncate(self._pos)
            if is_full(exc):
                raise StorageFull(exc.errno, f'{os.strerror(exc.errno)} writing the summary of '
                                  f'{self.path}', str(self.path)) from None
            raise
        self._pos += len(tail)


def finish_cut_mcap(path, scanned, metadata_pairs=None):
    """Give an mcap file that lacks its end (a killed writer) its end, in place: the file is cut
    after its last complete record (``scanned.valid_end``, before a DataEnd if there is one),
    then DataEnd, the summary and the footer are appended for what is there.

    :param scanned: :class:`stewart_platform.app.bag.mcap_index.McapFile` of the file (its
        memory map is closed here).
    :param metadata_pairs: a ``rosbag2`` Metadata record to add first, ``[(key, value)]``.
    :returns: the bytes cut off the end (a partial record: unreadable, but kept by the caller).
    """
    f = scanned
    keep = f.data_end_pos if f.data_end_pos is not None else f.valid_end
    data = f.data
    indexes = []
    for ch in f.chunks:
        ilen = 0
        for at in ch.indexes.values():
            ilen += 9 + int.from_bytes(data[at + 1:at + 9], 'little')
        length = ch.records_at + ch.records_len - ch.offset
        indexes.append((ch.start_ns, ch.end_ns, ch.offset, length, dict(ch.indexes), ilen,
                        ch.records_len, ch.size, ch.compression))
    crc = zlib.crc32(memoryview(data)[:keep])
    size = len(data)
    tail = bytes(data[keep:size])
    stats = {cid: tuple(v) for cid, v in f.stats.items()}
    schemas = {name: (sid, enc, raw) for sid, (name, enc, raw) in f.schemas.items()}
    channels = dict(f.channels)
    try:
        data.close()
    except BufferError:
        pass
    f.data = None
    w = McapWriter.__new__(McapWriter)
    w.path = Path(path)
    w._fh = open(path, 'r+b')
    w._fh.truncate(keep)
    w._fh.seek(keep)
    w._pos, w._data_crc = keep, crc
    w.schemas, w.channels = schemas, channels
    w.counts = {cid: stats.get(cid, (0,))[0] for cid in channels}
    starts = [v[1] for v in stats.values() if v[0]]
    ends = [v[2] for v in stats.values() if v[0]]
    w.start_ns = min(starts) if starts else None
    w.end_ns = max(ends) if ends else None
    w.message_count = sum(w.counts.values())
    w._chunk, w._chunk_index, w._chunk_t0, w._chunk_range = bytearray(), {}, None, None
    w.chunk_indexes, w.metadata_indexes = indexes, []
    w.failed, w.finished, w.on_chunk = None, False, None
    w.chunk_bytes, w.chunk_seconds = CHUNK_BYTES, CHUNK_SECONDS
    try:
        if metadata_pairs:
            w.add_metadata('rosbag2', metadata_pairs)
        w._finish()
        w.finished = True
    finally:
        w._fh.close()
        w._fh = None
    return tail


# -- sqlite3 ------------------------------------------------------------------------------------

class SqliteWriter:
    """A rosbag2 sqlite3 database being written (schema version 4), committed in bounded
    intervals (see the module docstring).
    """

    def __init__(self, path, commit_messages=COMMIT_MESSAGES, commit_seconds=CHUNK_SECONDS,
                 on_commit=None):
        import sqlite3
        self.path = Path(path)
        if self.path.exists():
            raise FileExistsError(17, 'File exists', str(self.path))
        self._db = sqlite3.connect(str(self.path), isolation_level=None)
        self.commit_messages = int(commit_messages)
        self.commit_seconds = float(commit_seconds)
        self.on_commit = on_commit
        self.failed = None
        self.topics = {}                      # name -> id
        self.counts = {}                      # id -> committed messages
        self._pending = []
        self._pending_t0 = None
        self.start_ns = self.end_ns = None
        self.message_count = 0
        self.definitions = set()
        try:
            db = self._db
            db.execute('PRAGMA journal_mode=DELETE')
            db.execute('PRAGMA synchronous=NORMAL')
            db.execute('PRAGMA cache_size=-65536')        # 64 MiB: a transaction never spills
            db.execute('BEGIN')
            db.execute('CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,'
                       'ros_distro TEXT NOT NULL);')
            db.execute('CREATE TABLE metadata(id INTEGER PRIMARY KEY,'
                       'metadata_version INTEGER NOT NULL,metadata TEXT NOT NULL);')
            db.execute('CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,'
                       'type TEXT NOT NULL,serialization_format TEXT NOT NULL,'
                       'offered_qos_profiles TEXT NOT NULL,type_description_hash TEXT NOT NULL);')
            db.execute('CREATE TABLE message_definitions(id INTEGER PRIMARY KEY,'
                       'topic_type TEXT NOT NULL,encoding TEXT NOT NULL,'
                       'encoded_message_definition TEXT NOT NULL,'
                       'type_description_hash TEXT NOT NULL);')
            db.execute('CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,'
                       'timestamp INTEGER NOT NULL, data BLOB NOT NULL);')
            db.execute('CREATE INDEX timestamp_idx ON messages (timestamp ASC);')
            db.execute('INSERT INTO schema (schema_version, ros_distro) VALUES (?, ?)',
                       (4, ROS_DISTRO))
            db.execute('COMMIT')
        except Exception as exc:
            self._fail(exc)

    def _fail(self, exc):
        self.failed = exc
        try:
            self._db.execute('ROLLBACK')
        except Exception:    # noqa: BLE001 -- no transaction open
            pass
        if is_full(exc) or 'full' in str(exc).lower():
            raise StorageFull(28, f'No space left on device writing {self.path}',
                              str(self.path)) from None
        raise exc

    def add_topic(self, name, msgtype, qos_text, digest, encoding, definition):
        """Add a topic (and its message definition, once per type); returns its id."""
        self.commit()
        db = self._db
        try:
            db.execute('BEGIN')
            cur = db.execute('INSERT INTO topics (name, type, serialization_format, '
                             'offered_qos_profiles, type_description_hash) VALUES '
                             '(?, ?, ?, ?, ?)', (name, msgtype, 'cdr', qos_text, digest))
            tid = cur.lastrowid
            if msgtype not in self.definitions:
                db.execute('INSERT INTO message_definitions (topic_type, encoding, '
                           'encoded_message_definition, type_description_hash) VALUES '
                           '(?, ?, ?, ?)', (msgtype, encoding, definition, digest))
                self.definitions.add(msgtype)
            db.execute('COMMIT')
        except Exception as exc:    # noqa: BLE001
            self._fail(exc)
        self.topics[name] = tid
        self.counts[tid] = 0
        return tid

    def write(self, topic_id, log_ns, data):
        """Queue one message; commits when enough are queued or the oldest is old enough."""
        if self.failed is not None:
            raise OSError(f'{self.path}: an earlier write failed')
        if self._pending_t0 is None:
            self._pending_t0 = time.monotonic()
        self._pending.append((topic_id, int(log_ns), bytes(data)))
        if len(self._pending) >= self.commit_messages or \
                time.monotonic() - self._pending_t0 >= self.commit_seconds:
            self.commit()

    def poll(self):
        """Commit if the oldest queued message is older than ``commit_seconds``."""
        if self._pending_t0 is not None and self.failed is None and \
                time.monotonic() - self._pending_t0 >= self.commit_seconds:
            self.commit()

    def commit(self):
        """Insert and commit the queued messages in one transaction."""
        if not self._pending or self.failed is not None:
            return
        rows = self._pending
        db = self._db
        try:
            db.execute('BEGIN')
            db.executemany('INSERT INTO messages (timestamp, topic_id, data) VALUES (?, ?, ?)',
                           [(t, tid, d) for tid, t, d in rows])
            db.execute('COMMIT')
        except Exception as exc:    # noqa: BLE001
            self._pending = []
            self._fail(exc)
        self._pending = []
        self._pending_t0 = None
        for tid, _, _ in rows:
            self.counts[tid] += 1
        times = [t for _, t, _ in rows]
        lo, hi = min(times), max(times)
        self.start_ns = lo if self.start_ns is None else min(self.start_ns, lo)
        self.end_ns = hi if self.end_ns is None else max(self.end_ns, hi)
        self.message_count += len(rows)
        if self.on_commit is not None:
            self.on_commit()

    def close(self, serialized_metadata=None):
        """Commit, store the serialized metadata (as rosbag2 does at the end), close."""
        if self._db is None:
            return
        try:
            if self.failed is None:
                self.commit()
                if serialized_metadata is not None:
                    try:
                        self._db.execute('INSERT INTO metadata (metadata_version, metadata) '
                                         'VALUES (?, ?)', (METADATA_VERSION, serialized_metadata))
                    except Exception as exc:    # noqa: BLE001
                        self._fail(exc)
        finally:
            self._db.close()
            self._db = None
