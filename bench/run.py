#!/usr/bin/env python3
# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Run the model and plant benchmarks and print each figure against its baseline and target.

    python bench/run.py                 # full run (well under 2 minutes)
    python bench/run.py --quick         # small sizes, a few seconds (the smoke test uses this)
    python bench/run.py --json out.json # also write every figure as JSON

Always exits 0 when the benchmarks ran: a missed target is reported, not an error (timings on a
shared machine are not pass/fail material). See bench/README.md.
"""

import argparse
import json
import os
import platform as host
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
try:
    import stewart_platform  # noqa: F401  (installed, e.g. the make venv)
except ImportError:  # a bare checkout: use the source tree
    sys.path.insert(1, str(HERE.parent))

import bench_cueing as bc  # noqa: E402
import bench_model as bm  # noqa: E402
import bench_plant as bp  # noqa: E402
import numba  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402

from stewart_platform.preset import load_preset  # noqa: E402

#: Sizes: full run and --quick.
SIZES = {
    'full': dict(ik_batch=1_000_000, ik_loop=20_000, fk_samples=10_000, fk_ls_stride=20,
                 id_batch=100_000, id_loop=2_000, plant_s=5.0, plant_baseline_s=0.05,
                 batch_n=100, batch_s=1.0, cueing_steps=1000, repeat=5),
    'quick': dict(ik_batch=20_000, ik_loop=1_000, fk_samples=1_000, fk_ls_stride=50,
                  id_batch=2_000, id_loop=100, plant_s=0.2, plant_baseline_s=0.01,
                  batch_n=4, batch_s=0.05, cueing_steps=100, repeat=3),
}

#: Targets of the issue.
IK_MIN_POSES_PER_S = 2.0e6
FK_MAX_US = 20.0
ID_MAX_US = 5.0
PLANT_MIN_REALTIME = 20.0
BATCH_MIN_PLATFORM_S_PER_S = 200.0


def _fmt(x, digits=3):
    if x >= 1e5:
        return f'{x:.{digits}g}'.replace('e+0', 'e').replace('e+', 'e')
    return f'{x:.{digits}g}' if x < 100 else f'{x:.0f}'


def _table(header, rows):
    widths = [max(len(str(r[i])) for r in [header] + rows) for i in range(len(header))]
    line = '  '.join(f'{{:<{w}}}' if i == 0 else f'{{:>{w}}}' for i, w in enumerate(widths))
    print('  ' + line.format(*header))
    print('  ' + '  '.join('-' * w for w in widths))
    for r in rows:
        print('  ' + line.format(*r))


def report_ik(r):
    c = r['cases']
    print(f"\n[1] Inverse kinematics, leg lengths of random poses "
          f"(batched N={r['n_batch']:,}, per-pose loop N={r['n_loop']:,})")
    rows = []
    for name, label in (('batched', 'K.leg_lengths, one batched call'),
                        ('vectorised', 'numpy vectorised (reference)'),
                        ('loop', 'per-pose numpy loop (baseline)')):
        x = c[name]
        ratio = 'x 1 (baseline)' if name == 'loop' else \
            f"x {_fmt(x['speedup_vs_loop_best'])} (median x {_fmt(x['speedup_vs_loop_median'])})"
        rows.append((label, _fmt(x['poses_per_s_best']), _fmt(x['poses_per_s_median']),
                     f"{x['us_per_pose_best']:.3g}", ratio))
    _table(('case', 'poses/s best', 'median', 'us/pose', 'speed-up vs loop'), rows)
    print(f"  agreement with K.leg_lengths: loop {r['max_abs_diff_loop_m']:.1e} m, "
          f"vectorised {r['max_abs_diff_vectorised_m']:.1e} m")


def report_fk(r):
    c = r['cases']
    print(f"\n[2] Forward kinematics, warm solves along a 1 kHz trajectory ({r['amplitude']}, "
          f"{r['n_samples']:,} samples;\n    least_squares on every "
          f"{r['n_samples'] // r['n_least_squares']}th sample: {r['n_least_squares']:,} solves)")
    rows = []
    labels = (('per_call', '(a) K.forward_kinematics per call, guess=previous pose'),
              ('batch', '(b) one batch call, warm-started inside'),
              ('kernel_per_call', '    diagnostic: (a) minus the Python wrapper'),
              ('least_squares', "scipy least_squares(method='lm') (baseline)"))
    for name, label in labels:
        if name not in c:
            continue
        x = c[name]
        ratio = 'x 1 (baseline)' if name == 'least_squares' else \
            f"x {_fmt(x['speedup_vs_least_squares_best'])}"
        if 'iterations_mean' in x:
            its = f"{x['iterations_mean']:.2f} / {x['iterations_max']}"
        elif 'nfev_mean' in x:
            its = f"nfev {x['nfev_mean']:.1f} / {x['nfev_max']}"
        else:
            its = '-'
        acc = (f"{x['max_pos_err_m']:.1e} m, {x['max_ang_err_deg']:.1e} deg"
               if 'max_pos_err_m' in x else '-')
        rows.append((label, f"{x['us_per_solve_best']:.3g}", f"{x['us_per_solve_median']:.3g}",
                     ratio, its, acc))
    _table(('case', 'us/solve best', 'median', 'vs least_squares', 'iter mean/max',
            'max error vs true pose'), rows)
    pc = c['per_call']
    print(f"  (a) single-call latency: p50 {pc['latency_us_p50']:.3g} us, p99 "
          f"{pc['latency_us_p99']:.3g} us, max {pc['latency_us_max']:.3g} us; not converged: "
          f"(a) {pc['n_not_converged']}, (b) {c['batch']['n_not_converged']}, "
          f"least_squares {c['least_squares']['n_not_converged']}")


def report_id(r):
    c = r['cases']
    print(f"\n[3] Inverse dynamics per pose, random states "
          f"(batched N={r['n_batch']:,}, per-pose numpy eq. 14 N={r['n_loop']:,})")
    rows = []
    for name, label in (('legs=none', "D.inverse_dynamics legs='none' (eq. 14)"),
                        ('legs=paper', "D.inverse_dynamics legs='paper' (eq. 13)"),
                        ('legs=exact', "D.inverse_dynamics legs='exact'"),
                        ('numpy_loop', 'per-pose numpy eq. 14 (baseline)')):
        x = c[name]
        ratio = 'x 1 (baseline)' if name == 'numpy_loop' else \
            f"x {_fmt(x['speedup_vs_numpy_loop_best'])}"
        rows.append((label, f"{x['us_per_pose_best']:.3g}", f"{x['us_per_pose_median']:.3g}",
                     ratio))
    _table(('case', 'us/pose best', 'median', 'speed-up vs numpy loop'), rows)
    print(f"  baseline agrees with legs='none' to {r['baseline_max_rel_diff_vs_legs_none']:.1e} "
          "(relative); 'paper'/'exact' solve a larger model than the baseline")


def report_plant(r, b):
    c = r['cases']
    print(f"\n[4] Plant, one platform: {r['sim_seconds']:g} s simulated, RK4 {r['substeps']} "
          f"steps of {r['step_s'] * 1e6:.0f} us per 1 ms period (baseline: "
          f"{r['baseline_sim_seconds']:g} s)")
    rows = []
    for name, label in (('compiled', 'Plant.simulate (compiled integrator)'),
                        ('python_rk4', 'Python-loop RK4 over Plant.rhs (baseline)')):
        x = c[name]
        ratio = 'x 1 (baseline)' if name == 'python_rk4' else \
            f"x {_fmt(x['speedup_vs_python_rk4_best'])}"
        rows.append((label, _fmt(x['realtime_factor_best']), _fmt(x['realtime_factor_median']),
                     f"{x['us_per_period_best']:.3g}", ratio))
    _table(('case', 'x real time best', 'median', 'us/period', 'speed-up'), rows)
    print(f"  baseline agrees to {r['baseline_max_abs_diff_length_m']:.1e} m of leg length")
    c = b['cases']
    print(f"\n[5] Plant batch: {b['n_plants']} platforms (bulk modulus, valve bandwidth, payload "
          f"varied), {b['sim_seconds']:g} s each, {b['substeps']} steps per period")
    rows = []
    for name, label in (('batch', 'PlantBatch.simulate (prange)'),
                        ('sequential', 'Plant.simulate one by one (baseline)')):
        x = c[name]
        ratio = 'x 1 (baseline)' if name == 'sequential' else \
            f"x {_fmt(x['speedup_vs_sequential_best'])}"
        rows.append((label, _fmt(x['platform_s_per_s_best']),
                     _fmt(x['platform_s_per_s_median']), ratio))
    _table(('case', 'platform-s/s best', 'median', 'speed-up'), rows)


def targets(res):
    """The issue's targets, judged on the best of N (the median shown beside it)."""
    ik = res['ik']['cases']['batched']
    fk = res['fk']['cases']
    idc = res['id']['cases']
    out = [
        dict(name='IK batched throughput (K.leg_lengths)', unit='poses/s', op='>=',
             target=IK_MIN_POSES_PER_S, best=ik['poses_per_s_best'],
             median=ik['poses_per_s_median']),
        dict(name='FK warm solve, (a) per call from Python', unit='us', op='<=', target=FK_MAX_US,
             best=fk['per_call']['us_per_solve_best'],
             median=fk['per_call']['us_per_solve_median']),
        dict(name='FK warm solve, (b) batch trajectory call', unit='us', op='<=', target=FK_MAX_US,
             best=fk['batch']['us_per_solve_best'], median=fk['batch']['us_per_solve_median']),
        dict(name="ID legs='paper' batched", unit='us/pose', op='<=', target=ID_MAX_US,
             best=idc['legs=paper']['us_per_pose_best'],
             median=idc['legs=paper']['us_per_pose_median']),
        dict(name="ID legs='exact' batched", unit='us/pose', op='<=', target=ID_MAX_US,
             best=idc['legs=exact']['us_per_pose_best'],
             median=idc['legs=exact']['us_per_pose_median']),
        dict(name='plant, one platform', unit='x real time', op='>=', target=PLANT_MIN_REALTIME,
             best=res['plant']['cases']['compiled']['realtime_factor_best'],
             median=res['plant']['cases']['compiled']['realtime_factor_median']),
        dict(name='plant batch', unit='platform-s/s', op='>=', target=BATCH_MIN_PLATFORM_S_PER_S,
             best=res['batch']['cases']['batch']['platform_s_per_s_best'],
             median=res['batch']['cases']['batch']['platform_s_per_s_median']),
    ]
    for t in out:
        ok = (lambda v: v >= t['target']) if t['op'] == '>=' else (lambda v: v <= t['target'])
        t['met'] = bool(ok(t['best']))
        t['met_by_median'] = bool(ok(t['median']))
    return out


def report_targets(tg):
    print('\nTargets (judged on the best of N; median beside it)')
    rows = []
    for t in tg:
        met = 'yes' if t['met'] else 'NO'
        if t['met'] != t['met_by_median']:
            met += ' (median: ' + ('yes' if t['met_by_median'] else 'no') + ')'
        rows.append((t['name'], f"{t['op']} {_fmt(t['target'])} {t['unit']}", _fmt(t['best']),
                     _fmt(t['median']), met))
    _table(('target', 'required', 'best', 'median', 'met'), rows)
    fk = [t for t in tg if t['name'].startswith('FK')]
    paths = [t['name'].split(', ', 1)[1] for t in fk if t['met']]
    print('  FK <= 20 us per warm solve: ' + (f"met by {' and '.join(paths)}" if paths
                                              else 'met by no path'))


def meta(quick, sizes):
    return {'quick': quick, 'sizes': sizes, 'python': sys.version.split()[0],
            'numpy': np.__version__, 'scipy': scipy.__version__, 'numba': numba.__version__,
            'machine': host.machine(), 'processor': host.processor() or host.machine(),
            'cpu_count': os.cpu_count(), 'loadavg_start': list(os.getloadavg()),
            'timer': 'time.perf_counter', 'statistic': 'best of N judged, median reported',
            'date_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='small sizes (a few seconds)')
    ap.add_argument('--json', metavar='FILE', help='write all figures as JSON to FILE')
    ap.add_argument('--repeat', type=int, help='timed repeats per case (default 5, quick 3)')
    args = ap.parse_args(argv)
    sizes = dict(SIZES['quick' if args.quick else 'full'])
    if args.repeat:
        sizes['repeat'] = max(1, args.repeat)

    t_start = time.perf_counter()
    info = meta(args.quick, sizes)
    print(f"stewart_platform model benchmarks{' (--quick)' if args.quick else ''}: "
          f"python {info['python']}, numpy {info['numpy']}, scipy {info['scipy']}, numba "
          f"{info['numba']}, {info['cpu_count']} CPUs, load {info['loadavg_start'][0]:.2f}")
    print(f"each case: warm-up call, then {sizes['repeat']} timed rounds interleaved with its "
          "baseline; ratios are baseline time / case time in this run")
    pl = load_preset()
    res = {'meta': info}
    res['ik'] = bm.bench_ik(pl, sizes['ik_batch'], sizes['ik_loop'], sizes['repeat'])
    report_ik(res['ik'])
    res['fk'] = bm.bench_fk(pl, sizes['fk_samples'], sizes['fk_ls_stride'], sizes['repeat'])
    report_fk(res['fk'])
    res['id'] = bm.bench_id(pl, sizes['id_batch'], sizes['id_loop'], sizes['repeat'])
    report_id(res['id'])
    res['plant'] = bp.bench_single(pl, sizes['plant_s'], sizes['plant_baseline_s'],
                                   sizes['repeat'])
    res['batch'] = bp.bench_batch(pl, sizes['batch_n'], sizes['batch_s'], sizes['repeat'])
    report_plant(res['plant'], res['batch'])
    res['cueing'] = bc.bench_engine(pl, sizes['cueing_steps'], sizes['repeat'])
    bc.report_engine(res['cueing'])
    res['targets'] = targets(res)
    report_targets(res['targets'])
    res['meta']['wall_s'] = time.perf_counter() - t_start
    res['meta']['loadavg_end'] = list(os.getloadavg())
    print(f"\ntotal {res['meta']['wall_s']:.1f} s")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + '\n')
        print(f'figures written to {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
