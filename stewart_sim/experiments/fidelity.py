# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""What the plant's fidelity parts change (beyond the paper): four experiments.

Each part is switched on in a copy of the preset (``Platform.replace``); everything else stays.
All closed-loop runs are the whole platform (:class:`stewart_sim.plant.Plant`, exact legs) with
the pressure-feedback law (eq. 39) at the preset's gain unless said otherwise, each run starting
at the law's trimmed rest (:func:`stewart_sim.experiments.gain_margin.trim_setpoint`).

* ``supply`` -- the shared supply (pump 36 L/min, compensator band 0.3 MPa, 1 L accumulator at
  4.5 MPa precharge, relief 7.6 MPa, line 0.2 MPa at 60 L/min, 0.5 L manifold) against the
  constant ``P_s``: a fast heave (2 Hz, 20 mm, ramped in over 0.5 s) with and without the
  accumulator, the manifold sag and the tracking error; and the leg-force coupling: leg A alone
  steps 5 mm (setpoint), the other legs' length deviation with the constant and the shared
  supply (the difference is what the supply couples, ``a dP`` on every leg).
* ``friction`` -- seal friction (Coulomb 200 N with a 1.5 Stribeck breakaway, viscous B down to
  200 N s/m) and joint friction (0.5 N m s/rad, 2 N m Coulomb) against the preset's viscous
  B = 2000 N s/m alone: the plain-P stability limit of the platform (the local definition of
  :mod:`.gain_margin`, perturbation amplitudes 2 um and 0.5 mm: Coulomb friction damps by
  ``4 F_c / (pi omega X)``, so the limit depends on the amplitude), and the ringing of the sway
  modes after a 1 mm x step under PF at K_v = 40 (damping ratio from the log decrement).
* ``air-content`` -- entrained air (0 to 2 % by volume at atmospheric pressure) on top of the
  preset's modulus taken as the oil's: the effective modulus over pressure, and the heave
  oil-spring mode of the linearised full plant beside the hand method with ``beta_eff(P_c0)``.
* ``sensor-offset`` -- pressure-transducer offsets (-1 to +1 MPa on every leg) and a length
  offset: the static length error under PF, against the closed form
  ``dl = (l_d - L) dP / beta`` (0.49 mm per MPa for the default preset: the audit's arithmetic);
  and the rest jitter with noise and quantisation of both transducers.
"""

import math
import time

import numpy as np

from stewart_control import analysis
from stewart_platform import hydraulics
from stewart_platform.conventions import LEG_NAMES
from stewart_platform.kinematics import leg_lengths
from stewart_sim import linearize as lin
from stewart_sim import report
from stewart_sim.closed_loop import run_closed_loop
from stewart_sim.experiments import gain_margin as gm
from stewart_sim.plant import SL_SUPPLY, Plant, pose_of_state

KV_PF = 40.0

# -- shared helpers ----------------------------------------------------------------------------


def _pf_law(plant, kv=KV_PF, name='pressure_feedback'):
    return gm.make_law_for(plant, name, analysis.kp_from_kv(plant.platform, kv))


def _run_pose(plant, law, poses, record_states=True):
    """Closed loop along pose commands (K, 6) from the trimmed rest; leg setpoints by IK."""
    x0, u0 = plant.equilibrium()
    trim = gm.trim_setpoint(plant, law, x0, u0) - plant.leg_state(x0)[:, 0]
    sp = leg_lengths(plant.platform.geometry, poses) + trim
    return run_closed_loop(plant, law, sp, x0=x0, u0=u0, record_states=record_states), x0


def _run_legs(plant, law, offsets, record_states=True):
    """Closed loop with leg setpoints ``trim + offsets`` (K, 6) [m] from the trimmed rest."""
    x0, u0 = plant.equilibrium()
    trim = gm.trim_setpoint(plant, law, x0, u0)
    return run_closed_loop(plant, law, trim + offsets, x0=x0, u0=u0,
                           record_states=record_states), x0


def _ramp(t, t_ramp):
    return np.where(t < t_ramp, 0.5 * (1.0 - np.cos(np.pi * np.minimum(t, t_ramp) / t_ramp)),
                    1.0)


def _summary_files(out, files):
    return {k: str(out / v) for k, v in files.items()}


# -- supply ------------------------------------------------------------------------------------
SUPPLY = dict(supply__dynamic=True, supply__pump_max_flow_m3ps=6e-4,
              supply__compensator_band_pa=3e5, supply__accumulator_volume_m3=1e-3,
              supply__accumulator_precharge_pa=4.5e6, supply__relief_pressure_pa=7.6e6,
              supply__line_resistance_pa_s_pm3=2e8, supply__manifold_volume_m3=5e-4)
SUPPLY_FILES = {'data': 'supply.json', 'plot': 'supply.png'}


def supply_cases(platform):
    """The three supplies of the experiment: name -> platform."""
    return {'constant P_s': platform,
            'shared, 1 L accumulator': platform.replace(**SUPPLY),
            'shared, no accumulator': platform.replace(**dict(
                SUPPLY, supply__accumulator_volume_m3=0.0))}


def run_supply(platform, out_dir, args=None):
    """Fast heave and a one-leg step on the constant and the shared supply."""
    t_start = time.perf_counter()
    out = report.ensure_out_dir(out_dir)
    act = platform.actuator
    period = platform.control.sample_period
    k_total = int(round(1.5 / period))
    t = np.arange(k_total) * period
    amp, freq = 0.02, 2.0
    home = platform.geometry.home_pose
    poses = np.tile(home, (k_total, 1))
    poses[:, 2] += amp * _ramp(t, 0.5) * np.sin(2 * np.pi * freq * t)
    heave, coupling = {}, {}
    for name, pf in supply_cases(platform).items():
        plant = Plant(pf)
        res, x0 = _run_pose(plant, _pf_law(plant), poses)
        z = pose_of_state(res.states)[:, 2]
        p_v = (res.states[:, SL_SUPPLY.start] if pf.supply.dynamic
               else np.full(k_total, act.supply_pressure))
        err = z - poses[:, 2]
        late = t >= 0.5
        heave[name] = {
            't': t, 'z_err': err, 'p_v': p_v,
            'p_v_rest_pa': float(p_v[0]), 'p_v_min_pa': float(p_v.min()),
            'sag_pct': float(100.0 * (p_v[0] - p_v.min()) / act.supply_pressure),
            'force_drop_n': float(act.annulus_area * (p_v[0] - p_v.min())),
            'z_err_amplitude_mm': float(1e3 * 0.5 * (err[late].max() - err[late].min())),
            'z_err_rms_mm': float(1e3 * np.sqrt(np.mean(err[late] ** 2)))}
        if name == 'shared, 1 L accumulator':
            continue
        k_c = int(round(0.4 / period))
        offsets = np.zeros((k_c, 6))
        offsets[int(round(0.05 / period)):, 0] = 5e-3
        res_c, x0_c = _run_legs(plant, _pf_law(plant), offsets)
        dev = res_c.length - plant.leg_state(x0_c)[:, 0]
        p_vc = (res_c.states[:, SL_SUPPLY.start] if pf.supply.dynamic
                else np.full(k_c, act.supply_pressure))
        coupling[name] = {'t': res_c.t, 'dev': dev, 'p_v': p_vc,
                          'sag_pa': float(p_vc[0] - p_vc.min()),
                          'others_max_dev_mm': float(1e3 * np.max(np.abs(dev[:, 1:])))}
    const, shared = coupling['constant P_s'], coupling['shared, no accumulator']
    supply_part_mm = float(1e3 * np.max(np.abs(shared['dev'][:, 1:] - const['dev'][:, 1:])))
    _plot_supply(out / SUPPLY_FILES['plot'], heave, coupling)
    summary = {
        'experiment': 'supply', 'method': __doc__.split('* ``supply``')[1].split('* ``')[0]
        .strip(), 'supply_fields': {k.replace('__', '.'): v for k, v in SUPPLY.items()},
        'heave': {k: {kk: vv for kk, vv in v.items() if not isinstance(vv, np.ndarray)}
                  for k, v in heave.items()},
        'coupling': {k: {kk: vv for kk, vv in v.items() if not isinstance(vv, np.ndarray)}
                     for k, v in coupling.items()},
        'coupling_through_supply_mm': supply_part_mm,
        'force_per_pct_sag_n': float(act.annulus_area * 0.01 * act.supply_pressure),
        'files': _summary_files(out, SUPPLY_FILES),
        'runtime_s': time.perf_counter() - t_start}
    report.write_json(out / SUPPLY_FILES['data'], summary)
    return summary


def _plot_supply(path, heave, coupling):
    fig = report.new_figure((11.0, 8.5))
    axs = fig.subplots(2, 2)
    for name, h in heave.items():
        axs[0, 0].plot(h['t'], h['p_v'] / 1e6, label=name)
        axs[0, 1].plot(h['t'], 1e3 * h['z_err'], label=name)
    axs[0, 0].set(title='fast heave (2 Hz, 20 mm): manifold pressure', xlabel='t [s]',
                  ylabel='P_v [MPa]')
    axs[0, 1].set(title='heave tracking error z - z_d', xlabel='t [s]', ylabel='[mm]')
    for name, c in coupling.items():
        axs[1, 0].plot(c['t'], c['p_v'] / 1e6, label=name)
    const, shared = coupling['constant P_s'], coupling['shared, no accumulator']
    for i in range(1, 6):
        axs[1, 1].plot(const['t'], 1e6 * (shared['dev'][:, i] - const['dev'][:, i]), lw=1.0,
                       label=f'leg {LEG_NAMES[i]}')
    axs[1, 0].set(title='leg A steps 5 mm: manifold pressure', xlabel='t [s]',
                  ylabel='P_v [MPa]')
    axs[1, 1].set(title='legs B..F: what the shared supply adds (shared - constant)',
                  xlabel='t [s]', ylabel='length deviation [um]')
    for ax in axs.flat:
        ax.grid(True, alpha=0.4)
        ax.legend(fontsize=7)
    fig.tight_layout()
    report.save_figure(fig, path)


def supply_text(summary):
    """Terminal lines of the supply experiment."""
    lines = ['supply: fast heave 2 Hz, 20 mm, PF at K_v = 40']
    for name, h in summary['heave'].items():
        lines.append(f'  {name:26s} sag {h["sag_pct"]:5.2f} % (leg force -{h["force_drop_n"]:.0f}'
                     f' N), z error amplitude {h["z_err_amplitude_mm"]:.2f} mm')
    lines.append(f'  leg A 5 mm step: legs B..F move {summary["coupling_through_supply_mm"]:.3f}'
                 ' mm more through the shared supply')
    return '\n'.join(lines)


def supply_report(summary, prefix=''):
    """Markdown section of the supply experiment."""
    rows = [[name, report.fmt(h['p_v_rest_pa'] / 1e6, '.3f'), report.fmt(h['sag_pct'], '.2f'),
             report.fmt(h['force_drop_n'], '.0f'), report.fmt(h['z_err_amplitude_mm'], '.2f')]
            for name, h in summary['heave'].items()]
    lines = ['## Supply: pump, accumulator, relief and line, shared by the six legs', '',
             summary['method'], '',
             report.markdown_table(['supply', 'P_v at rest [MPa]', 'sag [% of P_s]',
                                    'leg force drop a dP [N]', 'z error amplitude [mm]'],
                                   rows, align='lrrrr'), '',
             f'With the three-way valves the manifold pressure acts on every annulus: 1 % of P_s '
             f'is {summary["force_per_pct_sag_n"]:.1f} N on each leg. Leg A stepping 5 mm alone '
             f'moves legs B..F by up to {summary["coupling_through_supply_mm"]:.3f} mm more on '
             'the shared supply (no accumulator) than on the constant one.', '',
             f'![supply]({prefix}{SUPPLY_FILES["plot"]})', '']
    return '\n'.join(lines)


# -- friction ----------------------------------------------------------------------------------
FRICTION_FILES = {'data': 'friction.json', 'plot': 'friction.png'}
SEAL = dict(actuator__viscous_friction_nspm=200.0, actuator__coulomb_friction_n=200.0,
            actuator__stribeck_ratio=1.5, actuator__stribeck_velocity_mps=0.01,
            actuator__friction_smoothing_velocity_mps=1e-3)
JOINT = dict(actuator__joint_viscous_friction_nmsprad=0.5, actuator__joint_coulomb_friction_nm=2.0,
             actuator__joint_friction_rate_radps=0.01)
#: Perturbation amplitudes of the plain-P limit [m].
AMPLITUDES = (2e-6, 5e-4)


def friction_cases(platform):
    """Name -> platform: the preset's viscous B, a low B alone, seals, seals and joints."""
    return {'viscous B = 2000 (preset)': platform,
            'viscous B = 200': platform.replace(actuator__viscous_friction_nspm=200.0),
            'seal Coulomb/Stribeck': platform.replace(**SEAL),
            'seal + joint friction': platform.replace(**SEAL, **JOINT)}


def p_limit(plant, amplitude, guess=10.0, resolution=0.08):
    """Largest ``K_v`` [1/s] of plain P for which a mode perturbation of ``amplitude`` [m]
    decays (:func:`.gain_margin.measure_limit`, its ``local`` criterion at that amplitude).
    """
    return gm.measure_limit(plant, 'p', 'local', 'platform', guess, resolution, keep=False,
                            amplitude=amplitude)['kv_max']


def ringing(t, y, t_from):
    """Damping ratio and frequency of a decaying oscillation ``y`` (K,) after ``t_from``: log
    decrement of successive positive peaks of the detrended signal (first five).
    """
    sel = t >= t_from
    tt, yy = t[sel], y[sel] - np.mean(y[sel][-50:])
    peaks = [k for k in range(1, len(yy) - 1) if yy[k] > yy[k - 1] and yy[k] >= yy[k + 1]
             and yy[k] > 0.0]
    peaks = peaks[:6]
    if len(peaks) < 3:
        return None, None
    amps = yy[peaks]
    delta = float(np.mean(np.log(amps[:-1] / amps[1:])))
    zeta = delta / math.sqrt(4 * math.pi ** 2 + delta ** 2)
    freq = (len(peaks) - 1) / float(tt[peaks[-1]] - tt[peaks[0]])
    return zeta, freq


def run_friction(platform, out_dir, args=None):
    """Plain-P limit over amplitude and sway ringing under PF for each friction model."""
    t_start = time.perf_counter()
    out = report.ensure_out_dir(out_dir)
    period = platform.control.sample_period
    cases = {}
    k_total = int(round(0.8 / period))
    t = np.arange(k_total) * period
    home = platform.geometry.home_pose
    poses = np.tile(home, (k_total, 1))
    poses[t >= 0.05, 0] += 1e-3
    for name, pf in friction_cases(platform).items():
        plant = Plant(pf)
        limits = {f'{1e6 * a:g} um': p_limit(plant, a) for a in AMPLITUDES}
        res, _ = _run_pose(plant, _pf_law(plant), poses)
        x = pose_of_state(res.states)[:, 0] - home[0]
        zeta, freq = ringing(t, x, 0.06)
        cases[name] = {'p_limit_kv': limits, 'sway_damping_ratio': zeta, 'sway_hz': freq,
                       't': t, 'x': x}
    _plot_friction(out / FRICTION_FILES['plot'], cases)
    summary = {'experiment': 'friction',
               'method': __doc__.split('* ``friction``')[1].split('* ``')[0].strip(),
               'fields': {'seal': {k.replace('__', '.'): v for k, v in SEAL.items()},
                          'joint': {k.replace('__', '.'): v for k, v in JOINT.items()}},
               'cases': {k: {kk: vv for kk, vv in v.items() if kk not in ('t', 'x')}
                         for k, v in cases.items()},
               'files': _summary_files(out, FRICTION_FILES),
               'runtime_s': time.perf_counter() - t_start}
    report.write_json(out / FRICTION_FILES['data'], summary)
    return summary


def _plot_friction(path, cases):
    fig = report.new_figure((11.0, 4.8))
    ax1, ax2 = fig.subplots(1, 2)
    names = list(cases)
    width = 0.38
    for j, amp in enumerate(cases[names[0]]['p_limit_kv']):
        ax1.bar(np.arange(len(names)) + (j - 0.5) * width,
                [cases[n]['p_limit_kv'][amp] for n in names], width,
                label=f'perturbation {amp}')
    ax1.set_xticks(np.arange(len(names)))
    ax1.set_xticklabels([n.replace(' (preset)', '\n(preset)').replace(' + ', '\n+ ')
                         for n in names], fontsize=7)
    ax1.set(title='plain P: largest stable K_v on the platform', ylabel='K_v [1/s]')
    ax1.legend(fontsize=7)
    ax1.grid(True, axis='y', alpha=0.4)
    for n in names:
        c = cases[n]
        z = c['sway_damping_ratio']
        label = f'{n}: zeta {z:.3f}' if z is not None else f'{n}: no ringing'
        ax2.plot(c['t'], 1e3 * c['x'], label=label, lw=1.0)
    ax2.set(title='PF at K_v = 40: 1 mm x step (sway ringing)', xlabel='t [s]',
            ylabel='x - x_home [mm]')
    ax2.set_xlim(0.0, 0.5)
    ax2.grid(True, alpha=0.4)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    report.save_figure(fig, path)


def friction_text(summary):
    """Terminal lines of the friction experiment."""
    lines = ['friction: plain-P limit (K_v, 1/s) by perturbation amplitude; sway ringing under PF']
    for name, c in summary['cases'].items():
        lim = ', '.join(f'{k}: {v:.1f}' for k, v in c['p_limit_kv'].items())
        z = c['sway_damping_ratio']
        lines.append(f'  {name:28s} {lim}; sway zeta '
                     + ('-' if z is None else f'{z:.3f} at {c["sway_hz"]:.1f} Hz'))
    return '\n'.join(lines)


def friction_report(summary, prefix=''):
    """Markdown section of the friction experiment."""
    amps = list(next(iter(summary['cases'].values()))['p_limit_kv'])
    rows = [[name] + [report.fmt(c['p_limit_kv'][a], '.1f') for a in amps]
            + [report.fmt(c['sway_damping_ratio'], '.3f'), report.fmt(c['sway_hz'], '.1f')]
            for name, c in summary['cases'].items()]
    lines = ['## Friction: seals and joints', '', summary['method'], '',
             report.markdown_table(['friction'] + [f'P limit K_v, {a}' for a in amps]
                                   + ['sway damping ratio', 'sway [Hz]'], rows,
                                   align='l' + 'r' * (len(amps) + 2)), '',
             f'![friction]({prefix}{FRICTION_FILES["plot"]})', '']
    return '\n'.join(lines)


# -- air content -------------------------------------------------------------------------------
AIR_FILES = {'data': 'air_content.json', 'plot': 'air_content.png'}
AIR_FRACTIONS = (0.0, 0.001, 0.002, 0.005, 0.01, 0.02)


def run_air(platform, out_dir, args=None):
    """Heave oil-spring mode and the effective modulus over the air fraction."""
    t_start = time.perf_counter()
    out = report.ensure_out_dir(out_dir)
    rows, curves = [], {}
    pressures = np.linspace(0.2e6, platform.actuator.supply_pressure, 60)
    for alpha in AIR_FRACTIONS:
        pf = platform.replace(fluid__air_fraction=alpha)
        hp = hydraulics.pack_hydraulics(pf)
        curves[alpha] = np.array([hydraulics.bulk_modulus(p, hp) for p in pressures])
        plant = Plant(pf)
        x0, u0 = plant.equilibrium()
        p_c0 = float(np.mean(x0[13:19]))
        modes = lin.modes(lin.linearize(plant, x0, u0), lin.pose_weights(plant, x0))
        heave = [m for m in modes if m.kind == 'oil-spring' and m.motion == 'z']
        hand = [m for m in lin.oil_spring_modes(pf, 'exact') if m.motion == 'z']
        rows.append({'air_fraction': alpha, 'p_c0_pa': p_c0,
                     'beta_eff_pa': hydraulics.effective_bulk_modulus(pf, p_c0),
                     'heave_hz_full_plant': heave[0].frequency_hz if heave else None,
                     'heave_damping_full_plant': heave[0].damping if heave else None,
                     'heave_hz_hand_method': hand[0].frequency_hz if hand else None})
    _plot_air(out / AIR_FILES['plot'], pressures, curves, rows, platform)
    base = rows[0]['heave_hz_full_plant']
    summary = {'experiment': 'air-content',
               'method': __doc__.split('* ``air-content``')[1].split('* ``')[0].strip(),
               'rows': rows, 'heave_drop_pct_at_1pct_air': float(
                   100.0 * (1.0 - [r for r in rows if r['air_fraction'] == 0.01][0]
                            ['heave_hz_full_plant'] / base)),
               'files': _summary_files(out, AIR_FILES), 'runtime_s': time.perf_counter() - t_start}
    report.write_json(out / AIR_FILES['data'], summary)
    return summary


def _plot_air(path, pressures, curves, rows, platform):
    fig = report.new_figure((11.0, 4.6))
    ax1, ax2 = fig.subplots(1, 2)
    for alpha, beta in curves.items():
        ax1.plot(pressures / 1e6, beta / 1e9, label=f'air {100 * alpha:g} %')
    ax1.axvline(rows[0]['p_c0_pa'] / 1e6, color='k', ls=':', lw=1, label='P_c0 (home)')
    ax1.set(title=f'effective bulk modulus (oil {platform.actuator.bulk_modulus / 1e9:g} GPa)',
            xlabel='gauge pressure [MPa]', ylabel='beta_eff [GPa]')
    ax1.legend(fontsize=7)
    ax1.grid(True, alpha=0.4)
    a = [100 * r['air_fraction'] for r in rows]
    ax2.plot(a, [r['heave_hz_full_plant'] for r in rows], 'o-', label='linearised full plant')
    ax2.plot(a, [r['heave_hz_hand_method'] for r in rows], 's--',
             label='hand method, beta_eff(P_c0)')
    ax2.set(title='heave oil-spring mode', xlabel='air at atmospheric pressure [% vol]',
            ylabel='[Hz]')
    ax2.legend(fontsize=7)
    ax2.grid(True, alpha=0.4)
    fig.tight_layout()
    report.save_figure(fig, path)


def air_text(summary):
    """Terminal lines of the air-content experiment."""
    lines = ['air content: heave oil-spring mode (full plant / hand method)']
    for r in summary['rows']:
        lines.append(f'  air {100 * r["air_fraction"]:4.1f} %: beta_eff '
                     f'{r["beta_eff_pa"] / 1e9:.3f} GPa, heave {r["heave_hz_full_plant"]:.2f} Hz'
                     f' / {r["heave_hz_hand_method"]:.2f} Hz')
    return '\n'.join(lines)


def air_report(summary, prefix=''):
    """Markdown section of the air-content experiment."""
    rows = [[report.fmt(100 * r['air_fraction'], '.1f'), report.fmt(r['beta_eff_pa'] / 1e9, '.3f'),
             report.fmt(r['heave_hz_full_plant'], '.2f'), report.fmt(r['heave_hz_hand_method'],
                                                                     '.2f'),
             report.fmt(r['heave_damping_full_plant'], '.3f')] for r in summary['rows']]
    lines = ['## Entrained air: the heave mode', '', summary['method'], '',
             report.markdown_table(['air [%]', 'beta_eff(P_c0) [GPa]', 'heave, full plant [Hz]',
                                    'heave, hand method [Hz]', 'heave damping'], rows,
                                   align='rrrrr'), '',
             f'![air]({prefix}{AIR_FILES["plot"]})', '']
    return '\n'.join(lines)


# -- sensor offset -----------------------------------------------------------------------------
SENSOR_FILES = {'data': 'sensor_offset.json', 'plot': 'sensor_offset.png'}
OFFSETS_MPA = (-1.0, -0.5, 0.0, 0.5, 1.0)
CONVERTERS = {'12-bit pressure (20 MPa), 16-bit length (2 m)':
              dict(sensors__pressure_bits=12, sensors__length_bits=16),
              'noise 20 kPa, 5 um rms': dict(sensors__pressure_noise_pa=2e4,
                                             sensors__length_noise_m=5e-6)}


def offset_per_mpa(platform):
    """Closed form of the PF law's static length error per MPa of pressure offset [m/MPa]:
    ``(l_d - L) / beta`` at the home length (eq. 39 at rest: ``l_d - l = (l_d - L) P_c / beta +
    x_null / (K_p A)``; only the measured ``P_c`` carries the offset).
    """
    act, geo = platform.actuator, platform.geometry
    l_home = float(np.mean(leg_lengths(geo, geo.home_pose)))
    return (l_home - act.zero_volume_length(geo.l_min)) / act.bulk_modulus * 1e6


def _rest_error(pf, seconds=0.6):
    """True leg length minus the rest length after ``seconds`` of PF at rest (6,) [m] and the
    jitter (rms of the detrended last 0.2 s) [m].
    """
    plant = Plant(pf)
    law = _pf_law(plant)
    clean = Plant(pf.replace(**{f'sensors__{k}': v for k, v in NO_SENSORS.items()}))
    x0, u0 = clean.equilibrium()
    trim = gm.trim_setpoint(clean, _pf_law(clean), x0, u0)      # the rest of a perfect sensor
    k_total = int(round(seconds / plant.control_period))
    res = run_closed_loop(plant, law, np.tile(trim, (k_total, 1)), x0=x0, u0=u0,
                          record_states=True)
    true = np.array([plant.true_leg_state(x)[:, 0] for x in res.states[-200:]])
    rest = clean.true_leg_state(x0)[:, 0]
    err = true.mean(axis=0) - rest
    jitter = float(np.sqrt(np.mean((true - true.mean(axis=0)) ** 2)))
    return err, jitter, res.t, np.array([plant.true_leg_state(x)[:, 0] for x in res.states]) \
        - rest


NO_SENSORS = {'pressure_offset_pa': (0.0,) * 6, 'length_offset_m': (0.0,) * 6,
              'pressure_noise_pa': 0.0, 'length_noise_m': 0.0, 'pressure_bits': 0,
              'length_bits': 0}


def run_sensor_offset(platform, out_dir, args=None):
    """Static error over the pressure offset, a length offset, and converter jitter."""
    t_start = time.perf_counter()
    out = report.ensure_out_dir(out_dir)
    rows, traces = [], {}
    for mpa in OFFSETS_MPA:
        pf = platform.replace(sensors__pressure_offset_pa=(mpa * 1e6,) * 6)
        err, jitter, t, dev = _rest_error(pf)
        rows.append({'pressure_offset_mpa': mpa, 'mean_error_mm': float(1e3 * err.mean()),
                     'max_abs_leg_spread_mm': float(1e3 * (err.max() - err.min()))})
        traces[f'{mpa:+g} MPa'] = (t, dev[:, 0])
    slope = float(np.polyfit(OFFSETS_MPA, [r['mean_error_mm'] for r in rows], 1)[0])
    closed = 1e3 * offset_per_mpa(platform)
    one = platform.replace(sensors__pressure_offset_pa=(1e6, 0.0, 0.0, 0.0, 0.0, 0.0))
    err_one, _, _, _ = _rest_error(one)
    len_off = platform.replace(sensors__length_offset_m=(1e-4,) * 6)
    err_len, _, _, _ = _rest_error(len_off)
    conv = {}
    for name, fields in CONVERTERS.items():
        _, jitter, t, dev = _rest_error(platform.replace(**fields))
        conv[name] = {'jitter_rms_um': 1e6 * jitter}
        traces[name] = (t, dev[:, 0])
    _plot_sensor(out / SENSOR_FILES['plot'], rows, slope, closed, traces)
    summary = {
        'experiment': 'sensor-offset',
        'method': __doc__.split('* ``sensor-offset``')[1].split('* ``')[0].strip(),
        'rows': rows, 'slope_mm_per_mpa': -slope, 'closed_form_mm_per_mpa': closed,
        'slope_within_5pct': bool(abs(-slope / closed - 1.0) <= 0.05),
        'leg_a_only_1mpa_error_mm': [float(1e3 * e) for e in err_one],
        'length_offset_0_1mm_error_mm': [float(1e3 * e) for e in err_len],
        'converters': conv, 'files': _summary_files(out, SENSOR_FILES),
        'runtime_s': time.perf_counter() - t_start}
    report.write_json(out / SENSOR_FILES['data'], summary)
    return summary


def _plot_sensor(path, rows, slope, closed, traces):
    fig = report.new_figure((11.0, 4.6))
    ax1, ax2 = fig.subplots(1, 2)
    off = np.array([r['pressure_offset_mpa'] for r in rows])
    ax1.plot(off, [r['mean_error_mm'] for r in rows], 'o', label='simulated (mean of 6 legs)')
    ax1.plot(off, -closed * off, '-', label=f'(l_d - L) dP / beta: {closed:.3f} mm/MPa')
    ax1.set(title=f'PF at rest: static length error, slope {-slope:.3f} mm/MPa',
            xlabel='pressure offset on every leg [MPa]', ylabel='l - l_rest [mm]')
    ax1.legend(fontsize=7)
    ax1.grid(True, alpha=0.4)
    for name, (t, d) in traces.items():
        ax2.plot(t, 1e3 * d, lw=1.0, label=name)
    ax2.set(title='leg A true length from rest', xlabel='t [s]', ylabel='l - l_rest [mm]')
    ax2.set_xlim(0.0, 1.45 * t[-1])
    ax2.legend(fontsize=7, loc='center right')
    ax2.grid(True, alpha=0.4)
    fig.tight_layout()
    report.save_figure(fig, path)


def sensor_text(summary):
    """Terminal lines of the sensor-offset experiment."""
    lines = [f'sensor offset: static error {summary["slope_mm_per_mpa"]:.3f} mm per MPa of '
             f'pressure offset (closed form {summary["closed_form_mm_per_mpa"]:.3f})',
             '  a 0.1 mm length offset: error ' + ', '.join(
                 f'{e:.3f}' for e in summary['length_offset_0_1mm_error_mm']) + ' mm']
    for name, c in summary['converters'].items():
        lines.append(f'  {name}: rest jitter {c["jitter_rms_um"]:.2f} um rms')
    return '\n'.join(lines)


def sensor_report(summary, prefix=''):
    """Markdown section of the sensor-offset experiment."""
    rows = [[report.fmt(r['pressure_offset_mpa'], '+.1f'), report.fmt(r['mean_error_mm'], '.3f'),
             report.fmt(r['max_abs_leg_spread_mm'], '.4f')] for r in summary['rows']]
    conv = [[name, report.fmt(c['jitter_rms_um'], '.2f')]
            for name, c in summary['converters'].items()]
    lines = ['## Sensors: pressure offset on the static error, converters on the rest', '',
             summary['method'], '',
             report.markdown_table(['pressure offset [MPa]', 'mean leg error [mm]',
                                    'spread over legs [mm]'], rows, align='rrr'), '',
             f'Slope {summary["slope_mm_per_mpa"]:.3f} mm per MPa; closed form '
             f'{summary["closed_form_mm_per_mpa"]:.3f} mm per MPa. A 1 MPa offset on leg A '
             'alone: ' + ', '.join(f'{e:+.3f}' for e in summary['leg_a_only_1mpa_error_mm'])
             + ' mm (legs A..F). A 0.1 mm length offset on every leg: '
             + ', '.join(f'{e:+.3f}' for e in summary['length_offset_0_1mm_error_mm']) + ' mm.',
             '', report.markdown_table(['converters and noise', 'rest jitter [um rms]'], conv,
                                       align='lr'), '',
             f'![sensors]({prefix}{SENSOR_FILES["plot"]})', '']
    return '\n'.join(lines)


#: (name, help, run, text_summary, report_section) of the four experiments.
EXPERIMENTS = (
    ('supply', 'shared supply (pump, accumulator, relief, line): sag and leg coupling on a fast '
     'heave', run_supply, supply_text, supply_report),
    ('friction', 'seal and joint friction: plain-P limit over amplitude, sway ringing',
     run_friction, friction_text, friction_report),
    ('air-content', 'entrained air: effective bulk modulus and the heave mode', run_air,
     air_text, air_report),
    ('sensor-offset', 'pressure-sensor offset on the static error; converter jitter',
     run_sensor_offset, sensor_text, sensor_report),
)
