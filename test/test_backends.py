# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The plant node's backends and delay line (ROS-free): the node's step order is the harness's."""

import numpy as np
import pytest

from stewart_control.laws import make_law
from stewart_control.trajectories import sine
from stewart_platform.errors import InputError
from stewart_platform.kinematics import leg_lengths
from stewart_platform.preset import load_preset
from stewart_sim.backends import BACKENDS, SAFE_COMMAND, SimBackend, make_backend
from stewart_sim.closed_loop import DelayLine, run_closed_loop
from stewart_sim.plant import Plant

pytestmark = pytest.mark.model


@pytest.fixture(scope='module')
def platform():
    return load_preset()


def test_delay_line_is_a_fifo_of_d_commands():
    line = DelayLine(2, np.full(6, 0.5))
    out = [line.push(np.full(6, float(k)))[0] for k in range(5)]
    assert out == [0.5, 0.5, 0.0, 1.0, 2.0]
    line.fill(SAFE_COMMAND)
    assert line.push(np.ones(6))[0] == 0.0 and line.push(np.ones(6))[0] == 0.0
    assert line.push(np.ones(6))[0] == 1.0
    assert DelayLine(0, np.zeros(6)).push(np.full(6, 3.0))[0] == 3.0
    for bad in (-1, 1.5, True):
        with pytest.raises(InputError):
            DelayLine(bad, np.zeros(6))


@pytest.mark.parametrize('delay', [0, 1, 2])
def test_the_node_step_order_equals_run_closed_loop(platform, delay):
    """read_state -> law -> delay line -> apply_command -> step, as the plant node does."""
    t = np.arange(200) * platform.control.sample_period
    setpoints = leg_lengths(platform.geometry, sine(t, 'z', 0.01, 2.0, platform).poses)
    ref = run_closed_loop(Plant(platform), make_law('pressure_feedback', platform), setpoints,
                          delay=delay)
    backend = SimBackend(platform)
    u0 = backend.reset()
    line = DelayLine(delay, u0)
    law = make_law('pressure_feedback', platform)
    for k in range(len(t)):
        y = backend.read_state()
        assert np.array_equal(y, ref.leg_state[k]), k
        u = law.update(setpoints[k], y)
        backend.apply_command(line.push(u))
        backend.step()


def test_sim_backend_starts_at_equilibrium_and_checks_commands(platform):
    backend = make_backend('sim', platform)
    assert backend.simulated and backend.period_s == platform.control.sample_period
    x0, u0 = Plant(platform).equilibrium()
    assert np.array_equal(backend.reset(), u0)
    pos, quat = backend.read_pose()
    assert np.array_equal(pos, platform.geometry.home_pose[:3])
    assert np.allclose(quat, [0.0, 0.0, 0.0, 1.0])
    for bad in (np.full(6, np.nan), np.zeros(5)):
        with pytest.raises(InputError):
            backend.apply_command(bad)
    backend.apply_command(np.full(6, 3.0))                 # saturated, as the plant does
    assert np.array_equal(backend._u, np.ones(6))
    with pytest.raises(InputError, match='unknown backend'):
        make_backend('hardware', platform)
    assert set(BACKENDS) == {'sim', 'bridge'}             # issue 9: the valve I/O bridge
    assert set(SimBackend.OPTIONS) == {'legs', 'payload_mass'}
