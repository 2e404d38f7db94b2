# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The pose input of the kinematics node and the controller's own guard, in process.

Real nodes over real DDS (loopback, the per-run ROS_DOMAIN_ID of conftest.py), each test in a
namespace of its own (``ros_rig.Rig``). The kinematics node runs on sim time with a probe
``/clock``: every tick is one plant sample. References are the ROS-free classes the node calls
(``stewart_control.setpoint``), so "the node's arithmetic" is checked bit for bit; the issue's
failures (a stamp far in the future, a clock that jumps back, a BEST_EFFORT publisher, setpoints
outside the stroke, an unstable gain) each have a test here that fails on the code before it.
"""

import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped, TwistStamped  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from ros_rig import Rig  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from stewart_control.controller_node import ControllerNode  # noqa: E402
from stewart_control.feedforward import pose_rates_of_twist  # noqa: E402
from stewart_control.gain_limits import stable_kp_max  # noqa: E402
from stewart_control.kinematics_node import KinematicsNode  # noqa: E402
from stewart_control.laws import make_law  # noqa: E402
from stewart_control.setpoint import PosePlayout, RateLimiter  # noqa: E402
from stewart_platform.kinematics import leg_lengths  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402
from stewart_platform.ros import messages as ros_io  # noqa: E402
from stewart_platform.ros import qos  # noqa: E402
from stewart_platform.ros.params import ParameterError  # noqa: E402

pytestmark = pytest.mark.ros

PLATFORM = load_preset()
GEO = PLATFORM.geometry
HOME = np.array(GEO.home_pose)
LENGTHS = leg_lengths(GEO, HOME)
MS = 1_000_000
S = 1_000_000_000


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def _pose(t_s, amp=0.02, f_hz=1.0):
    p = HOME.copy()
    p[0] += amp * math.sin(2 * math.pi * f_hz * t_s)
    p[5] += 0.5 * amp * math.sin(2 * math.pi * f_hz * t_s)
    return p


class SimInput:
    """A kinematics node on sim time, a probe /clock and a pose publisher."""

    def __init__(self, rig, pose_qos=qos.POSE_COMMAND, **params):
        params.setdefault('use_sim_time', True)
        params.setdefault('diagnostics_period_s', 0.1)
        self.rig = rig
        self.node = rig.add(KinematicsNode, **params)
        self.clock = rig.publisher(ClockMsg, '/clock', qos.CLOCK)
        self.pub = rig.publisher(PoseStamped, 'pose_command', pose_qos)
        self.sps = rig.record(Float64MultiArray, 'leg_length_setpoint', qos.LOOP,
                              ros_io.read_leg_vector)
        self.diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        rig.wait_matched(self.clock, self.node.pub_setpoint)
        assert rig.spin_until(lambda: self.node.sub_pose.get_publisher_count() > 0)
        self.t_ns = None

    def tick(self, t_ns, expect=1, timeout=3.0):
        """Publish /clock(t_ns); wait until ``expect`` more setpoints arrived."""
        n = len(self.sps)
        self.t_ns = t_ns
        self.clock.publish(ClockMsg(clock=ros_io.ns_to_stamp(t_ns)))
        node = self.node
        assert self.rig.spin_until(lambda: node.get_clock().now().nanoseconds == t_ns, timeout)
        if expect:
            assert self.rig.spin_until(lambda: len(self.sps) >= n + expect, timeout), t_ns
        return self.sps[-1] if self.sps else None

    def send(self, pose, stamp_ns, handled=True):
        """Publish a pose; wait until the node accepted or rejected it (and, with
        interpolation 'none', its setpoint arrived).
        """
        node = self.node
        before = node.counts['poses'] + node.rejects.total
        n = len(self.sps)
        self.pub.publish(ros_io.pose_msg(pose, stamp_ns))
        if handled:
            assert self.rig.spin_until(
                lambda: node.counts['poses'] + node.rejects.total > before)
            if not node.per_tick and node.counts['poses'] + node.rejects.total > before and \
                    node.setpoint is not None:
                self.rig.spin_until(lambda: len(self.sps) > n, 1.0)

    def diag(self, key=None):
        for arr in reversed(self.diags):
            for st in arr.status:
                if 'inverse kinematics' in st.name:
                    values = {kv.key: kv.value for kv in st.values}
                    return (st.level, st.message, values) if key is None else values.get(key)
        return None


def _reference(knot_times, knot_poses, ticks, method='cubic', rates=None, rate_hz=0.0):
    """What the node computes at each tick: the ROS-free playout, IK, the rate limiter."""
    pl = PosePlayout(method, PLATFORM.control.sample_period)
    if rate_hz:
        pl.expect(1.0 / rate_hz)
    lim = RateLimiter()
    out, j, last = [], 0, None
    for t in ticks:
        while j < len(knot_times) and knot_times[j] <= t:
            pl.add(knot_times[j], ros_io.roundtrip_pose(knot_poses[j]),
                   rate=None if rates is None else rates[j])
            j += 1
        pose, _, _ = pl.evaluate(t)
        target = np.clip(leg_lengths(GEO, pose), GEO.l_min, GEO.l_max)
        dt = 1e-3 if last is None else (t - last) * 1e-9
        last = t
        out.append(lim(target, dt, 1.0, 50.0, GEO.l_min, GEO.l_max))
    return np.array(out)


def test_a_60_hz_stream_gives_smooth_setpoints_at_every_tick_bit_for_bit(rig):
    """Poses on the sim-time grid at 60 Hz, published when the clock crosses their time (as a
    sim-time cueing node does): one setpoint per tick, equal to the ROS-free playout (which
    knows the rate from the start, as the node with expected_pose_rate_hz).
    """
    s = SimInput(rig, expected_pose_rate_hz=60.0)
    t0 = 10 * S
    grid = [t0 + int(round(n * S / 60.0)) for n in range(40)]
    poses = [_pose((g - t0) * 1e-9) for g in grid]
    ticks = list(range(t0, grid[-1], MS))
    j = 0
    for t in ticks:
        sent = []
        while j < len(grid) and grid[j] <= t:
            sent.append(j)
            j += 1
        n = len(s.sps)
        s.clock.publish(ClockMsg(clock=ros_io.ns_to_stamp(t)))
        for i in sent:                       # after the clock: the node may have to wait
            s.pub.publish(ros_io.pose_msg(poses[i], grid[i]))
        assert rig.spin_until(lambda: len(s.sps) >= n + 1, 3.0), t
    got = np.array(s.sps)
    assert len(got) == len(ticks)
    ref = _reference(grid, poses, ticks, rate_hz=60.0)
    assert np.array_equal(got, ref)
    # no staircase: every tick moves, by at most the sine's largest step
    steps = np.abs(np.diff(got[100:], axis=0))
    assert np.all(np.max(steps, axis=1) > 0)
    assert s.node.playout.counts['starved'] == 0 and s.node.counts['late ticks'] == 0


def test_a_best_effort_publisher_is_heard(rig):
    """qos_profile_sensor_data (BEST_EFFORT), as most sensor-like streams: the subscription
    (a RELIABLE one only, before) hears it and the node tracks it.
    """
    s = SimInput(rig, pose_qos=qos_profile_sensor_data)
    assert s.node.sub_pose.reliable is None             # no RELIABLE publisher: none needed
    s.tick(1 * S, expect=0)
    target = _pose(0.25)
    s.send(target, 1 * S)
    assert np.array_equal(s.tick(1 * S + MS), leg_lengths(GEO, ros_io.roundtrip_pose(target)))
    assert s.node.sub_pose.duplicates == 0


def test_a_reliable_publisher_is_heard_once(rig):
    s = SimInput(rig)
    assert rig.spin_until(lambda: s.node.sub_pose.reliable is not None)
    s.tick(1 * S, expect=0)
    for k in range(20):
        s.send(_pose(k * 0.01), 1 * S + (k + 1) * MS)
    rig.spin_for(0.2)
    assert s.node.counts['poses'] == 20 and s.node.rejects.total == 0


@pytest.mark.parametrize('interpolation', ['none', 'cubic'])
def test_a_pose_stamped_far_in_the_future_does_not_lock_the_stream_out(rig, interpolation):
    """Issue 15 item 3: one pose with sec = 2^31 - 1 locked the trajectory out until restart."""
    s = SimInput(rig, interpolation=interpolation)
    s.tick(5 * S, expect=0)
    s.send(_pose(0.0), 5 * S)
    s.send(_pose(0.3), (2 ** 31 - 1) * S)                # rejected: 'future'
    assert s.node.rejects.counts[('pose_command', 'future')] == 1
    for k in range(1, 6):
        target = _pose(0.001 * k)
        n = len(s.sps)
        s.send(target, 5 * S + k * MS)
        if interpolation != 'none':
            s.tick(5 * S + k * MS)
        assert rig.spin_until(lambda: len(s.sps) > n)
    if interpolation != 'none':
        for k in range(6, 30):                            # the playout reaches the last pose
            s.tick(5 * S + k * MS)
    want = leg_lengths(GEO, ros_io.roundtrip_pose(_pose(0.005)))
    if interpolation == 'none':
        assert np.allclose(s.sps[-1], want, atol=1e-12)   # the stream went on
    else:
        # the playout passes through the last knot bit for bit, then (the stream stopped) goes
        # on along its tangent for one interval and holds (PosePlayout)
        assert any(np.allclose(sp, want, atol=1e-12) for sp in s.sps[-25:])
    assert s.node.rejects.total == 1


def test_a_stream_stamped_on_another_clock_is_restamped_not_rejected(rig):
    """A publisher on the wall clock while the pipeline runs on sim time (1,439 rejections
    before): the first two are rejected while the offset is learnt, then every pose is taken at
    its arrival time, and a later stream on the node's own clock is taken as it is.
    """
    s = SimInput(rig, interpolation='none')
    s.tick(49 * S, expect=0)
    wall = 1_797_492_946 * S
    for k in range(10):
        s.send(_pose(0.01 * k), wall + k * 17 * MS)
    assert s.node.rejects.counts[('pose_command', 'future')] == 2
    assert s.node.stamps.counts['restamped'] == 8 and len(s.sps) == 8
    assert rig.spin_until(lambda: (s.diag() or (0, ''))[1].startswith(
        'pose_command stamps are on another clock'))
    s.tick(50 * S, expect=0)
    s.send(_pose(0.2), 50 * S + MS)                       # sim-stamped again: accepted
    s.send(_pose(0.21), 0)                                # zero stamp: now
    assert s.node.rejects.total == 2 and len(s.sps) == 10


def test_zero_stamps_never_collide_when_sim_time_is_slow(rig):
    """Zero-stamped poses faster than sim time advances: the newest for a time wins."""
    s = SimInput(rig, interpolation='none')
    s.tick(3 * S, expect=0)
    for k in range(5):
        s.send(_pose(0.01 * k), 0)                        # all 'now' = 3 s
    assert s.node.rejects.total == 0 and s.node.stamps.counts['replaced'] == 4
    assert np.allclose(s.sps[-1], leg_lengths(GEO, ros_io.roundtrip_pose(_pose(0.04))),
                       atol=1e-12)


@pytest.mark.parametrize('interpolation', ['none', 'cubic'])
def test_a_clock_jump_back_resets_the_stamps(rig, interpolation):
    """Issue 15 item 4: a restarted plant starts sim time at 0; every pose was rejected."""
    s = SimInput(rig, interpolation=interpolation)
    s.tick(50 * S, expect=0)
    s.send(_pose(0.0), 50 * S)
    if interpolation != 'none':
        s.tick(50 * S + MS)
    n = len(s.sps)
    s.tick(0, expect=0)                                   # the plant restarted
    assert rig.spin_until(lambda: s.node.counts['time jumps'] == 1)
    for k in range(1, 4):
        s.send(_pose(0.001 * k), k * MS)
        if interpolation != 'none':
            s.tick(k * MS)
    rig.spin_for(0.1)                                     # every setpoint in
    assert s.node.rejects.total == 0 and len(s.sps) > n
    assert np.allclose(s.sps[-1], leg_lengths(GEO, ros_io.roundtrip_pose(_pose(0.003))),
                       atol=1e-12)


def test_a_stopped_stream_holds_the_last_pose(rig):
    """No pose for pose_timeout_s of the node's (sim) time: stopped, settled on the last pose."""
    s = SimInput(rig, pose_timeout_s=0.05)
    t = 2 * S
    s.tick(t, expect=0)
    for k in range(1, 121):
        if k % 20 == 1:
            s.send(_pose(0.01 * (k // 20)), t + (k - 1) * MS)
        s.tick(t + k * MS)
    assert s.node.stream == 'live'
    for k in range(121, 300):                             # the publisher went away
        s.tick(t + k * MS)
    assert s.node.stream == 'stopped'
    want = leg_lengths(GEO, ros_io.roundtrip_pose(_pose(0.05)))
    assert np.allclose(s.sps[-1], want, atol=1e-12)       # settled on the last pose
    assert rig.spin_until(lambda: (s.diag() or (0, ''))[1].startswith('pose_command stopped'))


def test_the_velocity_topic_gives_the_playout_its_tangents(rig):
    """pose_command_velocity (TwistStamped, stamped like its pose) is used when present."""
    s = SimInput(rig, expected_pose_rate_hz=50.0)
    vel = rig.publisher(TwistStamped, 'pose_command_velocity', qos.POSE_COMMAND)
    assert rig.spin_until(lambda: s.node.sub_velocity.get_publisher_count() > 0)
    t0 = 20 * S
    grid = [t0 + n * 20 * MS for n in range(12)]
    poses, twists = [], []
    for g in grid:
        tau = (g - t0) * 1e-9
        p = HOME.copy()
        p[2] += 0.01 * tau ** 2
        poses.append(p)
        twists.append(np.array([0.0, 0.0, 0.02 * tau, 0.0, 0.0, 0.0]))
    ticks = list(range(t0, grid[-1], MS))
    j = 0
    for t in ticks:
        n = len(s.sps)
        s.clock.publish(ClockMsg(clock=ros_io.ns_to_stamp(t)))
        while j < len(grid) and grid[j] <= t:
            vel.publish(ros_io.twist_msg(twists[j], grid[j]))    # velocity before its pose
            rig.spin_until(lambda: s.node.counts['velocities'] > j)
            s.pub.publish(ros_io.pose_msg(poses[j], grid[j]))
            j += 1
        assert rig.spin_until(lambda: len(s.sps) >= n + 1, 3.0), t
    rates = [pose_rates_of_twist(ros_io.roundtrip_pose(p), w) for p, w in zip(poses, twists)]
    ref = _reference(grid, poses, ticks, rates=rates, rate_hz=50.0)
    assert np.array_equal(np.array(s.sps), ref)
    assert not np.array_equal(ref, _reference(grid, poses, ticks, rate_hz=50.0))   # tangents


# == the controller's guard and its stable gains ===========================================

def _controller(rig, **params):
    params.setdefault('use_sim_time', True)
    params.setdefault('diagnostics_period_s', 0.1)
    node = rig.add(ControllerNode, **params)
    pubs = {t: rig.publisher(Float64MultiArray, t, qos.LOOP)
            for t in ('leg_state', 'leg_length_setpoint')}
    pubs['clock'] = rig.publisher(ClockMsg, '/clock', qos.CLOCK)
    cmds = rig.record(Float64MultiArray, 'valve_command', qos.LOOP, ros_io.read_leg_vector)
    rig.wait_matched(*pubs.values(), node.pub_command)
    return node, pubs, cmds


def _y(lengths, pressure=3.59e6):
    return np.column_stack([lengths, np.zeros(6), np.full(6, pressure)])


def _sample(rig, node, pubs, cmds, y, t_ns):
    pubs['clock'].publish(ClockMsg(clock=ros_io.ns_to_stamp(t_ns)))
    assert rig.spin_until(lambda: node.get_clock().now().nanoseconds == t_ns)
    n = len(cmds)
    pubs['leg_state'].publish(ros_io.leg_state_msg(y))
    assert rig.spin_until(lambda: len(cmds) == n + 1)
    return cmds[-1]


def _setpoint(rig, node, pubs, sp):
    n = node.counts['setpoints'] + node.rejects.total
    pubs['leg_length_setpoint'].publish(ros_io.leg_vector_msg(sp))
    assert rig.spin_until(lambda: node.counts['setpoints'] + node.rejects.total == n + 1)


@pytest.mark.parametrize('value', [100.0, -5.0, 0.0, 2.05])
def test_the_controller_refuses_setpoints_outside_the_stroke(rig, value):
    """Issue 15 item 1: 100 m, -5 m, 0 or 2.05 m drove the legs into the end stops at full
    valve opening while diagnostics said "tracking the setpoint".
    """
    node, pubs, cmds = _controller(rig)
    law = make_law('pressure_feedback', PLATFORM)
    y = _y(LENGTHS)
    _setpoint(rig, node, pubs, LENGTHS)
    u0 = _sample(rig, node, pubs, cmds, y, 1 * S)
    bad = LENGTHS.copy()
    bad[2] = value
    _setpoint(rig, node, pubs, bad)
    assert node.rejects.counts[('leg_length_setpoint', 'stroke')] == 1
    for k in range(1, 20):
        u = _sample(rig, node, pubs, cmds, y, 1 * S + k * MS)
        assert np.array_equal(u, u0) and np.array_equal(u, law.update(LENGTHS, y))


def test_the_controller_limits_a_step_and_clips_to_the_margin(rig):
    node, pubs, cmds = _controller(rig, engage_time_s=0.0, setpoint_timeout_s=10.0)
    y = _y(LENGTHS)
    _setpoint(rig, node, pubs, LENGTHS)
    _sample(rig, node, pubs, cmds, y, 1 * S)
    near_end = np.full(6, GEO.l_max - 0.001)             # inside the stroke, in the margin
    _setpoint(rig, node, pubs, near_end)
    law = make_law('pressure_feedback', PLATFORM)
    l_d = []
    for k in range(1, 400):
        _sample(rig, node, pubs, cmds, y, 1 * S + k * MS)
        l_d.append(node.guard.out.copy())
    l_d = np.array(l_d)
    vel = np.diff(np.vstack([LENGTHS, l_d]), axis=0) / 1e-3
    assert np.max(np.abs(vel)) <= 1.0 + 1e-6                # max_setpoint_velocity_mps
    assert np.array_equal(l_d[-1], np.full(6, GEO.l_max - 0.005))   # stroke_margin_m
    assert np.array_equal(cmds[-1], law.update(l_d[-1], y))
    assert node.guard.counts['rate limited'] == 1 and node.guard.counts['clipped'] > 0


def test_the_controller_fades_in_to_a_far_setpoint(rig):
    node, pubs, cmds = _controller(rig, engage_time_s=0.1, setpoint_timeout_s=10.0)
    sagged = LENGTHS - 0.03
    y = _y(sagged)
    _sample(rig, node, pubs, cmds, y, 1 * S)             # no setpoint: holds the lengths
    _setpoint(rig, node, pubs, LENGTHS)
    u = [_sample(rig, node, pubs, cmds, y, 1 * S + k * MS) for k in range(1, 130)]
    law = make_law('pressure_feedback', PLATFORM)
    full, held = law.update(LENGTHS, y), law.update(sagged, y)
    assert np.all(np.abs(u[0] - held) < 0.01 * np.abs(full - held))   # no jump to 3 cm
    assert np.array_equal(u[-1], full)                    # then tracks exactly
    assert node.guard.counts['engages'] == 1


def test_an_unstable_gain_is_refused_at_start_and_at_run_time(rig):
    """Issue 15 item 5: kp_per_m2 = 1e6 was inside the allowed range (a limit cycle)."""
    limit = stable_kp_max(PLATFORM, 'pressure_feedback')
    assert 50.0 < limit < 200.0 and PLATFORM.control.kp_pressure_feedback < 0.5 * limit
    with pytest.raises(ParameterError) as err:
        rig.make(ControllerNode, kp_per_m2=1e6)
    assert err.value.name == 'kp_per_m2' and 'stable limit' in str(err.value)
    node, _, _ = _controller(rig)
    assert not node.set_parameters([Parameter('kp_per_m2', value=1e6)])[0].successful
    assert not node.set_parameters([Parameter('kp_per_m2', value=1.01 * limit)])[0].successful
    assert node.set_parameters([Parameter('kp_per_m2', value=0.9 * limit)])[0].successful
    assert node.law.kp == 0.9 * limit


def test_plain_p_defaults_to_a_stable_gain(rig):
    """The preset's P gain (K_v = 20 1/s, single cylinder) is unstable on the whole platform
    (the sway modes): the default is half the stable limit.
    """
    limit = stable_kp_max(PLATFORM, 'p')
    assert PLATFORM.control.kp_p_only > limit
    node, _, _ = _controller(rig, law='p')
    assert node.law.kp == 0.5 * limit
