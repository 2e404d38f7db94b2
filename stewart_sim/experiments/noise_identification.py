# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Figures 6 and 7 of the paper: identification of the valve and the cylinder from noise.

The paper (section 4): "By using low-pass filtered white noise as the valve input signal, we
obtained the D/A command value to valve opening transfer function shown in Figure 6 and the valve
opening to actuator length transfer function shown in Figure 7 with good coherence measures."

The virtual experiment, on the nonlinear plant (:class:`stewart_sim.plant.Plant`) at home:

* **Heave run** (Figures 6, 7): the same low-pass noise (:func:`stewart_sim.sysid.
  lowpass_noise`, Butterworth, ``cutoff_hz``, RMS ``noise_rms`` of the full-scale command) is added
  to all six null commands ``u_0``, so the platform heaves and every leg sees the same load, the
  heave modal mass. 60 s at the control rate (1 kHz), ZOH.
* **Drift.** The leg length integrates the spool, so an open-loop record wanders (and the oil
  volume, hence ``omega_h``, with it). A very weak position loop holds the legs near home:
  ``u = u_0 + n + K_v A / (K_q X_max) (l_0 - l)`` with ``K_v = position_gain_per_s`` (default
  1.5 1/s; ``K_q`` the flow gain outside the lap), well below the 1 Hz lower edge of the analysis
  band. The identification uses the **applied** command ``u`` (noise plus feedback) as the input:
  H1 stays unbiased because the simulated measurements are noise-free (on a rig, output noise fed
  back through this loop biases H1 only where the loop gain matters, below about ``K_v / 2 pi``).
* **Estimates** (:mod:`stewart_sim.sysid`): H1 with Hann-windowed, linearly detrended 4.1 s
  segments (50 % overlap); command ``u`` -> spool ``X_v`` (Figure 6) and spool ``X_v`` -> leg
  length ``l`` (Figure 7), on the six-leg means of the signals (the heave coordinate). The valve
  fit includes the zero-order hold of the 1 ms command (``hold_s = T``); the spool and the
  length are sampled together (no hold).
* **Model** (eq. 30, 31): ``omega_e, xi_e, X_max`` of the preset; the cylinder at the home oil
  volume and static pressure with the single-leg mass of the heave mode from the plant's mass
  matrix (:func:`stewart_sim.linearize.heave_modal_mass`: 39.6 kg with ``legs='exact'``, because
  the legs rotate about their joints as the platform heaves) and, for reference, the
  ``docs/preset.md`` mass ``m_p / (6 cos^2 alpha) + m_rod`` (38.1 kg). Eq. 31 as the paper writes
  it neglects the valve's flow-pressure coefficient ``K_c``; the linearised valve has it, and it
  adds damping: ``l / X_v = (K_q/A) / (s (a_2 s^2 + a_1 s + a_0))`` with ``a_2 = V_0 M / (beta
  A^2)``, ``a_1 = B V_0 / (beta A^2) + K_c M / A^2``, ``a_0 = 1 + K_c B / A^2``
  (:meth:`stewart_platform.hydraulics.LegLinearModel.leaky_cylinder`). Both are reported; the
  pass/fail check uses the model with ``K_c`` (at the null), the paper's ``xi_h`` is listed too.
  The flow gain of a noise record lies between the in-lap and outside-lap values (the underlap is 1
  % of ``X_max``); the reference for the fitted ``G`` is its statistical linearisation, the mean of
  the local ``dQ/dX_v`` over the recorded spool and pressure.
* **MIMO run**: independent noise on each valve (same RMS); the 6 x 6 spool-to-length H1 matrix,
  its singular values (their peaks are the oil-spring modes) and the modes of a leg-space model
  ``(s H)^-1 = C_0 + C_1 s + C_2 s^2`` fitted to it, compared with the linearised plant
  (:mod:`stewart_sim.linearize`).

Files: ``identify_valve.png`` (Figure 6), ``identify_cylinder.png`` (Figure 7),
``identify_mimo.png`` (singular values), ``identify.json`` (summary, also returned).
"""

import math
from pathlib import Path

import numpy as np

from stewart_platform import hydraulics
from stewart_platform.conventions import LEG_NAMES
from stewart_platform.errors import InputError
from stewart_sim import linearize as lin
from stewart_sim import report
from stewart_sim import sysid as ident
from stewart_sim.plant import SL_P, SL_XV, Plant

NAME = 'identify'
HELP = 'Figures 6 and 7: valve and cylinder identified from low-pass noise (and the 6x6 FRF)'
PAPER = 'Li and Salcudean 1997, section 4, eq. 30-31, Figures 6 and 7'

DEFAULTS = {
    'duration_s': 60.0,
    'noise_rms': 0.02,
    'cutoff_hz': 200.0,
    'position_gain_per_s': 1.5,
    'seed': 1,
    'nperseg': 4096,
    'legs': 'exact',
    'mimo': True,
}
_OPTION_HELP = {
    'duration_s': 'length of each noise record [s]',
    'noise_rms': 'RMS of the noise, fraction of the full-scale spool command',
    'cutoff_hz': 'cut-off of the Butterworth noise filter [Hz]',
    'position_gain_per_s': 'velocity constant K_v of the weak position loop [1/s] (0: open loop)',
    'seed': 'random seed of the noise',
    'nperseg': 'Welch segment length [samples]',
    'legs': "leg dynamics of the plant ('exact', 'paper', 'none')",
}
#: Fitted bands [Hz] and the band of the coherence check.
VALVE_BAND_HZ = (1.0, 150.0)
CYLINDER_BAND_HZ = (1.0, 100.0)
COHERENCE_BAND_HZ = (1.0, 40.0)
MODES_BAND_HZ = (1.0, 100.0)
#: Done-when of the experiment: relative error of omega_h, xi_h, omega_e, and coherence.
TOLERANCE = 0.05
COHERENCE_MIN = 0.9
FILES = {'data': 'identify.json', 'valve_plot': 'identify_valve.png',
         'cylinder_plot': 'identify_cylinder.png', 'mimo_plot': 'identify_mimo.png'}


# -- options -----------------------------------------------------------------------------------
def add_arguments(parser):
    """Add this experiment's options (``--duration-s`` ...) to an argparse parser."""
    for key, default in DEFAULTS.items():
        if key == 'mimo':
            parser.add_argument('--no-mimo', dest='mimo', action='store_false', default=None,
                                help='skip the second run (independent noise per valve)')
        elif key == 'legs':
            parser.add_argument('--legs', dest='legs', choices=('exact', 'paper', 'none'),
                                default=None, help=f'{_OPTION_HELP[key]} (default {default})')
        else:
            kind = int if isinstance(default, int) else float
            parser.add_argument('--' + key.replace('_', '-'), dest=key, type=kind, default=None,
                                metavar='V', help=f'{_OPTION_HELP[key]} (default {default:g})')


def options_from(args):
    """Options from an argparse namespace or dict (missing or ``None`` take :data:`DEFAULTS`).

    :raises InputError: naming a bad option.
    """
    opts = {}
    for key, default in DEFAULTS.items():
        value = (args.get(key) if isinstance(args, dict) else getattr(args, key, None)) \
            if args is not None else None
        opts[key] = default if value is None else value
    for key, high in (('duration_s', 3600.0), ('noise_rms', 0.5), ('cutoff_hz', 1e5)):
        value = float(opts[key])
        if not (math.isfinite(value) and 0.0 < value <= high):
            raise InputError(f'{key} = {opts[key]!r} must be in (0, {high:g}]')
        opts[key] = value
    if not 0.0 < opts['noise_rms'] <= 0.5:
        raise InputError(f'noise_rms = {opts["noise_rms"]!r} must be in (0, 0.5] of full scale')
    gain = float(opts['position_gain_per_s'])
    if not (math.isfinite(gain) and 0.0 <= gain <= 20.0):
        raise InputError(f'position_gain_per_s = {gain!r} must be in [0, 20] 1/s')
    opts['position_gain_per_s'] = gain
    opts['seed'] = int(opts['seed'])
    opts['nperseg'] = int(opts['nperseg'])
    if not 0 <= opts['seed'] < 2 ** 32:
        raise InputError(f'seed = {opts["seed"]} must be in [0, 2^32)')
    if not 16 <= opts['nperseg'] <= 1 << 22:
        raise InputError(f'nperseg = {opts["nperseg"]} must be in [16, {1 << 22}]')
    opts['mimo'] = bool(opts['mimo'])
    if opts['legs'] not in ('exact', 'paper', 'none'):
        raise InputError(f"legs must be 'exact', 'paper' or 'none', got {opts['legs']!r}")
    return opts


# -- the virtual rig ---------------------------------------------------------------------------
def record(plant, noise, position_gain_per_s=DEFAULTS['position_gain_per_s'], x0=None,
           u0=None):
    """Run the plant with ``u = u_0 + noise + K_v A / (K_q X_max) (l_0 - l)`` and record it.

    What a rosbag of the rig would hold, sampled at the control instants ``t_k = k T``: the
    command applied over ``[t_k, t_k + T)`` and the measurements at ``t_k``.

    :param plant: :class:`stewart_sim.plant.Plant`.
    :param noise: (N, 6) or (N,) (the same on every valve) normalised command noise.
    :param position_gain_per_s: K_v of the weak position loop [1/s] (0: open loop).
    :param x0, u0: start state and null command (default the equilibrium at home).
    :returns: dict with ``fs`` [Hz], ``command`` (N, 6), ``spool`` (N, 6) [m], ``length`` (N, 6)
        [m], ``pressure`` (N, 6) [Pa], ``length_home`` (6,) [m], ``u0`` (6,), ``feedback_gain``
        [1/m of normalised command].
    """
    if x0 is None or u0 is None:
        x0, u0 = plant.equilibrium()
    noise = np.asarray(noise, dtype=np.float64)
    if noise.ndim == 1:
        noise = np.repeat(noise[:, None], 6, axis=1)
    if noise.ndim != 2 or noise.shape[1] != 6 or not np.all(np.isfinite(noise)):
        raise InputError(f'noise must be a finite (N, 6) or (N,) array, got {noise.shape}')
    act = plant.platform.actuator
    p0 = float(np.mean(x0[SL_P]))
    k_q = hydraulics.operating_point(plant.platform, p0).k_q_outside_lap
    gain = position_gain_per_s * act.bore_area / (k_q * act.spool_max)
    n = noise.shape[0]
    x = np.array(x0, dtype=np.float64)
    l_home, _ = plant.leg_outputs(x)
    command = np.empty((n, 6))
    spool = np.empty((n, 6))
    length = np.empty((n, 6))
    pressure = np.empty((n, 6))
    for k in range(n):
        l_k, _ = plant.leg_outputs(x)
        length[k] = l_k
        spool[k] = x[SL_XV]
        pressure[k] = x[SL_P]
        command[k] = u0 + noise[k] + gain * (l_home - l_k)
        plant.step_zoh(x, command[k])
    return {'fs': 1.0 / plant.control_period, 'command': command, 'spool': spool,
            'length': length, 'pressure': pressure, 'length_home': l_home, 'u0': u0,
            'feedback_gain': gain}


# -- models ------------------------------------------------------------------------------------
def equivalent_flow_coefficients(platform, spool, pressure, stride=10):
    """Mean local ``dQ/dX_v`` and ``-dQ/dP_c`` over a record (statistical linearisation).

    :param spool: (N,) [m]; :param pressure: (N,) [Pa]; :param stride: use every n-th sample.
    :returns: ``(k_q [m^2/s], k_c [m^3/(s Pa)])``.
    """
    kq, kc = [], []
    for x_v, p_c in zip(spool[::stride], pressure[::stride]):
        op = hydraulics.operating_point(platform, float(p_c), float(x_v))
        kq.append(op.k_q)
        kc.append(op.k_c)
    return float(np.mean(kq)), float(np.mean(kc))


def _err(fitted, model):
    return 100.0 * (fitted - model) / model


# -- analysis ----------------------------------------------------------------------------------
def analyse_heave(platform, rec, nperseg, legs='exact'):
    """Figures 6 and 7 from a heave record: estimates, fits, model, errors (a dict)."""
    fs = rec['fs']
    act = platform.actuator
    u = rec['command'].mean(axis=1)
    x_v = rec['spool'].mean(axis=1)
    length = rec['length'].mean(axis=1)
    valve_fr = ident.frequency_response(u, x_v, fs, nperseg=nperseg)
    cyl_fr = ident.frequency_response(x_v, length, fs, nperseg=nperseg)
    hold = 1.0 / fs
    valve = ident.fit_valve(valve_fr.f, valve_fr.H, valve_fr.coherence, *VALVE_BAND_HZ,
                            hold_s=hold)
    cyl = ident.fit_cylinder(cyl_fr.f, cyl_fr.H, cyl_fr.coherence, *CYLINDER_BAND_HZ)
    per_leg = []
    for i in range(6):
        fr_v = ident.frequency_response(rec['command'][:, i], rec['spool'][:, i], fs,
                                        nperseg=nperseg)
        fr_c = ident.frequency_response(rec['spool'][:, i], rec['length'][:, i], fs,
                                        nperseg=nperseg)
        fv = ident.fit_valve(fr_v.f, fr_v.H, fr_v.coherence, *VALVE_BAND_HZ, hold_s=hold)
        fc = ident.fit_cylinder(fr_c.f, fr_c.H, fr_c.coherence, *CYLINDER_BAND_HZ)
        per_leg.append({'leg': LEG_NAMES[i], 'omega_e_hz': fv.frequency_hz, 'xi_e': fv.damping,
                        'omega_h_hz': fc.frequency_hz, 'xi_h': fc.damping, 'gain_per_s': fc.gain})

    masses = lin.heave_modal_mass(platform, legs=legs)
    length_home = float(np.mean(rec['length_home']))
    p_home = float(np.mean(rec['pressure'][0]))
    model = hydraulics.leg_linear_model(platform, masses['modal'], length=length_home, p_c=p_home)
    model_pm = hydraulics.leg_linear_model(platform, masses['parameters'], length=length_home,
                                           p_c=p_home)
    _, w_kc, xi_kc = model.leaky_cylinder()
    kq_eq, kc_eq = equivalent_flow_coefficients(platform, rec['spool'][:, 0],
                                                rec['pressure'][:, 0])
    g_eq, _, xi_eq = model.leaky_cylinder(kc_eq, kq_eq)
    op = hydraulics.operating_point(platform, p_home)

    valve_model = {'gain_normalised': 1.0, 'gain_m': act.spool_max,
                   'omega_e_hz': act.valve_frequency_hz, 'xi_e': act.valve_damping}
    valve_fit = {'gain_normalised': valve.gain / act.spool_max, 'gain_m': valve.gain,
                 'omega_e_hz': valve.frequency_hz, 'xi_e': valve.damping,
                 'rms_log_error': valve.rms_log_error, 'band_hz': list(valve.band_hz),
                 'hold_s': hold, 'converged': valve.success}
    cyl_fit = {'gain_per_s': cyl.gain, 'omega_h_hz': cyl.frequency_hz, 'xi_h': cyl.damping,
               'rms_log_error': cyl.rms_log_error, 'band_hz': list(cyl.band_hz),
               'converged': cyl.success}
    cyl_model = {
        'mass_kg': masses['modal'],
        'mass_definition': f'heave modal mass per leg, 1^T J^-T M J^-1 1 / 6, legs={legs!r}',
        'oil_volume_m3': model.volume, 'pressure_pa': p_home, 'length_m': length_home,
        'omega_h_hz': model.omega_h / (2.0 * math.pi), 'xi_h': model.xi_h,
        'omega_h_hz_with_kc': w_kc / (2.0 * math.pi), 'xi_h_with_kc': xi_kc,
        'k_c_null': op.k_c,
        'gain_per_s_in_lap': op.k_q / model.area,
        'gain_per_s_outside_lap': op.k_q_outside_lap / model.area,
        'gain_per_s_equivalent': g_eq, 'k_q_equivalent': kq_eq, 'k_c_equivalent': kc_eq,
        'xi_h_with_kc_equivalent': xi_eq,
        'parameters_md': {
            'mass_kg': masses['parameters'],
            'mass_definition': 'm_p / (6 cos^2 alpha) + m_rod (docs/preset.md 4.2)',
            'omega_h_hz': model_pm.omega_h / (2.0 * math.pi), 'xi_h': model_pm.xi_h},
    }
    errors = {
        'omega_e': _err(valve.omega, act.omega_e),
        'xi_e': _err(valve.damping, act.valve_damping),
        'valve_gain': _err(valve.gain, act.spool_max),
        'omega_h': _err(cyl.omega, w_kc),
        'xi_h': _err(cyl.damping, xi_kc),
        'omega_h_vs_eq31': _err(cyl.omega, model.omega_h),
        'xi_h_vs_eq31': _err(cyl.damping, model.xi_h),
        'omega_h_vs_parameters_md': _err(cyl.omega, model_pm.omega_h),
        'xi_h_vs_parameters_md': _err(cyl.damping, model_pm.xi_h),
        'gain_vs_equivalent': _err(cyl.gain, g_eq),
        'gain_vs_in_lap': _err(cyl.gain, op.k_q / model.area),
        'gain_vs_outside_lap': _err(cyl.gain, op.k_q_outside_lap / model.area),
    }
    coherence = {'valve': ident.band_stats(valve_fr.f, valve_fr.coherence, *COHERENCE_BAND_HZ),
                 'cylinder': ident.band_stats(cyl_fr.f, cyl_fr.coherence, *COHERENCE_BAND_HZ)}
    checks = {
        'omega_h_within_5pct': abs(errors['omega_h']) <= 100.0 * TOLERANCE,
        'xi_h_within_5pct': abs(errors['xi_h']) <= 100.0 * TOLERANCE,
        'omega_e_within_5pct': abs(errors['omega_e']) <= 100.0 * TOLERANCE,
        'coherence_above_0_9': bool(coherence['valve']['min'] > COHERENCE_MIN
                                    and coherence['cylinder']['min'] > COHERENCE_MIN),
        'xi_h_vs_eq31_within_5pct': abs(errors['xi_h_vs_eq31']) <= 100.0 * TOLERANCE,
    }
    checks['passed'] = all(checks[k] for k in ('omega_h_within_5pct', 'xi_h_within_5pct',
                                               'omega_e_within_5pct', 'coherence_above_0_9'))
    l_dev = rec['length'] - rec['length_home']
    return {
        'valve': {'fitted': valve_fit, 'model': valve_model},
        'cylinder': {'fitted': cyl_fit, 'model': cyl_model, 'per_leg': per_leg},
        'errors_pct': errors, 'coherence': coherence, 'checks': checks,
        'record': {'samples': int(u.size), 'fs_hz': fs, 'averages': valve_fr.averages,
                   'nperseg': int(nperseg),
                   'spool_rms_m': float(np.std(rec['spool'][:, 0])),
                   'spool_rms_over_underlap': float(np.std(rec['spool'][:, 0]) / act.underlap),
                   'length_deviation_m': [float(l_dev.min()), float(l_dev.max())],
                   'pressure_range_pa': [float(rec['pressure'].min()),
                                         float(rec['pressure'].max())]},
        '_plot': {'valve_fr': valve_fr, 'cyl_fr': cyl_fr, 'valve': valve, 'cyl': cyl,
                  'model_valve': (act.spool_max, act.omega_e, act.valve_damping),
                  'model_cyl': (g_eq, w_kc, xi_kc), 'model_cyl_eq31':
                      (op.k_q / model.area, model.omega_h, model.xi_h), 'hold': hold},
    }


def analyse_mimo(platform, plant, rec, nperseg):
    """The 6 x 6 spool-to-length H1 matrix, its singular values and identified modes (a dict)."""
    fs = rec['fs']
    frm = ident.frequency_response_matrix(rec['spool'], rec['length'], fs, nperseg=nperseg)
    fit = ident.fit_leg_space_model(frm.f, frm.H, *MODES_BAND_HZ)
    found = ident.quadratic_modes(fit.c0, fit.c1, fit.c2)
    x0, u0 = plant.equilibrium()
    jac = lin.pose_jacobian(plant, x0)
    weights = lin.pose_weights(plant, x0)
    pose_vectors = [np.linalg.solve(jac, v) for _, _, v in found]
    labels = lin.label_motions([f for f, _, _ in found], pose_vectors, weights, rtol=0.01)
    ref = [m for m in lin.modes(lin.linearize(plant, x0, u0), weights) if m.kind == 'oil-spring']
    rows = []
    for k, (f_hz, xi, _) in enumerate(found):
        row = {'frequency_hz': f_hz, 'damping': xi, 'motion': labels[k][0]}
        if k < len(ref):
            row.update(model_frequency_hz=ref[k].frequency_hz, model_damping=ref[k].damping,
                       model_motion=ref[k].motion,
                       frequency_error_pct=_err(f_hz, ref[k].frequency_hz),
                       damping_error_pct=_err(xi, ref[k].damping))
        rows.append(row)
    s = 2j * math.pi * frm.f
    with np.errstate(invalid='ignore'):
        sv = np.linalg.svd(np.nan_to_num(frm.H) * s[:, None, None], compute_uv=False)
    band = (frm.f >= MODES_BAND_HZ[0]) & (frm.f <= MODES_BAND_HZ[1])
    return {
        'modes': rows,
        'fit_median_rel_error': fit.median_rel_error,
        'band_hz': list(MODES_BAND_HZ),
        'coherence': ident.band_stats(frm.f, frm.coherence, *COHERENCE_BAND_HZ),
        'input_condition_max': float(np.max(frm.condition[band])),
        'averages': frm.averages,
        '_plot': {'f': frm.f, 'sv': sv, 'ref': ref, 'coherence': frm.coherence},
    }


# -- plots -------------------------------------------------------------------------------------
def _plot_valve(path, heave):
    p = heave['_plot']
    fr, valve = p['valve_fr'], p['valve']
    xmax = heave['valve']['model']['gain_m']
    fig = report.new_figure((8.0, 8.0))
    axes = report.bode_panels(
        fig, fr.f, fr.H / xmax, fr.coherence,
        [('fitted', valve.response(fr.f, p['hold']) / xmax, 'C0-'),
         ('model (eq. 30)', ident.valve_response(fr.f, *p['model_valve'], hold_s=p['hold'])
          / xmax, 'C1--')],
        VALVE_BAND_HZ, '|X_v / (X_max u)| [dB]', COHERENCE_MIN, phase='wrapped')
    axes[0].set_title('Figure 6: D/A command to valve opening, X_v / (X_max u)')
    fig.tight_layout()
    report.save_figure(fig, path)


def _plot_cylinder(path, heave):
    p = heave['_plot']
    fr, cyl = p['cyl_fr'], p['cyl']
    fig = report.new_figure((8.0, 8.0))
    axes = report.bode_panels(
        fig, fr.f, fr.H, fr.coherence,
        [('fitted', cyl.response(fr.f), 'C0-'),
         ('model (eq. 31 with K_c)', ident.cylinder_response(fr.f, *p['model_cyl']), 'C1--'),
         ('model (eq. 31, K_c = 0, in-lap K_q)',
          ident.cylinder_response(fr.f, *p['model_cyl_eq31']), 'C2:')],
        CYLINDER_BAND_HZ, '|l / X_v| [dB]', COHERENCE_MIN, phase='wrapped')
    axes[0].set_title('Figure 7: valve opening to leg length, l / X_v (heave)')
    fig.tight_layout()
    report.save_figure(fig, path)


def _plot_mimo(path, mimo, gain):
    p = mimo['_plot']
    f, sv = p['f'], p['sv']
    sel = f > 0
    fig = report.new_figure((8.0, 6.0))
    ax, axc = fig.subplots(2, 1, sharex=True, gridspec_kw={'height_ratios': [3, 1]})
    for i in range(sv.shape[1]):
        ax.semilogx(f[sel], 20 * np.log10(sv[sel, i] / gain), lw=1.0, label=f'sigma_{i + 1}')
    for m in p['ref']:
        ax.axvline(m.frequency_hz, color='0.6', lw=0.6, ls='--')
    for row in mimo['modes']:
        k = int(np.argmin(np.abs(f - row['frequency_hz'])))
        ax.plot(row['frequency_hz'], 20 * np.log10(sv[k, 0] / gain) + 2.0, 'kv', ms=5)
    ax.set_ylabel('sigma_i(s H(s)) / G [dB]')
    ax.set_ylim(-60.0, 30.0)
    ax.set_title('Spool-to-length 6x6 frequency response: singular values (dashed: linearised '
                 'oil-spring modes; markers: identified)', fontsize=9)
    ax.grid(True, which='both', lw=0.3)
    ax.legend(fontsize=7, ncol=3)
    for i in range(p['coherence'].shape[1]):
        axc.semilogx(f[sel], p['coherence'][sel, i], lw=0.8)
    axc.set_ylabel('multiple coh.')
    axc.set_ylim(0.0, 1.05)
    axc.set_xlabel('frequency [Hz]')
    axc.set_xlim(0.5, 300.0)
    axc.grid(True, which='both', lw=0.3)
    fig.tight_layout()
    report.save_figure(fig, path)


# -- the experiment ----------------------------------------------------------------------------
def _strip(d):
    return {k: v for k, v in d.items() if not k.startswith('_')}


def run(platform, out_dir, args=None):
    """Run the identification experiment and write its files into ``out_dir``.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param out_dir: output directory (created if needed).
    :param args: argparse namespace (or dict) with the options of :func:`add_arguments`, or
        ``None`` for :data:`DEFAULTS`.
    :returns: the summary dict, as written to ``identify.json``.
    """
    opts = options_from(args)
    out = report.ensure_out_dir(out_dir)
    plant = Plant(platform, legs=opts['legs'])
    fs = 1.0 / plant.control_period
    n = int(round(opts['duration_s'] * fs))
    nperseg = min(opts['nperseg'], n // 4)
    x0, u0 = plant.equilibrium()
    noise = ident.lowpass_noise(n, fs, opts['cutoff_hz'], opts['noise_rms'], seed=opts['seed'])
    rec = record(plant, noise, opts['position_gain_per_s'], x0, u0)
    heave = analyse_heave(platform, rec, nperseg, legs=opts['legs'])
    summary = {
        'experiment': NAME,
        'paper': PAPER,
        'preset': platform.name,
        'options': opts,
        'excitation': {
            'kind': 'Butterworth (order 4, zero phase) low-pass Gaussian noise on the normalised '
                    'spool command, added to the null command u0',
            'heave_run': 'the same noise on all six valves',
            'mimo_run': 'independent noise on each valve (seeds seed + 1 .. seed + 6)',
            'position_loop': f'u = u0 + n + {rec["feedback_gain"]:.4g} (l_home - l) '
                             f'(K_v = {opts["position_gain_per_s"]:g} 1/s with the outside-lap '
                             'K_q); identification from the applied u',
            'detrending': 'linear detrend of every Welch segment (the length integrates)',
        },
        'heave': _strip(heave),
        'files': dict(FILES),
    }
    _plot_valve(out / FILES['valve_plot'], heave)
    _plot_cylinder(out / FILES['cylinder_plot'], heave)
    if opts['mimo']:
        noise6 = np.stack([ident.lowpass_noise(n, fs, opts['cutoff_hz'], opts['noise_rms'],
                                               seed=opts['seed'] + 1 + i) for i in range(6)],
                          axis=1)
        rec6 = record(plant, noise6, opts['position_gain_per_s'], x0, u0)
        mimo = analyse_mimo(platform, plant, rec6, nperseg)
        summary['mimo'] = _strip(mimo)
        _plot_mimo(out / FILES['mimo_plot'], mimo,
                   heave['cylinder']['model']['gain_per_s_equivalent'])
    else:
        summary['files'].pop('mimo_plot')
    report.write_json(out / FILES['data'], summary)
    return report.json_safe(summary)


def _f(x, spec='.4g'):
    return report.fmt(x, spec)


def text_summary(summary):
    """A terminal summary: fitted vs model parameters, errors and coherence, the MIMO modes."""
    h = summary['heave']
    v, c, e = h['valve'], h['cylinder'], h['errors_pct']
    cm = c['model']
    lines = [
        f'Identification ({summary["paper"]}), preset {summary["preset"]}, '
        f'{h["record"]["samples"]} samples at {h["record"]["fs_hz"]:g} Hz',
        f'  valve:    omega_e {_f(v["fitted"]["omega_e_hz"])} Hz (model '
        f'{_f(v["model"]["omega_e_hz"])}, {e["omega_e"]:+.2f} %), xi_e '
        f'{_f(v["fitted"]["xi_e"])} (model {_f(v["model"]["xi_e"])}, {e["xi_e"]:+.2f} %), gain '
        f'{_f(v["fitted"]["gain_normalised"])} X_max ({e["valve_gain"]:+.2f} %)',
        f'  cylinder: omega_h {_f(c["fitted"]["omega_h_hz"])} Hz (model '
        f'{_f(cm["omega_h_hz_with_kc"])}, {e["omega_h"]:+.2f} %), xi_h '
        f'{_f(c["fitted"]["xi_h"])} (model with K_c {_f(cm["xi_h_with_kc"])}, '
        f'{e["xi_h"]:+.2f} %; eq. 31 B only {_f(cm["xi_h"])}, {e["xi_h_vs_eq31"]:+.2f} %)',
        f'            G = K_q/A {_f(c["fitted"]["gain_per_s"])} 1/s (equivalent '
        f'{_f(cm["gain_per_s_equivalent"])}, {e["gain_vs_equivalent"]:+.2f} %; in lap '
        f'{_f(cm["gain_per_s_in_lap"])}, outside {_f(cm["gain_per_s_outside_lap"])})',
        f'            mass {cm["mass_kg"]:.2f} kg (heave modal); docs/preset.md '
        f'{cm["parameters_md"]["mass_kg"]:.2f} kg -> {cm["parameters_md"]["omega_h_hz"]:.2f} Hz, '
        f'xi {cm["parameters_md"]["xi_h"]:.4f}',
        f'  coherence {COHERENCE_BAND_HZ[0]:g}-{COHERENCE_BAND_HZ[1]:g} Hz: valve min '
        f'{h["coherence"]["valve"]["min"]:.4f}, cylinder min '
        f'{h["coherence"]["cylinder"]["min"]:.4f}',
        f'  checks: {"PASS" if h["checks"]["passed"] else "FAIL"} '
        + ', '.join(f'{k}={v}' for k, v in h['checks'].items() if k != 'passed'),
    ]
    if 'mimo' in summary:
        lines.append('  MIMO oil-spring modes (identified vs linearised):')
        for row in summary['mimo']['modes']:
            lines.append(f'    {row["motion"]:6s} {row["frequency_hz"]:7.3f} Hz xi '
                         f'{row["damping"]:.4f}  | model {_f(row.get("model_frequency_hz"))} '
                         f'Hz xi {_f(row.get("model_damping"))} '
                         f'({_f(row.get("frequency_error_pct"), "+.2f")} %)')
    return '\n'.join(lines)


def report_section(summary, prefix=''):
    """Markdown section for a report (plots linked relative to ``prefix``)."""
    h = summary['heave']
    v, c, e = h['valve'], h['cylinder'], h['errors_pct']
    cm = c['model']
    rows = [
        ['omega_e [Hz]', _f(v['fitted']['omega_e_hz']), _f(v['model']['omega_e_hz']),
         f'{e["omega_e"]:+.2f} %'],
        ['xi_e', _f(v['fitted']['xi_e']), _f(v['model']['xi_e']), f'{e["xi_e"]:+.2f} %'],
        ['valve gain [X_max]', _f(v['fitted']['gain_normalised']), '1',
         f'{e["valve_gain"]:+.2f} %'],
        ['omega_h [Hz]', _f(c['fitted']['omega_h_hz']), _f(cm['omega_h_hz_with_kc']),
         f'{e["omega_h"]:+.2f} %'],
        ['xi_h (model with K_c)', _f(c['fitted']['xi_h']), _f(cm['xi_h_with_kc']),
         f'{e["xi_h"]:+.2f} %'],
        ['xi_h (eq. 31, B only)', _f(c['fitted']['xi_h']), _f(cm['xi_h']),
         f'{e["xi_h_vs_eq31"]:+.2f} %'],
        ['G = K_q/A [1/s] (equivalent K_q)', _f(c['fitted']['gain_per_s']),
         _f(cm['gain_per_s_equivalent']), f'{e["gain_vs_equivalent"]:+.2f} %'],
    ]
    lines = ['## Identification (Figures 6 and 7)', '',
             report.markdown_table(['parameter', 'fitted', 'model', 'error'], rows), '',
             f'Heave modal mass per leg {cm["mass_kg"]:.2f} kg (docs/preset.md formula '
             f'{cm["parameters_md"]["mass_kg"]:.2f} kg, {cm["parameters_md"]["omega_h_hz"]:.2f} '
             f'Hz). Coherence {COHERENCE_BAND_HZ[0]:g}-{COHERENCE_BAND_HZ[1]:g} Hz: valve min '
             f'{h["coherence"]["valve"]["min"]:.4f}, cylinder min '
             f'{h["coherence"]["cylinder"]["min"]:.4f}.', '',
             f'![Figure 6]({prefix}{summary["files"]["valve_plot"]})', '',
             f'![Figure 7]({prefix}{summary["files"]["cylinder_plot"]})', '']
    if 'mimo' in summary:
        lines += [f'![MIMO singular values]({prefix}{summary["files"]["mimo_plot"]})', '']
    return '\n'.join(lines)


def result_path(out_dir):
    """Path of the JSON summary in ``out_dir``."""
    return Path(out_dir) / FILES['data']
