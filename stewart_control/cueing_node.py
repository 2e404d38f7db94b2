# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The cueing node: vehicle motion in, ``pose_command`` out (classical or MPC washout).

A thin shell over :class:`stewart_control.cueing.CueingEngine` (docs/cueing.md).

Inputs (``source``):

* ``imu``: subscribes ``input_topic`` (default ``vehicle_imu``, sensor_msgs/Imu: the specific
  force ``linear_acceleration`` and the ``angular_velocity`` in the rider's head frame, x
  forward, y left, z up), either reliability;
* ``odometry``: subscribes ``input_topic`` (default ``vehicle_odom``, nav_msgs/Odometry; the
  body-frame twist differentiated, gravity through the orientation);
* ``file``: ``input_path``, a CSV (``t, fx, fy, fz, wx, wy, wz``) or a ROS 2 / ROS 1 bag with an
  Imu or Odometry topic (``input_bag_topic``), played on this node's clock from the first step;
* ``maneuver``: a built-in manoeuvre (``maneuver``: ``lane_change``, ``braking``, ``bump``,
  ``rumble``, ``demo``).

A message's ``header.frame_id`` must be one of ``input_frames`` (comma-separated; empty: any
non-empty frame); a frame the node cannot interpret, a field marked missing (covariance -1), a
NaN or infinite value is rejected; absurd values are clipped; each counted and on
``diagnostics``. The engine runs at ``rate_hz``: under ``use_sim_time`` on every time of its
grid ``n round(1e9 / rate_hz)`` ns that ``/clock`` crosses (stamped with it: the deterministic
lockstep recipe; give the kinematics node ``expected_pose_rate_hz`` = ``rate_hz``), else on a
wall timer (stamped with the node's time).

Publishes ``pose_command`` (PoseStamped, frame ``frame_id``), ``cueing_input`` (sensor_msgs/Imu:
the checked vehicle motion each step used, stamped like the pose: what ``stewart cueing report``
compares the platform with) and ``diagnostics`` (state, fade weight, workspace usage, counts).

Motion enable: the service ``~/enable`` (std_srvs/SetBool) fades the cues in from home (true) or
out to home (false); ``auto_enable`` enables at start. No vehicle motion for
``input_timeout_s``: the vehicle counts as at rest (the washout returns to neutral); for
``park_after_s``: the node parks (fade-out) until motion comes back.

Start::

    python -m stewart_control.cueing_node --ros-args --params-file config/cueing/default.yaml \
        -p source:=maneuver -p maneuver:=demo -p auto_enable:=true -p use_sim_time:=true
"""

import os

# the MPC's small matrix products: one BLAS thread (several thrash on a loaded 2-core machine:
# 25 ms per step against 3.7 ms measured, bench/bench_cueing.py); set before numpy loads
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

import collections  # noqa: E402
import sys  # noqa: E402

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.clock import Clock, ClockType  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from sensor_msgs.msg import Imu  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

from stewart_control import vehicle_motion  # noqa: E402
from stewart_control.cueing import CUEING_PARAMS, CueingEngine, check_params  # noqa: E402
from stewart_platform.errors import ParameterError, StewartError  # noqa: E402
from stewart_platform.ros import inputs, qos, runtime  # noqa: E402
from stewart_platform.ros import messages as ros_io  # noqa: E402
from stewart_platform.ros.params import NodeParameters  # noqa: E402
from stewart_platform.schema import Param  # noqa: E402

SOURCES = ('imu', 'odometry', 'file', 'maneuver')
#: Most grid points stepped for one clock message (a larger jump steps the latest only).
MAX_CATCH_UP = 1000

NODE_PARAMS = (
    Param('source', 'string', 'imu', read_only=True, choices=SOURCES,
          description='vehicle motion from an Imu topic, an Odometry topic, a file (CSV or '
                      'bag) or a built-in manoeuvre'),
    Param('input_topic', 'string', '', read_only=True, allow_empty=True,
          description="topic of source imu / odometry (default 'vehicle_imu' / "
                      "'vehicle_odom')"),
    Param('input_frames', 'string', '', read_only=True, allow_empty=True,
          description='accepted header.frame_id (Imu) or child_frame_id (Odometry), comma '
                      'separated (empty: any non-empty frame)'),
    Param('input_reliability', 'string', 'auto', read_only=True, choices=inputs.MODES,
          description='QoS reliability of the input subscription'),
    Param('input_path', 'string', '', read_only=True, allow_empty=True,
          description='source file: a CSV (t, fx, fy, fz, wx, wy, wz) or a ROS 2 / ROS 1 bag'),
    Param('input_bag_topic', 'string', '', read_only=True, allow_empty=True,
          description='topic of the bag (default: its only Imu or Odometry topic)'),
    Param('maneuver', 'string', 'demo', read_only=True,
          choices=vehicle_motion.MANEUVERS, description='source maneuver: which'),
    Param('loop', 'bool', False, read_only=True,
          description='file / maneuver: start again at the end (else the input stops there)'),
    Param('auto_enable', 'bool', False, read_only=True,
          description='enable the motion at start (else: the ~/enable service)'),
    Param('publish_input', 'bool', True, read_only=True,
          description='publish cueing_input (the checked vehicle motion of each step)'),
)
PARAMS = CUEING_PARAMS + NODE_PARAMS
#: The engine's parameters that the node reads (all of CUEING_PARAMS; read at start).
_ENGINE = tuple(p.name for p in CUEING_PARAMS)


class CueingNode(Node):
    """The cueing node (see the module docstring).

    :param kwargs: passed to :class:`rclpy.node.Node`.
    :raises ParameterError: on a bad parameter or input file.
    """

    def __init__(self, node_name='cueing_node', **kwargs):
        super().__init__(node_name, **kwargs)
        read_only = tuple(_readonly(p) for p in PARAMS)
        self.params = NodeParameters(self, read_only)
        prm = self.params
        self.frame_id = prm['frame_id']
        self.executor_kind = prm['executor']
        try:
            engine_prm = check_params({n: prm[n] for n in _ENGINE}, source='cueing_node')
        except ParameterError as exc:
            raise ParameterError(f'{exc}', name=exc.name) from None
        self.engine = CueingEngine(prm.platform, engine_prm)
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        self.period_ns = max(1, int(round(1e9 / engine_prm['rate_hz'])))
        self.source = prm['source']
        self.frames = {f.strip() for f in prm['input_frames'].split(',') if f.strip()}
        self.motion = None
        self.motion_t0 = None
        if self.source == 'file':
            self.motion = self._load_file(prm['input_path'], prm['input_bag_topic'])
        elif self.source == 'maneuver':
            self.motion = vehicle_motion.maneuver(prm['maneuver'], engine_prm['rate_hz'])
        self.odometry = vehicle_motion.OdometryToImu()
        self.counts = collections.Counter()
        self.rejects = ros_io.RejectLog(self.get_logger())
        runtime.guard_clock(self, self.rejects)
        self.next_n = None
        self.last_clock_ns = None
        self.last_t_ns = None
        self._pose_msg = PoseStamped()
        self.pub_pose = self.create_publisher(PoseStamped, 'pose_command', qos.POSE_COMMAND)
        self.pub_input = self.create_publisher(Imu, 'cueing_input', qos.POSE) \
            if prm['publish_input'] else None
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        topic = prm['input_topic']
        if self.source == 'imu':
            self.sub_input = inputs.AnyQos(self, Imu, topic or 'vehicle_imu', self._on_imu,
                                           prm['input_reliability'])
        elif self.source == 'odometry':
            self.sub_input = inputs.AnyQos(self, Odometry, topic or 'vehicle_odom',
                                           self._on_odometry, prm['input_reliability'])
        self.create_service(SetBool, '~/enable', self._on_enable)
        if self.sim_time:
            self.create_subscription(ClockMsg, '/clock', self._on_clock, qos.CLOCK)
        else:
            self.create_timer(self.period_ns * 1e-9, self._on_timer,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(prm['diagnostics_period_s'], self._publish_diag, clock=steady)
        self._auto = prm['auto_enable']
        self.get_logger().info(
            f'cueing_node: {engine_prm["algorithm"]} washout at {engine_prm["rate_hz"]:g} Hz, '
            f'source {self.source}' + (f' ({self.motion.name}, {self.motion.duration_s:.3g} s)'
                                       if self.motion is not None else '')
            + (', enabled' if self._auto else ', waiting for ~/enable'))

    @staticmethod
    def _load_file(path, topic):
        if not path:
            raise ParameterError('parameter input_path: source file needs a CSV or a bag',
                                 name='input_path')
        try:
            if path.lower().endswith('.csv'):
                return vehicle_motion.from_csv(path)
            return vehicle_motion.from_bag(path, topic or None)
        except StewartError as exc:
            raise ParameterError(f'parameter input_path: {exc}', name='input_path') from None

    # -- inputs ---------------------------------------------------------------------------------
    def _now_s(self):
        return self.get_clock().now().nanoseconds * 1e-9

    def _feed(self, f, w, topic):
        try:
            self.engine.sample(self._now_s(), f, w)
        except StewartError as exc:
            self.rejects.reject(topic, ros_io.MessageError(str(exc), 'nonfinite'))
            return
        self.counts['inputs'] += 1

    def _on_imu(self, msg):
        try:
            f, w, _ = ros_io.read_imu(msg, self.frames)
        except ros_io.MessageError as exc:
            self.rejects.reject('vehicle_imu', exc)
            return
        self._feed(f, w, 'vehicle_imu')

    def _on_odometry(self, msg):
        try:
            _, quat, v, w, stamp_ns = ros_io.read_odometry(msg, self.frames)
        except ros_io.MessageError as exc:
            self.rejects.reject('vehicle_odom', exc)
            return
        self.counts['odometry'] += 1
        t = stamp_ns * 1e-9 if stamp_ns else self._now_s()
        res = self.odometry.update(t, quat, v, w)
        if res is not None:
            self._feed(res[0], res[1], 'vehicle_odom')

    def _on_enable(self, request, response):
        on = bool(request.data)
        self.engine.enable(on, self._now_s())
        response.success = True
        response.message = (f'motion {"enabled" if on else "disabled"}: '
                            f'{self.engine.state}')
        self.get_logger().info(f'cueing_node: {response.message}')
        return response

    # -- the steps ------------------------------------------------------------------------------
    def _on_timer(self):
        self._step(self.get_clock().now().nanoseconds)

    def _on_clock(self, msg):
        try:
            t_ns = ros_io.read_clock(msg)
        except ros_io.MessageError:
            return                      # counted once, by runtime.guard_clock
        if self.last_clock_ns is not None and t_ns < self.last_clock_ns:
            self.get_logger().warning('cueing_node: /clock jumped back; parking and starting '
                                      'again')
            self.counts['clock jumps'] += 1
            # a new run (a restarted plant): the engine starts at home and, if the motion was
            # enabled (or still to be auto-enabled), engages again with its fade-in
            self._auto = self._auto or self.engine.enabled
            self.engine = CueingEngine(self.params.platform, self.engine.prm)
            self.next_n, self.motion_t0, self.last_t_ns = None, None, None
        self.last_clock_ns = t_ns
        if self.next_n is None:
            self.next_n = -(-t_ns // self.period_ns)
        last_n = t_ns // self.period_ns
        if last_n < self.next_n:
            return
        if last_n - self.next_n >= MAX_CATCH_UP:
            self.counts['skipped'] += int(last_n - self.next_n)
            self.next_n = last_n
        for n in range(self.next_n, last_n + 1):
            self._step(n * self.period_ns)
        self.next_n = last_n + 1

    def _step(self, t_ns):
        t = t_ns * 1e-9
        if self._auto and not self.engine.enabled:
            self._auto = False
            self.engine.enable(True, t)
        if self.motion is not None:
            if self.motion_t0 is None:
                self.motion_t0 = t
            tau = t - self.motion_t0
            if self.params['loop'] and self.motion.duration_s > 0:
                tau %= self.motion.duration_s
            if tau <= self.motion.duration_s:
                f, w = self.motion.at(tau)
                try:
                    self.engine.sample(t, f, w)
                except StewartError as exc:
                    self.rejects.reject('input_path', ros_io.MessageError(str(exc),
                                                                          'nonfinite'))
        pose = self.engine.step(t)
        self.last_t_ns = t_ns
        self.counts['poses'] += 1
        if self.pub_input is not None:
            f, w = self.engine.input
            self.pub_input.publish(ros_io.imu_msg(f, w, t_ns, 'head'))
        self.pub_pose.publish(ros_io.pose_msg(pose, t_ns, self.frame_id, self._pose_msg))

    # -- diagnostics ----------------------------------------------------------------------------
    def _publish_diag(self):
        eng = self.engine
        level, text = ros_io.OK, f'{eng.state}'
        if eng.state == 'parked' and not eng.enabled:
            level, text = ros_io.OK, 'parked: motion disabled (call ~/enable)'
        elif eng.input_stale and eng.state != 'parked':
            level, text = ros_io.WARN, f'{eng.state}: no vehicle motion, at rest'
        elif eng.input_stale:
            level, text = ros_io.WARN, 'parked: no vehicle motion'
        elif self.rejects.total or eng.guard.counts['limited']:
            level, text = ros_io.WARN, (f'{eng.state}; {self.rejects.total} rejected, '
                                        f'{eng.guard.counts["limited"]} limited input(s)')
        values = {'algorithm': eng.prm['algorithm'], 'source': self.source,
                  'state': eng.state, 'enabled': eng.enabled, 'fade weight': eng.weight,
                  'workspace usage': eng.workspace.last_usage,
                  'workspace limited': eng.workspace.limited,
                  'inputs limited': eng.guard.counts['limited']}
        values.update({k: v for k, v in eng.counts.items() if v})
        values.update(dict(self.counts))
        values['pose'] = eng.pose
        values.update(self.rejects.values())
        status = ros_io.diagnostic_status(f'{self.get_name()}: cueing', level, text, values)
        self.pub_diag.publish(ros_io.diagnostic_array(
            [status], self.get_clock().now().nanoseconds))


def _readonly(p):
    """The cueing parameters are read at start (a change would restart the filters)."""
    import dataclasses
    return p if p.read_only else dataclasses.replace(p, read_only=True)


def main(args=None):
    """Run the cueing node until shutdown; exit status 2 on a bad parameter."""
    return runtime.run_node(CueingNode, 'cueing_node', args)


if __name__ == '__main__':
    sys.exit(main())
