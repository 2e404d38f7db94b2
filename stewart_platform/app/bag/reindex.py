# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart bag reindex BAG``: make a bag whose recorder never closed it whole again.

ROS-free. As ``ros2 bag reindex``, it writes ``metadata.yaml`` anew from what the storage
files hold; and it finishes what the recorder could not:

* an mcap file without its end (a killed recorder, a full disk) is cut after its last complete
  record and gets its end (DataEnd, summary, footer: :func:`.storage.finish_cut_mcap`); the few
  bytes cut off (a partial chunk, unreadable) are kept beside it in ``<file>.cut`` (listed in
  the bag's manifest), so nothing is deleted;
* a sqlite3 database with an interrupted transaction is opened for writing, which rolls the
  transaction back (sqlite3's own recovery: the committed messages stay, the journal goes).

Only a bag that stewart wrote is changed (its manifest, :data:`stewart_sim.report.MANIFEST`);
any other bag is refused, untouched. A bag that is already whole is left as it is, except
for a ``metadata.yaml`` that disagrees with the storage, which is written anew. Corrupt files
(a chunk that fails its CRC, a malformed database) are refused: reindexing cannot repair them.
"""

import sys
from pathlib import Path

from stewart_platform.app.bag import BagError, bagio, mcap_index, storage

PROG = 'stewart bag reindex'


def configure_parser(parser):
    """Add the arguments of ``stewart bag reindex``."""
    parser.add_argument('bag', metavar='BAG', help='bag directory that stewart wrote')
    return parser


def _metadata_from(bag_dir, files, kind):
    """The metadata document of what the storage files hold (through :func:`bagio.open_bag`
    of the repaired files, each read whole).
    """
    entries, topics = [], {}
    for path in files:
        with bagio.open_bag(path) as b:
            entries.append((path.name, b.start_ns, b.end_ns, b.message_count))
            for name, t in b.topics.items():
                have = topics.get(name)
                if have is None:
                    topics[name] = [name, t.msgtype, t.qos, t.type_hash, t.count]
                else:
                    have[4] += t.count
    return storage.metadata_document(kind, entries, [tuple(v) for v in topics.values()])


def reindex(bag_path):
    """Repair the bag at ``bag_path`` (see the module docstring); returns what was done (a list
    of lines) and the message count.

    :raises BagError: not a bag that stewart wrote, or corrupt.
    """
    from stewart_sim.report import read_manifest, write_manifest
    p = Path(bag_path)
    if not p.is_dir():
        raise BagError(f'bag {bag_path}: not a bag directory')
    manifest = read_manifest(p)
    if manifest is None or manifest.get('kind') != 'bag':
        raise BagError(f'bag {bag_path}: not a bag that stewart wrote (no bag manifest): '
                       'reindex changes only its own bags (`stewart bag info` reads any)')
    files = [p / name for name in manifest['files'] if Path(name).suffix in ('.mcap', '.db3')]
    files = [f for f in files if f.is_file()]
    if not files:
        raise BagError(f'bag {bag_path}: its storage file is missing')
    done = []
    for path in files:
        if path.suffix == '.mcap':
            try:
                f = mcap_index.scan(path)
            except mcap_index.McapError as exc:
                raise BagError(f'bag {bag_path}: {path.name} is corrupt ({exc}); reindex cannot '
                               'repair it') from None
            if f.complete:
                f.data.close()
                continue
            n = sum(f.counts().values())
            tail = storage.finish_cut_mcap(path, f)
            if tail:
                cut = path.with_name(path.name + '.cut')
                cut.write_bytes(tail)
                if cut.name not in manifest['files']:
                    manifest['files'].append(cut.name)
                    write_manifest(p, manifest)
                done.append(f'{path.name}: {n} messages kept, its end written; the {len(tail)} '
                            f'bytes after the last complete record moved to {cut.name}')
            else:
                done.append(f'{path.name}: {n} messages kept, its end written')
        else:
            import sqlite3
            hot = [Path(f'{path}{s}') for s in ('-journal', '-wal')]
            if any(h.exists() and h.stat().st_size > 0 for h in hot):
                try:
                    db = sqlite3.connect(str(path))
                    db.execute('PRAGMA quick_check').fetchall()
                    db.close()
                except sqlite3.Error as exc:
                    raise BagError(f'bag {bag_path}: {path.name} cannot be recovered: {exc}') \
                        from None
                done.append(f'{path.name}: the interrupted transaction rolled back (the '
                            'committed messages kept)')
    kind = 'mcap' if files[0].suffix == '.mcap' else 'sqlite3'
    document = _metadata_from(p, files, kind)
    old = None
    try:
        old = (p / 'metadata.yaml').read_text()
    except OSError:
        pass
    if old != storage.metadata_yaml(document):
        storage.write_metadata_file(p, document)
        done.append('metadata.yaml written from the storage files')
    if manifest.get('state') != 'closed':
        manifest['state'] = 'closed'
        manifest['reindexed'] = True
        write_manifest(p, manifest)
    return done, document['message_count']


def command(args):
    """``stewart bag reindex BAG``: one line of what was done; returns 0."""
    done, n = reindex(args.bag)
    what = '; '.join(done) if done else 'already whole, nothing to do'
    print(f'{PROG}: {args.bag}: {n} messages: {what}')
    sys.stdout.flush()
    return 0
