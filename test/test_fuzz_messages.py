# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Fuzzing every subscription of every node with structured random messages (fixed seeds).

Real nodes over real DDS, in one process (the style of ``test_nodes_inprocess.py``: a private
rclpy Context, one executor, the probe's publishers beside the nodes; ``ros_rig.Rig``). Each
message is published and the executor spun until the node has handled it (accepted or
rejected, read from the node's own counters), so every count is exact and no run is paced by
a clock. The subscriptions and what makes a message on them malformed:

* kinematics_node: ``pose_command``, ``pose_command_velocity``, ``pose_command_acceleration``,
  ``leg_state``, ``/clock`` (in both input modes: ``interpolation: none`` and the per-tick
  playout ticked by ``/clock``);
* controller_node: ``leg_length_setpoint``, ``leg_force_feedforward``, ``leg_state``,
  ``/clock`` (rclpy's time source under ``use_sim_time``);
* plant_node (lockstep): ``valve_command``;
* cueing_node: ``vehicle_imu`` (Imu) and ``vehicle_odom`` (Odometry), ``/clock``;
* viz_node: ``leg_state``, ``platform_pose``.

The garbage: Float64MultiArray of the wrong length (0, 1, n +- 1, 2n, 100,000 values), random
layouts (1-4 dims, random labels incl. long unicode, sizes and strides up to 2^32 - 1, a
``data_offset``), NaN / inf, values out of range (1e308, -0, denormals, a bit outside the stroke
or [-1, 1]); poses, twists, accelerations, Imu and Odometry with ``frame_id`` empty, unknown,
or 20,000 characters of unicode, NaN / inf, non-unit and zero quaternions, denormal or 1e308
components, unreachable poses, absurd stamps (sec 2^31 - 1, negative sec: an unsigned value
wrapped, nanosec >= 1e9, far in the past or the future); ``/clock`` with a negative or
unnormalised time. Valid messages are interleaved (0-3 garbage messages before each).

Contracts asserted: no node raises (an exception in a callback would end ``spin_once``) or
dies; every malformed message is rejected and counted (the node's reject counts grow by exactly
the number sent, per topic, and the diagnostics topic reports them); the node keeps its last
safe output (the controller never publishes a non-finite command or one outside [-1, 1], the
plant never steps on a malformed command and its states equal the model's under the valid
commands alone, the kinematics node never publishes a non-finite or out-of-stroke setpoint and
republishes the held one, the viz node never draws a non-finite marker); and the valid stream
interleaved with garbage gives exactly (bit for bit) the outputs of the same valid stream alone
sent to a fresh node. A last phase per node sends well-formed but absurd values (1e308 forces
and rates, NaN sensor readings, clock jumps, stamp storms) and checks only the safety contract
and that valid input is still accepted afterwards.

Seeds: :data:`SEEDS` (one per node set-up). Measured: 922 messages counted on the nodes'
subscriptions (310 of them malformed, 45 kinds), plus the clock ticks and the absurd phases;
7.6 s for the seven tests at a load average of about 8 on 2 cores, 45 s at about 20.
"""

import collections
import math
import random

import numpy as np
import pytest

pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from ros_rig import Rig  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from stewart_control.controller_node import ControllerNode  # noqa: E402
from stewart_control.cueing_node import CueingNode  # noqa: E402
from stewart_control.kinematics_node import KinematicsNode  # noqa: E402
from stewart_platform.dynamics import inverse_dynamics  # noqa: E402
from stewart_platform.kinematics import leg_lengths  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402
from stewart_platform.ros import messages as ros_io  # noqa: E402
from stewart_platform.ros import qos  # noqa: E402
from stewart_platform.ros.topics import FEEDFORWARD_DIMS, LEG_STATE_DIMS, LEG_VECTOR_DIMS  # noqa: E402,E501
from stewart_sim.closed_loop import DelayLine  # noqa: E402
from stewart_sim.plant import Plant  # noqa: E402
from stewart_sim.plant_node import PlantNode  # noqa: E402
from stewart_sim.viz_node import VizNode  # noqa: E402

pytestmark = pytest.mark.ros

PLATFORM = load_preset()
GEO = PLATFORM.geometry
HOME = np.array(GEO.home_pose)
MS = 1_000_000
T0 = 100 * 1_000_000_000          # the sim time the tests start at [ns]
SEEDS = {'kinematics': 1501, 'playout': 1502, 'controller': 1503, 'plant': 1504, 'imu': 1505,
         'odometry': 1506, 'viz': 1507}
NAN, INF = math.nan, math.inf
NONFINITE = [NAN, INF, -INF]
#: Finite values that are hostile: huge, signed zero, denormal, just off 1.
ODD = [1e308, -1e308, -0.0, 5e-324, -5e-324, 1e-310, 2.2250738585072014e-308, 1e154,
       1.0000000000000002, -1.0000000000000002, 0.0]
FRAMES = ['', 'world', 'stewart_base ', 'Stewart_base', '/stewart_base', 'stewart_b\u00e4se',
          '\U0001f6f8' * 300, 'x' * 20000, 'head ']
LABELS = ['', 'leg', 'field', 'legs', 'LEG', 'l\u00e9g', '\u2603' * 100, 'leg\n']
SIZES = [0, 1, 2, 3, 6, 12, 18, 2 ** 31, 2 ** 32 - 1]
HUGE = 100_000
#: The probe's publisher on the inputs that take either reliability (AnyQos): BEST_EFFORT, so
#: only the node's BEST_EFFORT reader matches and each message is delivered once. (With a
#: RELIABLE publisher both readers get it and AnyQos drops the second copy within 0.5 s of wall
#: time; on a loaded machine a RELIABLE copy retransmitted later than that was handled twice,
#: which the exact counts here would take for a bug.) A lost sample is sent again (Fuzz).
INPUT = qos.best_effort(10)
AS_INPUT = ('pose_command', 'pose_command_velocity', 'pose_command_acceleration',
            'vehicle_imu', 'vehicle_odom')
#: Stamps (sec, nanosec) no node may take: the epoch's far future, negative (a wrapped
#: unsigned value), unnormalised, far in the past.
BAD_STAMPS = [(2 ** 31 - 1, 0), (2 ** 31 - 1, 999_999_999), (-1, 999_999_999), (-2 ** 31, 0),
              (-5, 0), (0, 2 ** 32 - 1), (99, 1_000_000_000), (1, 0), (3700, 0)]
#: The ones that are no time at all (rejected by every reader, not only by stamp rules).
NO_TIME = [s for s in BAD_STAMPS if s[0] < 0 or s[1] >= 10 ** 9]


# -- the messages ------------------------------------------------------------------------------

def array_msg(data, dims=(), offset=0):
    """A Float64MultiArray of ``data`` with the layout ``dims`` = ((label, size, stride), ...)."""
    msg = Float64MultiArray()
    msg.data = np.asarray(data, dtype=np.float64)
    msg.layout.dim = [MultiArrayDimension(label=lb, size=sz, stride=st) for lb, sz, st in dims]
    msg.layout.data_offset = offset
    return msg


def array_garbage(rng, valid, dims, kinds, out_of_range=None):
    """``(kind, msg)``: a Float64MultiArray that breaks the contract of its topic.

    :param valid: a valid payload (n,); :param dims: the topic's layout.
    :param kinds: drawn from ``'length'``, ``'layout'``, ``'offset'``, ``'nonfinite'``,
        ``'range'``; :param out_of_range: ``f(rng, data)`` breaking the topic's range (for
        ``'range'``).
    """
    data = np.array(valid, dtype=np.float64)
    n = data.size
    kind = rng.choice(kinds)
    layout, offset = list(dims), 0
    if kind == 'length':
        m = rng.choice([0, 1, n - 1, n + 1, 2 * n, HUGE])
        data = np.resize(data, m) if m else np.zeros(0)
        layout = rng.choice([[], list(dims), [('leg', m, m)], [('leg', 6, m), ('field', 3, 3)]])
    elif kind == 'layout':
        while layout == list(dims) or not layout:
            layout = [(rng.choice(LABELS), rng.choice(SIZES), rng.choice(SIZES))
                      for _ in range(rng.randint(1, 4))]
            if rng.random() < 0.3:          # one field off the right layout
                layout = [list(d) for d in dims]
                i, j = rng.randrange(len(layout)), rng.randrange(3)
                layout[i][j] = rng.choice(LABELS) if j == 0 else rng.choice(SIZES)
                layout = [tuple(d) for d in layout]
    elif kind == 'offset':
        offset = rng.choice([1, 6, 2 ** 31, 2 ** 32 - 1])
        layout = rng.choice([[], list(dims)])
    elif kind == 'nonfinite':
        for _ in range(rng.randint(1, n)):
            data[rng.randrange(n)] = rng.choice(NONFINITE)
    else:
        data = out_of_range(rng, data)
    return kind, array_msg(data, layout, offset)


def set_stamp(msg, sec, nanosec):
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(sec), int(nanosec)
    return msg


def pose_garbage(rng, kind, pose, stamp_ns, frame, serial, stamps=BAD_STAMPS):
    """A PoseStamped of ``pose`` made malformed by ``kind`` (``serial`` keeps each unique)."""
    msg = ros_io.pose_msg(pose, stamp_ns, frame)
    p, o = msg.pose.position, msg.pose.orientation
    if kind == 'frame':
        msg.header.frame_id = rng.choice([f for f in FRAMES if f != frame])
    elif kind == 'nonfinite':
        fields = [(p, 'x'), (p, 'y'), (p, 'z'), (o, 'x'), (o, 'y'), (o, 'z'), (o, 'w')]
        for obj, name in rng.sample(fields, rng.randint(1, 3)):
            setattr(obj, name, rng.choice(NONFINITE))
    elif kind == 'quaternion':
        q = rng.choice([(0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0), (5e-324,) * 4,
                        (1e308,) * 4, (0.0, 0.0, 0.0, 1.01), (0.0, 0.0, 0.0, 0.998),
                        (0.0, 0.0, 0.0, 1e154), (-0.0, -0.0, -0.0, -0.0),
                        (1e-310, 0.0, 0.0, 1e-310)])
        o.x, o.y, o.z, o.w = q
    elif kind == 'workspace':
        p.x, p.y, p.z = rng.choice([(1e308, 0.0, 0.0), (-0.0, -0.0, -0.0), (0.0, 0.0, -1e308),
                                    (5e-324, 5e-324, 5e-324), (0.0, 0.0, HOME[2] + 0.5),
                                    (-1e308, 1e308, HOME[2]), (0.0, 0.6, HOME[2]),
                                    (0.0, 0.0, HOME[2] - 0.4)])
    elif kind == 'stamp':
        set_stamp(msg, *rng.choice(stamps))
    if kind != 'stamp':
        msg.header.stamp.nanosec = (msg.header.stamp.nanosec + serial) % 1_000_000_000
    return msg


def pair_garbage(rng, cls, stamp_ns, frame, serial):
    """A TwistStamped / AccelStamped with a bad frame, a NaN / inf, or a bad stamp."""
    msg = cls()
    ros_io.ns_to_stamp(stamp_ns + serial, msg.header.stamp)
    msg.header.frame_id = frame
    pair = msg.twist if cls is TwistStamped else msg.accel
    vecs = [pair.linear, pair.angular]
    for v in vecs:
        v.x, v.y, v.z = (rng.uniform(-0.1, 0.1) for _ in range(3))
    kind = rng.choice(['frame', 'nonfinite', 'stamp'])
    if kind == 'frame':
        msg.header.frame_id = rng.choice([f for f in FRAMES if f != frame])
    elif kind == 'nonfinite':
        setattr(rng.choice(vecs), rng.choice('xyz'), rng.choice(NONFINITE))
    else:
        set_stamp(msg, *rng.choice(NO_TIME))
    return kind, msg


def clock_garbage(rng):
    """A /clock no time source may take: negative (a wrapped unsigned value) or unnormalised."""
    msg = ClockMsg()
    msg.clock.sec, msg.clock.nanosec = rng.choice([(-1, 0), (-2 ** 31, 999_999_999),
                                                   (-100, 5), (0, 2 ** 32 - 1),
                                                   (100, 1_000_000_000)])
    return msg


def clock_msg(t_ns):
    return ClockMsg(clock=ros_io.ns_to_stamp(t_ns))


# -- the harness -------------------------------------------------------------------------------

def rejected(node, topic):
    """The node's reject count on ``topic``."""
    return sum(n for (t, _), n in node.rejects.counts.items() if t == topic)


class Fuzz:
    """Send messages one at a time to a node in a rig and count what was sent.

    :param handled: ``{topic: f()}``: a count that grows by one when the node has handled a
        message on ``topic`` (accepted or rejected).
    """

    def __init__(self, rig, node, publishers, handled, best_effort=()):
        self.rig, self.node, self.pubs, self.handled = rig, node, publishers, handled
        self.best_effort = set(best_effort)     # topics a BEST_EFFORT reader may lose
        self.sent = collections.Counter()
        self.garbage = collections.Counter()
        self.kinds = collections.Counter()
        self.lost = 0

    def send(self, topic, msg, bad=False, kind='', until=None, timeout=5.0):
        """Publish ``msg`` on ``topic`` and spin until it is handled (and ``until()``)."""
        count = self.handled[topic]
        before = count()
        self.pubs[topic].publish(msg)
        self.sent[topic] += 1
        if bad:
            self.garbage[topic] += 1
            self.kinds[(topic, kind)] += 1
        done = self.rig.spin_until(lambda: count() > before and (until is None or until()),
                                   timeout if topic not in self.best_effort else 2.0)
        if not done and topic in self.best_effort and count() == before:
            self.lost += 1                 # a lost sample: sent once more
            self.pubs[topic].publish(msg)
            done = self.rig.spin_until(lambda: count() > before and (until is None or
                                                                     until()), timeout)
        assert done, (topic, kind, 'not handled')
        assert count() == before + 1, (topic, kind)

    def check_rejected(self, diags=None, status=''):
        """Every garbage message was rejected and counted, every valid one accepted; the
        diagnostics topic reports the same counts.
        """
        for topic in self.sent:
            assert rejected(self.node, topic) == self.garbage[topic], (
                topic, self.garbage[topic], dict(self.node.rejects.counts))
        if diags is None:
            return
        want = {t: n for t, n in self.garbage.items() if n}

        def reported():
            for arr in reversed(diags):
                for st in arr.status:
                    if status in st.name:
                        got = collections.Counter()
                        for kv in st.values:
                            if kv.key.startswith('rejected '):
                                topic = kv.key[len('rejected '):].rsplit(' ', 1)[0]
                                got[topic] += int(kv.value)
                        return dict(got) == want
            return False
        assert self.rig.spin_until(reported, timeout=3.0), want


def gaps(rng, n_valid, max_garbage=3):
    """The number of garbage messages before each of ``n_valid`` valid steps."""
    return [rng.randint(0, max_garbage) for _ in range(n_valid)]


def valid_poses(n, seed):
    """``n`` poses near home (a smooth random walk of a few mm and mrad per ms)."""
    rng = np.random.default_rng(seed)
    t = np.arange(1, n + 1) * 1e-3
    amp = rng.uniform(0.002, 0.01, 6)
    freq = rng.uniform(1.0, 4.0, 6)
    return HOME + amp * np.sin(2 * np.pi * freq * t[:, None])


def leg_state_of(lengths, velocity=0.0, pressure=3.6e6):
    return np.column_stack([lengths, np.full(6, velocity), np.full(6, pressure)])


def in_stroke(setpoints, margin=0.0):
    s = np.asarray(setpoints)
    return bool(np.all(np.isfinite(s)) and np.all(s >= GEO.l_min + margin - 1e-12) and
                np.all(s <= GEO.l_max - margin + 1e-12))


def _range_setpoint(rng, data):
    i = rng.randrange(6)
    data[i] = rng.choice([1e308, -1e308, -0.0, 5e-324, 0.0, GEO.l_max + 1e-9,
                          GEO.l_min - 1e-9, 2 * GEO.l_max, -GEO.l_min])
    return data


def _range_command(rng, data):
    data[rng.randrange(6)] = rng.choice([1e308, -1e308, 1.0000000000000002,
                                         -1.0000000000000002, 2.0, 1e154])
    return data


def _range_lengths(rng, data):
    data.reshape(6, 3)[rng.randrange(6), 0] = rng.choice([0.0, -0.0, -1.25, -1e308, -5e-324])
    return data


# == kinematics_node: one setpoint per pose ===================================================

def _kinematics_fuzz(rig, node, leg_state):
    """The kinematics node's input publishers, its output recorders and the fuzzer of its
    inputs: ``(pubs, setpoints, feed-forwards, estimates or None, diagnostics, Fuzz)``. With
    ``leg_state`` its FK input and ``/clock`` are fuzzed too (and the estimates recorded).
    """
    pubs = {'pose_command': rig.publisher(PoseStamped, 'pose_command', INPUT),
            'pose_command_velocity': rig.publisher(TwistStamped, 'pose_command_velocity',
                                                   INPUT),
            'pose_command_acceleration': rig.publisher(
                AccelStamped, 'pose_command_acceleration', INPUT)}
    if leg_state:
        pubs['leg_state'] = rig.publisher(Float64MultiArray, 'leg_state', qos.LOOP)
    pubs['/clock'] = rig.publisher(ClockMsg, '/clock', qos.CLOCK)
    sps = rig.record(Float64MultiArray, 'leg_length_setpoint', qos.LOOP, ros_io.read_leg_vector)
    ffs = rig.record(Float64MultiArray, 'leg_force_feedforward', qos.LOOP,
                     ros_io.read_feedforward)
    est = rig.record(PoseStamped, 'platform_pose_estimate', qos.POSE) if leg_state else None
    diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
    rig.wait_matched(*pubs.values(), node.pub_setpoint, node.pub_ff)
    c = node.counts
    counters = {
        'pose_command': lambda: rejected(node, 'pose_command') + c['poses'],
        'pose_command_velocity': lambda: rejected(node, 'pose_command_velocity') +
        c['velocities'],
        'pose_command_acceleration': lambda: rejected(node, 'pose_command_acceleration') +
        c['accelerations']}
    if leg_state:
        counters['leg_state'] = lambda: rejected(node, 'leg_state') + c['fk solves']
        counters['/clock'] = lambda: rejected(node, '/clock') + (
            node.get_clock().now().nanoseconds == T0)
    return pubs, sps, ffs, est, diags, Fuzz(rig, node, pubs, counters, AS_INPUT)


def _kinematics_none(garbage, n_valid=40):
    rig = Rig()
    try:
        node = rig.add(KinematicsNode, use_sim_time=True, interpolation='none',
                       publish_feedforward=True, diagnostics_period_s=0.1)
        pubs, sps, ffs, est, diags, fz = _kinematics_fuzz(rig, node, leg_state=True)
        pubs['/clock'].publish(clock_msg(T0))
        assert rig.spin_until(lambda: node.get_clock().now().nanoseconds == T0)
        fz.sent['/clock'] = 0
        rng = random.Random(SEEDS['kinematics'])
        poses = valid_poses(n_valid, SEEDS['kinematics'])
        frame = node.frame_id
        valid_out, held = [], 0
        serial = 0
        for k, n_bad in enumerate(gaps(rng, n_valid)):
            stamp = T0 + (k + 1) * MS
            n_stamp = 0
            for _ in range(n_bad if garbage else 0):
                serial += 1
                topic = rng.choice(['pose_command', 'pose_command', 'pose_command_velocity',
                                    'pose_command_acceleration', 'leg_state', '/clock'])
                if topic == 'pose_command':
                    kinds = ['frame', 'nonfinite', 'quaternion', 'workspace', 'stamp']
                    if n_stamp == 2:      # never three far stamps in a row: a foreign clock
                        kinds.remove('stamp')
                    kind = rng.choice(kinds)
                    n_stamp += kind == 'stamp'
                    msg = pose_garbage(rng, kind, poses[k], stamp, frame, serial)
                    n_out = len(sps) + (1 if valid_out else 0)
                    fz.send(topic, msg, True, kind, until=lambda: len(sps) >= n_out)
                    if valid_out:             # 'none' republishes the held setpoint
                        held += 1
                        assert len(sps) == n_out and np.array_equal(sps[-1], sps[-2])
                elif topic == 'leg_state':
                    y = leg_state_of(leg_lengths(GEO, poses[k])).ravel()
                    kind, msg = array_garbage(rng, y, LEG_STATE_DIMS,
                                              ['length', 'layout', 'offset', 'nonfinite',
                                               'range'], _range_lengths)
                    fz.send(topic, msg, True, kind)
                elif topic == '/clock':
                    fz.send(topic, clock_garbage(rng), True, 'clock')
                else:
                    cls = TwistStamped if topic == 'pose_command_velocity' else AccelStamped
                    kind, msg = pair_garbage(rng, cls, stamp, frame, serial)
                    fz.send(topic, msg, True, kind)
            n_out = len(sps) + 1
            fz.send('pose_command', ros_io.pose_msg(poses[k], stamp, frame),
                    until=lambda: len(sps) >= n_out and len(ffs) >= n_out)
            valid_out.append(len(sps) - 1)
            if k % 2 == 0:
                n_est = len(est) + 1
                fz.send('leg_state', ros_io.leg_state_msg(
                    leg_state_of(leg_lengths(GEO, poses[k]))), until=lambda: len(est) >= n_est)
            if k % 5 == 0:
                fz.send('pose_command_velocity', ros_io.twist_msg(np.zeros(6), stamp, frame))
        fz.check_rejected(diags, 'inverse kinematics')
        assert node.counts['held'] == held
        assert in_stroke(sps) and np.all(np.isfinite(np.array(ffs)))
        estimates = [ros_io.read_pose(m)[0] for m in est]
        assert np.all(np.isfinite(estimates))
        return fz, node, [sps[i] for i in valid_out], [ffs[i] for i in valid_out], estimates
    finally:
        rig.close()


def test_kinematics_one_setpoint_per_pose_survives_garbage():
    alone = _kinematics_none(False)
    fz, node, sps, ffs, est = _kinematics_none(True)
    assert np.array_equal(np.array(sps), np.array(alone[2]))        # bit for bit
    assert np.array_equal(np.array(ffs), np.array(alone[3]))
    assert np.array_equal(np.array(est), np.array(alone[4]))
    assert sum(fz.garbage.values()) > 40 and len(fz.kinds) > 12, fz.kinds


# == kinematics_node: the per-tick playout ticked by /clock ===================================

def test_kinematics_playout_refuses_absurd_feedforward_rates(n_poses=8):
    """Finite but absurd pose_command_velocity / _acceleration (1e3 m/s bent the playout 1.4 m
    off the poses; 1e308 made the feed-forward non-finite) are refused; the platform stays put.
    """
    rig = Rig()
    try:
        node = rig.add(KinematicsNode, use_sim_time=True, publish_feedforward=True,
                       pose_wait_s=0.0, diagnostics_period_s=0.1)
        pubs, sps, ffs, _, diags, fz = _kinematics_fuzz(rig, node, leg_state=False)
        rng = random.Random(SEEDS['playout'])
        frame = node.frame_id
        pubs['/clock'].publish(clock_msg(T0))
        assert rig.spin_until(lambda: node.get_clock().now().nanoseconds == T0)
        for j in range(n_poses):
            stamp = T0 + (j + 1) * 10 * MS
            for _ in range(rng.randint(1, 3)):
                value = rng.choice([1e3, -1e3, 1e308, -1e308, 1e154, 50.0])
                vec = np.zeros(6)
                vec[rng.randrange(6)] = value
                if rng.random() < 0.5:
                    fz.send('pose_command_velocity', ros_io.twist_msg(vec, stamp, frame), True,
                            'range')
                else:
                    vec *= 1e3                           # beyond 50 m/s^2 of leg acceleration
                    fz.send('pose_command_acceleration', ros_io.accel_msg(vec, stamp, frame),
                            True, 'range')
            fz.send('pose_command_velocity', ros_io.twist_msg(np.zeros(6), stamp, frame))
            fz.send('pose_command', ros_io.pose_msg(HOME, stamp, frame))
            for i in range(10):
                t_ns = stamp - 9 * MS + i * MS
                pubs['/clock'].publish(clock_msg(t_ns))
                assert rig.spin_until(lambda: node.last_tick_ns == t_ns)
        fz.check_rejected(diags, 'inverse kinematics')
        assert len(sps) > 5 * n_poses and in_stroke(sps) and np.all(np.isfinite(ffs))
        assert np.allclose(np.array(sps), leg_lengths(GEO, ros_io.roundtrip_pose(HOME)),
                           rtol=0.0, atol=1e-12)             # the platform stays at home
    finally:
        rig.close()


# == controller_node ==========================================================================

def _controller(garbage, n_valid=40):
    """The controller (model_based: every input matters) on sim time that stands at 0."""
    rig = Rig()
    try:
        node = rig.add(ControllerNode, law='model_based', use_sim_time=True,
                       diagnostics_period_s=0.1)
        pubs = {t: rig.publisher(Float64MultiArray, t, qos.LOOP)
                for t in ('leg_state', 'leg_length_setpoint', 'leg_force_feedforward')}
        pubs['/clock'] = rig.publisher(ClockMsg, '/clock', qos.CLOCK)
        cmds = rig.record(Float64MultiArray, 'valve_command', qos.LOOP, ros_io.read_leg_vector)
        diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        rig.wait_matched(*pubs.values(), node.pub_command)
        c = node.counts
        fz = Fuzz(rig, node, pubs, {
            'leg_state': lambda: rejected(node, 'leg_state') + c['samples'],
            'leg_length_setpoint': lambda: rejected(node, 'leg_length_setpoint') +
            c['setpoints'],
            'leg_force_feedforward': lambda: rejected(node, 'leg_force_feedforward') +
            c['feed-forwards'],
            '/clock': lambda: rejected(node, '/clock')})
        rng = random.Random(SEEDS['controller'])
        poses = valid_poses(n_valid, SEEDS['controller'])
        static = inverse_dynamics(PLATFORM, HOME, np.zeros(6), np.zeros(6), legs='exact')
        lengths = np.array([leg_lengths(GEO, p) for p in poses])
        for k, n_bad in enumerate(gaps(rng, n_valid)):
            sp = lengths[k]
            ff = np.column_stack([static + 50.0 * np.sin(k / 7.0 + np.arange(6)),
                                  np.full(6, 0.01 * math.cos(k / 9.0))])
            y = leg_state_of(sp + 2e-4 * np.sin(k / 5.0 + np.arange(6)),
                             velocity=0.001, pressure=3.6e6 + 1e4 * math.sin(k / 3.0))
            for _ in range(n_bad if garbage else 0):
                topic = rng.choice(['leg_state', 'leg_length_setpoint', 'leg_force_feedforward',
                                    '/clock'])
                if topic == 'leg_state':         # NaN is a per-leg fault, answered: not here
                    kind, msg = array_garbage(rng, y.ravel(), LEG_STATE_DIMS,
                                              ['length', 'layout', 'offset'])
                elif topic == 'leg_length_setpoint':
                    kind, msg = array_garbage(rng, sp, LEG_VECTOR_DIMS,
                                              ['length', 'layout', 'offset', 'nonfinite',
                                               'range'], _range_setpoint)
                elif topic == 'leg_force_feedforward':
                    kind, msg = array_garbage(rng, ff.ravel(), FEEDFORWARD_DIMS,
                                              ['length', 'layout', 'offset', 'nonfinite'])
                else:
                    kind, msg = 'clock', clock_garbage(rng)
                n_cmd = len(cmds)
                fz.send(topic, msg, True, kind)
                assert len(cmds) == n_cmd                  # a rejected sample: no answer
            fz.send('leg_length_setpoint', ros_io.leg_vector_msg(sp))
            fz.send('leg_force_feedforward', ros_io.feedforward_msg(ff[:, 0], ff[:, 1]))
            n_cmd = len(cmds) + 1
            fz.send('leg_state', ros_io.leg_state_msg(y), until=lambda: len(cmds) >= n_cmd)
        fz.check_rejected(diags, 'controller')
        assert node.get_clock().now().nanoseconds == 0            # no rogue clock was taken
        u = np.array(cmds)
        assert len(u) == n_valid and np.all(np.isfinite(u)) and np.all(np.abs(u) <= 1.0)
        if garbage:
            _controller_absurd(rig, node, pubs, cmds, lengths[-1], rng)
        return fz, u
    finally:
        rig.close()


def _controller_absurd(rig, node, pubs, cmds, sp, rng):
    """Well-formed but absurd samples: NaN legs (a fault: u = 0 there), huge, denormal."""
    for k in range(25):
        y = leg_state_of(sp, velocity=0.001, pressure=3.6e6)
        legs = rng.sample(range(6), rng.randint(1, 6))
        for i in legs:
            y[i, rng.randrange(3)] = rng.choice(NONFINITE + ODD)
        n_cmd = len(cmds) + 1
        pubs['leg_state'].publish(ros_io.leg_state_msg(y))
        assert rig.spin_until(lambda: len(cmds) >= n_cmd), k       # answered, always
        u = cmds[-1]
        assert np.all(np.isfinite(u)) and np.all(np.abs(u) <= 1.0), (y, u)
        bad = ~np.all(np.isfinite(y), axis=1)
        assert np.all(u[bad] == 0.0), (y, u)                       # a faulted leg: null


def test_controller_survives_garbage_and_never_commands_outside_the_valve_range():
    _, alone = _controller(False)
    fz, u = _controller(True)
    assert sum(fz.garbage.values()) > 40 and len(fz.kinds) > 10, fz.kinds
    assert np.array_equal(u, alone)                                # bit for bit


# == plant_node (lockstep) ====================================================================

def test_plant_never_steps_on_a_malformed_command(n_valid=40):
    rig = Rig()
    try:
        node = rig.add(PlantNode, start_delay_s=0.0, command_timeout_s=60.0,
                       diagnostics_period_s=0.1)
        pub = rig.publisher(Float64MultiArray, 'valve_command', qos.LOOP)
        states = rig.record(Float64MultiArray, 'leg_state', qos.LOOP, ros_io.read_leg_state)
        diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        rig.wait_matched(pub, node.pub_state)
        assert rig.spin_until(lambda: len(states) == 1)
        fz = Fuzz(rig, node, {'valve_command': pub},
                  {'valve_command': lambda: rejected(node, 'valve_command') +
                   node.counts['commands']})
        rng = random.Random(SEEDS['plant'])
        valid = []
        for k, n_bad in enumerate(gaps(rng, n_valid)):
            u = np.array([rng.uniform(-0.05, 0.05) for _ in range(6)])
            if k % 7 == 3:                          # valid too: signed zero, denormal, +-1
                u[rng.randrange(6)] = rng.choice([-0.0, 5e-324, -5e-324, 1.0, -1.0, 1e-310])
            for _ in range(n_bad):
                kind, msg = array_garbage(rng, u, LEG_VECTOR_DIMS,
                                          ['length', 'layout', 'offset', 'nonfinite', 'range'],
                                          _range_command)
                fz.send('valve_command', msg, True, kind)
                assert node.k == k and len(states) == k + 1        # no step
            valid.append(u)
            fz.send('valve_command', ros_io.leg_vector_msg(u),
                    until=lambda: len(states) == k + 2)
        fz.check_rejected(diags, 'plant')
        assert node.counts['timeouts'] == 0 and not node._safe
        # the states are the model's under the valid commands alone (bit for bit)
        plant = Plant(PLATFORM)
        x, u0 = plant.equilibrium()
        delay = DelayLine(node.delay, u0)
        for k in range(n_valid + 1):
            assert np.array_equal(states[k], plant.leg_state(x)), k
            if k < n_valid:
                plant.step_zoh(x, delay.push(valid[k]))
        assert sum(fz.garbage.values()) > 40 and len(fz.kinds) > 4, fz.kinds
    finally:
        rig.close()


# == cueing_node ==============================================================================

def _imu(f, w, stamp_ns):
    msg = ros_io.imu_msg(f, w, stamp_ns, 'head')
    return msg


def _imu_garbage(rng, f, w, stamp_ns, serial):
    kind = rng.choice(['frame', 'nonfinite', 'missing', 'stamp'])
    msg = _imu(np.asarray(f) + serial * 1e-9, w, stamp_ns)
    if kind == 'frame':
        msg.header.frame_id = rng.choice([x for x in FRAMES if x != 'head'])
    elif kind == 'nonfinite':
        v = rng.choice([msg.linear_acceleration, msg.angular_velocity])
        setattr(v, rng.choice('xyz'), rng.choice(NONFINITE))
    elif kind == 'missing':
        cov = rng.choice([msg.linear_acceleration_covariance, msg.angular_velocity_covariance])
        cov[0] = -1.0
    else:
        set_stamp(msg, *rng.choice(NO_TIME))
    return kind, msg


def _odom(quat, v, w, stamp_ns, child='base_link'):
    msg = Odometry()
    ros_io.ns_to_stamp(stamp_ns, msg.header.stamp)
    msg.header.frame_id, msg.child_frame_id = 'odom', child
    o = msg.pose.pose.orientation
    o.x, o.y, o.z, o.w = (float(a) for a in quat)
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = (float(a) for a in v)
    ang.x, ang.y, ang.z = (float(a) for a in w)
    return msg


def _odom_garbage(rng, quat, v, w, stamp_ns, serial):
    kind = rng.choice(['frame', 'nonfinite', 'quaternion', 'stamp'])
    msg = _odom(quat, np.asarray(v) + serial * 1e-9, w, stamp_ns)
    if kind == 'frame':
        if rng.random() < 0.3:
            msg.header.frame_id = ''
        else:
            msg.child_frame_id = rng.choice(FRAMES)
    elif kind == 'nonfinite':
        vec = rng.choice([msg.pose.pose.position, msg.twist.twist.linear,
                          msg.twist.twist.angular])
        setattr(vec, rng.choice('xyz'), rng.choice(NONFINITE))
    elif kind == 'quaternion':
        o = msg.pose.pose.orientation
        o.x, o.y, o.z, o.w = rng.choice([(0.0,) * 4, (0.0, 0.0, 0.0, 1.02), (1e308,) * 4,
                                         (5e-324,) * 4, (1.0, 1.0, 1.0, 1.0)])
    else:
        set_stamp(msg, *rng.choice(NO_TIME))
    return kind, msg


def _cueing(source, garbage, n_valid=30):
    rig = Rig()
    try:
        topic = 'vehicle_imu' if source == 'imu' else 'vehicle_odom'
        frames = 'head' if source == 'imu' else 'base_link'
        node = rig.add(CueingNode, source=source, input_frames=frames, auto_enable=True,
                       fade_in_s=0.0, fade_out_s=0.0, use_sim_time=True, diagnostics_period_s=0.1)
        pubs = {topic: rig.publisher(Imu if source == 'imu' else Odometry, topic, INPUT),
                '/clock': rig.publisher(ClockMsg, '/clock', qos.CLOCK)}
        poses = rig.record(PoseStamped, 'pose_command', qos.POSE_COMMAND,
                           lambda m: ros_io.read_pose(m)[0])
        diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        rig.wait_matched(*pubs.values(), node.pub_pose)
        accepted = 'inputs' if source == 'imu' else 'odometry'
        fz = Fuzz(rig, node, pubs, {
            topic: lambda: rejected(node, topic) + node.counts[accepted],
            '/clock': lambda: rejected(node, '/clock')}, AS_INPUT)
        seed = SEEDS[source]
        rng = random.Random(seed)
        period = node.period_ns
        serial = 0
        pubs['/clock'].publish(clock_msg(T0))         # the node's time before any input
        assert rig.spin_until(lambda: node.get_clock().now().nanoseconds == T0 and poses)
        poses.clear()
        for k, n_bad in enumerate(gaps(rng, n_valid)):
            t_ns = T0 + (k + 1) * period
            s = k * period * 1e-9
            f = np.array([1.5 * math.sin(3 * s), 0.8 * math.sin(5 * s), 9.81])
            w = np.array([0.1 * math.sin(4 * s), 0.05, 0.2 * math.cos(2 * s)])
            v = np.array([10.0 + 2.0 * s, 0.5 * math.sin(3 * s), 0.0])
            quat = (0.0, 0.0, math.sin(0.05 * s), math.cos(0.05 * s))
            for _ in range(n_bad if garbage else 0):
                serial += 1
                if rng.random() < 0.2:
                    fz.send('/clock', clock_garbage(rng), True, 'clock')
                    continue
                kind, msg = (_imu_garbage(rng, f, w, t_ns, serial) if source == 'imu' else
                             _odom_garbage(rng, quat, v, w, t_ns, serial))
                fz.send(topic, msg, True, kind)
            fz.send(topic, _imu(f, w, t_ns) if source == 'imu' else _odom(quat, v, w, t_ns))
            n_pose = len(poses) + 1
            pubs['/clock'].publish(clock_msg(t_ns))
            assert rig.spin_until(lambda: len(poses) >= n_pose), k
        fz.check_rejected(diags, 'cueing')
        p = np.array(poses)
        assert len(p) == n_valid and np.all(np.isfinite(p))
        assert np.ptp(p, axis=0).max() > 1e-4                  # the cues move the platform
        return fz, p
    finally:
        rig.close()


@pytest.mark.parametrize('source', ['imu', 'odometry'])
def test_cueing_input_survives_garbage(source):
    _, alone = _cueing(source, False)
    fz, poses = _cueing(source, True)
    assert sum(fz.garbage.values()) > 25 and len(fz.kinds) >= 4, fz.kinds
    assert np.array_equal(poses, alone)                           # bit for bit


# == viz_node =================================================================================

def test_viz_keeps_the_last_good_scene(n_valid=30):
    rig = Rig()
    try:
        node = rig.add(VizNode, diagnostics_period_s=0.1)
        pubs = {'platform_pose': rig.publisher(PoseStamped, 'platform_pose', qos.POSE),
                'leg_state': rig.publisher(Float64MultiArray, 'leg_state', qos.LOOP)}
        markers = rig.record(MarkerArray, 'platform_markers', qos.DISPLAY)
        diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        rig.wait_matched(*pubs.values(), node.pub_markers)
        c = node.counts
        fz = Fuzz(rig, node, pubs, {
            'platform_pose': lambda: rejected(node, 'platform_pose') + c['poses'],
            'leg_state': lambda: rejected(node, 'leg_state') + c['leg states']},
            best_effort=('platform_pose', 'leg_state'))        # the viz reads BEST_EFFORT
        rng = random.Random(SEEDS['viz'])
        poses = valid_poses(n_valid, SEEDS['viz'])
        serial = 0
        for k, n_bad in enumerate(gaps(rng, n_valid)):
            stamp = T0 + (k + 1) * MS
            y = leg_state_of(leg_lengths(GEO, poses[k]))
            fz.send('platform_pose', ros_io.pose_msg(poses[k], stamp))
            fz.send('leg_state', ros_io.leg_state_msg(y))
            want_pose, want_y = node.pose.copy(), node.leg_state.copy()
            for _ in range(n_bad):
                serial += 1
                if rng.random() < 0.5:
                    kind = rng.choice(['frame', 'nonfinite', 'quaternion', 'stamp'])
                    fz.send('platform_pose', pose_garbage(rng, kind, poses[k], stamp,
                                                          node.frame_id, serial, NO_TIME),
                            True, kind)
                else:
                    kind, msg = array_garbage(rng, y.ravel(), LEG_STATE_DIMS,
                                              ['length', 'layout', 'offset'])
                    fz.send('leg_state', msg, True, kind)
            assert np.array_equal(node.pose, want_pose)           # the last good scene
            assert np.array_equal(node.leg_state, want_y)
        rig.spin_for(0.1)                         # the display timer draws the last pose
        assert c['scenes'] > 0 and markers and not node._dirty
        assert np.array_equal(node.pose, ros_io.roundtrip_pose(poses[-1]))
        fz.check_rejected(diags, 'view')
        for arr in markers:
            for m in arr.markers:
                pts = np.array([[q.x, q.y, q.z] for q in m.points])
                assert np.all(np.isfinite(pts)), m.ns
        assert sum(fz.garbage.values()) > 25, fz.kinds
    finally:
        rig.close()
