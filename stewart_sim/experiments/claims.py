# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The paper's claims against the measured numbers, from the experiments' summaries.

:func:`claims_table` turns the summaries of ``stewart experiment all`` into one list of rows
``{id, claim, setting, paper, measured, holds, figure, why}`` for ``summary.json`` and the report.
Each row reads numbers the experiments measured; nothing here computes physics. ``why`` is one
sentence wherever ``holds`` is False (why the claim fails in the model), else ``None``.
"""


#: The why of a failing row that docs/preset.md 7.4 does not explain (another preset).
UNEXPLAINED = ("this preset fails it where the default does not; the experiment's section has "
               'the numbers')
#: Why a claim fails where it does in the model: one sentence per row id (docs/preset.md 7.4).
#: Shown only when the row's ``holds`` is False.
WHY = {
    'leg-dynamics': ('the six 15 kg legs weigh 64 % of the 140 kg platform, so their inertia '
                     "alone is above 10 % of the worst leg's force in this 1 g, 2 Hz test, "
                     'with the rod side derived from the geometry (3.4 kg)'),
    'gain-ratio-nominal': ("the 2 um local test runs inside the valve's null, where both lands "
                           'meter (2.04x the flow gain over the +/-0.6 um lap), so both limits '
                           "drop to about half the analysis' margins while their ratio stays "
                           "in the paper's 4-5"),
    'gain-ratio-critically_lapped': ('with U = 0 the datasheet leakage (K_c = 2 C_l) damps the '
                                     'plain-P loop, so its margin at K_v = 40 ends just above '
                                     'the 2 the row asks (the analysis gives 1.9)'),
    'bandwidth-heave-u0': ('a critically lapped valve gives the loop the outside-lap flow gain, '
                           'with which the linear analysis itself has 8.86 Hz at K_v = 40, 1 % '
                           "below the paper's 9 Hz"),
    'x-sine': ("the revised null (0.6 um lap plus leakage) no longer adds the 5 um underlap's "
               'doubled flow gain where the spool reverses, so the error exceeds the 8 mm '
               'done-when (7.65 mm with the old lap)'),
}


def _zeta(z):
    return 'no ringing' if z is None else f'{z:.3f}'


def _hz(f):
    return '> 40 Hz' if f is None else f'{f:.2f} Hz'


def _pct(x):
    return f'{100.0 * x:.1f} %'


def _get(summary, *keys, default=None):
    for key in keys:
        if not isinstance(summary, dict) or key not in summary:
            return default
        summary = summary[key]
    return summary


def _leg_dynamics(s):
    sh = s['shares']
    return [dict(
        id='leg-dynamics', claim='leg dynamics are under 10 % of the leg forces (Figure 4)',
        setting='y_ddot = g from home with a 10 deg, 2 Hz pitch sine; eq. 13 against eq. 14',
        paper='< 10 %',
        measured=(f'{_pct(sh["leg_dynamics"]["max"])} worst leg ({sh["leg_dynamics"]["max_leg"]}),'
                  f' {_pct(sh["leg_dynamics"]["global"])} over all legs; inertial part alone '
                  f'{_pct(sh["leg_inertia"]["max"])} / {_pct(sh["leg_inertia"]["global"])}'),
        holds=bool(s['claim']['holds']), figure='leg_dynamics/leg_dynamics.png')]


def _identify(s):
    h = s['heave']
    err = h['errors_pct']
    checks = h['checks']
    return [dict(
        id='identify', claim='the linearised actuator model fits identified responses '
        '(Figures 6, 7)', setting='60 s of low-pass noise on all six valves (heave), H1 estimator',
        paper='good fit and coherence',
        measured=(f'omega_e {err["omega_e"]:+.2f} %, omega_h {err["omega_h"]:+.2f} %, xi_h '
                  f'{err["xi_h"]:+.2f} % (model with K_c; {err["xi_h_vs_eq31"]:+.1f} % against '
                  'eq. 31 friction-only xi_h); coherence > 0.9 from 1 to 40 Hz: '
                  f'{"yes" if checks["coherence_above_0_9"] else "no"}'),
        holds=bool(checks['passed']), figure='identify/identify_cylinder.png')]


def _modes(s):
    rows = {r['motion']: r for r in s['oil_spring_table']}
    z = rows['z']
    return [dict(
        id='modes', claim='heave oil-spring mode 39.3 Hz (docs/preset.md 4.2)',
        setting='linearised full plant at home, legs as two bodies each',
        paper='39.3 Hz (hand method)',
        measured=(f'{z["full_plant_exact_hz"]:.2f} Hz full plant; hand method '
                  f'{z["parameters_method_hz"]:.2f} Hz; sway '
                  f'{rows["x"]["full_plant_exact_hz"]:.2f} Hz (hand '
                  f'{rows["x"]["parameters_method_hz"]:.2f})'),
        holds=bool(abs(z['full_plant_exact_hz'] / 39.3 - 1.0) <= 0.05),
        figure='modes/modes.md')]


def _gain_margin(s):
    c = s['claims']
    out = []
    for valve, label in (('nominal', 'preset valve'),
                         ('critically_lapped', 'critically lapped valve, U = 0')):
        loc = c.get(f'single_leg/{valve}/local')
        if loc is None:
            continue
        out.append(dict(
            id=f'gain-ratio-{valve}', claim='pressure feedback allows 4-5x the gain of plain P '
            '(single cylinder)', setting=f'nonlinear single leg, {label}, local stability',
            paper='4 to 5 (analysis 4.74)',
            measured=(f'ratio {loc["ratio"]:.2f}; margins at K_v = 40: P {loc["margin_p"]:.2f}, '
                      f'PF {loc["margin_pf"]:.2f} (analysis 1.9 / 8.8)'),
            holds=bool(loc['ratio_between_4_and_5'] and loc['margin_p_under_2']
                       and loc['margin_pf_over_5']),
            figure='gain_margin/gain_margin_limits.png'))
    plat = c.get('platform/nominal/local')
    if plat is not None:
        out.append(dict(
            id='gain-ratio-platform',
            claim='(beyond the paper) six leg loops on the whole platform',
            setting='nonlinear 6-DOF plant, preset valve, local stability',
            paper='not studied; analysis: sway limits P to ~14 1/s, ratio ~25',
            measured=(f'P {plat["kv_max_p"]:.1f} 1/s, PF {plat["kv_max_pf"]:.0f} 1/s, ratio '
                      f'{plat["ratio"]:.1f}'),
            holds=None, figure='gain_margin/gain_margin_limits.png'))
    return out


def _bandwidth(s):
    c, cases = s['claims'], s['cases']
    hv, rider = cases['heave_pf'], cases['heave_pf_rider']
    out = [dict(
        id='bandwidth-heave', claim='9 Hz vertical small-motion bandwidth at 140 kg',
        setting='whole platform, PF at K_v = 40, 1 mm stepped sines; and with an 80 kg rider',
        paper='9 Hz',
        measured=(f'{hv["f_3db_hz"]:.2f} Hz, peak {hv["peak_db"]:+.1f} dB; rider '
                  + (f'{rider["f_3db_hz"]:.2f} Hz' if rider['f_3db_hz'] else '> 40 Hz')
                  + f', peak {rider["peak_db"]:+.1f} dB'),
        holds=bool(c['pf_heave_at_least_9hz_no_peak_over_3db']
                   and c['pf_heave_rider_at_least_9hz_no_peak_over_3db']),
        figure='bandwidth/bandwidth_platform.png')]
    u0 = cases.get('heave_pf_u0')
    if u0 is not None:
        out.append(dict(
            id='bandwidth-heave-u0', claim='9 Hz vertical bandwidth (critically lapped valve)',
            setting="as above with U = 0 (the linear analysis' valve)", paper='9 Hz (analysis '
            '8.86 Hz)', measured=f'{u0["f_3db_hz"]:.3f} Hz, peak {u0["peak_db"]:+.1f} dB',
            holds=bool(c['pf_heave_u0_at_least_9hz_no_peak_over_3db']),
            figure='bandwidth/bandwidth_platform_u0.png'))
    sweep = s.get('amplitude_sweep', {}).get('rows', [])
    curve = ', '.join(f'{_hz(r["f_3db_hz"])} at {1e3 * r["amplitude_m"]:g} mm' for r in sweep)
    out.append(dict(
        id='bandwidth-single-leg', claim='PF bandwidth of the single cylinder at K_v = 40',
        setting='nonlinear single leg, 1 mm; preset valve and U = 0; the preset valve over '
                'amplitude', paper='analysis 8.87 Hz',
        measured=(f'{c["single_leg_pf_bandwidth_hz"]:.2f} Hz (preset valve), '
                  f'{c["single_leg_pf_u0_bandwidth_hz"]:.2f} Hz (U = 0); over amplitude: '
                  f'{curve}'),
        holds=bool(c['single_leg_pf_u0_within_5pct_of_8_87']),
        figure='bandwidth/bandwidth_single_leg.png'))
    out.append(dict(
        id='p-unstable', claim='plain P at the same gain (K_v = 40) is unstable on the platform',
        setting='whole platform, 2 um perturbation', paper='(analysis: unstable)',
        measured='unstable' if c['p_at_kv_40_platform_unstable'] else 'stable',
        holds=bool(c['p_at_kv_40_platform_unstable']),
        figure='bandwidth/bandwidth_p40_unstable.png'))
    x = cases['x_pf']
    out.append(dict(
        id='sway-peak', claim='(beyond the paper) horizontal response shows the sway mode',
        setting='whole platform, x, PF at K_v = 40', paper='analysis: about +11 dB near 17.7 Hz',
        measured=f'peak {x["peak_db"]:+.1f} dB at {x["f_peak_hz"]:.1f} Hz',
        holds=bool(c['x_shows_sway_peak']), figure='bandwidth/bandwidth_platform.png'))
    return out


def _x_sine(s):
    d = s['done_when']
    return [dict(
        id='x-sine', claim='tracking of a 1 Hz, 0.05 m sinusoid along x (Figures 8, 9)',
        setting='whole platform, PF at K_v = 40', paper='tracks (figures); analysis 7.8 mm lag',
        measured=(f'x error amplitude {1e3 * d["pf_x_error_amplitude_m"]:.2f} mm (limit 8 mm); '
                  f'static offset of the absolute-P_c form '
                  f'{1e3 * min(d["pf_mean_leg_offset_m"]):.2f} mm'),
        holds=bool(d['pf_x_error_amplitude_ok']), figure='x_sine/x_sine_cartesian.png'), dict(
        id='model-based', claim='(beyond the paper) model-based law removes the static offset',
        setting='whole platform, x-sine, P_c,ff from inverse dynamics', paper='-',
        measured=(f'largest abs(mean leg error) '
                  f'{1e3 * d["model_based_kff0_max_abs_mean_leg_error_m"]:.3f} mm (limit 0.1)'),
        holds=bool(d['model_based_mean_ok']), figure='x_sine/x_sine_legs.png')]


def _supply(s):
    h = s['heave']
    acc, bare = h['shared, 1 L accumulator'], h['shared, no accumulator']
    return [dict(
        id='supply-sag', claim='(beyond the paper) a shared supply sags on a fast heave',
        setting='whole platform, PF at K_v = 40, 2 Hz 20 mm heave; pump 36 L/min',
        paper='not studied (the paper assumes a constant P_s)',
        measured=(f'sag {acc["sag_pct"]:.1f} % of P_s with a 1 L accumulator, '
                  f'{bare["sag_pct"]:.1f} % without (leg force -{bare["force_drop_n"]:.0f} N); '
                  f'z error amplitude {h["constant P_s"]["z_err_amplitude_mm"]:.2f} / '
                  f'{acc["z_err_amplitude_mm"]:.2f} / {bare["z_err_amplitude_mm"]:.2f} mm'),
        holds=None, figure='supply/supply.png')]


def _friction(s):
    c = s['cases']
    pre, seal = c['viscous B = 2000 (preset)'], c['seal + joint friction']
    amps = list(pre['p_limit_kv'])
    return [dict(
        id='friction-p-limit', claim='(beyond the paper) the plain-P limit rests on the friction '
        'model', setting=f'whole platform, plain P, perturbations {" and ".join(amps)}',
        paper='not studied (the preset chose a viscous B = 2000 N s/m)',
        measured=(f'K_v limit {pre["p_limit_kv"][amps[0]]:.1f} 1/s with B alone; seal + joint '
                  f'friction {seal["p_limit_kv"][amps[0]]:.1f} / '
                  f'{seal["p_limit_kv"][amps[-1]]:.1f} 1/s ({amps[0]} / {amps[-1]}); '
                  f'sway damping ratio {_zeta(pre["sway_damping_ratio"])} -> '
                  f'{_zeta(seal["sway_damping_ratio"])}'),
        holds=None, figure='friction/friction.png')]


def _air(s):
    rows = {r['air_fraction']: r for r in s['rows']}
    return [dict(
        id='air-heave', claim='(beyond the paper) entrained air lowers the heave mode',
        setting='linearised full plant at home, air at atmospheric pressure',
        paper='not studied (the preset takes an effective beta)',
        measured=(f'heave {rows[0.0]["heave_hz_full_plant"]:.2f} Hz without air, '
                  f'{rows[0.01]["heave_hz_full_plant"]:.2f} Hz at 1 %, '
                  f'{rows[0.02]["heave_hz_full_plant"]:.2f} Hz at 2 %'),
        holds=None, figure='air_content/air_content.png')]


def _sensor(s):
    return [dict(
        id='sensor-offset', claim='a pressure-sensor offset becomes a static length error under '
        'pressure feedback, (l_d - L) / beta per Pa',
        setting='whole platform at rest, PF at K_v = 40, -1 to +1 MPa on every leg',
        paper=f'audit arithmetic: {s["closed_form_mm_per_mpa"]:.2f} mm per MPa',
        measured=f'{s["slope_mm_per_mpa"]:.3f} mm per MPa',
        holds=bool(s['slope_within_5pct']), figure='sensor_offset/sensor_offset.png')]


EXTRACTORS = {'leg-dynamics': _leg_dynamics, 'identify': _identify, 'modes': _modes,
              'gain-margin': _gain_margin, 'bandwidth': _bandwidth, 'x-sine': _x_sine,
              'supply': _supply, 'friction': _friction, 'air-content': _air,
              'sensor-offset': _sensor}


def claims_table(summaries):
    """Rows of claims for every experiment summary present (see the module docstring)."""
    rows = []
    for name, summary in summaries.items():
        extract = EXTRACTORS.get(name)
        if extract is not None and summary:
            rows.extend(extract(summary))
    for row in rows:
        row.setdefault('why', None)
        if row['holds'] is False and not row['why']:
            row['why'] = WHY.get(row['id'], UNEXPLAINED)
    return rows


def markdown(rows):
    """The claims as a markdown table with links to the figures."""
    head = '| claim | setting | paper | measured | holds | figure |\n|---|---|---|---|:---:|---|'
    lines = [head]
    for r in rows:
        holds = '-' if r['holds'] is None else ('yes' if r['holds'] else '**no**')
        if r['holds'] is False and r.get('why'):
            holds += f': {r["why"]}'
        lines.append(f'| {r["claim"]} | {r["setting"]} | {r["paper"]} | {r["measured"]} | '
                     f'{holds} | [{r["figure"].split("/")[-1]}]({r["figure"]}) |')
    return '\n'.join(lines)
