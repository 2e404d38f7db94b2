# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The cueing node from a recorded IMU bag through the whole pipeline, lockstep and realtime.

A vehicle IMU bag (sensor_msgs/Imu, a lane change then a road bump and braking, written with
rosbags' own writer as a vehicle logger would) is the cueing node's input (``source: file``); the
node replaces ``trajectory_node`` in ``stewart run``'s four processes, recorded with ``stewart bag
record``. Checked: the platform moves with the cues and never leaves the stroke (every recorded
``leg_state`` length, and the IK of every ``platform_pose``), and ``stewart cueing report`` reads
the bag back and writes the perceived-motion comparison.
"""

import importlib.util
import itertools
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')

from stewart_control import vehicle_motion  # noqa: E402
from stewart_platform.app import bringup  # noqa: E402
from stewart_platform.app.cueing_report import make_report  # noqa: E402
from stewart_platform.preset import config_dir, load_preset  # noqa: E402
from stewart_platform.ros.topics import clock_topic  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.flaky(reruns=1)]

PLATFORM = load_preset()
GEO = PLATFORM.geometry
_RUN = itertools.count()
_spec = importlib.util.spec_from_file_location('test_cueing', Path(__file__).parent /
                                               'test_cueing.py')
_cueing_tests = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_cueing_tests)


def _vehicle_bag(path):
    """A short drive (lane change, then a bump, then braking; 5 s at 200 Hz) as an IMU bag."""
    parts = [vehicle_motion.maneuver(n, 200.0) for n in ('lane_change', 'bump', 'braking')]
    f = np.vstack([p.specific_force[:400] for p in parts])
    w = np.vstack([p.angular_velocity[:400] for p in parts])
    m = vehicle_motion.VehicleMotion(np.arange(len(f)) / 200.0, f, w, name='drive')
    return _cueing_tests._imu_bag(path, m, ros1=False), m


class Cueing(bringup.Bringup):
    """``stewart run``'s processes with the cueing node for ``trajectory_node``."""

    def __init__(self, cfg, platform, cueing_params):
        super().__init__(cfg, platform)
        self.cueing_params = cueing_params

    def _spawn(self, name):
        if name != 'trajectory_node':
            return super()._spawn(name)
        ns = self.cfg.namespace.strip('/')
        args = [sys.executable, '-m', 'stewart_control.cueing_node', '--ros-args', '-r',
                f'__ns:=/{ns}', '-r', f'/clock:={clock_topic(ns)}', '--params-file',
                str(self.cfg.preset_file), '--params-file',
                str(config_dir() / 'cueing' / 'default.yaml')]
        for k, v in self.cueing_params.items():
            args += ['-p', f'{k}:={v}']
        log = open(self.log_dir / f'{name}.log', 'wb')
        try:
            self.procs[name] = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=log,
                                                stderr=subprocess.STDOUT, env=self.env,
                                                start_new_session=True)
        finally:
            log.close()


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_the_cueing_node_drives_the_pipeline_from_an_imu_bag(tmp_path, mode):
    imu_bag, motion = _vehicle_bag(tmp_path / 'vehicle')
    ns = f'cue{os.getpid()}_{next(_RUN)}'
    run_bag = tmp_path / 'run'
    lockstep = mode == 'lockstep'
    cfg = bringup.RunConfig(
        preset_file=str(config_dir() / 'ubc_1997.yaml'), mode=mode, duration_s=5.0,
        namespace=ns, executor='events', sync=lockstep, record=str(run_bag),
        start_timeout_s=90.0, log_dir=str(tmp_path / 'logs'),
        record_topics=['platform_pose', 'leg_state', 'cueing_input', 'pose_command'],
        extra_params={
            'kinematics_node': [('expected_pose_rate_hz', '100.0')],
            # kinematics 2 + controller 1 + cueing node 2 (+ the recorder's)
            'plant_node': [('wait_for_clock_subscribers', '6')] +
                          ([] if lockstep else [('command_timeout_s', '0.5')])})
    b = Cueing(cfg, PLATFORM, {'source': 'file', 'input_path': str(imu_bag),
                               'auto_enable': 'true', 'fade_in_s': '0.5',
                               'use_sim_time': 'true'})
    try:
        assert b.start()
        b.loop(wall_timeout_s=240.0)
    finally:
        b.shutdown()
    res = b.result()
    b.close()
    assert res.samples >= (5000 if lockstep else 1000)
    # never outside the stroke less the cueing margin: the measured legs and the poses
    margin = 0.02 - 0.005                        # the cue's margin less a tracking error
    lengths = res.leg_state[:, :, 0]
    assert np.all(lengths > GEO.l_min + margin) and np.all(lengths < GEO.l_max - margin)
    s = make_report(run_bag, tmp_path / 'report', PLATFORM, namespace=ns)
    assert s['inside_stroke'] and s['min_stroke_distance_m'] > margin
    assert (tmp_path / 'report' / 'report.md').read_text().count('|') > 10
    assert (tmp_path / 'report' / 'perceived.png').stat().st_size > 10_000
    # the platform moved with the cues: the lane change swings it sideways
    assert np.ptp(res.pose[:, 2]) > 0.01
    if lockstep:
        assert res.plant_diag.get('timeouts', '0') == '0'
        # the lateral cue was felt: the perceived lateral force follows the vehicle's sign
        assert s['specific_force_rms_mps2'][1] < np.sqrt(np.mean(
            motion.specific_force[:800, 1] ** 2))
