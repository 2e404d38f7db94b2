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
[-1, 1] is rejected (counted, logged throttled, on diagnostics) and counts as no command.

Start::

    python -m stewart_sim.plant_node --ros-args -p mode:=lockstep \
        --params-file config/ubc_1997.yaml
    ros2 run stewart_platform plant_node --ros-args -p max_samples:=5000
"""

import collections
import math
import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float64MultiArray

from stewart_platform.errors import ParameterError, StewartError
from stewart_platform.ros import messages as ros_io
from stewart_platform.ros import qos, runtime
from stewart_platform.ros.params import NodeParameters
from stewart_platform.schema import Param
from stewart_sim.backends import BACKENDS, SAFE_COMMAND, make_backend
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
)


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
        self._fault_text = ''
        self._tick_walls = collections.deque(maxlen=2000)
        # messages reused every sample
        self._state_msg = ros_io.leg_state_msg(np.zeros((6, 3)))
        self._clock_msg = ClockMsg()
        self._pose_msg = PoseStamped()

        self.pub_state = self.create_publisher(Float64MultiArray, 'leg_state', qos.LOOP)
        self.pub_pose = self.create_publisher(PoseStamped, 'platform_pose', qos.POSE)
        self.pub_clock = self.create_publisher(ClockMsg, '/clock', qos.CLOCK)
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        self.sub_command = self.create_subscription(Float64MultiArray, 'valve_command',
                                                    self._on_command, qos.LOOP)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        # realtime starts at once unless a subscriber count is asked for (then it waits at the
        # same start gate as lockstep)
        self._gated = self.mode == 'lockstep' or prm['wait_for_subscribers'] > 0 or \
            prm['wait_for_clock_subscribers'] > 0
        self._tick_timer = self.create_timer(self.period_s, self._on_tick, clock=steady,
                                             autostart=not self._gated)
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
        if self.params['publish_clock']:
            ros_io.ns_to_stamp(t_ns, self._clock_msg.clock)
            self.pub_clock.publish(self._clock_msg)
        if self.params['publish_pose']:
            pose = self.backend.read_pose()
            if pose is not None:
                self.pub_pose.publish(ros_io.pose_msg_from_quaternion(
                    pose[0], pose[1], t_ns, self.frame_id, self._pose_msg))
        self._published_wall = time.monotonic()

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

    def _enter_safe(self, why):
        self._safe = True
        self.delay_line.fill(SAFE_COMMAND)
        self._held = SAFE_COMMAND.copy()
        self.counts['timeouts'] += 1
        self.get_logger().error(f'plant_node: {why}; valves at their safe state (spool '
                                'command 0)')

    def _start_running(self):
        """Realtime: start the tick timer with sample 0."""
        self.state = 'running'
        self._last_command_wall = time.monotonic()
        self._publish_sample()
        self._tick_timer.reset()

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
        if prm['wait_for_controller'] and self.sub_command.get_publisher_count() == 0:
            return False
        if self.pub_state.get_subscription_count() < prm['wait_for_subscribers']:
            return False
        return self.pub_clock.get_subscription_count() >= prm['wait_for_clock_subscribers']

    def _on_tick(self):
        now = time.monotonic()
        if self.state in (DONE, FAULT):
            return
        if self.mode == 'realtime':
            if self._tick_walls and now - self._tick_walls[-1] > 1.5 * self.period_s:
                self.counts['missed deadlines (run)'] += 1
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
        """Realtime tick periods: ``{median_s, p99_s, max_s, missed}`` over the last ticks."""
        if len(self._tick_walls) < 3:
            return {}
        dt = np.diff(np.asarray(self._tick_walls))
        return {'period median [s]': float(np.median(dt)),
                'period p99 [s]': float(np.percentile(dt, 99)),
                'period max [s]': float(dt.max()),
                'missed deadlines': int(np.count_nonzero(dt > 1.5 * self.period_s))}

    def _publish_diag(self):
        level, text = ros_io.OK, self.state
        if self.state == STARTING:
            level, text = ros_io.WARN, 'waiting for a valve_command publisher'
        elif self.state in (DEGRADED, RESYNC) or self._safe:
            level, text = ros_io.ERROR, f'{self.state}: valves at their safe state'
        elif self.state == FAULT:
            level, text = ros_io.ERROR, self._fault_text
        elif self.rejects.total:
            level, text = ros_io.WARN, f'{self.state}; {self.rejects.total} rejected command(s)'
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


def main(args=None):
    """Run the plant node until shutdown (or ``max_samples``); exit status 2 on a bad parameter."""
    return runtime.run_node(PlantNode, 'plant_node', args, until=_finished)


def _finished(node):
    return node.done and time.monotonic() - node.done_wall >= node.params['linger_s']


if __name__ == '__main__':
    sys.exit(main())
