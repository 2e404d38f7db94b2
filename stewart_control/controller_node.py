# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The controller node: one valve command per ``leg_state`` sample, from a leg control law.

Topics (relative names; ``msg_docs/`` has the details):

* subscribes ``leg_state`` (Float64MultiArray (6, 3)), ``leg_length_setpoint``
  (Float64MultiArray (6,)) and ``leg_force_feedforward`` (Float64MultiArray (6, 2): force [N],
  desired leg velocity [m/s]; used by the ``model_based`` law);
* publishes ``valve_command`` (Float64MultiArray (6,), always in [-1, 1]) and ``diagnostics``.

The law (:mod:`stewart_control.laws`: ``p``, ``pressure_feedback``, ``model_based``,
``modal_pressure_feedback``) is chosen by the read-only parameter ``law``; with
``identify_bulk_modulus`` its bulk modulus is identified on line
(:class:`stewart_control.estimators.AdaptiveBulkModulusLaw`); its gains (``kp_per_m2``, and
``kq_m2ps``, ``kff`` of ``model_based``) change at run time and are validated by the law before
they apply. ``kp_per_m2`` defaults to the preset's gain for the law
(``control.kp_p_only_per_m2`` or ``control.kp_pressure_feedback_per_m2``); ``kq_m2ps`` to the
valve's flow gain just outside the lap at the static pressure at home (as the x-sine experiment
uses).

Stable gains only: ``kp_per_m2`` above the law's stable limit by the linear analysis
(:func:`stewart_control.gain_limits.stable_kp_max`: every oil-spring mode of the platform, the
sampled loop with the valve and the delay, inside the valve's lap) is refused at start (exit
status 2, one line) and at run time. When the preset's gain for the law is above the limit (plain
P on this platform), the default is half the limit, and the node says so at start.

The setpoint guard (:class:`stewart_control.setpoint.SetpointGuard`), whoever publishes the
setpoint: a ``leg_length_setpoint`` with a leg outside the stroke ``[l_min, l_max]`` is refused
(``stroke``, counted on diagnostics; the previous setpoint stays); a leg within
``stroke_margin_m`` of an end is clipped to the margin; a setpoint that changes faster than
``max_setpoint_velocity_mps`` or ``max_setpoint_acceleration_mps2`` (over the samples since the
previous one) is followed through a rate limiter until caught up. When the law goes from
holding to tracking, or the loop resumes (the node's time jumped back, or advanced more than
``resume_gap_s`` between two samples: a stopped and continued controller, a restarted plant),
and the setpoint is more than ``engage_threshold_m`` away, the law's setpoint fades from where
it is (the held, or the measured, lengths) to the setpoint over ``engage_time_s``.

Every ``leg_state`` sample is answered by exactly one ``valve_command`` (also when a leg faults:
the law puts a leg with a non-finite measurement at null, ``u = 0``). A ``leg_state`` of the
wrong length or layout is rejected and not answered.

Safe command (setpoint stale or absent): a setpoint counts as fresh while its arrival time (ROS
time, the ``/clock`` of the plant under ``use_sim_time``) is less than ``setpoint_timeout_s``
old. Otherwise the controller latches ``l_d`` = the measured leg lengths once, when the setpoint
goes stale (or before the first setpoint ever), and holds them until a fresh setpoint arrives.
``model_based`` without a fresh feed-forward uses ``P_c,ff = P_c`` (measured) and no velocity
feed-forward, i.e. the pressure term drops out (plain P control on the same gain); diagnostics
say so.

Feed-forward conversion (``model_based``): ``P_c,ff = static_pressures(f + F_friction(l_dot_d))``
= ``(f + a P_s + F_friction(l_dot_d)) / A``, the same arithmetic as
:func:`stewart_control.feedforward.pressure_feedforward`, from the model's own functions.

``sync_setpoints`` (default false), for lockstep determinism: a ``leg_state`` sample is answered
only after a new setpoint (and, for ``model_based`` once a feed-forward has been seen, a new
feed-forward) has arrived since the previous sample; the sample is kept pending and answered from
the setpoint callback. With ``sync_every_n`` = n > 1 (a trajectory at the plant rate / n) only
samples 0, n, 2n, ... (counted from the first received) wait; the others are answered at once with
the latest setpoint, which in lockstep is the one of the last grid sample. If none arrives within
``sync_timeout_s`` (wall clock; sim time stands still while the plant waits), the sample is
answered with the latest setpoint (or the safe hold) and diagnostics say so; further samples are
answered at once until setpoints arrive again. With a trajectory at the plant rate this makes a
lockstep run equal bit for bit to :func:`stewart_sim.closed_loop.run_closed_loop` with
``setpoint(k)`` = the setpoint computed from the pose of tick ``k``.

Start::

    python -m stewart_control.controller_node --ros-args -p law:=pressure_feedback \
        -p use_sim_time:=true -p sync_setpoints:=true
"""

import sys
import threading
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from stewart_control.controller_core import ControllerCore
from stewart_control.gain_limits import default_kp, stable_kp_max
from stewart_control.laws import LAW_NAMES
from stewart_platform.errors import InputError, ParameterError, StewartError
from stewart_platform.hydraulics import home_pressure, operating_point
from stewart_platform.ros import messages as ros_io
from stewart_platform.ros import qos, runtime
from stewart_platform.ros.params import NodeParameters
from stewart_platform.schema import Param

PARAMS = (
    Param('law', 'string', 'pressure_feedback', read_only=True, choices=LAW_NAMES,
              description='leg control law (stewart_control.laws)'),
    Param('kp_per_m2', 'float', None, '1/m^2', 0.0, 1e6,
              description='position gain K_p (X_v = K_p A e); default the preset gain for the '
                          'law'),
    Param('kq_m2ps', 'float', None, 'm^2/s', 0.0, 1e3, low_open=True,
              description='model_based: valve flow gain K_q of the velocity feed-forward; '
                          'default the flow gain outside the lap at the static pressure at home'),
    Param('kff', 'float', 0.0, '-', 0.0, 1.0,
              description='model_based: velocity feed-forward weight (0: off)'),
    Param('setpoint_timeout_s', 'float', 0.05, 's', 0.0, 3600.0, low_open=True,
              description='ROS-time age after which a setpoint (and a feed-forward) is stale; '
                          'stale or absent setpoint: hold the measured length'),
    Param('sync_setpoints', 'bool', False, read_only=True,
              description='answer a leg_state sample only after a new setpoint arrived since '
                          'the previous sample (lockstep determinism)'),
    Param('sync_every_n', 'int', 1, 'samples', 1, 1000, read_only=True,
              description='with sync_setpoints, wait for a new setpoint only on every n-th '
                          'leg_state sample (counted from the first): a trajectory at the plant '
                          'rate / n; the samples between use the latest setpoint'),
    Param('identify_bulk_modulus', 'bool', False, read_only=True,
              description='identify the bulk modulus on line (RLS per leg, '
                          'stewart_control.estimators) and use the estimate in the pressure '
                          'feedback; not with law p'),
    Param('sync_timeout_s', 'float', 0.5, 's', 0.0, 60.0, low_open=True,
              description='wall-clock wait for a new setpoint with sync_setpoints before the '
                          'latest one is used (keep it below command_timeout_s of the plant)'),
    # -- the setpoint guard (stewart_control.setpoint.SetpointGuard) --
    Param('stroke_margin_m', 'float', 0.005, 'm', 0.0, 0.1,
              description='setpoints are clipped to the stroke less this margin at each end; '
                          'outside the stroke they are refused'),
    Param('max_setpoint_velocity_mps', 'float', 1.0, 'm/s', 0.0, 100.0,
              description='largest leg velocity of the tracked setpoint; faster changes are '
                          'rate limited (0: no limit)'),
    Param('max_setpoint_acceleration_mps2', 'float', 200.0, 'm/s^2', 0.0, 1e5,
              description='largest leg acceleration of the tracked setpoint; faster changes '
                          'are rate limited (0: no limit)'),
    Param('engage_time_s', 'float', 1.0, 's', 0.0, 60.0,
              description='fade-in from the held or measured lengths to the setpoint when the '
                          'loop engages or resumes (0: none)'),
    Param('engage_threshold_m', 'float', 0.001, 'm', 0.0, 1.0,
              description='largest jump of the setpoint on engaging or resuming without a '
                          'fade-in'),
    Param('resume_gap_s', 'float', 0.1, 's', 0.0, 60.0, low_open=True,
              description='ROS-time gap between two leg_state samples that counts as a '
                          'resumed loop (a stopped process, a restarted plant)'),
)

def _preset_kp(platform, law):
    ctl = platform.control
    return float(ctl.kp_p_only if law == 'p' else ctl.kp_pressure_feedback)


def _defaults(platform, values, name):
    if name == 'kp_per_m2':
        kp, _ = default_kp(platform, values['law'], _preset_kp(platform, values['law']))
        return {name: kp}
    if name == 'kq_m2ps':
        p_c0 = home_pressure(platform, legs='exact')
        return {name: float(operating_point(platform, p_c0).k_q_outside_lap)}
    return None


def parameter_values(platform, **overrides):
    """The controller's parameter values ``{name: value}`` as the node resolves them: the
    defaults of :data:`PARAMS` with ``overrides``, the preset-derived gains filled in (for a
    :class:`~stewart_control.controller_core.ControllerCore` built without a node).
    """
    values = {p.name: p.default for p in PARAMS}
    values.update(overrides)
    for spec in PARAMS:
        if values[spec.name] is None:
            values.update(_defaults(platform, values, spec.name) or {})
    return values


class ControllerNode(Node):
    """The controller node (see the module docstring).

    :param kwargs: passed to :class:`rclpy.node.Node` (``context=``, ``parameter_overrides=``).
    :raises ParameterError: on a bad parameter (named, with its range).
    """

    def __init__(self, node_name='controller_node', **kwargs):
        super().__init__(node_name, **kwargs)
        self._lock = threading.Lock()
        self.params = NodeParameters(self, PARAMS, _defaults, self._on_gains)
        prm = self.params
        self.platform = prm.platform
        self.executor_kind = prm['executor']
        self.kp_limit = stable_kp_max(self.platform, prm['law'])
        self._check_kp(prm['kp_per_m2'], ParameterError)
        try:
            self.core = ControllerCore(self.platform, {p.name: prm[p.name] for p in PARAMS})
        except InputError as exc:
            name = 'identify_bulk_modulus' if prm['identify_bulk_modulus'] and \
                prm['law'] == 'p' else 'law'
            text = f'parameter {exc}' if name != 'law' else f'parameter law: {exc}'
            raise ParameterError(text, name=name) from None
        self.law, self.guard, self.gate = self.core.law, self.core.guard, self.core.gate
        self.model_based = self.core.model_based
        self.sync = self.core.sync
        self.counts = self.core.counts          # the core's and the node's (time jumps)
        self.rejects = ros_io.RejectLog(self.get_logger())
        runtime.guard_clock(self, self.rejects)
        self._cmd_msg = ros_io.leg_vector_msg(np.zeros(6))

        self.pub_command = self.create_publisher(Float64MultiArray, 'valve_command', qos.LOOP)
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        self.sub_setpoint = self.create_subscription(Float64MultiArray, 'leg_length_setpoint',
                                                     self._on_setpoint, qos.LOOP)
        self.create_subscription(Float64MultiArray, 'leg_force_feedforward',
                                 self._on_feedforward, qos.LOOP)
        self.sub_state = self.create_subscription(Float64MultiArray, 'leg_state',
                                                  self._on_leg_state, qos.LOOP)
        self._command_sinks = []            # composed: the plant in this process (link_plant)
        self._valve_plant = None            # composed: the law in the valve loop
        self._publish_command = self.pub_command.publish
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.sync:
            self.create_timer(min(0.01, prm['sync_timeout_s'] / 4.0), self._on_sync_timer,
                              clock=steady)
        self.create_timer(prm['diagnostics_period_s'], self._publish_diag, clock=steady)
        self._jump_handle = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False), post_callback=self._on_time_jump)
        limit = 'not analysed' if self.kp_limit is None else f'stable below {self.kp_limit:.4g}'
        self.get_logger().info(f'controller_node: law {self.law.name}, kp = {self.law.kp:g} '
                               f'1/m^2 ({limit}), sync_setpoints {self.sync}')
        preset = _preset_kp(self.platform, prm['law'])
        if 'kp_per_m2' not in self._parameter_overrides and self.law.kp != preset:
            self.get_logger().warning(
                f"controller_node: the preset's gain {preset:g} 1/m^2 for law {self.law.name} "
                f'is above its stable limit {self.kp_limit:.4g} 1/m^2 on this platform; using '
                f'{self.law.kp:.4g}')

    # -- parameters ---------------------------------------------------------------------------
    def _check_kp(self, kp, error):
        """Refuse a gain above the stable limit (``error``: the exception class to raise)."""
        if self.kp_limit is not None and kp > self.kp_limit:
            raise error(f'parameter kp_per_m2 = {kp:g} 1/m^2 is above the stable limit '
                        f'{self.kp_limit:.4g} 1/m^2 of law {self.params["law"]} on this platform '
                        '(linear analysis of every oil-spring mode inside the valve lap, '
                        f'stewart_control.gain_limits); allowed [0, {self.kp_limit:.4g}] 1/m^2',
                        **({'name': 'kp_per_m2', 'value': kp,
                            'allowed': f'[0, {self.kp_limit:.4g}] 1/m^2'}
                           if error is ParameterError else {}))

    @runtime.serialized
    def _on_gains(self, changed):
        if 'kp_per_m2' in changed:
            self._check_kp(changed['kp_per_m2'], ValueError)
        gains = self.core.set_parameters(changed)   # validated before any is applied
        host = self._loop_host()
        if host is not None:
            host.set_controller_parameters(changed)
        if gains:
            self.get_logger().info(f'controller_node: gains {gains}')

    # -- inputs -------------------------------------------------------------------------------
    def _now_ns(self):
        return self.get_clock().now().nanoseconds

    @runtime.serialized
    def _on_time_jump(self, jump):
        self.counts['time jumps'] += 1
        self.get_logger().warning('controller_node: the clock jumped back; the loop resumes '
                                  '(fade-in from the measured lengths)',
                                  throttle_duration_sec=1.0)

    @runtime.serialized
    def _on_setpoint(self, msg):
        try:
            sp = ros_io.read_leg_vector(msg)
            if self._valve_plant is not None:       # the law runs in the valve loop
                self._valve_plant.valve_setpoint(self.guard.check(sp))
                self.counts['setpoints'] += 1
                return
            due = self.core.on_setpoint(sp, self._now_ns())
        except (ros_io.MessageError, StewartError) as exc:
            self.rejects.reject('leg_length_setpoint', exc)
            return
        self._answer_all(due)

    @runtime.serialized
    def _on_feedforward(self, msg):
        try:
            ff = ros_io.read_feedforward(msg)
        except ros_io.MessageError as exc:
            self.rejects.reject('leg_force_feedforward', exc)
            return
        self._answer_all(self.core.on_feedforward(ff, self._now_ns()))

    @runtime.serialized
    def _on_leg_state(self, msg):
        try:
            y = ros_io.read_leg_state(msg, allow_nonfinite=True)
        except ros_io.MessageError as exc:
            self.rejects.reject('leg_state', exc)
            return
        self._answer_all(self.core.on_sample(y, time.monotonic()))

    @runtime.serialized
    def _on_sync_timer(self):
        due = self.core.on_timer(time.monotonic())
        if due:
            self.get_logger().warning(
                'controller_node: no new setpoint within sync_timeout_s; answering with the '
                'latest (until setpoints arrive again)', throttle_duration_sec=1.0)
        self._answer_all(due)

    # -- the control step ---------------------------------------------------------------------
    def _answer_all(self, samples):
        for y in samples:
            self._answer(y)

    def _answer(self, y):
        u = self.core.answer(y, self._now_ns())
        self._log_transition(self.core.transition)
        self._publish_command(ros_io.leg_vector_msg(u, self._cmd_msg))
        for sink in self._command_sinks:
            sink(self._cmd_msg)

    def _log_transition(self, transition):
        if transition == 'tracking':
            self.get_logger().info('controller_node: tracking the setpoint')
        elif transition == 'holding':
            self.get_logger().warning(
                'controller_node: setpoint stale or absent; holding the measured lengths',
                throttle_duration_sec=1.0)

    def link_plant(self, take_command, publish=None):
        """Answer a plant in this process directly (a composed process; the plant's
        ``link_controller``, :meth:`stewart_sim.plant_node.PlantNode.link_controller` or
        :meth:`stewart_sim.plant_node.BridgePlantNode.link_controller`): ``leg_state`` comes
        through :meth:`take_leg_state` instead of the DDS subscription (dropped: a second copy
        of every sample), and each ``valve_command`` also goes to ``take_command(msg)``. Both
        topics are still published for the rest of the graph (monitors, a recorder).

        :param publish: optional ``publish(publisher, make_msg)`` that publishes
            ``valve_command`` later from another thread (the bridge's publisher thread: no DDS
            write and no message built in its valve loop; ``make_msg()`` builds the message of
            this command). Default: published at once.
        """
        if self.sub_state is not None:
            self.destroy_subscription(self.sub_state)
            self.sub_state = None
        self._command_sinks.append(take_command)
        if publish is not None:
            pub = self.pub_command

            def publish_later(msg):
                u = self.core.command           # a new array each sample: no copy needed
                publish(pub, lambda: ros_io.leg_vector_msg(u))
            self._publish_command = publish_later

    def link_valve_process(self, plant):
        """Run this controller's law in the bridge's valve-loop process (a composed process
        with ``--valve-process``; :meth:`stewart_sim.plant_node.BridgePlantNode.
        link_valve_process`): the law, the guard's rate limits and fade-in and the setpoint's
        freshness run there on every sensor packet (:class:`~stewart_control.controller_core.
        ControllerCore`, built from this node's parameter values). This node keeps its
        parameters (gain changes are checked here, then applied there too), checks each
        setpoint against the stroke (a refused one never reaches the loop) and hands it to
        the loop, publishes the loop's ``valve_command`` for the graph and the loop's core on
        ``diagnostics``. The DDS ``leg_state`` subscription is dropped.
        """
        if self.sync:
            raise ParameterError('parameter sync_setpoints = true is for lockstep; the valve-loop'
                                 ' process runs in real time; allowed false',
                                 name='sync_setpoints')
        if self.model_based:
            raise ParameterError('parameter law = model_based needs leg_force_feedforward, which'
                                 ' the valve-loop process does not take; allowed p, '
                                 'pressure_feedback, modal_pressure_feedback', name='law')
        if self.sub_state is not None:
            self.destroy_subscription(self.sub_state)
            self.sub_state = None
        self._valve_plant = plant
        pub = self.pub_command

        def publish_command(u):
            plant.publish_later(pub, lambda: ros_io.leg_vector_msg(u))
        plant.take_loop_commands(publish_command)
        plant.link_valve_process(self)

    def _loop_host(self):
        plant = self._valve_plant
        host = None if plant is None else plant.host
        return host if host is not None and getattr(host, 'alive', False) else None

    def link_kinematics(self):
        """Take setpoints from a kinematics node in this process directly (a composed process;
        :meth:`stewart_control.kinematics_node.KinematicsNode.link_setpoints`): the DDS
        ``leg_length_setpoint`` subscription is dropped (a second copy of every setpoint).

        :returns: ``take_setpoint(msg)``, for the kinematics node.
        """
        if self.sub_setpoint is not None:
            self.destroy_subscription(self.sub_setpoint)
            self.sub_setpoint = None
        return self.take_setpoint

    def take_setpoint(self, msg):
        """A ``leg_length_setpoint`` message from the kinematics node in this process."""
        self._on_setpoint(msg)

    def take_leg_state(self, msg):
        """A ``leg_state`` message from the plant in this process (checked as from DDS)."""
        self._on_leg_state(msg)

    # -- diagnostics --------------------------------------------------------------------------
    @runtime.serialized
    def _publish_diag(self):
        host = self._loop_host()
        values = None
        if host is not None:
            try:
                values = host.controller_status()
                values['setpoints'] = self.counts['setpoints']   # checked here, then handed on
                values['law runs in'] = f'the valve-loop process (pid {host.pid})'
            except StewartError:
                values = None
        self._publish_status(values if values is not None else self.core.status())

    def _publish_status(self, values):
        """Publish the controller's diagnostics from a core status (:meth:`ControllerCore.status
        <stewart_control.controller_core.ControllerCore.status>`).
        """
        sync_lost = values.pop('sync lost')
        level, text = ros_io.OK, 'tracking the setpoint'
        if not values.get('samples'):
            level, text = ros_io.WARN, 'no leg_state received yet'
        elif values['holding']:
            level, text = ros_io.WARN, 'setpoint stale or absent: holding the measured lengths'
        elif values['leg faults']:
            level, text = ros_io.ERROR, 'leg fault: non-finite input, valve at null'
        elif sync_lost:
            level, text = ros_io.WARN, 'sync_setpoints: timed out, using the latest setpoint'
        elif self.rejects.total:
            level, text = ros_io.WARN, f'{self.rejects.total} rejected message(s)'
        if self.kp_limit is not None:
            values['stable kp limit [1/m^2]'] = self.kp_limit
        values.update(dict(self.counts))
        values.update(self.rejects.values())
        status = ros_io.diagnostic_status(f'{self.get_name()}: controller', level, text, values)
        self.pub_diag.publish(ros_io.diagnostic_array([status], self._now_ns()))


def main(args=None):
    """Run the controller node until shutdown; exit status 2 on a bad parameter."""
    return runtime.run_node(ControllerNode, 'controller_node', args)


if __name__ == '__main__':
    sys.exit(main())
