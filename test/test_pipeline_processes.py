# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The four nodes as four processes over real DDS (loopback) against the offline harness.

The x-sine (1 Hz, 0.05 m along x) from the trajectory node at the plant rate with
``sync_setpoints``, 3 s of sim time in lockstep: the ``leg_state`` samples recorded by a
subscriber in this process (the bytes on the wire) equal
:func:`stewart_sim.closed_loop.run_closed_loop` for the same setpoints, and two runs give the
same bytes. Processes inherit the per-run ``ROS_DOMAIN_ID`` of conftest.py and
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``; each run has a namespace (and ``/clock``) of its own.
"""

import itertools
import os

import numpy as np
import pytest

pytest.importorskip('rclpy')

from stewart_control.laws import make_law  # noqa: E402
from stewart_platform.app import bringup  # noqa: E402
from stewart_platform.preset import config_dir, load_preset  # noqa: E402
from stewart_sim.closed_loop import run_closed_loop  # noqa: E402
from stewart_sim.plant import Plant  # noqa: E402

pytestmark = pytest.mark.ros

PLATFORM = load_preset()
DURATION_S = 3.0
_RUN = itertools.count()


def _config(**kwargs):
    options = dict(preset_file=str(config_dir() / 'ubc_1997.yaml'), mode='lockstep',
                   duration_s=DURATION_S, namespace=f'pipe{os.getpid()}_{next(_RUN)}',
                   executor='events', axis='x', amplitude=0.05, frequency_hz=1.0, sync=True,
                   raw=True)
    options.update(kwargs)
    return bringup.RunConfig(**options)


@pytest.fixture(scope='module')
def runs():
    """Two lockstep runs of the x-sine, four processes each."""
    out = []
    for _ in range(2):
        cfg = _config()
        out.append((cfg, bringup.run(cfg, PLATFORM)))
    return out


@pytest.fixture(scope='module')
def reference():
    cfg = _config()
    k_total = bringup.max_samples(cfg, PLATFORM.control.sample_period)
    setpoints = bringup.reference_setpoints(cfg, PLATFORM, k_total)
    return run_closed_loop(Plant(PLATFORM), make_law('pressure_feedback', PLATFORM), setpoints)


def test_every_sample_is_recorded_and_every_node_stops_cleanly(runs):
    k_total = int(round(DURATION_S / PLATFORM.control.sample_period))
    for _, res in runs:
        assert res.samples == k_total
        assert res.commands == k_total
        assert res.exit_codes == dict.fromkeys(bringup.NODE_NAMES, 0)
        assert 0.0 < res.command_abs_max <= 1.0
        assert res.plant_diag.get('timeouts', '0') == '0'


def test_tracking_equals_the_offline_closed_loop(runs, reference):
    for _, res in runs:
        lengths = res.leg_state[:, :, 0]
        assert lengths.shape == reference.length.shape
        assert np.max(np.abs(lengths - reference.length)) <= 1e-6
        assert np.array_equal(res.leg_state, reference.leg_state)     # in fact bit for bit


def test_two_runs_give_identical_samples(runs):
    (_, a), (_, b) = runs
    assert len(a.leg_state_raw) == len(b.leg_state_raw) > 0
    assert a.leg_state_raw == b.leg_state_raw
    assert np.array_equal(a.leg_state, b.leg_state)


def test_the_platform_follows_the_sine(runs, reference):
    _, res = runs[0]
    fig = res.figures()
    amplitude = 0.05
    # the measured lengths follow the desired ones to a small fraction of the motion
    assert max(fig['leg_peak_error_m']) < 0.25 * amplitude
    assert fig['x_error_amplitude_m'] < 0.25 * amplitude
    swing = np.ptp(res.leg_state[:, :, 0], axis=0)
    assert np.all(swing > 0.5 * np.ptp(reference.setpoint, axis=0))


def test_composed_plant_and_controller_equal_the_offline_loop(reference):
    """The plant and the controller in one process, linked in-process (each command applied in
    the executor's next turn): the same offline closed loop, bit for bit.
    """
    res = bringup.run(_config(compose=True), PLATFORM)
    k_total = int(round(DURATION_S / PLATFORM.control.sample_period))
    assert res.samples == res.commands == k_total
    assert res.exit_codes and set(res.exit_codes.values()) == {0}
    assert 'controller_node' not in res.exit_codes                # one process for both
    assert np.array_equal(res.leg_state, reference.leg_state)


def test_sync_every_10_equals_the_offline_loop_with_held_setpoints():
    """Poses at 100 Hz, the controller waiting on every 10th sample: still the offline closed
    loop bit for bit, with each grid sample's setpoint held for 10 samples.
    """
    cfg = _config(sync_every=10, duration_s=1.0)
    res = bringup.run(cfg, PLATFORM)
    k_total = bringup.max_samples(cfg, PLATFORM.control.sample_period)
    assert res.samples == k_total
    setpoints = bringup.reference_setpoints(cfg, PLATFORM, k_total)
    assert np.array_equal(setpoints[10:20], np.repeat(setpoints[10:11], 10, axis=0))
    ref = run_closed_loop(Plant(PLATFORM), make_law('pressure_feedback', PLATFORM), setpoints)
    assert np.array_equal(res.leg_state, ref.leg_state)
    # the held setpoints are a different loop from the 1 kHz one
    every = bringup.reference_setpoints(_config(duration_s=1.0), PLATFORM, k_total)
    assert not np.array_equal(every, setpoints)
