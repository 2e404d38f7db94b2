# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart bag record`` / ``stewart bag play`` and their bring-up integration.

Every node is a process of its own over real DDS (loopback), with the per-run
``ROS_DOMAIN_ID`` of conftest.py and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (os.environ is
passed to every child), and a namespace of its own per run. Bags are read back by readers
independent of the writer: ``mcap`` + ``mcap-ros2-support`` for mcap, Python's ``sqlite3`` and
``rclpy.serialization.deserialize_message`` for sqlite3.
"""

import itertools
import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')
yaml = pytest.importorskip('yaml')

from stewart_platform.app import bringup  # noqa: E402
from stewart_platform.app.bag import bagio  # noqa: E402
from stewart_platform.preset import config_dir, load_preset  # noqa: E402
from stewart_platform.ros import qos, runtime  # noqa: E402

# Separate node processes on a shared 2-core machine: a rare scheduling stall is retried once.
pytestmark = [pytest.mark.ros, pytest.mark.flaky(reruns=1)]

REPO = Path(__file__).resolve().parent.parent
from test_bag_io import FIXTURES  # noqa: E402  (one place that finds the fixtures)

PLATFORM = load_preset()
_RUN = itertools.count()


def _ns(tag):
    return f'bag{tag}{os.getpid()}_{next(_RUN)}'


def _env():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    env['PYTHONPATH'] = os.pathsep.join([str(REPO)] + [p for p in [env.get('PYTHONPATH')] if p])
    return env


def _module(name, *args):
    return [sys.executable, '-m', f'stewart_platform.app.bag.{name}', *map(str, args)]


def _config(**kwargs):
    options = dict(preset_file=str(config_dir() / 'ubc_1997.yaml'), mode='lockstep',
                   duration_s=1.0, namespace=_ns('run'), executor='events', raw=True)
    options.update(kwargs)
    return bringup.RunConfig(**options)


def _bits(values):
    return np.ascontiguousarray(values, dtype=np.float64).view(np.uint64)


class _Node:
    """An rclpy node in a private context, spun by the test."""

    def __init__(self, name='bag_test'):
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = runtime.make_executor('single', self.context)
        self.executor.add_node(self.node)

    def spin_for(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def spin_until(self, cond, timeout):
        end = time.monotonic() + timeout
        while not cond() and time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)
        return cond()

    def close(self):
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown(timeout_sec=1.0)
        self.rclpy.try_shutdown(context=self.context)


@pytest.fixture
def node():
    n = _Node()
    yield n
    n.close()


def _one_error_line(proc, prog):
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    assert len(lines) == 1 and lines[0].startswith(f'{prog}: error: '), proc.stderr
    assert 'Traceback' not in proc.stderr
    return lines[0]


# -- the pipeline recorded -----------------------------------------------------------------

#: The --sync mcap recording of the round trip, reused by the replay test.
_SYNC_RUN = {}


def _record_run(tmp_path, storage, sync):
    """A 1 s lockstep run recorded by the bring-up: ``(cfg, result, bag)``."""
    bag = tmp_path / f'run_{storage}'
    cfg = _config(sync=sync, record=str(bag), record_storage=storage)
    t0 = time.monotonic()
    result = bringup.run(cfg, PLATFORM)
    print(f'record {storage} (sync {sync}): {result.samples} samples in '
          f'{time.monotonic() - t0:.1f} s wall; {result.record_summary}')
    return cfg, result, bag


def _read_mcap(bag, topics):
    """``{topic: [(log_time, bytes, decoded)]}`` by the mcap + mcap-ros2-support readers."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    files = sorted(bag.glob('*.mcap'))
    assert len(files) == 1
    out = {t: [] for t in topics}
    with open(files[0], 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages(topics=list(topics)):
            out[channel.topic].append((message.log_time, bytes(message.data), decoded))
    return out


def _read_sqlite(bag, topics):
    """``{topic: [(timestamp, bytes, decoded)]}`` by sqlite3 and rclpy's deserialisation."""
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray
    files = sorted(bag.glob('*.db3'))
    assert len(files) == 1
    db = sqlite3.connect(files[0])
    try:
        ids = {name: i for i, name in db.execute('SELECT id, name FROM topics')}
        out = {}
        for t in topics:
            rows = db.execute('SELECT timestamp, data FROM messages WHERE topic_id = ? '
                              'ORDER BY timestamp, id', (ids[t],)).fetchall()
            out[t] = [(ts, bytes(d), deserialize_message(bytes(d), Float64MultiArray))
                      for ts, d in rows]
    finally:
        db.close()
    return out


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_round_trip_equals_what_the_monitor_received(tmp_path, storage):
    sync = storage == 'mcap'        # mcap: the deterministic set-up, replayed below
    cfg, result, bag = _record_run(tmp_path, storage, sync)
    assert result.exit_codes.get(bringup.RECORDER) == 0, result.record_summary
    assert result.samples == 1000 and result.commands == 1000
    ns = cfg.namespace
    leg, valve = f'/{ns}/leg_state', f'/{ns}/valve_command'
    reader = _read_mcap if storage == 'mcap' else _read_sqlite
    got = reader(bag, [leg, valve])
    for topic, raw in ((leg, result.leg_state_raw), (valve, result.valve_command_raw)):
        msgs = got[topic]
        assert (len(msgs), len(raw)) == (1000, 1000), topic    # (recorder, monitor)
        # the bytes off the wire, as the monitor received them, and the same values decoded
        assert [m[1] for m in msgs] == [bytes(r) for r in raw], topic
        values = np.array([np.asarray(m[2].data, dtype=np.float64) for m in msgs])
        ref, _ = bagio.float64_arrays([bytes(r) for r in raw], topic=topic)
        assert np.array_equal(_bits(values), _bits(ref.reshape(len(raw), -1))), topic
    # sim-time log times: non-decreasing, within the run's sim time
    t = np.array([m[0] for m in got[leg]], dtype=np.int64)
    assert np.all(np.diff(t) >= 0) and t[-1] <= 1_000_000_000
    _check_metadata(cfg, bag, storage)
    if sync:
        _SYNC_RUN['mcap'] = (cfg, result, bag)


def _check_metadata(cfg, bag, storage):
    """metadata.yaml is valid rosbag2 metadata, its counts those of the storage file."""
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9                     # rosbag2 format of Jazzy
    assert meta['storage_identifier'] == storage
    files = meta['relative_file_paths']
    assert files and all((bag / f).is_file() for f in files)
    assert {Path(f).suffix for f in files} == {bagio.STORAGES[storage]}
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert meta['message_count'] == sum(counts.values())
    ns = cfg.namespace
    for name in ('leg_state', 'valve_command', 'platform_pose', 'clock'):
        assert counts[f'/{ns}/{name}'] == 1000, name
    # the counts match what an independent reader finds in the storage file
    topics = list(counts)
    if storage == 'mcap':
        found = {t: len(v) for t, v in _read_mcap(bag, topics).items()}
    else:
        db = sqlite3.connect(bag / files[0])
        try:
            found = dict(db.execute('SELECT topics.name, COUNT(messages.id) FROM topics LEFT '
                                    'JOIN messages ON messages.topic_id = topics.id GROUP BY '
                                    'topics.name').fetchall())
        finally:
            db.close()
    assert found == counts
    with bagio.open_bag(bag) as b:
        assert {t: i.count for t, i in b.topics.items()} == counts
    for t in meta['topics_with_message_count']:
        md = t['topic_metadata']
        assert md['serialization_format'] == 'cdr' and md['type'].count('/msg/') == 1
        profiles = md['offered_qos_profiles']
        if isinstance(profiles, str):                 # rosbag2 < 9 stores a YAML string
            profiles = yaml.safe_load(profiles)
        assert isinstance(profiles, list) and profiles, md['name']
        for p in profiles:
            # every publisher of the project is RELIABLE, VOLATILE
            assert str(p['reliability']) in ('reliable', '1'), (md['name'], p)
            assert str(p['durability']) in ('volatile', '2'), (md['name'], p)
            assert {'history', 'depth', 'deadline', 'lifespan', 'liveliness'} <= set(p)


def test_lockstep_replay_reproduces_the_recorded_leg_state(tmp_path):
    if 'mcap' in _SYNC_RUN:
        cfg_a, result_a, bag = _SYNC_RUN['mcap']      # the round trip's --sync recording
    else:
        cfg_a, result_a, bag = _record_run(tmp_path, 'mcap', True)
    assert result_a.samples == 1000
    cfg = _config(sync=True, replay=str(bag))         # another namespace than the recording
    t0 = time.monotonic()
    result = bringup.run(cfg, PLATFORM)
    print(f'replay: {result.samples} samples in {time.monotonic() - t0:.1f} s wall')
    assert result.exit_codes == dict.fromkeys(bringup.NODE_NAMES, 0)
    assert result.samples == result_a.samples == 1000
    assert np.array_equal(_bits(result.leg_state), _bits(result_a.leg_state))
    with bagio.open_bag(bag) as b:
        recorded_legs, _ = bagio.float64_arrays(b.raw(f'/{cfg_a.namespace}/leg_state')[1],
                                                (6, 3))
    assert np.array_equal(_bits(result.leg_state), _bits(recorded_legs))


def test_stewart_run_record_from_the_command_line(tmp_path):
    bag = tmp_path / 'cli_bag'
    ns = _ns('cli')
    cmd = [sys.executable, '-m', 'stewart_platform.app.cli', 'run', '--duration', '0.3',
           '--namespace', ns, '--record', str(bag), '--storage', 'sqlite3', '--json']
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(), cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    fig = json.loads(proc.stdout)
    assert fig['record']['exit_code'] == 0 and fig['record']['storage'] == 'sqlite3', fig
    with bagio.open_bag(bag) as b:
        counts = {t: i.count for t, i in b.topics.items()}
        assert b.storage == 'sqlite3'
    assert counts[f'/{ns}/leg_state'] == counts[f'/{ns}/clock'] == 300, counts
    assert fig['samples'] == 300, fig          # what the monitor of `stewart run` received
    # issue 14: joint_states recorded by default; the figures and bag analyze use its stamps
    assert counts[f'/{ns}/joint_states'] == 300, counts
    assert fig['time_source'] == 'joint_states' and fig['samples_missed'] == 0, fig
    assert fig['samples_expected'] == 300 and fig['coverage']['first_s'] == 0.0, fig
    from stewart_platform.app.bag.analyze import analyze
    s = analyze(bag, tmp_path / 'analysis', PLATFORM, namespace=ns, plots=False)
    assert s['time_source'] == 'joint_states' and s['samples'] == 300, s['coverage']
    assert s['samples_missed'] == 0 and s['coverage']['unpaired'] == 0, s['coverage']
    # the bag exists now: a second run without --force is refused before anything starts
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(), cwd=REPO, timeout=60)
    line = _one_error_line(proc, 'stewart')
    assert 'exists' in line and '--force' in line


@pytest.mark.slow
def test_the_recorder_loses_nothing_at_1_khz_for_60_s(tmp_path):
    bag = tmp_path / 'long'
    # the plant and the controller composed: the same topics at twice the lockstep rate of
    # separate processes (the recorder is what is tested, the loop only feeds it)
    cfg = _config(duration_s=60.0, record=str(bag), raw=False, compose=True)
    t0 = time.monotonic()
    result = bringup.run(cfg, PLATFORM)
    wall = time.monotonic() - t0
    ns = cfg.namespace
    with bagio.open_bag(bag) as b:
        counts = {t: i.count for t, i in b.topics.items()}
    k = bringup.max_samples(cfg, PLATFORM.control.sample_period)
    # lockstep: the plant publishes leg_state, /clock and platform_pose for samples 0..K-1 and
    # steps once per valve_command, K in all (its diagnostics count them)
    lost = {name: k - counts.get(f'/{ns}/{name}', 0)
            for name in ('leg_state', 'platform_pose', 'clock', 'valve_command')}
    # the monitor of this (test) process runs on the default Fast DDS buffers: on a loaded
    # machine it may miss samples (and the plant's last diagnostics) the recorder does not
    print(f'60 s at 1 kHz: {wall:.1f} s wall; recorder lost {lost}; the monitor received '
          f'{result.samples} leg_state, plant diagnostics: {result.plant_diag.get("steps")} '
          f'steps, {result.plant_diag.get("commands")} commands; {result.record_summary}')
    assert result.exit_codes.get(bringup.RECORDER) == 0
    assert k == 60000 and result.exit_codes.get('plant_node') == 0
    assert int(result.plant_diag.get('commands', 0)) <= k
    assert lost == {'leg_state': 0, 'platform_pose': 0, 'clock': 0, 'valve_command': 0}


# -- the recorder on its own ------------------------------------------------------------------

@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_a_signal_mid_run_leaves_a_readable_bag(node, tmp_path, sig):
    from std_msgs.msg import Float64MultiArray
    ns = _ns('sig')
    bag = tmp_path / 'sig_bag'
    pub = node.node.create_publisher(Float64MultiArray, f'/{ns}/leg_state', qos.LOOP)
    proc = subprocess.Popen(_module('record', bag, '--namespace', ns, '--topics', 'leg_state',
                                    'valve_command', '--executor', 'single'),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env(), cwd=REPO, start_new_session=True)
    try:
        assert node.spin_until(lambda: pub.get_subscription_count() >= 1, 20.0)
        msg = Float64MultiArray(data=[0.0] * 18)
        sent = 0
        end = time.monotonic() + 1.5
        while time.monotonic() < end:
            msg.data[2] = float(sent)       # leg A's pressure [Pa]: a physical leg_state
            pub.publish(msg)
            sent += 1
            time.sleep(0.002)
        os.killpg(proc.pid, sig)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 0, err
    assert 'Traceback' not in err
    summary = out.strip().splitlines()[-1]
    assert summary.startswith('stewart bag record: ') and f'/{ns}/leg_state' in summary
    with bagio.open_bag(bag) as b:
        n = b.topics[f'/{ns}/leg_state'].count
        _, datas = b.raw(f'/{ns}/leg_state')
    print(f'{signal.Signals(sig).name}: sent {sent}, recorded {n}')
    assert len(datas) == n and 0.9 * sent <= n <= sent
    values, _ = bagio.float64_arrays(datas, (18,))
    assert np.all(np.diff(values[:, 2]) == 1.0)          # none lost in between
    # and the tools read it: info, and analyze (leg_state alone is enough)
    for args in (['info', bag, '--json'], ['analyze', bag, '--out', tmp_path / 'an',
                                           '--namespace', ns, '--no-plots']):
        done = subprocess.run([sys.executable, '-m', 'stewart_platform.app.cli', 'bag',
                               *map(str, args)], capture_output=True, text=True, env=_env(),
                              cwd=REPO, timeout=120)
        assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / 'an' / 'summary.json').read_text())
    assert summary['samples'] == n


# -- the player ---------------------------------------------------------------------------

def _play(node, bag, *args):
    """Run ``stewart bag play BAG ARGS`` (once ``node``'s subscription is matched) while
    spinning ``node``; returns its (stdout, stderr), asserting exit status 0.
    """
    proc = subprocess.Popen(_module('play', bag, '--delay', 0.5, '--wait-for-subscribers', 1,
                                    *args),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=_env(), cwd=REPO)
    try:
        node.spin_until(lambda: proc.poll() is not None, 30.0)
        node.spin_for(0.3)
        out, err = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    return out, err


@pytest.mark.parametrize('fixture', ['talker_mcap', 'talker_sqlite3'])
def test_play_of_a_rosbag2_bag_republishes_the_strings(node, fixture):
    from std_msgs.msg import String
    got = []
    node.node.create_subscription(String, '/topic', lambda m: got.append(m.data),
                                  qos.reliable(10))
    out, err = _play(node, FIXTURES / fixture, '--rate', 5, '--no-clock')
    assert got == [f'Hello, world! {i}' for i in range(10)], (got, out, err)
    assert '/topic 10' in out.strip().splitlines()[-1]


def _probe_bag(path, topic, n=41, step_ns=50_000_000):
    """A bag of ``n`` Float64MultiArray messages on ``topic``, ``step_ns`` apart (2 s)."""
    t0 = 1_700_000_000_000_000_000
    with bagio.BagWriter(path) as w:
        w.add_topic(topic, bagio.FLOAT64_ARRAY)
        for i in range(n):
            w.write(topic, t0 + i * step_ns, bagio.array_message([float(i)], ()))
    return (n - 1) * step_ns * 1e-9


def test_rate_2_halves_the_wall_time(node, tmp_path):
    from std_msgs.msg import Float64MultiArray
    ns = _ns('rate')
    topic = f'/{ns}/probe'
    span = _probe_bag(tmp_path / 'probe', topic)
    arrivals = []
    node.node.create_subscription(Float64MultiArray, topic,
                                  lambda m: arrivals.append((time.monotonic(), m.data[0])),
                                  qos.reliable(100))
    out, err = _play(node, tmp_path / 'probe', '--rate', 2, '--namespace', ns)
    m = re.search(r'in ([0-9.]+) s wall for ([0-9.]+) s of bag time', out)
    assert m, out
    schedule = float(m.group(1)) / float(m.group(2))
    assert [v for _, v in arrivals] == [float(i) for i in range(41)], (out, err)
    received = (arrivals[-1][0] - arrivals[0][0]) / span
    print(f'--rate 2: wall/bag {schedule:.3f} (player schedule), {received:.3f} (subscriber)')
    assert float(m.group(2)) == pytest.approx(span)
    assert 0.4 <= schedule <= 0.7
    assert 0.3 <= received <= 0.8


# -- bad input: one line, status 2, no traceback ------------------------------------------

def test_play_of_a_missing_bag():
    proc = subprocess.run(_module('play', '/nonexistent/bag'), capture_output=True, text=True,
                          env=_env(), cwd=REPO, timeout=60)
    assert 'no such file' in _one_error_line(proc, 'stewart bag play')


def test_record_into_an_existing_output_without_force(tmp_path):
    (tmp_path / 'out').mkdir()
    proc = subprocess.run(_module('record', tmp_path / 'out'), capture_output=True, text=True,
                          env=_env(), cwd=REPO, timeout=60)
    assert '--force' in _one_error_line(proc, 'stewart bag record')
    proc = subprocess.run(_module('record', tmp_path / 'other', '--storage', 'zip'),
                          capture_output=True, text=True, env=_env(), cwd=REPO, timeout=60)
    _one_error_line(proc, 'stewart bag record')


def test_record_of_an_unknown_topic_type(node, tmp_path):
    from nav_msgs.msg import Goals  # installed, but unknown to the Jazzy typestore
    ns = _ns('unk')
    node.node.create_publisher(Goals, f'/{ns}/goals', qos.reliable(10))
    proc = subprocess.run(_module('record', tmp_path / 'b', '--topics', f'/{ns}/goals'),
                          capture_output=True, text=True, env=_env(), cwd=REPO, timeout=60)
    line = _one_error_line(proc, 'stewart bag record')
    assert 'nav_msgs/msg/Goals' in line
    assert not (tmp_path / 'b').exists()
    proc = subprocess.run(_module('record', tmp_path / 'c', '--topics', f'/{ns}/none',
                                  '--discovery-timeout', 0.5),
                          capture_output=True, text=True, env=_env(), cwd=REPO, timeout=60)
    assert 'no publisher' in _one_error_line(proc, 'stewart bag record')


def test_play_of_a_bag_whose_types_are_not_installed(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    ts.register(get_types_from_msg('int32 a', 'no_such_pkg/msg/Thing'))
    path = tmp_path / 'alien'
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/thing', 'no_such_pkg/msg/Thing', typestore=ts)
        msg = ts.types['no_such_pkg/msg/Thing'](a=1)
        w.write(conn, 1, bytes(ts.serialize_cdr(msg, 'no_such_pkg/msg/Thing')))
    proc = subprocess.run(_module('play', path), capture_output=True, text=True, env=_env(),
                          cwd=REPO, timeout=60)
    line = _one_error_line(proc, 'stewart bag play')
    assert 'nothing to play' in line and 'no_such_pkg/msg/Thing' in line
