# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The plant node: a :mod:`stewart_sim.backends` backend behind ``leg_state`` / ``valve_command``.

Topics (relative names; ``msg_docs/`` has the details):

* publishes ``leg_state`` (Float64MultiArray (6, 3)), ``platform_pose`` (PoseStamped, ground
  truth of the ``sim`` backend, frame ``stewart_base``, stamped with the sample time),
  ``/clock`` (rosgraph_msgs/Clock, absolute name: remap ``/clock:=/<ns>/clock`` on every node of
  a platform to run two platforms side by side) and ``diagnostics``;
* subscribes ``valve_command`` (Float64MultiArray (6,), in [-1, 1]).

The backend ``sim`` (default) starts at the static equilibrium at home. Sample ``k`` is the
instant ``t_k = k T_s`` (integer nanoseconds ``k * round(T_s * 1e9)`` on the wire).

Modes (parameter ``mode``):

``lockstep`` (default, ``sim`` only)
    Publish ``leg_state(k)``, then ``/clock(t_k)`` and ``platform_pose(k)``; advance one period
    only after a valid ``valve_command`` has arrived, which answers sample ``k``. The command
    computed at sample ``k`` is applied over ``[t_{k+d}, t_{k+d+1})`` with
    ``d = control.delay_samples`` (the equilibrium command before the first ``d``), exactly as
    :func:`stewart_sim.closed_loop.run_closed_loop`: with the same setpoints the two produce the
    same states bit for bit. The first sample is published once a ``valve_command`` publisher
    is matched (``wait_for_controller``), ``leg_state`` and ``/clock`` have at least
    ``wait_for_subscribers`` and ``wait_for_clock_subscribers`` matched subscriptions, and
    ``start_delay_s`` more has passed.

    If no command answers within ``command_timeout_s`` (wall clock, default 1 s), the valves go
    to their safe state (spool command 0; the delay line is flushed with it), diagnostics say
    so, and the plant keeps stepping at the control rate in wall time with the safe command,
    publishing ``/clock`` and ``leg_state`` each period so a restarted controller can resume.
    The first command received in this degraded state starts a resynchronisation: the plant
    stops and waits until no command has arrived for ``resync_quiet_s`` (so answers still in
    flight to old samples are discarded), then steps once more with the safe command and
    returns to lockstep with the new sample. A run with a timeout is no longer deterministic.

``realtime``
    A steady (wall) timer at the control rate; each tick applies the latest valid command
    received since the previous tick (through the same delay line), steps, and publishes. A
    tick with no new command holds the previous one (counted as a late command); no valid
    command for ``command_timeout_s`` (default 0.05 s) gives the safe state. Tick period
    statistics (median, p99, max, missed deadlines: periods longer than 1.5 T_s) over the last
    2000 ticks, and ``missed deadlines (run)`` since the start, are on diagnostics. The timer
    starts at once, unless ``wait_for_subscribers`` or ``wait_for_clock_subscribers`` is above
    0: then it starts at the start gate of lockstep (``wait_for_controller``, both counts,
    ``start_delay_s``).

A ``valve_command`` with the wrong length or layout, a non-finite value or a value outside
[-1, 1] is rejected (counted, logged throttled, on diagnostics) and counts as no command; so is
every command while ``valve_command`` has more than one publisher (a second source: the valves
go to their safe state at once, diagnostics ERROR, until one publisher is left; lockstep then
resynchronises as after a timeout). ``joint_states`` (sensor_msgs/JointState, stamped with the
sample time) is the stamped companion of ``leg_state``: position = length, velocity, effort =
leg force ``A P_c - a P_s``. Diagnostics tell a past event from a present fault: a rejected
message or a timeout keeps the level at WARN for :data:`EVENT_HOLD_S`, then it is history
(counted in the values); a present fault (the safe state, two publishers) is ERROR.

The ``bridge`` backend: a lifecycle node (:class:`BridgePlantNode`)
-------------------------------------------------------------------

``plant_node --ros-args -p backend:=bridge -p unit_port:=5600`` builds a managed node
(``main()`` reads ``backend`` first) over the valve I/O unit (``msg_docs/valve_io_protocol.md``;
the states, limits and faults: :mod:`stewart_sim.bridge.host`):

* **configure**: connect to the unit and read sensors only (one clear error and ``FAILURE``
  when no valid sensor packet arrives within ``connect_timeout_s``);
* **activate**: engage (RESET, ENABLE, a quintic ramp from the measured rest pose to home); the
  transition returns once the platform holds home (``SUCCESS``) or the engage failed
  (``FAILURE``; valves disabled, back to inactive). ``valve_command`` takes over at the
  bumpless handover (the latest ``leg_length_setpoint`` within ``handover_tolerance_m`` of the
  measured lengths);
* **deactivate**: park (the ramp back to the rest pose of configure), then valves disabled;
* **cleanup** / **shutdown**: valves disabled, the link closed;
* the service ``~/estop`` (``std_srvs/Trigger``): the e-stop at once, in any state.

``~/estop`` and ``diagnostics`` are served from a helper node (``<name>_safety``) spun by a
thread of its own, so they answer while a transition (an engage of seconds) blocks the node's
executor. A receive thread handles each sensor packet as it arrives: it publishes
``leg_state`` (calibrated) and ``joint_states`` (stamped with the ROS time of the arrival),
runs the engage / park law and sends the commands. SIGINT / SIGTERM disable the valves at once
(no park) and exit. ``/clock`` only with ``publish_clock`` (default off: hardware runs on the
wall clock). ``autostart``: configure and activate by itself, from a thread of its own (the
engage does not hold the executor); a failure ends the process with status 1 and one line.

Start::

    python -m stewart_sim.plant_node --ros-args -p mode:=lockstep \
        --params-file config/ubc_1997.yaml
    ros2 run stewart_platform plant_node --ros-args -p max_samples:=5000
    stewart rig --port 5600 &
    ros2 run stewart_platform plant_node --ros-args -p backend:=bridge -p unit_port:=5600
    ros2 lifecycle set /plant_node configure
    ros2 lifecycle set /plant_node activate
    ros2 service call /plant_node/estop std_srvs/srv/Trigger
"""

import collections
import dataclasses
import math
import os
import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy._rclpy_pybind11 import InvalidHandle, RCLError
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.lifecycle.node import LifecycleNodeMixin
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from stewart_platform.errors import InputError, ParameterError, StewartError
from stewart_platform.ros import messages as ros_io
from stewart_platform.ros import qos, runtime
from stewart_platform.ros.params import NodeParameters
from stewart_platform.schema import Param
from stewart_sim.backends import BACKENDS, SAFE_COMMAND, leg_forces, make_backend
from stewart_sim.bridge import host as bridge
from stewart_sim.bridge.valve_process import ProcessHost
from stewart_sim.closed_loop import DelayLine

MODES = ('lockstep', 'realtime')
#: Lockstep states.
STARTING, WAITING, DEGRADED, RESYNC, DONE, FAULT = (
    'starting', 'waiting for command', 'degraded (safe command)', 'resynchronising', 'done',
    'fault')

PARAMS = (
    Param('backend', 'string', 'sim', read_only=True, choices=tuple(sorted(BACKENDS)),
              description='what drives leg_state: the simulator or a hardware bridge'),
    Param('mode', 'string', 'lockstep', read_only=True, choices=MODES,
              description='lockstep: advance only when the command of the sample arrived; '
                          'realtime: wall-clock timer at the control rate'),
    Param('legs', 'string', 'exact', read_only=True, choices=('exact', 'paper', 'none'),
              description='leg dynamics model of the sim backend'),
    Param('payload_mass_kg', 'float', 0.0, 'kg', 0.0, 1e4, read_only=True,
              description='extra mass at the platform centre of mass (sim backend)'),
    Param('command_timeout_s', 'float', None, 's', 0.0, 60.0, low_open=True,
              description='wall-clock time without a valid valve_command after which the valves '
                          'go to their safe state (spool command 0); default 1.0 in lockstep '
                          '(a loaded machine must not break determinism), 0.05 in realtime'),
    Param('wait_for_controller', 'bool', True, read_only=True,
              description='lockstep: publish the first sample only once a valve_command '
                          'publisher is matched'),
    Param('wait_for_subscribers', 'int', 0, 'subscriptions', 0, 1000, read_only=True,
              description='publish the first sample only once leg_state has at least this '
                          'many matched subscriptions (0: do not wait; > 0 gates realtime too)'),
    Param('wait_for_clock_subscribers', 'int', 0, 'subscriptions', 0, 1000,
              read_only=True,
              description='publish the first sample only once /clock has at least this many '
                          'matched subscriptions (0: do not wait; > 0 gates realtime too)'),
    Param('start_delay_s', 'float', 0.5, 's', 0.0, 60.0, read_only=True,
              description='lockstep: wall-clock settle time between the match and the first '
                          'sample (lets every node of the loop finish discovery)'),
    Param('resync_quiet_s', 'float', 0.01, 's', 0.0, 10.0, read_only=True,
              description='lockstep: command-free wall time required before resuming after a '
                          'timeout'),
    Param('linger_s', 'float', 0.0, 's', 0.0, 3600.0, read_only=True,
              description='after max_samples, stay alive this long (wall clock; SIGINT ends '
                          'it earlier): a writer that exits takes the samples its readers have '
                          'not yet taken with it, so a recorder that lags gets them all'),
    Param('max_samples', 'int', 0, 'samples', 0, 2 ** 62, read_only=True,
              description='stop after this many control periods (0: run until shut down); '
                          'main() then exits with status 0'),
    Param('publish_clock', 'bool', True, read_only=True,
              description='publish /clock (sim time t_k) before every leg_state'),
    Param('publish_pose', 'bool', True, read_only=True,
              description='publish platform_pose (ground truth) every sample'),
    Param('publish_joint_states', 'bool', True, read_only=True,
              description='publish joint_states (sensor_msgs/JointState, the stamped companion '
                          'of leg_state) every sample'),
    Param('clock_every_n', 'int', 1, 'samples', 1, 1000, read_only=True,
              description='realtime: publish /clock on every n-th sample only (fewer wake-ups '
                          'of the sim-time nodes; lockstep always publishes every sample)'),
    Param('pose_every_n', 'int', 1, 'samples', 1, 1000, read_only=True,
              description='realtime: publish platform_pose on every n-th sample only'),
    Param('tick', 'string', 'timer', read_only=True, choices=('timer', 'spin'),
              description='realtime: tick from an rclpy timer, or from the spin loop '
                          '(sleep-then-spin to the deadline, commands handled while waiting)'),
    Param('tick_spin_s', 'float', 2e-4, 's', 0.0, 1e-3, read_only=True,
              description="tick 'spin': poll (do not sleep) this long before each deadline"),
    Param('tick_gc', 'string', 'auto', read_only=True, choices=('auto', 'manual'),
              description="tick 'spin': 'manual' turns the garbage collector off while "
                          'ticking and collects its youngest generation in the slack'),
)

#: Seconds a past event (a rejected message, a timeout) keeps the diagnostics at WARN; after
#: that it is history (counted in the values), not a present fault.
EVENT_HOLD_S = 5.0


#: Default command_timeout_s per mode [s].
COMMAND_TIMEOUT_S = {'lockstep': 1.0, 'realtime': 0.05}


def _defaults(platform, values, name):
    if name == 'command_timeout_s':
        return {name: COMMAND_TIMEOUT_S[values['mode']]}
    return None


class PlantNode(Node):
    """The plant node (see the module docstring).

    :param kwargs: passed to :class:`rclpy.node.Node` (``context=``, ``parameter_overrides=``,
        ``cli_args=``, ``namespace=``).
    :raises ParameterError: on a bad parameter (named, with its range).
    """

    def __init__(self, node_name='plant_node', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = NodeParameters(self, PARAMS, _defaults)
        prm = self.params
        self.platform = prm.platform
        self.mode = prm['mode']
        self.frame_id = prm['frame_id']
        self.executor_kind = prm['executor']
        options = {opt: prm[name] for opt, name in BACKENDS[prm['backend']].OPTIONS.items()}
        try:
            self.backend = make_backend(prm['backend'], self.platform, **options)
        except StewartError as exc:
            raise ParameterError(f'parameter backend: {exc}', name='backend') from None
        if self.mode == 'lockstep' and not self.backend.simulated:
            raise ParameterError(f'parameter mode = lockstep needs a simulated backend; '
                                 f'{prm["backend"]!r} runs only in realtime', name='mode',
                                 value='lockstep', allowed='realtime')
        self.period_s = self.backend.period_s
        self.period_ns = int(round(self.period_s * 1e9))
        self.delay = int(self.platform.control.delay_samples) if self.backend.simulated else 0
        self.u0 = self.backend.reset()
        self.delay_line = DelayLine(self.delay, self.u0)
        self.k = 0
        self.state = STARTING
        self.done = False
        self.done_wall = math.inf         # monotonic time of max_samples reached
        self.max_samples = prm['max_samples']
        self._held = self.u0.copy()        # realtime: the command held when none arrives
        self._fresh = None                 # realtime: a command received since the last tick
        self._safe = False                 # valves at the safe state after a timeout
        self._last_command_wall = time.monotonic()
        self._published_wall = time.monotonic()
        self._matched_wall = None
        self._resync_pending = False
        self.counts = collections.Counter()
        self.rejects = ros_io.RejectLog(self.get_logger())
        runtime.guard_clock(self, self.rejects)
        self._foreign = 0                  # publishers on valve_command while more than one
        self._event_wall = -math.inf       # the last timeout or refusal (diagnostics)
        self._event_text = ''
        self._fault_text = ''
        self._tick_walls = collections.deque(maxlen=2000)
        # messages reused every sample
        self._state_msg = ros_io.leg_state_msg(np.zeros((6, 3)))
        self._clock_msg = ClockMsg()
        self._pose_msg = PoseStamped()
        self._joint_msg = ros_io.joint_state_msg(np.zeros((6, 3)), np.zeros(6), 0)

        self.pub_state = self.create_publisher(Float64MultiArray, 'leg_state', qos.LOOP)
        self.pub_pose = self.create_publisher(PoseStamped, 'platform_pose', qos.POSE)
        self.pub_clock = self.create_publisher(ClockMsg, '/clock', qos.CLOCK)
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        self.pub_joint = self.create_publisher(JointState, 'joint_states', qos.LOOP) \
            if prm['publish_joint_states'] else None
        self.sub_command = self.create_subscription(Float64MultiArray, 'valve_command',
                                                    self._on_command, qos.LOOP)
        # the in-process link of a composed process (link_controller): leg_state handed to the
        # controller, its valve_command taken back, without DDS in between
        self._state_sinks = []
        self._local_command = None
        self._local_wake = None
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # realtime starts at once unless a subscriber count is asked for (then it waits at the
        # same start gate as lockstep)
        self._gated = self.mode == 'lockstep' or prm['wait_for_subscribers'] > 0 or \
            prm['wait_for_clock_subscribers'] > 0
        self.spin_tick = self.mode == 'realtime' and prm['tick'] == 'spin'
        if self.spin_tick:                  # ticked by runtime.spin_node (see ticking())
            self.tick_period_s = self.period_s
            self.tick_spin_s = prm['tick_spin_s']
            self.tick_gc = prm['tick_gc']
            self.ticker = None
        self._period_hist = np.zeros(1001, dtype=np.int64)   # 10 us bins to 10 ms, run-long
        self._tick_timer = self.create_timer(self.period_s, self._on_tick, clock=steady,
                                             autostart=not self._gated and
                                             not self.spin_tick)
        self._watchdog = self.create_timer(0.005, self._on_watchdog, clock=steady)
        self._diag_timer = self.create_timer(prm['diagnostics_period_s'], self._publish_diag,
                                             clock=steady)
        if not self._gated:
            self._start_running()
        self.get_logger().info(
            f'plant_node: backend {prm["backend"]}, mode {self.mode}, T_s = {self.period_s:g} s, '
            f'delay {self.delay} sample(s), command timeout {prm["command_timeout_s"]:g} s')

    # -- publishing ---------------------------------------------------------------------------
    @property
    def t_ns(self):
        """Sim time of the current sample [ns]."""
        return self.k * self.period_ns

    def _publish_sample(self):
        """Publish leg_state(k), then /clock(t_k) and platform_pose(k).

        ``leg_state`` goes first: the controller starts on it while the rest is published (a
        publish costs about 0.1 ms here; the loop's round trip is the lockstep pace).
        """
        t_ns = self.t_ns
        y = self.backend.read_state()
        self.pub_state.publish(ros_io.leg_state_msg(y, self._state_msg))
        if self.pub_joint is not None:
            self.pub_joint.publish(ros_io.joint_state_msg(
                y, leg_forces(self.platform, y), t_ns, '', self._joint_msg))
        every = self.mode == 'lockstep' or self.k % self.params['clock_every_n'] == 0
        if self.params['publish_clock'] and every:
            ros_io.ns_to_stamp(t_ns, self._clock_msg.clock)
            self.pub_clock.publish(self._clock_msg)
        if self.params['publish_pose'] and (self.mode == 'lockstep' or
                                            self.k % self.params['pose_every_n'] == 0):
            pose = self.backend.read_pose()
            if pose is not None:
                self.pub_pose.publish(ros_io.pose_msg_from_quaternion(
                    pose[0], pose[1], t_ns, self.frame_id, self._pose_msg))
        self._published_wall = time.monotonic()
        for sink in self._state_sinks:      # composed: the controller answers in this thread
            sink(self._state_msg)

    # -- the in-process link (composed) -------------------------------------------------------
    def link_controller(self, on_state):
        """Take commands from a controller in this process directly, not over DDS.

        Each published ``leg_state`` goes to ``on_state(msg)`` as well (after the sample's
        other topics); the controller gives its ``valve_command`` back through the returned
        ``take_command(msg)``. The DDS ``valve_command`` subscription is dropped (a second
        copy of every command), but the publishers on the topic are still counted on each
        command: a foreign publisher refuses the commands and gives the safe state as before.
        Realtime: the command is the tick's fresh command at once. Lockstep: it is applied in
        the executor's next turn (a zero-period timer), so other callbacks (setpoints, timers)
        run between two samples and the chain does not recurse.

        :returns: ``take_command(msg)``, for the controller.
        """
        if self.sub_command is not None:
            self.destroy_subscription(self.sub_command)
            self.sub_command = None
        self._command_topic = self.resolve_topic_name('valve_command')
        self.link_state(on_state)
        # a zero-period timer, reset per command (the EventsExecutor has no guard conditions)
        self._local_wake = self.create_timer(0.0, self._on_local_command,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME),
                                             autostart=False)
        return self._take_local_command

    def link_state(self, on_state):
        """Hand each published ``leg_state`` to ``on_state(msg)`` too, in the tick's thread and
        in the order linked (a kinematics node in this process after the controller).
        """
        self._state_sinks.append(on_state)

    def _take_local_command(self, msg):
        if self.mode == 'realtime':
            self._on_command(msg)
            return
        # lockstep: a copy (the controller reuses its message), applied in the next turn
        self._local_command = Float64MultiArray(layout=msg.layout, data=msg.data)
        self._local_wake.reset()

    def _on_local_command(self):
        self._local_wake.cancel()
        msg, self._local_command = self._local_command, None
        if msg is not None:
            self._on_command(msg)

    def _command_publishers(self):
        """Publishers on ``valve_command`` (the in-process controller's included)."""
        if self.sub_command is not None:
            return self.sub_command.get_publisher_count()
        return self.count_publishers(self._command_topic)

    def _advance(self, u_k):
        """Apply the delayed command, step one period, publish the next sample (or finish)."""
        u_apply = self.delay_line.push(u_k)
        try:
            self.backend.apply_command(u_apply)
            self.backend.step()
        except (StewartError, ArithmeticError, ValueError) as exc:
            self._fault(f'the backend failed at sample {self.k}: {exc}')
            return
        self.k += 1
        self.counts['steps'] += 1
        if self.max_samples and self.k >= self.max_samples:
            self.state = DONE
            self.done = True
            self.done_wall = time.monotonic()
            self._tick_timer.cancel()
            self.get_logger().info(f'plant_node: {self.k} samples done')
            self._publish_diag()                # the final counts
            return
        self._publish_sample()

    def _fault(self, text):
        self.state = FAULT
        self._fault_text = text
        self._tick_timer.cancel()
        try:
            self.backend.apply_command(SAFE_COMMAND)
        except StewartError:
            pass
        self.get_logger().error(f'plant_node: {text}; stopped with the valves at null')

    # -- commands -----------------------------------------------------------------------------
    def _on_command(self, msg):
        try:
            u = ros_io.read_leg_vector(msg)
            if np.any(np.abs(u) > 1.0):
                raise ros_io.MessageError(f'command {u.tolist()} outside [-1, 1]', 'range')
            self._check_publishers()
        except ros_io.MessageError as exc:
            self.rejects.reject('valve_command', exc)
            return
        now = time.monotonic()
        self._last_command_wall = now
        self.counts['commands'] += 1
        if self.mode == 'realtime':
            self._fresh = u
            return
        if self.state == WAITING:
            self._advance(u)
        elif self.state in (DEGRADED, RESYNC):
            self._resync_pending = True
        else:
            self.counts['unexpected commands'] += 1

    def _check_publishers(self):
        """More than one publisher on valve_command: refuse, go to the safe state, say so."""
        n = self._command_publishers()
        if n <= 1:
            if self._foreign:
                self._foreign = 0
                self.get_logger().info('plant_node: one valve_command publisher again')
            return
        if not self._foreign:
            self.counts['foreign publishers'] += 1
            why = f'{n} publishers on valve_command (commands refused)'
            if self.mode == 'lockstep' and self.state == WAITING:
                self._enter_safe(why, 'refusals')
                self.state = DEGRADED
                self._resync_pending = False
                self._tick_timer.reset()
            elif not self._safe and self.state not in (DONE, FAULT, STARTING):
                self._enter_safe(why, 'refusals')
        self._foreign = n
        raise ros_io.MessageError(f'{n} publishers on valve_command', 'publishers')

    def _enter_safe(self, why, count='timeouts'):
        self._event_wall = time.monotonic()
        self._event_text = why
        self._safe = True
        self.delay_line.fill(SAFE_COMMAND)
        self._held = SAFE_COMMAND.copy()
        self.counts[count] += 1
        self.get_logger().error(f'plant_node: {why}; valves at their safe state (spool '
                                'command 0)')

    def _start_running(self):
        """Realtime: start the tick timer (or the spin loop's ticks) with sample 0."""
        self.state = 'running'
        self._last_command_wall = time.monotonic()
        self._publish_sample()
        if not self.spin_tick:
            self._tick_timer.reset()

    def ticking(self):
        """Whether the spin loop ticks this node now (realtime, ``tick: spin``, running)."""
        return self.spin_tick and self.state == 'running'

    def realtime_tick(self, now):
        """One realtime tick at monotonic ``now`` [s] (the spin loop's deadline)."""
        self._on_tick(now)

    def _on_watchdog(self):
        now = time.monotonic()
        timeout = self.params['command_timeout_s']
        if self.state == STARTING:
            if not self._start_matched():
                self._matched_wall = None
                return
            if self._matched_wall is None:
                self._matched_wall = now
            if now - self._matched_wall >= self.params['start_delay_s']:
                if self.mode == 'realtime':
                    self._start_running()
                    return
                self.state = WAITING
                self._publish_sample()
        if self.mode != 'lockstep':
            return
        if self.state == WAITING and now - self._published_wall > timeout:
            self._enter_safe(f'no valve_command for sample {self.k} within {timeout:g} s')
            self.state = DEGRADED
            self._resync_pending = False
            self._tick_timer.reset()

    def _start_matched(self):
        """Lockstep start: every endpoint the parameters ask for is matched."""
        prm = self.params
        if prm['wait_for_controller'] and self._command_publishers() == 0:
            return False
        if self.pub_state.get_subscription_count() + len(self._state_sinks) < \
                prm['wait_for_subscribers']:
            return False
        return self.pub_clock.get_subscription_count() >= prm['wait_for_clock_subscribers']

    def _on_tick(self, now=None):
        now = time.monotonic() if now is None else now
        if self.state in (DONE, FAULT):
            return
        if self.mode == 'realtime':
            if self._tick_walls:
                dt = now - self._tick_walls[-1]
                if dt > 1.5 * self.period_s:
                    self.counts['missed deadlines (run)'] += 1
                self._period_hist[min(int(dt * 1e5), 1000)] += 1
            self._tick_walls.append(now)
            if self._fresh is not None:
                self._held, self._fresh = self._fresh, None
                if self._safe:
                    self._safe = False
                    self.get_logger().info('plant_node: valve commands again')
            else:
                self.counts['late commands'] += 1
            if not self._safe and now - self._last_command_wall > \
                    self.params['command_timeout_s']:
                self._enter_safe(f'no valve_command for {self.params["command_timeout_s"]:g} s')
            self._advance(self._held)
            return
        # lockstep, degraded: keep stepping with the safe command, then resynchronise
        if self.state == DEGRADED:
            if self._resync_pending:
                self.state = RESYNC
            else:
                self._advance(SAFE_COMMAND)
        elif self.state == RESYNC:
            if now - self._last_command_wall >= self.params['resync_quiet_s']:
                self._tick_timer.cancel()
                self._safe = False
                self._resync_pending = False
                self.state = WAITING
                self.get_logger().info(f'plant_node: controller back, lockstep resumes at '
                                       f'sample {self.k + 1}')
                self._advance(SAFE_COMMAND)
        else:
            self._tick_timer.cancel()

    # -- diagnostics --------------------------------------------------------------------------
    def period_statistics(self):
        """Realtime tick periods: median, p99, max and missed deadlines (periods > 1.5 T_s) over
        the last 2000 ticks, and the p99 over the whole run (10 us bins) [s].
        """
        if len(self._tick_walls) < 3:
            return {}
        dt = np.diff(np.asarray(self._tick_walls))
        out = {'period median [s]': float(np.median(dt)),
               'period p99 [s]': float(np.percentile(dt, 99)),
               'period max [s]': float(dt.max()),
               'missed deadlines': int(np.count_nonzero(dt > 1.5 * self.period_s))}
        total = int(self._period_hist.sum())
        if total:
            cum = np.cumsum(self._period_hist)
            out['period p99 (run) [s]'] = float(np.searchsorted(cum, 0.99 * total) + 1) * 1e-5
            out['tick periods (run)'] = total
        return out

    def _publish_diag(self):
        level, text = ros_io.OK, self.state
        if self.state == STARTING:
            level, text = ros_io.WARN, 'waiting for a valve_command publisher'
        elif self.state in (DEGRADED, RESYNC) or self._safe:
            level, text = ros_io.ERROR, f'{self.state}: valves at their safe state'
        elif self.state == FAULT:
            level, text = ros_io.ERROR, self._fault_text
        elif self.rejects.recent(EVENT_HOLD_S):
            level, text = ros_io.WARN, (f'{self.state}; {self.rejects.total} rejected '
                                        f'command(s), the last '
                                        f'{time.monotonic() - self.rejects.last_wall:.1f} s ago')
        elif time.monotonic() - self._event_wall < EVENT_HOLD_S:
            level, text = ros_io.WARN, (f'{self.state}; {self._event_text} '
                                        f'{time.monotonic() - self._event_wall:.1f} s ago')
        if self._foreign:
            level, text = ros_io.ERROR, (f'{self._foreign} publishers on valve_command: '
                                         'commands refused, valves at their safe state')
        values = {'mode': self.mode, 'backend': self.params['backend'], 'sample': self.k,
                  'sim time [s]': self.t_ns * 1e-9, 'delay [samples]': self.delay,
                  'safe state': self._safe}
        values.update(dict(self.counts))
        if self.mode == 'realtime':
            values.update(self.period_statistics())
        values.update(self.rejects.values())
        status = ros_io.diagnostic_status(f'{self.get_name()}: plant', level, text, values,
                                          hardware_id=self.params['backend'])
        self.pub_diag.publish(ros_io.diagnostic_array([status],
                                                      self.get_clock().now().nanoseconds))


# == the bridge backend: a lifecycle node ===================================================

#: Samples the bridge node queues for its publisher thread (a second at 1 kHz); beyond them the
#: oldest is dropped and counted (``unpublished samples``).
OUTBOX_SAMPLES = 1000

#: Parameters of the bridge backend (besides the plant's ``backend``, ``mode``,
#: ``command_timeout_s``, ``max_samples``, ``linger_s``, ``publish_clock``).
BRIDGE_PARAMS = (
    Param('unit_address', 'string', '127.0.0.1', read_only=True,
          description='host name or IPv4 address of the valve I/O unit'),
    Param('unit_port', 'int', 0, 'port', 0, 65535, read_only=True,
          description='UDP port of the valve I/O unit (required: 1..65535)'),
    Param('sensor_timeout_s', 'float', 0.02, 's', 1e-3, 10.0, read_only=True,
          description='no valid sensor packet for this long while the valves are enabled: '
                      'the safe state'),
    Param('connect_timeout_s', 'float', 2.0, 's', 0.01, 60.0, read_only=True,
          description='configure: wait this long for the first valid sensor packet'),
    Param('stroke_margin_m', 'float', 0.02, 'm', 0.0, 0.2, read_only=True,
          description='soft limits: within this of an end of the stroke, commands towards it '
                      'are set to 0'),
    Param('stroke_tolerance_m', 'float', 0.005, 'm', 0.0, 0.1, read_only=True,
          description='a length reading beyond the stroke by more than this is a sensor fault'),
    Param('pressure_min_pa', 'float', 0.0, 'Pa', -1e8, 1e8, read_only=True,
          description='blind-end pressure readings below this are a fault (safe state)'),
    Param('pressure_max_pa', 'float', None, 'Pa', 0.0, 1e9, low_open=True, read_only=True,
          description='blind-end pressure readings above this are a fault; default 1.1 x the '
                      'supply pressure'),
    Param('supply_min_fraction', 'float', 0.8, '-', 0.0, 1.0, read_only=True,
          description='supply pressure below this x nominal: the safe state'),
    Param('spool_slew_per_s', 'float', 200.0, '1/s', 1.0, 1e6, read_only=True,
          description='largest change of a spool command per second (full scale = 1)'),
    Param('engage_speed_mps', 'float', 0.05, 'm/s', 1e-3, 1.0, read_only=True,
          description='largest leg speed of the engage and park ramps'),
    Param('engage_tolerance_m', 'float', 0.005, 'm', 1e-4, 0.1, read_only=True,
          description='the engage ends when every leg is this close to its end pose'),
    Param('settle_timeout_s', 'float', 2.0, 's', 0.0, 60.0, read_only=True,
          description='an engage or park not within engage_tolerance_m this long after its '
                      'ramp ends gives the safe state'),
    Param('handover', 'string', 'setpoint', read_only=True, choices=('setpoint', 'immediate'),
          description='setpoint: the external valve_command takes over only while the latest '
                      'leg_length_setpoint is within handover_tolerance_m of the measured '
                      'lengths (bumpless); immediate: the first command takes over'),
    Param('handover_tolerance_m', 'float', 0.005, 'm', 1e-4, 0.1, read_only=True,
          description='largest |setpoint - length| of any leg for the handover'),
    Param('stuck_timeout_s', 'float', 0.5, 's', 0.0, 60.0, read_only=True,
          description='a sensor reading unchanged this long is a fault (0: off; needs sensor '
                      'noise of about one converter step)'),
    Param('velocity_filter_s', 'float', 0.005, 's', 0.0, 1.0, read_only=True,
          description='time constant of the leg velocity estimate (differentiated lengths)'),
    Param('realtime_priority', 'int', 0, '-', 0, 99, read_only=True,
          description='SCHED_FIFO priority of the receive thread (0: off)'),
    Param('realtime_cpus', 'string', '', read_only=True, allow_empty=True, integer_text=True,
          description='CPUs the receive thread may run on, a list such as 1 or 0,2-3 (empty: '
                      'those of the process); with the other processes kept off them, the '
                      'valve loop has a CPU of its own'),
    Param('autostart', 'bool', False, read_only=True,
          description='configure and activate without a lifecycle manager'),
    Param('publish_every_n', 'int', 1, 'samples', 1, 1000, read_only=True,
          description='publish leg_state and joint_states of every n-th sample only, and '
                      'every n-th valve_command and leg_length_setpoint of the nodes composed '
                      'with it; the loop itself runs at every sample'),
)


def _bridge_plant_params():
    """The plant parameters that apply to the bridge, with its defaults.

    ``command_timeout_s`` is read-only here: the host copies it at start-up
    (:class:`~stewart_sim.bridge.host.BridgeSettings`), so a run-time change would be accepted
    and never applied.
    """
    keep = ('backend', 'mode', 'command_timeout_s', 'max_samples', 'linger_s', 'publish_clock',
            'publish_joint_states')
    defaults = {'mode': 'realtime', 'publish_clock': False, 'command_timeout_s': 0.05}
    return tuple(dataclasses.replace(p, default=defaults[p.name],
                                     read_only=p.read_only or p.name == 'command_timeout_s')
                 if p.name in defaults else p for p in PARAMS if p.name in keep)


def _bridge_defaults(platform, values, name):
    if name == 'pressure_max_pa':
        return {name: 1.1 * platform.actuator.supply_pressure}
    return None


def bridge_settings(params):
    """The :class:`~stewart_sim.bridge.host.BridgeSettings` of the node's parameters.

    :raises ParameterError: ``unit_port`` not set.
    """
    port = params['unit_port']
    if port == 0:
        raise ParameterError('parameter unit_port = 0: set the UDP port of the valve I/O unit; '
                             'allowed [1, 65535]', name='unit_port', value=0,
                             allowed='[1, 65535]')
    return bridge.BridgeSettings(
        unit=(params['unit_address'], port), sensor_timeout_s=params['sensor_timeout_s'],
        connect_timeout_s=params['connect_timeout_s'],
        command_timeout_s=params['command_timeout_s'],
        stroke_margin_m=params['stroke_margin_m'],
        stroke_tolerance_m=params['stroke_tolerance_m'],
        pressure_min_pa=params['pressure_min_pa'], pressure_max_pa=params['pressure_max_pa'],
        supply_min_fraction=params['supply_min_fraction'],
        slew_per_s=params['spool_slew_per_s'], engage_speed_mps=params['engage_speed_mps'],
        engage_tolerance_m=params['engage_tolerance_m'],
        settle_timeout_s=params['settle_timeout_s'], handover=params['handover'],
        handover_tolerance_m=params['handover_tolerance_m'],
        stuck_timeout_s=params['stuck_timeout_s'],
        velocity_filter_s=params['velocity_filter_s'],
        realtime_priority=params['realtime_priority'],
        realtime_cpus=_realtime_cpus(params['realtime_cpus']))


def _realtime_cpus(text):
    """The CPU tuple of the ``realtime_cpus`` parameter (``()``: unchanged).

    :raises ParameterError: naming the value and the CPUs allowed.
    """
    from stewart_platform.realtime import cpu_text, parse_cpus
    if not text.strip():
        return ()
    try:
        return parse_cpus(text)
    except ValueError as exc:
        raise ParameterError(f'parameter realtime_cpus: {exc}', name='realtime_cpus',
                             value=text,
                             allowed=f'CPUs {cpu_text(os.sched_getaffinity(0))}') from None


class BridgePlantNode(LifecycleNode):
    """The plant node with the ``bridge`` backend (see the module docstring).

    :param kwargs: passed to :class:`rclpy.lifecycle.LifecycleNode`.
    :raises ParameterError: on a bad parameter (named, with its range).
    """

    def __init__(self, node_name='plant_node', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = NodeParameters(self, _bridge_plant_params() + BRIDGE_PARAMS,
                                     _bridge_defaults)
        prm = self.params
        if prm['backend'] != 'bridge':
            raise ParameterError(f'parameter backend = {prm["backend"]!r}: this node is the '
                                 'bridge; allowed bridge', name='backend')
        if prm['mode'] != 'realtime':
            raise ParameterError(f'parameter mode = {prm["mode"]} needs a simulated backend; '
                                 "'bridge' runs only in realtime; allowed realtime",
                                 name='mode', value=prm['mode'], allowed='realtime')
        self.platform = prm.platform
        self.mode = 'realtime'
        self.executor_kind = prm['executor']
        self.frame_id = prm['frame_id']
        self.settings = bridge_settings(prm)
        try:
            self.settings.check(self.platform)
        except InputError as exc:
            raise ParameterError(f'parameter {exc}', name='bridge') from None
        self.host = None
        self.done = False
        self.failed = ''                       # autostart: the failure ending the process
        self.counts = {'commands': 0, 'setpoints': 0, 'foreign publishers': 0}
        self.rejects = ros_io.RejectLog(self.get_logger())
        runtime.guard_clock(self, self.rejects)
        self._foreign = 0
        self._tick_walls = collections.deque(maxlen=2000)
        self._state_msg = ros_io.leg_state_msg(np.zeros((6, 3)))
        self._joint_msg = ros_io.joint_state_msg(np.zeros((6, 3)), np.zeros(6), 0)
        self._clock_msg = ClockMsg()
        self.pub_state = self.create_publisher(Float64MultiArray, 'leg_state', qos.LOOP)
        self.pub_joint = self.create_publisher(JointState, 'joint_states', qos.LOOP) \
            if prm['publish_joint_states'] else None
        self.pub_clock = self.create_publisher(ClockMsg, '/clock', qos.CLOCK) \
            if prm['publish_clock'] else None
        self.sub_command = self.create_subscription(Float64MultiArray, 'valve_command',
                                                    self._on_command, qos.LOOP)
        self._command_topic = self.resolve_topic_name('valve_command')
        # the in-process link of a composed process (link_controller): each sample handed to
        # the controller in the receive thread, its command taken back there
        self._state_sinks = []
        self._link_msg = ros_io.leg_state_msg(np.zeros((6, 3)))
        # composed with the valve loop in a process of its own (link_valve_process)
        self._valve_controller = None
        self._command_out = None
        self._poller = None
        self.sub_setpoint = self.create_subscription(Float64MultiArray, 'leg_length_setpoint',
                                                     self._on_setpoint, qos.LOOP)
        # the safety helper: e-stop and diagnostics on a thread of their own
        self.safety = Node(f'{self.get_name()}_safety', namespace=self.get_namespace(),
                           context=self.context, start_parameter_services=False)
        self.pub_diag = self.safety.create_publisher(DiagnosticArray, 'diagnostics',
                                                     qos.DIAGNOSTICS)
        self.safety.create_service(Trigger, f'{self.get_name()}/estop', self._on_estop)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.safety.create_timer(prm['diagnostics_period_s'], self._publish_diag, clock=steady)
        self.safety.create_timer(0.02, self._watch_publishers, clock=steady)
        self._safety_exe = SingleThreadedExecutor(context=self.context)
        self._safety_exe.add_node(self.safety)
        self._safety_run = True
        self._safety_thread = threading.Thread(target=self._spin_safety, name='bridge-safety',
                                               daemon=True)
        self._safety_thread.start()
        # the samples are published from a thread of their own, never from the receive
        # thread: a DDS write can block (measured: 335 ms for one leg_state with a slow reader
        # in the graph), and the receive thread is the valve loop (the unit's watchdog tripped
        # during the engage)
        self._outbox = collections.deque(maxlen=OUTBOX_SAMPLES)
        self._later = collections.deque(maxlen=OUTBOX_SAMPLES)    # (publisher, msg)
        self._every_n = prm['publish_every_n']
        self._n_seen = collections.Counter()     # per stream: samples, publishers (every_n)
        self._outbox_ready = threading.Event()
        self._outbox_run = True
        self.counts['unpublished samples'] = 0
        self._outbox_thread = threading.Thread(target=self._publish_samples, name='bridge-pub',
                                               daemon=True)
        self._outbox_thread.start()
        # the receive thread must get the GIL within a fraction of a period, not after the
        # default 5 ms switch interval of a thread that computes
        sys.setswitchinterval(min(sys.getswitchinterval(), 2e-4))
        self._closing = False
        self._autostart_thread = None
        if prm['autostart']:
            self._autostart = self.create_timer(0.0, self._on_autostart, clock=steady)
        self.get_logger().info(
            f'plant_node: backend bridge to {self.settings.unit[0]}:{self.settings.unit[1]}, '
            f'unconfigured (lifecycle: configure, activate)')

    # -- the safety thread ---------------------------------------------------------------------
    def _spin_safety(self):
        while self._safety_run and self.context.ok():
            try:
                self._safety_exe.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - a shutdown race; the loop's condition ends it
                time.sleep(0.01)

    def _on_estop(self, request, response):
        if self.host is None:
            response.success, response.message = False, 'not configured: no valves to stop'
            return response
        ok, text = self.host.estop('e-stop service')
        response.success, response.message = ok, text
        self.get_logger().error(f'plant_node: {text}')
        return response

    def _watch_publishers(self):
        """More than one publisher on valve_command: refused, the safe state, said so."""
        n = self.sub_command.get_publisher_count() if self.sub_command is not None else \
            self.count_publishers(self._command_topic)
        if n > 1 and not self._foreign:
            self.counts['foreign publishers'] += 1
            self.get_logger().error(f'plant_node: {n} publishers on valve_command; commands '
                                    'refused')
            if self.host is not None:
                self.host.go_safe(f'{n} publishers on valve_command')
        self._foreign = n if n > 1 else 0

    # -- lifecycle -----------------------------------------------------------------------------
    def _log(self, level, text):
        # one call site per severity: rclpy's logger refuses a severity change at one site
        log = self.get_logger()
        if level == 'error':
            log.error(f'plant_node: {text}')
        elif level == 'warn':
            log.warning(f'plant_node: {text}')
        else:
            log.info(f'plant_node: {text}')

    def _LifecycleNodeMixin__on_change_state(self, request, response):  # noqa: N802
        """The ``change_state`` service: a transition not available in the current state is
        refused (``success = False``, one warning) instead of raising out of the executor (as
        rclpy's own handler does, which would end the node).
        """
        try:
            return LifecycleNodeMixin._LifecycleNodeMixin__on_change_state(self, request,
                                                                           response)
        except RCLError:
            state = self._state_machine.current_state[1]
            self.get_logger().warning(
                f'plant_node: transition {request.transition.id} '
                f'{request.transition.label!r} is not available in state {state}; refused')
            response.success = False
            return response

    def on_configure(self, state):
        """Connect to the unit and read sensors only."""
        try:
            if self._valve_controller is not None:
                self.host = ProcessHost(self.platform, self.settings,
                                        self._valve_controller.core.values, self._on_sample,
                                        self._log)
                self._start_polling(self.host)
            else:
                self.host = bridge.BridgeHost(self.platform, self.settings, self._on_sample,
                                              self._log)
            self.host.configure()
        except bridge.BridgeError as exc:
            self._close_host()
            self.failed = f'configure failed: {exc}'
            self.get_logger().error(f'plant_node: configure failed: {exc}')
            return TransitionCallbackReturn.FAILURE
        self.failed = ''
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state):
        """Engage: the ramp from the measured rest pose to home (blocks until done)."""
        with runtime.interruptible():          # a Ctrl-C ends the engage at once
            ok, text = self.host.activate()
        if not ok:
            self.failed = f'activate failed: {text}'
            self.get_logger().error(f'plant_node: activate failed: {text}')
            self.host.deactivate()
            return TransitionCallbackReturn.FAILURE
        self.failed = ''
        self.get_logger().info(f'plant_node: {text}')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state):
        """Park, then the valves disabled."""
        with runtime.interruptible():
            ok, text = self.host.deactivate()
        if ok:
            self.get_logger().info(f'plant_node: {text}')
        else:
            self.get_logger().error(f'plant_node: {text}')
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state):
        """Valves disabled, link closed."""
        self._close_host()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state):
        """Valves disabled at once, link closed."""
        self._close_host()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state):
        """A transition raised: valves disabled at once."""
        self._close_host()
        return TransitionCallbackReturn.SUCCESS

    def _close_host(self):
        host, self.host = self.host, None
        if host is not None:
            host.close()
        poller, self._poller = self._poller, None
        if poller is not None and poller is not threading.current_thread():
            poller.join(timeout=1.0)

    def _start_polling(self, host):
        self._poller = threading.Thread(target=self._poll_samples, args=(host,),
                                        name='bridge-poll', daemon=True)
        self._poller.start()

    def _poll_samples(self, host):
        """The valve-loop process's samples (its ring) to the publisher thread and the linked
        nodes (a kinematics node's setpoint tick), at the loop rate; its end said once (the
        unit's watchdog and the closed socket have disabled the valves).
        """
        period = self.platform.control.sample_period
        while self.host is host and not self._closing:
            try:
                host.poll()
            except Exception as exc:  # noqa: BLE001 - a linked node's bug: one line, safe
                host.go_safe(f'a node linked in this process failed: {exc!r}')
            if not host.alive:
                if self.host is host and not self._closing:
                    self.failed = host.ended or 'the valve-loop process ended'
                    self.get_logger().error(f'plant_node: {self.failed}; the valves are '
                                            "off (the unit's watchdog)")
                    if self.params['autostart']:
                        self.done = True            # the process ends, status 1
                return
            time.sleep(period)

    def _on_autostart(self):
        """Configure and activate by itself, in a thread of its own: the engage (seconds) must
        not hold the executor, which serves this node's inputs and, in a composed process, the
        controller's and the kinematics node's (their poses and setpoints) meanwhile.
        """
        self._autostart.cancel()
        self._autostart_thread = threading.Thread(target=self._run_autostart,
                                                  name='bridge-autostart', daemon=True)
        self._autostart_thread.start()

    def _run_autostart(self):
        try:
            self.trigger_configure()
            if self.host is None:
                self.done = True
                return
            self.trigger_activate()
        except RCLError as exc:              # a transition not available (a manager was first)
            self.get_logger().warning(f'plant_node: autostart: {exc}')
            return
        except KeyboardInterrupt:            # the stop of the process, during the engage
            return
        except Exception as exc:  # noqa: BLE001 - one line and status 1, never a traceback
            if not self._closing:
                self.failed = f'autostart failed: {exc!r}'
                self.done = True
            return
        if self.host is None or self.host.state not in (bridge.HOLDING, bridge.ACTIVE):
            self.done = True

    def destroy_node(self):
        """Valves disabled, the link closed, the helpers stopped, the node destroyed."""
        self._closing = True
        self._close_host()
        self._safety_run = self._outbox_run = False
        self._outbox_ready.set()
        for thread in (self._safety_thread, self._outbox_thread, self._autostart_thread):
            if thread is None:
                continue
            if thread.is_alive():
                thread.join(timeout=1.0)
        self._safety_exe.remove_node(self.safety)
        self._safety_exe.shutdown(timeout_sec=0.5)
        self.safety.destroy_node()
        return super().destroy_node()

    # -- the in-process link (composed) -------------------------------------------------------
    def link_controller(self, on_state):
        """Take commands from a controller in this process directly, not over DDS.

        Each sensor sample goes to ``on_state(msg)`` (a ``leg_state`` message) in the receive
        thread, right after the unit's packet: the controller computes its command there and
        gives it back through the returned ``take_command(msg)``, which checks it as a DDS
        ``valve_command`` and sends it to the unit at once, so the command of sample k leaves
        before sample k + 1 arrives, with no process to wake and no DDS in between. The DDS
        ``valve_command`` subscription is dropped (a second copy of every command); the
        publishers on the topic are still watched: a foreign one refuses the commands and
        gives the safe state as before. ``leg_state`` and ``joint_states`` are still published
        for the graph (by the publisher thread; the controller's ``valve_command`` too, through
        :meth:`publish_later`).

        :returns: ``take_command(msg)``, for the controller.
        """
        if self.sub_command is not None:
            self.destroy_subscription(self.sub_command)
            self.sub_command = None
        self.link_state(on_state)
        return self._on_command

    def link_valve_process(self, controller):
        """Run the valve loop in a process of its own with ``controller``'s law
        (:class:`stewart_sim.bridge.valve_process.ProcessHost`; the controller node's
        :meth:`~stewart_control.controller_node.ControllerNode.link_valve_process`): the host
        and the controller's core answer each sensor packet there; this node keeps the
        lifecycle, the topics and the diagnostics, and hands the loop's samples to the linked
        nodes (:meth:`link_state`) from a thread that polls them. The DDS ``valve_command`` and
        ``leg_length_setpoint`` subscriptions are dropped (the controller gives the setpoints
        through :meth:`valve_setpoint`); the ``valve_command`` publishers are still watched.
        """
        for sub in ('sub_command', 'sub_setpoint'):
            if getattr(self, sub) is not None:
                self.destroy_subscription(getattr(self, sub))
                setattr(self, sub, None)
        self._valve_controller = controller

    def take_loop_commands(self, publish_command):
        """``publish_command(u)`` gets the command the valve loop sent with each sample."""
        self._command_out = publish_command

    def valve_setpoint(self, lengths):
        """A checked setpoint (6,) [m] for the valve loop's controller and the handover."""
        host = self.host
        if host is not None:
            host.on_setpoint(lengths)

    def link_state(self, on_state):
        """Hand each sample to ``on_state(msg)`` (a ``leg_state`` message) in the receive
        thread too, in the order linked (a kinematics node in this process after the
        controller).
        """
        self._state_sinks.append(on_state)

    def link_kinematics(self):
        """Take setpoints (for the handover) from a kinematics node in this process directly:
        the DDS ``leg_length_setpoint`` subscription is dropped.

        :returns: ``take_setpoint(msg)``, for the kinematics node.
        """
        if self.sub_setpoint is not None:
            self.destroy_subscription(self.sub_setpoint)
            self.sub_setpoint = None
        return self._on_setpoint

    def publish_later(self, publisher, msg, loop_rate=True):
        """Publish ``msg`` on ``publisher`` from the publisher thread (never in the receive
        thread, which is the valve loop); the oldest waiting message goes if the queue is full
        (counted in ``unpublished samples``). ``msg``: the message, or a function without
        arguments that makes it, called in the publisher thread only for what is published.
        ``loop_rate``: a topic at the loop rate, of which ``publish_every_n`` = n publishes
        every n-th message only (the first, then every n-th).
        """
        if loop_rate and self._every_n > 1:
            seen = self._n_seen[id(publisher)]
            self._n_seen[id(publisher)] = seen + 1
            if seen % self._every_n:
                return
        if len(self._later) == self._later.maxlen:
            self.counts['unpublished samples'] += 1
        self._later.append((publisher, msg))
        self._outbox_ready.set()

    # -- data ------------------------------------------------------------------------------
    def _on_sample(self, sample):
        """A sensor packet (receive thread): handed to a linked controller (its command sent
        at once), queued for the publisher thread (never published here, see
        ``_publish_samples``); the oldest queued sample goes if the queue is full.
        """
        seen = self._n_seen['samples']
        self._n_seen['samples'] = seen + 1
        if not seen % self._every_n:
            if len(self._outbox) == self._outbox.maxlen:
                self.counts['unpublished samples'] += 1
            self._outbox.append((sample, self.get_clock().now().nanoseconds))
        host = self.host
        if self._command_out is not None:
            self._command_out(sample.command)
        if self._state_sinks:
            msg = ros_io.leg_state_msg(sample.leg_state, self._link_msg)  # once for every sink
            for sink in self._state_sinks:
                try:
                    sink(msg)
                except Exception as exc:  # noqa: BLE001 - the valve loop outlives a node's bug
                    if host is not None:
                        host.go_safe(f'a node linked in this process failed: {exc!r}')
        self._outbox_ready.set()        # after the command: the publisher waits for the GIL
        self._tick_walls.append(sample.wall)
        max_samples = self.params['max_samples']
        if max_samples and host is not None and host.counts['samples'] >= max_samples:
            self.done = True

    def _publish_samples(self):
        """The publisher thread: leg_state, joint_states (and /clock) of each queued sample,
        and the messages of :meth:`publish_later`.
        """
        outbox, later = self._outbox, self._later
        while self._outbox_run:
            self._outbox_ready.wait(0.1)
            self._outbox_ready.clear()
            while (outbox or later) and self._outbox_run:
                try:
                    while later:
                        publisher, msg = later.popleft()
                        publisher.publish(msg() if callable(msg) else msg)
                    if not outbox:
                        continue
                    sample, stamp = outbox.popleft()
                    y = sample.leg_state
                    self.pub_state.publish(ros_io.leg_state_msg(y, self._state_msg))
                    if self.pub_joint is not None:
                        forces = leg_forces(self.platform, y, sample.supply)
                        self.pub_joint.publish(ros_io.joint_state_msg(y, forces, stamp, '',
                                                                      self._joint_msg))
                    if self.pub_clock is not None:
                        ros_io.ns_to_stamp(sample.stamp_ns, self._clock_msg.clock)
                        self.pub_clock.publish(self._clock_msg)
                except InvalidHandle:
                    return      # shutting down: a publisher (the linked controller's) is gone
                except RCLError:
                    if self.context.ok():
                        raise
                    return                           # shutting down: the context is gone

    def _on_setpoint(self, msg):
        try:
            sp = ros_io.read_leg_vector(msg)
        except ros_io.MessageError as exc:
            self.rejects.reject('leg_length_setpoint', exc)
            return
        self.counts['setpoints'] += 1
        host = self.host
        if host is not None:
            host.on_setpoint(sp)

    def _on_command(self, msg):
        try:
            u = ros_io.read_leg_vector(msg)
            if np.any(np.abs(u) > 1.0):
                raise ros_io.MessageError(f'command {u.tolist()} outside [-1, 1]', 'range')
            if self._foreign:
                raise ros_io.MessageError(f'{self._foreign} publishers on valve_command',
                                          'publishers')
        except ros_io.MessageError as exc:
            self.rejects.reject('valve_command', exc)
            return
        self.counts['commands'] += 1
        host = self.host
        if host is not None:
            host.on_command(u)

    # -- diagnostics ------------------------------------------------------------------------
    def _publish_diag(self):
        host = self.host
        now = time.monotonic()
        values = {'backend': 'bridge', 'mode': self.mode,
                  'lifecycle': self._state_machine.current_state[1]}
        if host is None:
            level, text = ros_io.WARN, 'unconfigured: valves disabled (lifecycle: configure)'
            if self.failed:
                level, text = ros_io.ERROR, self.failed
        else:
            st = host.status()
            values.update(st)
            state = st['bridge state']
            level, text = ros_io.OK, state
            if state in (bridge.SAFE, bridge.ESTOP):
                level, text = ros_io.ERROR, f'{state}: valves disabled: {st["reason"]}'
            elif state == bridge.INACTIVE:
                text = 'inactive: valves disabled, reading sensors (lifecycle: activate)'
                if self.failed:
                    level, text = ros_io.ERROR, f'inactive: {self.failed}'
                elif st.get('sensor age [s]', math.inf) > 5 * self.settings.sensor_timeout_s:
                    level, text = ros_io.WARN, 'inactive: no fresh sensor packet from the unit'
                elif st['sensor faults'] != 'none':
                    level, text = ros_io.WARN, f'inactive: sensor fault: {st["sensor faults"]}'
            elif state == bridge.HOLDING:
                text = f'holding home; handover waits: {st["handover"]}'
            loss = host.loss_rate(now)
            values['sensor packets lost (last 1 s)'] = loss
            if level == ros_io.OK and loss >= 0.05:
                level, text = ros_io.WARN, (f'{state}; {100 * loss:.0f} % of the sensor '
                                            'packets lost in the last second')
        if self._foreign:
            level, text = ros_io.ERROR, (f'{self._foreign} publishers on valve_command: '
                                         'commands refused')
        if level == ros_io.OK and self.rejects.recent(EVENT_HOLD_S, now):
            level, text = ros_io.WARN, (f'{text}; {self.rejects.total} rejected message(s), '
                                        f'the last {now - self.rejects.last_wall:.1f} s ago')
        values.update(self.counts)
        values.update(self.rejects.values())
        values.update(_sensor_period_stats(self._tick_walls, self.platform))
        status = ros_io.diagnostic_status(f'{self.get_name()}: plant', level, text, values,
                                          hardware_id=f'bridge {self.settings.unit[0]}:'
                                                      f'{self.settings.unit[1]}')
        self.pub_diag.publish(ros_io.diagnostic_array([status],
                                                      self.get_clock().now().nanoseconds))


def _sensor_period_stats(walls, platform):
    if len(walls) < 3:
        return {}
    dt = np.diff(np.asarray(walls))
    t_s = platform.control.sample_period
    return {'sensor period median [s]': float(np.median(dt)),
            'sensor period p99 [s]': float(np.percentile(dt, 99)),
            'sensor period max [s]': float(dt.max()),
            'sensor gaps > 1.5 T_s': int(np.count_nonzero(dt > 1.5 * t_s))}


def make_plant_node():
    """The plant node the parameters ask for: :class:`PlantNode`, or with ``backend:=bridge``
    the lifecycle node :class:`BridgePlantNode`.
    """
    if runtime.peek_parameter('plant_node', 'backend', 'sim') == 'bridge':
        return BridgePlantNode()
    return PlantNode()


def main(args=None):
    """Run the plant node until shutdown (or ``max_samples``); exit status 2 on a bad
    parameter, 1 when a bridge's ``autostart`` failed.
    """
    return runtime.run_node(make_plant_node, 'plant_node', args, until=finished)


def finished(node):
    """Whether the plant is done: ``max_samples`` reached and ``linger_s`` passed (the bridge:
    ``max_samples`` or an autostart failure).
    """
    if not hasattr(node, 'done_wall'):         # the bridge: done on max_samples or a failure
        return node.done
    return node.done and time.monotonic() - node.done_wall >= node.params['linger_s']


if __name__ == '__main__':
    sys.exit(main())
