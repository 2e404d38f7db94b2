# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Reading and writing rosbag2 bags (stewart_platform.app.bag.bagio) and ``stewart bag info``.

The fixtures in test/fixtures/rosbag2/ were written by a real ``ros2 bag record``; every
other bag here is written by :class:`BagWriter` and read back by an independent reader too
(``mcap`` + ``mcap-ros2-support``; Python's sqlite3 with rclpy's deserialiser).
"""

import json
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from stewart_platform.app.bag import bagio, cdr

#: Copies of rosbag2's own test bags (test resources of ros2/rosbag2, Apache-2.0): the tests run
#: from any clone.
FIXTURES = Path(__file__).resolve().parent / 'fixtures' / 'rosbag2'
TALKERS = ('talker_mcap', 'talker_sqlite3')

# the leg_state layout of ros_io.LEG_STATE_DIMS, stated here too: a test of the wire format
LEG_STATE_DIMS = (('leg', 6, 18), ('field', 3, 3))
VALVE_DIMS = (('leg', 6, 1),)


def _stewart(*args, cwd=None):
    return subprocess.run([sys.executable, '-m', 'stewart_platform.app.cli', *map(str, args)],
                          capture_output=True, text=True, timeout=120, cwd=cwd)


def _assert_one_line_error(proc, *words):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith('stewart: error: '), lines
    assert 'Traceback' not in proc.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])
    return lines[0]


def _write_sample_bag(path, storage, k=200, seed=0):
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(k, 6, 3))
    cmds = rng.uniform(-1, 1, size=(k, 6))
    with bagio.BagWriter(path, storage) as w:
        w.add_topic('/leg_state', bagio.FLOAT64_ARRAY)
        w.add_topic('/valve_command', bagio.FLOAT64_ARRAY)
        w.add_topic('/pose_command', bagio.POSE_STAMPED)
        w.add_topic('/clock', bagio.CLOCK)
        for i in range(k):
            t = 1_000_000 * i
            w.write('/leg_state', t, bagio.array_message(states[i], LEG_STATE_DIMS))
            w.write('/clock', t, bagio.clock_message(t))
            w.write('/valve_command', t + 1, bagio.array_message(cmds[i], VALVE_DIMS))
            if i % 10 == 0:
                w.write('/pose_command', t, bagio.pose_message(
                    t, (0.01 * i, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0)))
    return states, cmds


# -- the rosbag2 fixtures -------------------------------------------------------------------

@pytest.mark.parametrize('name', TALKERS)
def test_reads_bags_written_by_rosbag2(name):
    with bagio.open_bag(FIXTURES / name) as bag:
        assert bag.storage == name.split('_')[1]
        assert {t: i.count for t, i in bag.topics.items()} == \
            {'/topic': 10, '/rosout': 10, '/parameter_events': 0}
        assert bag.topics['/topic'].msgtype == 'std_msgs/msg/String'
        assert bag.message_count == 20
        t, msgs = bag.decode('/topic')
        assert [m.data for m in msgs] == [f'Hello, world! {i}' for i in range(10)]
        assert np.all(np.diff(t) > 0) and bag.start_ns <= t[0] and t[-1] <= bag.end_ns
        _, logs = bag.decode('/rosout')
        assert [m.msg for m in logs] == [f"Publishing: 'Hello, world! {i}'" for i in range(10)]


def test_rosbags_reader_alone_misses_the_fixture_messages():
    """Why bagio reads through the storage's own connections: rosbags' Reader.messages()
    matches them to metadata.yaml's by QoS, and these rosbag2 bags disagree.
    """
    from rosbags.rosbag2 import Reader
    with Reader(FIXTURES / 'talker_mcap') as reader:
        assert reader.message_count == 20
        assert list(reader.messages()) == []


@pytest.mark.parametrize('name', TALKERS)
def test_info_cli_on_fixtures(name):
    proc = _stewart('bag', 'info', FIXTURES / name, '--json')
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    topics = {t['name']: t for t in d['topics']}
    assert topics['/topic']['count'] == 10 and topics['/topic']['type'] == 'std_msgs/msg/String'
    assert topics['/rosout']['qos'][0]['durability'] == 'transient_local'
    assert abs(d['duration_s'] - 4.531096768) < 1e-6
    text = _stewart('bag', 'info', FIXTURES / name)
    assert text.returncode == 0 and '/topic' in text.stdout and 'Duration' in text.stdout


# -- writing, and independent readers -------------------------------------------------------

def test_mcap_written_bag_read_by_mcap_ros2(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    states, cmds = _write_sample_bag(tmp_path / 'b', 'mcap')
    meta = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in info['topics_with_message_count']}
    assert counts == {'/leg_state': 200, '/valve_command': 200, '/pose_command': 20,
                      '/clock': 200}
    for t in info['topics_with_message_count']:
        qos = t['topic_metadata']['offered_qos_profiles']    # a list in version 9
        qos = yaml.safe_load(qos) if isinstance(qos, str) else qos
        assert qos[0]['reliability'] in (1, 'reliable') and qos[0]['depth'] == 10
        assert t['topic_metadata']['type_description_hash'].startswith('RIHS01_')
    got = {'/leg_state': [], '/valve_command': []}
    mcap_file = tmp_path / 'b' / info['relative_file_paths'][0]
    with open(mcap_file, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=list(got)):
            got[channel.topic].append(np.array(msg.data))
    np.testing.assert_array_equal(np.array(got['/leg_state']).reshape(-1, 6, 3), states)
    np.testing.assert_array_equal(np.array(got['/valve_command']), cmds)


@pytest.mark.ros
def test_sqlite3_written_bag_read_by_sqlite_and_rclpy(tmp_path):
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray
    states, _ = _write_sample_bag(tmp_path / 'b', 'sqlite3')
    meta = yaml.safe_load((tmp_path / 'b' / 'metadata.yaml').read_text())
    db = tmp_path / 'b' / meta['rosbag2_bagfile_information']['relative_file_paths'][0]
    con = sqlite3.connect(db)
    rows = con.execute('SELECT m.data FROM messages m JOIN topics t ON m.topic_id = t.id '
                       "WHERE t.name = '/leg_state' ORDER BY m.timestamp").fetchall()
    con.close()
    got = np.array([deserialize_message(r[0], Float64MultiArray).data for r in rows])
    np.testing.assert_array_equal(got.reshape(-1, 6, 3), states)


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_vectorised_decoders_equal_rosbags(tmp_path, storage):
    states, cmds = _write_sample_bag(tmp_path / 'b', storage)
    with bagio.open_bag(tmp_path / 'b') as bag:
        _, datas = bag.raw('/leg_state')
        arr, dims = bagio.float64_arrays(datas, (6, 3))
        np.testing.assert_array_equal(arr, states)
        assert dims == [tuple(d) for d in LEG_STATE_DIMS]
        ref = np.array([bagio.decode(bagio.FLOAT64_ARRAY, d).data for d in datas])
        np.testing.assert_array_equal(arr.reshape(len(datas), -1), ref)
        cmd, _ = bagio.float64_arrays(bag.raw('/valve_command')[1])
        np.testing.assert_array_equal(cmd, cmds)
        t, datas = bag.raw('/clock')
        np.testing.assert_array_equal(bagio.clock_ns(datas), t)
        stamps, poses, frames = bagio.pose_arrays(bag.raw('/pose_command')[1])
        assert frames == {'stewart_base'}
        np.testing.assert_array_equal(stamps, 10_000_000 * np.arange(20))
        np.testing.assert_allclose(poses[:, 0], 0.1 * np.arange(20), rtol=0, atol=1e-15)


@pytest.mark.ros
def test_decoder_ignores_uninitialised_padding_of_wire_bytes():
    """Fast CDR leaves the alignment padding uninitialised: rclpy's bytes differ from
    rosbags' exactly there, and the vectorised decoder must not read that as a new layout.
    """
    from rclpy.serialization import serialize_message

    from stewart_platform.ros import messages as ros_io
    rng = np.random.default_rng(3)
    vals = rng.normal(size=(50, 6, 3))
    wire = [bytearray(serialize_message(ros_io.leg_state_msg(v))) for v in vals]
    ours = [bagio.array_message(v, LEG_STATE_DIMS) for v in vals]
    mask, data_start = cdr._array_prefix(bagio.decode(bagio.FLOAT64_ARRAY, ours[0]))
    padding = np.flatnonzero(~mask)
    assert padding.size and data_start == len(ours[0]) - 8 * 18
    for i, w in enumerate(wire):                  # scribble over the padding
        for j in padding:
            w[j] = (7 * i + j) % 256
    arr, _ = bagio.float64_arrays([bytes(w) for w in wire], (6, 3))
    np.testing.assert_array_equal(arr, vals)


def test_decoder_refuses_other_layout_and_length():
    a = bagio.array_message(np.zeros(18), LEG_STATE_DIMS)
    other = bagio.array_message(np.zeros(18), (('row', 6, 18), ('col', 3, 3)))
    with pytest.raises(bagio.BagError, match='message 1 has another layout'):
        bagio.float64_arrays([a, other], (6, 3), 'leg_state')
    short = bagio.array_message(np.zeros(6), VALVE_DIMS)
    with pytest.raises(bagio.BagError, match='leg_state: message 1 is'):
        bagio.float64_arrays([a, short], (6, 3), 'leg_state')
    with pytest.raises(bagio.BagError, match='6 values, expected 18'):
        bagio.float64_arrays([short], (6, 3), 'leg_state')


def test_writer_refuses_existing_output_and_unknown_type(tmp_path):
    (tmp_path / 'b').mkdir()
    (tmp_path / 'b' / 'keep.txt').write_text('x')
    with pytest.raises(bagio.BagError, match='exists .use --force'):
        bagio.BagWriter(tmp_path / 'b')
    assert (tmp_path / 'b' / 'keep.txt').exists()
    # issue 15 item 7: --force replaces only a bag that stewart wrote, never other files
    with pytest.raises(bagio.BagError, match='not a bag that stewart wrote'):
        bagio.BagWriter(tmp_path / 'b', force=True)
    assert (tmp_path / 'b' / 'keep.txt').read_text() == 'x'
    with bagio.BagWriter(tmp_path / 'ours'):
        pass
    with bagio.BagWriter(tmp_path / 'ours', force=True) as w:
        with pytest.raises(bagio.BagError, match='unknown message type my_pkg/msg/Foo'):
            w.add_topic('/foo', 'my_pkg/msg/Foo')


def test_resolve_relative_names_and_namespaces(tmp_path):
    with bagio.BagWriter(tmp_path / 'b') as w:
        for ns in ('/left', '/right'):
            w.add_topic(f'{ns}/leg_state', bagio.FLOAT64_ARRAY)
        w.add_topic('/left/valve_command', bagio.FLOAT64_ARRAY)
    with bagio.open_bag(tmp_path / 'b') as bag:
        assert bag.resolve('leg_state', 'right') == '/right/leg_state'
        assert bag.resolve('valve_command') == '/left/valve_command'
        with pytest.raises(bagio.BagError, match='ambiguous'):
            bag.resolve('leg_state')
        with pytest.raises(bagio.BagError, match='no pose_command, platform_pose topics'):
            bag.require(['leg_state', 'pose_command', 'platform_pose'], 'left')


# -- bad input: one line, exit 2, no traceback ------------------------------------------------

def test_info_missing_path(tmp_path):
    _assert_one_line_error(_stewart('bag', 'info', tmp_path / 'nope'), 'no such file')


def test_info_empty_directory(tmp_path):
    (tmp_path / 'empty').mkdir()
    _assert_one_line_error(_stewart('bag', 'info', tmp_path / 'empty'), 'empty directory')


def test_info_directory_without_bag(tmp_path):
    (tmp_path / 'd').mkdir()
    (tmp_path / 'd' / 'notes.txt').write_text('hello')
    _assert_one_line_error(_stewart('bag', 'info', tmp_path / 'd'), 'not a bag')


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_truncated_bag_file(tmp_path, storage):
    _write_sample_bag(tmp_path / 'b', storage, k=2000)
    f = next(p for p in (tmp_path / 'b').iterdir() if p.suffix in ('.mcap', '.db3'))
    data = f.read_bytes()
    f.write_bytes(data[:len(data) // 2])
    proc = _stewart('bag', 'info', tmp_path / 'b')
    if proc.returncode == 0:
        # an mcap cut in half still has its header: reading the messages must then fail
        proc = _stewart('bag', 'analyze', tmp_path / 'b', '--out', tmp_path / 'out')
    _assert_one_line_error(proc, str(tmp_path / 'b'))
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').iterdir())


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_corrupt_bag_file(tmp_path, storage):
    _write_sample_bag(tmp_path / 'b', storage)
    f = next(p for p in (tmp_path / 'b').iterdir() if p.suffix in ('.mcap', '.db3'))
    f.write_bytes(b'\x89not a bag at all' * 64)
    _assert_one_line_error(_stewart('bag', 'info', tmp_path / 'b'), 'corrupt')


def test_corrupt_metadata(tmp_path):
    _write_sample_bag(tmp_path / 'b', 'mcap')
    (tmp_path / 'b' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    _assert_one_line_error(_stewart('bag', 'info', tmp_path / 'b'), 'cannot open')


def test_bag_without_the_needed_topics(tmp_path):
    line = _assert_one_line_error(
        _stewart('bag', 'analyze', FIXTURES / 'talker_mcap', '--out', tmp_path / 'out'),
        'leg_state')
    assert '/topic' in line                       # names what the bag has
    assert not (tmp_path / 'out').exists() or not any((tmp_path / 'out').iterdir())


def test_unknown_message_types(tmp_path):
    """A bag whose leg_state has a type this install does not know: info lists it, analyze
    refuses it in one line.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    ts.register(get_types_from_msg('float64[] values\n', 'my_pkg/msg/Sample'))
    with Writer(tmp_path / 'b', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/leg_state', 'my_pkg/msg/Sample', typestore=ts)
        msg = ts.types['my_pkg/msg/Sample'](values=np.zeros(18))
        w.write(conn, 1, ts.serialize_cdr(msg, 'my_pkg/msg/Sample'))
    proc = _stewart('bag', 'info', tmp_path / 'b', '--json')
    assert proc.returncode == 0, proc.stderr
    (topic,) = json.loads(proc.stdout)['topics']
    assert topic['type'] == 'my_pkg/msg/Sample' and topic['known_type'] is False
    _assert_one_line_error(
        _stewart('bag', 'analyze', tmp_path / 'b', '--out', tmp_path / 'out'),
        'my_pkg/msg/Sample')


def test_analyze_keeps_existing_output_without_force(tmp_path):
    _write_sample_bag(tmp_path / 'b', 'mcap')
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'report.md').write_text('yesterday')
    _assert_one_line_error(_stewart('bag', 'analyze', tmp_path / 'b', '--out', out), '--force')
    assert (out / 'report.md').read_text() == 'yesterday'


def test_fixture_copy_readable_as_bare_storage_file(tmp_path):
    src = FIXTURES / 'talker_mcap' / 'talker.mcap'
    shutil.copy(src, tmp_path / 'talker.mcap')
    with bagio.open_bag(tmp_path / 'talker.mcap') as bag:
        assert bag.topics['/topic'].count == 10
        assert [m.data for m in bag.decode('/topic')[1]][-1] == 'Hello, world! 9'
