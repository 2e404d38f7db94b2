# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Bags that survive what happens to recordings (issue 15 items 7-11, issue 14 item 6).

Real processes, real files, a real full disk:

* a writer process SIGKILLed mid-run (mcap and sqlite3) loses at most about a second; ``bag
  info`` shows what is there and says it is incomplete, ``bag analyze`` refuses it with one
  line, ``bag reindex`` makes it whole, and every message recovered is the one written;
* the same for the real recorder (``python -m stewart_platform.app.bag.record``, a publisher
  process streaming at 1 kHz), SIGKILLed (``ros`` tests);
* a disk that fills up (a 4 MiB tmpfs in a private mount namespace, root only): the writer and
  the real recorder stop cleanly with one line, and the bag keeps what was written;
* chunk CRCs written and checked; a corrupt ``metadata.yaml`` never shows its numbers;
* ``--force`` replaces only a bag that stewart wrote;
* the layout of rosbag2 Jazzy (its own test bag in ``test/fixtures/rosbag2/``).
"""

import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import numpy as np
import pytest

from stewart_platform.app.bag import bagio
from stewart_platform.app.bag import synthetic as syn

REPO = Path(__file__).resolve().parent.parent
FIXTURES = REPO / 'test' / 'fixtures' / 'rosbag2'
DIMS = (('leg', 6, 18), ('field', 3, 3))


def _env():
    env = dict(os.environ, PYTHONUNBUFFERED='1', MPLBACKEND='Agg')
    env['PYTHONPATH'] = os.pathsep.join([str(REPO)] + [p for p in [env.get('PYTHONPATH')] if p])
    return env


class _Done:
    """The result of one command line of :func:`_cli` (as subprocess.CompletedProcess)."""

    def __init__(self, r):
        self.returncode, self.stdout, self.stderr = r['status'], r['stdout'], r['stderr']


def _cli(tmp_path, *cases):
    """Run ``stewart`` command lines in order, in one interpreter (``test/cli_driver.py``)."""
    from test_cli_bounds import run_driver
    return [_Done(r) for r in run_driver([list(c) for c in cases], tmp_path, timeout=120)]


def _stewart(*args, timeout=180):
    return subprocess.run([sys.executable, '-m', 'stewart_platform.app.cli', *map(str, args)],
                          capture_output=True, text=True, env=_env(), cwd=REPO, timeout=timeout)


def _error_line(proc):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = [ln for ln in proc.stderr.splitlines() if not ln.startswith('stewart: warning:')]
    assert len(lines) == 1 and lines[0].startswith('stewart: error: '), proc.stderr
    return lines[0]


def _lengths(bag_path):
    """The recovered leg lengths' sample numbers i (length = 1.25 + 1e-6 i)."""
    with bagio.open_bag(bag_path) as bag:
        topic = bag.resolve('leg_state')
        _, datas = bag.raw(topic)
    values, _ = bagio.float64_arrays(datas, (6, 3))
    return np.rint((values[:, 0, 0] - 1.25) * 1e6).astype(np.int64)


WRITER = r"""
import sys, time
import numpy as np
from stewart_platform.app.bag import bagio
path, storage, rate = sys.argv[1], sys.argv[2], float(sys.argv[3])
w = bagio.BagWriter(path, storage)
w.add_topic('/leg_state', bagio.FLOAT64_ARRAY)
w.add_topic('/clock', bagio.CLOCK)
dims = (('leg', 6, 18), ('field', 3, 3))
t0 = time.monotonic()
i = 0
while True:
    due = t0 + i / rate
    if time.monotonic() < due:
        time.sleep(max(0.0, min(0.005, due - time.monotonic())))
        w.poll()
        continue
    t = int(i * 1e9 / rate)
    w.write('/leg_state', t, bagio.array_message([1.25 + 1e-6 * i, 0.0, 3e6] * 6, dims))
    w.write('/clock', t, bagio.clock_message(t))
    i += 1
    if i % 200 == 0:
        print('written', i, flush=True)
"""


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkilled_writer_loses_at_most_about_a_second(tmp_path, storage):
    bag = tmp_path / 'bag'
    proc = subprocess.Popen([sys.executable, '-c', WRITER, str(bag), storage, '1000'],
                            stdout=subprocess.PIPE, text=True, env=_env(), cwd=REPO)
    written = 0
    try:
        for line in proc.stdout:
            written = int(line.split()[1])
            if written >= 3000:
                break
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert written >= 3000
    info, analysed_cut, fixed, info2, analysed, again = _cli(
        tmp_path, ['bag', 'info', bag, '--json'], ['bag', 'analyze', bag, '--out', tmp_path / 'a'],
        ['bag', 'reindex', bag], ['bag', 'info', bag, '--json'],
        ['bag', 'analyze', bag, '--out', tmp_path / 'b', '--no-plots', '--json'],
        ['bag', 'reindex', bag])
    assert info.returncode == 0, info.stderr
    d = json.loads(info.stdout)
    assert d['complete'] is False and d['problems'], d
    assert 'incomplete' in info.stderr and 'reindex' in info.stderr
    counts = {t['name']: t['count'] for t in d['topics']}
    got = _lengths(bag)
    # the messages recovered are exactly the first ones written, and at most about a second
    # (1000 samples at 1 kHz, plus what was written after the last report) is lost
    np.testing.assert_array_equal(got, np.arange(got.size))
    assert counts['/leg_state'] == got.size >= written - 1300, (got.size, written)
    line = _error_line(analysed_cut)
    assert 'incomplete' in line and 'reindex' in line
    assert not (tmp_path / 'a').exists()
    assert fixed.returncode == 0, fixed.stderr
    d2 = json.loads(info2.stdout)
    assert d2['complete'] is True and d2['warnings'] == []
    assert {t['name']: t['count'] for t in d2['topics']} == counts
    np.testing.assert_array_equal(_lengths(bag), got)
    assert analysed.returncode == 0, analysed.stderr
    assert json.loads(analysed.stdout)['samples'] == got.size
    assert again.returncode == 0 and 'nothing to do' in again.stdout   # a whole bag: untouched


def _tmpfs_available():
    if os.geteuid() != 0 or shutil.which('unshare') is None:
        return False
    probe = subprocess.run(['unshare', '-m', 'sh', '-c', 'mount -t tmpfs -o size=64k tmpfs /mnt'],
                           capture_output=True, timeout=30)
    return probe.returncode == 0


TMPFS = pytest.mark.skipif(not _tmpfs_available(),
                           reason='a full disk needs root and unshare -m (a private tmpfs)')

FILLER = r"""
import sys
import numpy as np
from stewart_platform.app.bag import bagio, storage as st
path, storage = sys.argv[1], sys.argv[2]
w = bagio.BagWriter(path, storage)
w.add_topic('/leg_state', bagio.FLOAT64_ARRAY)
dims = (('leg', 6, 18), ('field', 3, 3))
i = 0
try:
    while True:
        w.write('/leg_state', i * 1000000, bagio.array_message([1.25 + 1e-6 * i, 0.0, 3e6] * 6,
                                                               dims))
        i += 1
except st.StorageFull as exc:
    print('full after', i, exc, flush=True)
w.close()
print('closed', w.failed is not None, flush=True)
"""


@TMPFS
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_full_disk_keeps_what_was_written(tmp_path, storage):
    mnt = tmp_path / 'mnt'
    mnt.mkdir()
    script = tmp_path / 'filler.py'
    script.write_text(FILLER)
    shell = (f'mount -t tmpfs -o size=4m tmpfs {mnt} && {sys.executable} {script} {mnt}/bag '
             f'{storage}; rc=$?; cp -a {mnt}/bag {tmp_path}/bag; exit $rc')
    proc = subprocess.run(['unshare', '-m', 'sh', '-c', shell], capture_output=True, text=True,
                          env=_env(), cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert 'Traceback' not in proc.stderr
    full = [ln for ln in proc.stdout.splitlines() if ln.startswith('full after')]
    assert full and 'No space left on device' in full[0], proc.stdout
    written = int(full[0].split()[2])
    got = _lengths(tmp_path / 'bag')
    np.testing.assert_array_equal(got, np.arange(got.size))
    # what was flushed before the disk filled is kept: all but the chunk (or the commit) that
    # did not fit
    per_chunk = 768 * 1024 // 200 if storage == 'mcap' else 2000
    assert written - per_chunk <= got.size <= written, (got.size, written)
    with bagio.open_bag(tmp_path / 'bag') as b:
        if not b.complete:                  # no room even for the end: reindex finishes it
            assert _stewart('bag', 'reindex', tmp_path / 'bag').returncode == 0
    with bagio.open_bag(tmp_path / 'bag') as b:
        assert b.complete and b.topics['/leg_state'].count == got.size


def _chunks(path):
    """``(crc stored, crc of the records)`` of every chunk, by the mcap library's own parser."""
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader
    with open(path, 'rb') as fh:
        return [(r.uncompressed_crc, zlib.crc32(r.data))
                for r in StreamReader(fh, emit_chunks=True).records if isinstance(r, Chunk)]


def _synthetic(path, k=3000, storage='mcap'):
    ls = np.zeros((k, 6, 3))
    ls[:, :, 0] = 1.25 + 1e-6 * np.arange(k)[:, None]
    ls[:, :, 2] = 3e6
    syn.write_run_bag(path, 1e-3, ls, np.zeros((k, 6)), storage=storage, force=True)
    return ls


def test_chunks_carry_crcs_and_a_flipped_bit_is_refused(tmp_path):
    _synthetic(tmp_path / 'b')
    mcap = next((tmp_path / 'b').glob('*.mcap'))
    crcs = _chunks(mcap)
    assert crcs and all(stored == actual != 0 for stored, actual in crcs)
    data = bytearray(mcap.read_bytes())
    # a bit of a pressure inside the first chunk (a sample's float64): still a finite value
    at = data.find(struct.pack('<d', 3e6), 4096)
    data[at + 3] ^= 0x10
    mcap.write_bytes(bytes(data))
    line = _error_line(_cli(tmp_path, ['bag', 'info', tmp_path / 'b'])[0])
    assert 'CRC' in line and str(tmp_path / 'b') in line


def test_corrupt_metadata_numbers_are_never_shown(tmp_path):
    ls = _synthetic(tmp_path / 'b', k=500)
    meta = tmp_path / 'b' / 'metadata.yaml'
    text = meta.read_text()
    text = text.replace('message_count: 500', 'message_count: 1000000000000')
    text = text.replace('nanoseconds_since_epoch: 0',
                        'nanoseconds_since_epoch: -1000000000000000000')
    meta.write_text(text)
    proc, = _cli(tmp_path, ['bag', 'info', tmp_path / 'b', '--json'])
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    counts = {t['name']: t['count'] for t in d['topics']}
    assert counts['/leg_state'] == len(ls) and d['start_ns'] == 0
    assert d['end_ns'] == int((len(ls) - 1) * 1e6)
    assert d['messages'] == sum(counts.values()) < 10 ** 6
    assert d['warnings'] and 'disagrees' in d['warnings'][-1]
    figures = json.dumps({k: v for k, v in d.items() if k != 'warnings'})
    assert '1000000000000' not in figures and '-1000000000000000000' not in figures
    assert 'stewart: warning:' in proc.stderr              # said, as what metadata.yaml says


def test_decoded_values_outside_physical_ranges_are_refused(tmp_path):
    k = 200
    ls = np.zeros((k, 6, 3))
    ls[:, :, 0] = 1.25
    ls[:, :, 2] = 3e6
    ls[123, 2, 2] = 1.19e45                    # the pressure of the issue: finite, absurd
    syn.write_run_bag(tmp_path / 'b', 1e-3, ls, np.zeros((k, 6)))
    u = np.zeros((k, 6))
    u[7, 0] = 3.0                              # a valve command beyond full scale
    ls[123, 2, 2] = 3e6
    syn.write_run_bag(tmp_path / 'c', 1e-3, ls, u)
    first, second = _cli(tmp_path, ['bag', 'analyze', tmp_path / 'b', '--out', tmp_path / 'a'],
                         ['bag', 'analyze', tmp_path / 'c', '--out', tmp_path / 'a'])
    line = _error_line(first)
    assert 'message 123' in line and 'leg C' in line and '1.19e+45' in line
    line = _error_line(second)
    assert 'valve_command message 7' in line and 'command of leg A = 3' in line


def test_force_replaces_only_what_stewart_wrote(tmp_path):
    from test_cli_bounds import run_driver
    foreign = tmp_path / 'notes'
    foreign.mkdir()
    (foreign / 'thesis.tex').write_text('years of work')
    a_file = tmp_path / 'file.txt'
    a_file.write_text('keep me')
    ours = tmp_path / 'ours'
    _synthetic(ours, k=10)
    ros2_bag = tmp_path / 'ros2_bag'
    shutil.copytree(FIXTURES / 'talker_mcap', ros2_bag)
    got = run_driver([['bag', 'record', foreign, '--force'],
                      ['run', '--record', a_file, '--force'],
                      ['bag', 'record', a_file, '--force'],
                      ['bag', 'record', ros2_bag, '--force'],
                      ['bag', 'record', ours, '--force'],
                      ['bag', 'analyze', ours, '--out', foreign, '--force', '--no-plots']],
                     tmp_path)
    for r in got[:4]:
        assert r['status'] == 2 and 'never' in r['stderr'], r
    assert got[4]['status'] == 'would start', got[4]
    assert got[5]['status'] == 0, got[5]
    assert (foreign / 'thesis.tex').read_text() == 'years of work'
    assert a_file.read_text() == 'keep me'
    assert sorted(p.name for p in ros2_bag.iterdir()) == ['metadata.yaml', 'talker.mcap']
    # the analysis wrote its own files beside the foreign one; a second run replaces only them
    (foreign / 'report.md').unlink()
    (foreign / 'report.md').write_text('mine now')
    again = run_driver([['bag', 'analyze', ours, '--out', foreign, '--force', '--no-plots']],
                       tmp_path)[0]
    assert again['status'] == 2 and 'report.md' in again['stderr'], again
    assert (foreign / 'report.md').read_text() == 'mine now'


def test_out_paths_that_are_mistakes(tmp_path):
    from test_cli_bounds import run_driver
    got = run_driver([['experiment', 'modes', '--out', ''], ['experiment', 'modes', '--out', '/'],
                      ['demo', '--out', '/', '--no-pipeline'],
                      ['bag', 'analyze', str(FIXTURES / 'talker_mcap'), '--out', '']],
                     tmp_path)
    for r, why in zip(got, ('empty', 'root', 'root', 'empty')):
        assert r['status'] == 2 and why in r['stderr'], r


# -- the layout of rosbag2 Jazzy ---------------------------------------------------------------

JAZZY = FIXTURES / 'topics_and_services_mcap'
#: rosbag2_storage/yaml.hpp (jazzy): the order of BagMetadata's fields as rosbag2 writes them.
METADATA_KEYS = ['version', 'storage_identifier', 'duration', 'starting_time', 'message_count',
                 'topics_with_message_count', 'compression_format', 'compression_mode',
                 'relative_file_paths', 'files', 'custom_data', 'ros_distro']


def _keys_by_indent(text):
    """The keys of a YAML text as ``[(indent, key), ...]`` in order (block style only)."""
    out = []
    for line in text.splitlines():
        body = line.lstrip(' ')
        indent = len(line) - len(body)
        if body.startswith('- '):
            body, indent = body[2:], indent + 2
        if ':' in body and not body.startswith(('"', "'")):
            out.append((indent, body.split(':', 1)[0]))
    return out


def test_metadata_yaml_is_laid_out_as_rosbag2_jazzy_writes_it(tmp_path):
    _synthetic(tmp_path / 'b', k=20)
    ours = (tmp_path / 'b' / 'metadata.yaml').read_text()
    ref = (JAZZY / 'metadata.yaml').read_text()
    top = [k for i, k in _keys_by_indent(ours) if i == 2]
    assert top == METADATA_KEYS == [k for i, k in _keys_by_indent(ref) if i == 2]
    assert 'ros_distro: jazzy' in ours and 'version: 9' in ours and 'rosbags' not in ours
    # yaml-cpp's block style: sequences indented under their key, the empty map as ~, no final
    # newline; the same lines as rosbag2's wherever the two formats (8 there, 9 here) agree
    for line in ('  custom_data: ~', '  compression_format: ""', '  compression_mode: ""',
                 '  topics_with_message_count:', '    - topic_metadata:',
                 '        serialization_format: cdr', '  relative_file_paths:', '  files:'):
        assert line in ref.splitlines() and line in ours.splitlines(), line
    assert not ours.endswith('\n') and not ref.endswith('\n')
    entry = [k for i, k in _keys_by_indent(ours) if i == 8][:5]
    assert entry == ['name', 'type', 'serialization_format', 'offered_qos_profiles',
                     'type_description_hash']
    assert entry == [k for i, k in _keys_by_indent(ref) if i == 8][:5]
    import yaml
    info = yaml.safe_load(ours)['rosbag2_bagfile_information']
    qos = info['topics_with_message_count'][0]['topic_metadata']['offered_qos_profiles'][0]
    assert list(qos) == ['history', 'depth', 'reliability', 'durability', 'deadline', 'lifespan',
                         'liveliness', 'liveliness_lease_duration',
                         'avoid_ros_namespace_conventions']
    assert qos['history'] == 'keep_last' and qos['reliability'] == 'reliable'


def test_mcap_records_as_rosbag2_jazzy_writes_them(tmp_path):
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    with bagio.BagWriter(tmp_path / 'b') as w:
        w.add_topic('/topic', 'std_msgs/msg/String')
        w.add_topic('/leg_state', bagio.FLOAT64_ARRAY)
        w.write('/topic', 1, bagio.encode('std_msgs/msg/String',
                                          ts.types['std_msgs/msg/String'](data='hi')))
    with open(next((tmp_path / 'b').glob('*.mcap')), 'rb') as fh:
        ours = make_reader(fh)
        header, summary = ours.get_header(), ours.get_summary()
        meta = list(ours.iter_metadata())
    with open(next(JAZZY.glob('*.mcap')), 'rb') as fh:
        ref = make_reader(fh)
        ref_summary = ref.get_summary()
        ref_meta = list(ref.iter_metadata())
    assert header.profile == 'ros2'
    for channel in summary.channels.values():
        assert set(channel.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        assert set(channel.metadata) == set(next(iter(ref_summary.channels.values())).metadata)
        msgtype = summary.schemas[channel.schema_id].name
        assert channel.metadata['topic_type_hash'] == ts.hash_rihs01(msgtype)
    # a rosbag2 Metadata record at the start and at the end, as rosbag2 writes them
    assert [m.name for m in meta] == [m.name for m in ref_meta] == ['rosbag2', 'rosbag2']
    assert all(set(m.metadata) == {'serialized_metadata'} for m in meta)
    # the schema of a type without dependencies is byte for byte what rosbag2 wrote
    with open(FIXTURES / 'talker_mcap' / 'talker.mcap', 'rb') as fh:
        talker = make_reader(fh).get_summary()
    ref_string = next(s for s in talker.schemas.values() if s.name == 'std_msgs/msg/String')
    our_string = next(s for s in summary.schemas.values() if s.name == 'std_msgs/msg/String')
    assert (our_string.encoding, our_string.data) == (ref_string.encoding, ref_string.data)
    # with dependencies: rosbag2 Jazzy's concatenation (a newline, 80 '=', 'MSG: <dep>')
    arr = next(s for s in summary.schemas.values() if s.name == bagio.FLOAT64_ARRAY).data
    assert b'\n\n' + b'=' * 80 + b'\nMSG: std_msgs/MultiArrayLayout\n' in arr
    assert b'\n' + b'=' * 80 + b'\nMSG: std_msgs/MultiArrayDimension\n' in arr


def test_the_jazzy_bag_reads(tmp_path):
    proc, = _cli(tmp_path, ['bag', 'info', JAZZY, '--json'])
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d['complete'] and d['warnings'] == [] and d['messages'] == 10
    assert {t['name']: t['count'] for t in d['topics']} == {
        '/test_service1/_service_event': 4, '/test_service2/_service_event': 4,
        '/test_topic1': 1, '/test_topic2': 1}
    assert all(t['type_hash'].startswith('RIHS01_') for t in d['topics'])


# -- the real recorder (ROS) -------------------------------------------------------------------

def _ns(tag):
    return f'rec{tag}{os.getpid()}{int(time.monotonic() * 1000) % 100000}'


def _start_stream(ns, seconds):
    return subprocess.Popen([sys.executable, str(REPO / 'test' / 'stream_publisher.py'), ns,
                             '1000', str(seconds)], stdout=subprocess.PIPE, text=True,
                            env=_env(), cwd=REPO)


def _wait_line(proc, word, timeout):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        line = proc.stdout.readline()
        if not line:
            return None
        if word in line:
            return line
    return None


@pytest.mark.ros
@pytest.mark.flaky(reruns=1)
@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigkilled_recorder_bag_is_recovered(tmp_path, storage):
    ns = _ns(storage[0])
    bag = tmp_path / 'bag'
    rec = subprocess.Popen([sys.executable, '-m', 'stewart_platform.app.bag.record', str(bag),
                            '--storage', storage, '--namespace', ns, '--topics', 'leg_state',
                            '/clock'], stdout=subprocess.PIPE, text=True, env=_env(), cwd=REPO)
    pub = None
    try:
        assert _wait_line(rec, 'recording', 60), 'the recorder did not start'
        pub = _start_stream(ns, 60)
        files = []
        end = time.monotonic() + 60
        while time.monotonic() < end:          # until it has written a few seconds
            files = list(bag.glob('*_0.*'))
            if files and files[0].stat().st_size > 1_500_000:
                break
            time.sleep(0.2)
        rec.send_signal(signal.SIGKILL)
        rec.wait(timeout=30)
    finally:
        if rec.poll() is None:
            rec.kill()
        if pub is not None:
            pub.kill()
            pub.wait(timeout=30)
    proc = _stewart('bag', 'info', bag, '--json')
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    counts = {t['name']: t['count'] for t in d['topics']}
    # never empty: the committed part of the recording is there (the issue: 0 messages)
    assert d['complete'] is False and counts.get(f'/{ns}/leg_state', 0) > 2000, d
    got = _lengths(bag)
    # in order and nothing garbled (a sample DDS itself dropped on the loaded machine is a gap,
    # never a reordering or a changed value)
    assert np.all(np.diff(got) >= 1)
    assert got.size >= 0.95 * (got[-1] - got[0] + 1), (got.size, got[0], got[-1])
    assert _stewart('bag', 'reindex', bag).returncode == 0
    with bagio.open_bag(bag) as b:
        assert b.complete and b.topics[f'/{ns}/leg_state'].count == got.size


@pytest.mark.ros
@pytest.mark.flaky(reruns=1)
@TMPFS
def test_recorder_on_a_full_disk_stops_with_one_line(tmp_path):
    ns = _ns('full')
    mnt = tmp_path / 'mnt'
    mnt.mkdir()
    pub = _start_stream(ns, 90)
    shell = (f'mount -t tmpfs -o size=2m tmpfs {mnt} && {sys.executable} -m '
             f'stewart_platform.app.bag.record {mnt}/bag --namespace {ns} --topics leg_state '
             f'/clock; rc=$?; cp -a {mnt}/bag {tmp_path}/bag; exit $rc')
    try:
        proc = subprocess.run(['unshare', '-m', 'sh', '-c', shell], capture_output=True,
                              text=True, env=_env(), cwd=REPO, timeout=120)
    finally:
        pub.kill()
        pub.wait(timeout=30)
    assert proc.returncode == 1, (proc.stdout, proc.stderr[-3000:])
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr[-3000:]
    assert lines[0].startswith('stewart bag record: error: recording stopped: ')
    assert 'No space left on device' in lines[0] and 'kept' in lines[0]
    got = _lengths(tmp_path / 'bag')
    assert got.size > 1000
    np.testing.assert_array_equal(np.diff(got), 1)
    with bagio.open_bag(tmp_path / 'bag') as b:
        if not b.complete:
            assert _stewart('bag', 'reindex', tmp_path / 'bag').returncode == 0
    with bagio.open_bag(tmp_path / 'bag') as b:
        assert b.complete and b.topics[f'/{ns}/leg_state'].count == got.size
