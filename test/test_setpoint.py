# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The nodes' ROS-free setpoint logic (stewart_control.setpoint): rate limiter, pose sources,
the controller's hold / latch / sync gate and its setpoint guard, the kinematics node's stamp
rules and pose playout.
"""

import numpy as np
import pytest

from stewart_control.setpoint import (
    PosePlayout,
    PoseSource,
    RateLimiter,
    SetpointGate,
    SetpointGuard,
    StampError,
    StampPolicy,
)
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


# == StampPolicy ============================================================================

S = 1_000_000_000


def test_stamps_on_the_clock_zero_means_now_and_order_is_kept():
    sp = StampPolicy(tolerance_s=0.5)
    assert sp.apply(10 * S, 10 * S + 3 * MS) == (10 * S, 'clock', False)
    assert sp.apply(0, 10 * S + 5 * MS) == (10 * S + 5 * MS, 'now', False)
    with pytest.raises(StampError) as err:
        sp.apply(10 * S + 1 * MS, 10 * S + 6 * MS)          # older than the last accepted
    assert err.value.reason == 'order'
    # a zero stamp at a time not newer than the last takes it and replaces that pose
    assert sp.apply(0, 10 * S + 5 * MS) == (10 * S + 5 * MS, 'now', True)
    assert sp.counts['replaced'] == 1


def test_a_lone_far_stamp_is_rejected_and_never_locks_the_input_out():
    sp = StampPolicy(tolerance_s=0.5)
    now = 50 * S
    with pytest.raises(StampError) as err:
        sp.apply((2 ** 31 - 1) * S, now)                   # sec = 2^31 - 1
    assert err.value.reason == 'future'
    assert sp.apply(now + MS, now + MS)[1] == 'clock'       # the stream goes on
    with pytest.raises(StampError) as err:
        sp.apply(now - 5 * S, now + 2 * MS)                 # a pose delivered 5 s late
    assert err.value.reason == 'stale'
    assert sp.apply(now + 3 * MS, now + 3 * MS)[1] == 'clock'


def test_a_stream_on_another_clock_is_restamped_on_arrival():
    """Wall-clock stamps (1.8e9 s) while the node runs on sim time (50 s): the first
    foreign_after - 1 are rejected, then every pose is accepted at its arrival time.
    """
    sp = StampPolicy(tolerance_s=0.5, foreign_after=3)
    wall, sim = 1_797_492_946 * S, 49 * S
    kinds = []
    for k in range(10):
        try:
            t, kind, _ = sp.apply(wall + k * 16 * MS, sim + k * 17 * MS)
            assert t == sim + k * 17 * MS
            kinds.append(kind)
        except StampError as exc:
            kinds.append(exc.reason)
    assert kinds == ['future', 'future'] + ['restamped'] * 8
    assert abs(sp.offset_ns - (wall - sim)) < S
    # the stream switches to the node's clock: accepted at once
    assert sp.apply(sim + 200 * MS, sim + 200 * MS)[1] == 'clock' and sp.offset_ns is None


def test_a_clock_jump_back_resets_the_stamps():
    sp = StampPolicy()
    sp.apply(60 * S, 60 * S)
    sp.reset()                                               # the plant restarted at 0
    assert sp.apply(1 * MS, 1 * MS) == (1 * MS, 'clock', False)


# == PosePlayout ============================================================================

def _stream(rate_hz, duration_s, phase_ns=0, f_hz=1.0, amp=0.05):
    """Knot times [ns] (rounded, as stamps are) and x-sine poses about home."""
    n = int(duration_s * rate_hz)
    t = np.array([int(round(k * 1e9 / rate_hz)) + phase_ns for k in range(n)])
    q = np.tile(HOME, (n, 1))
    q[:, 0] = amp * np.sin(2 * np.pi * f_hz * t * 1e-9)
    return t, q


def _play(method, t_knots, q_knots, ticks_ns, check=True):
    """Feed knots as a sim-time publisher would (each seen at the first tick at or after its
    stamp) and evaluate at every tick; returns (K, 6) poses and the playout.
    """
    pl = PosePlayout(method, 1e-3)
    out, j = [], 0
    for t in ticks_ns:
        while j < len(t_knots) and t_knots[j] <= t:
            pl.add(t_knots[j], q_knots[j])
            j += 1
        assert not check or pl.covered(t) or len(pl.intervals) == 0 or j == len(t_knots)
        out.append(pl.evaluate(t)[0].copy())
    return np.array(out), pl


def test_playout_of_a_stream_at_the_control_rate_is_the_stream_bit_for_bit():
    t, q = _stream(1000.0, 0.5)
    for method in ('hold', 'linear', 'cubic'):
        out, pl = _play(method, t, q, t)
        assert np.array_equal(out, q) and pl.delay_ns == 0


@pytest.mark.parametrize('phase_ms', [0.0, 0.4])
def test_playout_of_a_60_hz_stream_is_smooth_with_one_interval_of_delay(phase_ms):
    t, q = _stream(60.0, 2.0, phase_ns=int(phase_ms * MS))
    ticks = np.arange(t[0], t[-1], MS)
    jerk, lag = {}, {}
    for method in ('hold', 'linear', 'cubic'):
        out, pl = _play(method, t, q, ticks, check=method != 'hold')
        x = out[200:, 0]
        jerk[method] = float(np.max(np.abs(np.diff(x, 3)))) / 1e-9
        ref_t = ticks[200:] * 1e-9
        # delay of the playout against the continuous sine, by least squares over shifts
        shifts = np.arange(0, 40) * 1e-3
        errs = [np.sqrt(np.mean((x - 0.05 * np.sin(2 * np.pi * (ref_t - d))) ** 2))
                for d in shifts]
        lag[method] = shifts[int(np.argmin(errs))]
        if method != 'hold':
            # never starved: a knot was always there in time
            assert pl.counts['starved'] == 0
            assert pl.delay_ns <= 16_666_667                   # one interval
            assert min(errs) < 2e-4                       # shape kept (0.05 m sine)
    assert jerk['cubic'] < 0.3 * jerk['linear'] < 0.01 * jerk['hold']
    assert lag['hold'] < lag['linear'] <= lag['cubic'] <= 0.02


def test_playout_at_a_knot_is_the_knot_and_continuous_between():
    t, q = _stream(60.0, 1.0)
    ticks = np.arange(0, t[-1], MS)
    out, pl = _play('cubic', t, q, ticks)
    d = pl.delay_ns
    for k, tk in enumerate(t[:-1]):
        i = np.flatnonzero(ticks - d == tk)
        if i.size:
            assert np.array_equal(out[i[0]], q[k])
    step = np.max(np.abs(np.diff(out[50:, 0])))
    assert step <= 1.2 * 0.05 * 2 * np.pi * 1e-3            # about the sine's largest step


def test_playout_starving_goes_on_then_resumes_without_a_jump():
    t, q = _stream(50.0, 1.0)
    keep = np.ones(len(t), dtype=bool)
    keep[20:23] = False                                      # three poses late: never came
    ticks = np.arange(0, t[-1], MS)
    out, pl = _play('cubic', t[keep], q[keep], ticks, check=False)
    assert pl.counts['starved'] >= 1
    assert np.max(np.abs(np.diff(out[:, 0]))) <= 2.0 * 0.05 * 2 * np.pi * 1e-3


def test_playout_settles_on_the_last_pose_when_the_stream_stops():
    t, q = _stream(50.0, 0.5)
    pl = PosePlayout('cubic', 1e-3)
    tick = 0
    for tk, qk in zip(t, q):
        pl.add(tk, qk)
        while tick <= tk:
            pl.evaluate(tick)
            tick += MS
    for _ in range(30):                                       # starving past the last knot
        pl.evaluate(tick)
        tick += MS
    assert not np.array_equal(pl.out[0], q[-1])               # went on along the tangent
    pl.settle()
    for _ in range(100):
        pl.evaluate(tick)
        tick += MS
    assert np.array_equal(pl.out[0], q[-1]) and not np.any(pl.out[1])


def test_playout_uses_given_rates_as_tangents():
    """With the exact velocity at each knot a cubic motion is reproduced exactly."""
    t = np.arange(0, 21) * 50 * MS
    tau = t * 1e-9
    q = np.tile(HOME, (len(t), 1))
    q[:, 2] += 0.01 * tau ** 3 - 0.02 * tau ** 2
    rate = np.zeros_like(q)
    rate[:, 2] = 0.03 * tau ** 2 - 0.04 * tau
    pl = PosePlayout('cubic', 1e-3, max_delay_s=0.2)
    ticks = np.arange(0, t[-1], MS)
    j, got = 0, []
    for tk in ticks:
        while j < len(t) and t[j] <= tk:
            pl.add(t[j], q[j], rate=rate[j])
            j += 1
        got.append(pl.evaluate(tk)[0][2])
    got = np.array(got)[200:]
    tt = (ticks[200:] - pl.delay_ns) * 1e-9
    want = HOME[2] + 0.01 * tt ** 3 - 0.02 * tt ** 2
    assert np.max(np.abs(got - want)) < 1e-12


# == SetpointGuard ==========================================================================

def _guard(**kw):
    kw.setdefault('engage_s', 0.2)
    return SetpointGuard(GEO.l_min, GEO.l_max, period_s=1e-3, **kw)


@pytest.mark.parametrize('value', [100.0, -5.0, 0.0, 2.05, np.nan, np.inf])
def test_guard_refuses_setpoints_outside_the_stroke(value):
    g = _guard()
    sp = leg_lengths(GEO, HOME).copy()
    sp[3] = value
    with pytest.raises(StampError) as err:
        g.check(sp)
    assert err.value.reason == 'stroke'


def test_guard_clips_into_the_margin():
    g = _guard(margin_m=0.005, engage_s=0.0)
    gate = SetpointGate(0.05, guard=g)
    sp = np.full(6, GEO.l_max - 0.001)
    out = _run_gate(gate, np.array([sp] * 3), sp)
    assert np.array_equal(out, np.full((3, 6), GEO.l_max - 0.005))
    assert g.counts['clipped'] == 3 and np.array_equal(gate.setpoint, sp)


def _run_gate(gate, targets, measured, every=1, t0_ns=0):
    """A sample per row of ``targets`` (a new setpoint every ``every`` samples, sent before
    the sample, as lockstep does); returns the law's setpoints (K, 6).
    """
    out = []
    for k, sp in enumerate(targets):
        if k % every == 0:
            gate.on_setpoint(sp, t0_ns + k * MS)
        y = _y(measured if np.ndim(measured) == 1 else measured[k])
        gate.on_sample(y, 0.0)
        out.append(gate.inputs(y, t0_ns + k * MS)[0].copy())
    return np.array(out)


def test_guard_passes_feasible_setpoints_bit_for_bit():
    t = np.arange(3000) * 1e-3
    targets = leg_lengths(GEO, sine(t, 'x', 0.05, 1.0, HOME).poses)
    home = leg_lengths(GEO, HOME)
    g = _guard()
    out = _run_gate(SetpointGate(0.05, guard=g), targets, home)
    assert np.array_equal(out, targets)
    # held at 100 Hz (every 10th sample), as with sync_every_n = 10
    held = np.repeat(targets[::10], 10, axis=0)
    g = _guard()
    assert np.array_equal(_run_gate(SetpointGate(0.05, guard=g), held, home, every=10), held)
    assert g.counts['rate limited'] == g.counts['engages'] == 0


def test_guard_limits_a_step_beyond_the_rate_limits():
    v_max, a_max = 0.5, 50.0
    g = _guard(v_max=v_max, a_max=a_max)
    home = leg_lengths(GEO, HOME)
    goal = home + np.array([0.08, -0.05, 0.0, 0.02, 0.0, -0.08])
    targets = np.array([home] * 5 + [goal] * 995)
    out = _run_gate(SetpointGate(0.05, guard=g), targets, home)
    vel = np.diff(out, axis=0) / 1e-3
    acc = np.diff(vel, axis=0) / 1e-3
    assert np.max(np.abs(vel)) <= v_max * (1 + 1e-9)
    assert np.max(np.abs(acc[1:])) <= a_max * (1 + 1e-6)
    assert np.array_equal(out[-1], goal) and not g.limiting   # caught up, then exact
    assert g.counts['rate limited'] == 1


def test_guard_fades_in_from_the_held_lengths():
    g = _guard(engage_s=0.2)
    gate = SetpointGate(0.05, guard=g)
    home = leg_lengths(GEO, HOME)
    sagged = home - 0.03                                     # 3 cm below the setpoint
    y = _y(sagged)
    gate.on_sample(y, 0.0)
    assert np.array_equal(gate.inputs(y, 0)[0], sagged)      # holding, no setpoint yet
    out = _run_gate(gate, np.array([home] * 400), sagged, t0_ns=MS)
    assert g.counts['engages'] == 1
    n = int(0.2 / 1e-3)
    assert np.all(np.abs(out[:n - 1] - home) > 0)
    assert np.array_equal(out[n:], np.tile(home, (400 - n, 1)))
    vel = np.diff(np.vstack([sagged, out]), axis=0) / 1e-3
    assert np.max(np.abs(vel)) <= 1.5 * 0.03 / 0.2 * 1.01    # the smoothstep's peak slope
    assert np.all(np.diff(out[:n, 0]) >= 0)                  # monotone, no overshoot


def test_guard_ramps_back_in_after_a_gap_or_a_clock_jump():
    home = leg_lengths(GEO, HOME)
    for jump_ns in (2 * 10 ** 9, -10 * 10 ** 9):
        g = _guard(engage_s=0.1, resume_gap_s=0.1)
        gate = SetpointGate(0.05, guard=g)
        _run_gate(gate, np.array([home] * 50), home, t0_ns=20 * 10 ** 9)
        # the process stopped (or the plant restarted): the platform sagged 3 cm meanwhile
        t0 = 20 * 10 ** 9 + 50 * MS + jump_ns
        out = _run_gate(gate, np.array([home] * 200), home - 0.03, t0_ns=t0)
        assert g.counts['resumes'] == 1 and g.counts['engages'] == 1
        assert np.max(np.abs(out[0] - (home - 0.03))) < 1e-4  # starts where the legs are
        assert np.array_equal(out[-1], home)


def test_guard_engages_from_where_the_platform_is_when_the_hold_is_stale():
    """A hardware bridge moves the platform from its rest pose to home (its engage ramp) while
    the controller holds and its commands are ignored; the first setpoints then start the fade
    from the measured lengths, not from the lengths held at rest (before: the law's setpoint
    jumped back 15 mm to the rest pose and the legs followed it).
    """
    home = leg_lengths(GEO, HOME)
    rest = home - 0.015
    g = _guard(engage_s=0.2)
    gate = SetpointGate(0.05, guard=g)
    # a stale setpoint long ago: the gate holds the lengths measured at rest
    _run_gate(gate, np.array([rest] * 10), rest)
    for k in range(200):                                     # stale, then moved by the bridge
        y = _y(rest + (home - rest) * min(1.0, k / 100))
        gate.on_sample(y, 0.0)
        held = gate.inputs(y, (10 + 60 + k) * MS)[0].copy()
    assert np.max(np.abs(held - rest)) < 1e-9                # held at rest all along
    out = _run_gate(gate, np.array([home] * 50), home, t0_ns=(10 + 60 + 200) * MS)
    assert np.max(np.abs(out - home)) < 1e-9                 # no step back to the rest pose
    assert g.counts.get('stale holds') == 1
