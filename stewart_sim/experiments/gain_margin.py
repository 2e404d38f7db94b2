# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""How much gain pressure feedback allows: the largest stable K_v of plain P and of PF (eq. 39).

The paper (section 5): "the proportional gain position controller can be operated with gains that
are as much as four or five times higher than without pressure feedback". This experiment
measures the largest stable loop gain ``K_v = K_p K_q`` (``K_q``: the flow gain just outside the
valve's lap, docs/preset.md 4.4, so ``K_v = 40`` is ``K_p = 21.6``) of both laws on the
nonlinear models, by bisection on ``K_v``, and puts the discrete linear analysis
(:mod:`stewart_control.analysis`) alongside.

Why there is more than one "largest stable gain": the preset's valve is underlapped (5 um in the
first reconstruction; 0.6 um plus laminar leakage in the revised preset, docs/preset.md 7.1).
Inside the lap both lands meter and the small-signal flow gain is twice the large-signal one
(3.78 vs 1.85 m^2/s), so a loop that is stable for motions that open the valve past the lap can
be unstable about its equilibrium; its oscillation then grows until it spends enough time outside
the lap and settles into a limit cycle (the "buzz" of docs/preset.md 4.4) of a few hundred
micrometres. The definitions measured, each on the closed loop of
:func:`stewart_sim.closed_loop.run_closed_loop` (ZOH, one sample of delay), started at rest at
the law's own equilibrium (the setpoint is trimmed so that the law's command at rest is the
plant's null command: no offset transient):

* ``local`` (small-signal stability of the equilibrium): a step of ``2 um`` (single leg) or a
  2 um leg-space perturbation that excites every oil-spring mode equally (platform); the response
  is cut into 100 ms windows from 0.2 s to 1.0 s (longer than a period of the slowest mode, the
  platform's 16.6 Hz sway), each linearly detrended; stable iff the least-squares slope of
  log(peak-to-peak) over the windows is negative (the oscillation decays) and no window's
  peak-to-peak exceeds 5 perturbations (an oscillation that grew and saturated).
* ``small_motion`` (the paper's setting, ~1 mm): a 1 mm step (1 mm largest leg step on the
  platform); stable iff the detrended peak-to-peak of every leg in the last 100 ms window
  (0.4-0.5 s on the single leg, 1.4-1.5 s on the platform, whose sway modes ring with
  B-damping alone for ~0.2 s per e-fold) is below 2 % of the step.

Each is measured with the nominal valve (the preset's U) and with a critically lapped one (U = 0,
``platform.replace(valve__underlap_m=0.0)``), which is what the linear analysis models.
Models: the single cylinder of the paper (:class:`stewart_sim.single_leg.SingleLegPlant`, the
heave-equivalent mass) and the whole platform (:class:`stewart_sim.plant.Plant`, exact leg
dynamics, six independent leg loops).

JSON (``gain_margin.json``) keys: ``experiment``, ``paper``, ``definitions``, ``single_leg``,
``platform``, ``analysis``, ``probes``, ``claims``, ``files``, ``runtime_s``. Plots:
``gain_margin_single_leg.png`` and ``gain_margin_platform.png`` (responses just below and just
above each limit) and ``gain_margin_limits.png`` (measured limits against the analysis).
"""

import math
import time
from pathlib import Path

import numpy as np

from stewart_control import analysis
from stewart_control.laws import make_law
from stewart_platform.errors import InputError
from stewart_sim import report
from stewart_sim.closed_loop import run_closed_loop
from stewart_sim.plant import Plant
from stewart_sim.single_leg import SingleLegPlant

NAME = 'gain-margin'
HELP = 'largest stable K_v of plain P and pressure feedback (paper section 5: 4-5x more gain)'
PAPER_CLAIM = ('the proportional gain position controller can be operated with gains that are as '
               'much as four or five times higher than without pressure feedback (Li and '
               'Salcudean 1997, section 5)')
FILES = {'data': 'gain_margin.json', 'single_leg_plot': 'gain_margin_single_leg.png',
         'platform_plot': 'gain_margin_platform.png', 'limits_plot': 'gain_margin_limits.png'}
LAW_KEYS = {'p': 'p', 'pf': 'pressure_feedback'}
#: Reference gain for the margins [1/s] (docs/preset.md 4.3).
KV_REF = 40.0
#: Stability criteria (see the module docstring).
DEFINITIONS = {
    'local': {
        'description': 'small-signal stability of the equilibrium: a 2 um perturbation decays '
                       '(slope of log peak-to-peak of 100 ms detrended windows over 0.2-1.0 s '
                       '< 0, and no window above 5 perturbations)',
        'step_m': 2e-6, 'duration_s': {'single_leg': 1.0, 'platform': 1.0}, 'fit_from_s': 0.2,
        'window_s': 0.1},
    'small_motion': {
        'description': 'a 1 mm step settles: detrended peak-to-peak of every leg over the last '
                       '100 ms below 2 % of the step (single leg: 0.4-0.5 s; platform: 1.4-1.5 s)',
        'step_m': 1e-3, 'duration_s': {'single_leg': 0.5, 'platform': 1.5}, 'window_s': 0.1,
        'fraction': 0.02},
}
VALVES = {'nominal': None, 'critically_lapped': 0.0}
#: ``local``: a detrended peak-to-peak above this many perturbations after 0.2 s means the
#: oscillation grew (a stable linear response stays below about 4: 100 % overshoot both ways).
GROWTH_FACTOR = 5.0
DEFAULTS = {'resolution': 0.02}


def add_arguments(parser):
    """Add this experiment's options to an argparse parser.

    :param parser: :class:`argparse.ArgumentParser`.
    """
    parser.add_argument('--resolution', type=float, default=None, metavar='R',
                        help='relative resolution of the bisection on K_v (default '
                             f'{DEFAULTS["resolution"]:g})')
    parser.add_argument('--no-platform', dest='no_platform', action='store_true', default=None,
                        help='measure the single leg only (skip the 6-DOF platform)')


def options_from(args):
    """Options from an argparse namespace or ``None``: dict ``resolution``, ``platform``.

    :raises InputError: for a resolution outside (0, 0.5].
    """
    res = getattr(args, 'resolution', None) if args is not None else None
    res = DEFAULTS['resolution'] if res is None else float(res)
    if not (math.isfinite(res) and 0.0 < res <= 0.5):
        raise InputError(f'resolution = {res!r} must be in (0, 0.5]')
    no_platform = bool(getattr(args, 'no_platform', False)) if args is not None else False
    return {'resolution': res, 'platform': not no_platform}


# -- closed-loop runs ------------------------------------------------------------------------
def valve_variant(platform, valve):
    """The preset with the named valve: ``'nominal'`` or ``'critically_lapped'`` (U = 0)."""
    if valve not in VALVES:
        raise InputError(f'valve must be one of {sorted(VALVES)}, got {valve!r}')
    if VALVES[valve] is None:
        return platform
    return platform.replace(valve__underlap_m=VALVES[valve])


def make_plant(platform, model, payload_mass=0.0):
    """``'single_leg'`` (heave-equivalent mass) or ``'platform'`` (exact leg dynamics)."""
    if model == 'single_leg':
        return SingleLegPlant(platform)
    if model == 'platform':
        return Plant(platform, legs='exact', payload_mass=payload_mass)
    raise InputError(f"model must be 'single_leg' or 'platform', got {model!r}")


def mode_perturbation(plant, amplitude):
    """Leg-space perturbation (n,) [m] with the largest leg at ``amplitude``.

    Single leg: ``[amplitude]``. Platform: the sum of the six oil-spring mode shapes in leg
    coordinates (exact mass model), each of unit norm, so every mode gets the same share of the
    oil-spring energy (the leg-space shapes are orthogonal: ``K = k_h J^T J``).
    """
    if plant.n_legs == 1:
        return np.array([float(amplitude)])
    from stewart_platform.kinematics import jacobian
    pl = plant.platform
    jac = jacobian(pl.geometry, pl.geometry.home_pose)
    shapes = [jac @ m.shape for m in analysis.oil_spring_modes(
        pl, plant.payload_mass, mass_model=plant.legs)]
    vec = np.sum([s / np.linalg.norm(s) for s in shapes], axis=0)
    return float(amplitude) * vec / np.max(np.abs(vec))


def trim_setpoint(plant, law, x0, u0):
    """Setpoints (n,) [m] for which ``law`` commands ``u0`` at the state ``x0``.

    The P and PF laws are ``u = K_p g(l_d)`` with ``g`` affine in each leg's setpoint, so two
    evaluations at ``K_p = 1 1/m^2`` (no saturation) solve ``K_p g(l_d) = u0``. With them a run
    starts exactly at the law's equilibrium (for the absolute-pressure PF law this removes its
    -1.8 mm static offset; for P the offset of the null spool inside the lap).
    """
    y0 = plant.leg_state(x0)
    l1 = np.array(y0[:, 0])
    kp = law.kp
    law.set_gains(kp=1.0)
    g1 = np.array(law.update(l1, y0))
    g2 = np.array(law.update(l1 + 1e-3, y0))
    law.set_gains(kp=kp)
    law.reset()
    return l1 + (np.asarray(u0) / kp - g1) * 1e-3 / (g2 - g1)


def step_run(plant, law_name, kv, step, duration_s, record_states=False, law_factory=None,
             kp=None):
    """A setpoint step from rest at the law's equilibrium.

    :param plant: single-leg or platform plant.
    :param law_name: ``'p'`` or ``'pressure_feedback'`` (ignored with ``law_factory``).
    :param kv: loop gain ``K_v`` [1/s] (``K_p = K_v / K_q(outside lap)``), or ``None`` with
        ``kp``.
    :param step: leg-space step (n,) [m], applied at t = 0.
    :param duration_s: run length [s].
    :param law_factory: ``law_factory(platform, kp, n_legs) -> law`` instead of
        :func:`make_law`.
    :param kp: position gain [1/m^2], overrides ``kv``.
    :returns: dict ``t`` (K,), ``deviation`` (K, n) (leg length minus its rest value) [m],
        ``step`` (n,), ``kv``, ``kp``, ``result`` (the :class:`ClosedLoopResult`).
    """
    pl = plant.platform
    kp = analysis.kp_from_kv(pl, kv) if kp is None else float(kp)
    law = make_law_for(plant, law_name, kp, law_factory)
    x0, u0 = plant.equilibrium()
    l_trim = trim_setpoint(plant, law, x0, u0)
    k_total = int(round(duration_s / plant.control_period))
    sp = np.tile(l_trim + np.asarray(step, dtype=np.float64), (k_total, 1))
    res = run_closed_loop(plant, law, sp, x0=x0, u0=u0, record_states=record_states)
    l_rest = plant.leg_state(x0)[:, 0]
    return {'t': res.t, 'deviation': res.length - l_rest, 'step': np.asarray(step, float),
            'kv': analysis.kv_from_kp(pl, kp), 'kp': kp, 'result': res}


def make_law_for(plant, law_name, kp, law_factory=None):
    """The law of a run: ``law_factory(platform, kp, n_legs)`` or :func:`make_law`."""
    if law_factory is not None:
        return law_factory(plant.platform, kp, plant.n_legs)
    return make_law(law_name, plant.platform, kp=kp, n_legs=plant.n_legs)


def window_peak_to_peak(t, y, t0, t1):
    """Peak-to-peak of ``y`` (K, n) over ``[t0, t1)`` after a linear detrend, per column [m]."""
    sel = (t >= t0 - 1e-9) & (t < t1 - 1e-9)
    tt, yy = t[sel], y[sel]
    a = np.column_stack([np.ones_like(tt), tt - tt.mean()])
    coef, *_ = np.linalg.lstsq(a, yy, rcond=None)
    r = yy - a @ coef
    return r.max(axis=0) - r.min(axis=0)


def envelope(t, y, t_from, window_s):
    """Largest detrended peak-to-peak over the legs in consecutive windows from ``t_from``.

    :returns: ``(t_mid (W,), p2p (W,))``.
    """
    t_end = t[-1] + (t[1] - t[0])
    edges = np.arange(t_from, t_end - window_s + 1e-9, window_s)
    mids, amps = [], []
    for e0 in edges:
        amps.append(float(np.max(window_peak_to_peak(t, y, e0, e0 + window_s))))
        mids.append(e0 + 0.5 * window_s)
    return np.array(mids), np.array(amps)


def decay_rate(t, y, t_from, window_s):
    """Least-squares slope of ``log`` of :func:`envelope` [1/s] (< 0: decaying)."""
    mids, amps = envelope(t, y, t_from, window_s)
    logs = np.log(np.maximum(amps, 1e-300))
    return float(np.polyfit(mids, logs, 1)[0])


def judge(run, definition, model):
    """Apply a stability definition to a :func:`step_run` result.

    :returns: ``(stable, metric)``: ``local``: the decay rate [1/s]; ``small_motion``: the final
        residual peak-to-peak as a fraction of the step.
    """
    d = DEFINITIONS[definition]
    t, y = run['t'], run['deviation']
    if definition == 'local':
        mids, amps = envelope(t, y, d['fit_from_s'], d['window_s'])
        rate = float(np.polyfit(mids, np.log(np.maximum(amps, 1e-300)), 1)[0])
        grew = bool(np.max(amps) > GROWTH_FACTOR * np.max(np.abs(run['step'])))
        return rate < 0.0 and not grew, rate
    t_end = d['duration_s'][model]
    p2p = window_peak_to_peak(t, y, t_end - d['window_s'], t_end)
    frac = float(np.max(p2p) / np.max(np.abs(run['step'])))
    return frac < d['fraction'], frac


def measure_limit(plant, law_name, definition, model, guess, resolution=0.02, keep=True,
                  amplitude=None):
    """Largest stable ``K_v`` by geometric bisection.

    :param guess: starting estimate [1/s] (the bracket is grown by factors of 1.6 from it).
    :param resolution: stop when ``hi / lo - 1 < resolution``.
    :param amplitude: perturbation or step [m] instead of the definition's (the limit of a
        nonlinear loop depends on it).
    :returns: dict ``kv_max`` (geometric mean of the bracket), ``bracket``, ``runs`` (count),
        ``metric_below``, ``metric_above`` and (``keep``) the runs at both ends ``below``,
        ``above``.
    """
    d = DEFINITIONS[definition]
    amp = d['step_m'] if amplitude is None else float(amplitude)
    step = mode_perturbation(plant, amp)
    dur = d['duration_s'][model]
    cache = {}

    def trial(kv):
        run = step_run(plant, law_name, kv, step, dur)
        stable, metric = judge(run, definition, model)
        cache[kv] = (stable, metric, run if keep else None)
        return stable

    lo, hi = guess / 1.25, guess * 1.25
    n_grow = 0
    while not trial(lo):
        hi, lo = lo, lo / 1.6
        n_grow += 1
        if n_grow > 12:
            raise RuntimeError(f'{law_name}: no stable gain found down to {lo:g} 1/s')
    while trial(hi):
        lo, hi = hi, hi * 1.6
        n_grow += 1
        if n_grow > 12:
            raise RuntimeError(f'{law_name}: still stable at {hi:g} 1/s')
    while hi / lo - 1.0 > resolution:
        mid = math.sqrt(lo * hi)
        if trial(mid):
            lo = mid
        else:
            hi = mid
    out = {'kv_max': math.sqrt(lo * hi), 'bracket': [lo, hi], 'runs': len(cache),
           'metric_below': cache[lo][1], 'metric_above': cache[hi][1]}
    if keep:
        out['below'], out['above'] = cache[lo][2], cache[hi][2]
    return out


# -- the analysis alongside --------------------------------------------------------------------
def analysis_values(platform):
    """The linear discrete analysis for the single leg and per platform mode (JSON-ready).

    ``parameters_md``: as docs/preset.md computes it (half the null K_c, see
    :mod:`stewart_control.analysis`); ``full_kc``: with the valve's null K_c; ``in_lap``: the
    small-signal loop inside the 5 um lap (flow gain x 2.04); ``critically_lapped``: U = 0.
    """
    lap = analysis.lap_gain_ratio(platform)
    pl0 = valve_variant(platform, 'critically_lapped')
    variants = {'parameters_md': (platform, {'kc_scale': 0.5}),
                'full_kc': (platform, {}),
                'in_lap': (platform, {'underlap_gain': lap}),
                'critically_lapped': (pl0, {})}
    single = {}
    for key, (pl, kw) in variants.items():
        p = analysis.kv_max(pl, 'p', **kw)
        pf = analysis.kv_max(pl, 'pressure_feedback', **kw)
        single[key] = {'p': p, 'pf': pf, 'ratio': pf / p, 'margin_p': p / KV_REF,
                       'margin_pf': pf / KV_REF}
    modes = {}
    for key, (pl, kw) in variants.items():
        rows = analysis.modal_table(pl, KV_REF, mass_model='exact', **kw)
        lowest = rows[0]
        modes[key] = {'p': min(r['kv_max_p'] for r in rows),
                      'pf': min(r['kv_max_pf'] for r in rows),
                      'limiting_mode_p': lowest['name'],
                      'table': [{k: r[k] for k in ('name', 'frequency_hz', 'modal_mass_kg',
                                                   'kv_max_p', 'kv_max_pf', 'ratio')}
                                for r in rows]}
        modes[key]['ratio'] = modes[key]['pf'] / modes[key]['p']
    doc_rows = analysis.modal_table(platform, KV_REF, mass_model='parameters', kc_scale=0.5)
    return {'lap_gain_ratio': lap, 'single_leg': single, 'platform_exact_modes': modes,
            'platform_parameters_md_modes': [
                {k: r[k] for k in ('name', 'frequency_hz', 'modal_mass_kg', 'kv_max_p',
                                   'kv_max_pf', 'ratio')} for r in doc_rows]}


# -- the experiment ----------------------------------------------------------------------------
def _guess(table, law, valve):
    if valve == 'nominal':
        return table['in_lap'][law]
    return table['critically_lapped'][law]


def measure_model(platform, model, resolution, valves=('nominal', 'critically_lapped'),
                  definitions=('local', 'small_motion'), keep=True, an=None):
    """All limits of one model: ``({valve: {definition: {law: measure_limit(...)}}}, analysis)``.

    :param an: :func:`analysis_values` of ``platform`` if already computed (the bisection starts
        from its estimates).
    """
    an = analysis_values(platform) if an is None else an
    table = an['single_leg'] if model == 'single_leg' else an['platform_exact_modes']
    out = {}
    for valve in valves:
        pl = valve_variant(platform, valve)
        plant = make_plant(pl, model)
        out[valve] = {}
        for definition in definitions:
            res = {}
            for law, law_name in LAW_KEYS.items():
                res[law] = measure_limit(plant, law_name, definition, model,
                                         _guess(table, law, valve), resolution, keep)
            res['ratio'] = res['pf']['kv_max'] / res['p']['kv_max']
            res['margin_p'] = res['p']['kv_max'] / KV_REF
            res['margin_pf'] = res['pf']['kv_max'] / KV_REF
            out[valve][definition] = res
    return out, an


def probes(platform):
    """1 mm steps at fixed gains on the single leg: residual peak-to-peak (last 100 ms) [m]."""
    out = []
    for valve in VALVES:
        plant = make_plant(valve_variant(platform, valve), 'single_leg')
        for law, kv in (('p', 40.0), ('pf', 160.0), ('pf', 340.0)):
            run = step_run(plant, LAW_KEYS[law], kv, [1e-3], 0.5)
            p2p = float(window_peak_to_peak(run['t'], run['deviation'], 0.4, 0.5)[0])
            over = float(np.max(run['deviation']) / 1e-3 - 1.0)
            out.append({'valve': valve, 'law': law, 'kv': kv, 'residual_p2p_m': p2p,
                        'overshoot': over})
    return out


def _strip(res):
    """Limits without the kept runs (JSON)."""
    out = {}
    for valve, defs in res.items():
        out[valve] = {}
        for definition, r in defs.items():
            out[valve][definition] = {
                law: ({k: v for k, v in r[law].items() if k not in ('below', 'above')}
                      if law in LAW_KEYS else r[law]) for law in r}
    return out


def _claims(single, platform_res):
    def between(x, lo, hi):
        return bool(lo <= x <= hi)

    out = {}
    for valve, defs in single.items():
        for definition, r in defs.items():
            out[f'single_leg/{valve}/{definition}'] = {
                'ratio': r['ratio'], 'ratio_between_4_and_5': between(r['ratio'], 4.0, 5.0),
                'margin_p': r['margin_p'], 'margin_p_under_2': bool(r['margin_p'] < 2.0),
                'margin_pf': r['margin_pf'], 'margin_pf_over_5': bool(r['margin_pf'] > 5.0)}
    if platform_res:
        for valve, defs in platform_res.items():
            for definition, r in defs.items():
                out[f'platform/{valve}/{definition}'] = {
                    'kv_max_p': r['p']['kv_max'], 'kv_max_pf': r['pf']['kv_max'],
                    'ratio': r['ratio'],
                    'p_can_reach_kv_40': bool(r['p']['kv_max'] > KV_REF)}
    return out


def _plot_runs(path, res, title):
    valves = list(res)
    defs = list(next(iter(res.values())))
    cols = [(v, d) for v in valves for d in defs]
    fig = report.new_figure((4.0 * len(cols), 11.0))
    for i, law in enumerate(LAW_KEYS):
        for j, (valve, definition) in enumerate(cols):
            d = DEFINITIONS[definition]
            r = res[valve][definition][law]
            ax = fig.add_subplot(4, len(cols), 2 * i * len(cols) + j + 1)
            ax_e = fig.add_subplot(4, len(cols), (2 * i + 1) * len(cols) + j + 1)
            for n, key in enumerate(('below', 'above')):
                run = r[key]
                step = run['step']
                leg = int(np.argmax(np.abs(step)))
                scale = float(np.max(np.abs(step)))
                label = f'{key}: K_v = {run["kv"]:.3g} 1/s'
                ax.plot(run['t'], run['deviation'][:, leg] / step[leg], lw=0.8, color=f'C{n}',
                        label=label)
                mids, amps = envelope(run['t'], run['deviation'], 0.0, d['window_s'])
                ax_e.semilogy(mids, amps / scale, '.-', ms=2, lw=0.8, color=f'C{n}', label=label)
            if definition == 'small_motion':
                ax_e.axhline(d['fraction'], color='k', lw=0.8, ls='--', label='criterion')
                t_end = d['duration_s']['platform' if len(step) > 1 else 'single_leg']
                ax_e.axvspan(t_end - d['window_s'], t_end, color='k', alpha=0.1)
            else:
                ax_e.axvspan(d['fit_from_s'], d['duration_s']['single_leg'], color='k',
                             alpha=0.07, label='fit window')
            ax.set_title(f'{law.upper()}, {valve}, {definition}', fontsize=9)
            ax.set_ylabel('leg deviation / step')
            ax_e.set_ylabel(f'{1e3 * d["window_s"]:g} ms detrended p2p / step')
            ax_e.set_xlabel('t [s]')
            for a in (ax, ax_e):
                a.grid(True, alpha=0.3)
                a.legend(fontsize=6)
    fig.suptitle(title)
    fig.tight_layout()
    report.save_figure(fig, path)


def _plot_limits(path, single, platform_res, an):
    fig = report.new_figure((11.0, 6.2))
    ax = fig.add_subplot(1, 1, 1)
    groups = [('single leg P', single, 'p', an['single_leg']),
              ('single leg PF', single, 'pf', an['single_leg'])]
    if platform_res:
        groups += [('platform P', platform_res, 'p', an['platform_exact_modes']),
                   ('platform PF', platform_res, 'pf', an['platform_exact_modes'])]
    bars = [('nominal', 'local', 'meas. local, preset valve'),
            ('nominal', 'small_motion', 'meas. 1 mm, preset valve'),
            ('critically_lapped', 'local', 'meas. local, U = 0'),
            ('critically_lapped', 'small_motion', 'meas. 1 mm, U = 0')]
    ana = [('parameters_md', 'analysis, half null K_c (as docs/preset.md)'),
           ('in_lap', 'analysis in the lap'),
           ('critically_lapped', 'analysis U = 0')]
    width = 0.11
    n_bar = len(bars) + len(ana)
    for g, (_label, res, law, table) in enumerate(groups):
        for b, (valve, definition, name) in enumerate(bars):
            if valve in res and definition in res[valve]:
                v = res[valve][definition][law]['kv_max']
                ax.bar(g + (b - n_bar / 2) * width, v, width, color=f'C{b}',
                       label=name if g == 0 else None)
        for a, (key, name) in enumerate(ana):
            v = table[key][law]
            ax.bar(g + (len(bars) + a - n_bar / 2) * width, v, width, color=f'C{len(bars) + a}',
                   hatch='//', alpha=0.6, label=name if g == 0 else None)
    ax.axhline(KV_REF, color='k', lw=0.8, ls='--', label='K_v = 40 1/s')
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels([g[0] for g in groups])
    ax.set_yscale('log')
    ax.set_ylabel('largest stable K_v [1/s]')
    ax.grid(True, axis='y', alpha=0.3)
    ax.legend(fontsize=7, ncol=4, loc='upper center', bbox_to_anchor=(0.5, -0.09))
    fig.tight_layout()
    report.save_figure(fig, path)


def run(platform, out_dir, args=None):
    """Measure every limit, write the JSON and the plots, return the summary.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param out_dir: output directory (created if needed).
    :param args: argparse namespace (``resolution``, ``no_platform``) or ``None``.
    """
    t_start = time.perf_counter()
    opts = options_from(args)
    out = report.ensure_out_dir(out_dir)
    single, an = measure_model(platform, 'single_leg', opts['resolution'])
    platform_res = None
    if opts['platform']:
        platform_res, _ = measure_model(platform, 'platform', opts['resolution'], an=an)
    _plot_runs(out / FILES['single_leg_plot'], single,
               'Single leg (heave-equivalent mass): just below / just above each limit')
    if platform_res:
        _plot_runs(out / FILES['platform_plot'], platform_res,
                   'Platform (exact legs): largest leg, just below / just above each limit')
    _plot_limits(out / FILES['limits_plot'], single, platform_res, an)
    summary = {
        'experiment': NAME,
        'paper': PAPER_CLAIM,
        'kv_definition': 'K_v = K_p K_q with K_q the flow gain just outside the lap '
                         f'({analysis.flow_gain(platform):.4g} m^2/s at home)',
        'kv_reference': KV_REF,
        'definitions': {k: v['description'] for k, v in DEFINITIONS.items()},
        'resolution': opts['resolution'],
        'single_leg': _strip(single),
        'platform': _strip(platform_res) if platform_res else None,
        'perturbation_platform': 'leg-space sum of the six oil-spring mode shapes, equal energy',
        'analysis': an,
        'probes': probes(platform),
        'claims': _claims(single, platform_res),
        'files': {k: v for k, v in FILES.items()
                  if k != 'platform_plot' or platform_res},
    }
    summary['runtime_s'] = time.perf_counter() - t_start
    report.write_json(Path(out) / FILES['data'], summary)
    return report.json_safe(summary)


def _limits(summary):
    """``(model, valve, definition, result)`` of every measured limit of a summary, in order."""
    for model in ('single_leg', 'platform'):
        for valve, defs in (summary.get(model) or {}).items():
            for definition, r in defs.items():
                yield model, valve, definition, r


def text_summary(summary):
    """A few lines for the terminal."""
    lines = ['gain-margin: largest stable K_v [1/s] (K_v = 40 <-> K_p = 21.6 1/m^2)']
    for model, valve, definition, r in _limits(summary):
        lines.append(f'  {model:10s} {valve:17s} {definition:12s} '
                     f'P {r["p"]["kv_max"]:7.1f}  PF {r["pf"]["kv_max"]:7.1f}  '
                     f'ratio {r["ratio"]:5.2f}')
    a = summary['analysis']['single_leg']
    for key in ('parameters_md', 'in_lap', 'critically_lapped'):
        lines.append(f'  analysis   {key:17s} P {a[key]["p"]:7.1f}  PF {a[key]["pf"]:7.1f}  '
                     f'ratio {a[key]["ratio"]:5.2f}')
    return '\n'.join(lines)


def report_section(summary, prefix=''):
    """Markdown section for a report."""
    lines = ['## Gain margin: plain P versus pressure feedback', '',
             f'> {summary["paper"]}', '',
             f'{summary["kv_definition"]}. Definitions:', '']
    for k, v in summary['definitions'].items():
        lines.append(f'* `{k}`: {v}')
    lines += ['']
    rows = [[model, valve, definition, report.fmt(r['p']['kv_max'], '.1f'),
             report.fmt(r['pf']['kv_max'], '.1f'), report.fmt(r['ratio'], '.2f'),
             report.fmt(r['margin_p'], '.2f'), report.fmt(r['margin_pf'], '.2f')]
            for model, valve, definition, r in _limits(summary)]
    lines.append(report.markdown_table(
        ['model', 'valve', 'definition', 'P K_v,max', 'PF K_v,max', 'PF / P', 'P margin @ 40',
         'PF margin @ 40'], rows, align='lllrrrrr'))
    lines += ['', f'![limits]({prefix}{FILES["limits_plot"]})', '']
    return '\n'.join(lines)
