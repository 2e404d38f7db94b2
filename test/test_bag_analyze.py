# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart bag analyze`` / ``identify`` on synthetic bags (ROS-free: rosbags only).

The bags are written by :mod:`stewart_platform.app.bag.synthetic` from offline runs (the
closed-loop harness, the identification experiment's heave record) or from hand-made arrays,
so every number the analysis reports can be checked against the arrays it came from.
"""

import argparse
import json
import math

import numpy as np
import pytest

from stewart_platform.app.bag import analyze as an
from stewart_platform.app.bag import bagio
from stewart_platform.app.bag import identify as bid
from stewart_platform.app.bag import synthetic as syn
from stewart_platform.errors import StewartError
from stewart_platform.kinematics import leg_lengths
from stewart_platform.preset import load_preset
from stewart_platform.ros.topics import ARRAY_DIMS
from stewart_platform.rotations import pose7_of_poses, poses_of_pose7

pytestmark = pytest.mark.model

T_S = 1e-3


@pytest.fixture(scope='module')
def platform():
    return load_preset('ubc_1997')


@pytest.fixture(scope='module')
def closed_loop(platform, tmp_path_factory):
    """A 3 s closed-loop x-sine (pressure feedback) written as a bag, with diagnostics."""
    from stewart_control.laws import make_law
    from stewart_sim.closed_loop import run_closed_loop
    from stewart_sim.plant import Plant
    k = 3000
    t = np.arange(k) * T_S
    poses = np.tile(platform.geometry.home_pose, (k, 1))
    poses[:, 0] += 0.04 * np.sin(2.0 * np.pi * 1.0 * t)
    poses[:, 4] += 0.02 * np.sin(2.0 * np.pi * 0.5 * t)
    res = run_closed_loop(Plant(platform), make_law('pressure_feedback', platform),
                          leg_lengths(platform.geometry, poses), record_states=True)
    diag = [
        (0, [{'name': 'plant_node: plant', 'level': 'OK', 'message': 'running',
              'values': {'timeouts': 0, 'late commands': 0}},
             {'name': 'controller_node: controller', 'level': 'WARN',
              'message': 'no leg_state yet', 'values': {'holds': 0}}]),
        (500_000_000, [{'name': 'plant_node: plant', 'level': 'OK', 'message': 'running',
                        'values': {'timeouts': 0, 'late commands': 1}},
                       {'name': 'controller_node: controller', 'level': 'OK',
                        'message': 'tracking', 'values': {'holds': 0}}]),
        (1_000_000_000, [{'name': 'plant_node: plant', 'level': 'ERROR',
                          'message': 'degraded: command timeout',
                          'values': {'timeouts': 1, 'late commands': 2}}]),
        (1_500_000_000, [{'name': 'plant_node: plant', 'level': 'ERROR',
                          'message': 'degraded: command timeout',
                          'values': {'timeouts': 1, 'late commands': 2}}]),
        (2_000_000_000, [{'name': 'plant_node: plant', 'level': 'OK', 'message': 'running',
                          'values': {'timeouts': 1, 'late commands': 3}}]),
    ]
    path = tmp_path_factory.mktemp('cl') / 'bag'
    syn.closed_loop_bag(path, platform, res, poses6=poses, diagnostics=diag)
    return {'path': path, 'res': res, 'poses': poses, 'diag': diag}


@pytest.fixture(scope='module')
def analysed(closed_loop, platform, tmp_path_factory):
    out = tmp_path_factory.mktemp('an') / 'report'
    return out, an.analyze(closed_loop['path'], out, platform)


# -- synthetic bags ----------------------------------------------------------------------------
def test_synthetic_bag_topics_and_layouts(closed_loop):
    with bagio.open_bag(closed_loop['path']) as bag:
        counts = {name: info.count for name, info in bag.topics.items()}
        assert counts == {'/clock': 3000, '/diagnostics': 5, '/leg_length_setpoint': 3000,
                          '/leg_state': 3000, '/platform_pose': 3000, '/pose_command': 3000,
                          '/valve_command': 3000}
        t, datas = bag.raw('/leg_state')
        values, dims = bagio.float64_arrays(datas, (6, 3))
        assert dims == [('leg', 6, 18), ('field', 3, 3)]
        np.testing.assert_array_equal(values, closed_loop['res'].leg_state)
        np.testing.assert_array_equal(t, np.arange(3000) * 1_000_000)
        # each message is what bagio's one-message encoder gives (the nodes' layout)
        assert datas[7] == bagio.array_message(closed_loop['res'].leg_state[7],
                                               ARRAY_DIMS['leg_state'])
        _, clk = bag.raw('/clock')
        np.testing.assert_array_equal(bagio.clock_ns(clk), t)
        _, pc = bag.raw('/pose_command')
        stamps, pose7, frames = bagio.pose_arrays(pc)
        assert frames == {'stewart_base'}
        np.testing.assert_allclose(poses_of_pose7(pose7), closed_loop['poses'], atol=1e-12)
        # /clock right after leg_state at the same time
        order = [(topic, t_ns) for topic, _, t_ns, _ in bag.messages(['/leg_state', '/clock'])]
        assert order[:4] == [('/leg_state', 0), ('/clock', 0), ('/leg_state', 1_000_000),
                             ('/clock', 1_000_000)]


# -- analysis ----------------------------------------------------------------------------------
def test_tracking_errors_equal_the_harness(analysed, closed_loop):
    _, s = analysed
    err = closed_loop['res'].error
    assert s['samples'] == 3000 and s['time_source'] == 'clock'
    for key in ('vs_setpoint', 'vs_pose_command_ik'):
        legs = s['legs'][key]
        assert legs['samples'] == 3000
        np.testing.assert_allclose(legs['rms'], np.sqrt(np.mean(err ** 2, axis=0)), rtol=1e-9)
        np.testing.assert_allclose(legs['peak'], np.max(np.abs(err), axis=0), rtol=1e-9)
        assert legs['rms_all'] == pytest.approx(math.sqrt(np.mean(err ** 2)), rel=1e-9)


def test_fk_matches_ground_truth_and_command(analysed, closed_loop):
    _, s = analysed
    from stewart_sim.plant import pose_of_state
    c = s['cartesian']
    assert c['fk']['converged_fraction'] == 1.0
    assert max(c['vs_platform_pose']['peak']) < 1e-8            # FK of exact lengths
    truth = pose_of_state(closed_loop['res'].states)
    e = an.pose_error(truth, closed_loop['poses'])
    np.testing.assert_allclose(c['vs_pose_command']['rms'], np.sqrt(np.mean(e ** 2, axis=0)),
                               rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(c['vs_pose_command']['peak'], np.max(np.abs(e), axis=0),
                               rtol=1e-5, atol=1e-9)


def test_fk_error_against_known_poses(platform, tmp_path):
    """Lengths of known poses; pose_command offset by a known amount (at half the rate, so
    it is interpolated): the Cartesian error is the offset.
    """
    k = 1000
    t = np.arange(k) * T_S
    poses = np.tile(platform.geometry.home_pose, (k, 1))
    poses[:, 1] += 0.03 * np.sin(2 * np.pi * 2.0 * t)
    poses[:, 5] += 0.05 * np.sin(2 * np.pi * 1.0 * t)
    ls = np.zeros((k, 6, 3))
    ls[:, :, 0] = leg_lengths(platform.geometry, poses)
    ls[:, :, 2] = 3e6
    offset = np.array([1e-3, -2e-3, 0.5e-3, 2e-3, -1e-3, 3e-3])
    cmd = poses[::2] + offset
    stamps = syn.sample_times_ns(k, T_S)[::2]
    syn.write_run_bag(tmp_path / 'bag', T_S, ls, np.zeros((k, 6)),
                      poses=(stamps, pose7_of_poses(cmd)),
                      platform_pose=pose7_of_poses(poses))
    s = an.analyze(tmp_path / 'bag', tmp_path / 'out', platform, plots=False)
    c = s['cartesian']
    # interpolation between stamps 2 ms apart of a smooth command: errors of ~1e-6
    np.testing.assert_allclose(c['vs_pose_command']['rms'], np.abs(offset), rtol=2e-3)
    np.testing.assert_allclose(c['vs_pose_command']['mean'], -offset, rtol=2e-3)
    assert c['vs_pose_command']['samples'] == k - 1           # the last sample is past the stamps
    assert max(c['vs_platform_pose']['peak']) < 1e-9
    assert s['legs']['vs_pose_command_ik']['samples_outside_stamps'] == 1
    assert 'leg_length_setpoint' in s['missing']


def test_saturation_and_pressure_extremes(platform, tmp_path):
    rng = np.random.default_rng(5)
    k = 2000
    ls = np.zeros((k, 6, 3))
    ls[:, :, 0] = leg_lengths(platform.geometry, platform.geometry.home_pose)
    ls[:, :, 2] = rng.uniform(1e6, 5e6, (k, 6))
    ls[100, 2, 2] = platform.actuator.supply_pressure + 1.0      # above supply
    ls[200, 4, 2] = platform.actuator.tank_pressure               # at tank
    u = rng.uniform(-1.0, 1.0, (k, 6)) ** 3
    u[rng.random((k, 6)) < 0.05] = 1.0
    u[:50, 3] = -0.9995
    syn.write_run_bag(tmp_path / 'bag', T_S, ls, u)
    s = an.analyze(tmp_path / 'bag', tmp_path / 'out', platform, plots=False)
    sp = s['spool']
    np.testing.assert_array_equal(sp['saturated_fraction'], np.mean(np.abs(u) >= 0.999, axis=0))
    np.testing.assert_array_equal(sp['max_abs'], np.max(np.abs(u), axis=0))
    assert sp['saturated_fraction_any_leg'] == np.mean(np.any(np.abs(u) >= 0.999, axis=1))
    assert np.sum(sp['histogram']['counts'], axis=1).tolist() == [k] * 6
    p = s['pressures']
    np.testing.assert_array_equal(p['min_pa'], ls[:, :, 2].min(axis=0))
    np.testing.assert_array_equal(p['max_pa'], ls[:, :, 2].max(axis=0))
    assert p['samples_at_or_above_supply'] == [0, 0, 1, 0, 0, 0]
    assert p['samples_at_or_below_tank'] == [0, 0, 0, 0, 1, 0]
    assert p['supply_pa'] == platform.actuator.supply_pressure
    for topic in ('pose_command', 'platform_pose', 'leg_length_setpoint', 'diagnostics'):
        assert topic in s['missing']


def test_diagnostics_events_listed(analysed):
    out, s = analysed
    d = s['diagnostics']
    assert d['messages'] == 5
    events = [(e['time_s'], e['status'], e['level'], e['message'], e['repeats'])
              for e in d['events']]
    assert events == [(0.0, 'controller_node: controller', 'WARN', 'no leg_state yet', 1),
                      (1.0, 'plant_node: plant', 'ERROR', 'degraded: command timeout', 2)]
    assert d['counters']['plant_node: plant'] == {'timeouts': 1, 'late commands': 3}
    assert d['final']['plant_node: plant'] == {'level': 'OK', 'message': 'running'}
    text = (out / 'report.md').read_text()
    assert 'degraded: command timeout' in text and 'late commands' in text


def test_report_files_written(analysed):
    out, s = analysed
    data = json.loads((out / 'summary.json').read_text())
    assert data['legs']['vs_setpoint']['rms'] == s['legs']['vs_setpoint']['rms']
    text = (out / 'report.md').read_text()
    for key in ('legs_plot', 'errors_plot', 'cartesian_plot', 'pressure_plot', 'spool_plot'):
        name = s['files'][key]
        png = out / name
        assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
        assert f']({name})' in text
    assert not s['missing']


def test_refuses_existing_output_without_force(closed_loop, platform, tmp_path):
    out = tmp_path / 'out'
    out.mkdir()
    (out / 'keep.txt').write_text('mine')
    with pytest.raises(bagio.BagError, match='--force'):
        an.analyze(closed_loop['path'], out, platform, plots=False)
    with pytest.raises(bagio.BagError, match='--force'):
        bid.identify_bag(closed_loop['path'], out, platform, plots=False)
    assert sorted(p.name for p in out.iterdir()) == ['keep.txt']
    an.analyze(closed_loop['path'], out, platform, force=True, plots=False)
    assert (out / 'keep.txt').read_text() == 'mine'               # nothing else deleted
    assert (out / 'summary.json').exists()
    empty = tmp_path / 'empty'
    empty.mkdir()
    an.analyze(closed_loop['path'], empty, platform, plots=False)  # an empty directory is fine
    with pytest.raises(bagio.BagError, match='bag itself'):
        an.analyze(closed_loop['path'], closed_loop['path'], platform, force=True)


def test_bag_without_leg_state(platform, tmp_path):
    with bagio.BagWriter(tmp_path / 'bag') as w:
        w.add_topic('/valve_command', bagio.FLOAT64_ARRAY)
        w.write('/valve_command', 0, bagio.array_message(np.zeros(6), ARRAY_DIMS['valve_command']))
    with pytest.raises(bagio.BagError, match='leg_state') as exc:
        an.analyze(tmp_path / 'bag', tmp_path / 'out', platform)
    assert '\n' not in str(exc.value)
    with pytest.raises(bagio.BagError, match='leg_state'):
        bid.identify_bag(tmp_path / 'bag', tmp_path / 'out2', platform)


def test_log_times_without_clock_and_namespace(platform, tmp_path):
    """No /clock: samples at their log times; topics in a namespace."""
    k = 500
    ls = np.zeros((k, 6, 3))
    ls[:, :, 0] = leg_lengths(platform.geometry, platform.geometry.home_pose) + 1e-3
    ls[:, :, 2] = 3e6
    sp = ls[:, :, 0] - 2e-3
    syn.write_run_bag(tmp_path / 'bag', T_S, ls, np.zeros((k, 6)), setpoints=sp, clock=False,
                      namespace='rig_a')
    s = an.analyze(tmp_path / 'bag', tmp_path / 'out', platform, namespace='/rig_a', plots=False)
    assert s['time_source'] == 'log' and s['topics']['leg_state'] == '/rig_a/leg_state'
    np.testing.assert_allclose(s['legs']['vs_setpoint']['rms'], [2e-3] * 6, rtol=1e-9)
    assert s['period_s_median'] == pytest.approx(T_S)
    assert '/clock' in s['missing']


def test_setpoint_as_the_controller_saw_it(platform, tmp_path):
    """Setpoints at a tenth of the sample rate: each sample uses the latest at or before it."""
    k = 1000
    l0 = leg_lengths(platform.geometry, platform.geometry.home_pose)
    ls = np.zeros((k, 6, 3))
    ls[:, :, 0] = l0
    ls[:, :, 2] = 3e6
    path = tmp_path / 'bag'
    steps = 1e-4 * np.arange(k // 10)
    with bagio.BagWriter(path) as w:
        w.add_topic('/leg_state', bagio.FLOAT64_ARRAY)
        w.add_topic('/leg_length_setpoint', bagio.FLOAT64_ARRAY)
        for i in range(k):
            if i % 10 == 5:
                w.write('/leg_length_setpoint', i * 1_000_000,
                        bagio.array_message(l0 + steps[i // 10],
                                            ARRAY_DIMS['leg_length_setpoint']))
            w.write('/leg_state', i * 1_000_000,
                    bagio.array_message(ls[i], ARRAY_DIMS['leg_state']))
    s = an.analyze(path, tmp_path / 'out', platform, plots=False)
    idx = (np.arange(k) - 5) // 10
    seen = np.where(idx[:, None] >= 0, steps[np.maximum(idx, 0)][:, None], np.nan)
    e = seen[5:]
    v = s['legs']['vs_setpoint']
    assert v['samples'] == k - 5 and v['samples_before_first_setpoint'] == 5
    np.testing.assert_allclose(v['rms'], [math.sqrt(np.mean(e ** 2))] * 6, rtol=1e-6)


def test_command_and_parser(closed_loop, platform, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    parser.add_argument('--json', action='store_true')
    an.configure_parser(parser)
    args = parser.parse_args([str(closed_loop['path']), '--out', str(tmp_path / 'o'),
                              '--no-plots'])
    assert an.command(args, platform) == 0
    assert 'legs vs setpoint' in capsys.readouterr().out
    args = parser.parse_args([str(closed_loop['path']), '--out', str(tmp_path / 'o'), '--json',
                              '--force', '--no-plots'])
    assert an.command(args, platform) == 0
    assert json.loads(capsys.readouterr().out)['samples'] == 3000
    parser = argparse.ArgumentParser()
    bid.configure_parser(parser)
    args = parser.parse_args([str(closed_loop['path']), '--out', str(tmp_path / 'i'),
                              '--fmin', '5', '--fmax', '2'])
    with pytest.raises(StewartError, match='fmax'):
        bid.command(args, platform)


# -- identification ----------------------------------------------------------------------------
@pytest.fixture(scope='module')
def identified(platform, tmp_path_factory):
    root = tmp_path_factory.mktemp('id')
    _, rec = syn.heave_noise_bag(root / 'bag', platform, duration_s=60.0)
    return root / 'out', bid.identify_bag(root / 'bag', root / 'out', platform), rec


def test_identify_recovers_the_model_within_5pct(identified):
    out, s, _ = identified
    e = s['errors_pct']
    assert abs(e['omega_h']) <= 5.0, e
    assert abs(e['xi_h']) <= 5.0, e
    assert abs(e['omega_e']) <= 5.0, e
    assert abs(e['xi_e']) <= 5.0, e
    assert s['coherence']['length']['min'] > 0.9
    assert s['checks']['passed']
    assert s['record']['samples'] >= 59_990 and s['record']['fs_hz'] == pytest.approx(1000.0)
    for row in s['per_leg']:
        assert abs(row['omega_h_hz'] / s['model']['omega_h_hz'] - 1.0) < 0.05


def test_identify_model_values_are_the_experiments(identified, platform):
    """The model values come from the functions the identification experiment uses."""
    _, s, rec = identified
    from stewart_platform import hydraulics
    from stewart_sim import linearize as lin
    m = s['model']
    mass = lin.heave_modal_mass(platform, legs='exact')['modal']
    model = hydraulics.leg_linear_model(platform, mass, length=m['length_m'],
                                        p_c=m['pressure_pa'])
    _, w, xi = model.leaky_cylinder()
    assert m['omega_h_hz'] == pytest.approx(w / (2 * math.pi), rel=1e-12)
    assert m['xi_h'] == pytest.approx(xi, rel=1e-12)
    assert m['omega_e_hz'] == platform.actuator.valve_frequency_hz
    # operating point of the record: its mean length and pressure
    assert m['length_m'] == pytest.approx(rec['length'].mean(), abs=1e-4)


def test_identify_files(identified):
    out, s, _ = identified
    data = json.loads((out / 'identify.json').read_text())
    assert data['fitted'] == s['fitted']
    for key in ('length_plot', 'pressure_plot'):
        assert (out / s['files'][key]).read_bytes()[:4] == b'\x89PNG'
    assert 'omega_h' in (out / 'report.md').read_text()


def test_applied_commands_alignment():
    log = np.arange(6) * 10
    vc_log = np.array([0, 10, 10, 30, 40])           # two answers to sample 1; none to 2 and 5
    vc = np.arange(5)[:, None] * np.ones((1, 6))
    applied, answered = bid.applied_commands(log, vc_log, vc, delay=1)
    assert answered.tolist() == [True, True, False, True, True, False]
    np.testing.assert_array_equal(applied[:, 0], [np.nan, 0, 2, 2, 3, 4])


# -- reading -----------------------------------------------------------------------------------
from test_bag_io import FIXTURES  # noqa: E402  (one place that finds the fixtures)


def _same_as_bag_raw(path):
    """Bag.read (the mcap index reader) equals a pass of rosbags' own reader (Bag.messages)."""
    with bagio.open_bag(path) as bag:
        topics = list(bag.topics)
        fast = bag.read(topics)
        slow = {t: ([], []) for t in topics}
        for topic, _, t_ns, data in bag.messages(topics):
            slow[topic][0].append(t_ns)
            slow[topic][1].append(bytes(data))
        for topic in topics:
            np.testing.assert_array_equal(fast[topic][0], np.array(slow[topic][0], np.int64))
            assert [bytes(d) for d in fast[topic][1]] == slow[topic][1]
    return fast


def test_indexed_read_equals_rosbags_reader(closed_loop):
    fast = _same_as_bag_raw(closed_loop['path'])
    assert len(fast['/leg_state'][1]) == 3000


@pytest.mark.parametrize('name', ['talker_mcap', 'talker_sqlite3'])
def test_indexed_read_on_bags_of_rosbag2(name):
    path = FIXTURES / name
    if not path.exists():
        pytest.skip(f'no fixture {path}')
    fast = _same_as_bag_raw(path)
    assert len(fast['/topic'][1]) == 10


def test_sqlite3_bag_gives_the_same_analysis(closed_loop, analysed, platform, tmp_path):
    res = closed_loop['res']
    syn.closed_loop_bag(tmp_path / 'bag', platform, res, poses6=closed_loop['poses'],
                        storage='sqlite3', diagnostics=closed_loop['diag'])
    s = an.analyze(tmp_path / 'bag', tmp_path / 'out', platform, plots=False)
    ref = analysed[1]
    for key in ('legs', 'cartesian', 'pressures', 'spool', 'diagnostics'):
        assert s[key] == ref[key], key


def test_no_output_created_for_a_bad_bag(platform, tmp_path):
    with pytest.raises(bagio.BagError, match='no such file'):
        an.analyze(tmp_path / 'missing', tmp_path / 'out', platform)
    with pytest.raises(bagio.BagError, match='no such file'):
        bid.identify_bag(tmp_path / 'missing', tmp_path / 'out', platform)
    assert not (tmp_path / 'out').exists()


def test_ros_free():
    """The bag tools import no ROS package (they run where only rosbags is installed)."""
    import subprocess
    import sys
    code = ('import sys\n'
            'import stewart_platform.app.bag.analyze, stewart_platform.app.bag.identify\n'
            'import stewart_platform.app.bag.synthetic\n'
            'bad = sorted(m for m in sys.modules if m.split(".")[0] in ("rclpy", "std_msgs", '
            '"geometry_msgs", "diagnostic_msgs", "builtin_interfaces", "rosidl_runtime_py"))\n'
            'print(",".join(bad))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == ''


def test_fit_valve_cylinder_exact_response():
    """The chain fit recovers the five parameters of a noise-free response, from its own
    closed-form start (no guesses).
    """
    from stewart_sim import sysid as ident
    f = np.arange(1, 1200) * 0.25
    h = ident.valve_cylinder_response(f, 1.3, 2 * np.pi * 70.0, 0.7, 2 * np.pi * 38.0, 0.11,
                                      hold_s=1e-3)
    fit = ident.fit_valve_cylinder(f, h, np.full(f.size, 0.99), 1.0, 150.0, hold_s=1e-3)
    assert fit.valve_frequency_hz == pytest.approx(70.0, rel=1e-6)
    assert fit.cylinder_frequency_hz == pytest.approx(38.0, rel=1e-6)
    assert (fit.gain, fit.xi_e, fit.xi_h) == pytest.approx((1.3, 0.7, 0.11), rel=1e-6)
    np.testing.assert_allclose(fit.response(f, 1e-3), h, rtol=1e-6)
