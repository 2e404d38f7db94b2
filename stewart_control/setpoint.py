# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Setpoint logic of the nodes, ROS-free: pose sources, the leg-setpoint rate limiter, and the
controller's hold, latch and sync gate.

* :class:`PoseSource` evaluates a trajectory generator one sample at a time (the trajectory
  node publishes it; a reference computation calls it with the same times and gets the node's
  poses bit for bit).
* :class:`RateLimiter` limits the leg-length setpoint's velocity and acceleration between
  successive commands (the kinematics node).
* :class:`SetpointGate` decides which setpoint the controller's law gets at each ``leg_state``
  sample (the fresh setpoint, or the measured lengths latched and held while it is stale or
  absent) and, with ``sync``, when a sample is answered (only after a new setpoint arrived).

Times: ``now_ns`` is the node's ROS time [ns] (sim time under ``use_sim_time``); ``wall_s`` a
monotonic wall clock [s].
"""

import math

import numpy as np

from stewart_control import trajectories
from stewart_platform.errors import InputError

#: Trajectory generators of :class:`PoseSource`.
GENERATORS = ('sine', 'step', 'chirp', 'csv')
#: Longest command interval the rate limiter and the differences use [s].
LIMITER_MAX_DT_S = 0.1


class PoseSource:
    """A pose generator evaluated one sample at a time (ROS-free).

    :param generator: one of :data:`GENERATORS`.
    :param centre: centre pose (6,) [m, rad].
    :param options: the generator's options, named as the node parameters.
    :raises stewart_platform.errors.InputError: on a bad option or CSV file.
    """

    def __init__(self, generator, centre, **options):
        self.generator = generator
        self.centre = np.array(centre, dtype=np.float64)
        self.options = options
        self.csv = None
        if generator == 'csv':
            path = options.get('csv_path', '')
            if not path:
                raise InputError('generator csv needs csv_path (a file of t, x, y, z, roll, '
                                 'pitch, yaw)')
            self.csv = trajectories.from_csv(path)
        elif generator not in GENERATORS:
            raise InputError(f'generator {generator!r} is not one of '
                             f'{", ".join(GENERATORS)}')
        self.pose_at(0.0)

    @property
    def end_s(self):
        """Time after which a CSV trajectory holds its last pose [s] (``inf`` otherwise)."""
        return float(self.csv.t[-1]) if self.csv is not None else float('inf')

    def pose_at(self, tau):
        """Return the pose (6,) [m, rad] at trajectory time ``tau`` [s]."""
        o = self.options
        t = np.array([float(tau)])
        if self.generator == 'sine':
            traj = trajectories.sine(t, o['axis'], o['amplitude'], o['frequency_hz'],
                                     self.centre, o['phase_rad'],
                                     smooth_start_s=o['smooth_start_s'])
        elif self.generator == 'step':
            traj = trajectories.step(t, o['axis'], o['amplitude'], o['step_time_s'],
                                     self.centre, rise_s=o['rise_s'])
        elif self.generator == 'chirp':
            traj = trajectories.chirp(t, o['axis'], o['amplitude'], o['f0_hz'], o['f1_hz'],
                                      self.centre, duration_s=o['sweep_duration_s'],
                                      method=o['chirp_method'], phase=o['phase_rad'],
                                      smooth_start_s=o['smooth_start_s'])
        else:
            csv = self.csv
            return np.array([np.interp(tau, csv.t, csv.poses[:, j]) for j in range(6)])
        return traj.poses[0]


class RateLimiter:
    """Leg-length setpoint velocity / acceleration limiter (see the module docstring).

    Unclamped, the output is the target itself (bit for bit). Once a limit acts the output lags
    (``lagging``) and the braking speed also applies until the target is reached: the fastest
    speed from which steps of ``a_max dt`` stop within the remaining error ``e``,
    ``a_max dt (sqrt(1/4 + 2 e / (a_max dt^2)) - 1/2)`` (about ``sqrt(2 a_max e)``). The
    acceleration limit needs a velocity, so it starts with the third command.
    """

    def __init__(self):
        self.prev = None            # (6,) last output [m]
        self.velocity = None        # (6,) last output velocity [m/s], None: not known yet
        self.lagging = False
        self.limited = 0

    def reset(self):
        """Forget the history (the next target passes unchanged)."""
        self.prev, self.velocity, self.lagging = None, None, False

    def __call__(self, target, dt, v_max, a_max, low, high):
        """Return the setpoint (6,) [m] for ``target`` (6,) [m], ``dt`` [s] after the last one.

        :param v_max: largest leg speed [m/s] (0: none); :param a_max: [m/s^2] (0: none).
        :param low, high: the output is clipped to this stroke [m] when a limit acts.
        """
        if self.prev is None or dt <= 0.0:
            self.prev, self.velocity, self.lagging = target.copy(), None, False
            return target
        if dt > LIMITER_MAX_DT_S:
            dt, self.velocity = LIMITER_MAX_DT_S, None   # a gap: the velocity is not known
        err = target - self.prev
        e_max = float(np.max(np.abs(err)))
        v = err / dt
        scale = 1.0
        if v_max > 0.0 and e_max > v_max * dt:
            scale = v_max * dt / e_max
        if self.lagging and a_max > 0.0 and e_max > 0.0:
            # the fastest speed that can still stop within e_max in steps of a_max dt
            step = a_max * dt
            brake = step * (math.sqrt(0.25 + 2.0 * e_max / (step * dt)) - 0.5)
            scale = min(scale, brake * dt / e_max)
        clamped = scale < 1.0
        if clamped:
            v = v * scale
        if a_max > 0.0 and self.velocity is not None:
            dv = v - self.velocity
            dv_max = float(np.max(np.abs(dv)))
            if dv_max > a_max * dt:
                v = self.velocity + dv * (a_max * dt / dv_max)
                clamped = True
        if clamped:
            out = np.clip(self.prev + v * dt, low, high)
            self.limited += 1
        else:
            out = target
        self.lagging = clamped
        self.velocity = (out - self.prev) / dt
        self.prev = out.copy()
        return out


class SetpointGate:
    """The controller's choice of setpoint per ``leg_state`` sample, and its sync gate.

    Freshness: a setpoint (and a feed-forward) is fresh while ``|now - arrival| <= timeout_s``
    (ROS time). Otherwise the gate latches the measured leg lengths once, when the setpoint goes
    stale (or before the first setpoint ever), and the law tracks them until a fresh setpoint
    arrives (:attr:`holding`). ``model_based`` without a fresh feed-forward gets
    ``P_c,ff = P_c`` (measured) and no velocity feed-forward.

    Sync (``sync``): a sample is answered only after a new setpoint (and, for ``model_based``
    once a feed-forward has been seen, a new feed-forward) has arrived since the previous one;
    it waits in :attr:`pending`. With ``sync_every`` = n > 1 only samples 0, n, 2n, ... (counted
    from the first) wait. A sample that waits longer than ``sync_timeout_s`` (wall clock) is
    answered with what there is, and later samples at once until setpoints arrive again
    (:attr:`sync_lost`). A new sample while one waits answers the waiting one first.

    Each input method returns the samples (``(6, 3)`` arrays) to answer now, in order; the
    caller computes the command of each with :meth:`inputs`.

    :param timeout_s: setpoint and feed-forward age limit [s].
    :param sync: the sync gate on.
    :param sync_every: with ``sync``: wait on every n-th sample only.
    :param sync_timeout_s: longest wall-clock wait of a sample [s].
    :param model_based: the law uses the feed-forward.
    """

    def __init__(self, timeout_s, sync=False, sync_every=1, sync_timeout_s=0.5,
                 model_based=False):
        self.timeout_s = float(timeout_s)
        self.sync = bool(sync)
        self.sync_every = int(sync_every)
        self.sync_timeout_s = float(sync_timeout_s)
        self.model_based = bool(model_based)
        self.setpoint = None               # (6,) [m]
        self.setpoint_ns = None            # ROS time of its arrival
        self.feedforward = None            # (6, 2): P_c,ff [Pa], l_dot_d [m/s]
        self.feedforward_ns = None
        self.latched = None                # l_d held while the setpoint is stale / absent
        self.holding = True
        self.sync_lost = False
        self.pending = None                # a sample waiting for its setpoint (sync)
        self.pending_wall = 0.0
        self.samples = 0
        self.counts = {'holds': 0, 'no feed-forward': 0, 'sync fallbacks': 0,
                       'sync timeouts': 0}
        self._new_setpoint = False
        self._new_feedforward = False
        self._seen_feedforward = False

    # -- inputs -------------------------------------------------------------------------------
    def on_setpoint(self, setpoint, now_ns):
        """A valid setpoint (6,) [m] arrived at ROS time ``now_ns``; returns samples to answer."""
        self.setpoint, self.setpoint_ns = setpoint, now_ns
        self._new_setpoint = True
        self.sync_lost = False
        return self._release()

    def on_feedforward(self, feedforward, now_ns):
        """A valid feed-forward (6, 2) (``P_c,ff`` [Pa], ``l_dot_d`` [m/s]) arrived."""
        self.feedforward, self.feedforward_ns = feedforward, now_ns
        self._new_feedforward = True
        self._seen_feedforward = True
        return self._release()

    def on_sample(self, y, wall_s):
        """A valid ``leg_state`` sample (6, 3) at wall time ``wall_s``; returns the samples to
        answer.
        """
        on_grid = self.samples % self.sync_every == 0
        self.samples += 1
        out = []
        if self.pending is not None:
            # a new sample while one waits: answer the old one now with what there is
            self.counts['sync fallbacks'] += 1
            out.append(self.pending)
            self.pending = None
        if self.sync and on_grid and not self.sync_lost and not self._inputs_new():
            self.pending, self.pending_wall = y, wall_s
            return out
        out.append(y)
        return out

    def on_timer(self, wall_s):
        """Check the sync wait at wall time ``wall_s``: a sample waiting longer than
        ``sync_timeout_s`` is returned (and the gate answers at once until setpoints return).
        """
        if self.pending is not None and wall_s - self.pending_wall > self.sync_timeout_s:
            y, self.pending = self.pending, None
            self.sync_lost = True
            self.counts['sync timeouts'] += 1
            return [y]
        return []

    def _inputs_new(self):
        if not self._new_setpoint:
            return False
        return not (self.model_based and self._seen_feedforward and not self._new_feedforward)

    def _release(self):
        if self.pending is not None and self._inputs_new():
            y, self.pending = self.pending, None
            return [y]
        return []

    # -- the law's inputs ---------------------------------------------------------------------
    def fresh(self, stamp_ns, now_ns):
        """Whether an input that arrived at ``stamp_ns`` is fresh at ``now_ns``."""
        if stamp_ns is None:
            return False
        return abs((now_ns - stamp_ns) * 1e-9) <= self.timeout_s

    def inputs(self, y, now_ns):
        """The law's ``(l_d (6,) [m], feed-forward (6, 2) or None)`` for sample ``y`` (6, 3).

        Consumes the "new" flags of the sync gate. :attr:`transition` is ``'tracking'`` or
        ``'holding'`` when the gate changed state on this sample, else ``''``.
        """
        self.transition = ''
        if self.fresh(self.setpoint_ns, now_ns):
            l_d = self.setpoint
            self.latched = None
            if self.holding:
                self.holding = False
                self.transition = 'tracking'
        else:
            if self.latched is None:
                self.latched = y[:, 0].copy()
                self.counts['holds'] += 1
                self.transition = 'holding'
            self.holding = True
            l_d = self.latched
        ff = None
        if self.model_based:
            if not self.holding and self.fresh(self.feedforward_ns, now_ns):
                ff = self.feedforward
            else:
                ff = np.column_stack([y[:, 2], np.zeros(6)])
                self.counts['no feed-forward'] += 1
        self._new_setpoint = False
        self._new_feedforward = False
        return l_d, ff
