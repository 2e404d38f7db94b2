# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Four-process runs under attack and recovery (issue 15 items 1, 4, 5, 6).

* a rogue publisher sends ``leg_length_setpoint`` of 100 m, -5 m, 0 and 2.05 m into a running
  lockstep pipeline: the controller refuses them (before: the legs went into the end stops at
  full valve opening, a 35 cm drop);
* the lockstep plant is killed and restarted (sim time starts at 0 again): the nodes' notion of
  time resets, the new run is tracked, and the valves do not saturate (before: every pose was
  rejected as out of order and |u| = 1);
* an unstable gain is refused at start: exit status 2 and one line;
* the controller is stopped (SIGSTOP) for 2 s in a realtime run and continued: the loop ramps
  back in (before: a 3 cm transient with |u| = 1 for about 2 s).

Processes inherit the per-run ``ROS_DOMAIN_ID`` of conftest.py and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``; each run has a namespace of its own.
"""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from pipeline_rig import run_config, spin_until  # noqa: E402

from stewart_platform.app import bringup  # noqa: E402
from stewart_platform.preset import config_dir, load_preset  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.flaky(reruns=1)]

PLATFORM = load_preset()
GEO = PLATFORM.geometry

ROGUE = r"""
import sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
rclpy.init(args=sys.argv)
node = rclpy.create_node('rogue')
pub = node.create_publisher(Float64MultiArray, 'leg_length_setpoint',
                            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
end = time.monotonic() + 20.0
while pub.get_subscription_count() == 0 and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
values = [100.0, -5.0, 0.0, 2.05]
for k in range(200):                      # 2 s at 100 Hz (wall)
    data = [1.25] * 6
    data[k % 6] = values[k % 4]
    if k % 2:
        data = [values[k % 4]] * 6
    pub.publish(Float64MultiArray(data=data))
    time.sleep(0.01)
print('rogue: 200 setpoints sent', flush=True)
node.destroy_node()
rclpy.try_shutdown()
"""


def _config(**kwargs):
    return run_config('rec', **dict(dict(start_timeout_s=90.0), **kwargs))


_spin_until = spin_until


def test_setpoints_outside_the_stroke_are_refused_by_the_controller(tmp_path):
    """Issue 15 item 1, with a rogue process publishing beside the kinematics node."""
    b = bringup.Bringup(_config(extra_params={'controller_node': [
        ('diagnostics_period_s', '0.1')]}), PLATFORM)
    rogue = None
    try:
        assert b.start()
        m = b.monitor
        assert _spin_until(b, lambda: len(m.leg_state) > 500, 60.0)
        ns = b.cfg.namespace
        rogue = subprocess.Popen([sys.executable, '-c', ROGUE, '--ros-args', '-r',
                                  f'__ns:=/{ns}'], env=b.env, stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, start_new_session=True)
        n0 = len(m.leg_state)
        end = time.monotonic() + 60.0
        while rogue.poll() is None and time.monotonic() < end:
            m.executor.spin_once(timeout_sec=0.01)
        out = rogue.communicate(timeout=10)[0].decode()
        assert 'rogue: 200 setpoints sent' in out, out
        assert _spin_until(b, lambda: len(m.leg_state) > n0 + 500, 60.0)
        cmds = np.array(m.valve_command_arrays())
        y = m.leg_state_arrays()
    finally:
        if rogue is not None and rogue.poll() is None:
            os.killpg(rogue.pid, signal.SIGKILL)
        b.shutdown()
        b.close()
    lengths = y[:, :, 0]
    # the legs stayed on the x-sine: nowhere near an end stop (the sine needs +/-30 mm)
    assert np.all(np.abs(lengths - 1.25) < 0.05)
    pose = np.array(m.pose)[:, 1:]
    assert np.ptp(pose[:, 2]) < 0.01                   # no drop (before: 35 cm)
    assert np.max(np.abs(cmds)) < 1.0                  # never at full valve opening


def test_a_restarted_lockstep_plant_is_tracked_again_without_saturating(tmp_path):
    """Issue 15 item 4: the plant killed and started again, sim time back at 0."""
    b = bringup.Bringup(_config(log_dir=str(tmp_path / 'logs'), extra_params={
        'plant_node': [('diagnostics_period_s', '0.1')]}), PLATFORM)
    try:
        assert b.start()
        m = b.monitor
        assert _spin_until(b, lambda: len(m.leg_state) > 1500, 90.0)
        plant = b.procs['plant_node']
        os.killpg(plant.pid, signal.SIGKILL)
        plant.wait()
        b.monitor.spin_for(0.3)
        n_state, n_cmd = len(m.leg_state), len(m.valve_command)
        b._spawn('plant_node')
        assert _spin_until(b, lambda: len(m.leg_state) > n_state + 1500, 120.0)
        cmds = np.array(m.valve_command_arrays()[n_cmd:])
        y = m.leg_state_arrays()[n_state:]
    finally:
        b.shutdown()
        b.close()
    assert len(cmds) > 1000
    assert np.max(np.abs(cmds[:500])) < 0.9            # before: |u| = 1 right after
    # the new run tracks the sine: the legs swing by about the sine's amplitude again
    swing = np.ptp(y[500:1500, :, 0], axis=0)
    assert np.max(swing) > 0.02
    log = (tmp_path / 'logs' / 'kinematics_node.log').read_text()
    assert log.count('rejected pose_command (order') <= 2   # before: every pose


def test_an_unstable_gain_is_refused_at_start_with_one_line():
    """Issue 15 item 5: kp_per_m2 = 1e6 started and drove a limit cycle."""
    proc = subprocess.run([sys.executable, '-m', 'stewart_control.controller_node',
                           '--ros-args', '-p', 'kp_per_m2:=1000000.0'], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2
    err = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and 'kp_per_m2' in err[0] and 'stable limit' in err[0], proc.stderr
    assert 'Traceback' not in proc.stderr


def _slow_preset(tmp_path, period_s):
    """The default preset with another control period (a realtime loop a loaded 2-core machine
    keeps up with: four Python processes at 1 kHz do not, docs/measurements.md).
    """
    text = (config_dir() / 'ubc_1997.yaml').read_text()
    assert 'sample_period_s: 0.001' in text
    path = tmp_path / 'preset.yaml'
    path.write_text(text.replace('sample_period_s: 0.001', f'sample_period_s: {period_s!r}'))
    return path, load_preset(path)


def test_a_stopped_and_continued_controller_ramps_back_in(tmp_path):
    """Issue 15 item 6: SIGSTOP / SIGCONT of the controller in realtime (a 4 ms loop)."""
    preset, platform = _slow_preset(tmp_path, 0.004)
    b = bringup.Bringup(_config(mode='realtime', amplitude=0.0, log_dir=str(tmp_path / 'logs'),
                                preset_file=str(preset),
                                extra_params={'plant_node': [('command_timeout_s', '0.2')]}),
                        platform)
    try:
        assert b.start()
        m = b.monitor
        assert _spin_until(b, lambda: len(m.leg_state) > 500, 60.0)
        ctl = b.procs['controller_node']
        os.killpg(ctl.pid, signal.SIGSTOP)
        m.spin_for(2.0)
        n_cmd, n_pose = len(m.valve_command), len(m.pose)
        os.killpg(ctl.pid, signal.SIGCONT)
        m.spin_for(3.0)
        cmds = np.array(m.valve_command_arrays()[n_cmd:])
        z = np.array(m.pose)[n_pose:, 3]
        z_before = np.array(m.pose)[:n_pose, 3]
    finally:
        b.shutdown()
        b.close()
    assert len(cmds) > 300                               # 750 in 3 s at 250 Hz
    # no jump: the valves never near full opening after the resume (before: |u| = 1 for 2 s)
    assert np.max(np.abs(cmds)) < 0.5
    # the platform came back smoothly to where it was held (before: a 3 cm transient)
    home_z = float(np.median(z_before[:200]))
    overshoot = np.max(z - home_z) if z.size else 0.0
    assert overshoot < 0.005 and abs(z[-1] - home_z) < 0.003
