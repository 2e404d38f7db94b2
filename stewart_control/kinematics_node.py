# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The kinematics node: pose commands to leg-length setpoints, leg states to pose estimates.

Topics (relative names; ``msg_docs/`` has the details):

* subscribes ``pose_command`` (PoseStamped in ``frame_id``, default ``stewart_base``) and
  ``leg_state`` (Float64MultiArray (6, 3));
* publishes ``leg_length_setpoint`` (Float64MultiArray (6,)), optionally
  ``leg_force_feedforward`` (Float64MultiArray (6, 2), ``publish_feedforward``),
  ``platform_pose_estimate`` (PoseStamped) and ``diagnostics``.

Inverse kinematics, per accepted ``pose_command``:

1. The pose is checked (:func:`stewart_platform.ros.messages.read_pose`: frame, finite values,
   quaternion within 1e-3 of unit norm, then normalised) and its stamp must be newer than the
   last accepted one (a zero stamp means "now": the node's ROS time is used).
2. Leg lengths by eq. 1 (:func:`stewart_platform.kinematics.leg_lengths`); every leg must be
   inside ``[l_min + workspace_margin_m, l_max - workspace_margin_m]``.
3. Rate limits on the leg-length setpoint, between successive accepted commands ``dt`` apart
   (their stamps; ``dt`` capped at :data:`LIMITER_MAX_DT_S`): the step is taken along the straight
   line in leg space towards the target, at a speed (largest leg) no more than
   ``max_leg_velocity_mps``, no more than the braking speed (about ``sqrt(2 a_max e)``, see
   :class:`stewart_control.setpoint.RateLimiter`) for the remaining largest error ``e`` once a
   limit acts, and with the change of the leg-velocity vector no more than
   ``max_leg_acceleration_mps2 dt`` (largest leg). 0 disables a limit. When no limit acts, the
   setpoint is exactly the IK of the pose; when one acts, the setpoint lags the command (counted
   and reported on diagnostics) and may overshoot a stopped target by about ``a_max dt^2``.

A rejected pose (malformed, wrong frame, out of order, unreachable) does not change the setpoint:
the node republishes the last valid setpoint (and feed-forward), so the controller keeps holding
it (design choice: hold the last valid setpoint rather than go stale), and reports the reason
on diagnostics. Before the first valid pose nothing is published (the controller then holds the
measured lengths).

Feed-forward (``publish_feedforward``, for the ``model_based`` law): the pose rates and
accelerations are backward differences of successive accepted command poses
(``q_dot_k = (q_k - q_{k-1}) / dt``, angle differences wrapped to (-pi, pi];
``q_ddot_k = (q_dot_k - q_dot_{k-1}) / dt``; zero for the first command and after a gap longer
than ``LIMITER_MAX_DT_S``), so the velocity lags by half a command interval and the acceleration
by one. The leg forces are the inverse dynamics (eq. 13/14, leg model ``feedforward_legs``) of
that motion, and the desired leg velocities ``J(q) nu``; published before the setpoint.

Forward kinematics, per ``leg_state``: Newton-Raphson warm-started from the previous converged
estimate (:func:`stewart_platform.kinematics.forward_kinematics`); a converged estimate is
published, stamped with the node's ROS time (under ``use_sim_time``: the plant's sample time);
iterations, residual, convergence and the Jacobian's condition number are on diagnostics.

Start::

    python -m stewart_control.kinematics_node --ros-args -p publish_feedforward:=true
"""

import collections
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from stewart_control.setpoint import LIMITER_MAX_DT_S, RateLimiter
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
from stewart_platform.ros import messages as ros_io
from stewart_platform.ros import qos, runtime
from stewart_platform.ros.params import NodeParameters
from stewart_platform.rotations import wrap_angle
from stewart_platform.schema import Param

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
    Param('fk_tol_m', 'float', FK_TOL, 'm', 0.0, 1e-3, low_open=True,
              description='forward kinematics tolerance on the leg-length residual'),
    Param('fk_max_iter', 'int', FK_MAX_ITER, '-', 1, 1000,
              description='forward kinematics Newton iteration cap'),
)


class KinematicsNode(Node):
    """The kinematics node (see the module docstring).

    :param kwargs: passed to :class:`rclpy.node.Node` (``context=``, ``parameter_overrides=``).
    :raises ParameterError: on a bad parameter (named, with its range).
    """

    def __init__(self, node_name='kinematics_node', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = NodeParameters(self, PARAMS)
        prm = self.params
        self.platform = prm.platform
        self.geometry = self.platform.geometry
        self.frame_id = prm['frame_id']
        self.executor_kind = prm['executor']
        self.home = np.array(self.geometry.home_pose, dtype=np.float64)
        self.limiter = RateLimiter()
        self.setpoint = None
        self.force_ff = None            # (6, 2) last feed-forward: force [N], l_dot_d [m/s]
        self.last_stamp_ns = None
        self._prev_pose = None
        self._prev_rate = np.zeros(6)
        self.fk = None                  # last FKResult
        self.estimate = None            # last converged pose
        self.counts = collections.Counter()
        self.rejects = ros_io.RejectLog(self.get_logger())
        self._ff_params = pack_params(self.platform, prm['payload_mass_kg'])
        self._sp_msg = ros_io.leg_vector_msg(np.zeros(6))
        self._ff_msg = ros_io.feedforward_msg(np.zeros(6), np.zeros(6))
        self._est_msg = PoseStamped()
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
        self.create_subscription(PoseStamped, 'pose_command', self._on_pose, qos.POSE_COMMAND)
        if prm['estimate_pose']:
            self.create_subscription(Float64MultiArray, 'leg_state', self._on_leg_state,
                                     qos.LOOP)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(prm['diagnostics_period_s'], self._publish_diag, clock=steady)

    def _warm_up(self):
        """Compile / load every kernel now, not on the first message."""
        lengths = leg_lengths(self.geometry, self.home)
        forward_kinematics(self.geometry, lengths, guess=self.home.copy())
        jacobian(self.geometry, self.home)
        self._feedforward(self.home, 0.0)
        self._prev_pose, self._prev_rate = None, np.zeros(6)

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
        twist, twist_dot = euler_rates_to_twist(pose, rate, accel)
        force = inverse_dynamics(self.platform, pose, twist, twist_dot,
                                 legs=self.params['feedforward_legs'], params=self._ff_params)
        ldot = jacobian(self.geometry, pose) @ twist
        return np.column_stack([force, ldot])

    def _hold(self):
        """Republish the last valid setpoint (and feed-forward) after a rejected pose."""
        if self.setpoint is None:
            return
        self.counts['held'] += 1
        if self.pub_ff is not None and self.force_ff is not None:
            self.pub_ff.publish(ros_io.feedforward_msg(self.force_ff[:, 0], self.force_ff[:, 1],
                                                       self._ff_msg))
        self.pub_setpoint.publish(ros_io.leg_vector_msg(self.setpoint, self._sp_msg))

    def _on_pose(self, msg):
        prm = self.params
        try:
            pose, stamp_ns = ros_io.read_pose(msg, self.frame_id)
            if stamp_ns == 0:
                stamp_ns = self.get_clock().now().nanoseconds
            if self.last_stamp_ns is not None and stamp_ns <= self.last_stamp_ns:
                raise ros_io.MessageError(
                    f'stamp {stamp_ns * 1e-9:.9f} s is not newer than the last accepted '
                    f'{self.last_stamp_ns * 1e-9:.9f} s', 'order')
            target = leg_lengths(self.geometry, pose)
            margin = prm['workspace_margin_m']
            try:
                check_workspace(self.geometry, target, margin)
            except WorkspaceError as exc:
                raise ros_io.MessageError(f'unreachable pose {np.round(pose, 6).tolist()}: '
                                          f'{exc}', 'workspace') from None
        except (ros_io.MessageError, StewartError) as exc:
            self.rejects.reject('pose_command', exc)
            self._hold()
            return
        dt = 0.0 if self.last_stamp_ns is None else (stamp_ns - self.last_stamp_ns) * 1e-9
        self.last_stamp_ns = stamp_ns
        setpoint = self.limiter(target, dt, prm['max_leg_velocity_mps'],
                                prm['max_leg_acceleration_mps2'],
                                self.geometry.l_min + margin, self.geometry.l_max - margin)
        if self.pub_ff is not None:
            self.force_ff = self._feedforward(pose, dt)
            self.pub_ff.publish(ros_io.feedforward_msg(self.force_ff[:, 0], self.force_ff[:, 1],
                                                       self._ff_msg))
        self.setpoint = setpoint
        self.counts['setpoints'] += 1
        self.pub_setpoint.publish(ros_io.leg_vector_msg(setpoint, self._sp_msg))

    # -- forward kinematics -------------------------------------------------------------------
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
        guess = self.home if self.estimate is None else self.estimate
        prm = self.params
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
        self.pub_estimate.publish(ros_io.pose_msg(
            self.estimate, self.get_clock().now().nanoseconds, self.frame_id, self._est_msg))

    # -- diagnostics --------------------------------------------------------------------------
    def _publish_diag(self):
        name = self.get_name()
        level, text = ros_io.OK, 'tracking pose_command'
        if self.setpoint is None:
            level, text = ros_io.WARN, 'no valid pose_command yet'
        elif self.rejects.total:
            level, text = ros_io.WARN, (f'{self.rejects.total} rejected message(s); last '
                                        'valid setpoint held')
        values = {'setpoints': self.counts['setpoints'], 'held': self.counts['held'],
                  'rate limited': self.limiter.limited,
                  'max_leg_velocity_mps': self.params['max_leg_velocity_mps'],
                  'max_leg_acceleration_mps2': self.params['max_leg_acceleration_mps2']}
        if self.setpoint is not None:
            values['setpoint [m]'] = self.setpoint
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
        self.pub_diag.publish(ros_io.diagnostic_array(statuses,
                                                      self.get_clock().now().nanoseconds))


def main(args=None):
    """Run the kinematics node until shutdown; exit status 2 on a bad parameter."""
    return runtime.run_node(KinematicsNode, 'kinematics_node', args)


if __name__ == '__main__':
    sys.exit(main())
