# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Robustness maps of the paper's pressure-feedback law (eq. 39) on the platform, by sweeps.

The paper leaves open how robust pressure feedback is to errors in its parameters and
measurements. This experiment runs sweeps (:mod:`stewart_sim.sweep`, on all local cores; each
sweep's table, report and figures in its own directory, resumable) and checks them against the
linear analysis where it applies:

* **stability limit** (probe ``kv_limit``: the largest K_v whose equilibrium is small-signal
  stable, bisected on the nonlinear plant) against the bulk-modulus mismatch ``beta_law /
  beta``, for a critically lapped valve and the preset's valve; the analysis is the
  smallest ``K_v,max`` over the oil-spring modes with ``g_p = beta / beta_law``
  (:func:`stewart_sim.sweep.platform_kv_limit`; inside the lap with its doubled flow gain). The
  audit's claim: with a critically lapped valve, ``beta_law`` about 30 % high makes the sway
  modes unstable at K_v = 40 1/s, an underestimate is benign (checked as: the limit stays above
  twice the preset's K_v for every ``beta_law / beta <= 1`` of the grid);
* **tracking** (probe ``x_sine``, the paper's 1 Hz, 0.05 m sine along x at K_v = 40) against the
  mismatch, a pressure-sensor offset, pressure-sensor noise and the payload: the x error
  amplitude (predicted: the first-order velocity lag ``a w / sqrt(w^2 + K_v^2)``, the same for
  all) and the static offset, the mean leg error ``l_d - l``, predicted by eq. 39 at rest:
  ``(l_d - L) (P_c0 + dP) / beta_law`` with the holding pressures ``P_c0`` at home (with the
  payload) and the sensor offset ``dP``.

JSON ``robustness.json`` (keys ``sweeps``, ``stability``, ``tracking``, ``claims``, ``files``);
plots ``robustness_stability.png``, ``robustness_tracking.png``; each sweep under ``sweeps/NAME/``
(run again on the same directory, a sweep of the same spec and preset resumes; one of another is
replaced, as the experiments replace their files).
"""

import time
from pathlib import Path

import numpy as np

from stewart_platform.hydraulics import holding_pressures
from stewart_platform.kinematics import leg_lengths
from stewart_sim import report, sweep, sweep_report
from stewart_sim.experiments.x_sine import velocity_lag_error

NAME = 'robustness'
HELP = ("robustness maps of the paper's law: stability limit and x-sine tracking against bulk "
        'modulus mismatch, pressure-sensor offset and noise, payload')
FILES = {'data': 'robustness.json', 'stability_plot': 'robustness_stability.png',
         'tracking_plot': 'robustness_tracking.png'}
RATIOS = (0.6, 1.0, 1.15, 1.25, 1.3, 1.4)
KV = 40.0
#: The x-sine of the tracking sweeps: 3 s, statistics over the two periods after 1 s.
X_SINE = {'x_sine_duration_s': 3.0}
SPECS = {
    'kv_limit_u0': {'description': 'largest stable K_v against beta_law / beta, U = 0',
                    'probes': ['kv_limit'], 'fixed': {'valve.underlap_m': 0.0},
                    'grid': {'law.bulk_modulus_ratio': list(RATIOS)},
                    'options': {'kv_resolution': 0.05}},
    'kv_limit_nominal': {'description': 'largest K_v stable against beta_law / beta, preset valve',
                         'probes': ['kv_limit'],
                         'grid': {'law.bulk_modulus_ratio': list(RATIOS)},
                         'options': {'kv_resolution': 0.05}},
    'mismatch': {'probes': ['stability', 'x_sine'], 'fixed': {'law.kv_per_s': KV},
                 'grid': {'law.bulk_modulus_ratio': [0.6, 0.8, 1.0, 1.2, 1.4]},
                 'options': X_SINE},
    'pressure_offset': {'probes': ['x_sine'], 'fixed': {'law.kv_per_s': KV},
                        'grid': {'sensor.pressure_offset_pa': [-4e5, 0.0, 4e5]},
                        'options': X_SINE},
    'pressure_noise': {'probes': ['x_sine'], 'fixed': {'law.kv_per_s': KV},
                       'grid': {'sensor.pressure_noise_pa': [0.0, 3e4, 1e5]}, 'options': X_SINE},
    'payload': {'probes': ['stability', 'x_sine'], 'fixed': {'law.kv_per_s': KV},
                'grid': {'payload_kg': [0.0, 60.0, 120.0]}, 'options': X_SINE},
}
TRACKING = ('mismatch', 'pressure_offset', 'pressure_noise', 'payload')
FIELD = {'mismatch': 'law.bulk_modulus_ratio', 'pressure_offset': 'sensor.pressure_offset_pa',
         'pressure_noise': 'sensor.pressure_noise_pa', 'payload': 'payload_kg'}
XLABEL = {'mismatch': 'beta_law / beta', 'pressure_offset': 'pressure-sensor offset [MPa]',
          'pressure_noise': 'pressure-sensor noise, std [kPa]', 'payload': 'payload [kg]'}
XSCALE = {'mismatch': 1.0, 'pressure_offset': 1e-6, 'pressure_noise': 1e-3, 'payload': 1.0}


def static_offset_prediction(platform, point):
    """Eq. 39 at rest, ``mean_i (l_i - L) (P_c0,i + dP) / beta_law + dl`` [m] at home."""
    act, geo = platform.actuator, platform.geometry
    lever = leg_lengths(geo, geo.home_pose) - act.zero_volume_length(geo.l_min)
    p0 = holding_pressures(platform, legs='exact', payload_mass=point.get('payload_kg', 0.0))
    beta_law = act.bulk_modulus * point.get('law.bulk_modulus_ratio', 1.0)
    dp = point.get('sensor.pressure_offset_pa', 0.0)
    return float(np.mean(lever * (p0 + dp) / beta_law)) + point.get('sensor.length_offset_m', 0.0)


def run(platform, out_dir, args=None):
    """Run the sweeps, check them against the analysis, write the JSON and the plots."""
    t0 = time.perf_counter()
    out = report.ensure_out_dir(out_dir)
    tables, results = {}, {}
    for name, doc in SPECS.items():
        spec = sweep.validate_spec(dict(doc, name=name), name)
        d = Path(out) / 'sweeps' / name
        try:
            sweep.prepare_out_dir(d, spec, platform)
        except sweep.SpecError:
            sweep.release(d)
            sweep.clear(d)     # this experiment's own sweep of another spec or preset
        results[name] = sweep.execute(spec, d, base=platform)
        sweep_report.write_report(d, spec)
        tables[name] = (spec, sweep.read_results(d / sweep.FILES['results']))
    stability = {}
    for name, valve in (('kv_limit_u0', 0.0), ('kv_limit_nominal', None)):
        pl = platform if valve is None else platform.replace(valve__underlap_m=valve)
        df = tables[name][1]
        stability[name] = [{'ratio': float(r['law.bulk_modulus_ratio']),
                            'kv_limit_per_s': float(r['kv_limit_per_s']),
                            'analysis_per_s': sweep.platform_kv_limit(
                                pl, float(r['law.bulk_modulus_ratio']))}
                           for _, r in df.iterrows()]
    kv_pred = float(velocity_lag_error(0.05, 1.0, KV))
    tracking = {}
    for name in TRACKING:
        df = tables[name][1]
        rows = []
        for _, r in df.iterrows():
            pt = {FIELD[name]: float(r[FIELD[name]])}
            rows.append({'value': pt[FIELD[name]],
                         'x_error_amplitude_m': float(r['x_error_amplitude_m']),
                         'static_offset_m': float(r['static_offset_m']),
                         'static_offset_predicted_m': static_offset_prediction(platform, pt),
                         'stable': None if 'stable' not in r else str(r['stable']) == 'True'})
        tracking[name] = rows
    u0 = {r['ratio']: r for r in stability['kv_limit_u0']}
    rel = [abs(r['kv_limit_per_s'] / r['analysis_per_s'] - 1.0)
           for rows in stability.values() for r in rows]
    off = [abs(r['static_offset_m'] / r['static_offset_predicted_m'] - 1.0)
           for name in ('mismatch', 'pressure_offset', 'payload') for r in tracking[name]]
    claims = {
        'audit_u0_beta_30pct_high_unstable_at_kv_40': bool(u0[1.3]['kv_limit_per_s'] < KV),
        'audit_u0_underestimate_benign': bool(min(u0[r]['kv_limit_per_s'] for r in RATIOS
                                                  if r <= 1.0) > 2.0 * KV),
        'kv_limit_u0_ratio_1_3_per_s': u0[1.3]['kv_limit_per_s'],
        'kv_limit_within_10pct_of_analysis': bool(max(rel) <= 0.10),
        'kv_limit_max_rel_difference': float(max(rel)),
        'static_offset_within_5pct_of_eq_39': bool(max(off) <= 0.05),
        'static_offset_max_rel_difference': float(max(off)),
        'x_error_amplitude_predicted_m': kv_pred,
    }
    _plot_stability(out / FILES['stability_plot'], stability)
    _plot_tracking(out / FILES['tracking_plot'], tracking, kv_pred)
    summary = {'experiment': NAME, 'kv': KV, 'sweeps': results, 'stability': stability,
               'tracking': tracking, 'claims': claims, 'files': dict(FILES),
               'runtime_s': time.perf_counter() - t0}
    report.write_json(Path(out) / FILES['data'], summary)
    return report.json_safe(summary)


def _plot_stability(path, stability):
    fig = report.new_figure((9.0, 5.5))
    ax = fig.add_subplot(1, 1, 1)
    labels = {'kv_limit_u0': 'critically lapped (U = 0)',
              'kv_limit_nominal': "the preset's valve (analysis inside the lap)"}
    for i, (name, rows) in enumerate(stability.items()):
        c = f'C{i}'
        r = np.array([row['ratio'] for row in rows])
        ax.semilogy(r, [row['kv_limit_per_s'] for row in rows], 'o', color=c, ms=6,
                    label=f'{labels[name]}: nonlinear plant')
        ax.semilogy(r, [row['analysis_per_s'] for row in rows], '--', color=c, lw=1.0,
                    label='linear analysis (lowest oil-spring mode)')
    ax.axhline(KV, color='k', lw=0.8, ls=':', label='K_v = 40 1/s (preset)')
    ax.set_xlabel('bulk modulus the law assumes / true bulk modulus')
    ax.set_ylabel('largest stable K_v [1/s]')
    ax.set_title('Pressure feedback on the platform: an overestimated bulk modulus under-'
                 'compensates the oil column', fontsize=9)
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    report.save_figure(fig, path)


def _plot_tracking(path, tracking, kv_pred):
    fig = report.new_figure((14.0, 6.5))
    for j, name in enumerate(TRACKING):
        rows = tracking[name]
        x = np.array([r['value'] for r in rows]) * XSCALE[name]
        ax = fig.add_subplot(2, 4, j + 1)
        ax.plot(x, [1e3 * r['x_error_amplitude_m'] for r in rows], 'o-', ms=4, label='measured')
        ax.axhline(1e3 * kv_pred, color='k', ls='--', lw=0.8, label='velocity-lag prediction')
        ax.set_ylim(0.0, 12.0)
        ax.set_ylabel('x error amplitude [mm]' if j == 0 else '')
        ax.set_title(XLABEL[name], fontsize=9)
        ax.grid(True, alpha=0.3)
        if j == 0:
            ax.legend(fontsize=7)
        ax = fig.add_subplot(2, 4, 5 + j)
        ax.plot(x, [1e3 * r['static_offset_m'] for r in rows], 'o-', ms=4, label='measured')
        if name != 'pressure_noise':
            ax.plot(x, [1e3 * r['static_offset_predicted_m'] for r in rows], 'k--', lw=0.8,
                    label='eq. 39 at rest')
        ax.ticklabel_format(axis='y', useOffset=False)
        if name == 'pressure_noise':
            mid = 1e3 * float(np.mean([r['static_offset_m'] for r in rows]))
            ax.set_ylim(mid - 0.2, mid + 0.2)          # noise leaves the mean alone
        ax.set_ylabel('static offset, mean l_d - l [mm]' if j == 0 else '')
        ax.set_xlabel(XLABEL[name])
        ax.grid(True, alpha=0.3)
        if j == 0:
            ax.legend(fontsize=7)
    fig.suptitle('x-sine (1 Hz, 0.05 m, K_v = 40 1/s, nominal valve) under parameter and sensor '
                 'errors', fontsize=10)
    fig.tight_layout()
    report.save_figure(fig, path)


def text_summary(summary):
    """A few lines for the terminal."""
    c = summary['claims']
    lines = ['robustness: largest stable K_v [1/s] against beta_law / beta (measured | analysis)']
    for name, rows in summary['stability'].items():
        lines.append(f'  {name:17s} ' + '  '.join(
            f'{r["ratio"]:g}: {r["kv_limit_per_s"]:.0f}|{r["analysis_per_s"]:.0f}' for r in rows))
    lines.append(f'  U = 0, 1.3 x: K_v,max {c["kv_limit_u0_ratio_1_3_per_s"]:.1f} 1/s '
                 f'({"below" if c["audit_u0_beta_30pct_high_unstable_at_kv_40"] else "above"} '
                 f'40); static offset within {100 * c["static_offset_max_rel_difference"]:.1f} % '
                 'of eq. 39')
    return '\n'.join(lines)


def report_section(summary, prefix=''):
    """Markdown section for a report."""
    rows = []
    for name, table in summary['stability'].items():
        for r in table:
            rows.append([name, f'{r["ratio"]:g}', report.fmt(r['kv_limit_per_s'], '.1f'),
                         report.fmt(r['analysis_per_s'], '.1f')])
    lines = ["## Robustness of the paper's law", '',
             'Sweeps of the platform under pressure feedback (stewart sweep; beyond the paper).',
             '',
             report.markdown_table(['sweep', 'beta_law / beta', 'K_v,max measured [1/s]',
                                    'analysis [1/s]'], rows, align='lrrr'), '',
             f'![stability]({prefix}{FILES["stability_plot"]})', '',
             f'![tracking]({prefix}{FILES["tracking_plot"]})', '']
    return '\n'.join(lines)
