# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Four-process runs with faults and neighbours: namespaces, a controller crash, command bounds.

* two platforms in two namespaces side by side (each with its own ``/clock``), lockstep with
  ``sync_setpoints``: each equals the offline closed loop of its own trajectory (different
  amplitudes) bit for bit, so nothing crossed over;
* the controller process killed (SIGKILL) mid-motion: the plant goes to its safe state within
  its command timeout (diagnostics say so, the legs stop), and a restarted controller resumes
  the lockstep loop;
* no valve command outside [-1, 1] (or non-finite) is ever published, also with a gain far
  above the preset's that drives the valves into saturation.

Processes inherit the per-run ``ROS_DOMAIN_ID`` of conftest.py and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``; every run has a namespace of its own.
"""

import os
import signal
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from pipeline_rig import run_config, spin_until  # noqa: E402

from stewart_control.gain_limits import stable_kp_max  # noqa: E402
from stewart_control.laws import make_law  # noqa: E402
from stewart_platform.app import bringup  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402
from stewart_sim.closed_loop import run_closed_loop  # noqa: E402
from stewart_sim.plant import Plant  # noqa: E402

# Separate node processes on a shared 2-core machine: a rare scheduling stall is retried once
# (pytest-rerunfailures); a real fault fails both runs.
pytestmark = [pytest.mark.ros, pytest.mark.flaky(reruns=1)]

PLATFORM = load_preset()


def _config(**kwargs):
    return run_config('fault', **kwargs)


def _commands_bounded(b):
    cmds = b.monitor.valve_command_arrays()
    assert cmds, 'no valve_command recorded'
    c = np.array(cmds)
    assert c.shape[1] == 6 and np.all(np.isfinite(c)) and np.all(np.abs(c) <= 1.0)
    return c


def test_two_platforms_in_two_namespaces_follow_their_own_trajectories():
    """Side by side, each lockstep loop (with sync) equals its own offline closed loop."""
    amplitudes = (0.05, 0.02)
    runs = [bringup.Bringup(_config(amplitude=a, duration_s=1.0, sync=True), PLATFORM)
            for a in amplitudes]
    try:
        for b in runs:
            assert b.start()
        end = time.monotonic() + 90.0
        while any(b.procs['plant_node'].poll() is None for b in runs):
            assert time.monotonic() < end, 'the plants did not finish'
            for b in runs:
                b.monitor.executor.spin_once(timeout_sec=0.005)
        for b in runs:
            b.monitor.spin_for(0.3)
            _commands_bounded(b)
    finally:
        for b in runs:
            b.shutdown()
    for b, amplitude in zip(runs, amplitudes):
        res = b.result()
        b.close()
        assert res.samples == 1000
        assert res.exit_codes == dict.fromkeys(bringup.NODE_NAMES, 0)
        # each platform swings along x by about its own amplitude ...
        assert 0.7 * 2 * amplitude < np.ptp(res.pose[:, 1]) < 1.3 * 2 * amplitude
        # ... and its legs are exactly those of its own trajectory's offline closed loop
        setpoints = bringup.reference_setpoints(b.cfg, PLATFORM, res.samples)
        ref = run_closed_loop(Plant(PLATFORM), make_law('pressure_feedback', PLATFORM),
                              setpoints)
        assert np.array_equal(res.leg_state, ref.leg_state)


def _diag(b):
    return b.monitor.plant_diag


_spin_until = spin_until


def test_controller_killed_mid_motion_gives_the_safe_state_and_a_restart_resumes():
    timeout_s = 0.3
    b = bringup.Bringup(_config(extra_params={'plant_node': [
        ('command_timeout_s', str(timeout_s)), ('diagnostics_period_s', '0.1')]}), PLATFORM)
    try:
        assert b.start()
        m = b.monitor
        assert _spin_until(b, lambda: len(m.leg_state) > 500, 30.0)
        assert _diag(b).get('safe state') == 'False'
        ctl = b.procs['controller_node']
        os.killpg(ctl.pid, signal.SIGKILL)
        ctl.wait()
        t_kill = time.monotonic()
        # commands the controller published before it died may still be on their way to the
        # monitor: drain them (0.1 s, well inside the plant's timeout) before counting
        _spin_until(b, lambda: False, 0.1)
        n_cmd, n_kill = len(m.valve_command), len(m.leg_state)
        # the plant goes to its safe state within its timeout (plus one diagnostics period)
        assert _spin_until(b, lambda: _diag(b).get('safe state') == 'True', 5.0)
        assert time.monotonic() - t_kill < timeout_s + 2.0     # + diagnostics, load
        assert 'safe state' in _diag(b)['message'] and int(_diag(b)['timeouts']) == 1
        # it keeps stepping with the valves at null: the legs come to rest, no command arrives
        n_state = len(m.leg_state)
        assert _spin_until(b, lambda: len(m.leg_state) > n_state + 1000, 10.0)
        assert len(m.valve_command) <= n_cmd + 1
        y = m.leg_state_arrays()
        v_moving = np.max(np.abs(y[n_kill - 500:n_kill, :, 1]))
        assert np.max(np.abs(y[-50:, :, 1])) < 0.2 * v_moving    # leg velocities die out
        # a restarted controller resumes the lockstep loop
        b._spawn('controller_node')
        assert _spin_until(b, lambda: _diag(b).get('safe state') == 'False', 60.0)
        n_cmd = len(m.valve_command)
        assert _spin_until(b, lambda: len(m.valve_command) > n_cmd + 500, 30.0)
        assert 'safe state' not in _diag(b)['message']
        c = _commands_bounded(b)
        assert np.max(np.abs(c[-200:])) > 0.0                  # tracking the sine again
        y = m.leg_state_arrays()
        assert np.max(np.abs(y[-200:, :, 1])) > 1e-3
    finally:
        b.shutdown()
        b.close()


def test_no_valve_command_leaves_the_unit_interval_even_in_saturation():
    # a gain near the stable limit (ten times the preset's was above it: refused since issue
    # 15 item 5) and a fast motion: the valves saturate, the controller clips to [-1, 1]
    kp = 0.9 * stable_kp_max(PLATFORM, 'pressure_feedback')
    b = bringup.Bringup(_config(duration_s=1.0, amplitude=0.1, frequency_hz=2.0, extra_params={
        'controller_node': [('kp_per_m2', repr(kp))]}), PLATFORM)
    try:
        assert b.start()
        b.loop(wall_timeout_s=60.0)
        c = _commands_bounded(b)
    finally:
        b.shutdown()
        b.close()
    assert np.max(np.abs(c)) == 1.0                              # saturation was reached
