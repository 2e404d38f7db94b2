# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Figures 8 and 9 of the paper: a 1.0 Hz, 0.05 m sinusoid along x on the whole platform.

The paper (section 5): "The commanded position is a 1.0 Hz sinusoid of 0.05 meter amplitude"
along a horizontal axis, tracked by the pressure-feedback leg controller; Figure 8 shows the six
leg lengths, desired against actual, Figure 9 the Cartesian tracking. This module runs it on the
coupled nonlinear plant (:class:`stewart_sim.plant.Plant`, ``legs='exact'``, the preset's 1 kHz
loop with its one sample of computation delay, :func:`stewart_sim.closed_loop.run_closed_loop`)
with four controllers:

* ``pressure_feedback``: the paper's eq. 39 with the absolute ``P_c``, ``K_p`` =
  ``kp_pressure_feedback`` (K_v = K_p K_q = 40 1/s);
* ``model_based_kff0``: the same gain, pressure feedback on ``P_c - P_c,ff`` with the feed-forward
  of :func:`stewart_control.feedforward.pressure_feedforward` (inverse dynamics, ``ff_legs``);
* ``model_based_kff1``: the same plus the velocity feed-forward ``A l_dot_d / K_q``;
* ``p_only``: plain P at its usable gain ``kp_p_only`` (K_v = 20 1/s).

Trajectory (:func:`stewart_control.trajectories.sine`): ``x = x_home + A sin(2 pi f t)`` from home,
the other axes at home, faded in by a raised cosine over ``smooth_start_s`` (default 0.5 s, half a
period: the pose, its rate and its acceleration are all continuous, since the fade ends at a zero
crossing of the sine). The plant starts at rest in its static equilibrium at home. Statistics use
the whole periods inside ``[settle_s, duration_s)`` (default 1 s to 4 s: three periods).

Measured pose: forward kinematics (Newton, warm-started along the run) of the measured leg
lengths, as the kinematics node computes it; the simulator's true pose is used only to check the
forward kinematics. Errors are ``command - measured`` (legs ``l_d - l`` [m], axes [m, rad]).
Statistics per leg and per axis over the window: peak ``|e|``, RMS, mean, and a least-squares fit
``mean + amplitude sin(2 pi f t + phase)`` at the command frequency (``phase`` relative to the
signal's command: +90 deg is a pure velocity error; axes without a command are referred to the x
command), the phase lag of the measured motion behind the command, and the RMS of what the fit
leaves (harmonics).

Predictions (docs/preset.md section 4.4): a first-order velocity lag ``K_v / (s + K_v)``
gives an error amplitude ``a w / sqrt(w^2 + K_v^2)`` (``a``: amplitude of the leg or axis) and a
lag ``atan(w / K_v)``; the absolute-``P_c`` form of eq. 39 holds a static offset
``l - l_d = -(l_d - L) P_c0 / beta`` (about -1.8 mm), which the model-based law removes.

Files: ``x_sine.json`` (every number), ``x_sine_legs.png`` (Figure 8: legs desired vs actual,
pressure feedback), ``x_sine_cartesian.png`` (Figure 9: x command vs measured, every law, and the
other axes' errors), ``x_sine_errors.png`` (leg errors of every law).
"""

import math

import numpy as np

from stewart_control.feedforward import leg_references
from stewart_control.laws import make_law
from stewart_control.trajectories import AXES, sample_times, sine
from stewart_platform.conventions import LEG_NAMES
from stewart_platform.dynamics import LEG_MODELS
from stewart_platform.errors import InputError
from stewart_platform.hydraulics import holding_pressures, operating_point
from stewart_platform.kinematics import check_workspace, forward_kinematics
from stewart_sim import report
from stewart_sim.closed_loop import run_closed_loop
from stewart_sim.plant import Plant, pose_of_state

NAME = 'x-sine'
HELP = 'Figures 8 and 9: 1.0 Hz, 0.05 m sine along x on the platform, leg and Cartesian tracking'
PAPER = 'Li and Salcudean 1997, section 5, Figures 8 and 9'

DEFAULTS = {
    'amplitude_m': 0.05,
    'frequency_hz': 1.0,
    'duration_s': 4.0,
    'settle_s': 1.0,
    'smooth_start_s': 0.5,
    'kp_pf': None,
    'kp_p': None,
    'ff_legs': 'exact',
    'plant_legs': 'exact',
}
_OPTION_HELP = {
    'amplitude_m': 'sine amplitude along x [m]',
    'frequency_hz': 'sine frequency [Hz]',
    'duration_s': 'simulated time [s]',
    'settle_s': 'time left out of the statistics [s]',
    'smooth_start_s': 'raised-cosine fade-in time [s] (0: start at the zero crossing)',
    'kp_pf': 'K_p of the pressure-feedback and model-based laws [1/m^2] (default: preset)',
    'kp_p': 'K_p of plain P [1/m^2] (default: preset kp_p_only)',
    'ff_legs': 'leg model of the feed-forward inverse dynamics',
    'plant_legs': 'leg model of the plant',
}
#: Largest --kp-pf / --kp-p [1/m^2]: the range of the preset's gains.
KP_MAX = 1e6
_FLOAT_OPTIONS = ('amplitude_m', 'frequency_hz', 'duration_s', 'settle_s', 'smooth_start_s',
                  'kp_pf', 'kp_p')

#: Numbers to compare with, docs/preset.md sections 3.3 and 4.4.
REFERENCE = {
    'leg_amplitudes_mm': [25.2, 21.2, 4.0, 4.0, 21.2, 25.2],
    'peak_leg_speed_mps': 0.159,
    'peak_flow_lpm': 10.8,
    'single_leg_pressure_range_mpa': [3.31, 3.87],
    'single_leg_peak_spool_fraction': 0.19,
    'single_leg_error_amplitude_mm': 3.9,
    'x_error_amplitude_mm': 7.8,
    'pf_static_offset_mm': -1.8,
    'source': 'docs/preset.md sections 3.3 and 4.4 (single leg A, linear estimates)',
}
#: Done-when thresholds of the experiment.
X_ERROR_LIMIT_M = 8e-3
MEAN_ERROR_LIMIT_M = 1e-4

CASES = ('pressure_feedback', 'model_based_kff0', 'model_based_kff1', 'p_only')
CASE_LABELS = {
    'pressure_feedback': 'pressure feedback (eq. 39, absolute P_c)',
    'model_based_kff0': 'model-based, P_c,ff',
    'model_based_kff1': 'model-based, P_c,ff + velocity ff',
    'p_only': 'plain P',
}
CASE_STYLES = {
    'pressure_feedback': dict(color='tab:red', ls='-', lw=1.4),
    'model_based_kff0': dict(color='tab:orange', ls='--', lw=1.2),
    'model_based_kff1': dict(color='tab:green', ls='-.', lw=1.2),
    'p_only': dict(color='tab:blue', ls=':', lw=1.4),
}
FILES = {'data': 'x_sine.json', 'legs_plot': 'x_sine_legs.png',
         'cartesian_plot': 'x_sine_cartesian.png', 'errors_plot': 'x_sine_errors.png'}


# -- options --------------------------------------------------------------------------------

def add_arguments(parser):
    """Add this experiment's options (``--amplitude-m`` ...) to an argparse parser."""
    for key in _FLOAT_OPTIONS:
        default = DEFAULTS[key]
        shown = 'preset' if default is None else f'{default:g}'
        parser.add_argument('--' + key.replace('_', '-'), dest=key, type=float, default=None,
                            metavar='V', help=f'{_OPTION_HELP[key]} (default {shown})')
    for key in ('ff_legs', 'plant_legs'):
        parser.add_argument('--' + key.replace('_', '-'), dest=key, default=None,
                            choices=sorted(LEG_MODELS),
                            help=f'{_OPTION_HELP[key]} (default {DEFAULTS[key]})')


def _float(name, value, *, low=None, positive=False, high=math.inf):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f'{name} = {value!r} is not a number') from None
    if not math.isfinite(v) or (positive and v <= 0.0) or (low is not None and v < low) or \
            v > high:
        lo = '(0' if positive else f'[{low:g}'
        raise InputError(f'{name} = {value!r} is out of range; allowed {lo}, {high:g}]')
    return v


def options_from(args):
    """Options from an argparse namespace or ``None``; missing or ``None`` take :data:`DEFAULTS`.

    :returns: dict with the keys of :data:`DEFAULTS`, validated (``kp_*`` may stay ``None``).
    :raises InputError: naming a bad option.
    """
    opts = {}
    for key, default in DEFAULTS.items():
        value = getattr(args, key, None) if args is not None else None
        opts[key] = default if value is None else value
    out = {
        'amplitude_m': _float('amplitude_m', opts['amplitude_m'], positive=True, high=0.3),
        'frequency_hz': _float('frequency_hz', opts['frequency_hz'], positive=True, high=50.0),
        'duration_s': _float('duration_s', opts['duration_s'], positive=True, high=600.0),
        'settle_s': _float('settle_s', opts['settle_s'], low=0.0, high=600.0),
        'smooth_start_s': _float('smooth_start_s', opts['smooth_start_s'], low=0.0,
                                 high=600.0),
        'kp_pf': None if opts['kp_pf'] is None else _float('kp_pf', opts['kp_pf'], low=0.0,
                                                           high=KP_MAX),
        'kp_p': None if opts['kp_p'] is None else _float('kp_p', opts['kp_p'], low=0.0,
                                                         high=KP_MAX),
    }
    for key in ('ff_legs', 'plant_legs'):
        if opts[key] not in LEG_MODELS:
            raise InputError(f'{key} = {opts[key]!r} is not one of {", ".join(LEG_MODELS)}')
        out[key] = opts[key]
    periods = math.floor((out['duration_s'] - out['settle_s']) * out['frequency_hz'] + 1e-9)
    if periods < 1:
        raise InputError(f'duration_s - settle_s = {out["duration_s"] - out["settle_s"]:g} s '
                         f'holds no whole period of {out["frequency_hz"]:g} Hz')
    return out


# -- analysis -------------------------------------------------------------------------------

def fit_sinusoid(t, y, freq_hz):
    """Least-squares ``y ~ mean + amplitude sin(2 pi f t + phase)``, column by column.

    :param t: (K,) [s]; :param y: (K,) or (K, m); :param freq_hz: f [Hz].
    :returns: dict of arrays (m,) (or floats): ``mean``, ``amplitude`` (>= 0), ``phase`` [rad]
        and ``residual_rms`` (RMS of ``y`` minus the fit).
    """
    t = np.asarray(t, dtype=np.float64)
    arr = np.asarray(y, dtype=np.float64)
    cols = arr.reshape(arr.shape[0], -1)
    om = 2.0 * math.pi * freq_hz
    basis = np.column_stack([np.ones_like(t), np.sin(om * t), np.cos(om * t)])
    coef, *_ = np.linalg.lstsq(basis, cols, rcond=None)
    resid = cols - basis @ coef
    out = {'mean': coef[0], 'amplitude': np.hypot(coef[1], coef[2]),
           'phase': np.arctan2(coef[2], coef[1]),
           'residual_rms': np.sqrt(np.mean(resid ** 2, axis=0))}
    if arr.ndim == 1:
        out = {k: float(v[0]) for k, v in out.items()}
    return out


def _wrap_deg(rad):
    return np.degrees(np.angle(np.exp(1j * np.asarray(rad))))


def tracking_stats(t, command, measured, freq_hz, reference_phase=None):
    """Error statistics of ``command - measured`` per column over the samples given.

    :param t: (K,) [s]; :param command, measured: (K, m).
    :param freq_hz: command frequency [Hz].
    :param reference_phase: (m,) phase [rad] to refer each column to, for columns whose command
        has no component at ``freq_hz`` (default: each column's own command).
    :returns: dict of (m,) arrays: ``peak``, ``rms``, ``mean``, ``amplitude``, ``phase_deg`` (error
        relative to the command), ``lag_deg`` and ``lag_s`` (measured behind command),
        ``residual_rms``, ``command_amplitude``, ``measured_amplitude``, ``command_half_range``.
    """
    err = command - measured
    fc = fit_sinusoid(t, command, freq_hz)
    fm = fit_sinusoid(t, measured, freq_hz)
    fe = fit_sinusoid(t, err, freq_hz)
    ref = fc['phase'] if reference_phase is None else np.asarray(reference_phase)
    has_cmd = fc['amplitude'] > 1e-9
    ref = np.where(has_cmd, fc['phase'], ref)
    lag = np.where(has_cmd, _wrap_deg(fc['phase'] - fm['phase']), np.nan)
    return {
        'peak': np.max(np.abs(err), axis=0),
        'rms': np.sqrt(np.mean(err ** 2, axis=0)),
        'mean': np.mean(err, axis=0),
        'amplitude': fe['amplitude'],
        'phase_deg': _wrap_deg(fe['phase'] - ref),
        'residual_rms': fe['residual_rms'],
        'command_amplitude': fc['amplitude'],
        'measured_amplitude': fm['amplitude'],
        'command_half_range': 0.5 * (np.max(command, axis=0) - np.min(command, axis=0)),
        'lag_deg': lag,
        'lag_s': lag / 360.0 / freq_hz,
    }


def velocity_lag_error(amplitude, freq_hz, k_v):
    """First-order velocity-lag prediction: error amplitude ``a w / sqrt(w^2 + K_v^2)``."""
    om = 2.0 * math.pi * freq_hz
    return np.asarray(amplitude) * om / math.hypot(om, k_v)


# -- the run --------------------------------------------------------------------------------

def _laws(platform, opts, k_q):
    ctl = platform.control
    kp_pf = ctl.kp_pressure_feedback if opts['kp_pf'] is None else opts['kp_pf']
    kp_p = ctl.kp_p_only if opts['kp_p'] is None else opts['kp_p']
    return {
        'pressure_feedback': (make_law('pressure_feedback', platform, kp=kp_pf), kp_pf, None),
        'model_based_kff0': (make_law('model_based', platform, kp=kp_pf, kq=k_q, kff=0.0),
                             kp_pf, 0.0),
        'model_based_kff1': (make_law('model_based', platform, kp=kp_pf, kq=k_q, kff=1.0),
                             kp_pf, 1.0),
        'p_only': (make_law('p', platform, kp=kp_p), kp_p, None),
    }


def simulate(platform, opts=None):
    """Run every case of :data:`CASES`; returns the raw series (no statistics, no files).

    :param opts: options as :func:`options_from` returns (default: :data:`DEFAULTS`).
    :returns: dict with ``t`` (K,), ``trajectory`` (the commanded :class:`PoseTrajectory`),
        ``setpoints`` (K, 6), ``feedforward`` (K, 6, 2), ``window`` (K,) bool, ``k_q``,
        ``p_c0`` (6,) [Pa] (the plant's static pressures at home), ``cases``: name ->
        dict(``law``, ``kp``, ``kff``, ``result`` (:class:`ClosedLoopResult`), ``fk``
        (:class:`FKResult`), ``true_pose`` (K, 6)).
    """
    opts = options_from(None) if opts is None else opts
    geo = platform.geometry
    plant = Plant(platform, legs=opts['plant_legs'])
    t = sample_times(opts['duration_s'], plant.control_period)
    traj = sine(t, 'x', opts['amplitude_m'], opts['frequency_hz'], platform,
                smooth_start_s=opts['smooth_start_s'])
    setpoints, ff = leg_references(platform, *traj, legs=opts['ff_legs'])
    check_workspace(geo, setpoints)
    x0, u0 = plant.equilibrium()
    p_c0 = x0[13:19].copy()
    k_q = operating_point(platform, float(np.mean(p_c0))).k_q_outside_lap
    periods = math.floor((opts['duration_s'] - opts['settle_s']) * opts['frequency_hz'] + 1e-9)
    t_end = opts['settle_s'] + periods / opts['frequency_hz']
    window = (t >= opts['settle_s'] - 1e-12) & (t < t_end - 1e-9)
    cases = {}
    for name, (law, kp, kff) in _laws(platform, opts, k_q).items():
        uses_ff = name.startswith('model_based')
        res = run_closed_loop(plant, law, setpoints, x0=x0, u0=u0,
                              feedforward=ff if uses_ff else None, record_states=True)
        fk = forward_kinematics(geo, res.length, guess=np.asarray(geo.home_pose))
        cases[name] = {'law': law.name, 'kp': kp, 'kff': kff, 'result': res, 'fk': fk,
                       'true_pose': pose_of_state(res.states)}
    return {'t': t, 'trajectory': traj, 'setpoints': setpoints, 'feedforward': ff,
            'window': window, 'k_q': k_q, 'p_c0': p_c0, 'cases': cases, 'periods': periods,
            'window_s': [float(opts['settle_s']), float(t_end)]}


def _case_summary(platform, sim, name, opts):
    case = sim['cases'][name]
    res, fk = case['result'], case['fk']
    w, t = sim['window'], sim['t']
    f = opts['frequency_hz']
    act = platform.actuator
    k_v = case['kp'] * sim['k_q']
    traj = sim['trajectory']
    legs = tracking_stats(t[w], res.setpoint[w], res.length[w], f)
    x_fit = fit_sinusoid(t[w], traj.poses[w, 0], f)
    ref = np.full(6, x_fit['phase'])
    axes = tracking_stats(t[w], traj.poses[w], fk.pose[w], f, reference_phase=ref)
    p = res.leg_state[:, :, 2]
    spool = np.abs(res.spool) / act.spool_max
    zero_len = act.zero_volume_length(platform.geometry.l_min)
    pred_leg = velocity_lag_error(legs['command_amplitude'], f, k_v)
    if name == 'pressure_feedback':
        # eq. 39 at rest: X_v = 0 needs l - l_d = -(l_d - L) P_c / beta
        offset = -(res.setpoint[w] - zero_len) * p[w] / act.bulk_modulus
        pred_offset = np.mean(offset, axis=0)
    else:
        pred_offset = np.zeros(6)
    out = {
        'label': CASE_LABELS[name],
        'law': case['law'],
        'kp_per_m2': case['kp'],
        'k_v_per_s': k_v,
        'kff': case['kff'],
        'feedforward': name.startswith('model_based'),
        'legs': dict(legs),
        'axes': dict(axes),
        'prediction': {
            'leg_error_amplitude_m': pred_leg,
            'x_error_amplitude_m': float(velocity_lag_error(opts['amplitude_m'], f, k_v)),
            'lag_deg': math.degrees(math.atan2(2.0 * math.pi * f, k_v)),
            'leg_offset_m': pred_offset,
            'applies': not case['kff'],
            'note': ('first-order velocity lag K_v / (s + K_v), K_v = K_p K_q (outside-lap K_q at '
                     'P_c0; not the velocity feed-forward case); the offset is l - l_d of eq. 39 '
                     'at rest, -(l_d - L) P_c / beta, averaged over the window (zero for the '
                     'other laws)'),
        },
        'leg_offset_m': -legs['mean'],
        'peak_spool_fraction': np.max(spool[w], axis=0),
        'peak_spool_fraction_all': np.max(spool, axis=0),
        'pressure_range_pa': [np.min(p[w], axis=0), np.max(p[w], axis=0)],
        'pressure_range_all_pa': [float(np.min(p)), float(np.max(p))],
        'saturated_samples': int(np.count_nonzero(np.abs(res.command) >= 1.0)),
        'fault_samples': int(np.count_nonzero(res.fault)),
        'forward_kinematics': {
            'all_converged': bool(np.all(fk.converged)),
            'max_residual_m': float(np.max(fk.residual)),
            'max_iterations': int(np.max(fk.iterations)),
            'max_error_vs_true_pose': float(np.max(np.abs(fk.pose - case['true_pose']))),
        },
    }
    return out


def summarise(platform, sim, opts):
    """Build the JSON summary of :func:`simulate`'s output (see the module docstring)."""
    w, t = sim['window'], sim['t']
    ff = sim['feedforward']
    act, geo = platform.actuator, platform.geometry
    sp = sim['setpoints'][w]
    leg_amp = 0.5 * (sp.max(axis=0) - sp.min(axis=0))
    peak_speed = np.max(np.abs(ff[:, :, 1]), axis=0)
    cases = {name: _case_summary(platform, sim, name, opts) for name in CASES}
    pf, mb0, mb1 = cases['pressure_feedback'], cases['model_based_kff0'], \
        cases['model_based_kff1']
    zero_len = act.zero_volume_length(geo.l_min)
    p_c0 = sim['p_c0']
    home_len = sim['setpoints'][0]
    static_offset = -(home_len - zero_len) * p_c0 / act.bulk_modulus
    static_none = holding_pressures(platform, legs='none')
    x_amp = pf['axes']['amplitude'][0]
    done = {
        'pf_x_error_amplitude_m': x_amp,
        'pf_x_error_amplitude_limit_m': X_ERROR_LIMIT_M,
        'pf_x_error_amplitude_ok': bool(x_amp <= X_ERROR_LIMIT_M),
        'pf_x_error_amplitude_predicted_m': pf['prediction']['x_error_amplitude_m'],
        'pf_mean_leg_offset_m': pf['leg_offset_m'],
        'pf_static_offset_predicted_m': static_offset,
        'model_based_kff0_max_abs_mean_leg_error_m': float(np.max(np.abs(mb0['legs']['mean']))),
        'model_based_kff1_max_abs_mean_leg_error_m': float(np.max(np.abs(mb1['legs']['mean']))),
        'mean_error_limit_m': MEAN_ERROR_LIMIT_M,
        'model_based_mean_ok': bool(max(np.max(np.abs(mb0['legs']['mean'])),
                                        np.max(np.abs(mb1['legs']['mean'])))
                                    < MEAN_ERROR_LIMIT_M),
    }
    return {
        'experiment': NAME,
        'paper': PAPER,
        'preset': platform.name,
        'trajectory': {
            'formula': (f'x = x_home + {opts["amplitude_m"]:g} m sin(2 pi {opts["frequency_hz"]:g}'
                        f' Hz t), faded in by (1 - cos(pi t / T)) / 2 over T = '
                        f'{opts["smooth_start_s"]:g} s; other axes at home'),
            'amplitude_m': opts['amplitude_m'],
            'frequency_hz': opts['frequency_hz'],
            'duration_s': opts['duration_s'],
            'smooth_start_s': opts['smooth_start_s'],
            'statistics_window_s': sim['window_s'],
            'statistics_periods': sim['periods'],
            'samples': int(t.size),
            'sample_period_s': float(t[1] - t[0]) if t.size > 1 else None,
            'home_pose': np.asarray(geo.home_pose),
            'plant_legs': opts['plant_legs'],
            'feedforward_legs': opts['ff_legs'],
            'delay_samples': platform.control.delay_samples,
        },
        'error_sign': 'command - measured: legs l_d - l [m]; axes pose_cmd - pose_fk [m, rad]',
        'legs': list(LEG_NAMES),
        'axes': list(AXES),
        'commanded': {
            'leg_amplitude_m': leg_amp,
            'leg_amplitude_reference_m': np.asarray(REFERENCE['leg_amplitudes_mm']) * 1e-3,
            'leg_amplitude_difference_m': leg_amp - np.asarray(REFERENCE['leg_amplitudes_mm'])
            * 1e-3,
            'peak_leg_speed_mps': peak_speed,
            'peak_leg_speed_max_mps': float(np.max(peak_speed)),
            'peak_flow_lpm': float(np.max(peak_speed) * act.bore_area * 6e4),
            'feedforward_pressure_range_pa': [np.min(ff[w, :, 0], axis=0),
                                              np.max(ff[w, :, 0], axis=0)],
        },
        'operating_point': {
            'p_c0_pa': p_c0,
            'p_c0_legs_none_pa': static_none,
            'k_q_outside_lap_m2ps': sim['k_q'],
            'zero_volume_length_m': zero_len,
            'pf_static_offset_m': static_offset,
        },
        'reference': dict(REFERENCE),
        'cases': cases,
        'done_when': done,
        'files': dict(FILES),
    }


# -- plots ----------------------------------------------------------------------------------

def _plot_legs(path, platform, sim):
    fig = report.new_figure((11.0, 8.5))
    axes = fig.subplots(3, 2, sharex=True).ravel()
    t = sim['t']
    home = sim['setpoints'][0]
    res = sim['cases']['pressure_feedback']['result']
    for leg, ax in enumerate(axes):
        ax.plot(t, 1e3 * (res.setpoint[:, leg] - home[leg]), color='k', ls='--', lw=1.2,
                label='desired')
        ax.plot(t, 1e3 * (res.length[:, leg] - home[leg]), color='tab:red', lw=1.2,
                label='actual (pressure feedback)')
        report.style_leg_axis(ax, leg, 'l - l_home [mm]')
    axes[0].legend(fontsize=8, loc='best')
    kv = sim['cases']['pressure_feedback']['kp'] * sim['k_q']
    fig.suptitle(f'Actuator lengths, sine along x (Figure 8), preset {platform.name}: '
                 f'pressure feedback K_v = {kv:.1f} 1/s', fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    report.save_figure(fig, path)


def _plot_cartesian(path, platform, sim):
    fig = report.new_figure((11.0, 9.5))
    grid = fig.add_gridspec(3, 2)
    ax_x = fig.add_subplot(grid[0, :])
    ax_e = fig.add_subplot(grid[1, :], sharex=ax_x)
    ax_t = fig.add_subplot(grid[2, 0], sharex=ax_x)
    ax_r = fig.add_subplot(grid[2, 1], sharex=ax_x)
    t = sim['t']
    cmd = sim['trajectory'].poses
    x_home = cmd[0, 0]
    ax_x.plot(t, 1e3 * (cmd[:, 0] - x_home), color='k', ls='--', lw=1.4, label='command')
    for name in CASES:
        pose = sim['cases'][name]['fk'].pose
        ax_x.plot(t, 1e3 * (pose[:, 0] - x_home), label=CASE_LABELS[name], **CASE_STYLES[name])
        ax_e.plot(t, 1e3 * (cmd[:, 0] - pose[:, 0]), label=CASE_LABELS[name],
                  **CASE_STYLES[name])
    amp_mm = 1e3 * float(np.max(np.abs(cmd[:, 0] - x_home)))
    ax_x.set_ylim(-1.2 * amp_mm, 2.0 * amp_mm)
    ax_x.set_ylabel('x - x_home [mm]')
    ax_x.legend(fontsize=8, loc='upper center', ncol=3)
    ax_e.set_ylabel('x error [mm]')
    pose = sim['cases']['pressure_feedback']['fk'].pose
    err = cmd - pose
    for j, color in zip((1, 2), ('tab:purple', 'tab:brown')):
        ax_t.plot(t, 1e3 * err[:, j], color=color, lw=1.1, label=f'{AXES[j]} error')
    for j, color in zip((3, 4, 5), ('tab:olive', 'tab:cyan', 'tab:gray')):
        ax_r.plot(t, 1e3 * err[:, j], color=color, lw=1.1, label=f'{AXES[j]} error')
    ax_t.set_ylabel('[mm] (pressure feedback)')
    ax_r.set_ylabel('[mrad] (pressure feedback)')
    for ax in (ax_x, ax_e, ax_t, ax_r):
        ax.grid(True, alpha=0.3)
    for ax in (ax_t, ax_r):
        ax.set_xlabel('time [s]')
        ax.legend(fontsize=8, loc='best')
    lo, hi = sim['window_s']
    for ax in (ax_x, ax_e):
        ax.axvspan(lo, hi, color='0.92', zorder=0)
    fig.suptitle(f'Cartesian tracking, sine along x (Figure 9), preset {platform.name}: forward '
                 'kinematics of the measured leg lengths (shaded: statistics window)',
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    report.save_figure(fig, path)


def _plot_errors(path, platform, sim):
    fig = report.new_figure((11.0, 8.5))
    axes = fig.subplots(3, 2, sharex=True).ravel()
    t = sim['t']
    for leg, ax in enumerate(axes):
        for name in CASES:
            err = sim['cases'][name]['result'].error[:, leg]
            ax.plot(t, 1e3 * err, label=CASE_LABELS[name], **CASE_STYLES[name])
        report.style_leg_axis(ax, leg, 'l_d - l [mm]')
    axes[0].legend(fontsize=7, loc='best')
    fig.suptitle(f'Leg tracking errors, sine along x, preset {platform.name}', fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    report.save_figure(fig, path)


def run(platform, out_dir, args=None):
    """Run the experiment and write its files into ``out_dir``.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param out_dir: output directory (created if needed).
    :param args: argparse namespace with the options of :func:`add_arguments`, or ``None``.
    :returns: the summary dict, as written to ``x_sine.json``.
    :raises InputError: on a bad option.
    :raises WorkspaceError: if the commanded motion leaves the stroke.
    """
    opts = options_from(args)
    sim = simulate(platform, opts)
    out = report.ensure_out_dir(out_dir)
    summary = summarise(platform, sim, opts)
    _plot_legs(out / FILES['legs_plot'], platform, sim)
    _plot_cartesian(out / FILES['cartesian_plot'], platform, sim)
    _plot_errors(out / FILES['errors_plot'], platform, sim)
    report.write_json(out / FILES['data'], summary)
    return report.json_safe(summary)


# -- text and report ------------------------------------------------------------------------

def _mm(v):
    return report.fmt(None if v is None else 1e3 * v, '.2f')


def text_summary(summary):
    """Format a terminal summary of :func:`run`'s result."""
    tr = summary['trajectory']
    com = summary['commanded']
    ref_amp = ' '.join(f'{v:g}' for v in summary['reference']['leg_amplitudes_mm'])
    lines = [f'x-sine ({summary["paper"]}), preset {summary["preset"]}: '
             f'{tr["amplitude_m"]:g} m at {tr["frequency_hz"]:g} Hz, statistics over '
             f'{tr["statistics_window_s"][0]:g}-{tr["statistics_window_s"][1]:g} s',
             'commanded leg amplitudes [mm]: '
             + ' '.join(_mm(v) for v in com['leg_amplitude_m'])
             + f'  (docs/preset.md: {ref_amp})',
             f'peak leg speed {com["peak_leg_speed_max_mps"]:.4f} m/s, '
             f'peak flow {com["peak_flow_lpm"]:.2f} L/min']
    for case in summary['cases'].values():
        ax = case['axes']
        lines.append(f'{case["label"]} (K_v {case["k_v_per_s"]:.1f} 1/s): x error amplitude '
                     f'{_mm(ax["amplitude"][0])} mm (predicted '
                     f'{_mm(case["prediction"]["x_error_amplitude_m"])}), leg error amplitude '
                     + '/'.join(_mm(v) for v in case['legs']['amplitude'])
                     + ' mm, mean leg error ' + '/'.join(_mm(v) for v in case['legs']['mean'])
                     + ' mm')
    d = summary['done_when']
    lines.append(f'done-when: PF x error amplitude {_mm(d["pf_x_error_amplitude_m"])} mm <= 8 mm: '
                 f'{"yes" if d["pf_x_error_amplitude_ok"] else "NO"}; model-based |mean leg '
                 f'error| {_mm(d["model_based_kff0_max_abs_mean_leg_error_m"])} / '
                 f'{_mm(d["model_based_kff1_max_abs_mean_leg_error_m"])} mm < 0.1 mm: '
                 f'{"yes" if d["model_based_mean_ok"] else "NO"}')
    return '\n'.join(lines)


def report_section(summary, prefix=''):
    """Markdown section of the report (``prefix``: this experiment's directory)."""
    tr = summary['trajectory']
    com = summary['commanded']
    lines = ['## Sine along x (Figures 8 and 9)', '',
             f'{tr["formula"]}; whole platform (legs {tr["plant_legs"]}), 1 kHz loop, '
             f'{tr["delay_samples"]} sample of delay; statistics over '
             f'{tr["statistics_window_s"][0]:g}-{tr["statistics_window_s"][1]:g} s. Errors are '
             'command - measured.', '']
    rows = [[leg, _mm(com['leg_amplitude_m'][i]),
             f'{summary["reference"]["leg_amplitudes_mm"][i]:g}',
             f'{com["peak_leg_speed_mps"][i]:.4f}'] for i, leg in enumerate(summary['legs'])]
    lines.append(report.markdown_table(['leg', 'amplitude [mm]', 'docs/preset.md [mm]',
                                        'peak speed [m/s]'], rows))
    lines += ['', 'Leg error amplitude at the command frequency / mean error [mm]:', '']
    rows = []
    for case in summary['cases'].values():
        pairs = zip(case['legs']['amplitude'], case['legs']['mean'])
        rows.append([case['label'], report.fmt(case['k_v_per_s'], '.1f')]
                    + [f'{_mm(a)} / {_mm(m)}' for a, m in pairs]
                    + [_mm(case['axes']['amplitude'][0]),
                       _mm(case['prediction']['x_error_amplitude_m'])])
    lines.append(report.markdown_table(['law', 'K_v [1/s]'] + summary['legs']
                                       + ['x error amp. [mm]', 'predicted [mm]'], rows))
    d = summary['done_when']
    lines += ['', f'Pressure feedback: x error amplitude {_mm(d["pf_x_error_amplitude_m"])} mm '
              f'(limit 8 mm, linear prediction {_mm(d["pf_x_error_amplitude_predicted_m"])} mm); '
              'static leg offset of the absolute-P_c form '
              + '/'.join(_mm(v) for v in d['pf_mean_leg_offset_m']) + ' mm (predicted '
              + _mm(float(np.mean(d['pf_static_offset_predicted_m']))) + ' mm). Model-based '
              f'largest |mean leg error| {_mm(d["model_based_kff0_max_abs_mean_leg_error_m"])} '
              f'mm (k_ff = 0), {_mm(d["model_based_kff1_max_abs_mean_leg_error_m"])} mm '
              '(k_ff = 1).', '',
              f'![legs]({prefix}{summary["files"]["legs_plot"]})', '',
              f'![cartesian]({prefix}{summary["files"]["cartesian_plot"]})', '',
              f'![errors]({prefix}{summary["files"]["errors_plot"]})', '']
    return '\n'.join(lines)
