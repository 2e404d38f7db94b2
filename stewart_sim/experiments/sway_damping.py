# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""A controller that damps the sway modes: modal pressure feedback against the paper's law.

Pressure feedback (eq. 39) cancels the oil column's compliance in every leg, which leaves the
platform's sway modes (16.6 Hz, 213 kg modal mass each) with the seals' friction alone: the
horizontal response peaks at +10.5 dB (``stewart experiment bandwidth``). The paper's suggested
next step is feedback beyond independent leg loops; :class:`stewart_control.laws.
ModalPressureFeedbackLaw` adds pressure feedback per oil-spring mode (``g_j - 1`` times the
paper's pressure term, projected on the mode's leg-space shape), here ``g_sway = 2.5`` on the two
sway modes and 1 elsewhere, so the heave loop is the paper's.

Measured on the platform (exact legs, the preset's valve, K_v = 40 1/s): the
stepped-sine responses of heave and x (:func:`stewart_sim.experiments.bandwidth.
frequency_response`, 1 mm, on :data:`FREQS_HZ`) of both laws, their -3 dB and peaks; the paper's
x-sine (1 Hz, 0.05 m; :mod:`stewart_sim.experiments.x_sine`) of both laws (x error amplitude,
static offset, from the true pose); the small-signal stability of both (the 2 um all-mode
perturbation of :mod:`.gain_margin`). The linear analysis (:func:`stewart_control.modal_analysis.
modal_response`, outside-lap and in-lap flow gain) is drawn alongside.

Claims: the modal law's x peak is at most +3 dB; its heave -3 dB is at least the paper's law's;
its x-sine error amplitude at most 10 % above the paper's law's (the extra pressure feedback also
yields to the inertial pressures of the 1 Hz motion: measured about +5 %).

JSON ``sway_damping.json``; plots ``sway_damping_bode.png``, ``sway_damping_x_sine.png``.
"""

import time
from pathlib import Path

import numpy as np

from stewart_control import analysis, modal_analysis
from stewart_control.laws import MODAL_GAINS, make_law
from stewart_sim import report
from stewart_sim.experiments import bandwidth as bw
from stewart_sim.experiments import gain_margin as gm

NAME = 'sway-damping'
HELP = ("modal pressure feedback that damps the sway modes, against the paper's law: heave and x "
        'bandwidth, x-sine')
FILES = {'data': 'sway_damping.json', 'bode_plot': 'sway_damping_bode.png',
         'x_sine_plot': 'sway_damping_x_sine.png'}
#: Stepped-sine frequencies [Hz] (denser around the sway mode and the lap's 9 Hz hump).
FREQS_HZ = (1.0, 3.0, 5.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0, 18.0,
            20.0, 25.0, 30.0)
LAWS = {'pressure_feedback': 'pressure feedback (eq. 39)',
        'modal_pressure_feedback': f'modal PF, g_sway = {MODAL_GAINS["sway"]:g}'}
MAX_X_PEAK_DB = 3.0


def _law(platform, name):
    return make_law(name, platform)


def _x_sine(platform, name):
    from stewart_sim import sweep
    spec = sweep.validate_spec({'probes': ['x_sine'], 'grid': {'law': [name]}})
    row = sweep.run_point(spec, {'law': name}, 0, platform)
    return {k: row[k] for k in sweep.PROBE_COLUMNS['x_sine']}


def _x_sine_series(platform, name):
    from stewart_control.feedforward import leg_references
    from stewart_control.trajectories import sample_times, sine
    from stewart_sim.closed_loop import run_closed_loop
    from stewart_sim.plant import Plant, pose_of_state
    plant = Plant(platform)
    t = sample_times(4.0, plant.control_period)
    traj = sine(t, 'x', 0.05, 1.0, platform, smooth_start_s=0.5)
    sp, _ = leg_references(platform, *traj, legs='exact')
    res = run_closed_loop(plant, _law(platform, name), sp, record_states=True)
    return t, traj.poses[:, 0] - pose_of_state(res.states)[:, 0]


def run(platform, out_dir, args=None):
    """Measure both laws, write the JSON and the plots, return the summary."""
    t0 = time.perf_counter()
    out = report.ensure_out_dir(out_dir)
    plant = gm.make_plant(platform, 'platform')
    kv = analysis.kv_from_kp(platform, platform.control.kp_pressure_feedback)
    lap = analysis.lap_gain_ratio(platform)
    dense = np.geomspace(0.5, 60.0, 800)
    cases, curves = {}, {}
    for name in LAWS:
        gains = None if name == 'modal_pressure_feedback' else {'sway': 1.0}
        case = {}
        for axis_name, axis in (('z', 2), ('x', 0)):
            opts = dict(bw.DEFAULTS)
            if axis_name == 'x':
                opts['settle_s'] *= bw.SETTLE_FACTOR_X
            fr = bw.frequency_response(plant, lambda n=name: _law(platform, n), FREQS_HZ, axis,
                                       opts)
            ana = {key: modal_analysis.modal_response(platform, kv, dense, axis, gains, **kw)
                   for key, kw in (('outside_lap', {}), ('in_lap', {'underlap_gain': lap}))}
            curves[(name, axis_name)] = (fr, ana)
            case[axis_name] = {
                'f_3db_hz': fr['f_3db_hz'], 'peak_db': fr['peak_db'],
                'f_peak_hz': fr['f_peak_hz'],
                'gain_db': 20.0 * np.log10(np.abs(fr['h'])),
                'analysis': {k: analysis.bandwidth_of(dense, np.abs(v), 1.0)
                             for k, v in ana.items()}}
        run_ = gm.step_run(plant, name, None, gm.mode_perturbation(plant, 2e-6), 1.0,
                           law_factory=lambda p, kp, n, nm=name: make_law(nm, p, kp=kp,
                                                                          n_legs=n),
                           kp=platform.control.kp_pressure_feedback)
        stable, rate = gm.judge(run_, 'local', 'platform')
        case['stability'] = {'stable': bool(stable), 'decay_rate_per_s': rate}
        case['x_sine'] = _x_sine(platform, name)
        cases[name] = case
    pf, modal = cases['pressure_feedback'], cases['modal_pressure_feedback']
    claims = {
        'modal_x_peak_at_most_3db': bool(modal['x']['peak_db'] <= MAX_X_PEAK_DB),
        'pf_x_peak_db': pf['x']['peak_db'], 'modal_x_peak_db': modal['x']['peak_db'],
        'heave_bandwidth_kept_or_raised': bool(
            modal['z']['f_3db_hz'] is not None and pf['z']['f_3db_hz'] is not None
            and modal['z']['f_3db_hz'] >= pf['z']['f_3db_hz'] * (1.0 - 1e-6)),
        'pf_heave_f_3db_hz': pf['z']['f_3db_hz'], 'modal_heave_f_3db_hz': modal['z']['f_3db_hz'],
        'x_sine_error_within_10pct': bool(modal['x_sine']['x_error_amplitude_m']
                                          <= 1.10 * pf['x_sine']['x_error_amplitude_m']),
        'x_sine_error_increase_pct': 100.0 * (modal['x_sine']['x_error_amplitude_m']
                                              / pf['x_sine']['x_error_amplitude_m'] - 1.0),
        'both_locally_stable': bool(pf['stability']['stable'] and modal['stability']['stable']),
    }
    _plot_bode(out / FILES['bode_plot'], curves, dense, platform.actuator.underlap)
    series = {name: _x_sine_series(platform, name) for name in LAWS}
    _plot_x_sine(out / FILES['x_sine_plot'], series, cases)
    summary = {'experiment': NAME, 'kv': kv, 'modal_gains': dict(MODAL_GAINS),
               'freqs_hz': list(FREQS_HZ), 'cases': cases, 'claims': claims,
               'files': dict(FILES), 'runtime_s': time.perf_counter() - t0}
    report.write_json(Path(out) / FILES['data'], summary)
    return report.json_safe(summary)


def _plot_bode(path, curves, dense, underlap_m):
    fig = report.new_figure((11.0, 7.5))
    for col, axis_name in enumerate(('z', 'x')):
        ax = fig.add_subplot(1, 2, col + 1)
        for i, name in enumerate(LAWS):
            fr, ana = curves[(name, axis_name)]
            c = f'C{i}'
            ax.semilogx(fr['freqs_hz'], 20 * np.log10(np.abs(fr['h'])), 'o-', color=c, ms=3,
                        lw=1.2, label=f'{LAWS[name]}: measured')
            ax.semilogx(dense, 20 * np.log10(np.abs(ana['outside_lap'])), '--', color=c, lw=0.8,
                        label='analysis, outside the lap')
            ax.semilogx(dense, 20 * np.log10(np.abs(ana['in_lap'])), ':', color=c, lw=0.8,
                        label='analysis, inside the lap (x 2.04 flow gain)')
        ax.axhline(-3.0, color='k', lw=0.6, ls=':')
        ax.axhline(MAX_X_PEAK_DB, color='tab:red', lw=0.6, ls='-.')
        ax.set_ylim(-20.0, 18.0)
        ax.set_xlim(0.8, 45.0)
        ax.grid(True, which='both', alpha=0.3)
        ax.set_xlabel('frequency [Hz]')
        ax.set_ylabel(f'|{axis_name} / {axis_name}_cmd| [dB]')
        what = 'heave (the same law for both: the curves coincide)' if axis_name == 'z' \
            else 'horizontal x'
        ax.set_title(f'{what}, 1 mm stepped sines, K_v = 40 1/s', fontsize=9)
        ax.legend(fontsize=6, loc='lower left')
    fig.suptitle(f'Platform (exact legs, valve lap {1e6 * underlap_m:.3g} um): modal pressure '
                 'feedback damps the sway mode; red dash-dot: +3 dB', fontsize=10)
    fig.tight_layout()
    report.save_figure(fig, path)


def _plot_x_sine(path, series, cases):
    fig = report.new_figure((11.0, 4.5))
    ax = fig.add_subplot(1, 1, 1)
    for i, name in enumerate(LAWS):
        t, err = series[name]
        amp = cases[name]['x_sine']['x_error_amplitude_m']
        ax.plot(t, 1e3 * err, color=f'C{i}', lw=1.0,
                label=f'{LAWS[name]}: error amplitude {1e3 * amp:.2f} mm')
    ax.set_xlabel('t [s]')
    ax.set_ylabel('x command - x (true pose) [mm]')
    ax.set_title('x-sine, 1 Hz, 0.05 m (paper Figures 8-9): x tracking error', fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    report.save_figure(fig, path)


def text_summary(summary):
    """A few lines for the terminal."""
    lines = ['sway-damping: -3 dB [Hz] and peak [dB], heave | x; x-sine error amplitude']
    for name, label in LAWS.items():
        c = summary['cases'][name]
        lines.append(f'  {label:34s} z {report.fmt(c["z"]["f_3db_hz"], ".2f")} Hz '
                     f'{c["z"]["peak_db"]:+.1f} dB | x {report.fmt(c["x"]["f_3db_hz"], ".2f")} '
                     f'Hz {c["x"]["peak_db"]:+.1f} dB @ {c["x"]["f_peak_hz"]:.0f} Hz | '
                     f'{1e3 * c["x_sine"]["x_error_amplitude_m"]:.2f} mm')
    return '\n'.join(lines)


def report_section(summary, prefix=''):
    """Markdown section for a report."""
    lines = ['## Damping the sway modes: modal pressure feedback', '',
             'Beyond the paper: pressure feedback per oil-spring mode (`modal_pressure_feedback`,'
             f' g_sway = {summary["modal_gains"]["sway"]:g}) against eq. 39 on the platform, '
             '1 mm stepped sines and the x-sine.', '']
    rows = []
    for name, label in LAWS.items():
        c = summary['cases'][name]
        rows.append([label, report.fmt(c['z']['f_3db_hz'], '.2f'),
                     report.fmt(c['z']['peak_db'], '+.1f'), report.fmt(c['x']['f_3db_hz'], '.2f'),
                     report.fmt(c['x']['peak_db'], '+.1f'), report.fmt(c['x']['f_peak_hz'], '.0f'),
                     report.fmt(1e3 * c['x_sine']['x_error_amplitude_m'], '.2f'),
                     'yes' if c['stability']['stable'] else 'NO'])
    lines.append(report.markdown_table(
        ['law', 'heave -3 dB [Hz]', 'heave peak [dB]', 'x -3 dB [Hz]', 'x peak [dB]', 'at [Hz]',
         'x-sine error [mm]', 'stable'], rows, align='lrrrrrrc'))
    lines += ['', f'![bode]({prefix}{FILES["bode_plot"]})', '']
    return '\n'.join(lines)
