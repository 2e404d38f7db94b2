# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Smooth setpoints: a 60 Hz pose stream played out at the 1 kHz control rate.

A cueing-like motion (heave 15 mm at 0.7 Hz plus 5 mm at 2.3 Hz, surge 40 mm at 0.5 Hz) is
published at 60 Hz, stamped on its grid, as a cueing node on sim time does. The kinematics
node's playout (:class:`stewart_control.setpoint.PosePlayout`) turns it into leg setpoints at
every control tick by ``hold`` (one setpoint held until the next pose: the staircase the
kinematics node gave before, and ``interpolation: none`` still gives), ``linear`` and
``cubic`` (the default), then the rate limiter and the closed loop of the pressure-feedback law
on the nonlinear plant. Measured, per method, on the legs (the largest of the six):

* the setpoint jerk (third difference at 1 kHz) and the measured leg jerk, RMS and peak;
* the added latency: the shift of the setpoints (and of the measured legs) against the legs of
  the continuous motion (its IK at every tick, the 1 kHz reference) that fits best, by least
  squares over shifts of 0.1 ms;
* the tracking error against the continuous motion, RMS.

Files: ``setpoint_smoothing.png`` (a zoom on the setpoints of one leg, and the numbers as
bars), ``summary.json``.
"""

import numpy as np

from stewart_control.laws import make_law
from stewart_control.setpoint import PLAYOUT_METHODS, PosePlayout, RateLimiter
from stewart_platform.kinematics import leg_lengths
from stewart_sim import report
from stewart_sim.closed_loop import run_closed_loop
from stewart_sim.plant import Plant

NAME = 'setpoint-smoothing'
HELP = ('a 60 Hz pose stream played out at 1 kHz by hold, linear and cubic interpolation: leg '
        'jerk and added latency')
FILES = {'figure': 'setpoint_smoothing.png', 'summary': 'summary.json'}
RATE_HZ = 60.0
DURATION_S = 3.0


def motion(t, home):
    """The test motion's poses (K, 6) at times ``t`` (K,) [s]."""
    q = np.tile(np.asarray(home, dtype=np.float64), (len(t), 1))
    q[:, 2] += 0.015 * np.sin(2 * np.pi * 0.7 * t) + 0.005 * np.sin(2 * np.pi * 2.3 * t)
    q[:, 0] += 0.04 * np.sin(2 * np.pi * 0.5 * t)
    return q


def playout(platform, method, rate_hz=RATE_HZ, duration_s=DURATION_S):
    """Leg setpoints (K, 6) at every control tick of the stream played out by ``method``."""
    geo = platform.geometry
    period = platform.control.sample_period
    period_ns = int(round(period * 1e9))
    step_ns = int(round(1e9 / rate_hz))
    k_total = int(round(duration_s / period))
    grid = np.arange(0, k_total * period_ns, step_ns)
    poses = motion(grid * 1e-9, geo.home_pose)
    pl = PosePlayout(method, period)
    pl.expect(step_ns * 1e-9)
    lim = RateLimiter()
    out = np.empty((k_total, 6))
    j = 0
    for k in range(k_total):
        t_ns = k * period_ns
        while j < len(grid) and grid[j] <= t_ns:
            pl.add(int(grid[j]), poses[j])
            j += 1
        pose, _, _ = pl.evaluate(t_ns)
        out[k] = lim(np.clip(leg_lengths(geo, pose), geo.l_min, geo.l_max), period, 1.0, 50.0,
                     geo.l_min, geo.l_max)
    return out


def _jerk(x, dt):
    return np.diff(x, 3, axis=0) / dt ** 3


def _lag(x, ref, dt, max_s=0.06, step_s=1e-4):
    """The shift [s] of ``x`` against ``ref`` (both (K, 6)) that fits best, sub-sample by
    linear interpolation of ``ref``.
    """
    k = np.arange(len(ref)) * dt
    lo = int(max_s / dt) + 2
    best, best_err = 0.0, np.inf
    for s in np.arange(0.0, max_s, step_s):
        shifted = np.column_stack([np.interp(k[lo:] - s, k, ref[:, j]) for j in range(6)])
        err = float(np.mean((x[lo:] - shifted) ** 2))
        if err < best_err:
            best, best_err = s, err
    return best


def run(platform, out_dir, args=None):
    """Measure every method; writes :data:`FILES`; returns the summary."""
    out = report.ensure_out_dir(out_dir)
    geo = platform.geometry
    dt = platform.control.sample_period
    k_total = int(round(DURATION_S / dt))
    t = np.arange(k_total) * dt
    ideal = leg_lengths(geo, motion(t, geo.home_pose))
    skip = int(0.5 / dt)                          # leave out the start of the playout
    law = make_law('pressure_feedback', platform)
    methods = {}
    traces = {}
    for method in PLAYOUT_METHODS:
        sp = playout(platform, method)
        cl = run_closed_loop(Plant(platform), law, sp)
        js, jm = _jerk(sp, dt)[skip:], _jerk(cl.length, dt)[skip:]
        methods[method] = {
            'setpoint_jerk_rms_mps3': float(np.max(np.sqrt(np.mean(js ** 2, axis=0)))),
            'setpoint_jerk_peak_mps3': float(np.max(np.abs(js))),
            'leg_jerk_rms_mps3': float(np.max(np.sqrt(np.mean(jm ** 2, axis=0)))),
            'leg_jerk_peak_mps3': float(np.max(np.abs(jm))),
            'setpoint_latency_s': _lag(sp[skip:], ideal[skip:], dt),
            'leg_latency_s': _lag(cl.length[skip:], ideal[skip:], dt),
            'tracking_rms_m': float(np.max(np.sqrt(np.mean((cl.length - ideal)[skip:] ** 2,
                                                           axis=0))))}
        traces[method] = sp
    cl_ideal = run_closed_loop(Plant(platform), law, ideal)
    jm = _jerk(cl_ideal.length, dt)[skip:]
    methods['1 kHz stream'] = {
        'setpoint_jerk_rms_mps3': float(np.max(np.sqrt(np.mean(_jerk(ideal, dt)[skip:] ** 2,
                                                               axis=0)))),
        'setpoint_jerk_peak_mps3': float(np.max(np.abs(_jerk(ideal, dt)[skip:]))),
        'leg_jerk_rms_mps3': float(np.max(np.sqrt(np.mean(jm ** 2, axis=0)))),
        'leg_jerk_peak_mps3': float(np.max(np.abs(jm))),
        'setpoint_latency_s': 0.0,
        'leg_latency_s': _lag(cl_ideal.length[skip:], ideal[skip:], dt),
        'tracking_rms_m': float(np.max(np.sqrt(np.mean((cl_ideal.length - ideal)[skip:] ** 2,
                                                       axis=0))))}
    _figure(out / FILES['figure'], t, ideal, traces, methods)
    summary = {'rate_hz': RATE_HZ, 'duration_s': DURATION_S, 'methods': methods,
               'files': dict(FILES)}
    report.write_json(out / FILES['summary'], summary)
    return report.json_safe(summary)


def _figure(path, t, ideal, traces, methods):
    fig = report.new_figure((11.0, 8.0))
    gs = fig.add_gridspec(2, 3)
    ax = fig.add_subplot(gs[0, :])
    win = (t >= 1.0) & (t <= 1.25)
    leg = int(np.argmax(np.ptp(ideal, axis=0)))
    ax.plot(t[win], 1e3 * ideal[win, leg], color='black', lw=2.0, label='continuous motion')
    for method, sp in traces.items():
        ax.plot(t[win], 1e3 * sp[win, leg], lw=1.2, label=f'{method} (60 Hz stream)',
                drawstyle='steps-post' if method == 'hold' else 'default')
    ax.set_xlabel('time [s]')
    ax.set_ylabel(f'leg {"ABCDEF"[leg]} setpoint [mm]')
    ax.legend(loc='best', fontsize=8)
    ax.grid(True, alpha=0.3)
    names = list(methods)
    for col, (key, label, scale) in enumerate((
            ('setpoint_jerk_rms_mps3', 'setpoint jerk RMS [m/s^3]', 1.0),
            ('leg_jerk_rms_mps3', 'measured leg jerk RMS [m/s^3]', 1.0),
            ('setpoint_latency_s', 'added latency [ms]\n(setpoint; leg: hatched)', 1e3))):
        ax = fig.add_subplot(gs[1, col])
        vals = [methods[n][key] * scale for n in names]
        ax.bar(range(len(names)), vals, color=['C0', 'C1', 'C2', '0.5'])
        if key == 'setpoint_latency_s':
            legv = [(methods[n]['leg_latency_s'] - methods['1 kHz stream']['leg_latency_s'])
                    * 1e3 for n in names]
            ax.bar(np.arange(len(names)) + 0.3, legv, width=0.3, fill=False, hatch='//')
        else:
            ax.set_yscale('log')
        ax.set_xticks(range(len(names)))
        ax.set_xticklabels(names, rotation=20, fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(True, alpha=0.3, axis='y')
    report.save_figure(fig, path)


def text_summary(summary):
    """Terminal lines."""
    lines = [f'setpoints at 1 kHz from a {summary["rate_hz"]:g} Hz stream:']
    for m, s in summary['methods'].items():
        lines.append(f'  {m}: setpoint jerk RMS {s["setpoint_jerk_rms_mps3"]:.3g} m/s^3, leg '
                     f'jerk RMS {s["leg_jerk_rms_mps3"]:.3g} m/s^3, added latency '
                     f'{1e3 * s["setpoint_latency_s"]:.1f} ms')
    return '\n'.join(lines)


def report_section(summary, prefix):
    """The demo report's section."""
    rows = [[m, f'{s["setpoint_jerk_rms_mps3"]:.3g}', f'{s["setpoint_jerk_peak_mps3"]:.3g}',
             f'{s["leg_jerk_rms_mps3"]:.3g}', f'{1e3 * s["setpoint_latency_s"]:.1f}',
             f'{1e3 * s["leg_latency_s"]:.1f}', f'{1e3 * s["tracking_rms_m"]:.2f}']
            for m, s in summary['methods'].items()]
    lines = ['## Smooth setpoints from a 60 Hz stream', '',
             'A cueing-like motion published at 60 Hz, played out at the 1 kHz control rate by '
             'the kinematics node (`interpolation`), through the closed loop; the largest leg '
             '(`stewart experiment setpoint-smoothing`, docs/cueing.md).', '',
             report.markdown_table(['method', 'setpoint jerk RMS [m/s^3]', 'peak',
                                    'measured leg jerk RMS [m/s^3]', 'setpoint latency [ms]',
                                    'leg latency [ms]', 'tracking RMS [mm]'], rows,
                                   align='lrrrrrr'), '',
             f'![setpoint smoothing]({prefix}{summary["files"]["figure"]})', '']
    return '\n'.join(lines)
