# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Small-motion closed-loop bandwidth of the platform (paper section 5: about 9 Hz vertically).

The paper: "Position tracking of small signals up to 9 Hz have been observed with a nominal
platform payload of 140 kg". This experiment measures the closed-loop frequency response of the
nonlinear models by stepped sines:

* the pose command is ``home + a sin(2 pi f t)`` along one axis (heave ``z`` or horizontal ``x``,
  ``a = 1 mm``); the leg setpoints are its inverse kinematics (eq. 1), offset by each law's trim
  (the setpoint that holds the platform at rest at home, so the absolute-pressure PF law's
  -1.8 mm static offset never appears); the response is the platform pose of the plant state
  (:func:`stewart_sim.plant.pose_of_state`), sampled at the control instants;
* each frequency is a separate run from rest: the amplitude ramps in over 0.1 s (raised cosine),
  then 0.3 s of settling (0.6 s for x: the sway modes ring with B alone), then a least-squares
  fit of ``sin, cos, 1, t`` over a whole number of periods covering at least 0.3 s (the constant
  and the drift take out the mean, e.g. a pressure offset); ``H = (fitted phasor) / a``;
* ``-3 dB``: the first crossing of ``|H| = -3 dB`` (relative to the command, interpolated in
  (log f, dB)); ``peak``: the largest ``|H|`` in dB over the grid and its frequency.

Cases: the single leg (the paper's own setting) with PF at K_v = 40 1/s, nominal and critically
lapped valve, and plain P at K_v = 20; the platform (:class:`stewart_sim.plant.Plant`, exact legs)
with PF at the preset gain (K_p = 21.6, K_v = 40), heave and x, with and without an 80 kg rider;
plain P at the preset's usable gain (K_p = 10.8, K_v = 20), heave and x; and a variant beyond the
paper that damps the sway modes: extra pressure feedback on the deviation from the static
pressure, ``X_v = PF - (g_p - 1) K_p A (l_d - L) (P_c - P_c0) / beta`` with ``g_p = 1.5`` (the
linear analysis gives it a modal damping ``~ (g_p - 1) K_v m_j``: largest for the heavy sway
modes). Every case also gets the small-signal stability check of :mod:`.gain_margin` (2 um
perturbation of all modes) at its gain, since a symmetric heave command does not excite an
unstable sway mode; and plain P at K_v = 40 on the platform is run from a 2 um perturbation to
show that it is unstable.

The linear analysis (:func:`stewart_control.analysis.cartesian_response`, exact mass model) is
given alongside. JSON (``bandwidth.json``) keys: ``experiment``, ``paper``, ``method``, ``cases``,
``p_at_40``, ``claims``, ``files``, ``runtime_s``; plots ``bandwidth_single_leg.png``,
``bandwidth_platform.png``, ``bandwidth_p40_unstable.png``.
"""

import math
import time
from pathlib import Path

import numpy as np

from stewart_control import analysis
from stewart_control.laws import PressureFeedbackLaw
from stewart_platform.errors import InputError
from stewart_platform.kinematics import leg_lengths
from stewart_sim import report
from stewart_sim.closed_loop import run_closed_loop
from stewart_sim.experiments import gain_margin as gm
from stewart_sim.plant import pose_of_state

NAME = 'bandwidth'
HELP = 'small-motion closed-loop frequency response: heave and x, P and pressure feedback'
PAPER_CLAIM = ('Position tracking of small signals up to 9 Hz have been observed with a nominal '
               'platform payload of 140 kg (Li and Salcudean 1997, section 5)')
FILES = {'data': 'bandwidth.json', 'single_leg_plot': 'bandwidth_single_leg.png',
         'platform_plot': 'bandwidth_platform.png',
         'platform_u0_plot': 'bandwidth_platform_u0.png',
         'amplitude_plot': 'bandwidth_amplitude.png',
         'unstable_plot': 'bandwidth_p40_unstable.png'}
#: Stepped-sine frequencies [Hz].
FREQS_HZ = (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 7.5, 8.0, 8.5, 9.0, 9.5, 10.0, 11.0, 12.0, 13.0,
            14.0, 15.0, 15.5, 16.0, 16.5, 17.0, 17.5, 18.0, 19.0, 20.0, 22.0, 25.0, 27.5, 30.0,
            32.5, 35.0, 40.0)
#: Amplitudes of the single-leg amplitude sweep [m] (the lap makes the response depend on it).
SWEEP_AMPLITUDES_M = (1e-4, 3e-4, 1e-3, 3e-3, 1e-2)
AXES = {'x': 0, 'z': 2}
DEFAULTS = {'amplitude_m': 1e-3, 'ramp_s': 0.1, 'settle_s': 0.3, 'measure_s': 0.3}
#: Largest value of each option (a run must end in minutes) [m, s].
OPTION_MAX = {'amplitude_m': 0.01, 'ramp_s': 10.0, 'settle_s': 60.0, 'measure_s': 60.0}
#: Settling-time multiplier of the horizontal cases (the sway modes ring with B alone).
SETTLE_FACTOR_X = 2.0
#: Pressure-gain multiplier of the damped PF variant.
DAMPED_PRESSURE_GAIN = 1.5
RIDER_KG = 80.0


class DampedPressureFeedbackLaw(PressureFeedbackLaw):
    """Eq. 39 plus ``-(g_p - 1) K_p A (l_d - L) (P_c - P_c0) / beta`` (beyond the paper).

    :param pressure_gain: ``g_p`` (1: the paper's law).
    :param p_static: static pressures ``P_c0`` (n,) [Pa] (the extra term sees only the dynamic
        pressure, so the static offset stays that of eq. 39).
    """

    name = 'pressure_feedback_damped'

    def __init__(self, platform, kp, n_legs=6, pressure_gain=DAMPED_PRESSURE_GAIN,
                 p_static=0.0):
        super().__init__(platform, kp, n_legs)
        self.pressure_gain = float(pressure_gain)
        self.p_static = np.broadcast_to(np.asarray(p_static, dtype=np.float64),
                                        (self.n_legs,)).copy()

    def _spool(self, l_d, y, feedforward):
        ka = self.kp * self.area
        extra = (self.pressure_gain - 1.0) * ka * (l_d - self.zero_volume_length) \
            * (y[:, 2] - self.p_static) / self.beta
        return super()._spool(l_d, y, feedforward) - extra


def damped_factory(plant, pressure_gain=DAMPED_PRESSURE_GAIN):
    """``law_factory`` for :func:`.gain_margin.step_run` with the plant's static pressures."""
    x0, _ = plant.equilibrium()
    p0 = plant.leg_state(x0)[:, 2]

    def factory(platform, kp, n_legs):
        return DampedPressureFeedbackLaw(platform, kp, n_legs, pressure_gain, p0)
    return factory


def add_arguments(parser):
    """Add this experiment's options to an argparse parser.

    :param parser: :class:`argparse.ArgumentParser`.
    """
    parser.add_argument('--amplitude-m', dest='amplitude_m', type=float, default=None,
                        metavar='A', help='sine amplitude of the pose command [m] (default '
                                          f'{DEFAULTS["amplitude_m"]:g})')
    parser.add_argument('--settle-s', dest='settle_s', type=float, default=None, metavar='T',
                        help=f'settling time per frequency [s] (default {DEFAULTS["settle_s"]:g})')


def options_from(args):
    """Options (dict with the keys of :data:`DEFAULTS`) from an argparse namespace or ``None``.

    :raises InputError: for a non-positive or non-finite value, or an amplitude above 10 mm.
    """
    out = {}
    for key, default in DEFAULTS.items():
        value = getattr(args, key, None) if args is not None else None
        value = default if value is None else float(value)
        if not (math.isfinite(value) and 0.0 < value <= OPTION_MAX[key]):
            raise InputError(f'{key} = {value!r} must be in (0, {OPTION_MAX[key]:g}]')
        out[key] = value
    if out['amplitude_m'] > 0.01:
        raise InputError(f'amplitude_m = {out["amplitude_m"]!r} must be <= 0.01 m (small motion)')
    return out


# -- one sine --------------------------------------------------------------------------------
def fit_sine(t, y, freq_hz):
    """Least-squares ``y = s sin(w t) + c cos(w t) + b0 + b1 t``: the phasor ``s + j c``.

    Relative to a command ``a sin(w t)``, ``H = (s + j c) / a``.
    :returns: ``(phasor, residual_rms)``.
    """
    w = 2.0 * math.pi * freq_hz
    tt = t - t[0]
    a = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t), tt])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    res = y - a @ coef
    return complex(coef[0], coef[1]), float(np.sqrt(np.mean(res ** 2)))


def sine_run(plant, law, freq_hz, amplitude, axis=None, opts=None):
    """One stepped-sine run (see the module docstring).

    :param plant: single-leg (``axis=None``: the leg length) or platform plant.
    :param law: a law of the plant's leg count with the wanted gain.
    :param axis: pose axis 0..5 of the command and the response (platform).
    :returns: dict ``freq_hz``, ``h`` (complex), ``residual`` (fit residual rms / amplitude),
        ``t``, ``command``, ``response`` (deviation from rest) [m].
    """
    opts = dict(DEFAULTS, **(opts or {}))
    period = plant.control_period
    n_meas = max(1, math.ceil(opts['measure_s'] * freq_hz))
    t_meas = n_meas / freq_hz
    t_total = opts['ramp_s'] + opts['settle_s'] + t_meas
    k_total = int(math.ceil(t_total / period)) + 1
    t = np.arange(k_total) * period
    ramp = np.where(t < opts['ramp_s'], 0.5 - 0.5 * np.cos(math.pi * t / opts['ramp_s']), 1.0)
    cmd = amplitude * ramp * np.sin(2.0 * math.pi * freq_hz * t)
    x0, u0 = plant.equilibrium()
    l_trim = gm.trim_setpoint(plant, law, x0, u0)
    if axis is None:
        sp = (l_trim + cmd)[:, None]
        res = run_closed_loop(plant, law, sp, x0=x0, u0=u0)
        y = res.length[:, 0] - plant.leg_state(x0)[0, 0]
    else:
        geo = plant.platform.geometry
        home = np.asarray(geo.home_pose, dtype=np.float64)
        poses = np.tile(home, (k_total, 1))
        poses[:, axis] += cmd
        sp = leg_lengths(geo, poses) - leg_lengths(geo, home) + l_trim
        res = run_closed_loop(plant, law, sp, x0=x0, u0=u0, record_states=True)
        y = pose_of_state(res.states)[:, axis] - home[axis]
    sel = t >= t_total - t_meas - 1e-9
    phasor, rms = fit_sine(t[sel], y[sel], freq_hz)
    return {'freq_hz': freq_hz, 'h': phasor / amplitude, 'residual': rms / amplitude,
            't': t, 'command': cmd, 'response': y}


def frequency_response(plant, make, freqs=FREQS_HZ, axis=None, opts=None):
    """Stepped-sine response at ``freqs``.

    :param make: ``make() -> law`` (a fresh law per run).
    :returns: dict ``freqs_hz``, ``h`` (complex array), ``residual``, ``f_3db_hz``, ``peak_db``,
        ``f_peak_hz``, ``low_freq_db`` (gain at the lowest frequency).
    """
    opts = dict(DEFAULTS, **(opts or {}))
    runs = [sine_run(plant, make(), f, opts['amplitude_m'], axis, opts) for f in freqs]
    h = np.array([r['h'] for r in runs])
    out = {'freqs_hz': np.asarray(freqs, dtype=np.float64), 'h': h,
           'residual': np.array([r['residual'] for r in runs])}
    out.update(analysis.bandwidth_of(out['freqs_hz'], np.abs(h), 1.0))
    out['low_freq_db'] = float(20.0 * np.log10(abs(h[0])))
    return out


# -- the cases -------------------------------------------------------------------------------
def case_list(platform):
    """The measured cases: dicts ``key``, ``model``, ``law``, ``kp``, ``axis``, ``payload``,
    ``valve``, ``damped``, ``label``.
    """
    kp_pf = platform.control.kp_pressure_feedback
    kp_p = platform.control.kp_p_only
    cases = [
        ('single_leg_pf', 'single_leg', 'pressure_feedback', kp_pf, None, 0.0, 'nominal', False),
        ('single_leg_pf_u0', 'single_leg', 'pressure_feedback', kp_pf, None, 0.0,
         'critically_lapped', False),
        ('single_leg_p', 'single_leg', 'p', kp_p, None, 0.0, 'nominal', False),
        ('heave_pf', 'platform', 'pressure_feedback', kp_pf, 'z', 0.0, 'nominal', False),
        ('x_pf', 'platform', 'pressure_feedback', kp_pf, 'x', 0.0, 'nominal', False),
        ('heave_pf_rider', 'platform', 'pressure_feedback', kp_pf, 'z', RIDER_KG, 'nominal',
         False),
        ('x_pf_rider', 'platform', 'pressure_feedback', kp_pf, 'x', RIDER_KG, 'nominal', False),
        ('heave_p', 'platform', 'p', kp_p, 'z', 0.0, 'nominal', False),
        ('x_p', 'platform', 'p', kp_p, 'x', 0.0, 'nominal', False),
        ('heave_pf_damped', 'platform', 'pressure_feedback', kp_pf, 'z', 0.0, 'nominal', True),
        ('x_pf_damped', 'platform', 'pressure_feedback', kp_pf, 'x', 0.0, 'nominal', True),
        ('heave_pf_u0', 'platform', 'pressure_feedback', kp_pf, 'z', 0.0, 'critically_lapped',
         False),
        ('heave_pf_rider_u0', 'platform', 'pressure_feedback', kp_pf, 'z', RIDER_KG,
         'critically_lapped', False),
        ('x_pf_u0', 'platform', 'pressure_feedback', kp_pf, 'x', 0.0, 'critically_lapped', False),
        ('x_pf_damped_u0', 'platform', 'pressure_feedback', kp_pf, 'x', 0.0, 'critically_lapped',
         True),
    ]
    out = []
    for key, model, law, kp, axis, payload, valve, damped in cases:
        kv = analysis.kv_from_kp(platform, kp)
        name = {'p': 'P', 'pressure_feedback': 'PF'}[law] + (f' g_p={DAMPED_PRESSURE_GAIN:g}'
                                                              if damped else '')
        where = 'single leg' if model == 'single_leg' else f'platform {axis}'
        extra = (' +80 kg' if payload else '') + (' U=0' if valve != 'nominal' else '')
        out.append({'key': key, 'model': model, 'law': law, 'kp': kp, 'kv': kv, 'axis': axis,
                    'payload': payload, 'valve': valve, 'damped': damped,
                    'label': f'{where}, {name}, K_v={kv:.0f}{extra}'})
    return out


def _plant(platform, case):
    pl = gm.valve_variant(platform, case['valve'])
    if case['model'] == 'single_leg':
        return gm.make_plant(pl, 'single_leg')
    return gm.make_plant(pl, 'platform', payload_mass=case['payload'])


def _analysis(platform, case, freqs):
    """Linear prediction of a case's response at ``freqs`` (complex) and its bandwidth."""
    pl = gm.valve_variant(platform, case['valve'])
    kw = {'pressure_gain': DAMPED_PRESSURE_GAIN} if case['damped'] else {}
    if case['model'] == 'single_leg':
        h = analysis.closed_loop_response(pl, case['law'], case['kv'], freqs, **kw)
    else:
        h = analysis.cartesian_response(pl, case['law'], case['kv'], freqs,
                                        AXES[case['axis']], payload_mass=case['payload'], **kw)
    dense = np.geomspace(0.5, 60.0, 1500)
    if case['model'] == 'single_leg':
        hd = analysis.closed_loop_response(pl, case['law'], case['kv'], dense, **kw)
    else:
        hd = analysis.cartesian_response(pl, case['law'], case['kv'], dense,
                                         AXES[case['axis']], payload_mass=case['payload'], **kw)
    out = analysis.bandwidth_of(dense, np.abs(hd), 1.0)
    out['h'] = h
    return out


def stability_check(plant, case):
    """The small-signal check of :mod:`.gain_margin` at the case's gain.

    :returns: dict ``stable``, ``decay_rate_per_s``.
    """
    factory = damped_factory(plant) if case['damped'] else None
    run = gm.step_run(plant, case['law'], None, gm.mode_perturbation(plant, 2e-6), 1.0,
                      law_factory=factory, kp=case['kp'])
    stable, rate = gm.judge(run, 'local', case['model'])
    return {'stable': bool(stable), 'decay_rate_per_s': rate}


def measure_case(platform, case, opts, freqs=FREQS_HZ):
    """Frequency response, analysis and stability of one case (see :func:`case_list`)."""
    plant = _plant(platform, case)
    factory = damped_factory(plant) if case['damped'] else None

    def make():
        return gm.make_law_for(plant, case['law'], case['kp'], factory)

    opts = dict(opts)
    if case['axis'] == 'x':
        opts['settle_s'] *= SETTLE_FACTOR_X
    fr = frequency_response(plant, make, freqs, None if case['axis'] is None
                            else AXES[case['axis']], opts)
    return {'case': case, 'measured': fr, 'analysis': _analysis(platform, case, freqs),
            'stability': stability_check(plant, case)}


def amplitude_sweep(platform, opts, amplitudes=SWEEP_AMPLITUDES_M, freqs=FREQS_HZ, reuse=None):
    """Single leg, PF at the preset gain, nominal valve: the response at several amplitudes.

    :param reuse: a :func:`frequency_response` already measured at ``opts['amplitude_m']``.
    :returns: dict ``rows`` (per amplitude ``amplitude_m``, ``f_3db_hz``, ``peak_db``,
        ``f_peak_hz``, ``h``) and ``analysis`` (``outside_lap`` and ``in_lap`` bandwidths).
    """
    plant = gm.make_plant(platform, 'single_leg')
    kp = platform.control.kp_pressure_feedback
    kv = analysis.kv_from_kp(platform, kp)
    rows = []
    for amp in amplitudes:
        if reuse is not None and amp == opts['amplitude_m']:
            fr = reuse
        else:
            fr = frequency_response(plant, lambda: gm.make_law_for(plant, 'pressure_feedback', kp),
                                    freqs, None, dict(opts, amplitude_m=amp))
        rows.append({'amplitude_m': amp, 'f_3db_hz': fr['f_3db_hz'], 'peak_db': fr['peak_db'],
                     'f_peak_hz': fr['f_peak_hz'], 'h': fr['h']})
    lap = analysis.lap_gain_ratio(platform)
    ana = {'outside_lap': analysis.bandwidth(platform, 'pressure_feedback', kv, f_max=60.0),
           'in_lap': analysis.bandwidth(platform, 'pressure_feedback', kv, f_max=60.0,
                                        underlap_gain=lap)}
    return {'kv': kv, 'freqs_hz': np.asarray(freqs, dtype=np.float64), 'rows': rows,
            'analysis': ana}


def p_at_40(platform, duration_s=1.5):
    """Plain P at K_v = 40 on the platform from a 2 um all-mode perturbation (and PF alongside).

    :returns: dict per law: ``stable``, ``decay_rate_per_s``, ``final_p2p_pose`` (6,) of the last
        100 ms [m, rad], and the run's ``t`` and ``pose`` deviation (K, 6).
    """
    plant = gm.make_plant(platform, 'platform')
    step = gm.mode_perturbation(plant, 2e-6)
    home = np.asarray(platform.geometry.home_pose, dtype=np.float64)
    out = {}
    for key, law in (('p', 'p'), ('pf', 'pressure_feedback')):
        run = gm.step_run(plant, law, 40.0, step, duration_s, record_states=True)
        stable, rate = gm.judge(run, 'local', 'platform')
        pose = pose_of_state(run['result'].states) - home
        t = run['t']
        p2p = gm.window_peak_to_peak(t, pose, duration_s - 0.1, duration_s)
        out[key] = {'stable': bool(stable), 'decay_rate_per_s': rate, 'final_p2p_pose': p2p,
                    'max_leg_p2p_m': float(np.max(gm.window_peak_to_peak(
                        t, run['deviation'], duration_s - 0.1, duration_s))),
                    't': t, 'pose': pose}
    return out


# -- output ----------------------------------------------------------------------------------
def _db(h):
    return 20.0 * np.log10(np.maximum(np.abs(h), 1e-12))


def _plot_fr(path, results, keys, title):
    fig = report.new_figure((11.0, 8.0))
    ax_m = fig.add_subplot(2, 1, 1)
    ax_p = fig.add_subplot(2, 1, 2, sharex=ax_m)
    for i, key in enumerate(keys):
        r = results[key]
        f = r['measured']['freqs_hz']
        h = r['measured']['h']
        ha = r['analysis']['h']
        color = f'C{i}'
        ax_m.semilogx(f, _db(h), 'o-', color=color, ms=3, lw=1.0, label=r['case']['label'])
        ax_m.semilogx(f, _db(ha), '--', color=color, lw=0.8)
        ax_p.semilogx(f, np.degrees(np.unwrap(np.angle(h))), 'o-', color=color, ms=3, lw=1.0)
        ax_p.semilogx(f, np.degrees(np.unwrap(np.angle(ha))), '--', color=color, lw=0.8)
    ax_m.axhline(-3.0, color='k', lw=0.6, ls=':')
    ax_m.set_ylabel('|H| [dB] (solid: measured, dashed: linear analysis)')
    ax_m.set_ylim(-25.0, 15.0)
    ax_m.grid(True, which='both', alpha=0.3)
    ax_m.legend(fontsize=7)
    ax_p.set_ylabel('phase [deg]')
    ax_p.set_xlabel('frequency [Hz]')
    ax_p.grid(True, which='both', alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    report.save_figure(fig, path)


def _plot_sweep(path, sweep, u0):
    fig = report.new_figure((10.0, 5.5))
    ax = fig.add_subplot(1, 1, 1)
    f = sweep['freqs_hz']
    for i, r in enumerate(sweep['rows']):
        ax.semilogx(f, _db(r['h']), 'o-', ms=3, lw=1.0, color=f'C{i}',
                    label=f'preset valve, {1e3 * r["amplitude_m"]:g} mm')
    ax.semilogx(f, _db(u0['measured']['h']), 's-', ms=3, lw=1.0, color='k',
                label='U = 0, 1 mm')
    ax.semilogx(f, _db(u0['analysis']['h']), '--', lw=0.8, color='k',
                label='linear analysis (outside the lap)')
    ax.axhline(-3.0, color='k', lw=0.6, ls=':')
    ax.set_xlabel('frequency [Hz]')
    ax.set_ylabel('|l / l_d| [dB]')
    ax.set_ylim(-12.0, 4.0)
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f'Single leg, PF at K_v = {sweep["kv"]:.0f} 1/s: the lap makes the small-motion '
                 'response depend on the amplitude', fontsize=9)
    fig.tight_layout()
    report.save_figure(fig, path)


def _plot_unstable(path, res):
    fig = report.new_figure((11.0, 6.0))
    names = ('x [mm]', 'y [mm]', 'z [mm]', 'roll [mrad]', 'pitch [mrad]', 'yaw [mrad]')
    for j, key in enumerate(('p', 'pf')):
        r = res[key]
        ax = fig.add_subplot(1, 2, j + 1)
        for a in range(6):
            ax.plot(r['t'], 1e3 * r['pose'][:, a], lw=0.7, label=names[a])
        state = 'stable' if r['stable'] else 'UNSTABLE'
        ax.set_title(f'{"P" if key == "p" else "PF"} at K_v = 40 1/s: {state} '
                     f'(envelope rate {r["decay_rate_per_s"]:+.1f} 1/s)', fontsize=9)
        ax.set_xlabel('t [s]')
        ax.set_ylabel('pose deviation after a 2 um perturbation')
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    report.save_figure(fig, path)


def _row(r):
    m, a = r['measured'], r['analysis']
    return {'label': r['case']['label'], 'kv': r['case']['kv'], 'kp': r['case']['kp'],
            'f_3db_hz': m['f_3db_hz'], 'peak_db': m['peak_db'], 'f_peak_hz': m['f_peak_hz'],
            'low_freq_db': m['low_freq_db'], 'max_fit_residual': float(np.max(m['residual'])),
            'analysis_f_3db_hz': a['f_3db_hz'], 'analysis_peak_db': a['peak_db'],
            'analysis_f_peak_hz': a['f_peak_hz'], 'locally_stable': r['stability']['stable'],
            'decay_rate_per_s': r['stability']['decay_rate_per_s']}


def _claims(rows, p40):
    def ok(key, min_bw=9.0, max_peak=3.0):
        r = rows[key]
        return bool(r['f_3db_hz'] is not None and r['f_3db_hz'] >= min_bw
                    and r['peak_db'] <= max_peak)

    sl = rows['single_leg_pf']['f_3db_hz']
    return {
        'pf_heave_at_least_9hz_no_peak_over_3db': ok('heave_pf'),
        'pf_heave_rider_at_least_9hz_no_peak_over_3db': ok('heave_pf_rider'),
        'p_at_kv_40_platform_unstable': not p40['p']['stable'],
        'pf_at_kv_40_platform_stable': p40['pf']['stable'],
        'x_shows_sway_peak': bool(rows['x_pf']['peak_db'] > 3.0
                                  and 12.0 <= rows['x_pf']['f_peak_hz'] <= 20.0),
        'pf_heave_u0_at_least_9hz_no_peak_over_3db': ok('heave_pf_u0'),
        'pf_heave_rider_u0_at_least_9hz_no_peak_over_3db': ok('heave_pf_rider_u0'),
        'single_leg_pf_bandwidth_hz': sl,
        'single_leg_pf_u0_bandwidth_hz': rows['single_leg_pf_u0']['f_3db_hz'],
        'single_leg_pf_u0_within_5pct_of_8_87': bool(
            rows['single_leg_pf_u0']['f_3db_hz'] is not None
            and abs(rows['single_leg_pf_u0']['f_3db_hz'] / 8.87 - 1.0) <= 0.05),
        'single_leg_pf_within_5pct_of_8_87': bool(sl is not None and abs(sl / 8.87 - 1.0) <= 0.05),
    }


def run(platform, out_dir, args=None):
    """Measure every case, write the JSON and the plots, return the summary.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param out_dir: output directory (created if needed).
    :param args: argparse namespace (``amplitude_m``, ``settle_s``) or ``None``.
    """
    t_start = time.perf_counter()
    opts = options_from(args)
    out = report.ensure_out_dir(out_dir)
    freqs = tuple(FREQS_HZ)
    results = {c['key']: measure_case(platform, c, opts, freqs) for c in case_list(platform)}
    sweep = amplitude_sweep(platform, opts, SWEEP_AMPLITUDES_M, freqs,
                            reuse=results['single_leg_pf']['measured'])
    p40 = p_at_40(platform)
    _plot_sweep(out / FILES['amplitude_plot'], sweep, results['single_leg_pf_u0'])
    _plot_fr(out / FILES['single_leg_plot'], results,
             ['single_leg_pf', 'single_leg_pf_u0', 'single_leg_p'],
             'Single leg: closed-loop l / l_d, 1 mm stepped sines')
    _plot_fr(out / FILES['platform_plot'], results,
             ['heave_pf', 'heave_pf_rider', 'x_pf', 'x_pf_rider', 'heave_p', 'x_p',
              'heave_pf_damped', 'x_pf_damped'],
             'Platform (exact legs): pose / pose command, 1 mm stepped sines')
    _plot_fr(out / FILES['platform_u0_plot'], results,
             ['heave_pf_u0', 'heave_pf_rider_u0', 'x_pf_u0', 'x_pf_damped_u0'],
             'Platform (exact legs), critically lapped valve (U = 0): 1 mm stepped sines')
    _plot_unstable(out / FILES['unstable_plot'], p40)
    rows = {k: _row(r) for k, r in results.items()}
    summary = {
        'experiment': NAME,
        'paper': PAPER_CLAIM,
        'method': dict(opts, freqs_hz=list(freqs), settle_factor_x=SETTLE_FACTOR_X,
                       reference='-3 dB and peak relative to the command (0 dB = 1)',
                       damped_pressure_gain=DAMPED_PRESSURE_GAIN),
        'cases': rows,
        'responses': {k: {'freqs_hz': r['measured']['freqs_hz'],
                          'gain_db': _db(r['measured']['h']),
                          'phase_deg': np.degrees(np.angle(r['measured']['h'])),
                          'analysis_gain_db': _db(r['analysis']['h'])}
                      for k, r in results.items()},
        'p_at_40': {k: {kk: vv for kk, vv in v.items() if kk not in ('t', 'pose')}
                    for k, v in p40.items()},
        'amplitude_sweep': {
            'kv': sweep['kv'],
            'rows': [{k: v for k, v in r.items() if k != 'h'} for r in sweep['rows']],
            'analysis': {k: {kk: v[kk] for kk in ('f_3db_hz', 'peak_db', 'f_peak_hz')}
                         for k, v in sweep['analysis'].items()}},
        'claims': _claims(rows, p40),
        'files': dict(FILES),
    }
    summary['runtime_s'] = time.perf_counter() - t_start
    report.write_json(Path(out) / FILES['data'], summary)
    return report.json_safe(summary)


def text_summary(summary):
    """A few lines for the terminal."""
    lines = ['bandwidth: -3 dB [Hz] and peak [dB] (measured | linear analysis)']
    for r in summary['cases'].values():
        lines.append(f'  {r["label"]:40s} {report.fmt(r["f_3db_hz"], ".2f"):>6s} Hz '
                     f'{r["peak_db"]:+5.1f} dB @ {r["f_peak_hz"]:4.1f} Hz | '
                     f'{report.fmt(r["analysis_f_3db_hz"], ".2f"):>6s} Hz '
                     f'{r["analysis_peak_db"]:+5.1f} dB  '
                     f'{"stable" if r["locally_stable"] else "UNSTABLE (small signal)"}')
    p = summary['p_at_40']['p']
    lines.append(f'  platform P at K_v = 40: {"stable" if p["stable"] else "UNSTABLE"} '
                 f'(envelope rate {p["decay_rate_per_s"]:+.1f} 1/s)')
    return '\n'.join(lines)


def report_section(summary, prefix=''):
    """Markdown section for a report."""
    lines = ['## Small-motion bandwidth', '', f'> {summary["paper"]}', '',
             '1 mm stepped sines of the pose command; -3 dB and peak relative to the command.', '']
    rows = [[r['label'], report.fmt(r['f_3db_hz'], '.2f'), report.fmt(r['peak_db'], '+.1f'),
             report.fmt(r['f_peak_hz'], '.1f'), report.fmt(r['analysis_f_3db_hz'], '.2f'),
             report.fmt(r['analysis_peak_db'], '+.1f'),
             'yes' if r['locally_stable'] else 'NO'] for r in summary['cases'].values()]
    lines.append(report.markdown_table(
        ['case', '-3 dB [Hz]', 'peak [dB]', 'at [Hz]', 'analysis -3 dB', 'analysis peak',
         'small-signal stable'], rows, align='lrrrrrc'))
    lines += ['', f'![platform]({prefix}{FILES["platform_plot"]})', '']
    return '\n'.join(lines)
