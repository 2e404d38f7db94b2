# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The linear modes of the platform at home: the six "oil-spring" modes, two ways.

* **(a) Full plant.** The nonlinear plant (:class:`stewart_sim.plant.Plant`) linearised about its
  static equilibrium at home (:func:`stewart_sim.linearize.linearize`, 30 tangent states), for
  each leg model (``'exact'`` is the plant's default; ``'paper'`` and ``'none'`` for comparison).
  Its 30 eigenvalues are six oil-spring pairs (platform and legs against the oil columns), six
  valve pairs (70 Hz, driven by the command only, so they do not couple back) and six slow real
  leg-drift modes (the legs creep through the valves' leakage ``K_c`` against the small
  geometric stiffness of the hanging platform's weight).
* **(b) The hand method of docs/preset.md section 4.2**: ``K = k_h J^T J`` with ``k_h = beta A^2 /
  V_0`` against the platform's mass matrix plus ``m_rod J^T J``, proportional damping
  ``C = B J^T J`` (:func:`stewart_sim.linearize.oil_spring_modes`); it reproduces the table of
  docs/preset.md (17.7, 17.7, 27.5, 34.3, 34.3, 39.3 Hz). The same stiffness against the plant's
  ``'exact'`` mass matrix separates the two causes of the difference from (a): the legs' rotational
  inertia (mass matrix) and the valve's flow-pressure coupling (damping and a small stiffening).

Files: ``modes.md`` (tables and the explanation), ``modes.json`` (also returned).
"""

import math
from pathlib import Path

import numpy as np

from stewart_platform import hydraulics
from stewart_platform.errors import InputError
from stewart_sim import linearize as lin
from stewart_sim import report
from stewart_sim.plant import Plant

NAME = 'modes'
HELP = 'linear modes at home: full-plant linearisation vs the K = k_h J^T J hand method'
#: docs/preset.md section 4.2, the six oil-spring modes [Hz] (its table, 3 significant digits).
REFERENCE_HZ = (17.7, 17.7, 27.5, 34.3, 34.3, 39.3)
LEG_MODELS = ('exact', 'paper', 'none')
DEFAULTS = {'payload_mass_kg': 0.0, 'eps': 1e-6}
_OPTION_HELP = {'payload_mass_kg': 'extra mass at the platform CoM [kg]',
                'eps': 'relative finite-difference step of the linearisation'}
FILES = {'data': 'modes.json', 'table': 'modes.md'}


def add_arguments(parser):
    """Add this experiment's options (``--payload-mass-kg``, ``--eps``) to a parser."""
    for key, default in DEFAULTS.items():
        parser.add_argument('--' + key.replace('_', '-'), dest=key, type=float, default=None,
                            metavar='V', help=f'{_OPTION_HELP[key]} (default {default:g})')


def options_from(args):
    """Options from an argparse namespace or dict; missing or ``None`` take :data:`DEFAULTS`."""
    opts = {}
    for key, default in DEFAULTS.items():
        value = (args.get(key) if isinstance(args, dict) else getattr(args, key, None)) \
            if args is not None else None
        opts[key] = float(default if value is None else value)
    if not (math.isfinite(opts['payload_mass_kg']) and 0.0 <= opts['payload_mass_kg'] <= 1e4):
        raise InputError(f'payload_mass_kg = {opts["payload_mass_kg"]!r} must be in [0, 1e4] kg')
    if not (math.isfinite(opts['eps']) and 0.0 < opts['eps'] < 1e-2):
        raise InputError(f'eps = {opts["eps"]!r} must be in (0, 1e-2)')
    return opts


def _mode_dict(m):
    return {'frequency_hz': m.frequency_hz, 'damping': m.damping, 'motion': m.motion,
            'kind': m.kind, 'eigenvalue': [m.eigenvalue.real, m.eigenvalue.imag],
            'motion_shares': m.motion_shares, 'participation': m.participation}


def full_plant_modes(platform, legs='exact', payload_mass=0.0, eps=1e-6):
    """All 30 modes of the linearised plant at its home equilibrium (list of :class:`Mode`)."""
    plant = Plant(platform, legs=legs, payload_mass=payload_mass)
    x0, u0 = plant.equilibrium()
    ss = lin.linearize(plant, x0, u0, eps=eps)
    return lin.modes(ss, lin.pose_weights(plant, x0))


def run(platform, out_dir, args=None):
    """Compute the modes, write ``modes.md`` and ``modes.json`` into ``out_dir``.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param out_dir: output directory (created if needed).
    :param args: argparse namespace or dict with the options of :func:`add_arguments`, or ``None``.
    :returns: the summary dict, as written to ``modes.json``.
    """
    opts = options_from(args)
    out = report.ensure_out_dir(out_dir)
    payload = opts['payload_mass_kg']
    plant = Plant(platform, legs='exact', payload_mass=payload)
    try:
        x0, _ = plant.equilibrium()
    except InputError:
        raise InputError(f'payload_mass_kg = {payload:g} kg: the legs cannot hold the platform '
                         'and the payload at home within the supply pressure') from None
    full = {legs: full_plant_modes(platform, legs, payload, opts['eps']) for legs in LEG_MODELS}
    oil = {legs: [m for m in full[legs] if m.kind == 'oil-spring'] for legs in LEG_MODELS}
    hand = lin.oil_spring_modes(platform, 'parameters', payload_mass=payload)
    hand_exact = lin.oil_spring_modes(platform, 'exact', payload_mass=payload)
    masses = {legs: lin.heave_modal_mass(platform, legs, payload_mass=payload)
              for legs in LEG_MODELS}
    act, geo = platform.actuator, platform.geometry
    l_home = float(np.mean(plant.leg_outputs(x0)[0]))
    k_h = hydraulics.oil_stiffness(platform, l_home)
    volume = hydraulics.oil_volume(platform, l_home)
    k_c = hydraulics.operating_point(platform, float(np.mean(x0[13:19]))).k_c
    stiffening = math.sqrt(1.0 + k_c * act.viscous_friction / act.bore_area ** 2)

    rows = []
    for k in range(6):
        rows.append({
            'motion': oil['exact'][k].motion,
            'reference_hz': REFERENCE_HZ[k] if payload == 0.0 else None,
            'parameters_method_hz': hand[k].frequency_hz,
            'parameters_method_motion': hand[k].motion,
            'parameters_method_damping': hand[k].damping,
            'exact_mass_stiffness_hz': hand_exact[k].frequency_hz,
            'exact_mass_stiffness_damping': hand_exact[k].damping,
            'full_plant_exact_hz': oil['exact'][k].frequency_hz,
            'full_plant_exact_damping': oil['exact'][k].damping,
            'full_plant_paper_hz': oil['paper'][k].frequency_hz,
            'full_plant_none_hz': oil['none'][k].frequency_hz,
            'parameters_vs_reference_pct': (100.0 * (hand[k].frequency_hz / REFERENCE_HZ[k] - 1)
                                            if payload == 0.0 else None),
            'full_exact_vs_parameters_pct': 100.0 * (oil['exact'][k].frequency_hz
                                                     / hand[k].frequency_hz - 1.0),
            'leg_inertia_effect_pct': 100.0 * (hand_exact[k].frequency_hz
                                               / hand[k].frequency_hz - 1.0),
            'coupling_effect_pct': 100.0 * (oil['exact'][k].frequency_hz
                                            / hand_exact[k].frequency_hz - 1.0),
        })
    def by_motion(motion, index):
        return next((r for r in rows if r['motion'] == motion), rows[index])

    heave, lateral, yaw, tilt = (by_motion('z', 5), by_motion('x', 0), by_motion('yaw', 2),
                                 by_motion('roll', 3))
    xi_kc = (k_c / (2.0 * act.bore_area)
             * math.sqrt(act.bulk_modulus * masses['exact']['modal'] / volume))
    hand_hz = ', '.join(f'{r["parameters_method_hz"]:.1f}' for r in rows)
    explanation = [
        f'(b) reproduces docs/preset.md: {hand_hz} Hz (k_h = {k_h:.4g} N/m, V_0 = {volume:.4g} '
        'm^3).',
        "Leg rotational inertia: with legs='exact' the cylinder and the rod also rotate about "
        'their joints as the platform moves, which the hand method leaves out (it adds only '
        f'm_rod J^T J). The heave modal mass per leg rises from '
        f'{masses["exact"]["parameters"]:.2f} kg to {masses["exact"]["modal"]:.2f} kg, so heave '
        f'drops {heave["leg_inertia_effect_pct"]:+.2f} % to '
        f'{heave["exact_mass_stiffness_hz"]:.2f} Hz; the modes in which the legs swing most '
        f'drop most ({lateral["leg_inertia_effect_pct"]:+.2f} % for x/y, '
        f'{yaw["leg_inertia_effect_pct"]:+.2f} % yaw, against '
        f'{tilt["leg_inertia_effect_pct"]:+.2f} % for roll/pitch).',
        "Pressure/valve coupling: the valve's flow-pressure coefficient K_c = "
        f'{k_c:.3g} m^3/(s Pa) (inside the underlap, both lands open) leaks flow in proportion '
        'to the load pressure. It adds damping, K_c / (2 A) sqrt(beta M / V_0) = '
        f'{xi_kc:.4f} in heave (full plant {heave["full_plant_exact_damping"]:.4f} vs B-only '
        f'{heave["exact_mass_stiffness_damping"]:.4f}), and stiffens by sqrt(1 + K_c B / A^2) - 1 '
        f'= {100.0 * (stiffening - 1.0):.2f} % (full plant vs exact-mass hand method: '
        f'{heave["coupling_effect_pct"]:+.2f} % in heave). The spool dynamics do not shift '
        'the oil-spring modes: the spool is driven by the command only (one-way coupling); they '
        "appear as six separate 70 Hz pairs. The weight's geometric stiffness is negligible "
        '(it only sets the six slow leg-drift modes).',
        "legs='paper' (eq. 13 as written) omits the rod's inertia along the leg, so its modes "
        f'lie above both (a) and (b) ({heave["full_plant_paper_hz"]:.2f} Hz in heave); '
        f'legs=\'none\' (platform only, massless legs) gives {heave["full_plant_none_hz"]:.2f} '
        'Hz.',
    ]
    summary = {
        'experiment': NAME,
        'preset': platform.name,
        'pose': list(geo.home_pose),
        'options': opts,
        'oil_stiffness_n_per_m': k_h,
        'oil_volume_m3': volume,
        'k_c_null': k_c,
        'heave_modal_mass_kg': {legs: masses[legs]['modal'] for legs in LEG_MODELS},
        'heave_mass_parameters_md_kg': masses['exact']['parameters'],
        'reference_hz': list(REFERENCE_HZ),
        'oil_spring_table': rows,
        'parameters_method': [_mode_dict(m) for m in hand],
        'exact_mass_stiffness_method': [_mode_dict(m) for m in hand_exact],
        'full_plant': {legs: [_mode_dict(m) for m in full[legs]] for legs in LEG_MODELS},
        'explanation': explanation,
        'files': dict(FILES),
    }
    report.write_text(out / FILES['table'], markdown(summary))
    report.write_json(out / FILES['data'], summary)
    return report.json_safe(summary)


def _f(x, spec='.2f'):
    return report.fmt(x, spec)


def markdown(summary):
    """``modes.md``: the oil-spring table, the full 'exact' mode list and the explanation."""
    rows = [[r['motion'], _f(r['reference_hz'], '.1f'), _f(r['parameters_method_hz']),
             _f(r['exact_mass_stiffness_hz']), _f(r['full_plant_exact_hz']),
             _f(r['parameters_method_damping'], '.4f'), _f(r['full_plant_exact_damping'], '.4f'),
             _f(r['full_plant_paper_hz']), _f(r['full_plant_none_hz'])]
            for r in summary['oil_spring_table']]
    lines = [f'# Linear modes at home, preset {summary["preset"]}', '',
             '## Oil-spring modes', '',
             report.markdown_table(
                 ['motion', 'docs/preset.md [Hz]', '(b) K=k_h J^T J [Hz]',
                  'same K, exact mass [Hz]', '(a) full plant, exact [Hz]', 'xi (b)',
                  'xi (a) exact', 'full plant, paper [Hz]', 'full plant, none [Hz]'], rows),
             '', '## Why they differ', '']
    lines += [f'- {text}' for text in summary['explanation']]
    lines += ['', "## All modes of the full plant (legs='exact')", '']
    rows = []
    for m in summary['full_plant']['exact']:
        tau = (1.0 / (2.0 * math.pi * m['frequency_hz'])) if m['kind'] == 'leg-drift' else None
        top = sorted(m['motion_shares'].items(), key=lambda kv: -kv[1])[:2]
        rows.append([m['kind'], m['motion'], report.fmt(m['frequency_hz'], '.4g'),
                     report.fmt(m['damping'], '.4f'), report.fmt(tau, '.4g'),
                     ', '.join(f'{a} {s:.2f}' for a, s in top)])
    lines.append(report.markdown_table(['kind', 'motion', 'frequency [Hz]', 'damping',
                                        'time constant [s]', 'pose shares (top 2)'], rows))
    return '\n'.join(lines) + '\n'


def text_summary(summary):
    """A terminal summary: the oil-spring table of both methods."""
    lines = [f'Oil-spring modes at home, preset {summary["preset"]} [Hz] (xi):',
             f'  {"motion":6s} {"params.md":>9s} {"(b) hand":>9s} {"exact M":>9s} '
             f'{"(a) plant":>9s} {"xi (b)":>7s} {"xi (a)":>7s}']
    for r in summary['oil_spring_table']:
        lines.append(f'  {r["motion"]:6s} {_f(r["reference_hz"], ".1f"):>9s} '
                     f'{r["parameters_method_hz"]:9.2f} {r["exact_mass_stiffness_hz"]:9.2f} '
                     f'{r["full_plant_exact_hz"]:9.2f} {r["parameters_method_damping"]:7.4f} '
                     f'{r["full_plant_exact_damping"]:7.4f}')
    lines += [f'  - {text}' for text in summary['explanation']]
    return '\n'.join(lines)


def report_section(summary, prefix=''):
    """Markdown section for a report (the oil-spring table and explanation)."""
    text = markdown(summary)
    body = text.split('\n## All modes')[0].replace('# Linear modes', '## Linear modes', 1)
    body = body.replace('\n## Oil-spring', '\n### Oil-spring').replace('\n## Why', '\n### Why')
    return body + f'\nAll modes: [{FILES["table"]}]({prefix}{FILES["table"]}).\n'


def result_path(out_dir):
    """Path of the JSON summary in ``out_dir``."""
    return Path(out_dir) / FILES['data']
