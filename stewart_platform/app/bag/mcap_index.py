# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Fast reading of mcap storage files through their chunk and message indexes.

The records of unwanted channels are never looked at, and messages are sliced out of a memory
map: about five times faster than ``rosbags``' reader on the project's bags. Anything the fast
path does not expect raises :class:`NoFastPath`; the caller then falls back to ``rosbags``.
"""

import os

import numpy as np

_MCAP_MAGIC = b'\x89MCAP0\r\n'


class NoFastPath(Exception):
    """The mcap file lacks what the fast path needs (summary, chunk and message indexes)."""


def _u64(buf, pos):
    return int.from_bytes(buf[pos:pos + 8], 'little')


def _u32(buf, pos):
    return int.from_bytes(buf[pos:pos + 4], 'little')


def _string(buf, pos):
    n = _u32(buf, pos)
    return buf[pos + 4:pos + 4 + n].decode(), pos + 4 + n


def file_messages(path, topics):
    """``{topic: (log_ns list-like, [bytes])}`` of one mcap file, through its chunk and message
    indexes (the records of unwanted channels are never looked at).

    :raises NoFastPath: no summary, no chunk index, no message indexes, or anything
        unexpected (the caller falls back to :meth:`Bag.messages`).
    """
    import mmap
    with open(path, 'rb') as fh:
        size = os.fstat(fh.fileno()).st_size
        if size < 8 + 29 + 8:
            raise NoFastPath('too short')
        # mapped, not read: messages are sliced out of it (closed when the last view goes)
        data = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
    if data[:8] != _MCAP_MAGIC or data[-8:] != _MCAP_MAGIC:
        raise NoFastPath('magic')
    footer = len(data) - 8 - 29
    if data[footer] != 0x02:
        raise NoFastPath('footer')
    summary_start = _u64(data, footer + 9)
    if not summary_start:
        raise NoFastPath('no summary')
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
        raise NoFastPath('no chunk index')
    wanted = {cid: t for cid, t in channels.items() if t in topics}
    out = {t: ([], []) for t in topics}
    decompress = None
    for start, index, _compression, _csize, _usize in chunks:
        if data[start] != 0x06:
            raise NoFastPath('chunk offset')
        body = start + 9
        comp, q = _string(data, body + 28)
        rec_len = _u64(data, q)
        q += 8
        if comp:
            if decompress is None:
                try:
                    from rosbags.rosbag2.storage_mcap import decompress
                except ImportError:
                    raise NoFastPath('compression') from None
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
                raise NoFastPath('message index')
            n_bytes = _u32(data, at + 11)
            entries = np.frombuffer(data, dtype='<u8', count=n_bytes // 8,
                                    offset=at + 15).reshape(-1, 2)
            if entries.shape[0] == 0:
                continue
            offs = entries[:, 1].astype(np.int64)
            if np.any(offs + 31 > arr.size) or np.any(arr[offs] != 0x05) or \
                    np.any(arr[offs + 9] + 256 * arr[offs + 10].astype(np.int64) != cid):
                raise NoFastPath('message offsets')
            lengths = arr[offs[:, None] + np.arange(1, 9)].copy().view('<u8')[:, 0]
            ends = offs + 9 + lengths.astype(np.int64)
            if np.any(ends > arr.size):
                raise NoFastPath('message length')
            out[topic][0].append(entries[:, 0].astype(np.int64))
            out[topic][1].extend([recs[a:b] for a, b in zip((offs + 31).tolist(),
                                                            ends.tolist())])
    return out
