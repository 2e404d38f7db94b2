# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The tracking figures of a ``stewart run``: what the monitor recorded against the desired
motion (:func:`reference_setpoints`, :func:`desired_lengths`).

Each ``leg_state`` sample is placed in time by the stamp of its ``joint_states`` companion
(:func:`stewart_platform.app.stamps.pair_stamps`), so a realtime run whose monitor missed
samples compares each received sample with the desired motion at its own time and says how
many it missed (:func:`stewart_platform.app.stamps.coverage`). Without ``joint_states``
(``publish_joint_states`` false) the n-th sample received is taken as sample n (time base
``'index'``: exact only when none was lost, and the missed count is unknown).
"""

import math
from dataclasses import dataclass

import numpy as np

from stewart_platform.app import stamps as stamps_
from stewart_platform.app.bringup.commands import RECORDER, RunConfig
from stewart_platform.conventions import LEG_NAMES
from stewart_sim.metrics import error_stats, half_peak_to_peak


def pose_source(cfg, platform):
    """The trajectory node's :class:`PoseSource` for ``cfg`` (the desired poses)."""
    from stewart_control.setpoint import PoseSource
    return PoseSource('sine', platform.geometry.home_pose, axis=cfg.axis,
                      amplitude=cfg.amplitude, frequency_hz=cfg.frequency_hz, phase_rad=0.0,
                      smooth_start_s=0.0)


def reference_setpoints(cfg, platform, k_total):
    """Setpoints (K, 6) [m] the controller uses at samples ``0..K-1`` (with ``sync``).

    ``leg_lengths(geometry, roundtrip_pose(source.pose_at(j T_ns 1e-9)))`` with ``j`` = ``k``
    rounded down to a multiple of ``sync_every``: exactly what the trajectory and kinematics
    nodes compute for the last grid sample, held in between.
    """
    from stewart_platform.kinematics import leg_lengths
    from stewart_platform.ros import messages as ros_io
    src = pose_source(cfg, platform)
    period_ns = int(round(platform.control.sample_period * 1e9))
    n = int(cfg.sync_every)
    grid = [leg_lengths(platform.geometry, ros_io.roundtrip_pose(
        src.pose_at(j * period_ns * 1e-9))) for j in range(0, k_total, n)]
    return np.repeat(np.array(grid), n, axis=0)[:k_total]


def desired_lengths(cfg, platform, t_s):
    """Leg lengths (K, 6) [m] of the desired pose at times ``t_s`` (K,) [s]."""
    from stewart_platform.kinematics import leg_lengths
    src = pose_source(cfg, platform)
    return np.array([leg_lengths(platform.geometry, src.pose_at(t)) for t in t_s])


@dataclass
class RunResult:
    """What a run recorded, and the tracking figures.

    :param leg_state: (K, 6, 3) leg states as received (in order).
    :param leg_state_raw: the wire bytes of each (with ``raw``), else ``None``.
    :param t: sample time of each (K,) [s] (NaN: no stamp received for it).
    :param error: ``l_d(t_k) - l(t_k)`` (K, 6) [m] (NaN rows where ``t`` is NaN).
    :param pose: (P, 4) platform_pose stamps [s] and x, y, z [m].
    :param wall_s: wall time from the first to the last leg_state received [s].
    :param plant_diag: the plant's last diagnostics key/values.
    :param command_abs_max: largest |valve command| seen.
    :param exit_codes: each node's exit status.
    :param arrival_s: monotonic arrival time of each leg_state at the monitor (K,) [s].
    :param record_summary: the recorder's last line (with ``record``), else ``None``.
    :param valve_command_raw: the wire bytes of each valve_command (with ``raw``), else ``None``.
    :param time_source: ``'joint_states'`` (stamps) or ``'index'`` (see the module docstring).
    :param coverage: :func:`stewart_platform.app.stamps.coverage` of the stamps (with
        ``unpaired``: samples without a stamp), ``None`` with ``'index'``.
    :param samples_received: every ``leg_state`` the monitor received, when it kept only the
        newest (``RunConfig.keep_s``), else ``None``.
    """

    leg_state: np.ndarray
    leg_state_raw: list
    t: np.ndarray
    error: np.ndarray
    pose: np.ndarray
    x_error: np.ndarray
    wall_s: float
    period_s: float
    plant_diag: dict
    command_abs_max: float
    commands: int
    exit_codes: dict
    cfg: RunConfig
    arrival_s: np.ndarray = None
    record_summary: str = None
    valve_command_raw: list = None
    time_source: str = 'index'
    coverage: dict = None
    samples_received: int = None

    @staticmethod
    def sample_times(leg_state, period_s, joint_states=None):
        """``(t (K,) [s], time_source, coverage)`` of received ``leg_state`` (K, 6, 3).

        :param joint_states: ``(stamp_ns, position, velocity)`` of the received joint_states,
            or ``None`` / empty: the ``'index'`` time base.
        """
        k = len(leg_state)
        if joint_states is not None and len(joint_states[0]) and k:
            st = stamps_.pair_stamps(leg_state, *joint_states[:3])
            if np.any(st >= 0):
                t = np.where(st >= 0, st * 1e-9, np.nan)
                cov = stamps_.coverage(st, period_s)
                cov['unpaired'] = int(np.count_nonzero(st < 0))
                return t, 'joint_states', cov
        return np.arange(k) * period_s, 'index', None

    @classmethod
    def from_monitor_data(cls, cfg, platform, period_s, leg_state, joint_states=None, pose=(),
                          commands=(), arrival_s=(), plant_diag=None, exit_codes=None,
                          leg_state_raw=None, record_summary=None, valve_command_raw=None):
        """The result of what a monitor recorded (arrays; :meth:`from_bringup` reads them off
        a :class:`~stewart_platform.app.bringup.Monitor`).

        :param leg_state: (K, 6, 3) received leg states, in order.
        :param joint_states: ``(stamp_ns (M,), position (M, 6), velocity (M, 6))`` received.
        :param pose: ``[(stamp ns, x, y, z), ...]`` of platform_pose.
        :param commands: the valve_command values received (arrays).
        :param arrival_s: monotonic arrival time of each leg_state [s].
        """
        ys = np.asarray(leg_state, dtype=np.float64).reshape(-1, 6, 3)
        t, source, cov = cls.sample_times(ys, period_s, joint_states)
        error = np.full((len(ys), 6), np.nan)
        ok = np.isfinite(t)
        if np.any(ok):
            error[ok] = desired_lengths(cfg, platform, t[ok]) - ys[ok, :, 0]
        pose = np.array(pose, dtype=np.float64).reshape(-1, 4)
        if len(pose):
            pose[:, 0] = pose[:, 0] * 1e-9
        axis = 'xyz'.index(cfg.axis) if cfg.axis in 'xyz' else None
        x_error = np.zeros(0)
        if axis is not None and len(pose):
            src = pose_source(cfg, platform)
            x_d = np.array([src.pose_at(ts)[axis] for ts in pose[:, 0]])
            x_error = x_d - pose[:, 1 + axis]
        cmd_max = max((float(np.max(np.abs(c))) for c in commands if c.size), default=0.0)
        w = np.asarray(arrival_s, dtype=np.float64)
        wall = float(w[-1] - w[0]) if len(w) > 1 else 0.0
        return cls(ys, leg_state_raw, t, error, pose, x_error, wall, period_s,
                   dict(plant_diag or {}), cmd_max, len(commands), dict(exit_codes or {}), cfg,
                   w, record_summary, valve_command_raw, source, cov)

    @classmethod
    def from_bringup(cls, b):
        """The result of what ``b``'s monitor recorded."""
        m = b.monitor
        if m is None:
            return cls.from_monitor_data(b.cfg, b.platform, b.period_s, np.zeros((0, 6, 3)),
                                         exit_codes=b.exit_codes,
                                         record_summary=b.record_summary)
        ys = m.leg_state_arrays() if m.leg_state else np.zeros((0, 6, 3))
        js = m.joint_state_arrays() if m.joint_states else None
        res = cls.from_monitor_data(
            b.cfg, b.platform, b.period_s, ys, js, list(m.pose), m.valve_command_arrays(),
            list(m.leg_state_wall), m.plant_diag, b.exit_codes,
            list(m.leg_state) if m.raw else None, b.record_summary,
            list(m.valve_command) if m.raw else None)
        if m.leg_state_received > len(m.leg_state):
            res.samples_received = m.leg_state_received
        return res

    @property
    def samples(self):
        """Number of leg_state samples received."""
        return len(self.leg_state)

    @property
    def samples_expected(self):
        """Samples the plant published from the first to the last one received (from the
        stamps), or the samples received without stamps.
        """
        return self.coverage['expected'] if self.coverage else self.samples

    @property
    def samples_missed(self):
        """Samples between the first and the last received that the monitor did not receive
        (``None``: unknown, no stamps).
        """
        return self.coverage['missed'] if self.coverage else None

    @property
    def sim_s(self):
        """Sim time covered, first to last sample received [s]."""
        return max(0, self.samples_expected - 1) * self.period_s

    @property
    def wall_per_sample_s(self):
        """Mean wall time per sample the plant published [s]."""
        n = self.samples_expected
        return self.wall_s / (n - 1) if n > 1 else math.nan

    @property
    def realtime_factor(self):
        """Sim time over wall time (> 1: faster than real time)."""
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.nan

    def figures(self):
        """The tracking figures as a dict (SI units)."""
        legs = error_stats(self.error) if len(self.error) else None
        xe = self.x_error
        xs = self.pose[:, 0] >= min(1.0 / self.cfg.frequency_hz, 0.5 * self.sim_s) \
            if len(self.pose) else np.zeros(0, bool)
        out = {'samples': self.samples, 'samples_expected': self.samples_expected,
               'samples_missed': self.samples_missed, 'time_source': self.time_source,
               'time_base': stamps_.TIME_BASES[self.time_source],
               'coverage': self.coverage,
               'coverage_line': stamps_.coverage_line(self.coverage, self.time_source),
               'sim_s': self.sim_s, 'wall_s': self.wall_s,
               'wall_per_sample_s': self.wall_per_sample_s,
               'realtime_factor': self.realtime_factor,
               'leg_rms_error_m': legs['rms'] if legs else [],
               'leg_peak_error_m': legs['peak'] if legs else [],
               'x_error_amplitude_m': half_peak_to_peak(xe[xs]),
               'x_error_peak_m': float(np.max(np.abs(xe))) if len(xe) else math.nan,
               'command_abs_max': self.command_abs_max, 'commands': self.commands,
               'exit_codes': self.exit_codes}
        if self.samples_received is not None:
            out['samples_received'] = self.samples_received
        for key in ('period median [s]', 'period p99 [s]', 'period max [s]', 'missed deadlines',
                    'missed deadlines (run)', 'late commands', 'timeouts'):
            if key in self.plant_diag:
                out['plant ' + key] = self.plant_diag[key]
        if self.cfg.record:
            out['record'] = {'bag': str(self.cfg.record), 'storage': self.cfg.record_storage,
                             'exit_code': self.exit_codes.get(RECORDER),
                             'summary': self.record_summary}
        if self.cfg.replay:
            out['replay'] = str(self.cfg.replay)
        return out


def format_figures(fig, mode):
    """Text lines of :meth:`RunResult.figures`."""
    lines = [f'{fig["samples"]} samples, {fig["sim_s"]:.3f} s sim time in {fig["wall_s"]:.2f} s '
             f'wall ({mode}): {1e3 * fig["wall_per_sample_s"]:.3f} ms per sample, real-time '
             f'factor {fig["realtime_factor"]:.2f}', fig['coverage_line']]
    if fig.get('samples_received') is not None:
        lines.insert(0, f'figures over the newest {fig["samples"]} of {fig["samples_received"]} '
                        'samples received (a run without --duration keeps the newest --keep '
                        'seconds)')
    if fig['leg_rms_error_m']:
        lines.append('leg      ' + ''.join(f'{c:>10}' for c in LEG_NAMES))
        lines.append('RMS [mm] ' + ''.join(f'{1e3 * v:10.4f}' for v in fig['leg_rms_error_m']))
        lines.append('peak [mm]' + ''.join(f'{1e3 * v:10.4f}' for v in fig['leg_peak_error_m']))
    lines.append(f'x error amplitude {1e3 * fig["x_error_amplitude_m"]:.4f} mm (after the first '
                 f'period), peak {1e3 * fig["x_error_peak_m"]:.4f} mm')
    lines.append(f'valve commands: {fig["commands"]}, max |u| = {fig["command_abs_max"]:.4f}')
    stats = [f'{k[6:]} = {v}' for k, v in fig.items() if k.startswith('plant ')]
    if stats:
        lines.append('plant: ' + ', '.join(stats))
    if fig.get('replay'):
        lines.append(f'pose_command replayed from {fig["replay"]}')
    rec = fig.get('record')
    if rec:
        lines.append(rec['summary'] or f'recorder exited with status {rec["exit_code"]}')
        if rec['exit_code'] != 0:
            lines.append(f'recorder exited with status {rec["exit_code"]}')
    return lines
