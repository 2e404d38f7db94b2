# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The controller's per-sample work without ROS: the law, the setpoint guard and gate.

:class:`ControllerCore` is what :class:`stewart_control.controller_node.ControllerNode` runs for
every ``leg_state`` sample, and what the bridge's valve-loop process
(:mod:`stewart_sim.bridge.valve_process`) runs next to the unit's socket: one implementation of
"a setpoint and a sample in, one spool command out". It is built from the controller node's
parameter values (a ``{name: value}`` dict, every name of
:data:`stewart_control.controller_node.PARAMS`, already range-checked), so a process without
ROS builds the same law with the same gains and limits.

Times: ``now_ns`` is the clock the setpoint's freshness is judged on [ns] (ROS time in the
node, the monotonic clock in the valve-loop process); ``wall_s`` the wall clock of the sync
gate [s].
"""

import collections

import numpy as np

from stewart_control.estimators import AdaptiveBulkModulusLaw
from stewart_control.feedforward import friction
from stewart_control.laws import make_law
from stewart_control.setpoint import SetpointGate, SetpointGuard
from stewart_platform.conventions import LEG_NAMES
from stewart_platform.errors import InputError
from stewart_platform.hydraulics import static_pressures

#: Gain parameters and the law attribute each sets.
GAIN_PARAMS = {'kp_per_m2': 'kp', 'kq_m2ps': 'kq', 'kff': 'kff'}

#: The guard's run-time parameters, in SetpointGuard.set_limits order.
GUARD_PARAMS = ('stroke_margin_m', 'max_setpoint_velocity_mps', 'max_setpoint_acceleration_mps2',
                'engage_time_s', 'engage_threshold_m', 'resume_gap_s')


class ControllerCore:
    """The law, the setpoint guard and the setpoint gate of one controller.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param values: the controller's parameter values ``{name: value}``.
    :raises InputError: on a law that cannot be built (named).
    """

    def __init__(self, platform, values):
        self.platform = platform
        self.values = dict(values)
        options = {}
        if values['law'] == 'model_based':
            options = {'kq': values['kq_m2ps'], 'kff': values['kff']}
        self.law = make_law(values['law'], platform, kp=values['kp_per_m2'], **options)
        if values['identify_bulk_modulus']:
            if values['law'] == 'p':
                raise InputError('identify_bulk_modulus = true needs a law with pressure '
                                 'feedback, not p')
            self.law = AdaptiveBulkModulusLaw(self.law, platform)
        self.model_based = values['law'] == 'model_based'
        self.sync = bool(values['sync_setpoints'])
        geo = platform.geometry
        self.guard = SetpointGuard(geo.l_min, geo.l_max, period_s=platform.control.sample_period)
        self.guard.set_limits(*(values[n] for n in GUARD_PARAMS))
        self.gate = SetpointGate(values['setpoint_timeout_s'], self.sync, values['sync_every_n'],
                                 values['sync_timeout_s'], self.model_based, guard=self.guard)
        self.command = np.zeros(6)
        self.counts = collections.Counter()

    # -- gains and limits ---------------------------------------------------------------------
    def set_parameters(self, changed):
        """Apply changed run-time parameters ``{name: value}`` (gains, the guard's limits),
        each validated before any applies.

        :returns: the gains applied ``{law attribute: value}``.
        :raises ValueError: a gain the law does not have, or a value the law refuses.
        """
        gains = {GAIN_PARAMS[k]: v for k, v in changed.items() if k in GAIN_PARAMS}
        unknown = [k for k in gains if k not in self.law.gain_names]
        if unknown:
            raise ValueError(f'law {self.law.name} has no gain {unknown[0]} (its gains: '
                             f'{", ".join(self.law.gain_names)})')
        if any(k in changed for k in GUARD_PARAMS):
            merged = {k: changed.get(k, self.values[k]) for k in GUARD_PARAMS}
            self.guard.set_limits(*(merged[k] for k in GUARD_PARAMS))
        if gains:
            self.law.set_gains(**gains)
        self.values.update(changed)
        return gains

    # -- inputs (each returns the samples to answer now, see SetpointGate) -------------------
    def on_setpoint(self, setpoint, now_ns):
        """A ``leg_length_setpoint`` (6,) [m].

        :raises stewart_control.setpoint.RejectError: a leg outside the stroke (``'stroke'``).
        """
        sp = self.guard.check(setpoint)
        self.counts['setpoints'] += 1
        return self.gate.on_setpoint(sp, now_ns)

    def on_feedforward(self, ff, now_ns):
        """A ``leg_force_feedforward`` (6, 2): force [N], desired leg velocity [m/s]."""
        force, ldot = ff[:, 0], ff[:, 1]
        p_ff = static_pressures(self.platform, force + friction(self.platform, ldot))
        self.counts['feed-forwards'] += 1
        return self.gate.on_feedforward(np.column_stack([p_ff, ldot]), now_ns)

    def on_sample(self, y, wall_s):
        """A ``leg_state`` sample (6, 3)."""
        self.counts['samples'] += 1
        return self.gate.on_sample(y, wall_s)

    def on_timer(self, wall_s):
        """The sync gate's timeout check."""
        return self.gate.on_timer(wall_s)

    # -- the control step ---------------------------------------------------------------------
    def answer(self, y, now_ns):
        """The spool command (6,) in [-1, 1] for sample ``y`` (6, 3); :attr:`transition` is
        the gate's (``'tracking'``, ``'holding'`` or ``''``).
        """
        l_d, ff = self.gate.inputs(y, now_ns)
        u = self.law.update(l_d, y, ff)
        if self.guard.command_weight != 1.0:
            u = self.guard.command_weight * u           # a resumed loop fades its command in
        # belt and braces: nothing outside [-1, 1] and nothing non-finite ever leaves
        u = np.clip(np.where(np.isfinite(u), u, 0.0), -1.0, 1.0)
        self.command = u
        if np.any(self.law.fault):
            self.counts['faulted samples'] += 1
        return u

    @property
    def transition(self):
        """The gate's change of state on the latest answered sample."""
        return self.gate.transition

    # -- diagnostics --------------------------------------------------------------------------
    def status(self):
        """A snapshot for diagnostics ``{key: value}`` (SI units)."""
        law = self.law
        values = {'law': law.name, 'kp [1/m^2]': law.kp, 'sync_setpoints': self.sync,
                  'holding': self.gate.holding,
                  'leg faults': ''.join(LEG_NAMES[i] for i in np.flatnonzero(law.fault)),
                  'last command': self.command.copy()}
        if self.model_based:
            values.update({'kq [m^2/s]': law.kq, 'kff': law.kff})
        if hasattr(law, 'estimator'):
            values['bulk modulus estimate [Pa]'] = law.estimator.beta
        if self.gate.latched is not None:
            values['held lengths [m]'] = self.gate.latched.copy()
        values['engaging'] = self.guard.engaging
        values['sync lost'] = self.gate.sync_lost
        values.update({f'setpoint {k}': v for k, v in self.guard.counts.items() if v})
        values.update(dict(self.counts))
        values.update({k: v for k, v in self.gate.counts.items() if v})
        return values
