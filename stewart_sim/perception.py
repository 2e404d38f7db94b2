# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""What the rider feels on the platform against the vehicle: the evaluation, its plots and its
report section (ROS-free; the ``cueing`` experiment and ``stewart cueing report`` use it).

:func:`evaluate` takes the vehicle motion (specific force and angular velocity in the head
frame) and the platform's poses (``platform_pose`` of the closed loop, or the plant's state),
puts both on one uniform time grid (the platform's motion at the head point,
:func:`stewart_control.cueing.head_motion`, averaged over each grid step before decimation so
that the oil-spring modes do not alias), runs the vestibular model of
:mod:`stewart_control.vestibular` on both and compares them: perceived specific-force and
angular-velocity errors per axis, false and missed cues above threshold; and the workspace
use: each leg's excursion from its home length as a fraction of the way to the stroke limit
less the margin, and the smallest distance to an end of the stroke.
"""

import math

import numpy as np

from stewart_control import vestibular
from stewart_control.cueing import head_motion
from stewart_platform.conventions import LEG_NAMES
from stewart_platform.errors import InputError
from stewart_platform.kinematics import leg_lengths
from stewart_sim import report

AXES = ('x', 'y', 'z')
ROT_AXES = ('roll', 'pitch', 'yaw')


def _box_decimate(t, values, grid):
    """Mean of ``values`` over ``[g - dt/2, g + dt/2)`` around each grid time (interpolated
    where a window holds no sample).
    """
    dt = grid[1] - grid[0]
    edges = np.concatenate([grid - 0.5 * dt, [grid[-1] + 0.5 * dt]])
    idx = np.searchsorted(edges, t, side='right') - 1
    out = np.empty((len(grid), values.shape[1]))
    for j in range(values.shape[1]):
        sums = np.bincount(np.clip(idx, 0, len(grid) - 1), weights=values[:, j],
                           minlength=len(grid))
        cnt = np.bincount(np.clip(idx, 0, len(grid) - 1), minlength=len(grid))
        interp = np.interp(grid, t, values[:, j])
        out[:, j] = np.where(cnt > 0, sums / np.maximum(cnt, 1), interp)
    return out


def evaluate(vehicle_t, vehicle_f, vehicle_w, t, poses, geometry, head_offset, dt=0.01,
             margin=0.02):
    """The perceived-motion comparison (see the module docstring).

    :param vehicle_t: vehicle sample times (N,) [s]; :param vehicle_f: (N, 3) [m/s^2];
        :param vehicle_w: (N, 3) [rad/s] (head frame).
    :param t: platform pose times (K,) [s], uniform (the control rate); :param poses: (K, 6).
    :param geometry: the platform's geometry (stroke).
    :param head_offset: the head point in {p} (3,) [m].
    :param dt: the grid of the comparison [s].
    :param margin: the stroke margin of the workspace use [m].
    :returns: dict (JSON-ready with :func:`stewart_sim.report.json_safe`): ``t`` grid,
        ``vehicle`` and ``platform`` perceived (``specific_force``, ``angular_velocity``),
        ``errors`` (:func:`stewart_control.vestibular.compare`), ``workspace`` (``usage`` per
        leg over time, ``usage_max``, ``min_stroke_distance_m``, ``inside``), ``lengths``.
    """
    t = np.asarray(t, dtype=np.float64)
    poses = np.asarray(poses, dtype=np.float64)
    vt = np.asarray(vehicle_t, dtype=np.float64)
    start, end = max(t[0], vt[0]), min(t[-1], vt[-1])
    if not end - start > 10 * dt:
        raise InputError(f'the vehicle motion ({vt[0]:.3f}..{vt[-1]:.3f} s) and the platform '
                         f'poses ({t[0]:.3f}..{t[-1]:.3f} s) overlap for less than {10 * dt:g} s')
    grid = start + np.arange(int(math.floor((end - start) / dt)) + 1) * dt
    f_p, w_p = head_motion(t, poses, head_offset)
    f_p = _box_decimate(t, f_p, grid)
    w_p = _box_decimate(t, w_p, grid)
    f_v = np.column_stack([np.interp(grid, vt, np.asarray(vehicle_f)[:, j]) for j in range(3)])
    w_v = np.column_stack([np.interp(grid, vt, np.asarray(vehicle_w)[:, j]) for j in range(3)])
    veh = vestibular.perceived(grid, f_v, w_v)
    plat = vestibular.perceived(grid, f_p, w_p)
    lengths = leg_lengths(geometry, poses)
    home = leg_lengths(geometry, geometry.home_pose)
    half = np.minimum(home - geometry.l_min - margin, geometry.l_max - margin - home)
    usage = np.abs(lengths - home) / half
    dist = np.minimum(lengths - geometry.l_min, geometry.l_max - lengths)
    return {'t': grid, 'vehicle': {'specific_force': veh.specific_force,
                                   'angular_velocity': veh.angular_velocity,
                                   'input_specific_force': f_v, 'input_angular_velocity': w_v},
            'platform': {'specific_force': plat.specific_force,
                         'angular_velocity': plat.angular_velocity},
            'errors': vestibular.compare(veh, plat),
            'workspace': {'t': t, 'usage': usage, 'usage_max': np.max(usage, axis=0),
                          'min_stroke_distance_m': float(np.min(dist)),
                          'inside': bool(np.all(dist >= 0.0)), 'margin_m': margin},
            'lengths': lengths}


def summary(ev):
    """The numbers of an :func:`evaluate` result (no time series)."""
    e = ev['errors']
    return {'specific_force_rms_mps2': e['specific_force']['rms'],
            'specific_force_peak_mps2': e['specific_force']['peak'],
            'specific_force_false_cue_fraction': e['specific_force']['false_cue_fraction'],
            'specific_force_missed_cue_fraction': e['specific_force']['missed_cue_fraction'],
            'angular_velocity_rms_radps': e['angular_velocity']['rms'],
            'angular_velocity_false_cue_fraction': e['angular_velocity']['false_cue_fraction'],
            'angular_velocity_missed_cue_fraction':
                e['angular_velocity']['missed_cue_fraction'],
            'workspace_usage_max': float(np.max(ev['workspace']['usage_max'])),
            'min_stroke_distance_m': ev['workspace']['min_stroke_distance_m'],
            'inside_stroke': ev['workspace']['inside'],
            'duration_s': float(ev['t'][-1] - ev['t'][0])}


# -- plots --------------------------------------------------------------------------------------

def plot_perceived(evals, path, title=''):
    """Perceived specific force (x, y, z less g) and angular velocity (roll, pitch, yaw) of the
    vehicle and of each platform run in ``evals`` (``{label: evaluate() result}``); one PNG.
    """
    fig = report.new_figure((11.0, 10.0))
    axes = fig.subplots(6, 1, sharex=True)
    first = next(iter(evals.values()))
    t = first['t'] - first['t'][0]
    thr_f, thr_w = vestibular.FORCE_THRESHOLD, np.degrees(vestibular.RATE_THRESHOLD)
    for j in range(3):
        ax = axes[j]
        ax.plot(t, first['vehicle']['specific_force'][:, j] - (9.81 if j == 2 else 0.0),
                color='black', lw=1.6, label='vehicle (perceived)')
        for label, ev in evals.items():
            ax.plot(ev['t'] - first['t'][0],
                    ev['platform']['specific_force'][:, j] - (9.81 if j == 2 else 0.0),
                    lw=1.1, label=label)
        ax.axhspan(-thr_f[j], thr_f[j], color='0.85', zorder=0)
        ax.set_ylabel(f'f_{AXES[j]}' + (' - g' if j == 2 else '') + '\n[m/s^2]')
        ax.grid(True, alpha=0.3)
    for j in range(3):
        ax = axes[3 + j]
        ax.plot(t, np.degrees(first['vehicle']['angular_velocity'][:, j]), color='black',
                lw=1.6, label='vehicle (perceived)')
        for label, ev in evals.items():
            ax.plot(ev['t'] - first['t'][0], np.degrees(ev['platform']['angular_velocity'][:, j]),
                    lw=1.1, label=label)
        ax.axhspan(-thr_w[j], thr_w[j], color='0.85', zorder=0)
        ax.set_ylabel(f'{ROT_AXES[j]} rate\n[deg/s]')
        ax.grid(True, alpha=0.3)
    axes[0].legend(loc='upper right', fontsize=8, ncol=3)
    axes[-1].set_xlabel('time [s] (grey band: the perception threshold)')
    if title:
        axes[0].set_title(title)
    report.save_figure(fig, path)
    return path


def plot_workspace(evals, geometry, path):
    """Each run's largest leg usage over time (fraction of the way to the stroke limit less
    the margin) and the leg lengths against the stroke; one PNG.
    """
    fig = report.new_figure((11.0, 6.5))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    t0 = None
    for label, ev in evals.items():
        ws = ev['workspace']
        t0 = ws['t'][0] if t0 is None else t0
        ax1.plot(ws['t'] - t0, np.max(ws['usage'], axis=1), lw=1.2, label=label)
    ax1.axhline(1.0, color='red', lw=1.0, ls='--', label='stroke limit less the margin')
    ax1.set_ylabel('largest leg usage [-]')
    ax1.set_ylim(0.0, 1.1)
    ax1.legend(loc='upper right', fontsize=8)
    ax1.grid(True, alpha=0.3)
    label, ev = next(iter(evals.items()))
    for i in range(6):
        ax2.plot(ev['workspace']['t'] - t0, ev['lengths'][:, i], lw=1.0, label=LEG_NAMES[i])
    ax2.axhline(geometry.l_min, color='red', lw=1.0)
    ax2.axhline(geometry.l_max, color='red', lw=1.0)
    ax2.set_ylabel(f'leg length [m]\n({label})')
    ax2.set_xlabel('time [s]')
    ax2.legend(loc='upper right', fontsize=8, ncol=6)
    ax2.grid(True, alpha=0.3)
    report.save_figure(fig, path)
    return path


def markdown_rows(label, s):
    """Table rows of a :func:`summary` (``label`` names the run)."""
    f, w = s['specific_force_rms_mps2'], np.degrees(s['angular_velocity_rms_radps'])
    ff, wf = s['specific_force_false_cue_fraction'], s['angular_velocity_false_cue_fraction']
    return [[label, ' / '.join(f'{v:.3f}' for v in f), ' / '.join(f'{v:.2f}' for v in w),
             ' / '.join(f'{100 * v:.1f}' for v in ff), ' / '.join(f'{100 * v:.1f}' for v in wf),
             f'{s["workspace_usage_max"]:.2f}', f'{1e3 * s["min_stroke_distance_m"]:.1f}']]


MARKDOWN_HEADER = ['run', 'perceived f error RMS x / y / z [m/s^2]',
                   'perceived rate error RMS roll / pitch / yaw [deg/s]',
                   'false f cues x / y / z [% of time]', 'false rate cues [% of time]',
                   'largest leg usage', 'closest to a stroke end [mm]']
