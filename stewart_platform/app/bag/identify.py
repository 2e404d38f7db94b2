# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart bag identify``: the valve and the cylinder identified from a recorded noise run.

ROS-free: reads the bag with :mod:`stewart_platform.app.bag.bagio` (the ``rosbags`` library).

The input is ``valve_command`` (``u``, normalised spool command), the output ``leg_state``
(length, and blind-end pressure). A bag has no spool measurement, so the whole chain is fitted
(:func:`stewart_sim.sysid.fit_valve_cylinder`)::

    l / u = K / (s (s^2/w_e^2 + 2 xi_e s/w_e + 1) (s^2/w_h^2 + 2 xi_h s/w_h + 1)) H_0(s) e^{-s D}

with the zero-order hold ``H_0`` of the ``T_s`` command and ``K = X_max K_q / A``. The same H1
estimate with coherence (:func:`stewart_sim.sysid.frequency_response`, Welch, linearly detrended
segments) and weighted log fit as the identification experiment
(:mod:`stewart_sim.experiments.noise_identification`), on the **heave coordinate**: the six-leg
means of ``u``, the length and the pressure (the experiment's heave run excites all six valves
alike).

Timing: the plant applies the command answering sample k over ``[t_{k+d}, t_{k+d+1})``
(``d = control.delay_samples``, ``msg_docs/valve_command.md``). Each ``valve_command`` is
matched to the latest ``leg_state`` logged at or before it (the sample it answers), and the
applied command of sample i is the answer to sample ``i - d``; ``--delay-samples`` overrides
``d``. Sample times as :mod:`.analyze` takes them (``/clock`` in lockstep).

Model values (as the experiment computes them, with its functions): ``omega_e``, ``xi_e`` of the
preset; ``omega_h``, ``xi_h`` of the linearised leg with the valve's null flow-pressure coefficient
``K_c`` (:meth:`stewart_platform.hydraulics.LegLinearModel.leaky_cylinder`) carrying the heave
modal mass (:func:`stewart_sim.linearize.heave_modal_mass`), at the record's mean length and
pressure; the gain against ``X_max K_q / A`` in the lap, outside it, and the statistical
linearisation over the recorded pressures and the spool the valve model predicts from ``u``.

The pressure response ``P_c / u`` is estimated too and plotted against the prediction of the
fitted chain and the leg's force balance, ``A P_c = (M s^2 + B s) l``.

Files: ``identify.json`` (also returned), ``identify_length.png`` (u -> l: magnitude, phase,
coherence, fitted and model), ``identify_pressure.png`` (u -> P_c), ``report.md``.
"""

import math
import time

import numpy as np

from stewart_platform.app.argtypes import bounded_float, bounded_int
from stewart_platform.app.bag import bagio
from stewart_platform.app.bag.analyze import (
    add_bag_out_options,
    latest_at_or_before,
    prepare_out_dir,
    print_summary,
    read_run,
)
from stewart_platform.conventions import LEG_NAMES
from stewart_platform.errors import StewartError

#: Fitted band [Hz] (the resonance and the valve's corner), and the coherence band.
BAND_HZ = (1.0, 150.0)
COHERENCE_BAND_HZ = (1.0, 40.0)
NPERSEG = 4096
FILES = {'data': 'identify.json', 'length_plot': 'identify_length.png',
         'pressure_plot': 'identify_pressure.png', 'report': 'report.md'}


def applied_commands(ls_log_ns, vc_log_ns, vc, delay):
    """The command applied over each sample period.

    :param ls_log_ns: (N,) log times of ``leg_state`` (sorted).
    :param vc_log_ns: (M,) log times of ``valve_command`` (sorted); :param vc: (M, 6).
    :param delay: samples between a sample and the application of its answer.
    :returns: ``(applied (N, 6) with NaN where unknown, answered (N,) bool)``: a sample without
        an answer of its own holds the previous answer (as the plant holds the last command).
    """
    n = len(ls_log_ns)
    sample = latest_at_or_before(np.asarray(ls_log_ns), np.asarray(vc_log_ns))
    answer = np.full((n, 6), np.nan)
    answered = np.zeros(n, dtype=bool)
    ok = sample >= 0
    answer[sample[ok]] = vc[ok]                        # the last answer of a sample wins
    answered[sample[ok]] = True
    # hold the previous answer where a sample had none
    idx = np.where(answered, np.arange(n), -1)
    np.maximum.accumulate(idx, out=idx)
    held = np.full((n, 6), np.nan)
    held[idx >= 0] = answer[idx[idx >= 0]]
    applied = np.full((n, 6), np.nan)
    d = int(delay)
    if d < n:
        applied[d:] = held[:n - d] if d else held
    return applied, answered


def model_values(platform, length_m, pressure_pa, u=None, fs=None, legs='exact'):
    """The model's parameters of the heave chain, with the identification experiment's
    functions (see the module docstring); a dict.
    """
    from stewart_platform import hydraulics
    from stewart_sim import linearize as lin
    act = platform.actuator
    masses = lin.heave_modal_mass(platform, legs=legs)
    model = hydraulics.leg_linear_model(platform, masses['modal'], length=float(length_m),
                                        p_c=float(pressure_pa))
    _, w_kc, xi_kc = model.leaky_cylinder()
    op = hydraulics.operating_point(platform, float(pressure_pa))
    out = {'omega_e_hz': act.valve_frequency_hz, 'xi_e': act.valve_damping,
           'omega_h_hz': w_kc / (2.0 * math.pi), 'xi_h': xi_kc,
           'omega_h_hz_eq31': model.omega_h / (2.0 * math.pi), 'xi_h_eq31': model.xi_h,
           'mass_kg': masses['modal'], 'length_m': float(length_m),
           'pressure_pa': float(pressure_pa), 'oil_volume_m3': model.volume,
           'friction_ns_per_m': model.friction, 'area_m2': model.area, 'k_c_null': op.k_c,
           'gain_in_lap': act.spool_max * op.k_q / model.area,
           'gain_outside_lap': act.spool_max * op.k_q_outside_lap / model.area,
           'legs': legs}
    out['_omega'] = (act.omega_e, w_kc)
    return out


def _spool_estimate(platform, u, fs):
    """Spool positions [m] the valve model (eq. 30, ZOH-discretised) predicts from ``u``."""
    from scipy import signal
    act = platform.actuator
    w, z = act.omega_e, act.valve_damping
    sysd = signal.cont2discrete(([act.spool_max * w * w], [1.0, 2.0 * z * w, w * w]),
                                1.0 / fs, method='zoh')
    b, a = np.squeeze(sysd[0]), np.squeeze(sysd[1])
    u0 = float(u[0])
    return signal.lfilter(b, a, u - u0) + act.spool_max * u0


def equivalent_gain(platform, u, pressure, fs, model):
    """``X_max K_q,eq / A`` with ``K_q,eq`` the mean local flow gain over the recorded pressures
    and the spool the valve model predicts from ``u`` (the experiment's statistical
    linearisation,
    :func:`stewart_sim.experiments.noise_identification.equivalent_flow_coefficients`).
    """
    from stewart_sim.experiments import noise_identification as exp
    x_v = _spool_estimate(platform, u, fs)
    stride = max(10, len(u) // 6000)
    kq, kc = exp.equivalent_flow_coefficients(platform, x_v, pressure, stride=stride)
    return platform.actuator.spool_max * kq / model['area_m2'], kq, kc


def _err(fitted, model):
    return 100.0 * (fitted - model) / model


def _fit_dict(fit):
    return {'gain_m_per_s': fit.gain, 'omega_e_hz': fit.valve_frequency_hz, 'xi_e': fit.xi_e,
            'omega_h_hz': fit.cylinder_frequency_hz, 'xi_h': fit.xi_h,
            'rms_log_error': fit.rms_log_error, 'band_hz': list(fit.band_hz),
            'converged': bool(fit.success)}


def identify_run(platform, t_ns, log_ns, leg_state, vc_log_ns, vc, *, delay=None,
                 fmin=BAND_HZ[0], fmax=BAND_HZ[1], nperseg=NPERSEG, per_leg=True,
                 legs='exact'):
    """The identification of arrays as :func:`.analyze.read_run` gives them (a dict; plot
    data under ``'_plot'``).
    """
    from stewart_sim import sysid as ident
    delay = int(platform.control.delay_samples if delay is None else delay)
    if delay < 0:
        raise StewartError(f'--delay-samples {delay} must be >= 0')
    applied, answered = applied_commands(log_ns, vc_log_ns, vc, delay)
    good = np.all(np.isfinite(applied), axis=1) & np.all(np.isfinite(leg_state[:, :, :]),
                                                         axis=(1, 2))
    rows = np.flatnonzero(good)
    if rows.size < 64:
        raise bagio.BagError(f'only {rows.size} samples have both a leg_state and an applied '
                             'valve_command: nothing to identify')
    # the longest run of consecutive usable samples (spectra need a gap-free record)
    breaks = np.flatnonzero(np.diff(rows) != 1)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks + 1, [rows.size]])
    k = int(np.argmax(ends - starts))
    sel = rows[starts[k]:ends[k]]
    t = np.asarray(t_ns)[sel]
    dt = np.diff(t) * 1e-9
    period = float(np.median(dt))
    if not period > 0.0:
        raise bagio.BagError('leg_state sample times do not increase')
    jitter = float(np.max(np.abs(dt - period)) / period) if dt.size else 0.0
    fs = 1.0 / period
    hold = period
    u6 = applied[sel]
    l6 = leg_state[sel, :, 0]
    p6 = leg_state[sel, :, 2]
    u, length, pressure = u6.mean(axis=1), l6.mean(axis=1), p6.mean(axis=1)
    n = u.size
    nps = min(int(nperseg), n // 4)
    if nps < 16:
        raise bagio.BagError(f'{n} usable samples are too few for spectra')
    fr = ident.frequency_response(u, length, fs, nperseg=nps)
    fr_p = ident.frequency_response(u, pressure, fs, nperseg=nps)

    model = model_values(platform, float(np.mean(length)), float(np.mean(pressure)), legs=legs)
    g_eq, kq_eq, kc_eq = equivalent_gain(platform, u, pressure, fs, model)
    model['gain_equivalent'] = g_eq
    model['k_q_equivalent'], model['k_c_equivalent'] = kq_eq, kc_eq
    w_e, w_h = model.pop('_omega')
    guess = [(g_eq, w_e, model['xi_e'], w_h, model['xi_h'])]
    fit = ident.fit_valve_cylinder(fr.f, fr.H, fr.coherence, fmin, fmax, hold_s=hold,
                                   guesses=guess)
    fitted = _fit_dict(fit)
    errors = {'omega_e': _err(fit.omega_e, w_e), 'xi_e': _err(fit.xi_e, model['xi_e']),
              'omega_h': _err(fit.omega_h, w_h), 'xi_h': _err(fit.xi_h, model['xi_h']),
              'omega_h_vs_eq31': _err(fit.cylinder_frequency_hz, model['omega_h_hz_eq31']),
              'xi_h_vs_eq31': _err(fit.xi_h, model['xi_h_eq31']),
              'gain_vs_equivalent': _err(fit.gain, g_eq),
              'gain_vs_in_lap': _err(fit.gain, model['gain_in_lap']),
              'gain_vs_outside_lap': _err(fit.gain, model['gain_outside_lap'])}
    coherence = {'length': ident.band_stats(fr.f, fr.coherence, *COHERENCE_BAND_HZ),
                 'pressure': ident.band_stats(fr_p.f, fr_p.coherence, *COHERENCE_BAND_HZ)}
    rows_leg = []
    if per_leg:
        for i in range(6):
            fr_i = ident.frequency_response(u6[:, i], l6[:, i], fs, nperseg=nps)
            fi = ident.fit_valve_cylinder(fr_i.f, fr_i.H, fr_i.coherence, fmin, fmax,
                                          hold_s=hold, guesses=[(fit.gain, fit.omega_e,
                                                                 fit.xi_e, fit.omega_h,
                                                                 fit.xi_h)])
            rows_leg.append({'leg': LEG_NAMES[i], **_fit_dict(fi),
                             'coherence_min': ident.band_stats(fr_i.f, fr_i.coherence,
                                                               *COHERENCE_BAND_HZ)['min']})
    tol = 5.0
    checks = {'omega_h_within_5pct': abs(errors['omega_h']) <= tol,
              'xi_h_within_5pct': abs(errors['xi_h']) <= tol,
              'omega_e_within_5pct': abs(errors['omega_e']) <= tol,
              'coherence_above_0_9': coherence['length']['min'] > 0.9}
    checks['passed'] = all(checks.values())
    return {
        'fitted': fitted, 'model': model, 'errors_pct': errors, 'coherence': coherence,
        'checks': checks, 'per_leg': rows_leg,
        'record': {'samples': int(n), 'first_sample': int(sel[0]),
                   'samples_in_bag': int(leg_state.shape[0]),
                   'samples_without_answer': int(np.count_nonzero(~answered)),
                   'fs_hz': fs, 'period_jitter_rel': jitter, 'nperseg': int(nps),
                   'averages': fr.averages, 'delay_samples': delay, 'hold_s': hold,
                   'u_rms': float(np.std(u)), 'u_mean': float(np.mean(u)),
                   'length_range_m': [float(length.min()), float(length.max())],
                   'pressure_range_pa': [float(pressure.min()), float(pressure.max())]},
        '_plot': {'fr': fr, 'fr_p': fr_p, 'fit': fit, 'hold': hold,
                  'model': (g_eq, w_e, model['xi_e'], w_h, model['xi_h']),
                  'mass': model['mass_kg'], 'friction': model['friction_ns_per_m'],
                  'area': model['area_m2']},
    }


# -- plots -------------------------------------------------------------------------------------
#: The Bode panels of the bag tool: |H| on log axes, the phase unwrapped.
_BODE = {'phase': 'unwrapped', 'db': False, 'lw': 1.3}


def write_plots(out, result):
    """``identify_length.png`` and ``identify_pressure.png`` into ``out``."""
    from stewart_sim import report
    from stewart_sim import sysid as ident
    from stewart_sim.experiments.noise_identification import COHERENCE_MIN
    p = result['_plot']
    fr, fr_p, fit, hold = p['fr'], p['fr_p'], p['fit'], p['hold']
    model = ident.valve_cylinder_response(fr.f, *p['model'], hold_s=hold)
    fitted = fit.response(fr.f, hold)
    fig = report.new_figure((8.0, 8.0))
    axes = report.bode_panels(
        fig, fr.f, fr.H, fr.coherence,
        [('fitted', fitted, 'C0-'), ('model (preset, K_c, K_q equivalent)', model, 'C1--')],
        result['fitted']['band_hz'], '|l / u| [m]', COHERENCE_MIN, **_BODE)
    axes[0].set_title('valve_command to leg length, heave (six-leg means): l / u', fontsize=10)
    fig.tight_layout()
    report.save_figure(fig, out / FILES['length_plot'])
    s = 2j * math.pi * fr_p.f
    force = (p['mass'] * s * s + p['friction'] * s) / p['area']
    fig = report.new_figure((8.0, 8.0))
    axes = report.bode_panels(
        fig, fr_p.f, fr_p.H, fr_p.coherence,
        [('fitted chain x (M s^2 + B s) / A', force * fit.response(fr_p.f, hold), 'C0-'),
         ('model x (M s^2 + B s) / A', force * model, 'C1--')],
        result['fitted']['band_hz'], '|P_c / u| [MPa]', COHERENCE_MIN, scale=1e-6, **_BODE)
    axes[0].set_title('valve_command to blind-end pressure, heave: P_c / u', fontsize=10)
    fig.tight_layout()
    report.save_figure(fig, out / FILES['pressure_plot'])
    return {'length_plot': FILES['length_plot'], 'pressure_plot': FILES['pressure_plot']}


def _f(x, spec='.4g'):
    from stewart_sim.report import fmt
    return fmt(x, spec)


def report_markdown(s):
    """The text of ``report.md``."""
    from stewart_sim.report import markdown_table
    fit, m, e = s['fitted'], s['model'], s['errors_pct']
    rows = [['omega_e [Hz]', _f(fit['omega_e_hz']), _f(m['omega_e_hz']), f'{e["omega_e"]:+.2f} %'],
            ['xi_e', _f(fit['xi_e']), _f(m['xi_e']), f'{e["xi_e"]:+.2f} %'],
            ['omega_h [Hz] (with K_c)', _f(fit['omega_h_hz']), _f(m['omega_h_hz']),
             f'{e["omega_h"]:+.2f} %'],
            ['xi_h (with K_c)', _f(fit['xi_h']), _f(m['xi_h']), f'{e["xi_h"]:+.2f} %'],
            ['xi_h (eq. 31, B only)', _f(fit['xi_h']), _f(m['xi_h_eq31']),
             f'{e["xi_h_vs_eq31"]:+.2f} %'],
            ['K = X_max K_q / A [m/s] (equivalent)', _f(fit['gain_m_per_s']),
             _f(m['gain_equivalent']), f'{e["gain_vs_equivalent"]:+.2f} %']]
    r = s['record']
    lines = [f'# Identification from bag {s["bag"]}', '',
             f'Preset `{s["preset"]}`; {r["samples"]} samples at {r["fs_hz"]:.6g} Hz (from sample '
             f'{r["first_sample"]} of {r["samples_in_bag"]}), Welch segments of {r["nperseg"]} '
             f'({r["averages"]} averages), command applied {r["delay_samples"]} sample(s) after '
             f'the sample it answers, zero-order hold {r["hold_s"]:.3g} s. Heave coordinate: '
             'six-leg means.', '',
             markdown_table(['parameter', 'fitted', 'model', 'error'], rows), '',
             f'Coherence {COHERENCE_BAND_HZ[0]:g}-{COHERENCE_BAND_HZ[1]:g} Hz: length min '
             f'{s["coherence"]["length"]["min"]:.4f}, pressure min '
             f'{s["coherence"]["pressure"]["min"]:.4f}. Checks: '
             f'{"PASS" if s["checks"]["passed"] else "FAIL"} '
             + ', '.join(f'{k}={v}' for k, v in s['checks'].items() if k != 'passed') + '.', '',
             f'![u to length]({s["files"]["length_plot"]})', '',
             f'![u to pressure]({s["files"]["pressure_plot"]})', '']
    if s['per_leg']:
        lines += ["Per leg (each leg's own command and length):", '',
                  markdown_table(['leg', 'omega_e [Hz]', 'xi_e', 'omega_h [Hz]', 'xi_h',
                                  'coherence min'],
                                 [[row['leg'], _f(row['omega_e_hz']), _f(row['xi_e']),
                                   _f(row['omega_h_hz']), _f(row['xi_h']),
                                   _f(row['coherence_min'])] for row in s['per_leg']]), '']
    return '\n'.join(lines)


def identify_bag(bag_path, out_dir, platform, namespace='', force=False, fmin=BAND_HZ[0],
                 fmax=BAND_HZ[1], nperseg=NPERSEG, delay_samples=None, per_leg=True,
                 legs='exact', plots=True):
    """Identify the heave chain ``u -> l`` from ``valve_command`` and ``leg_state`` of a bag.

    :param platform: :class:`stewart_platform.preset.Platform` (model values, delay).
    :param fmin, fmax: fitted band [Hz].
    :param nperseg: Welch segment length [samples].
    :param delay_samples: samples from a sample to the application of its answer (default the
        preset's ``control.delay_samples``).
    :param per_leg: also fit each leg on its own.
    :param legs: leg dynamics of the modal mass (``'exact'``, ``'paper'``, ``'none'``).
    :returns: the summary dict (as written to ``identify.json``).
    :raises BagError: missing ``leg_state`` / ``valve_command``, a record too short, an existing
        output without ``force``.
    """
    from stewart_sim import report
    prepare_out_dir(out_dir, force, bag_path, create=False, files=FILES.values())
    t0 = time.perf_counter()
    with bagio.open_bag(bag_path) as bag:
        bag.require_complete('bag identify')
        bag.require(['leg_state', 'valve_command'], namespace)
        run = read_run(bag, namespace, topics=('valve_command',), stamps=False)
    if 'valve_command' not in run:
        raise bagio.BagError(f'bag {bag_path}: valve_command has no messages')
    t_read = time.perf_counter()
    vc_log, vc = run['valve_command']
    result = identify_run(platform, run['t_ns'], run['log_ns'], run['leg_state'], vc_log, vc,
                          delay=delay_samples, fmin=fmin, fmax=fmax, nperseg=nperseg,
                          per_leg=per_leg, legs=legs)
    t_fit = time.perf_counter()
    out = prepare_out_dir(out_dir, force, bag_path, files=FILES.values())
    files = {'data': FILES['data']}
    if plots:
        files.update(write_plots(out, result))
        files['report'] = FILES['report']
    summary = {'bag': str(bag_path), 'namespace': namespace, 'preset': platform.name,
               'topics': run['topics'], 'time_source': run['time_source']}
    summary.update({k: v for k, v in result.items() if not k.startswith('_')})
    summary['files'] = files
    summary['timing_s'] = {'read': t_read - t0, 'fit': t_fit - t_read,
                           'plots': time.perf_counter() - t_fit}
    summary = report.json_safe(summary)
    report.write_json(out / FILES['data'], summary)
    if plots:
        report.write_text(out / FILES['report'], report_markdown(summary))
    return summary


# -- CLI ---------------------------------------------------------------------------------------
def configure_parser(parser):
    """Add the options of ``stewart bag identify`` to ``parser``."""
    add_bag_out_options(parser, 'identify.json, report.md and the PNGs')
    parser.add_argument('--fmin', type=bounded_float(1e-3, 1e4, 'Hz'),
                        default=BAND_HZ[0], metavar='HZ',
                        help=f'lower edge of the fitted band (default {BAND_HZ[0]:g} Hz)')
    parser.add_argument('--fmax', type=bounded_float(1e-3, 1e4, 'Hz'),
                        default=BAND_HZ[1], metavar='HZ',
                        help=f'upper edge of the fitted band (default {BAND_HZ[1]:g} Hz)')
    parser.add_argument('--nperseg', type=bounded_int(16, 1 << 22), default=NPERSEG,
                        metavar='N',
                        help=f'Welch segment length in samples (default {NPERSEG})')
    parser.add_argument('--delay-samples', type=bounded_int(0, 1000), default=None,
                        metavar='D',
                        help='samples from a leg_state to the application of the command '
                             "answering it (default: the preset's control.delay_samples)")


def text_summary(s):
    """Terminal lines of the summary."""
    fit, m, e = s['fitted'], s['model'], s['errors_pct']
    return '\n'.join([
        f'bag {s["bag"]}: {s["record"]["samples"]} samples at {s["record"]["fs_hz"]:.6g} Hz, '
        f'preset {s["preset"]}',
        f'  omega_e {_f(fit["omega_e_hz"])} Hz (model {_f(m["omega_e_hz"])}, '
        f'{e["omega_e"]:+.2f} %), xi_e {_f(fit["xi_e"])} (model {_f(m["xi_e"])}, '
        f'{e["xi_e"]:+.2f} %)',
        f'  omega_h {_f(fit["omega_h_hz"])} Hz (model {_f(m["omega_h_hz"])}, '
        f'{e["omega_h"]:+.2f} %), xi_h {_f(fit["xi_h"])} (model {_f(m["xi_h"])}, '
        f'{e["xi_h"]:+.2f} %)',
        f'  K {_f(fit["gain_m_per_s"])} m/s (equivalent {_f(m["gain_equivalent"])}, '
        f'{e["gain_vs_equivalent"]:+.2f} %); coherence min '
        f'{s["coherence"]["length"]["min"]:.4f}; checks '
        f'{"PASS" if s["checks"]["passed"] else "FAIL"}',
        f'  wrote {s.get("out", "")}'])


def command(args, platform):
    """``stewart bag identify BAG --out DIR [--force] [--namespace NS] [--fmin] [--fmax]``;
    returns 0.

    :raises BagError / StewartError: one line (the CLI prints it and exits 2).
    """
    fmin = getattr(args, 'fmin', BAND_HZ[0])
    fmax = getattr(args, 'fmax', BAND_HZ[1])
    if fmax <= fmin:
        raise StewartError(f'--fmax {fmax:g} must be above --fmin {fmin:g} Hz')
    nperseg = getattr(args, 'nperseg', NPERSEG)
    if nperseg < 16:
        raise StewartError(f'--nperseg {nperseg} must be at least 16')
    summary = identify_bag(args.bag, args.out, platform, namespace=args.namespace or '',
                           force=bool(args.force), fmin=fmin, fmax=fmax, nperseg=nperseg,
                           delay_samples=getattr(args, 'delay_samples', None))
    return print_summary(summary, args, text_summary)
