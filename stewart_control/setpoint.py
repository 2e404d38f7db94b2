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
* :class:`SetpointGuard` is the controller's own check of what it tracks: the stroke, the rate
  limits, the fade-in when the loop engages or resumes (whoever publishes the setpoint).
* :class:`StampPolicy` and :class:`PosePlayout` are the kinematics node's pose input: the rules
  for stamps against the node's clock, and the interpolation of the poses at the control rate.

Times: ``now_ns`` is the node's ROS time [ns] (sim time under ``use_sim_time``); ``wall_s`` a
monotonic wall clock [s].
"""

import collections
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
                 model_based=False, guard=None):
        self.timeout_s = float(timeout_s)
        self.sync = bool(sync)
        self.sync_every = int(sync_every)
        self.sync_timeout_s = float(sync_timeout_s)
        self.model_based = bool(model_based)
        self.guard = guard                 # a SetpointGuard, or None
        self.transition = ''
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
        if self.guard is not None:
            self.guard.on_target(setpoint, self.samples)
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
        if self.guard is not None:
            l_d = self.guard.shape(l_d, y[:, 0], self.holding, self.transition, now_ns)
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


class RejectError(InputError):
    """An input broken by a rule of this module (a stamp, a stroke).

    :param reason: the diagnostics counter key, e.g. ``'stale'``, ``'order'``, ``'stroke'``.
    """

    def __init__(self, message, reason):
        super().__init__(message)
        self.reason = reason


#: A pose stamp broken by a rule of :class:`StampPolicy` (reason ``'stale'``, ``'future'`` or
#: ``'order'``).
StampError = RejectError


class SetpointGuard:
    """The controller's own limits on the setpoint its law tracks, whoever publishes it.

    Per received ``leg_length_setpoint`` (:meth:`check`, then :meth:`on_target`):

    * **stroke**: a setpoint with a leg outside the stroke ``[l_min, l_max]`` (or non-finite)
      is refused (:class:`RejectError`, reason ``'stroke'``); a leg inside the stroke but
      within ``margin_m`` of an end is clipped to ``[l_min + margin_m, l_max - margin_m]``
      when the law gets it (counted ``clipped``, per sample);
    * **rate**: the change from the previous setpoint over the samples between the two
      (at least one) must keep every leg's velocity within ``v_max`` and its change within
      ``a_max`` times that time; a setpoint that breaks either is a step beyond the rate limits:
      from then on the law's setpoint follows it through a :class:`RateLimiter` (``v_max``,
      ``a_max``, one control period per sample) until it has caught up (counted ``rate
      limited``). A setpoint within the limits passes unchanged, bit for bit.

    Per ``leg_state`` sample (:meth:`shape`, from :meth:`SetpointGate.inputs`):

    * **engage**: when the law goes from holding to tracking, or the loop resumes (the node's
      time jumped back, or advanced more than ``resume_gap_s`` between two samples, or a
      measured leg jumped more than :data:`MEASURED_JUMP_M` between two samples: a stopped and
      continued process, whose clock may lag its first samples; a restarted plant), and the
      setpoint is more than ``engage_threshold_m`` from where the law's setpoint is (the held
      lengths; the measured ones after a resume, or when the held lengths are more than
      ``engage_threshold_m`` from the measured ones: the platform was moved meanwhile by
      someone else, counted ``stale holds``), the law's setpoint fades from there to the
      setpoint over ``engage_s`` (a smoothstep ``3 w^2 - 2 w^3`` of the elapsed samples), then
      tracks it exactly (counted ``engages``, ``resumes``). After a resume the law's command is
      faded in the same way (:attr:`command_weight`): the valves were at their safe state
      (null) and the pressures are off their static values, so even a zero position error can
      command a full opening through the pressure term.

    :param l_min, l_max: the stroke [m]; :param margin_m: [m].
    :param v_max: [m/s]; :param a_max: [m/s^2] (0: that limit off).
    :param period_s: the control period [s].
    :param engage_s: fade-in time [s]; :param engage_threshold_m: [m].
    :param resume_gap_s: [s] of the node's time between two samples.
    """

    #: Relative tolerance of the rate checks (a setpoint limited upstream to the same limits
    #: must pass).
    TOLERANCE = 1e-6

    #: A jump of a measured leg length between two answered samples larger than this [m] is a
    #: resumed loop too (samples were missed: a leg moves at most about 1 mm per 1 ms sample).
    MEASURED_JUMP_M = 0.005

    def __init__(self, l_min, l_max, margin_m=0.005, v_max=1.0, a_max=200.0, period_s=1e-3,
                 engage_s=1.0, engage_threshold_m=1e-3, resume_gap_s=0.1):
        self.l_min, self.l_max = float(l_min), float(l_max)
        self.set_limits(margin_m, v_max, a_max, engage_s, engage_threshold_m, resume_gap_s)
        self.period_s = float(period_s)
        self.limiter = RateLimiter()
        self.counts = {'clipped': 0, 'rate limited': 0, 'limited samples': 0, 'engages': 0,
                       'resumes': 0, 'stale holds': 0}
        self.engaging = False
        self.limiting = False
        self.command_weight = 1.0        # factor of the law's command (a resume fades it in)
        self._resumed = False
        self.out = None                  # the law's setpoint of the last sample
        self.velocity = None
        self.last_ns = None
        self.last_measured = None
        self._target = None
        self._target_sample = 0
        self._target_v = None
        self._start = None
        self._n = 0

    def set_limits(self, margin_m, v_max, a_max, engage_s, engage_threshold_m, resume_gap_s):
        """Change the limits (run-time parameters)."""
        self.margin = float(margin_m)
        self.v_max, self.a_max = float(v_max), float(a_max)
        self.engage_s = float(engage_s)
        self.engage_threshold = float(engage_threshold_m)
        self.resume_gap_ns = int(round(float(resume_gap_s) * 1e9))

    @property
    def low(self):
        """Lowest setpoint the law gets [m]."""
        return self.l_min + self.margin

    @property
    def high(self):
        """Highest setpoint the law gets [m]."""
        return self.l_max - self.margin

    def check(self, setpoint):
        """Return the setpoint (6,) if every leg is inside the stroke (it is clipped to the
        margin when the law gets it, :meth:`shape`).

        :raises RejectError: reason ``'stroke'``.
        """
        sp = np.asarray(setpoint, dtype=np.float64)
        bad = ~((sp >= self.l_min) & (sp <= self.l_max))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise RejectError(f'leg {"ABCDEF"[i] if i < 6 else i} setpoint {sp[i]:.6g} m is '
                              f'outside the stroke [{self.l_min:g}, {self.l_max:g}] m',
                              'stroke')
        return sp

    def on_target(self, target, sample):
        """A new (checked) setpoint arrived before sample number ``sample``: the rate check."""
        v = None
        if self._target is not None:
            dt = max(1, sample - self._target_sample) * self.period_s
            v = (target - self._target) / dt
            tol = 1.0 + self.TOLERANCE
            bad = self.v_max > 0.0 and float(np.max(np.abs(v))) > self.v_max * tol
            if self.a_max > 0.0 and self._target_v is not None:
                bad |= float(np.max(np.abs(v - self._target_v))) > self.a_max * dt * tol
            if bad and not self.limiting:
                self.limiting = True
                self.counts['rate limited'] += 1
                self.limiter.prev = None if self.out is None else self.out.copy()
                self.limiter.velocity = None if self.velocity is None else self.velocity.copy()
                self.limiter.lagging = True
        self._target, self._target_sample, self._target_v = target, sample, v

    def shape(self, l_d, measured, holding, transition, now_ns):
        """The law's setpoint (6,) for this sample (see the class docstring).

        :param l_d: what the gate chose (the setpoint, or the held lengths).
        :param measured: measured leg lengths (6,) [m].
        :param holding: the gate holds; :param transition: the gate's transition this sample.
        :param now_ns: the node's time [ns].
        """
        resumed = self.last_ns is not None and (now_ns < self.last_ns or
                                                now_ns - self.last_ns > self.resume_gap_ns)
        measured = np.asarray(measured, dtype=np.float64)
        if self.last_measured is not None and np.all(np.isfinite(measured)) and \
                float(np.max(np.abs(measured - self.last_measured))) > self.MEASURED_JUMP_M:
            resumed = True          # samples were missed (the clock may not know it yet)
        self.last_ns = now_ns
        if np.all(np.isfinite(measured)):
            self.last_measured = measured.copy()
        if resumed:
            self.counts['resumes'] += 1
        if holding:
            self.engaging = self.limiting = False
            self.command_weight = 1.0
            out = l_d
        else:
            if transition == 'tracking' or resumed:
                start = measured if (resumed or self.out is None) else self.out
                if not resumed and np.all(np.isfinite(measured)) and \
                        float(np.max(np.abs(start - measured))) > self.engage_threshold:
                    # the held lengths are stale: the platform was moved meanwhile by someone
                    # whose commands won (a hardware bridge's engage ramp): fade from where it is
                    start = measured
                    self.counts['stale holds'] += 1
                self.engaging = False
                if float(np.max(np.abs(l_d - start))) > self.engage_threshold and \
                        self.engage_s > 0.0:
                    self.engaging, self._start, self._n = True, start.copy(), 0
                    self._resumed = resumed
                    self.counts['engages'] += 1
            base = np.clip(l_d, self.low, self.high)
            if not np.array_equal(base, l_d):
                self.counts['clipped'] += 1
            self.command_weight = 1.0
            if self.engaging:
                self._n += 1
                w = self._n * self.period_s / self.engage_s
                if w >= 1.0:
                    self.engaging = False
                else:
                    s = w * w * (3.0 - 2.0 * w)
                    base = self._start + s * (l_d - self._start)
                    if self._resumed:
                        self.command_weight = s
            out = base
            if self.limiting:
                out = self.limiter(base, self.period_s, self.v_max, self.a_max, self.low,
                                   self.high)
                self.counts['limited samples'] += 1
                if not self.limiter.lagging and np.array_equal(out, base):
                    self.limiting = False
        self.velocity = None if self.out is None else (out - self.out) / self.period_s
        self.out = np.array(out, dtype=np.float64)
        return out


# == the pose input: stamp rules and the playout =============================================

#: Interpolation methods of :class:`PosePlayout` (``'none'`` in the kinematics node: one setpoint
#: per accepted pose, no playout).
PLAYOUT_METHODS = ('hold', 'linear', 'cubic')


class StampPolicy:
    """The rules for pose stamps against the node's own clock (sim or wall), ROS-free.

    A stamp says when the pose is wanted, on the receiving node's clock. Per pose, in order:

    1. ``0`` means "now": the node's time at arrival is used (kind ``'now'``); while the
       node's time is 0 itself (sim time before the first sample) it is that time, a stamp of
       this clock.
    2. A stamp within ``tolerance_s`` of the node's time is used as it is (kind ``'clock'``).
    3. A stamp farther away is not on this clock. A lone one is rejected (``'stale'`` when
       behind, ``'future'`` when ahead): a pose delivered late, or a broken stamp. Once
       ``foreign_after`` consecutive stamps have been far away by the same offset (within
       ``tolerance_s`` of each other), the stream is on another clock: its poses are accepted
       and stamped with their arrival time (kind ``'restamped'``); the offset is reported.
    4. Order: a stamp of the publisher's own (kind ``'clock'``) that is not newer than the last
       accepted one is rejected (``'order'``). A stamp the node assigned (``'now'``,
       ``'restamped'``) that is not newer takes the last accepted time and replaces that pose
       (the newest pose for a time wins).

    Nothing can lock the input out: rule 2 bounds an accepted stamp to ``tolerance_s`` ahead of
    the node's time, so rule 4 rejects for at most that long; a jump of the node's clock
    backwards calls :meth:`reset`.

    :param tolerance_s: largest ``|stamp - now|`` of a stamp on this clock [s].
    :param foreign_after: consecutive far stamps with one offset that make a foreign clock.
    """

    def __init__(self, tolerance_s=0.5, foreign_after=3):
        self.tolerance_ns = int(round(float(tolerance_s) * 1e9))
        self.foreign_after = max(1, int(foreign_after))
        self.last_ns = None
        self.offset_ns = None              # offset of the foreign clock while restamping
        self._run = []                     # offsets of the current run of far stamps
        self.counts = {'clock': 0, 'now': 0, 'restamped': 0, 'replaced': 0}

    def reset(self):
        """Forget the last accepted stamp and the foreign clock (the node's clock jumped)."""
        self.last_ns = None
        self.offset_ns = None
        self._run = []

    def apply(self, stamp_ns, now_ns):
        """Return ``(t_ns, kind, replace)`` for a pose stamped ``stamp_ns`` arriving at
        ``now_ns`` (the node's time): the time the pose is for, the rule that applied, and
        whether it replaces the last accepted pose.

        :raises StampError: reason ``'stale'``, ``'future'`` or ``'order'``.
        """
        stamp_ns, now_ns = int(stamp_ns), int(now_ns)
        tol = self.tolerance_ns
        if stamp_ns == 0 and now_ns != 0:
            kind, t_ns = 'now', now_ns
        else:
            offset = stamp_ns - now_ns
            if abs(offset) <= tol:
                kind, t_ns = 'clock', stamp_ns
                self._run = []
                self.offset_ns = None
            else:
                if self._run and abs(offset - self._run[0]) > tol:
                    self._run = []
                self._run = (self._run + [offset])[-self.foreign_after:]
                if len(self._run) < self.foreign_after:
                    reason = 'stale' if offset < 0 else 'future'
                    raise StampError(
                        f'stamp {stamp_ns * 1e-9:.9f} s is {abs(offset) * 1e-9:.6g} s '
                        f'{"behind" if offset < 0 else "ahead of"} this node\'s clock '
                        f'({now_ns * 1e-9:.9f} s; tolerance {tol * 1e-9:g} s)', reason)
                kind, t_ns = 'restamped', now_ns
                self.offset_ns = offset
        replace = False
        if self.last_ns is not None and t_ns <= self.last_ns:
            if kind == 'clock':
                raise StampError(f'stamp {t_ns * 1e-9:.9f} s is not newer than the last '
                                 f'accepted {self.last_ns * 1e-9:.9f} s', 'order')
            t_ns, replace = self.last_ns, True
            self.counts['replaced'] += 1
        self.last_ns = t_ns
        self.counts[kind] += 1
        return t_ns, kind, replace


class _Knot:
    __slots__ = ('t', 'q', 'rate', 'secant', 'ident')

    def __init__(self, t, q, rate, secant, ident):
        self.t, self.q, self.rate, self.secant, self.ident = t, q, rate, secant, ident


def _hermite(u, h, q0, v0, q1, v1):
    """Cubic Hermite value, first and second derivative at ``u`` in [0, 1] of a segment of
    ``h`` seconds from ``(q0, v0)`` to ``(q1, v1)`` (rates per second).
    """
    u2, u3 = u * u, u * u * u
    h00, h10, h01, h11 = 2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2
    q = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1
    d00, d10, d01, d11 = 6 * u2 - 6 * u, 3 * u2 - 4 * u + 1, -6 * u2 + 6 * u, 3 * u2 - 2 * u
    v = (d00 * q0 + d01 * q1) / h + d10 * v0 + d11 * v1
    e00, e10, e01, e11 = 12 * u - 6, 6 * u - 4, -12 * u + 6, 6 * u - 2
    a = (e00 * q0 + e01 * q1) / (h * h) + (e10 * v0 + e11 * v1) / h
    return q, v, a


class PosePlayout:
    """Pose knots ``(t, pose)`` played out at the control rate: no staircase, ROS-free.

    The node adds each accepted pose as a knot at its time ``t`` (:class:`StampPolicy`) and
    evaluates the playout at every control tick ``t_k``, at the playout time
    ``tau_k = max(tau_{k-1}, t_k - D)``. ``D`` is the playout delay: the longest interval
    between the last ``window`` knots, less one control period when the knots are on the tick
    grid (0 for a stream at the control rate, 9 ms for 100 Hz, 16.7 ms for 60 Hz at 1 kHz), at
    most ``max_delay_s``; it grows at once and shrinks by a tenth of the elapsed time. With it a
    stream stamped with its publication time has a knot at or after ``tau`` whenever it is on
    time (:meth:`covered`). Before the second knot the rate is unknown: the playout waits at
    the first knot (unless :meth:`expect` gave it).

    ``method``:

    * ``'hold'``: the newest knot at or before ``tau`` (the staircase of a held setpoint, for
      comparison);
    * ``'linear'``: straight lines between knots (continuous, the velocity steps at knots);
    * ``'cubic'`` (the kinematics node's default): cubic Hermite segments, continuous in pose
      and velocity. The tangent at a knot is its ``rate`` when the publisher gives one (the
      velocity feed-forward), else the secant from the previous knot
      ``(q_j - q_{j-1}) / (t_j - t_{j-1})``, so the curve needs no knot beyond the segment's
      end (latency ``D``). A step in the knots overshoots by up to 15 % of the step in the
      next segment (the rate limiter downstream bounds it).

    A segment runs from the knot where the previous one ended; when the stream starved (the
    playout passed the newest knot: it goes on along the last tangent for at most one interval,
    then holds) or the segment's end knot was replaced, the new segment starts from the
    playout's own state, so the output never jumps. At a knot time the output is the knot, bit
    for bit (a stream at the control rate passes unchanged). Angles are unwrapped against the
    previous knot.

    :param method: one of :data:`PLAYOUT_METHODS`.
    :param period_s: the control period [s].
    :param max_delay_s: the largest playout delay [s].
    :param window: knots whose intervals set the delay.
    """

    def __init__(self, method='cubic', period_s=1e-3, max_delay_s=0.1, window=16):
        if method not in PLAYOUT_METHODS:
            raise InputError(f'interpolation {method!r} is not one of '
                             f'{", ".join(PLAYOUT_METHODS)}')
        self.method = method
        self.period_ns = max(1, int(round(float(period_s) * 1e9)))
        self.max_delay_ns = int(round(float(max_delay_s) * 1e9))
        self.window = int(window)
        self.counts = {'starved': 0, 'replaced': 0}
        self._expected_ns = 0
        self.reset()

    def expect(self, interval_s):
        """Seed the delay with the stream's known interval [s] (``expected_pose_rate_hz``):
        the playout can tell from the first knot on when a tick must wait for the next one
        (before the second knot the rate is otherwise unknown). Kept over :meth:`reset`.
        """
        self._expected_ns = max(0, int(round(float(interval_s) * 1e9)))
        self._seed()

    def _seed(self):
        if self._expected_ns and self.method != 'hold':
            self.gaps.append(self._expected_ns)
            self.delay_ns = min(self._expected_ns, self.max_delay_ns)

    def reset(self):
        """Forget every knot and the playout time (the clock jumped)."""
        self.knots = collections.deque()
        self.intervals = collections.deque(maxlen=self.window)   # between knots [ns]
        self.gaps = collections.deque(maxlen=self.window)        # the delay each needed [ns]
        self.delay_ns = 0
        self.tau_ns = None
        self.last_t_ns = None
        self.out = None                 # (q, v, a) of the last evaluation
        self._seg = None                # (t0, q0, v0, end knot)
        self._ended_at = None           # ident of the knot the last segment ended at
        self._out_t = None              # playout time of ``out``
        self._starving = False
        self._prev_tau = None
        self._ident = 0
        self._seed()

    # -- knots ---------------------------------------------------------------------------------
    @property
    def segment_end_ns(self):
        """Time of the knot the current segment runs to [ns] (``None`` between segments)."""
        return None if self._seg is None else self._seg[3].t

    @property
    def newest_ns(self):
        """Time of the newest knot [ns] (``None`` without one)."""
        return self.knots[-1].t if self.knots else None

    def add(self, t_ns, pose, rate=None, replace=False):
        """Add a knot at ``t_ns`` (newer than the newest, or ``replace`` the newest).

        :param pose: (6,) [m, rad]; :param rate: its time derivative (6,) or ``None``.
        """
        q = np.array(pose, dtype=np.float64)
        prev = self.knots[-1] if self.knots else None
        if replace and prev is not None:
            self.knots.pop()
            self.counts['replaced'] += 1
            prev = self.knots[-1] if self.knots else None
        elif prev is not None:
            # the delay a tick needs to find this knot's predecessor at or after its playout
            # time: one interval less a tick for knots on the tick grid (a stream at the
            # control rate needs none), a whole interval for knots between ticks (every phase)
            interval = int(t_ns) - prev.t
            period = self.period_ns
            on_grid = int(t_ns) % period == 0 and prev.t % period == 0
            self.gaps.append(max(0, interval - period) if on_grid else interval)
            self.intervals.append(interval)
        if prev is not None:
            # unwrap: whole turns only, so an angle near the previous one keeps its bits
            q[3:] += 2.0 * math.pi * np.round((prev.q[3:] - q[3:]) / (2.0 * math.pi))
        secant = np.zeros(6) if prev is None else (q - prev.q) / ((int(t_ns) - prev.t) * 1e-9)
        self._ident += 1
        self.knots.append(_Knot(int(t_ns), q, None if rate is None else
                                np.array(rate, dtype=np.float64), secant, self._ident))
        if self.method != 'hold' and self.gaps:
            self.delay_ns = max(self.delay_ns, min(max(self.gaps), self.max_delay_ns))

    def set_rate(self, t_ns, rate):
        """Give the knot at ``t_ns`` its rate (a velocity feed-forward that came after it);
        returns whether a knot still ahead of the playout took it.
        """
        for k in reversed(self.knots):
            if k.t == t_ns:
                if self._seg is not None and self._seg[3] is k:
                    return False
                if self.tau_ns is not None and k.t <= self.tau_ns:
                    return False
                k.rate = np.array(rate, dtype=np.float64)
                return True
        return False

    def covered(self, t_ns):
        """Whether a knot at or after the playout time of a tick at ``t_ns`` has arrived."""
        if not self.knots:
            return False
        tau = t_ns - self.delay_ns
        if self.tau_ns is not None:
            tau = max(tau, self.tau_ns)
        return self.knots[-1].t >= tau and bool(self.gaps or tau <= self.knots[0].t)

    def _tangent(self, i):
        k = self.knots[i]
        return k.secant if k.rate is None else k.rate

    # -- playout -------------------------------------------------------------------------------
    def evaluate(self, t_ns):
        """The pose (6,), its rate (6,) and acceleration (6,) at the tick ``t_ns``, or ``None``
        before the first knot.
        """
        if not self.knots:
            return None
        t_ns = int(t_ns)
        if self.method != 'hold' and self.gaps and self.last_t_ns is not None:
            want = min(max(self.gaps), self.max_delay_ns)
            if want < self.delay_ns:
                shrink = max(0, (t_ns - self.last_t_ns) // 10)
                self.delay_ns = max(want, self.delay_ns - shrink)
        tau = t_ns - self.delay_ns
        if self.tau_ns is not None:
            tau = max(tau, self.tau_ns)
        if not self.gaps:
            tau = min(tau, self.knots[0].t)     # one knot: no rate known, wait at it
        self._prev_tau = self.tau_ns
        self.tau_ns, self.last_t_ns = tau, t_ns
        knots = self.knots
        while len(knots) > 2 and knots[1].t <= tau:
            knots.popleft()                       # keep one knot at or before tau
        if self.method == 'hold':
            k = knots[1] if len(knots) > 1 and knots[1].t <= tau else knots[0]
            return self._emit(tau, (k.q, np.zeros(6), np.zeros(6)))
        idx = next((i for i, k in enumerate(knots) if k.t >= tau), None)
        if idx is None:
            return self._beyond(tau, t_ns)
        self._starving = False
        end = knots[idx]
        if end.t == tau or (self.out is None and idx == 0):
            # at a knot (bit for bit), or the very first knot
            self._seg, self._ended_at = None, end.ident
            return self._emit(tau, (end.q, self._tangent(idx), np.zeros(6)))
        if self._seg is None or self._seg[3] is not end:
            start = knots[idx - 1] if idx > 0 else None
            ended = self._ended_at if self._seg is None else self._seg[3].ident
            if start is not None and (ended == start.ident or self.out is None):
                self._seg = (start.t, start.q, self._tangent(idx - 1), end)
            else:
                self._seg = (self._out_t, self.out[0], self.out[1], end)
            self._ended_at = None
        t0, q0, v0, _ = self._seg
        h = (end.t - t0) * 1e-9
        u = (tau - t0) / (end.t - t0)
        if self.method == 'linear':
            out = (q0 + u * (end.q - q0), (end.q - q0) / h, np.zeros(6))
        else:
            out = _hermite(u, h, q0, v0, end.q, self._tangent(idx))
        return self._emit(tau, out)

    def _emit(self, tau, out):
        self.out, self._out_t = out, tau
        return out

    def _beyond(self, tau, t_ns):
        """Past the newest knot (the stream starved or stopped): on along its tangent for at
        most one interval, then hold; the playout time waits there (the delay grows, up to
        ``max_delay_s``), and the next segment starts from the playout's state.
        """
        last = self.knots[-1]
        if not self._starving:
            self._starving = True
            self.counts['starved'] += 1
        self._seg, self._ended_at = None, None
        span = max(self.intervals) if self.intervals else 0
        floor = tau if self._prev_tau is None else self._prev_tau
        tau = max(floor, min(tau, last.t + span), t_ns - self.max_delay_ns)
        self.tau_ns = tau
        self.delay_ns = max(self.delay_ns, t_ns - tau)
        v = np.zeros(6) if self.method == 'linear' or not span else \
            self._tangent(len(self.knots) - 1)
        dt_ns = min(tau - last.t, span)
        v_out = v if dt_ns < span else np.zeros(6)
        return self._emit(tau, (last.q + v * (dt_ns * 1e-9), v_out, np.zeros(6)))

    def settle(self):
        """The stream stopped: return to the newest knot's pose, reached one interval after
        the playout time (a knot of the same pose there), then hold it.
        """
        if not self.knots or self.out is None or self.tau_ns is None:
            return
        last = self.knots[-1]
        if np.array_equal(self.out[0], last.q):
            return
        span = max(self.intervals) if self.intervals else self.period_ns
        self._ident += 1
        self.knots.append(_Knot(max(self.tau_ns, last.t) + max(span, self.period_ns),
                                last.q.copy(), np.zeros(6), np.zeros(6), self._ident))
