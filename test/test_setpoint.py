# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The nodes' ROS-free setpoint logic (stewart_control.setpoint): rate limiter, pose sources,
the controller's hold / latch / sync gate.
"""

import numpy as np
import pytest

from stewart_control.setpoint import PoseSource, RateLimiter, SetpointGate
from stewart_control.trajectories import sine
from stewart_platform.kinematics import leg_lengths
from stewart_platform.preset import load_preset

pytestmark = pytest.mark.model

PLATFORM = load_preset()
GEO = PLATFORM.geometry
HOME = np.array(GEO.home_pose)
MS = 1_000_000


def test_rate_limiter_passes_feasible_motion_and_bounds_steps():
    lo, hi = GEO.l_min, GEO.l_max
    dt, v_max, a_max = 1e-3, 0.2, 10.0
    # a feasible motion passes unchanged, bit for bit
    lim = RateLimiter()
    t = np.arange(2000) * dt
    targets = leg_lengths(GEO, sine(t, 'z', 0.02, 1.0, HOME).poses)    # ~0.1 m/s, ~0.8 m/s^2
    out = np.array([lim(x, dt, v_max, a_max, lo, hi) for x in targets])
    assert np.array_equal(out, targets) and lim.limited == 0
    # random steps: bounded velocity and acceleration, exact arrival, small overshoot
    rng = np.random.default_rng(4)
    for _ in range(5):
        lim = RateLimiter()
        start = leg_lengths(GEO, HOME)
        goal = start + rng.uniform(-0.05, 0.05, 6)
        seq = [lim(start, dt, v_max, a_max, lo, hi)]
        for _ in range(3000):
            seq.append(lim(goal, dt, v_max, a_max, lo, hi))
        s = np.array(seq)
        vel = np.diff(s, axis=0) / dt
        acc = np.diff(vel, axis=0) / dt
        assert np.max(np.abs(vel)) <= v_max * (1 + 1e-9)
        assert np.max(np.abs(acc[1:])) <= a_max * (1 + 1e-6)
        assert np.array_equal(s[-1], goal)
        over = np.max((s - goal) * np.sign(goal - start))
        assert over <= a_max * dt ** 2 * 2


def test_pose_source_equals_the_generator():
    src = PoseSource('sine', HOME, axis='x', amplitude=0.05, frequency_hz=1.0, phase_rad=0.0,
                     smooth_start_s=0.0)
    t = np.arange(100) * 1e-3
    ref = sine(t, 'x', 0.05, 1.0, HOME).poses
    assert np.array_equal(np.array([src.pose_at(tau) for tau in t]), ref)
    assert src.end_s == float('inf')


def _y(lengths):
    y = np.zeros((6, 3))
    y[:, 0] = lengths
    y[:, 2] = 3.6e6
    return y


def test_gate_tracks_a_fresh_setpoint_and_latches_once_when_stale():
    gate = SetpointGate(0.05)
    y0 = _y(np.full(6, 1.25))
    assert gate.on_sample(y0, 0.0) == [y0]                 # no sync: answered at once
    l_d, ff = gate.inputs(y0, 0)
    assert np.array_equal(l_d, y0[:, 0]) and ff is None and gate.holding   # before any setpoint
    assert gate.transition == 'holding' and gate.counts['holds'] == 1
    sp = np.full(6, 1.26)
    gate.on_setpoint(sp, 1000 * MS)
    l_d, _ = gate.inputs(_y(np.full(6, 1.2)), 1040 * MS)   # 40 ms old: fresh
    assert np.array_equal(l_d, sp) and not gate.holding and gate.transition == 'tracking'
    y1 = _y(np.full(6, 1.24))
    l_d, _ = gate.inputs(y1, 1060 * MS)                    # 60 ms old: stale, latch y1
    assert np.array_equal(l_d, y1[:, 0]) and gate.holding
    l_d, _ = gate.inputs(_y(np.full(6, 1.0)), 1070 * MS)   # still the latched lengths
    assert np.array_equal(l_d, y1[:, 0]) and gate.counts['holds'] == 2


def test_gate_sync_waits_for_a_new_setpoint_and_times_out():
    gate = SetpointGate(0.05, sync=True, sync_timeout_s=0.5)
    y = _y(np.full(6, 1.25))
    assert gate.on_sample(y, 10.0) == []                   # waits
    assert gate.on_timer(10.4) == []
    sp = np.full(6, 1.25)
    released = gate.on_setpoint(sp, 0)
    assert len(released) == 1 and released[0] is y
    gate.inputs(y, 0)
    assert gate.on_sample(y, 11.0) == []                   # waits again
    assert len(gate.on_timer(11.6)) == 1 and gate.sync_lost
    assert gate.on_sample(y, 11.7) == [y]                  # after a timeout: at once
    gate.on_setpoint(sp, 0)
    assert not gate.sync_lost and gate.counts['sync timeouts'] == 1


def test_gate_sync_every_n_waits_on_the_grid_only():
    gate = SetpointGate(1.0, sync=True, sync_every=3)
    y = _y(np.full(6, 1.25))
    waits = []
    for k in range(7):
        out = gate.on_sample(y, float(k))
        waits.append(not out)
        if not out:
            gate.on_setpoint(np.full(6, 1.25), 0)
        gate.inputs(y, 0)
    assert waits == [True, False, False, True, False, False, True]


def test_gate_a_new_sample_answers_the_waiting_one_first():
    gate = SetpointGate(1.0, sync=True)
    a, b = _y(np.full(6, 1.2)), _y(np.full(6, 1.3))
    assert gate.on_sample(a, 0.0) == []
    out = gate.on_sample(b, 0.001)
    assert out[0] is a and gate.counts['sync fallbacks'] == 1 and gate.pending is b


def test_gate_model_based_uses_the_measured_pressure_without_feedforward():
    gate = SetpointGate(0.05, model_based=True)
    y = _y(np.full(6, 1.25))
    gate.on_setpoint(np.full(6, 1.25), 0)
    _, ff = gate.inputs(y, 0)
    assert np.array_equal(ff[:, 0], y[:, 2]) and not np.any(ff[:, 1])
    fresh = np.column_stack([np.full(6, 3.0e6), np.full(6, 0.1)])
    gate.on_feedforward(fresh, 0)
    _, ff = gate.inputs(y, 0)
    assert ff is fresh and gate.counts['no feed-forward'] == 1
