# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The four nodes in process: behaviour, parameters, limits, watchdogs, bad input, the full loop.

Each test runs real nodes over real DDS (loopback, the per-run ROS_DOMAIN_ID of conftest.py) in a
private rclpy Context and a namespace of its own (``ros_rig.Rig``), spun with timeouts. Expected
values come from the model itself (the IK, the law, the plant, the closed-loop harness), never
from copied numbers.
"""

import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from ros_rig import Rig  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402

from stewart_control.controller_node import ControllerNode  # noqa: E402
from stewart_control.feedforward import friction  # noqa: E402
from stewart_control.kinematics_node import KinematicsNode  # noqa: E402
from stewart_control.laws import make_law  # noqa: E402
from stewart_control.setpoint import PoseSource  # noqa: E402
from stewart_control.trajectories import sine, to_csv  # noqa: E402
from stewart_control.trajectory_node import TrajectoryNode  # noqa: E402
from stewart_platform.dynamics import inverse_dynamics  # noqa: E402
from stewart_platform.hydraulics import static_pressures  # noqa: E402
from stewart_platform.kinematics import leg_lengths  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402
from stewart_platform.ros import messages as ros_io  # noqa: E402
from stewart_platform.ros import (
    qos,  # noqa: E402
    runtime,  # noqa: E402
)
from stewart_platform.ros.params import ParameterError  # noqa: E402
from stewart_sim import plant_node  # noqa: E402
from stewart_sim.closed_loop import run_closed_loop  # noqa: E402
from stewart_sim.plant import Plant  # noqa: E402
from stewart_sim.plant_node import PlantNode  # noqa: E402

pytestmark = pytest.mark.ros

PLATFORM = load_preset()
GEO = PLATFORM.geometry
HOME = np.array(GEO.home_pose)
MS = 1_000_000                     # 1 ms in ns


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


@pytest.fixture
def erig():
    r = Rig('events')
    yield r
    r.close()


def pose_at(dx=0.0, dy=0.0, dz=0.0, droll=0.0, dpitch=0.0, dyaw=0.0):
    return HOME + np.array([dx, dy, dz, droll, dpitch, dyaw])


def ik(pose):
    """The setpoint a kinematics node computes for ``pose`` sent as a PoseStamped."""
    return leg_lengths(GEO, ros_io.roundtrip_pose(pose))


def leg_state_of(lengths, velocity=0.0, pressure=3.6e6):
    return np.column_stack([lengths, np.full(6, velocity), np.full(6, pressure)])


def _diag_values(msgs, name_part):
    """Key/values of the latest status whose name contains ``name_part``."""
    for arr in reversed(msgs):
        for st in arr.status:
            if name_part in st.name:
                return st.level, st.message, {kv.key: kv.value for kv in st.values}
    return None


def _random_array_msg(rng):
    """A random, mostly malformed Float64MultiArray."""
    n = int(rng.choice([0, 1, 5, 6, 7, 12, 17, 18, 19, 100]))
    data = rng.normal(size=n) * 10.0 ** rng.integers(-3, 8)
    if n:
        data[rng.integers(0, n)] = rng.choice([math.nan, math.inf, -math.inf, 1e300, 0.0])
    msg = Float64MultiArray(data=data.tolist())
    kind = rng.integers(0, 4)
    if kind == 1:
        msg.layout.dim = [MultiArrayDimension(label='leg', size=n, stride=n)]
    elif kind == 2:
        msg.layout.dim = [MultiArrayDimension(label=str(rng.integers(0, 9)), size=6, stride=6)]
    elif kind == 3:
        msg.layout.data_offset = int(rng.integers(1, 5))
    return msg


def _random_pose_msg(rng):
    msg = PoseStamped()
    msg.header.frame_id = str(rng.choice(['stewart_base', '', 'world', 'stewart_base ']))
    msg.header.stamp.sec = int(rng.integers(0, 100))
    vals = rng.normal(size=7) * 10.0 ** rng.integers(-2, 3)
    for _ in range(rng.integers(0, 3)):
        vals[rng.integers(0, 7)] = rng.choice([math.nan, math.inf, -math.inf])
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z, o.x, o.y, o.z, o.w = (float(v) for v in vals)
    return msg


# == kinematics_node ========================================================================

#: Time origin [ns] of the poses the kinematics tests send (the node's clock at the start,
#: less a second), set by _kinematics: stamps are honoured against the node's clock.
T0 = 0


def _pose_msg(pose, stamp_ns, **kwargs):
    """A pose_command stamped ``stamp_ns`` after T0 (0 stays 0: "now")."""
    return ros_io.pose_msg(pose, T0 + stamp_ns if stamp_ns else 0, **kwargs)


def _kinematics(rig, **params):
    """A kinematics node with one setpoint per pose (interpolation 'none', the per-pose
    contract these tests check) and a probe publisher.
    """
    global T0
    params.setdefault('diagnostics_period_s', 0.1)
    params.setdefault('interpolation', 'none')
    params.setdefault('stamp_tolerance_s', 3600.0)
    node = rig.add(KinematicsNode, **params)
    T0 = node.get_clock().now().nanoseconds - 10 ** 9
    pub = rig.publisher(PoseStamped, 'pose_command', qos.POSE_COMMAND)
    sps = rig.record(Float64MultiArray, 'leg_length_setpoint', qos.LOOP, ros_io.read_leg_vector)
    diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
    rig.wait_matched(pub, node.pub_setpoint)
    return node, pub, sps, diags


def _send(rig, pub, msg, out, n_more=1, timeout=2.0):
    before = len(out)
    pub.publish(msg)
    return rig.spin_until(lambda: len(out) >= before + n_more, timeout)


def test_kinematics_setpoint_is_the_ik_of_the_pose(rig):
    _, pub, sps, _ = _kinematics(rig)
    poses = [pose_at(dx=0.01), pose_at(dz=0.02, droll=0.03), pose_at(dy=-0.01, dyaw=0.05)]
    for k, pose in enumerate(poses):
        assert _send(rig, pub, _pose_msg(pose, (k + 1) * 1000 * MS), sps)
        assert np.array_equal(sps[-1], ik(pose))


def test_kinematics_rejects_bad_poses_and_holds_the_last_setpoint(rig):
    node, pub, sps, diags = _kinematics(rig)
    good = pose_at(dz=0.01)
    assert _send(rig, pub, _pose_msg(good, 1000 * MS), sps)
    held = sps[-1].copy()
    bad = []
    bad.append(_pose_msg(good, 1001 * MS, frame_id='world'))            # frame
    m = _pose_msg(good, 1002 * MS)
    m.pose.position.x = math.nan                                              # nonfinite
    bad.append(m)
    m = _pose_msg(good, 1003 * MS)
    m.pose.orientation.w = math.inf
    bad.append(m)
    m = _pose_msg(good, 1004 * MS)
    o = m.pose.orientation
    o.x, o.y, o.z, o.w = o.x * 1.01, o.y * 1.01, o.z * 1.01, o.w * 1.01       # quaternion
    bad.append(m)
    bad.append(_pose_msg(pose_at(dz=0.02), 999 * MS))                   # order
    bad.append(_pose_msg(pose_at(dz=0.02), 1000 * MS))                  # same stamp
    bad.append(_pose_msg(pose_at(dz=0.6), 1005 * MS))                   # workspace
    for msg in bad:
        assert _send(rig, pub, msg, sps)
        assert np.array_equal(sps[-1], held)                                   # held
    counts = {r: n for (t, r), n in node.rejects.counts.items()}
    assert counts == {'frame': 1, 'nonfinite': 2, 'quaternion': 1, 'order': 2, 'workspace': 1}
    # a slightly-off quaternion is normalised and accepted
    m = _pose_msg(pose_at(dx=0.01), 2000 * MS)
    o = m.pose.orientation
    o.x, o.y, o.z, o.w = o.x * 1.0005, o.y * 1.0005, o.z * 1.0005, o.w * 1.0005
    assert _send(rig, pub, m, sps)
    assert np.allclose(sps[-1], ik(pose_at(dx=0.01)), atol=1e-12)
    assert rig.spin_until(lambda: (_diag_values(diags, 'inverse kinematics') or (0, '', {}))[2]
                          .get('rejected pose_command workspace') == '1')
    level, text, values = _diag_values(diags, 'inverse kinematics')
    assert level == ros_io.WARN and 'held' in text
    assert values['rejected pose_command frame'] == '1' and values['held'] == '7'


def test_kinematics_zero_stamp_means_now(rig):
    _, pub, sps, _ = _kinematics(rig, max_leg_velocity_mps=0.0, max_leg_acceleration_mps2=0.0)
    for dz in (0.01, 0.02):
        assert _send(rig, pub, _pose_msg(pose_at(dz=dz), 0), sps)
        assert np.array_equal(sps[-1], ik(pose_at(dz=dz)))


def test_kinematics_limits_leg_velocity_and_acceleration(rig):
    v_max, a_max = 0.1, 20.0
    node, pub, sps, _ = _kinematics(rig, max_leg_velocity_mps=v_max,
                                    max_leg_acceleration_mps2=a_max)
    assert _send(rig, pub, _pose_msg(HOME, 1000 * MS), sps)
    target_pose = pose_at(dz=0.02)
    target = ik(target_pose)
    for k in range(1, 400):
        assert _send(rig, pub, _pose_msg(target_pose, (1000 + k) * MS), sps)
        if np.array_equal(sps[-1], target) and k > 10:
            break
    s = np.array(sps)
    assert np.array_equal(s[-1], target)                   # reached, exactly the IK
    e_max = np.max(np.abs(target - s[0]))
    assert len(s) > e_max / v_max / 1e-3                    # it took at least e / v_max
    vel = np.diff(s, axis=0) / 1e-3
    assert np.max(np.abs(vel)) <= v_max * (1 + 1e-9)
    acc = np.diff(vel, axis=0) / 1e-3
    assert np.max(np.abs(acc[1:])) <= a_max * (1 + 1e-6)   # from the third command on
    overshoot = np.max((s - target) * np.sign(target - s[0]))
    assert overshoot <= 2 * a_max * 1e-6 + 1e-12           # about a_max dt^2
    assert node.limiter.limited > 100


def test_kinematics_feedforward(rig):
    _, pub, sps, _ = _kinematics(rig, publish_feedforward=True)
    ffs = rig.record(Float64MultiArray, 'leg_force_feedforward', qos.LOOP,
                     ros_io.read_feedforward)
    rig.spin_until(lambda: rig.nodes[0].pub_ff.get_subscription_count() > 0)
    assert _send(rig, pub, _pose_msg(HOME, 1000 * MS), sps)
    rig.spin_until(lambda: len(ffs) == 1)
    static = inverse_dynamics(PLATFORM, ros_io.roundtrip_pose(HOME), np.zeros(6), np.zeros(6),
                              legs='exact')
    assert np.allclose(ffs[0][:, 0], static, rtol=1e-12) and not np.any(ffs[0][:, 1])
    # a vertical sine at 1 kHz: the leg velocity is that of the setpoints (backward differences)
    t = np.arange(1, 60) * 1e-3
    traj = sine(t, 'z', 0.01, 2.0, HOME)
    for k, pose in enumerate(traj.poses):
        assert _send(rig, pub, _pose_msg(pose, (1000 + k + 1) * MS), sps)
    rig.spin_until(lambda: len(ffs) == len(sps))
    ff = np.array(ffs)
    ldot_fd = np.diff(np.array(sps), axis=0) / 1e-3
    assert np.allclose(ff[2:, :, 1], ldot_fd[1:], atol=1e-6)
    # the force differs from the static one by the (small) inertial part, m a ~ 140 * 1.6 N
    assert np.all(np.abs(ff[5:, :, 0] - static) < 300.0)


def test_kinematics_forward_kinematics_estimate(rig):
    node = rig.add(KinematicsNode, diagnostics_period_s=0.1)
    pub = rig.publisher(Float64MultiArray, 'leg_state', qos.LOOP)
    est = rig.record(PoseStamped, 'platform_pose_estimate', qos.POSE)
    diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
    rig.wait_matched(pub, node.pub_estimate)
    pose = pose_at(dx=0.02, dz=0.03, dpitch=0.05)
    assert _send(rig, pub, ros_io.leg_state_msg(leg_state_of(leg_lengths(GEO, pose))), est)
    got, _ = ros_io.read_pose(est[-1])
    assert np.allclose(got, pose, atol=1e-9)
    assert node.fk.converged and node.fk.residual < 1e-9
    # non-finite lengths: rejected, no estimate; lengths no pose has: not converged
    y = leg_state_of(leg_lengths(GEO, pose))
    y[2, 0] = math.nan
    pub.publish(ros_io.leg_state_msg(y))
    pub.publish(ros_io.leg_state_msg(leg_state_of(np.array([1.0, 1.5, 1.0, 1.5, 1.0, 1.5]) * 3)))
    assert rig.spin_until(lambda: node.counts['fk failures'] == 1)
    assert len(est) == 1 and node.rejects.counts[('leg_state', 'nonfinite')] == 1
    assert rig.spin_until(lambda: _diag_values(diags, 'forward kinematics') is not None and
                          _diag_values(diags, 'forward kinematics')[0] == ros_io.ERROR)
    _, _, values = _diag_values(diags, 'forward kinematics')
    assert set(values) >= {'converged', 'iterations', 'residual [m]', 'condition'}


def test_kinematics_survives_random_malformed_messages(rig):
    node, pub, sps, _ = _kinematics(rig)
    pub_state = rig.publisher(Float64MultiArray, 'leg_state', qos.LOOP)
    est = rig.record(PoseStamped, 'platform_pose_estimate', qos.POSE)
    rig.wait_matched(pub_state)
    rng = np.random.default_rng(7)

    def handled():
        return node.rejects.total + node.counts['setpoints'] + node.counts['fk solves']

    for _ in range(1000):
        for p, msg in ((pub, _random_pose_msg(rng)), (pub_state, _random_array_msg(rng))):
            before = handled()
            p.publish(msg)
            assert rig.spin_until(lambda: handled() > before, timeout=1.0)
    assert node.rejects.total > 1500
    # alive, and still right
    assert _send(rig, pub, _pose_msg(pose_at(dx=0.01), 10 ** 12), sps)
    assert np.array_equal(sps[-1], ik(pose_at(dx=0.01)))
    s = np.array(sps)
    assert np.all(np.isfinite(s)) and np.all((s >= GEO.l_min) & (s <= GEO.l_max))
    for m in est:
        p, _ = ros_io.read_pose(m)
        assert np.all(np.isfinite(p))


# == controller_node ========================================================================

def _controller(rig, **params):
    """A controller under test with no fade-in on engaging (``engage_time_s`` 0: these tests
    check the law and the gate; test_controller_guard* check the fade-in).
    """
    params.setdefault('use_sim_time', True)
    params.setdefault('diagnostics_period_s', 0.1)
    params.setdefault('engage_time_s', 0.0)
    node = rig.add(ControllerNode, **params)
    pubs = {t: rig.publisher(Float64MultiArray, t, qos.LOOP)
            for t in ('leg_state', 'leg_length_setpoint', 'leg_force_feedforward')}
    pubs['clock'] = rig.publisher(ClockMsg, '/clock', qos.CLOCK)
    cmds = rig.record(Float64MultiArray, 'valve_command', qos.LOOP, ros_io.read_leg_vector)
    diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
    rig.wait_matched(*pubs.values(), node.pub_command)
    return node, pubs, cmds, diags


def _set_clock(rig, node, pubs, t_ns):
    pubs['clock'].publish(ClockMsg(clock=ros_io.ns_to_stamp(t_ns)))
    assert rig.spin_until(lambda: node.get_clock().now().nanoseconds == t_ns)


def _sample(rig, pubs, cmds, y, answered=True, timeout=2.0):
    before = len(cmds)
    pubs['leg_state'].publish(ros_io.leg_state_msg(y))
    if answered:
        assert rig.spin_until(lambda: len(cmds) == before + 1, timeout)
        return cmds[-1]
    rig.spin_for(0.1)
    assert len(cmds) == before
    return None


def _setpoint(rig, node, pubs, sp):
    n = node.counts['setpoints']
    pubs['leg_length_setpoint'].publish(ros_io.leg_vector_msg(sp))
    assert rig.spin_until(lambda: node.counts['setpoints'] == n + 1)


LENGTHS = leg_lengths(GEO, HOME)


def test_controller_holds_the_measured_length_before_any_setpoint(rig):
    node, pubs, cmds, diags = _controller(rig)
    law = make_law('pressure_feedback', PLATFORM)
    y0 = leg_state_of(LENGTHS + 1e-3 * np.arange(6), pressure=3.6e6)
    u = _sample(rig, pubs, cmds, y0)
    assert np.array_equal(u, law.update(y0[:, 0], y0))
    y1 = leg_state_of(LENGTHS - 2e-3, pressure=3.0e6)
    u = _sample(rig, pubs, cmds, y1)
    assert np.array_equal(u, law.update(y0[:, 0], y1))            # latched, not following
    assert node.gate.holding
    assert rig.spin_until(lambda: (_diag_values(diags, 'controller') or (0, '', {}))[1]
                          .startswith('setpoint stale'))


def test_controller_tracks_a_fresh_setpoint_and_latches_when_it_goes_stale(rig):
    node, pubs, cmds, _ = _controller(rig, setpoint_timeout_s=0.05)
    law = make_law('pressure_feedback', PLATFORM)
    _set_clock(rig, node, pubs, 1000 * MS)
    sp = LENGTHS + 5e-3
    _setpoint(rig, node, pubs, sp)
    y = leg_state_of(LENGTHS)
    _set_clock(rig, node, pubs, 1040 * MS)                        # 40 ms old: fresh
    assert np.array_equal(_sample(rig, pubs, cmds, y), law.update(sp, y))
    _set_clock(rig, node, pubs, 1060 * MS)                        # 60 ms old: stale
    y2 = leg_state_of(LENGTHS + 1e-3)
    assert np.array_equal(_sample(rig, pubs, cmds, y2), law.update(y2[:, 0], y2))
    y3 = leg_state_of(LENGTHS - 1e-3)
    assert np.array_equal(_sample(rig, pubs, cmds, y3), law.update(y2[:, 0], y3))
    _setpoint(rig, node, pubs, sp)                                # fresh again: tracks
    assert np.array_equal(_sample(rig, pubs, cmds, y3), law.update(sp, y3))
    assert not node.gate.holding and node.gate.counts['holds'] == 1   # latched once when stale


def test_controller_gains_change_at_run_time_and_are_validated(rig):
    from rclpy.parameter import Parameter
    # (gains inside plain P's stable range on this platform, about 4 1/m^2: issue 15 item 5)
    node, pubs, cmds, _ = _controller(rig, law='p', kp_per_m2=2)  # an INTEGER for a float
    assert node.law.kp == 2.0
    assert node.set_parameters([Parameter('kp_per_m2', value=3.0)])[0].successful
    assert node.law.kp == 3.0
    for bad in (Parameter('kp_per_m2', value=-1.0), Parameter('kp_per_m2', value=math.inf),
                Parameter('kq_m2ps', value=2.0), Parameter('law', value='p')):
        res = node.set_parameters([bad])[0]
        assert not res.successful, bad.name
    assert node.law.kp == 3.0
    sp = LENGTHS + 1e-3
    _setpoint(rig, node, pubs, sp)
    y = leg_state_of(LENGTHS)
    assert np.array_equal(_sample(rig, pubs, cmds, y),
                          make_law('p', PLATFORM, kp=3.0).update(sp, y))


def test_controller_model_based_uses_the_force_feedforward(rig):
    node, pubs, cmds, _ = _controller(rig, law='model_based', kff=0.5)
    law = make_law('model_based', PLATFORM, kp=node.law.kp, kq=node.law.kq, kff=0.5)
    force = np.array([1000.0, 1100.0, 1200.0, 1300.0, 1400.0, 1500.0])
    ldot = np.array([0.01, -0.02, 0.03, -0.04, 0.05, 0.0])
    n = node.counts['feed-forwards']
    pubs['leg_force_feedforward'].publish(ros_io.feedforward_msg(force, ldot))
    assert rig.spin_until(lambda: node.counts['feed-forwards'] == n + 1)
    sp = LENGTHS + 2e-3
    _setpoint(rig, node, pubs, sp)
    y = leg_state_of(LENGTHS, pressure=3.5e6)
    ff = np.column_stack([static_pressures(PLATFORM, force + friction(PLATFORM, ldot)), ldot])
    assert np.array_equal(_sample(rig, pubs, cmds, y), law.update(sp, y, ff))
    # the pressure needed: (f + a P_s + B l_dot) / A with the preset's viscous friction
    act = PLATFORM.actuator
    assert np.allclose(ff[:, 0], (force + act.annulus_area * act.supply_pressure
                                  + act.viscous_friction * ldot) / act.bore_area)


def test_controller_sync_setpoints_waits_then_falls_back(rig):
    node, pubs, cmds, diags = _controller(rig, sync_setpoints=True, sync_timeout_s=0.3)
    law = make_law('pressure_feedback', PLATFORM)
    y = leg_state_of(LENGTHS)
    _sample(rig, pubs, cmds, y, answered=False)                   # pending: no setpoint yet
    sp = LENGTHS + 1e-3
    pubs['leg_length_setpoint'].publish(ros_io.leg_vector_msg(sp))
    assert rig.spin_until(lambda: len(cmds) == 1)                 # answered from the setpoint
    assert np.array_equal(cmds[-1], law.update(sp, y))
    _setpoint(rig, node, pubs, sp + 1e-3)                         # setpoint first: at once
    assert np.array_equal(_sample(rig, pubs, cmds, y), law.update(sp + 1e-3, y))
    _sample(rig, pubs, cmds, y, answered=False)                   # no new setpoint: waits
    assert rig.spin_until(lambda: len(cmds) == 3, timeout=2.0)    # ... until sync_timeout_s
    assert node.gate.counts['sync timeouts'] == 1
    assert np.array_equal(cmds[-1], law.update(sp + 1e-3, y))     # with the latest
    assert np.array_equal(_sample(rig, pubs, cmds, y), cmds[-1])  # then answered at once
    _setpoint(rig, node, pubs, sp)
    _sample(rig, pubs, cmds, y)
    _sample(rig, pubs, cmds, y, answered=False)                   # synchronised again


def test_controller_bad_input_limits_and_faults(rig):
    node, pubs, cmds, diags = _controller(rig)
    y = leg_state_of(LENGTHS)
    _sample(rig, pubs, cmds, y)
    # wrong length / layout: rejected, not answered
    pubs['leg_state'].publish(Float64MultiArray(data=[1.0] * 17))
    bad = ros_io.leg_state_msg(y)
    bad.layout.dim[1].label = 'column'
    pubs['leg_state'].publish(bad)
    rig.spin_until(lambda: node.rejects.total == 2)
    assert node.rejects.counts == {('leg_state', 'length'): 1, ('leg_state', 'layout'): 1}
    assert len(cmds) == 1
    # a NaN pressure on leg C: answered, leg C at null and flagged
    _setpoint(rig, node, pubs, LENGTHS + 0.01)
    y_nan = y.copy()
    y_nan[2, 2] = math.nan
    u = _sample(rig, pubs, cmds, y_nan)
    assert u[2] == 0.0 and np.all(u[[0, 1, 3, 4, 5]] != 0.0) and node.law.fault[2]
    assert rig.spin_until(lambda: (_diag_values(diags, 'controller') or (0,))[0] == ros_io.ERROR)
    # a huge error saturates at exactly +/-1
    _setpoint(rig, node, pubs, np.full(6, GEO.l_max))
    assert np.array_equal(_sample(rig, pubs, cmds, leg_state_of(np.full(6, GEO.l_min))),
                          np.ones(6))
    _setpoint(rig, node, pubs, np.full(6, GEO.l_min))
    assert np.array_equal(_sample(rig, pubs, cmds, leg_state_of(np.full(6, GEO.l_max))),
                          -np.ones(6))
    # a setpoint with NaN is rejected (the previous one stays)
    pubs['leg_length_setpoint'].publish(ros_io.leg_vector_msg(np.full(6, math.nan)))
    rig.spin_until(lambda: node.rejects.counts.get(('leg_length_setpoint', 'nonfinite')) == 1)
    assert np.array_equal(node.gate.setpoint, np.full(6, GEO.l_min))


def test_controller_survives_random_malformed_messages(rig):
    node, pubs, cmds, _ = _controller(rig, law='model_based')
    rng = np.random.default_rng(11)

    def handled():
        c = node.counts
        return node.rejects.total + c['samples'] + c['setpoints'] + c['feed-forwards']

    for _ in range(1000):
        for topic in ('leg_state', 'leg_length_setpoint', 'leg_force_feedforward'):
            before = handled()
            pubs[topic].publish(_random_array_msg(rng))
            assert rig.spin_until(lambda: handled() > before, timeout=1.0)
    assert handled() == 3000 and node.rejects.total > 2500
    c = np.array(cmds).reshape(-1, 6)
    assert np.all(np.isfinite(c)) and np.all(np.abs(c) <= 1.0)
    n = len(cmds)
    _sample(rig, pubs, cmds, leg_state_of(LENGTHS))               # alive
    assert len(cmds) == n + 1 and np.all(np.abs(cmds[-1]) <= 1.0)


# == plant_node =============================================================================

def _plant(rig, answer=None, **params):
    """A plant with a probe controller; ``answer(y)`` returns the command, None: no answer."""
    params.setdefault('start_delay_s', 0.0)
    params.setdefault('diagnostics_period_s', 0.1)
    node = rig.add(PlantNode, **params)
    states = rig.record(Float64MultiArray, 'leg_state', qos.LOOP, ros_io.read_leg_state)
    clocks = rig.record(ClockMsg, '/clock', qos.CLOCK, lambda m: ros_io.stamp_to_ns(m.clock))
    poses = rig.record(PoseStamped, 'platform_pose', qos.POSE)
    diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
    state = {'answer': answer}
    pub = rig.publisher(Float64MultiArray, 'valve_command', qos.LOOP)

    def on_state(msg):
        if state['answer'] is not None:
            u = state['answer'](ros_io.read_leg_state(msg))
            if u is not None:
                pub.publish(ros_io.leg_vector_msg(u))

    rig.probe.create_subscription(Float64MultiArray, 'leg_state', on_state, qos.LOOP)
    return node, pub, states, clocks, poses, diags, state


def test_plant_lockstep_starts_at_equilibrium_and_applies_the_delayed_commands(rig):
    rng = np.random.default_rng(3)
    commands = rng.uniform(-0.05, 0.05, (40, 6))
    sent = []

    def answer(y):
        if len(sent) < len(commands):
            sent.append(commands[len(sent)])
            return sent[-1]
        return None

    node, pub, states, clocks, poses, _, _ = _plant(rig, answer, max_samples=30)
    assert node.pub_clock.topic_name == f'{rig.ns}/clock'          # /clock remapped
    assert node.pub_state.topic_name == f'{rig.ns}/leg_state'      # relative names
    rig.wait_matched(node.pub_state)
    assert rig.spin_until(lambda: node.done, timeout=10.0)
    rig.spin_until(lambda: len(states) == 30)
    assert len(states) == 30 and len(sent) == 30 and node.k == 30
    assert clocks == [k * MS for k in range(30)]
    # the reference: the harness's plant, the same delay line (delay 1: u0 first)
    plant = Plant(PLATFORM)
    x, u0 = plant.equilibrium()
    applied = [u0] + list(commands[:29])
    for k in range(30):
        assert np.array_equal(states[k], plant.leg_state(x)), k
        plant.step_zoh(x, applied[k])
    assert [ros_io.stamp_to_ns(p.header.stamp) for p in poses] == clocks
    assert poses[0].header.frame_id == 'stewart_base'
    assert np.allclose(ros_io.read_pose(poses[0])[0], HOME, atol=1e-12)


def test_plant_waits_for_a_valve_command_publisher(rig):
    node = rig.add(PlantNode, start_delay_s=0.0)
    assert node.params['command_timeout_s'] == plant_node.COMMAND_TIMEOUT_S['lockstep']
    states = rig.record(Float64MultiArray, 'leg_state', qos.LOOP)
    rig.spin_for(0.3)
    assert not states and node.state == plant_node.STARTING
    rig.publisher(Float64MultiArray, 'valve_command', qos.LOOP)
    assert rig.spin_until(lambda: len(states) == 1)
    rig.spin_for(0.05)
    assert len(states) == 1 and node.state == plant_node.WAITING


def test_plant_rejects_bad_commands(rig):
    node, pub, states, *_ = _plant(rig)
    assert rig.spin_until(lambda: len(states) == 1)
    bad = [Float64MultiArray(data=[0.0] * 5), ros_io.leg_vector_msg([0, 0, math.nan, 0, 0, 0]),
           ros_io.leg_vector_msg([0, 0, 0, 1.5, 0, 0]),
           ros_io.leg_vector_msg([0, 0, 0, -math.inf, 0, 0])]
    m = ros_io.leg_vector_msg(np.zeros(6))
    m.layout.dim[0].stride = 7
    bad.append(m)
    for msg in bad:
        pub.publish(msg)
    assert rig.spin_until(lambda: node.rejects.total == 5)
    assert len(states) == 1 and node.k == 0                        # no advance
    reasons = {r for (_, r) in node.rejects.counts}
    assert reasons == {'length', 'nonfinite', 'range', 'layout'}
    pub.publish(ros_io.leg_vector_msg(np.zeros(6)))
    assert rig.spin_until(lambda: len(states) == 2)


def test_plant_lockstep_timeout_gives_the_safe_command_then_resynchronises(rig):
    node, pub, states, clocks, _, diags, ctl = _plant(
        rig, lambda y: np.full(6, 0.01), command_timeout_s=0.25, resync_quiet_s=0.02)
    assert rig.spin_until(lambda: len(states) >= 5)
    ctl['answer'] = None                                           # the controller dies
    n = len(states)
    assert rig.spin_until(lambda: node.state == plant_node.DEGRADED, timeout=2.0)
    rig.spin_for(0.3)
    assert len(states) > n + 20                                    # keeps stepping, ~1 kHz
    assert node._safe and node.counts['timeouts'] == 1
    assert np.array_equal(node.backend._u, np.zeros(6))            # valves at null
    assert np.all(np.diff(clocks) == MS)                           # sim time steps evenly
    assert rig.spin_until(lambda: (_diag_values(diags, 'plant') or (0,))[0] == ros_io.ERROR)
    ctl['answer'] = lambda y: np.zeros(6)                          # a restarted controller
    assert rig.spin_until(lambda: node.state == plant_node.WAITING and not node._safe,
                          timeout=2.0)
    k = node.k
    rig.spin_for(0.1)
    assert node.k > k + 5                                          # lockstep, answered
    ctl['answer'] = None
    rig.spin_for(0.05)
    k = node.k
    rig.spin_for(0.03)
    assert node.k == k                                             # and waits again
    assert node.counts['timeouts'] == 1


def test_plant_realtime_mode(rig):
    node, pub, states, clocks, _, diags, ctl = _plant(
        rig, None, mode='realtime')
    assert node.params['command_timeout_s'] == plant_node.COMMAND_TIMEOUT_S['realtime']
    rig.spin_for(0.4)
    assert len(states) > 20                                        # ~400 (no timing claims)
    assert node._safe and node.counts['timeouts'] == 1             # nobody commands
    ctl['answer'] = lambda y: np.zeros(6)
    assert rig.spin_until(lambda: not node._safe, timeout=2.0)
    stats = node.period_statistics()
    assert stats['period median [s]'] > 0.0 and stats['period p99 [s]'] >= \
        stats['period median [s]']
    assert rig.spin_until(
        lambda: 'period p99 [s]' in (_diag_values(diags, 'plant') or (0, '', {}))[2])


def test_plant_survives_random_malformed_commands(rig):
    node, pub, states, *_ = _plant(rig)
    assert rig.spin_until(lambda: len(states) == 1)
    rng = np.random.default_rng(5)

    def handled():
        return node.rejects.total + node.counts['commands']

    for _ in range(1000):
        before = handled()
        pub.publish(_random_array_msg(rng))
        assert rig.spin_until(lambda: handled() > before, timeout=1.0)
    assert handled() == 1000 and node.rejects.total > 900
    assert node.state in (plant_node.WAITING, plant_node.DEGRADED, plant_node.RESYNC)
    y = np.array(states)
    assert np.all(np.isfinite(y))


@pytest.mark.parametrize('params, name', [
    ({'backend': 'hardware'}, 'backend'),
    ({'mode': 'fast'}, 'mode'),
    ({'legs': 'four'}, 'legs'),
    ({'command_timeout_s': 0.0}, 'command_timeout_s'),
    ({'control.sample_period_s': 2.0}, 'control.sample_period_s'),
])
def test_plant_bad_parameters_fail_at_start(rig, params, name):
    with pytest.raises(ParameterError) as err:
        rig.make(PlantNode, **params)
    assert err.value.name == name and name in str(err.value) and 'allowed' in str(err.value)


# == trajectory_node ========================================================================

def _trajectory(rig, **params):
    params.setdefault('use_sim_time', True)
    node = rig.add(TrajectoryNode, **params)
    clock = rig.publisher(ClockMsg, '/clock', qos.CLOCK)
    poses = rig.record(PoseStamped, 'pose_command', qos.POSE_COMMAND,
                       lambda m: ros_io.read_pose(m))
    rig.wait_matched(clock, node.pub_pose)
    return node, clock, poses


def _tick(rig, clock, t_ns, poses, n_new):
    before = len(poses)
    clock.publish(ClockMsg(clock=ros_io.ns_to_stamp(t_ns)))
    if n_new:
        assert rig.spin_until(lambda: len(poses) >= before + n_new)
    rig.spin_for(0.02)
    assert len(poses) == before + n_new, t_ns


def test_trajectory_publishes_one_pose_per_clock_tick_crossed(rig):
    node, clock, poses = _trajectory(rig, rate_hz=1000, amplitude=0.02, frequency_hz=2.0,
                                     axis='z')
    for k in range(3):
        _tick(rig, clock, k * MS, poses, 1)
    _tick(rig, clock, 7 * MS, poses, 5)                  # a jump crosses 3..7 ms
    _tick(rig, clock, 7 * MS, poses, 0)                  # the same tick again: nothing
    stamps = [s for _, s in poses]
    assert stamps == [k * MS for k in range(8)]
    ref = sine(np.arange(8) * 1e-3, 'z', 0.02, 2.0, HOME).poses
    got = np.array([p for p, _ in poses])
    assert np.allclose(got, ref, atol=1e-12)
    src = node.source
    for k, (p, _) in enumerate(poses):                     # bit for bit with PoseSource
        assert np.array_equal(p, ros_io.roundtrip_pose(src.pose_at(k * MS * 1e-9)))
    _tick(rig, clock, 0, poses, 1)                         # clock back: restart
    assert node.counts['restarts'] == 1 and poses[-1][1] == 0


def test_trajectory_rate_below_the_clock_rate(rig):
    _, clock, poses = _trajectory(rig, rate_hz=100.0)
    _tick(rig, clock, 5 * MS, poses, 1)                    # first tick: origin, tau = 0
    for k in range(6, 26):
        _tick(rig, clock, k * MS, poses, int((k - 5) % 10 == 0))
    assert [s for _, s in poses] == [5 * MS, 15 * MS, 25 * MS]
    assert np.allclose(poses[0][0], HOME, atol=1e-12)


def test_trajectory_on_the_wall_clock(rig):
    node = rig.add(TrajectoryNode, rate_hz=200.0, generator='step', axis='y', amplitude=0.01,
                   step_time_s=0.1)
    poses = rig.record(PoseStamped, 'pose_command', qos.POSE_COMMAND,
                       lambda m: ros_io.read_pose(m))
    rig.wait_matched(node.pub_pose)
    rig.spin_for(0.4)
    assert len(poses) > 20
    stamps = [s for _, s in poses]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    ys = np.array([p[1] for p, _ in poses])
    assert np.allclose(ys[0], 0.0) and np.allclose(ys[-1], 0.01)


def test_trajectory_from_csv(rig, tmp_path):
    t = np.array([0.0, 0.5, 1.0, 2.0])
    p = np.tile(HOME, (4, 1))
    p[:, 0] = [0.0, 0.01, 0.03, -0.01]
    path = to_csv(tmp_path / 'motion.csv', t, p)
    node, clock, poses = _trajectory(rig, generator='csv', csv_path=str(path), rate_hz=4.0)
    _tick(rig, clock, 0, poses, 1)
    last = 0
    for k, want in ((1, 0.005), (2, 0.01), (3, 0.02), (4, 0.03), (8, -0.01), (12, -0.01)):
        _tick(rig, clock, k * 250 * MS, poses, k - last)
        last = k
        assert np.isclose(poses[-1][0][0], want, atol=1e-12), k
    by_stamp = {s: pose for pose, s in poses}
    assert np.isclose(by_stamp[1750 * MS][0], 0.0, atol=1e-12)     # interpolated
    assert np.isclose(by_stamp[2750 * MS][0], -0.01, atol=1e-12)   # held after the last row


def test_trajectory_survives_a_random_clock(rig):
    node, clock, poses = _trajectory(rig, rate_hz=100.0, diagnostics_period_s=0.1)
    diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
    rng = np.random.default_rng(9)
    t = 0
    for _ in range(1000):
        t = max(0, t + int(rng.choice([-1, 1, 1, 1, 3]) * rng.integers(0, 50) * MS))
        clock.publish(ClockMsg(clock=ros_io.ns_to_stamp(t)))
        assert rig.spin_until(lambda: node.last_tick_ns == t, timeout=1.0)
    assert node.counts['restarts'] > 10
    assert all(np.all(np.isfinite(p)) for p, _ in poses)
    assert rig.spin_until(lambda: _diag_values(diags, 'trajectory') is not None)


@pytest.mark.parametrize('params, name', [
    ({'generator': 'csv'}, 'csv_path'),
    ({'generator': 'csv', 'csv_path': '/nonexistent/motion.csv'}, 'csv_path'),
    ({'rate_hz': 0.0}, 'rate_hz'),
    ({'axis': 'w'}, 'axis'),
    ({'centre_pose': [0.0, 0.0, -1.0]}, 'centre_pose'),
])
def test_trajectory_bad_parameters_fail_at_start(rig, params, name):
    with pytest.raises(ParameterError) as err:
        rig.make(TrajectoryNode, **params)
    assert err.value.name == name and name in str(err.value)


def test_pose_source_matches_the_generators():
    t = 0.123
    src = PoseSource('chirp', HOME, axis='roll', amplitude=0.02, f0_hz=0.5, f1_hz=3.0,
                     sweep_duration_s=4.0, chirp_method='linear', phase_rad=0.0,
                     smooth_start_s=0.0)
    from stewart_control.trajectories import chirp
    ref = chirp(np.array([t]), 'roll', 0.02, 0.5, 3.0, HOME, duration_s=4.0).poses[0]
    assert np.array_equal(src.pose_at(t), ref)


# == executors ==============================================================================

@pytest.mark.parametrize('kind', ['single', 'events'])
def test_spin_node_runs_callbacks_with_either_executor(rig, kind):
    from rclpy.node import Node
    node = Node('ticker', namespace=rig.ns, context=rig.context)
    calls = []
    node.create_timer(0.01, lambda: calls.append(1))
    try:
        runtime.spin_node(node, kind, timeout_s=0.02, until=lambda: len(calls) >= 3)
        assert len(calls) >= 3
    finally:
        node.destroy_node()
    with pytest.raises(ValueError):
        runtime.make_executor('multi')


# == the whole loop =========================================================================

def test_lockstep_loop_equals_the_closed_loop_harness_bit_for_bit(erig):
    """Four nodes in lockstep (trajectory at the plant rate, sync_setpoints) vs run_closed_loop."""
    k_total = 300
    sim = {'use_sim_time': True}
    plant = erig.add(PlantNode, max_samples=k_total, start_delay_s=0.2)
    erig.add(ControllerNode, sync_setpoints=True, **sim)
    erig.add(KinematicsNode, **sim)
    traj = erig.add(TrajectoryNode, rate_hz=1000.0, amplitude=0.03, frequency_hz=3.0, axis='x',
                    **sim)
    states = erig.record(Float64MultiArray, 'leg_state', qos.LOOP, ros_io.read_leg_state)
    cmds = erig.record(Float64MultiArray, 'valve_command', qos.LOOP, ros_io.read_leg_vector)
    assert erig.spin_until(lambda: plant.done, timeout=20.0)
    erig.spin_until(lambda: len(states) == k_total and len(cmds) == k_total, timeout=2.0)
    assert plant.counts['timeouts'] == 0
    setpoints = np.array([leg_lengths(GEO, ros_io.roundtrip_pose(
        traj.source.pose_at(k * plant.period_ns * 1e-9))) for k in range(k_total)])
    ref = run_closed_loop(Plant(PLATFORM), make_law('pressure_feedback', PLATFORM), setpoints)
    assert np.array_equal(np.array(states), ref.leg_state)
    assert np.array_equal(np.array(cmds), ref.command)


def test_lockstep_loop_with_the_model_based_law_and_feedforward(erig):
    """With sync_setpoints the controller waits for setpoint and feed-forward of every tick."""
    k_total = 200
    sim = {'use_sim_time': True}
    plant = erig.add(PlantNode, max_samples=k_total, start_delay_s=0.2)
    ctl = erig.add(ControllerNode, law='model_based', sync_setpoints=True, **sim)
    erig.add(KinematicsNode, publish_feedforward=True, **sim)
    erig.add(TrajectoryNode, rate_hz=1000.0, amplitude=0.02, frequency_hz=2.0, axis='z',
             smooth_start_s=0.05, **sim)
    cmds = erig.record(Float64MultiArray, 'valve_command', qos.LOOP, ros_io.read_leg_vector)
    assert erig.spin_until(lambda: plant.done, timeout=20.0)
    assert plant.counts['timeouts'] == 0 and ctl.gate.counts['sync timeouts'] == 0
    assert ctl.counts['feed-forwards'] == ctl.counts['setpoints'] == k_total
    assert ctl.gate.counts['no feed-forward'] == 0 and not ctl.gate.holding
    c = np.array(cmds)
    assert np.all(np.isfinite(c)) and np.all(np.abs(c) <= 1.0)
