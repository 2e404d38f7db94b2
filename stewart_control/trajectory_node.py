# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The trajectory node: a stand-in for motion cueing that publishes ``pose_command``.

Publishes ``pose_command`` (PoseStamped in ``frame_id``, default ``stewart_base``) from a
generator of :mod:`stewart_control.trajectories` (``generator``: ``sine`` along one axis, ``step``,
``chirp``, or ``csv``, a file of timestamped poses ``t, x, y, z, roll, pitch, yaw`` [s, m, rad],
linearly interpolated and held at its ends), at ``rate_hz`` (default 100.0 Hz) in ROS time, and
``diagnostics``. Motion is about ``centre_pose`` (default the preset's home pose).

Trajectory time ``tau`` starts at 0 at the first tick the node sees (``time_origin:
first_tick``, default) or equals the ROS time (``time_origin: zero``, for sim time that starts
at 0 with the plant).

* With ``use_sim_time`` false: a timer at ``rate_hz`` on the ROS clock publishes the pose at
  ``tau = now - origin``, stamped ``now``.
* With ``use_sim_time`` true: the node subscribes ``/clock`` itself (RELIABLE, every tick) and,
  for every time of its grid ``origin + n round(1e9 / rate_hz)`` ns that a clock message
  crosses (``t_last < g_n <= t_clock``), publishes the pose at ``g_n`` stamped ``g_n``. In
  lockstep this is deterministic: with ``rate_hz`` equal to the plant's rate, pose ``k`` is
  published right after ``/clock(t_k)`` and before the kinematics node computes setpoint ``k``.
  A clock that jumps backwards restarts the grid (a restarted simulation).

:class:`stewart_control.setpoint.PoseSource` (ROS-free) evaluates the generator one sample at a
time; a reference computation that calls it with the same ``tau`` (``ns * 1e-9``) gets the node's
poses bit for bit.

Start::

    python -m stewart_control.trajectory_node --ros-args -p use_sim_time:=true \
        -p generator:=sine -p axis:=x -p amplitude:=0.05 -p frequency_hz:=1.0 -p rate_hz:=1000.0
"""

import collections
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg

from stewart_control import trajectories
from stewart_control.setpoint import GENERATORS, PoseSource
from stewart_platform.errors import ParameterError, StewartError
from stewart_platform.ros import messages as ros_io
from stewart_platform.ros import qos, runtime
from stewart_platform.ros.params import NodeParameters
from stewart_platform.schema import Param

#: Most grid points published for one clock message (a larger jump publishes the latest only).
MAX_CATCH_UP = 1000

PARAMS = (
    Param('generator', 'string', 'sine', read_only=True, choices=GENERATORS,
              description='trajectory generator'),
    Param('rate_hz', 'float', 100.0, 'Hz', 0.0, 1e5, low_open=True, read_only=True,
              description='publication rate of pose_command (ROS time)'),
    Param('time_origin', 'string', 'first_tick', read_only=True,
              choices=('first_tick', 'zero'),
              description='trajectory time 0 at the first tick seen, or at ROS time 0'),
    Param('axis', 'string', 'x', read_only=True, choices=trajectories.AXES,
              description='axis of the sine, step or chirp'),
    Param('amplitude', 'float', 0.01, 'm or rad', -2.0, 2.0, read_only=True,
              description='amplitude of the sine or chirp, height of the step (m for x, y, z; '
                          'rad for roll, pitch, yaw)'),
    Param('frequency_hz', 'float', 0.5, 'Hz', 0.0, 1e3, read_only=True,
              description='sine frequency'),
    Param('phase_rad', 'float', 0.0, 'rad', -1e3, 1e3, read_only=True,
              description='phase of the sine or chirp'),
    Param('smooth_start_s', 'float', 0.0, 's', 0.0, 1e4, read_only=True,
              description='raised-cosine fade-in time of the sine or chirp (0: none)'),
    Param('f0_hz', 'float', 0.1, 'Hz', 0.0, 1e3, read_only=True,
              description='chirp start frequency'),
    Param('f1_hz', 'float', 5.0, 'Hz', 0.0, 1e3, read_only=True,
              description='chirp end frequency'),
    Param('sweep_duration_s', 'float', 10.0, 's', 0.0, 1e6, low_open=True, read_only=True,
              description='chirp sweep time'),
    Param('chirp_method', 'string', 'linear', read_only=True,
              choices=trajectories.CHIRP_METHODS, description='chirp frequency law'),
    Param('step_time_s', 'float', 1.0, 's', 0.0, 1e6, read_only=True,
              description='time of the step'),
    Param('rise_s', 'float', 0.0, 's', 0.0, 1e3, read_only=True,
              description='raised-cosine rise time of the step (0: ideal step)'),
    Param('csv_path', 'string', '', read_only=True, allow_empty=True,
              description='file of timestamped poses t, x, y, z, roll, pitch, yaw [s, m, rad] '
                          '(generator csv)'),
    Param('centre_pose', 'float_array', None, 'm, rad', -20.0, 20.0, read_only=True,
              length=6, description='pose (x, y, z, roll, pitch, yaw) the motion is about; '
                                    'default the preset home pose'),
)


def _defaults(platform, values, name):
    if name == 'centre_pose':
        return {name: [float(v) for v in platform.geometry.home_pose]}
    return None


class TrajectoryNode(Node):
    """The trajectory node (see the module docstring).

    :param kwargs: passed to :class:`rclpy.node.Node` (``context=``, ``parameter_overrides=``).
    :raises ParameterError: on a bad parameter (named, with its range).
    """

    def __init__(self, node_name='trajectory_node', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = NodeParameters(self, PARAMS, _defaults)
        prm = self.params
        self.frame_id = prm['frame_id']
        self.executor_kind = prm['executor']
        names = ('axis', 'amplitude', 'frequency_hz', 'phase_rad', 'smooth_start_s', 'f0_hz',
                 'f1_hz', 'sweep_duration_s', 'chirp_method', 'step_time_s', 'rise_s',
                 'csv_path')
        try:
            self.source = PoseSource(prm['generator'], prm['centre_pose'],
                                     **{n: prm[n] for n in names})
        except (StewartError, OSError) as exc:
            name = 'csv_path' if prm['generator'] == 'csv' else 'generator'
            raise ParameterError(f'parameter {name}: {exc}', name=name) from None
        self.period_ns = max(1, int(round(1e9 / prm['rate_hz'])))
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        self.origin_ns = None
        self.next_n = 0
        self.last_tick_ns = None
        self.last_pose = None
        self.last_tau = None
        self.counts = collections.Counter()
        self.rejects = ros_io.RejectLog(self.get_logger())
        runtime.guard_clock(self, self.rejects)
        self._msg = PoseStamped()
        self.pub_pose = self.create_publisher(PoseStamped, 'pose_command', qos.POSE_COMMAND)
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        if self.sim_time:
            self.create_subscription(ClockMsg, '/clock', self._on_clock, qos.CLOCK)
        else:
            self.create_timer(1.0 / prm['rate_hz'], self._on_timer)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(prm['diagnostics_period_s'], self._publish_diag, clock=steady)

    def _publish(self, stamp_ns):
        tau = (stamp_ns - self.origin_ns) * 1e-9
        pose = self.source.pose_at(tau)
        self.last_pose, self.last_tau = pose, tau
        self.counts['poses'] += 1
        self.pub_pose.publish(ros_io.pose_msg(pose, stamp_ns, self.frame_id, self._msg))

    def _start(self, now_ns):
        self.origin_ns = now_ns if self.params['time_origin'] == 'first_tick' else 0
        self.next_n = 0

    def _on_timer(self):
        now = self.get_clock().now().nanoseconds
        if self.origin_ns is None or now < self.origin_ns:
            self._start(now)
        self._publish(now)

    def _on_clock(self, msg):
        try:
            t_ns = ros_io.read_clock(msg)
        except ros_io.MessageError:
            return                      # counted once, by runtime.guard_clock
        if self.last_tick_ns is not None and t_ns < self.last_tick_ns:
            self.get_logger().warning('trajectory_node: /clock jumped back; restarting the '
                                      'trajectory')
            self.counts['restarts'] += 1
            self.origin_ns = None
        self.last_tick_ns = t_ns
        if self.origin_ns is None:
            self._start(t_ns)
        if t_ns < self.origin_ns:
            return
        last_n = (t_ns - self.origin_ns) // self.period_ns
        if last_n < self.next_n:
            return
        if last_n - self.next_n >= MAX_CATCH_UP:
            self.counts['skipped'] += int(last_n - self.next_n)
            self.next_n = last_n
        for n in range(self.next_n, last_n + 1):
            self._publish(self.origin_ns + n * self.period_ns)
        self.next_n = last_n + 1

    def _publish_diag(self):
        level, text = ros_io.OK, f'{self.params["generator"]} running'
        if self.counts['poses'] == 0:
            level, text = ros_io.WARN, 'waiting for ' + ('/clock' if self.sim_time else 'time')
        elif self.last_tau is not None and self.last_tau > self.source.end_s:
            text = 'csv finished: holding the last pose'
        values = {'generator': self.params['generator'], 'rate [Hz]': self.params['rate_hz'],
                  'sim time': self.sim_time}
        if self.last_pose is not None:
            values['last pose'] = self.last_pose
        values.update(dict(self.counts))
        values.update(self.rejects.values())
        status = ros_io.diagnostic_status(f'{self.get_name()}: trajectory', level, text, values)
        self.pub_diag.publish(ros_io.diagnostic_array([status],
                                                      self.get_clock().now().nanoseconds))


def main(args=None):
    """Run the trajectory node until shutdown; exit status 2 on a bad parameter."""
    return runtime.run_node(TrajectoryNode, 'trajectory_node', args)


if __name__ == '__main__':
    sys.exit(main())
