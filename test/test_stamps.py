# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Sample times from the ``joint_states`` stamps and the samples missed (issue 14, item 5):
:mod:`stewart_platform.app.stamps`, ``stewart bag analyze`` and ``stewart run``'s figures on
recordings with samples deliberately dropped (ROS-free: bags by the project's writer).

The references are computed here from the arrays the bags were written from: the desired
lengths at each received sample's own time minus its measured lengths.
"""

import json
import math

import numpy as np
import pytest

from stewart_platform.app import stamps
from stewart_platform.app.bag import analyze as an
from stewart_platform.app.bag import bagio
from stewart_platform.app.bag import synthetic as syn
from stewart_platform.app.bringup import RunConfig, RunResult, format_figures, pose_source
from stewart_platform.kinematics import leg_lengths
from stewart_platform.preset import load_preset
from stewart_platform.rotations import pose7_of_poses
from stewart_sim.backends import leg_forces

pytestmark = pytest.mark.model

T_S = 1e-3
K = 1401
#: Every 7th sample (k = 6, 13, ..., 1399) is not received: the first and the last (1400) are.
DROPPED = np.arange(6, K, 7)


@pytest.fixture(scope='module')
def platform():
    return load_preset('ubc_1997')


def _rms(err):
    return np.sqrt(np.mean(err * err, axis=0))


def _motion(platform, k=K):
    """A 1 Hz, 40 mm x-sine: poses (k, 6) at t_k = k T_s, and measured leg states (k, 6, 3)
    that trail the desired lengths by an error e(t) = 1 mm sin(2 pi 3 t) + 0.2 mm per leg index.
    """
    t = np.arange(k) * T_S
    poses = np.tile(platform.geometry.home_pose, (k, 1))
    poses[:, 0] += 0.04 * np.sin(2.0 * np.pi * t)
    desired = leg_lengths(platform.geometry, poses)
    err = 1e-3 * np.sin(2.0 * np.pi * 3.0 * t)[:, None] + 2e-4 * np.arange(6)[None, :]
    ls = np.zeros((k, 6, 3))
    ls[:, :, 0] = desired - err
    ls[:, :, 1] = np.gradient(ls[:, :, 0], T_S, axis=0)
    ls[:, :, 2] = 3.0e6 + 1e5 * np.sin(2.0 * np.pi * t)[:, None]
    return t, poses, desired, ls


# -- stamps ------------------------------------------------------------------------------------
def test_pair_stamps_and_coverage_literals():
    ls = np.zeros((6, 6, 3))
    ls[:, :, 0] = (1.0 + 0.01 * np.arange(6))[:, None]
    ls[4, :, 0] = ls[3, :, 0]                 # samples 3 and 4 alike (at rest)
    t = np.arange(6) * 1_000_000 + 5_000_000
    keep = [0, 1, 3, 4, 5]                    # joint_states of sample 2 not received
    got = stamps.pair_stamps(ls[[0, 1, 2, 3, 4, 5]], t[keep], ls[keep, :, 0], ls[keep, :, 1])
    assert got.tolist() == [5_000_000, 6_000_000, -1, 8_000_000, 9_000_000, 10_000_000]
    # a leg_state not received: its joint_states pairs with nothing
    got = stamps.pair_stamps(ls[[0, 2, 5]], t, ls[:, :, 0], ls[:, :, 1])
    assert got.tolist() == [5_000_000, 7_000_000, 10_000_000]
    cov = stamps.coverage([5_000_000, 6_000_000, 9_000_000, 10_000_000, -1], 1e-3)
    assert (cov['expected'], cov['received'], cov['missed'], cov['gaps'],
            cov['largest_gap'], cov['off_grid']) == (6, 4, 2, 1, 2, 0)
    assert cov['first_s'] == pytest.approx(5e-3) and cov['last_s'] == pytest.approx(10e-3)
    line = stamps.coverage_line(dict(cov, unpaired=1), 'joint_states')
    assert line.startswith('4 of 6 samples received, 2 missed (33.3 %, 1 gaps, the largest 2')
    assert 'joint_states stamps' in line and '1 leg_state samples without a stamp' in line
    assert 'unknown' in stamps.coverage_line(None, 'log')


# -- stewart bag analyze -----------------------------------------------------------------------
@pytest.fixture(scope='module')
def dropped_bag(platform, tmp_path_factory):
    """Every 7th leg_state and joint_states left out; /clock, pose_command complete."""
    t, poses, desired, ls = _motion(platform)
    path = tmp_path_factory.mktemp('st') / 'bag'
    t_ns = syn.sample_times_ns(K, T_S)
    efforts = np.array([leg_forces(platform, y) for y in ls])
    counts = syn.write_run_bag(path, T_S, ls, np.zeros((K, 6)),
                               poses=(t_ns, pose7_of_poses(poses)), efforts=efforts,
                               drop_samples=DROPPED)
    assert counts['/leg_state'] == counts['/joint_states'] == K - DROPPED.size
    assert counts['/clock'] == K
    with bagio.open_bag(path) as b:           # what the writer wrote: the plant's messages
        st, pos, vel, eff = bagio.joint_state_arrays(b.raw('/joint_states')[1])
    kept = np.setdiff1d(np.arange(K), DROPPED)
    assert np.array_equal(st, t_ns[kept]) and np.array_equal(pos, ls[kept, :, 0])
    assert np.array_equal(vel, ls[kept, :, 1]) and np.array_equal(eff, efforts[kept])
    return path, desired, ls, kept


def test_analyze_counts_the_dropped_samples_and_uses_their_times(dropped_bag, platform,
                                                                 tmp_path):
    path, desired, ls, kept = dropped_bag
    s = an.analyze(path, tmp_path / 'out', platform, plots=False)
    assert s['time_source'] == 'joint_states'
    assert s['samples'] == K - DROPPED.size == 1201
    assert s['samples_expected'] == K and s['samples_missed'] == DROPPED.size == 200
    assert s['coverage']['gaps'] == 200 and s['coverage']['largest_gap'] == 1
    assert s['duration_s'] == pytest.approx((K - 1) * T_S, abs=1e-12)
    ref = _rms(desired[kept] - ls[kept, :, 0])          # at each sample's own time
    got = s['legs']['vs_pose_command_ik']
    np.testing.assert_allclose(got['rms'], ref, rtol=1e-9)
    assert got['samples'] == 1201 and got['samples_outside_stamps'] == 0
    # the n-th received message taken as sample n (what the monitor did) is far off
    wrong = _rms(desired[:kept.size] - ls[kept, :, 0])
    assert np.all(wrong > 1.5 * ref)
    text = (tmp_path / 'out' / 'report.md').read_text()
    assert '1201 of 1401 samples received, 200 missed' in text
    assert 'sample times from joint_states stamps' in text
    assert '200 missed' in an.text_summary(s)


def test_analyze_of_an_older_bag_says_its_time_base(platform, tmp_path):
    """No joint_states: /clock when there is one per sample, else log times (missed unknown)."""
    t, poses, desired, ls = _motion(platform, 500)
    t_ns = syn.sample_times_ns(500, T_S)
    pc = (t_ns, pose7_of_poses(poses))
    syn.write_run_bag(tmp_path / 'old', T_S, ls, np.zeros((500, 6)), poses=pc)
    s = an.analyze(tmp_path / 'old', tmp_path / 'o1', platform, plots=False)
    assert s['time_source'] == 'clock' and s['samples_missed'] == 0
    assert s['samples_expected'] == 500 and 'joint_states' not in s['missing']
    assert any('no joint_states' in n for n in s['notes'])
    assert 'sample times from /clock' in (tmp_path / 'o1' / 'report.md').read_text()
    np.testing.assert_allclose(s['legs']['vs_pose_command_ik']['rms'],
                               _rms(desired - ls[:, :, 0]), rtol=1e-9)
    syn.write_run_bag(tmp_path / 'old2', T_S, ls, np.zeros((500, 6)), poses=pc,
                      drop_samples=np.arange(6, 500, 7))
    s = an.analyze(tmp_path / 'old2', tmp_path / 'o2', platform, plots=False)
    assert s['time_source'] == 'log' and s['samples_missed'] is None
    assert 'unknown' in s['coverage_line']


# -- stewart run's figures ---------------------------------------------------------------------
def test_run_figures_from_monitor_data_with_a_gap(platform):
    """A realtime run's monitor received every sample but each 7th and a burst of 100."""
    cfg = RunConfig(preset_file='unused.yaml', mode='realtime', duration_s=K * T_S, axis='x',
                    amplitude=0.03, frequency_hz=2.0)
    t = np.arange(K) * T_S
    src = pose_source(cfg, platform)
    desired = leg_lengths(platform.geometry, np.array([src.pose_at(x) for x in t]))
    err = 5e-4 * np.cos(2.0 * np.pi * 5.0 * t)[:, None] + 1e-4 * np.arange(6)[None, :]
    ys = np.zeros((K, 6, 3))
    ys[:, :, 0] = desired - err
    ys[:, :, 1] = np.gradient(ys[:, :, 0], T_S, axis=0)
    ys[:, :, 2] = 3e6
    lost = np.union1d(DROPPED, np.arange(500, 600))
    kept = np.setdiff1d(np.arange(K), lost)
    t_ns = syn.sample_times_ns(K, T_S)
    js_kept = np.setdiff1d(kept, [kept[10]])             # one joint_states lost on its own
    js = (t_ns[js_kept], ys[js_kept, :, 0], ys[js_kept, :, 1])
    arrival = np.linspace(0.0, 2.0 * (K - 1) * T_S, K)[kept]   # half real time
    res = RunResult.from_monitor_data(cfg, platform, T_S, ys[kept], js, arrival_s=arrival)
    fig = res.figures()
    assert fig['time_source'] == 'joint_states'
    assert fig['samples'] == kept.size and fig['samples_expected'] == K
    # the leg_state without its joint_states has no time: missed from the stamps' view too
    assert fig['samples_missed'] == lost.size + 1 and fig['coverage']['unpaired'] == 1
    assert fig['sim_s'] == pytest.approx((K - 1) * T_S)
    assert fig['realtime_factor'] == pytest.approx(0.5)
    ref = _rms(err[js_kept])
    np.testing.assert_allclose(fig['leg_rms_error_m'], ref, rtol=1e-9)
    assert np.isnan(res.t[10]) and res.t[11] == pytest.approx(kept[11] * T_S)
    from stewart_sim.report import dumps  # what `stewart run --json` prints
    assert json.loads(dumps(fig))['coverage']['missed'] == lost.size + 1
    lines = format_figures(fig, 'realtime')
    assert lines[1].startswith(f'{kept.size - 1} of {K} samples received, {lost.size + 1} '
                               'missed')
    assert '1 leg_state samples without a stamp' in lines[1]
    # without joint_states: the n-th received is sample n, and the figures say so
    res = RunResult.from_monitor_data(cfg, platform, T_S, ys[kept], None, arrival_s=arrival)
    fig = res.figures()
    assert fig['time_source'] == 'index' and fig['samples_missed'] is None
    assert 'unknown' in format_figures(fig, 'realtime')[1]
    assert not np.allclose(fig['leg_rms_error_m'], ref, rtol=0.5)
    assert math.isclose(fig['sim_s'], (kept.size - 1) * T_S)
