# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Figure 4 of the paper: the leg forces of one trajectory with and without leg dynamics.

The paper (section 3): "A typical result, with a trajectory y_ddot = g from home position and a
sinusoidal pitch angle, is shown in Figure 4. It can be seen that the leg dynamics part counts for
less than 10% of total leg forces". The paper gives neither the duration nor the pitch amplitude
and frequency; this module fixes them (all overridable):

* ``t`` in ``[0, rest_s + duration_s]``, sampled at ``sample_rate_hz`` (default 1 kHz);
* ``0 <= t < t0 = rest_s`` (default 0.05 s): at rest at the home pose (so sample 0 is the static
  load);
* ``tau = t - t0`` in ``[0, duration_s]`` (default 0.25 s):
  ``y = y_home + g tau^2 / 2`` (``y_dot = g tau``, ``y_ddot = g``, g of the preset) and
  ``pitch = A sin(2 pi f tau)`` with ``A = 10 deg``, ``f = 2 Hz`` (half a period: the pitch goes
  up to A and back to zero); x, z, roll and yaw stay at home.

At ``t0`` the accelerations step (``y_ddot`` from 0 to g, the pitch acceleration stays 0) and the
pitch rate steps from 0 to ``2 pi f A`` (the paper's sine starts at zero angle). The forces are
evaluated pointwise from the analytic derivatives (:func:`euler_rates_to_twist`), so the rate step
shows only as a jump of the velocity terms; the impulse that would cause it is not represented.
The default run reaches y = +0.307 m (the +y extent from home is 0.465 m) and keeps every leg in
the stroke (checked on every sample with :func:`check_workspace`).

Three force sets (positive extends a leg, tension is negative), see
:mod:`stewart_platform.dynamics`: ``'none'`` (eq. 14, platform only), ``'paper'`` (eq. 13 as the
paper writes it) and ``'exact'`` (both leg bodies with every inertial term).

Shares, each per leg (max over time of a difference / max over time of a force of the same leg):

* ``leg_dynamics``: ``max_t |f13 - f14| / max_t |f13|``: the paper's "leg dynamics part".
* ``leg_weight``: ``max_t |s13 - s14| / max_t |f13|``, where ``s`` are the static forces at the
  same pose (zero twist and acceleration): the legs' weight alone.
* ``leg_inertia``: ``max_t |(f13 - f14) - (s13 - s14)| / max_t |f13|``: only the legs' inertial
  (dynamic) part, without their weight.
* ``paper_vs_exact``: ``max_t |f_exact - f13| / max_t |f_exact|``: what eq. 13 neglects.
* ``leg_dynamics_exact``: ``max_t |f_exact - f14| / max_t |f_exact|``: the legs' full effect.

Each share also has ``global``: the same ratio with both maxima taken over all legs and times.
``under_10_percent`` compares the largest per-leg value with 0.1 (the paper's claim);
``global_under_10_percent`` the global one. The numbers are reported as computed.

JSON (``leg_dynamics.json``) keys: ``experiment``, ``paper``, ``preset``, ``trajectory``,
``force_sign``, ``legs``, ``static_home_force_n``, ``peak_abs_force_n``, ``shares``, ``claim``,
``files``. Also written: ``leg_dynamics.png`` (six subplots, legs A..F) and ``leg_dynamics.csv``
(time, pose and the three force sets per sample).
"""

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stewart_platform.conventions import LEG_NAMES
from stewart_platform.dynamics import euler_rates_to_twist, inverse_dynamics
from stewart_platform.errors import InputError, WorkspaceError
from stewart_platform.kinematics import check_workspace, leg_lengths
from stewart_sim import report

NAME = 'leg-dynamics'
HELP = 'Figure 4: leg forces with and without leg dynamics (y_ddot = g, sinusoidal pitch)'
#: The paper's threshold for "the leg dynamics part" of the total leg forces.
CLAIM_THRESHOLD = 0.10
CLAIM_TEXT = ('the leg dynamics part counts for less than 10% of total leg forces '
              '(Li and Salcudean 1997, section 3, Figure 4)')

#: Trajectory defaults; the keys are also the option names (``--rest-s`` ...).
DEFAULTS = {
    'rest_s': 0.05,
    'duration_s': 0.25,
    'pitch_amplitude_deg': 10.0,
    'pitch_frequency_hz': 2.0,
    'sample_rate_hz': 1000.0,
}
_OPTION_HELP = {
    'rest_s': 'time at rest at home before the motion starts [s]',
    'duration_s': 'duration of the motion [s]',
    'pitch_amplitude_deg': 'pitch amplitude A [deg]',
    'pitch_frequency_hz': 'pitch frequency f [Hz]',
    'sample_rate_hz': 'sampling rate [Hz]',
}
MODELS = ('none', 'paper', 'exact')
FILES = {'data': 'leg_dynamics.json', 'plot': 'leg_dynamics.png', 'series': 'leg_dynamics.csv'}


@dataclass(frozen=True)
class Trajectory:
    """A sampled trajectory with analytic derivatives.

    :param time_s: sample times, shape (N,) [s].
    :param poses: (N, 6) [m, rad].
    :param rates: first derivatives of the pose, (N, 6) [m/s, rad/s].
    :param accels: second derivatives of the pose, (N, 6) [m/s^2, rad/s^2].
    :param motion_index: index of the first moving sample (``t = t0``).
    :param definition: the parameters and formula, JSON-ready.
    """

    time_s: np.ndarray
    poses: np.ndarray
    rates: np.ndarray
    accels: np.ndarray
    motion_index: int
    definition: dict


def add_arguments(parser):
    """Add this experiment's options (``--duration-s`` ...) to an argparse parser.

    :param parser: :class:`argparse.ArgumentParser`.
    """
    for key, default in DEFAULTS.items():
        parser.add_argument('--' + key.replace('_', '-'), dest=key, type=float, default=None,
                            metavar='V', help=f'{_OPTION_HELP[key]} (default {default:g})')


def _checked(name, value, low, low_open, high=math.inf):
    value = float(value)
    if not math.isfinite(value):
        raise InputError(f'{name} = {value!r} is not finite')
    if value < low or (low_open and value == low) or value > high:
        lo = '(' if low_open else '['
        raise InputError(f'{name} = {value!r} is out of range; allowed {lo}{low:g}, {high:g}]')
    return value


def validate_options(opts):
    """Check trajectory options and return them as floats.

    :param opts: dict with the keys of :data:`DEFAULTS`.
    :returns: a new dict.
    :raises InputError: naming a non-finite or out-of-range option.
    """
    out = {
        'rest_s': _checked('rest_s', opts['rest_s'], 0.0, False, 600.0),
        'duration_s': _checked('duration_s', opts['duration_s'], 0.0, True, 600.0),
        'pitch_amplitude_deg': _checked('pitch_amplitude_deg', opts['pitch_amplitude_deg'],
                                        -90.0, False, 90.0),
        'pitch_frequency_hz': _checked('pitch_frequency_hz', opts['pitch_frequency_hz'], 0.0,
                                       False, 1000.0),
        'sample_rate_hz': _checked('sample_rate_hz', opts['sample_rate_hz'], 0.0, True, 1e6),
    }
    samples = round((out['rest_s'] + out['duration_s']) * out['sample_rate_hz']) + 1
    if samples < 2 or samples > 10_000_000:
        raise InputError(f'(rest_s + duration_s) * sample_rate_hz + 1 = {samples} samples; '
                         'allowed 2 .. 1e7')
    return out


def options_from(args):
    """Trajectory options from an argparse namespace (missing or ``None`` take :data:`DEFAULTS`).

    :param args: namespace or ``None``.
    :returns: dict with the keys of :data:`DEFAULTS`, validated.
    :raises InputError: naming a non-finite or out-of-range option.
    """
    opts = {}
    for key, default in DEFAULTS.items():
        value = getattr(args, key, None) if args is not None else None
        opts[key] = default if value is None else value
    return validate_options(opts)


def figure4_trajectory(platform, *, rest_s=DEFAULTS['rest_s'],
                       duration_s=DEFAULTS['duration_s'],
                       pitch_amplitude_deg=DEFAULTS['pitch_amplitude_deg'],
                       pitch_frequency_hz=DEFAULTS['pitch_frequency_hz'],
                       sample_rate_hz=DEFAULTS['sample_rate_hz']):
    """The Figure 4 trajectory (see the module docstring), sampled.

    :param platform: :class:`stewart_platform.preset.Platform` (home pose and g).
    :param rest_s: time at rest at home before the motion [s].
    :param duration_s: motion duration [s].
    :param pitch_amplitude_deg: A [deg].
    :param pitch_frequency_hz: f [Hz].
    :param sample_rate_hz: sampling rate [Hz].
    :returns: :class:`Trajectory`.
    """
    opts = validate_options(dict(
        rest_s=rest_s, duration_s=duration_s, pitch_amplitude_deg=pitch_amplitude_deg,
        pitch_frequency_hz=pitch_frequency_hz, sample_rate_hz=sample_rate_hz))
    rate = opts['sample_rate_hz']
    n_rest = int(round(opts['rest_s'] * rate))
    n_total = int(round((opts['rest_s'] + opts['duration_s']) * rate)) + 1
    k = np.arange(n_total)
    time_s = k / rate
    moving = k >= n_rest
    tau = np.where(moving, (k - n_rest) / rate, 0.0)
    g = float(platform.gravity)
    amp = math.radians(opts['pitch_amplitude_deg'])
    omega = 2.0 * math.pi * opts['pitch_frequency_hz']
    home = np.asarray(platform.geometry.home_pose, dtype=np.float64)
    poses = np.tile(home, (n_total, 1))
    rates = np.zeros((n_total, 6))
    accels = np.zeros((n_total, 6))
    poses[:, 1] += 0.5 * g * tau ** 2
    rates[:, 1] = g * tau
    accels[:, 1] = np.where(moving, g, 0.0)
    poses[:, 4] += amp * np.sin(omega * tau)
    rates[:, 4] = np.where(moving, amp * omega * np.cos(omega * tau), 0.0)
    accels[:, 4] = np.where(moving, -amp * omega ** 2 * np.sin(omega * tau), 0.0)
    t0 = n_rest / rate
    definition = {
        'formula': (f'rest at home for 0 <= t < t0 = {t0:g} s; then with tau = t - t0 in '
                    f'[0, {opts["duration_s"]:g}] s: y = y_home + g tau^2 / 2 (y_ddot = g = '
                    f'{g:g} m/s^2), pitch = pitch_home + A sin(2 pi f tau) with A = '
                    f'{opts["pitch_amplitude_deg"]:g} deg, f = {opts["pitch_frequency_hz"]:g} Hz;'
                    ' x, z, roll, yaw at home'),
        'rest_s': t0,
        'motion_start_s': t0,
        'duration_s': opts['duration_s'],
        'end_s': float(time_s[-1]),
        'y_accel_mps2': g,
        'pitch_amplitude_deg': opts['pitch_amplitude_deg'],
        'pitch_amplitude_rad': amp,
        'pitch_frequency_hz': opts['pitch_frequency_hz'],
        'sample_rate_hz': rate,
        'samples': int(n_total),
        'home_pose': home,
        'final_pose': poses[-1],
        'note': ('at t0 the y acceleration steps from 0 to g and the pitch rate from 0 to '
                 '2 pi f A; forces are evaluated pointwise from the analytic derivatives'),
    }
    return Trajectory(time_s, poses, rates, accels, int(n_rest), definition)


def check_trajectory(platform, trajectory):
    """Check every sample against the stroke; return the leg lengths (N, 6) [m].

    :raises WorkspaceError: naming the leg, the length and the time of the first violation.
    """
    geo = platform.geometry
    lengths = leg_lengths(geo, trajectory.poses)
    try:
        check_workspace(geo, lengths)
    except WorkspaceError as exc:
        t = trajectory.time_s[exc.index] if exc.index is not None else float('nan')
        raise WorkspaceError(
            f'the Figure 4 trajectory leaves the stroke at t = {t:.4g} s: leg '
            f'{LEG_NAMES[exc.leg]} length {exc.length:.6g} m outside [{geo.l_min:g}, '
            f'{geo.l_max:g}] m; shorten duration_s or lower the pitch amplitude',
            leg=exc.leg, length=exc.length, limits=exc.limits, index=exc.index) from None
    return lengths


def leg_forces(platform, trajectory):
    """Leg forces along the trajectory for each leg model, and the static forces at each pose.

    :returns: ``(forces, static)``: dicts model name -> (N, 6) [N], for the models in
        :data:`MODELS`. ``static`` holds the forces at the same poses with zero twist and
        acceleration.
    """
    twists, twist_dots = euler_rates_to_twist(trajectory.poses, trajectory.rates,
                                              trajectory.accels)
    zero = np.zeros_like(twists)
    forces, static = {}, {}
    for model in MODELS:
        forces[model] = inverse_dynamics(platform, trajectory.poses, twists, twist_dots,
                                         legs=model)
        static[model] = inverse_dynamics(platform, trajectory.poses, zero, zero, legs=model)
    return forces, static


def _share(definition, numerator, denominator):
    num = np.max(np.abs(numerator), axis=0)
    den = np.max(np.abs(denominator), axis=0)
    per_leg = num / den
    worst = int(np.argmax(per_leg))
    glob = float(np.max(num) / np.max(den))
    return {
        'definition': definition,
        'per_leg': per_leg,
        'numerator_peak_n': num,
        'max': float(per_leg[worst]),
        'max_leg': LEG_NAMES[worst],
        'global': glob,
        'under_10_percent': bool(per_leg[worst] < CLAIM_THRESHOLD),
        'global_under_10_percent': bool(glob < CLAIM_THRESHOLD),
    }


def shares(forces, static):
    """The shares of the module docstring, from :func:`leg_forces`'s output.

    :returns: dict share name -> dict (``definition``, ``per_leg`` (6,), ``numerator_peak_n``
        (6,), ``max``, ``max_leg``, ``global``, ``under_10_percent``,
        ``global_under_10_percent``).
    """
    f14, f13, fex = forces['none'], forces['paper'], forces['exact']
    s14, s13 = static['none'], static['paper']
    return {
        'leg_dynamics': _share('max_t |f13 - f14| / max_t |f13| per leg', f13 - f14, f13),
        'leg_weight': _share('max_t |s13 - s14| / max_t |f13| per leg; s = static forces at '
                             'the same pose', s13 - s14, f13),
        'leg_inertia': _share('max_t |(f13 - f14) - (s13 - s14)| / max_t |f13| per leg',
                              (f13 - f14) - (s13 - s14), f13),
        'paper_vs_exact': _share('max_t |f_exact - f13| / max_t |f_exact| per leg', fex - f13,
                                 fex),
        'leg_dynamics_exact': _share('max_t |f_exact - f14| / max_t |f_exact| per leg',
                                     fex - f14, fex),
    }


def _plot(path, platform, trajectory, forces):
    fig = report.new_figure((11.0, 8.5))
    axes = fig.subplots(3, 2, sharex=True).ravel()
    t = trajectory.time_s
    t0 = trajectory.definition['motion_start_s']
    styles = (('none', 'without leg dynamics (eq. 14)', dict(color='tab:blue', ls='--', lw=1.6)),
              ('paper', 'with leg dynamics (eq. 13)', dict(color='tab:red', ls='-', lw=1.6)),
              ('exact', 'exact leg bodies', dict(color='0.2', ls=':', lw=1.2)))
    for leg, ax in enumerate(axes):
        for model, label, style in styles:
            ax.plot(t, forces[model][:, leg], label=label, **style)
        ax.axvline(t0, color='0.6', lw=0.8)
        ax.axhline(0.0, color='0.8', lw=0.6)
        report.style_leg_axis(ax, leg, 'force [N]')
    axes[0].legend(fontsize=8, loc='best')
    d = trajectory.definition
    fig.suptitle(
        f'Leg forces, preset {platform.name}: rest at home until t0 = {t0:g} s, then '
        f'y_ddot = g, pitch = {d["pitch_amplitude_deg"]:g} deg '
        f'sin(2 pi {d["pitch_frequency_hz"]:g} Hz (t - t0))\n'
        '(positive extends the leg; tension is negative)', fontsize=10)
    fig.tight_layout(rect=(0, 0, 1, 0.95))
    report.save_figure(fig, path)


def _write_series(path, trajectory, forces):
    cols = ['t_s', 'x_m', 'y_m', 'z_m', 'roll_rad', 'pitch_rad', 'yaw_rad']
    for model in MODELS:
        cols += [f'f_{model}_{leg}_n' for leg in LEG_NAMES]
    data = np.column_stack([trajectory.time_s, trajectory.poses]
                           + [forces[m] for m in MODELS])
    np.savetxt(path, data, delimiter=',', header=','.join(cols), comments='', fmt='%.9g')


def run(platform, out_dir, args=None):
    """Run the experiment and write its files into ``out_dir``.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param out_dir: output directory (created if needed).
    :param args: argparse namespace with the options of :func:`add_arguments`, or ``None``.
    :returns: the summary dict, as written to ``leg_dynamics.json``.
    :raises WorkspaceError: if the trajectory leaves the stroke.
    :raises InputError: on a bad option.
    """
    opts = options_from(args)
    traj = figure4_trajectory(platform, **opts)
    lengths = check_trajectory(platform, traj)
    out = report.ensure_out_dir(out_dir)
    forces, static = leg_forces(platform, traj)
    geo = platform.geometry
    definition = dict(traj.definition)
    definition.update(
        leg_length_range_m=[float(lengths.min()), float(lengths.max())],
        stroke_m=[geo.l_min, geo.l_max],
        min_stroke_margin_m=float(min(lengths.min() - geo.l_min, geo.l_max - lengths.max())),
        inside_stroke=True)
    share = shares(forces, static)
    summary = {
        'experiment': NAME,
        'paper': 'Li and Salcudean 1997, section 3, Figure 4',
        'preset': platform.name,
        'trajectory': definition,
        'force_sign': 'N along each leg; positive extends the leg, tension is negative',
        'legs': list(LEG_NAMES),
        'static_home_force_n': {m: static[m][0] for m in MODELS},
        'peak_abs_force_n': {m: np.max(np.abs(forces[m]), axis=0) for m in MODELS},
        'shares': share,
        'claim': {
            'text': CLAIM_TEXT,
            'threshold': CLAIM_THRESHOLD,
            'holds': share['leg_dynamics']['under_10_percent'],
            'holds_inertia_only': share['leg_inertia']['under_10_percent'],
            'holds_global': share['leg_dynamics']['global_under_10_percent'],
            'holds_inertia_only_global': share['leg_inertia']['global_under_10_percent'],
        },
        'files': dict(FILES),
    }
    _plot(out / FILES['plot'], platform, traj, forces)
    _write_series(out / FILES['series'], traj, forces)
    report.write_json(out / FILES['data'], summary)
    return report.json_safe(summary)


def _pct(x):
    return f'{100.0 * x:.1f} %'


def text_summary(summary):
    """A terminal summary of :func:`run`'s result: the trajectory, a per-leg table, the verdict."""
    d = summary['trajectory']
    sh = summary['shares']
    peak = summary['peak_abs_force_n']
    headers = ['leg', 'peak|f14| [N]', 'peak|f13| [N]', 'peak|exact| [N]', 'leg dyn',
               'legs weight', 'legs inertia', 'exact-f13']
    rows = [headers]
    for i, leg in enumerate(summary['legs']):
        rows.append([leg, f'{peak["none"][i]:.1f}', f'{peak["paper"][i]:.1f}',
                     f'{peak["exact"][i]:.1f}', _pct(sh['leg_dynamics']['per_leg'][i]),
                     _pct(sh['leg_weight']['per_leg'][i]), _pct(sh['leg_inertia']['per_leg'][i]),
                     _pct(sh['paper_vs_exact']['per_leg'][i])])
    rows.append(['max', '', '', '', _pct(sh['leg_dynamics']['max']),
                 _pct(sh['leg_weight']['max']), _pct(sh['leg_inertia']['max']),
                 _pct(sh['paper_vs_exact']['max'])])
    rows.append(['global', '', '', '', _pct(sh['leg_dynamics']['global']),
                 _pct(sh['leg_weight']['global']), _pct(sh['leg_inertia']['global']),
                 _pct(sh['paper_vs_exact']['global'])])
    widths = [max(len(r[c]) for r in rows) for c in range(len(headers))]
    table = ['  '.join(cell.ljust(w) if c == 0 else cell.rjust(w)
                       for c, (cell, w) in enumerate(zip(row, widths))).rstrip()
             for row in rows]
    claim = summary['claim']
    lines = [
        f'Figure 4 (leg dynamics), preset {summary["preset"]}',
        f'trajectory: {d["formula"]}',
        f'samples: {d["samples"]} at {d["sample_rate_hz"]:g} Hz; leg lengths '
        f'{d["leg_length_range_m"][0]:.4f} .. {d["leg_length_range_m"][1]:.4f} m in the stroke '
        f'[{d["stroke_m"][0]:g}, {d["stroke_m"][1]:g}] m',
        '',
        *table,
        '',
        'shares: leg dyn = max_t|f13 - f14| / max_t|f13|; legs weight = the same difference at '
        'rest at each pose; legs inertia = leg dyn without the weight; exact-f13 = '
        'max_t|f_exact - f13| / max_t|f_exact|',
        f'paper\'s claim "< 10 % of the leg forces": leg dynamics '
        f'{"holds" if claim["holds"] else "does NOT hold"} (max {_pct(sh["leg_dynamics"]["max"])}'
        f', leg {sh["leg_dynamics"]["max_leg"]}); inertial part only '
        f'{"holds" if claim["holds_inertia_only"] else "does NOT hold"} (max '
        f'{_pct(sh["leg_inertia"]["max"])}, leg {sh["leg_inertia"]["max_leg"]})',
    ]
    return '\n'.join(lines)


def report_section(summary, prefix=''):
    """A markdown section of the experiment for a report.

    :param summary: the dict returned by :func:`run`.
    :param prefix: path of the experiment's directory relative to the report (``''`` or
        ``'leg_dynamics/'``), used for the image link.
    """
    d = summary['trajectory']
    sh = summary['shares']
    lines = [
        '## Figure 4: leg forces with and without leg dynamics',
        '',
        f'Paper ({summary["paper"]}): "{CLAIM_TEXT.split(" (")[0]}", shown for "a trajectory '
        'y_ddot = g from home position and a sinusoidal pitch angle". The paper gives no '
        'duration, amplitude or frequency; this run uses:',
        '',
        f'- {d["formula"]};',
        f'- {d["samples"]} samples at {d["sample_rate_hz"]:g} Hz; leg lengths '
        f'{d["leg_length_range_m"][0]:.4f} .. {d["leg_length_range_m"][1]:.4f} m, inside the '
        f'stroke [{d["stroke_m"][0]:g}, {d["stroke_m"][1]:g}] m on every sample (margin '
        f'{d["min_stroke_margin_m"]:.3f} m); final y offset '
        f'{d["final_pose"][1] - d["home_pose"][1]:.3f} m;',
        f'- {d["note"]}.',
        '',
        f'![Leg forces with and without leg dynamics]({prefix}{summary["files"]["plot"]})',
        '',
        'Forces along each leg [N] (positive extends the leg, tension is negative). eq. 14: '
        'platform only; eq. 13: with the legs as the paper writes it; exact: both leg bodies with '
        'every inertial term.',
        '',
    ]
    rows = []
    for i, leg in enumerate(summary['legs']):
        rows.append([leg, report.fmt(summary['static_home_force_n']['none'][i], '.1f'),
                     report.fmt(summary['static_home_force_n']['paper'][i], '.1f'),
                     report.fmt(summary['peak_abs_force_n']['none'][i], '.1f'),
                     report.fmt(summary['peak_abs_force_n']['paper'][i], '.1f'),
                     report.fmt(summary['peak_abs_force_n']['exact'][i], '.1f'),
                     _pct(sh['leg_dynamics']['per_leg'][i]),
                     _pct(sh['leg_weight']['per_leg'][i]),
                     _pct(sh['leg_inertia']['per_leg'][i]),
                     _pct(sh['paper_vs_exact']['per_leg'][i])])
    lines.append(report.markdown_table(
        ['leg', 'static eq. 14', 'static eq. 13', 'peak abs eq. 14', 'peak abs eq. 13',
         'peak abs exact', 'leg dynamics', 'legs weight', 'legs inertia', 'exact vs eq. 13'],
        rows))
    lines += ['', 'Shares (each per leg; the table shows the per-leg value, "max" the worst leg, '
              '"global" both maxima over all legs and times):', '']
    rows = []
    for key, label in (('leg_dynamics', "leg dynamics (the paper's claim)"),
                       ('leg_weight', "legs' weight only"),
                       ('leg_inertia', "legs' inertia only (weight removed)"),
                       ('paper_vs_exact', 'exact legs vs eq. 13 (what eq. 13 neglects)'),
                       ('leg_dynamics_exact', 'leg dynamics, exact legs')):
        s = sh[key]
        rows.append([label, f'`{s["definition"]}`', f'{_pct(s["max"])} (leg {s["max_leg"]})',
                     _pct(s['global']), 'yes' if s['under_10_percent'] else 'no'])
    lines.append(report.markdown_table(['share', 'definition', 'max', 'global', 'max < 10 %'],
                                       rows, align='llrrc'))
    claim = summary['claim']
    static = summary['static_home_force_n']
    weight_a = static['paper'][0] - static['none'][0]
    verdict = 'holds' if claim['holds'] else 'does not hold'
    verdict_i = 'holds' if claim['holds_inertia_only'] else 'does not hold'
    lines += [
        '',
        f"With this preset the paper's claim (< 10 % of the leg forces) **{verdict}** for the "
        f'leg dynamics part as a whole (worst leg {sh["leg_dynamics"]["max_leg"]}: '
        f'{_pct(sh["leg_dynamics"]["max"])}; global {_pct(sh["leg_dynamics"]["global"])}), and '
        f"**{verdict_i}** for the legs' inertial part alone (worst leg "
        f'{sh["leg_inertia"]["max_leg"]}: {_pct(sh["leg_inertia"]["max"])}; global '
        f'{_pct(sh["leg_inertia"]["global"])}). At rest at home the legs\' weight alone '
        f'accounts for {weight_a:.1f} N (more tension) of leg A\'s {static["paper"][0]:.1f} N.',
        '',
        f'Data: [{summary["files"]["data"]}]({prefix}{summary["files"]["data"]}), time series: '
        f'[{summary["files"]["series"]}]({prefix}{summary["files"]["series"]}).',
        '',
    ]
    return '\n'.join(lines)


def result_path(out_dir):
    """Path of the JSON summary in ``out_dir``."""
    return Path(out_dir) / FILES['data']
