# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Reading mcap storage files: every chunk checked, a file without its end read up to where it
stops.

:func:`scan` walks the data section record by record (chunks are skipped over by their
length, not parsed message by message): schemas, channels and metadata records, each chunk's
CRC-32 (when the writer stored one; rosbag2 Jazzy's default writes 0, the project's writer
always does), the data section's CRC-32 in DataEnd and the summary's in the Footer. A file
that ends before its Footer (a recorder killed, or out of disk space) is *incomplete*: what
lies before the first cut record is read, and the file is reported as such. A file that has
its end but a record that does not fit, a chunk whose CRC fails, or an unknown compression is
*corrupt*: :class:`McapError`.

Messages are sliced out of a memory map through each chunk's message indexes, checked against
the chunk (every indexed offset is a message record of that channel with that log time, and
the indexed records, with the chunk's schema and channel records between them, tile the chunk
exactly); a chunk whose indexes do not check out is read record by record. The summary
section is never needed: a file is read the same with or without it.
"""

import mmap
import os
import zlib
from dataclasses import dataclass, field

import numpy as np

MAGIC = b'\x89MCAP0\r\n'
#: Largest record accepted [bytes] (a chunk is at most a few MiB).
MAX_RECORD = 1 << 34


class McapError(Exception):
    """The file is not an mcap file, or a part of it is corrupt (one line)."""


def _u16(buf, pos):
    return int.from_bytes(buf[pos:pos + 2], 'little')


def _u32(buf, pos):
    return int.from_bytes(buf[pos:pos + 4], 'little')


def _u64(buf, pos):
    return int.from_bytes(buf[pos:pos + 8], 'little')


def _string(buf, pos, end):
    n = _u32(buf, pos)
    if pos + 4 + n > end:
        raise McapError('a string runs past its record')
    return bytes(buf[pos + 4:pos + 4 + n]).decode('utf-8', 'replace'), pos + 4 + n


def _strmap(buf, pos, end):
    n = _u32(buf, pos)
    stop = pos + 4 + n
    if stop > end:
        raise McapError('a map runs past its record')
    pos += 4
    out = {}
    while pos < stop:
        k, pos = _string(buf, pos, stop)
        v, pos = _string(buf, pos, stop)
        out[k] = v
    return out, stop


def decompress(data, compression, size):
    """Decompress a chunk's records (``''``, ``'zstd'`` or ``'lz4'``)."""
    if compression == '':
        return data
    try:
        if compression == 'zstd':
            # backports.zstd: rosbags' own zstd (both dependency sets have it).  One byte
            # more than declared is enough to see a chunk that is too long.
            from backports import zstd
            out = zstd.ZstdDecompressor().decompress(bytes(data), max_length=size + 1)
        elif compression == 'lz4':
            import lz4.frame
            out = lz4.frame.decompress(bytes(data))
        else:
            raise McapError(f'unknown chunk compression {compression!r}')
    except McapError:
        raise
    except Exception as exc:    # noqa: BLE001 -- any decoder failure means a corrupt chunk
        raise McapError(f'a {compression} chunk does not decompress: {exc}') from None
    if len(out) != size:
        raise McapError(f'a chunk decompresses to {len(out)} bytes, not {size}')
    return out


@dataclass
class Chunk:
    """One chunk: where it is, its time range, and its message indexes (channel -> offset)."""

    offset: int
    body: int
    records_at: int
    records_len: int
    compression: str
    size: int
    crc: int
    start_ns: int
    end_ns: int
    indexes: dict = field(default_factory=dict)


@dataclass
class McapFile:
    """What :func:`scan` found in one file.

    :ivar complete: the file has its end (DataEnd, summary, Footer, magic).
    :ivar problems: why it is not complete (empty when it is).
    :ivar warnings: things found that do not affect the messages (a summary whose CRC fails).
    :ivar schemas: ``{id: (name, encoding, data)}``.
    :ivar channels: ``{id: (topic, schema id, message encoding, metadata dict)}``.
    :ivar metadata: ``[(name, dict), ...]`` Metadata records.
    :ivar valid_end: offset after the last complete record of the data section.
    :ivar crc_checked: chunks whose CRC was checked (not 0 in the file).
    """

    path: str
    data: object = None
    complete: bool = False
    problems: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    schemas: dict = field(default_factory=dict)
    channels: dict = field(default_factory=dict)
    metadata: list = field(default_factory=list)
    chunks: list = field(default_factory=list)
    loose: list = field(default_factory=list)      # (channel, log_ns, start, end) outside chunks
    valid_end: int = 8
    data_end_pos: int = None
    crc_checked: int = 0
    stats: dict = field(default_factory=dict)     # channel id -> [count, first ns, last ns]

    def topics(self):
        """``{channel id: topic}``."""
        return {cid: c[0] for cid, c in self.channels.items()}

    def schema_name(self, cid):
        """The type name of a channel ('' when its schema is missing)."""
        sid = self.channels[cid][1]
        return self.schemas.get(sid, ('',))[0]

    # -- messages ---------------------------------------------------------------------------
    def _chunk_records(self, ch):
        raw = memoryview(self.data)[ch.records_at:ch.records_at + ch.records_len]
        return decompress(raw, ch.compression, ch.size) if ch.compression else raw

    def _chunk_messages(self, ch):
        recs = self._chunk_records(ch)
        return recs, chunk_messages(self.data, recs, ch)[:4]

    def counts(self):
        """``{channel id: messages}``."""
        return {cid: self.stats.get(cid, (0,))[0] for cid in self.channels}

    def time_range(self, cid):
        """``(first, last)`` log time [ns] of a channel's messages, or ``None``."""
        st = self.stats.get(cid)
        return None if st is None or not st[0] else (st[1], st[2])

    def messages(self, channel_ids):
        """``{channel id: (log ns (N,) int64, [bytes] N)}`` in file order."""
        wanted = set(channel_ids)
        out = {cid: ([], []) for cid in wanted}
        for ch in self.chunks:
            recs, (cids, t, starts, ends) = self._chunk_messages(ch)
            for cid in wanted:
                sel = np.flatnonzero(cids == cid)
                if sel.size == 0:
                    continue
                out[cid][0].append(t[sel])
                a, b = starts[sel].tolist(), ends[sel].tolist()
                out[cid][1].extend(bytes(recs[x:y]) for x, y in zip(a, b))
        for cid, t, a, b in self.loose:
            if cid in wanted:
                out[cid][0].append(np.array([t], dtype=np.int64))
                out[cid][1].append(bytes(self.data[a:b]))
        return {cid: (np.concatenate(v[0]) if v[0] else np.zeros(0, np.int64), v[1])
                for cid, v in out.items()}


def _indexed_messages(data, recs, ch):
    """The chunk's messages from its message indexes, or ``None`` when they do not check out
    against the chunk's records (see the module docstring).
    """
    if not ch.indexes:
        return None
    cids, times, offs = [], [], []
    for cid, at in ch.indexes.items():
        if at + 15 > len(data) or data[at] != 0x07 or _u16(data, at + 9) != cid:
            return None
        n = _u32(data, at + 11)
        if n % 16 or at + 15 + n > len(data) or _u64(data, at + 1) != 6 + n:
            return None
        e = np.frombuffer(data, dtype='<u8', count=n // 16 * 2, offset=at + 15).reshape(-1, 2)
        cids.append(np.full(e.shape[0], cid, dtype=np.int64))
        times.append(e[:, 0].astype(np.int64))
        offs.append(e[:, 1].astype(np.int64))
    if not cids:
        return None
    cids, times, offs = np.concatenate(cids), np.concatenate(times), np.concatenate(offs)
    arr = np.frombuffer(recs, dtype=np.uint8)
    size = arr.size
    if offs.size and (np.any(offs < 0) or np.any(offs + 31 > size)):
        return None
    if offs.size:
        if np.any(arr[offs] != 0x05):
            return None
        rec_cid = arr[offs + 9].astype(np.int64) + 256 * arr[offs + 10].astype(np.int64)
        if np.any(rec_cid != cids):
            return None
        lengths = arr[offs[:, None] + np.arange(1, 9)].copy().view('<u8')[:, 0].astype(np.int64)
        log = arr[offs[:, None] + np.arange(15, 23)].copy().view('<u8')[:, 0].astype(np.int64)
        if np.any(log != times) or np.any(lengths < 22):
            return None
        ends = offs + 9 + lengths
        if np.any(ends > size):
            return None
    else:
        ends = offs
    # the indexed records and the non-message records between them tile the chunk
    order = np.argsort(offs, kind='stable')
    so, se = offs[order], ends[order]
    bounds = np.concatenate([[0], se])
    starts_next = np.concatenate([so, [size]])
    gaps = []
    for g in np.flatnonzero(bounds != starts_next).tolist():
        a, b = int(bounds[g]), int(starts_next[g])
        if a > b:
            return None                          # overlapping records
        pos = a
        while pos < b:
            if pos + 9 > b:
                return None
            op, n = recs[pos], _u64(recs, pos + 1)
            if op == 0x05 or pos + 9 + n > b:
                return None                      # an unindexed message, or a bad length
            gaps.append(pos)
            pos += 9 + n
    return cids, times, offs + 31, ends, gaps


def _walk_messages(recs):
    """The chunk's messages, record by record (and where its other records are)."""
    cids, times, starts, ends, others = [], [], [], [], []
    pos, size = 0, len(recs)
    while pos < size:
        if pos + 9 > size:
            raise McapError('a chunk ends inside a record header')
        op, n = recs[pos], _u64(recs, pos + 1)
        if pos + 9 + n > size:
            raise McapError('a record runs past the end of its chunk')
        if op == 0x05:
            if n < 22:
                raise McapError('a message record is too short')
            cids.append(_u16(recs, pos + 9))
            times.append(_u64(recs, pos + 15))
            starts.append(pos + 31)
            ends.append(pos + 9 + n)
        else:
            others.append(pos)
        pos += 9 + n
    return (np.array(cids, dtype=np.int64), np.array(times, dtype=np.int64),
            np.array(starts, dtype=np.int64), np.array(ends, dtype=np.int64), others)


def _parse_schema_channel(f, buf, body, end, op):
    if op == 0x03:
        sid = _u16(buf, body)
        name, q = _string(buf, body + 2, end)
        enc, q = _string(buf, q, end)
        n = _u32(buf, q)
        if q + 4 + n > end:
            raise McapError('a schema record runs past its end')
        new = (name, enc, bytes(buf[q + 4:q + 4 + n]))
        if f.schemas.get(sid, new) != new:
            raise McapError(f'schema {sid} is defined twice, differently')
        f.schemas[sid] = new
    else:
        cid = _u16(buf, body)
        sid = _u16(buf, body + 2)
        topic, q = _string(buf, body + 4, end)
        enc, q = _string(buf, q, end)
        meta, q = _strmap(buf, q, end)
        new = (topic, sid, enc, meta)
        if f.channels.get(cid, new) != new:
            raise McapError(f'channel {cid} is defined twice, differently')
        f.channels[cid] = new


def chunk_messages(data, recs, ch):
    """``(channel ids, log times, starts, ends, offsets of the other records)`` of a chunk:
    through its message indexes when they check out, else record by record.
    """
    got = _indexed_messages(data, recs, ch)
    return got if got is not None else _walk_messages(recs)


def _finalize(f, ch):
    """Schemas and channels of a chunk (its non-message records); counts and time ranges."""
    recs = f._chunk_records(ch)
    cids, times, _, _, others = chunk_messages(f.data, recs, ch)
    for pos in others:
        op, n = recs[pos], _u64(recs, pos + 1)
        if op in (0x03, 0x04):
            _parse_schema_channel(f, recs, pos + 9, pos + 9 + n, op)
    for cid in np.unique(cids).tolist():
        sel = times[cids == cid]
        c = f.stats.setdefault(cid, [0, None, None])
        c[0] += int(sel.size)
        lo, hi = int(sel.min()), int(sel.max())
        c[1] = lo if c[1] is None else min(c[1], lo)
        c[2] = hi if c[2] is None else max(c[2], hi)


def _has_end(data):
    size = len(data)
    return size >= 16 + 29 and data[size - 8:] == MAGIC and data[size - 8 - 29] == 0x02


def scan(path):
    """Read the structure of an mcap file (see the module docstring).

    :returns: :class:`McapFile`.
    :raises McapError: not an mcap file, or corrupt.
    :raises OSError: it cannot be read.
    """
    f = McapFile(str(path))
    with open(path, 'rb') as fh:
        size = os.fstat(fh.fileno()).st_size
        if size < 8:
            raise McapError(f'{size} bytes: too short for an mcap file')
        data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    f.data = data
    if data[:8] != MAGIC:
        raise McapError('it does not start with the mcap magic: not an mcap file')
    has_end = _has_end(data)

    def cut(why):
        """The data section stops early: incomplete if the file has no end, else corrupt."""
        if has_end:
            raise McapError(f'{why} (the file has its end, so this is not a cut file)')
        f.problems.append(f'{why} (its writer did not close it); read up to byte '
                          f'{f.valid_end} of {size}')

    pos = 8
    data_end = None
    first = True
    while True:
        if pos + 9 > size:
            cut(f'the file stops after its last complete record, at byte {pos}, without its '
                'end' if pos == size else f'a record header is cut at byte {pos}')
            break
        op, n = data[pos], _u64(data, pos + 1)
        body, end = pos + 9, pos + 9 + n
        if n > MAX_RECORD or end > size:
            cut(f'record 0x{op:02x} at byte {pos} runs past the end of the file')
            break
        if first and op != 0x01:
            raise McapError('its first record is not a Header')
        first = False
        try:
            if op in (0x03, 0x04):
                _parse_schema_channel(f, data, body, end, op)
            elif op == 0x06:
                ch = _read_chunk_header(data, pos, body, end)
                recs = memoryview(data)[ch.records_at:ch.records_at + ch.records_len]
                if ch.compression:
                    recs = decompress(recs, ch.compression, ch.size)
                elif ch.size != ch.records_len:
                    raise McapError(f'chunk at byte {pos}: uncompressed size {ch.size} is not '
                                    f'its {ch.records_len} bytes')
                if ch.crc:
                    if zlib.crc32(recs) != ch.crc:
                        raise McapError(f'chunk at byte {pos} fails its CRC check')
                    f.crc_checked += 1
                f.chunks.append(ch)
            elif op == 0x07:
                if not f.chunks or n < 6:
                    raise McapError(f'a message index at byte {pos} follows no chunk')
                cid = _u16(data, body)
                f.chunks[-1].indexes.setdefault(cid, pos)
            elif op == 0x05:
                if n < 22:
                    raise McapError(f'message record at byte {pos} is too short')
                cid, t = _u16(data, body), _u64(data, body + 6)
                f.loose.append((cid, t, body + 22, end))
                c = f.stats.setdefault(cid, [0, t, t])
                c[0], c[1], c[2] = c[0] + 1, min(c[1], t), max(c[2], t)
            elif op == 0x0C:
                name, q = _string(data, body, end)
                meta, _ = _strmap(data, q, end)
                f.metadata.append((name, meta))
            elif op == 0x0F:
                crc = _u32(data, body) if n >= 4 else 0
                if crc and zlib.crc32(memoryview(data)[:pos]) != crc:
                    raise McapError('the data section fails its CRC check')
                data_end = pos
                f.data_end_pos = pos
                f.valid_end = end
                break
            elif op == 0x02:
                break
        except McapError as exc:
            if not has_end and 'CRC' not in str(exc):
                cut(f'record 0x{op:02x} at byte {pos} is malformed ({exc})')
                break
            raise
        f.valid_end = end
        pos = end
    for ch in f.chunks:
        _finalize(f, ch)
    unknown = sorted(set(f.stats) - set(f.channels))
    if unknown:
        raise McapError(f'messages of channel {unknown[0]}, which no channel record defines')
    if data_end is not None and not has_end:
        f.problems.append('the summary and footer after DataEnd are missing or cut (the writer '
                          'did not finish closing it)')
    if has_end and data_end is None:
        raise McapError('the file has its end but no DataEnd record')
    if has_end and data_end is not None:
        footer = size - 8 - 29
        summary_start = _u64(data, footer + 9)
        crc = _u32(data, footer + 25)
        if summary_start and not f.valid_end <= summary_start <= footer:
            f.warnings.append('the footer points outside the file (summary ignored)')
        elif crc:
            start = summary_start or footer
            if zlib.crc32(memoryview(data)[start:footer + 25]) != crc:
                f.warnings.append('the summary section fails its CRC check (not used: the '
                                  'data section was read)')
    f.complete = not f.problems
    return f


def _read_chunk_header(data, pos, body, end):
    if end - body < 8 + 8 + 8 + 4 + 4 + 8:
        raise McapError(f'chunk at byte {pos} is too short')
    start_ns, end_ns = _u64(data, body), _u64(data, body + 8)
    size, crc = _u64(data, body + 16), _u32(data, body + 24)
    comp, q = _string(data, body + 28, end)
    if q + 8 > end:
        raise McapError(f'chunk at byte {pos} is too short')
    rec_len = _u64(data, q)
    if q + 8 + rec_len != end:
        raise McapError(f'chunk at byte {pos}: its records do not fill it')
    if comp not in ('', 'zstd', 'lz4'):
        raise McapError(f'chunk at byte {pos}: unknown compression {comp!r}')
    if size > MAX_RECORD:
        raise McapError(f'chunk at byte {pos}: uncompressed size {size} is absurd')
    return Chunk(pos, body, q + 8, rec_len, comp, size, crc, start_ns, end_ns)
