# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The kinematics node: pose commands to leg-length setpoints, leg states to pose estimates.

Topics (relative names; ``msg_docs/`` has the details):

* subscribes ``pose_command`` (PoseStamped in ``frame_id``, default ``stewart_base``), with
  either reliability (:class:`stewart_platform.ros.inputs.AnyQos`), optionally
  ``pose_command_velocity`` (TwistStamped) and ``pose_command_acceleration`` (AccelStamped),
  ``leg_state`` (Float64MultiArray (6, 3)) and, under ``use_sim_time``, ``/clock``;
* publishes ``leg_length_setpoint`` (Float64MultiArray (6,)), optionally
  ``leg_force_feedforward`` (Float64MultiArray (6, 2), ``publish_feedforward``),
  ``platform_pose_estimate`` (PoseStamped) and ``diagnostics``.

The contract for cueing nodes (rates, QoS, stamps, the lockstep recipe) is ``docs/cueing.md``.

Each ``pose_command``:

1. The pose is checked (:func:`stewart_platform.ros.messages.read_pose`: frame, finite values,
   quaternion within 1e-3 of unit norm, then normalised).
2. Its stamp goes through the rules of :class:`stewart_control.setpoint.StampPolicy` against
   this node's clock (sim or wall): 0 means now; within ``stamp_tolerance_s`` it is used as it
   is; a lone stamp farther away is rejected (``stale`` / ``future``); ``foreign_clock_after``
   in a row with one offset are a stream on another clock, restamped with their arrival time;
   an own stamp not newer than the last accepted is rejected (``order``). A jump of this node's
   clock backwards (a restarted simulation; rclpy's time-jump callback) resets the rules.
3. Every leg of its inverse kinematics (eq. 1) must be inside
   ``[l_min + workspace_margin_m, l_max - workspace_margin_m]`` (else rejected,
   ``workspace``).

``interpolation`` (read-only) decides what the setpoints are:

* ``'cubic'`` (default), ``'linear'`` or ``'hold'``: the accepted poses are knots of a
  :class:`stewart_control.setpoint.PosePlayout`, played out at every control tick: each
  ``/clock`` message under ``use_sim_time`` (one per plant sample), each ``leg_state`` on the
  wall clock. Per tick: the pose at the playout time (one input interval behind, none for a
  stream at the control rate: then the setpoint of tick ``k`` is exactly the IK of the pose
  stamped ``t_k``), its IK clipped to the stroke less the margin, the rate limits (below) with
  ``dt`` = the tick interval, one ``leg_length_setpoint``. Before the first pose nothing is
  published (the controller holds the measured lengths). A tick whose pose has not arrived yet
  (the stream is on time but behind this node) waits for it, at most ``pose_wait_s`` of wall
  time, while the stream is live: in lockstep with the controller's ``sync_setpoints`` that
  makes a stream stamped on the sim-time grid deterministic at its own rate. A stream stamped
  "now" or on another clock is never waited for (its poses are as late as they arrive). A new
  tick answers a waiting one first; after a wait that timed out no tick waits until the next pose.
  No pose for ``pose_timeout_s`` of this node's time (sim time under ``use_sim_time``): the
  stream stopped, the playout settles on the last pose and holds it.
* ``'none'``: one setpoint per accepted pose (rate limited between poses, ``dt`` their
  stamps' difference); a rejected pose republishes the last valid setpoint (and feed-forward).

Rate limits on the setpoint (``max_leg_velocity_mps``, ``max_leg_acceleration_mps2``; 0
disables): the step is taken along the straight line in leg space towards the target, at a
speed (largest leg) no more than ``max_leg_velocity_mps``, no more than the braking speed for
the remaining error once a limit acts, and with the change of the leg-velocity vector no more
than ``max_leg_acceleration_mps2 dt`` (:class:`stewart_control.setpoint.RateLimiter`; ``dt``
capped at :data:`LIMITER_MAX_DT_S`). When no limit acts, the setpoint is exactly the IK of the
pose; when one acts, the setpoint lags (counted and reported).

Feed-forward (``publish_feedforward``, for the ``model_based`` law): the leg forces of the
commanded motion by inverse dynamics (eq. 13/14, leg model ``feedforward_legs``) and the
desired leg velocities ``J(q) nu``, published before each setpoint. The motion's rates: per tick
the playout's derivatives; with ``'none'`` backward differences of successive accepted poses
(zero for the first and after a gap longer than ``LIMITER_MAX_DT_S``). A
``pose_command_velocity`` (twist of {p} in {b}, stamped like its pose) gives the playout its
tangent at that pose; a ``pose_command_acceleration`` replaces the playout's acceleration in
the feed-forward between the previous pose and that one. Either is refused (``range``) when its
leg rates ``J(q) nu`` (``J(q) nu_dot``) at the last accepted pose exceed
``max_leg_velocity_mps`` (``max_leg_acceleration_mps2``; the parameter's largest allowed value
when the limit is 0): one finite but absurd velocity would otherwise bend the playout out to
the stroke ends (1e3 m/s: poses 1.4 m off), 1e308 makes its acceleration non-finite.

Forward kinematics, per ``leg_state`` (``estimate_pose``): Newton-Raphson warm-started from the
previous converged estimate (:func:`stewart_platform.kinematics.forward_kinematics`); a
converged estimate is published, stamped with the node's ROS time; iterations, residual,
convergence and the Jacobian's condition number are on diagnostics. ``estimate_every_n`` = n
solves it on every n-th ``leg_state`` only (the first, then every n-th accepted one).

Start::

    python -m stewart_control.kinematics_node --ros-args -p use_sim_time:=true
"""

import collections
import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped
from rclpy.clock import Clock, ClockChange, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64MultiArray

from stewart_control.feedforward import pose_rates_of_twist
from stewart_control.setpoint import (
    LIMITER_MAX_DT_S,
    PLAYOUT_METHODS,
    PosePlayout,
    RateLimiter,
    StampPolicy,
)
from stewart_platform.dynamics import euler_rates_to_twist, inverse_dynamics, pack_params
from stewart_platform.errors import StewartError, WorkspaceError
from stewart_platform.kinematics import (
    FK_MAX_ITER,
    FK_TOL,
    FKResult,
    check_workspace,
    forward_kinematics,
    jacobian,
    leg_lengths,
)
from stewart_platform.ros import inputs, qos, runtime
from stewart_platform.ros import messages as ros_io
from stewart_platform.ros.params import NodeParameters
from stewart_platform.rotations import wrap_angle
from stewart_platform.schema import Param

#: Values of ``interpolation``: ``'none'`` (a setpoint per pose) and the playout methods.
INTERPOLATIONS = ('none',) + PLAYOUT_METHODS

PARAMS = (
    Param('workspace_margin_m', 'float', 0.0, 'm', 0.0, 1.0,
              description='safety margin inside each end of the stroke'),
    Param('max_leg_velocity_mps', 'float', 1.0, 'm/s', 0.0, 100.0,
              description='largest setpoint leg velocity (0: no limit)'),
    Param('max_leg_acceleration_mps2', 'float', 50.0, 'm/s^2', 0.0, 1e4,
              description='largest setpoint leg acceleration (0: no limit)'),
    Param('publish_feedforward', 'bool', False, read_only=True,
              description='publish leg_force_feedforward (inverse dynamics of the commanded '
                          'motion) for the model_based law'),
    Param('feedforward_legs', 'string', 'exact', read_only=True,
              choices=('exact', 'paper', 'none'),
              description='leg model of the feed-forward inverse dynamics'),
    Param('payload_mass_kg', 'float', 0.0, 'kg', 0.0, 1e4, read_only=True,
              description='extra mass at the platform centre of mass (feed-forward)'),
    Param('estimate_pose', 'bool', True, read_only=True,
              description='run forward kinematics on leg_state, publish platform_pose_estimate'),
    Param('estimate_every_n', 'int', 1, 'samples', 1, 1000, read_only=True,
              description='forward kinematics on every n-th leg_state only (10: 100 Hz at a '
                          '1 kHz plant; the CPU of a 1 kHz wall-clock loop)'),
    Param('fk_tol_m', 'float', FK_TOL, 'm', 0.0, 1e-3, low_open=True,
              description='forward kinematics tolerance on the leg-length residual'),
    Param('fk_max_iter', 'int', FK_MAX_ITER, '-', 1, 1000,
              description='forward kinematics Newton iteration cap'),
    # -- the pose input (docs/cueing.md) --
    Param('interpolation', 'string', 'cubic', read_only=True, choices=INTERPOLATIONS,
              description="setpoints at every control tick from the poses played out 'cubic' "
                          "(Hermite), 'linear' or 'hold', or 'none': one setpoint per pose"),
    Param('max_interpolation_delay_s', 'float', 0.1, 's', 0.0, 1.0, read_only=True,
              description='largest playout delay (one input interval; 50 ms at 20 Hz)'),
    Param('stamp_tolerance_s', 'float', 0.5, 's', 0.0, 3600.0, low_open=True, read_only=True,
              description="largest |stamp - now| of a pose stamp on this node's clock; "
                          'farther: rejected (stale / future), or restamped on arrival once '
                          'the stream is on another clock'),
    Param('foreign_clock_after', 'int', 3, 'poses', 1, 1000, read_only=True,
              description='consecutive far stamps with one offset that make a stream on '
                          'another clock'),
    Param('pose_wait_s', 'float', 0.25, 's', 0.0, 10.0,
              description="wall-clock wait of a control tick for its pose while the stream "
                          "is live (keep it below the controller's sync_timeout_s; 0: never "
                          'wait)'),
    Param('pose_timeout_s', 'float', 0.5, 's', 0.0, 3600.0, low_open=True,
              description='time (ROS time: sim time under use_sim_time) without a pose after '
                          'which the stream counts as stopped (the last pose is held)'),
    Param('expected_pose_rate_hz', 'float', 0.0, 'Hz', 0.0, 1e5, read_only=True,
              description='rate of the pose stream when known (0: learnt from its stamps); '
                          'with it a lockstep run is deterministic from the first pose on'),
    Param('pose_command_reliability', 'string', 'auto', read_only=True, choices=inputs.MODES,
              description="QoS reliability of the pose_command subscription: 'auto' takes "
                          'RELIABLE and BEST_EFFORT publishers'),
    Param('feedforward_topics', 'bool', True, read_only=True,
              description='subscribe pose_command_velocity (TwistStamped) and '
                          'pose_command_acceleration (AccelStamped)'),
)


#: Leg-rate ceilings of the feed-forward check when a setpoint limit is off (0): the limits'
#: largest allowed values.
LEG_RATE_CEILINGS = {p.name: p.high for p in PARAMS
                     if p.name in ('max_leg_velocity_mps', 'max_leg_acceleration_mps2')}


class KinematicsNode(Node):
    """The kinematics node (see the module docstring).

    :param kwargs: passed to :class:`rclpy.node.Node` (``context=``, ``parameter_overrides=``).
    :raises ParameterError: on a bad parameter (named, with its range).
    """

    def __init__(self, node_name='kinematics_node', **kwargs):
        super().__init__(node_name, **kwargs)
        self._lock = threading.Lock()
        self.params = NodeParameters(self, PARAMS)
        prm = self.params
        self.platform = prm.platform
        self.geometry = self.platform.geometry
        self.frame_id = prm['frame_id']
        self.executor_kind = prm['executor']
        self.period_s = float(self.platform.control.sample_period)
        self.period_ns = int(round(self.period_s * 1e9))
        self.home = np.array(self.geometry.home_pose, dtype=np.float64)
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        self.interpolation = prm['interpolation']
        self.per_tick = self.interpolation != 'none'
        self.limiter = RateLimiter()
        self.stamps = StampPolicy(prm['stamp_tolerance_s'], prm['foreign_clock_after'])
        self.playout = PosePlayout('cubic' if not self.per_tick else self.interpolation,
                                   self.period_s, prm['max_interpolation_delay_s'])
        if prm['expected_pose_rate_hz'] > 0.0:
            self.playout.expect(1.0 / prm['expected_pose_rate_hz'])
        self.setpoint = None
        self.force_ff = None            # (6, 2) last feed-forward: force [N], l_dot_d [m/s]
        self.last_stamp_ns = None       # 'none': time of the last accepted pose
        self.measured = None            # (6,) last measured leg lengths [m]
        self.last_tick_ns = None
        self.pending = None             # (t_ns, wall) a tick waiting for its pose
        self.last_pose_ns = None        # ROS time of the last accepted pose
        self.stream = 'none'            # 'none', 'live', 'stopped'
        self._gave_up = False           # a wait timed out: no more waits until the next pose
        self._just_reset = False
        self.stamp_kind = None          # the stamp rule of the last accepted pose
        self._rates = {}                # raw stamp -> twist (6,) of pose_command_velocity
        self._accels = {}               # raw stamp -> twist_dot (6,)
        self._knot_stamps = collections.OrderedDict()   # knot time -> the stamp it came with
        self._prev_pose = None
        self._prev_rate = np.zeros(6)
        self.fk = None                  # last FKResult
        self.last_pose = self.home      # the last accepted pose (the feed-forward check)
        self.estimate = None            # last converged pose
        self._states_seen = 0           # leg_state messages accepted (estimate_every_n)
        self.counts = collections.Counter()
        self.rejects = ros_io.RejectLog(self.get_logger())
        runtime.guard_clock(self, self.rejects)
        self._ff_params = pack_params(self.platform, prm['payload_mass_kg'])
        self._sp_msg = ros_io.leg_vector_msg(np.zeros(6))
        self._ff_msg = ros_io.feedforward_msg(np.zeros(6), np.zeros(6))
        self._est_msg = PoseStamped()
        # the in-process link of a composed process (link_plant, link_setpoints)
        self._setpoint_sinks = []
        self._publish_later = None
        self.sub_state = None
        self._warm_up()

        self.pub_setpoint = self.create_publisher(Float64MultiArray, 'leg_length_setpoint',
                                                  qos.LOOP)
        self.pub_ff = None
        if prm['publish_feedforward']:
            self.pub_ff = self.create_publisher(Float64MultiArray, 'leg_force_feedforward',
                                                qos.LOOP)
        self.pub_estimate = self.create_publisher(PoseStamped, 'platform_pose_estimate',
                                                  qos.POSE)
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        self.sub_pose = inputs.AnyQos(self, PoseStamped, 'pose_command', self._on_pose,
                                      prm['pose_command_reliability'], key=inputs.pose_key)
        if prm['feedforward_topics']:
            self.sub_velocity = inputs.AnyQos(self, TwistStamped, 'pose_command_velocity',
                                              self._on_velocity,
                                              prm['pose_command_reliability'])
            self.sub_acceleration = inputs.AnyQos(self, AccelStamped,
                                                  'pose_command_acceleration',
                                                  self._on_acceleration,
                                                  prm['pose_command_reliability'])
        self.tick_source = None
        if self.per_tick:
            self.tick_source = '/clock' if self.sim_time else 'leg_state'
        if prm['estimate_pose'] or self.tick_source == 'leg_state':
            self.sub_state = self.create_subscription(Float64MultiArray, 'leg_state',
                                                      self._on_leg_state, qos.LOOP)
        if self.tick_source == '/clock':
            self.create_subscription(ClockMsg, '/clock', self._on_clock, qos.CLOCK)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._wait_timer = self.create_timer(0.002, self._on_wait_timer, clock=steady,
                                             autostart=False)
        self.create_timer(prm['diagnostics_period_s'], self._publish_diag, clock=steady)
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=True), post_callback=self._on_time_jump)

    def _warm_up(self):
        """Compile / load every kernel now, not on the first message."""
        lengths = leg_lengths(self.geometry, self.home)
        forward_kinematics(self.geometry, lengths, guess=self.home.copy())
        jacobian(self.geometry, self.home)
        self._feedforward(self.home, 0.0)
        self._feedforward_of(self.home, np.zeros(6), np.zeros(6))
        pose_rates_of_twist(self.home, np.zeros(6))
        self._prev_pose, self._prev_rate = None, np.zeros(6)

    def _now_ns(self):
        return self.get_clock().now().nanoseconds

    # -- time ----------------------------------------------------------------------------------
    @runtime.serialized
    def _on_time_jump(self, jump):
        if jump.clock_change in (ClockChange.ROS_TIME_ACTIVATED,
                                 ClockChange.ROS_TIME_DEACTIVATED) or \
                jump.delta.nanoseconds < 0:
            self._time_reset('the clock jumped back' if jump.delta.nanoseconds < 0 else
                             'the clock changed')

    def _time_reset(self, why):
        """A jump of this node's time: forget the stamps and the playout (not the setpoint:
        the rate limiter goes on from it, or from the measured lengths when known).

        The jump callback and the ``/clock`` ticks may both see one jump: a second reset before
        any pose or tick is processed does nothing.
        """
        if self._just_reset:
            return
        self._just_reset = True
        self.counts['time jumps'] += 1
        self.stamps.reset()
        self.playout.reset()
        self.last_stamp_ns = None
        self.last_tick_ns = None
        self.pending = None
        self._gave_up = False
        self._rates.clear()
        self._accels.clear()
        self._prev_pose, self._prev_rate = None, np.zeros(6)
        if self.measured is not None:
            self.limiter.reset()
            self.limiter.prev = self.measured.copy()
        self.get_logger().warning(f'kinematics_node: {why}; the pose stamps and the playout '
                                  'start again', throttle_duration_sec=1.0)

    # -- inverse kinematics -------------------------------------------------------------------
    def _feedforward(self, pose, dt):
        """Leg forces and velocities (6, 2) of the commanded motion by backward differences."""
        if self._prev_pose is None or not 0.0 < dt <= LIMITER_MAX_DT_S:
            rate = np.zeros(6)
            accel = np.zeros(6)
        else:
            diff = pose - self._prev_pose
            diff[3:] = wrap_angle(diff[3:])
            rate = diff / dt
            accel = (rate - self._prev_rate) / dt
        self._prev_pose, self._prev_rate = pose.copy(), rate
        return self._feedforward_of(pose, rate, accel)

    def _feedforward_of(self, pose, rate, accel, twist_dot=None):
        """Leg forces and velocities (6, 2) of a pose with its rates and accelerations."""
        twist, tdot = euler_rates_to_twist(pose, rate, accel)
        if twist_dot is not None:
            tdot = twist_dot
        force = inverse_dynamics(self.platform, pose, twist, tdot,
                                 legs=self.params['feedforward_legs'], params=self._ff_params)
        ldot = jacobian(self.geometry, pose) @ twist
        return np.column_stack([force, ldot])

    def _publish_setpoint(self, setpoint):
        ff = self.force_ff
        if self.pub_ff is not None and ff is not None:
            self._publish(self.pub_ff, lambda msg=None: ros_io.feedforward_msg(
                ff[:, 0], ff[:, 1], msg), self._ff_msg)
        self.setpoint = setpoint
        msg = ros_io.leg_vector_msg(setpoint, self._sp_msg)
        self._publish(self.pub_setpoint, lambda: ros_io.leg_vector_msg(setpoint), msg=msg)
        for sink in self._setpoint_sinks:       # composed: the controller, the bridge
            sink(msg)

    def _publish(self, publisher, make, reuse=None, msg=None, loop_rate=True):
        """Publish at once (``msg``, or ``make(reuse)``: the message built into ``reuse``),
        or through a composed plant's publisher thread (link_plant), which builds its own
        message with ``make()`` only when it publishes it (``loop_rate``: a topic at the loop
        rate, which that thread may publish decimated). The values ``make`` reads are new
        arrays each call, never changed afterwards.
        """
        if self._publish_later is None:
            publisher.publish(msg if msg is not None else make(reuse))
        else:
            self._publish_later(publisher, make, loop_rate)

    # -- the in-process link (composed) -------------------------------------------------------
    def link_plant(self, publish=None):
        """Take ``leg_state`` from a plant in this process directly (a composed process): the
        plant hands each sample to :meth:`take_leg_state` (in its own thread: the bridge's
        receive thread), after the controller has answered it, so the setpoint of this tick
        is the controller's for the next sample. The DDS ``leg_state`` subscription is
        dropped.

        :param publish: optional ``publish(publisher, make_msg, loop_rate)`` that publishes
            this node's topics later from another thread (the bridge's publisher thread: no DDS
            write and no message built in the valve loop; ``loop_rate``: a topic at the loop
            rate, which it may decimate). Default: published at once.
        :returns: ``take_leg_state(msg)`` (``None`` when this node reads no ``leg_state``).
        """
        self._publish_later = publish
        if self.sub_state is None:
            return None
        self.destroy_subscription(self.sub_state)
        self.sub_state = None
        return self.take_leg_state

    def link_setpoints(self, take_setpoint):
        """Hand each ``leg_length_setpoint`` to ``take_setpoint(msg)`` too (a controller or a
        bridge in this process), in the thread that computed it; still published for the graph.
        """
        self._setpoint_sinks.append(take_setpoint)

    def take_leg_state(self, msg):
        """A ``leg_state`` message from the plant in this process (checked as from DDS)."""
        self._on_leg_state(msg)

    def _hold(self):
        """'none': republish the last valid setpoint (and feed-forward) after a rejected pose."""
        if self.setpoint is None:
            return
        self.counts['held'] += 1
        self._publish_setpoint(self.setpoint)

    def _reject(self, topic, exc):
        self.rejects.reject(topic, exc)
        if not self.per_tick:
            self._hold()

    @runtime.serialized
    def _on_pose(self, msg):
        prm = self.params
        try:
            pose, stamp_ns = ros_io.read_pose(msg, self.frame_id)
            target = leg_lengths(self.geometry, pose)
            margin = prm['workspace_margin_m']
            try:
                check_workspace(self.geometry, target, margin)
            except WorkspaceError as exc:
                raise ros_io.MessageError(f'unreachable pose {np.round(pose, 6).tolist()}: '
                                          f'{exc}', 'workspace') from None
            t_ns, kind, replace = self.stamps.apply(stamp_ns, self._now_ns())
        except (ros_io.MessageError, StewartError) as exc:
            self._reject('pose_command', exc)
            return
        self.counts['poses'] += 1
        self.last_pose = pose
        self.stamp_kind = kind
        self._just_reset = False
        self.last_pose_ns = self._now_ns()
        self._gave_up = False
        if self.stream != 'live':
            if self.stream == 'stopped':
                self.get_logger().info('kinematics_node: pose_command resumed')
            self.stream = 'live'
        if self.per_tick:
            rate = self._rates.pop(stamp_ns, None) if stamp_ns else None
            if rate is not None:
                rate = pose_rates_of_twist(pose, rate)
            self.playout.add(t_ns, pose, rate=rate, replace=replace)
            self._knot_stamps[t_ns] = stamp_ns
            while len(self._knot_stamps) > 64:
                self._knot_stamps.popitem(last=False)
            if self.pending is not None and self.playout.covered(self.pending[0]):
                self._release()
            return
        self._on_pose_none(pose, target, t_ns)

    def _on_pose_none(self, pose, target, t_ns):
        """'none': one rate-limited setpoint per accepted pose."""
        prm = self.params
        margin = prm['workspace_margin_m']
        dt = 0.0 if self.last_stamp_ns is None else (t_ns - self.last_stamp_ns) * 1e-9
        if self.last_stamp_ns is not None:
            dt = max(dt, self.period_s)       # a replaced pose: no faster than one period
        self.last_stamp_ns = t_ns
        setpoint = self.limiter(target, dt, prm['max_leg_velocity_mps'],
                                prm['max_leg_acceleration_mps2'],
                                self.geometry.l_min + margin, self.geometry.l_max - margin)
        if self.pub_ff is not None:
            self.force_ff = self._feedforward(pose, dt)
        self.counts['setpoints'] += 1
        self._publish_setpoint(setpoint)

    def _check_rates(self, vector, name, what, unit):
        """Refuse a feed-forward whose leg rates ``J(q) vector`` at the last accepted pose
        exceed the setpoint limit ``name`` (its largest allowed value when the limit is off).
        """
        limit = self.params[name] or LEG_RATE_CEILINGS[name]
        rates = jacobian(self.geometry, self.last_pose) @ vector
        worst = float(np.max(np.abs(rates)))
        if not worst <= limit:
            raise ros_io.MessageError(f'{what} gives a leg {what} of {worst:.6g} {unit}, above '
                                      f'{name} = {limit:g} {unit}', 'range')

    @runtime.serialized
    def _on_velocity(self, msg):
        try:
            twist, stamp_ns = ros_io.read_twist(msg, self.frame_id)
            self._check_rates(twist, 'max_leg_velocity_mps', 'velocity', 'm/s')
        except ros_io.MessageError as exc:
            self.rejects.reject('pose_command_velocity', exc)
            return
        self.counts['velocities'] += 1
        if not stamp_ns:
            return
        # the pose may be there already (a knot not yet played) or still to come
        for t_ns, raw in self._knot_stamps.items():
            if raw == stamp_ns:
                knot = next((k for k in self.playout.knots if k.t == t_ns), None)
                if knot is not None and self.playout.set_rate(
                        t_ns, pose_rates_of_twist(knot.q, twist)):
                    return
                self.counts['late velocities'] += 1
                return
        self._rates[stamp_ns] = twist
        while len(self._rates) > 64:
            self._rates.pop(next(iter(self._rates)))

    @runtime.serialized
    def _on_acceleration(self, msg):
        try:
            accel, stamp_ns = ros_io.read_accel(msg, self.frame_id)
            self._check_rates(accel, 'max_leg_acceleration_mps2', 'acceleration', 'm/s^2')
        except ros_io.MessageError as exc:
            self.rejects.reject('pose_command_acceleration', exc)
            return
        self.counts['accelerations'] += 1
        if stamp_ns:
            self._accels[stamp_ns] = accel
            while len(self._accels) > 64:
                self._accels.pop(next(iter(self._accels)))

    # -- the control ticks ---------------------------------------------------------------------
    @runtime.serialized
    def _on_clock(self, msg):
        try:
            t_ns = ros_io.read_clock(msg)
        except ros_io.MessageError:
            return                      # counted once, by runtime.guard_clock
        self._tick(t_ns)

    def _tick(self, t_ns):
        if self.last_tick_ns is not None:
            if t_ns == self.last_tick_ns:
                return
            if t_ns < self.last_tick_ns:
                self._time_reset('/clock jumped back')
        if self.pending is not None:
            # a new tick while one waits: the waiting one goes now with what there is
            self.counts['late ticks'] += 1
            self._release()
        self._update_stream(t_ns)
        if self._should_wait(t_ns):
            self.pending = (t_ns, time.monotonic())
            self._wait_timer.reset()
            return
        self._emit(t_ns)

    def _update_stream(self, now_ns=None):
        """Mark the stream stopped after ``pose_timeout_s`` of ROS time without a pose."""
        if self.stream != 'live':
            return
        now_ns = self._now_ns() if now_ns is None else now_ns
        if now_ns < self.last_pose_ns:           # the clock jumped back: counts from now
            self.last_pose_ns = now_ns
        if (now_ns - self.last_pose_ns) * 1e-9 > self.params['pose_timeout_s']:
            self.stream = 'stopped'
            self.counts['stream stops'] += 1
            self.playout.settle()
            self.get_logger().warning(
                f'kinematics_node: no pose_command for {self.params["pose_timeout_s"]:g} s: '
                'holding the last pose')

    def _should_wait(self, t_ns):
        if self.params['pose_wait_s'] <= 0.0 or self.playout.covered(t_ns):
            return False
        if self.stream == 'stopped' or self.stamp_kind not in (None, 'clock'):
            # only a stream stamped on this clock can be waited for: one stamped "now" or
            # restamped on arrival is as late as it arrives (waiting would pace the
            # simulation one tick per pose)
            return False
        if self.stream == 'none':
            # before the first pose: wait only while a publisher is there
            return self.sub_pose.get_publisher_count() > 0 and not self._gave_up
        return not self._gave_up

    @runtime.serialized
    def _on_wait_timer(self):
        if self.pending is None:
            self._wait_timer.cancel()
            return
        if time.monotonic() - self.pending[1] > self.params['pose_wait_s']:
            self.counts['late ticks'] += 1
            self.get_logger().warning(
                f'kinematics_node: no pose_command for the tick at {self.pending[0] * 1e-9:.6f} '
                f's within pose_wait_s = {self.params["pose_wait_s"]:g} s (wall); going on '
                f'with the poses there are', throttle_duration_sec=1.0)
            self._gave_up = True
            self._release()

    def _release(self):
        t_ns, _ = self.pending
        self.pending = None
        self._wait_timer.cancel()
        self._emit(t_ns)

    def _emit(self, t_ns):
        """The setpoint of the tick at ``t_ns`` from the playout."""
        dt_ns = self.period_ns if self.last_tick_ns is None else t_ns - self.last_tick_ns
        self.last_tick_ns = t_ns
        self._just_reset = False
        res = self.playout.evaluate(t_ns)
        if res is None:
            return
        pose, rate, accel = res
        prm = self.params
        margin = prm['workspace_margin_m']
        low, high = self.geometry.l_min + margin, self.geometry.l_max - margin
        target = leg_lengths(self.geometry, pose)
        clipped = np.clip(target, low, high)
        if not np.array_equal(clipped, target):
            self.counts['clipped'] += 1
        dt = dt_ns * 1e-9 if 0 < dt_ns else self.period_s
        setpoint = self.limiter(clipped, dt, prm['max_leg_velocity_mps'],
                                prm['max_leg_acceleration_mps2'], low, high)
        if self.pub_ff is not None:
            raw = self._knot_stamps.get(self.playout.segment_end_ns)
            tdot = self._accels.get(raw) if raw else None
            self.force_ff = self._feedforward_of(pose, rate, accel, tdot)
        self.counts['setpoints'] += 1
        self._publish_setpoint(setpoint)

    # -- forward kinematics -------------------------------------------------------------------
    @runtime.serialized
    def _on_leg_state(self, msg):
        try:
            y = ros_io.read_leg_state(msg, allow_nonfinite=True)
            lengths = np.ascontiguousarray(y[:, 0])
            if not (np.all(np.isfinite(lengths)) and np.all(lengths > 0.0)):
                raise ros_io.MessageError(f'leg lengths {lengths.tolist()} are not finite and '
                                          'positive', 'nonfinite')
        except ros_io.MessageError as exc:
            self.rejects.reject('leg_state', exc)
            return
        self.measured = lengths
        if self.tick_source == 'leg_state':
            self._tick(self._now_ns())
        prm = self.params
        if not prm['estimate_pose']:
            return
        self._states_seen += 1
        if (self._states_seen - 1) % prm['estimate_every_n']:
            return
        guess = self.home if self.estimate is None else self.estimate
        try:
            fk = forward_kinematics(self.geometry, lengths, guess=guess, tol=prm['fk_tol_m'],
                                    max_iter=prm['fk_max_iter'])
        except StewartError as exc:
            self.rejects.reject('leg_state', exc)
            return
        self.fk = fk
        self.counts['fk solves'] += 1
        if not fk.converged:
            self.counts['fk failures'] += 1
            return
        self.estimate = np.array(fk.pose)
        estimate, stamp_ns, frame = self.estimate, self._now_ns(), self.frame_id
        self._publish(self.pub_estimate,
                      lambda msg=None: ros_io.pose_msg(estimate, stamp_ns, frame, msg),
                      self._est_msg, loop_rate=prm['estimate_every_n'] == 1)

    # -- diagnostics --------------------------------------------------------------------------
    def _input_values(self):
        """Diagnostics of the pose input: rules applied, stream state, playout."""
        st = self.stamps.counts
        values = {'interpolation': self.interpolation, 'stream': self.stream,
                  'stamps on this clock': st['clock'], 'stamps now': st['now'],
                  'stamps restamped': st['restamped'], 'poses replaced': st['replaced'],
                  'duplicates dropped': self.sub_pose.duplicates}
        if self.stamps.offset_ns is not None:
            values['foreign clock offset [s]'] = self.stamps.offset_ns * 1e-9
        if self.per_tick:
            pl = self.playout
            values['playout delay [s]'] = pl.delay_ns * 1e-9
            if pl.intervals:
                values['pose rate [Hz]'] = 1e9 / float(np.median(pl.intervals))
            values['starved'] = pl.counts['starved']
            values['tick source'] = self.tick_source
        for key in ('late ticks', 'clipped', 'stream stops', 'time jumps', 'velocities',
                    'accelerations', 'late velocities'):
            if self.counts[key]:
                values[key] = self.counts[key]
        return values

    @runtime.serialized
    def _publish_diag(self):
        self._update_stream()
        name = self.get_name()
        level, text = ros_io.OK, 'tracking pose_command'
        if self.setpoint is None:
            level, text = ros_io.WARN, 'no valid pose_command yet'
        elif self.stream == 'stopped':
            level, text = ros_io.WARN, 'pose_command stopped: holding the last pose'
        elif self.stamps.offset_ns is not None:
            level, text = ros_io.WARN, (f'pose_command stamps are on another clock '
                                        f'({self.stamps.offset_ns * 1e-9:.6g} s off): '
                                        'restamped on arrival')
        elif self.rejects.total:
            level, text = ros_io.WARN, (f'{self.rejects.total} rejected message(s); last '
                                        'valid setpoint held')
        values = {'setpoints': self.counts['setpoints'], 'held': self.counts['held'],
                  'rate limited': self.limiter.limited,
                  'max_leg_velocity_mps': self.params['max_leg_velocity_mps'],
                  'max_leg_acceleration_mps2': self.params['max_leg_acceleration_mps2']}
        if self.setpoint is not None:
            values['setpoint [m]'] = self.setpoint
        values.update(self._input_values())
        values.update(self.rejects.values())
        ik = ros_io.diagnostic_status(f'{name}: inverse kinematics', level, text, values)
        statuses = [ik]
        if self.params['estimate_pose']:
            fk = self.fk
            if fk is None:
                st = ros_io.diagnostic_status(f'{name}: forward kinematics', ros_io.WARN,
                                              'no leg_state yet')
            else:
                lvl = ros_io.OK if fk.converged else ros_io.ERROR
                st = ros_io.diagnostic_status(
                    f'{name}: forward kinematics', lvl, FKResult.STATUS_TEXT.get(
                        int(fk.status), str(fk.status)),
                    {'converged': bool(fk.converged), 'iterations': int(fk.iterations),
                     'residual [m]': float(fk.residual), 'condition': float(fk.condition),
                     'solves': self.counts['fk solves'],
                     'failures': self.counts['fk failures']})
            statuses.append(st)
        self.pub_diag.publish(ros_io.diagnostic_array(statuses, self._now_ns()))


def main(args=None):
    """Run the kinematics node until shutdown; exit status 2 on a bad parameter."""
    return runtime.run_node(KinematicsNode, 'kinematics_node', args)


if __name__ == '__main__':
    sys.exit(main())
