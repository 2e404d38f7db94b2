# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""An external cueing node at 60 Hz with jitter drives the pipeline: each QoS, each clock.

The publisher is ``test/fixtures/external_cueing_node.py``: plain rclpy, no project imports, as a
user writes one. It replaces ``trajectory_node`` in a four-process lockstep run with the
controller's ``sync_setpoints`` (``stewart run --sync``'s set-up) or without, recorded with
``stewart bag record``:

* on sim time (poses on its own 60 Hz grid, stamped with it, published after a random delay of
  up to 3 ms): the run is deterministic at the stream's own rate: the recorded ``leg_state``
  equals :func:`stewart_sim.closed_loop.run_closed_loop` of the setpoints the ROS-free playout
  gives for the same poses, bit for bit, with a RELIABLE and with a BEST_EFFORT publisher;
* on the wall clock (stamped with the system time while the pipeline runs on sim time, lockstep
  without ``sync_setpoints``): the stream is recognised as another clock, restamped on arrival,
  and drives the pipeline without a lock-out and without pacing it one sample per pose.

Both: a setpoint at every sample and no staircase. Processes inherit the per-run
``ROS_DOMAIN_ID`` of conftest.py and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``.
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

from stewart_control import controller_core, controller_node  # noqa: E402
from stewart_control.laws import make_law  # noqa: E402
from stewart_control.setpoint import (  # noqa: E402
    PosePlayout,
    RateLimiter,
    SetpointGate,
    SetpointGuard,
)
from stewart_platform.app import bringup  # noqa: E402
from stewart_platform.app.bag import bagio  # noqa: E402
from stewart_platform.kinematics import leg_lengths  # noqa: E402
from stewart_platform.preset import config_dir, load_preset  # noqa: E402
from stewart_platform.ros import messages as ros_io  # noqa: E402
from stewart_platform.ros.topics import clock_topic  # noqa: E402
from stewart_sim.closed_loop import DelayLine, run_closed_loop  # noqa: E402
from stewart_sim.plant import Plant  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.flaky(reruns=1)]

PLATFORM = load_preset()
GEO = PLATFORM.geometry
FIXTURE = Path(__file__).parent / 'fixtures' / 'external_cueing_node.py'
RATE_HZ = 60.0
DURATION_S = 1.5
_RUN = itertools.count()
_spec = importlib.util.spec_from_file_location('external_cueing_node', FIXTURE)
external = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(external)


class External(bringup.Bringup):
    """``stewart run``'s processes with the external cueing node for ``trajectory_node``."""

    def __init__(self, cfg, platform, ext_args):
        super().__init__(cfg, platform)
        self.ext_args = ext_args

    def _spawn(self, name):
        if name != 'trajectory_node':
            return super()._spawn(name)
        ns = self.cfg.namespace.strip('/')
        log = open(self.log_dir / f'{name}.log', 'wb')
        try:
            self.procs[name] = subprocess.Popen(
                [sys.executable, str(FIXTURE), *self.ext_args, '--home-z',
                 repr(float(GEO.home_pose[2])), '--ros-args', '-r', f'__ns:=/{ns}', '-r',
                 f'/clock:={clock_topic(ns)}'], stdin=subprocess.DEVNULL, stdout=log,
                stderr=subprocess.STDOUT, env=self.env, start_new_session=True)
        finally:
            log.close()


def _run(tmp_path, qos, clock):
    ns = f'ext{os.getpid()}_{next(_RUN)}'
    bag = tmp_path / f'{qos}_{clock}'
    kin = [('expected_pose_rate_hz', repr(RATE_HZ))] if clock == 'sim' else []
    # the plant's /clock gate: kinematics (2), controller (1), the publisher on sim time (2)
    n_clock = 3 + (2 if clock == 'sim' else 0) + 1           # + the recorder's
    cfg = bringup.RunConfig(
        preset_file=str(config_dir() / 'ubc_1997.yaml'), mode='lockstep',
        duration_s=DURATION_S, namespace=ns, executor='events', sync=True,
        record=str(bag),
        start_timeout_s=90.0,
        record_topics=['pose_command', 'leg_length_setpoint', 'leg_state', '/clock'],
        log_dir=str(tmp_path / f'logs_{qos}_{clock}'),
        extra_params={'kinematics_node': kin,
                      'plant_node': [('wait_for_clock_subscribers', str(n_clock))]})
    b = External(cfg, PLATFORM, ['--qos', qos, '--clock', clock, '--rate', repr(RATE_HZ),
                                 '--jitter-ms', '3'])
    try:
        assert b.start()
        b.loop(wall_timeout_s=120.0)
        wall = b.monitor.leg_state_wall
    finally:
        b.shutdown()
    res = b.result()
    b.close()
    with bagio.open_bag(bag) as rb:
        t_ns, data = rb.raw(rb.resolve('leg_length_setpoint', ns))
        setpoints, _ = bagio.float64_arrays(data, (6,), 'leg_length_setpoint')
    res.setpoint_t = np.array(t_ns, dtype=np.int64) * 1e-9     # sim time of receipt [s]
    return res, setpoints, wall[-1] - wall[0]


def _reference_setpoints(k_total):
    """What the kinematics node computes at each sample from the publisher's sim-time grid."""
    period_ns = int(round(PLATFORM.control.sample_period * 1e9))
    step_ns = int(round(1e9 / RATE_HZ))
    pl = PosePlayout('cubic', PLATFORM.control.sample_period)
    pl.expect(1.0 / RATE_HZ)
    lim = RateLimiter()
    out, n = [], 0
    for k in range(k_total):
        t = k * period_ns
        while n * step_ns <= t:
            p = external.pose_at(n * step_ns * 1e-9, 0.03, 0.7, GEO.home_pose[2])
            pl.add(n * step_ns, ros_io.normalised_pose(p[:3], p[3:]))
            n += 1
        pose, _, _ = pl.evaluate(t)
        target = np.clip(leg_lengths(GEO, pose), GEO.l_min, GEO.l_max)
        out.append(lim(target, 1e-3, 1.0, 50.0, GEO.l_min, GEO.l_max))
    return np.array(out)


def _guarded_closed_loop(setpoints):
    """:func:`run_closed_loop` with the controller's gate and setpoint guard in the loop (its
    default parameters): one fresh setpoint per sample, as lockstep with sync_setpoints.
    """
    ctl = {p.name: p.default for p in controller_node.PARAMS}
    guard = SetpointGuard(GEO.l_min, GEO.l_max, period_s=PLATFORM.control.sample_period)
    guard.set_limits(*(ctl[n] for n in controller_core.GUARD_PARAMS))
    gate = SetpointGate(ctl['setpoint_timeout_s'], guard=guard)
    plant = Plant(PLATFORM)
    law = make_law('pressure_feedback', PLATFORM)
    x, u0 = plant.equilibrium()
    delay = DelayLine(PLATFORM.control.delay_samples, u0)
    out = np.empty((len(setpoints), 6, 3))
    for k, sp in enumerate(setpoints):
        y = plant.leg_state(x)
        out[k] = y
        gate.on_setpoint(sp, k * 1_000_000)
        gate.on_sample(y, 0.0)
        l_d, _ = gate.inputs(y, k * 1_000_000)
        plant.step_zoh(x, delay.push(law.update(l_d, y)))
    return out


def _smooth(setpoints, bound=2 * 0.03 * 2 * np.pi * 0.7 * 1e-3 * 1.5):
    """No staircase: during the motion every sample's setpoint moves, by no more than
    ``bound`` per sample (default twice the motion's largest step: 0.03 m at 0.7 Hz, about
    0.13 mm per ms on a leg).
    """
    d = np.max(np.abs(np.diff(setpoints[50:], axis=0)), axis=1)
    assert np.count_nonzero(d == 0.0) <= 0.01 * d.size
    assert d.max() < bound


@pytest.mark.parametrize('qos', ['reliable', 'best_effort'])
def test_a_sim_time_stream_is_deterministic_at_its_own_rate(tmp_path, qos):
    res, setpoints, wall_s = _run(tmp_path, qos, 'sim')
    k_total = int(round(DURATION_S / PLATFORM.control.sample_period))
    assert res.samples == k_total and res.exit_codes['plant_node'] == 0
    assert res.plant_diag.get('timeouts', '0') == '0'
    ref = _reference_setpoints(k_total)
    assert len(setpoints) == k_total and np.array_equal(setpoints, ref)
    # the stream starts 12.6 mm off home (y): the controller fades in over engage_time_s
    assert np.array_equal(res.leg_state, _guarded_closed_loop(ref))   # bit for bit
    plain = run_closed_loop(Plant(PLATFORM), make_law('pressure_feedback', PLATFORM), ref)
    assert not np.array_equal(res.leg_state, plain.leg_state)
    _smooth(setpoints)
    # not one sample per pose: 90 poses, 1500 samples, in seconds of wall time
    assert wall_s < 60.0


@pytest.mark.parametrize('qos', ['reliable', 'best_effort'])
def test_a_wall_clock_stream_drives_the_sim_time_pipeline(tmp_path, qos):
    res, setpoints, wall_s = _run(tmp_path, qos, 'wall')
    k_total = int(round(DURATION_S / PLATFORM.control.sample_period))
    assert res.samples == k_total and res.plant_diag.get('timeouts', '0') == '0'
    assert len(setpoints) > 0.9 * k_total
    # the stream's motion is compressed by sim time running slower than the wall clock (and
    # on a loaded machine a setpoint may miss its sample's sync wait): the bound is the
    # kinematics node's rate limit, 1 m/s over the sim time between two setpoints
    dt = np.maximum(np.diff(res.setpoint_t), 1e-3)
    step = np.max(np.abs(np.diff(setpoints, axis=0)), axis=1)
    assert np.all(step <= 1.0 * (dt + 1e-3) * (1 + 1e-9))
    assert np.count_nonzero(step[50:] == 0.0) <= 0.01 * step.size      # no staircase
    # the platform moved with the stream: x swings by a good part of the 2 x 0.03 m
    assert np.ptp(res.pose[:, 1]) > 0.01
    assert wall_s < 60.0
