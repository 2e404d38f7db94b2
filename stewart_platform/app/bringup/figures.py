# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The tracking figures of a ``stewart run``: what the monitor recorded against the desired
motion (:func:`reference_setpoints`, :func:`desired_lengths`).
"""

import math
from dataclasses import dataclass

import numpy as np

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

    :param leg_state: (K, 6, 3) recorded leg states, sample ``k`` at ``t_k = k T_s``.
    :param leg_state_raw: the wire bytes of each (with ``raw``), else ``None``.
    :param t: sample times (K,) [s].
    :param error: ``l_d(t_k) - l(t_k)`` (K, 6) [m].
    :param pose: (P, 4) platform_pose stamps [s] and x, y, z [m].
    :param wall_s: wall time from the first to the last leg_state received [s].
    :param plant_diag: the plant's last diagnostics key/values.
    :param command_abs_max: largest |valve command| seen.
    :param exit_codes: each node's exit status.
    :param arrival_s: monotonic arrival time of each leg_state at the monitor (K,) [s].
    :param record_summary: the recorder's last line (with ``record``), else ``None``.
    :param valve_command_raw: the wire bytes of each valve_command (with ``raw``), else ``None``.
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

    @classmethod
    def from_bringup(cls, b):
        """The result of what ``b``'s monitor recorded."""
        m = b.monitor
        empty = np.zeros((0, 6, 3))
        if m is None:
            return cls(empty, None, np.zeros(0), np.zeros((0, 6)), np.zeros((0, 4)),
                       np.zeros(0), 0.0, b.period_s, {}, 0.0, 0, dict(b.exit_codes), b.cfg,
                       np.zeros(0), b.record_summary, None)
        ys = m.leg_state_arrays() if m.leg_state else empty
        t = np.arange(len(ys)) * b.period_s
        error = desired_lengths(b.cfg, b.platform, t) - ys[:, :, 0] if len(ys) else \
            np.zeros((0, 6))
        pose = np.array(m.pose, dtype=np.float64).reshape(-1, 4)
        if len(pose):
            pose[:, 0] = pose[:, 0] * 1e-9
        axis = 'xyz'.index(b.cfg.axis) if b.cfg.axis in 'xyz' else None
        x_error = np.zeros(0)
        if axis is not None and len(pose):
            src = pose_source(b.cfg, b.platform)
            x_d = np.array([src.pose_at(ts)[axis] for ts in pose[:, 0]])
            x_error = x_d - pose[:, 1 + axis]
        cmds = m.valve_command_arrays()
        cmd_max = max((float(np.max(np.abs(c))) for c in cmds if c.size), default=0.0)
        w = m.leg_state_wall
        wall = w[-1] - w[0] if len(w) > 1 else 0.0
        return cls(ys, list(m.leg_state) if m.raw else None, t, error, pose, x_error, wall,
                   b.period_s, dict(m.plant_diag), cmd_max, len(cmds),
                   dict(b.exit_codes), b.cfg, np.array(w), b.record_summary,
                   list(m.valve_command) if m.raw else None)

    @property
    def samples(self):
        """Number of leg_state samples recorded."""
        return len(self.leg_state)

    @property
    def sim_s(self):
        """Sim time covered [s]."""
        return max(0, self.samples - 1) * self.period_s

    @property
    def wall_per_sample_s(self):
        """Mean wall time per sample [s]."""
        return self.wall_s / (self.samples - 1) if self.samples > 1 else math.nan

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
        out = {'samples': self.samples, 'sim_s': self.sim_s, 'wall_s': self.wall_s,
               'wall_per_sample_s': self.wall_per_sample_s,
               'realtime_factor': self.realtime_factor,
               'leg_rms_error_m': legs['rms'] if legs else [],
               'leg_peak_error_m': legs['peak'] if legs else [],
               'x_error_amplitude_m': half_peak_to_peak(xe[xs]),
               'x_error_peak_m': float(np.max(np.abs(xe))) if len(xe) else math.nan,
               'command_abs_max': self.command_abs_max, 'commands': self.commands,
               'exit_codes': self.exit_codes}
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
             f'factor {fig["realtime_factor"]:.2f}']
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
