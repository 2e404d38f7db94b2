#!/usr/bin/env python3
# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Sweep throughput: platform-seconds simulated per wall second, local cores against Dask.

    python bench/bench_sweep.py              # 12 runs of 2 s each per executor
    python bench/bench_sweep.py --runs 4     # quicker
    python bench/bench_sweep.py --json out.json

One spec (x-sine probe, ``--sim-s`` seconds per run, ``--runs`` runs over the bulk-modulus
ratio), run in the same process one after the other by: one run in this process
(``run_point``, the baseline: no executor), the local pool with two workers, and a two-worker
``distributed.LocalCluster`` (loopback only). Figures: platform-seconds per second (sim seconds of
all runs over the sweep's wall time), the ratio to the baseline's single-core rate, and the
overhead per run (wall time minus the runs' own time spread over the workers, per run: the
spawning of workers, the scheduling, the table). Timings are not pass/fail; see bench/README.md.
"""

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
try:
    import stewart_platform  # noqa: F401
except ImportError:
    sys.path.insert(0, str(HERE.parent))

from stewart_sim import sweep  # noqa: E402


def _spec(runs, sim_s):
    ratios = [0.8 + 0.4 * i / max(1, runs - 1) for i in range(runs)]
    return sweep.validate_spec({'name': 'bench', 'probes': ['x_sine'],
                                'options': {'x_sine_duration_s': sim_s,
                                            'x_sine_settle_s': sim_s - 1.0},
                                'grid': {'law.bulk_modulus_ratio': ratios}}, 'bench')


def _figures(result, rows, workers):
    own = sum(float(r['wall_s']) for r in rows)
    wall = result['wall_s']
    return {'platform_s_per_s': result['sim_s'] / wall, 'wall_s': wall,
            'runs': result['ran'], 'run_own_s_mean': own / max(1, len(rows)),
            'overhead_per_run_s': (wall - own / workers) / max(1, len(rows))}


def main(argv=None):
    """Run the benchmark; prints a table, exits 0."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--runs', type=int, default=12)
    ap.add_argument('--sim-s', type=float, default=2.0)
    ap.add_argument('--json', default=None)
    args = ap.parse_args(argv)
    spec = _spec(args.runs, args.sim_s)
    base = sweep.base_platform(spec)
    pts = sweep.points(spec)
    out = {'meta': {'cpus': os.cpu_count(), 'load_start': os.getloadavg(),
                    'runs': args.runs, 'sim_s_per_run': args.sim_s}}
    sweep.run_point(spec, pts[0], 0, base)            # numba caches warm
    t0 = time.perf_counter()
    sweep.run_point(spec, pts[0], 0, base)
    one = time.perf_counter() - t0
    out['baseline_in_process'] = {'platform_s_per_s': args.sim_s / one, 'wall_s': one}
    import pandas as pd
    with tempfile.TemporaryDirectory() as tmp:
        res = sweep.execute(spec, Path(tmp) / 'local', base=base, workers=2)
        rows = pd.read_csv(Path(tmp) / 'local' / 'results.csv').to_dict('records')
        out['local_2_workers'] = _figures(res, rows, 2)
        from distributed import Client, LocalCluster
        t_start = time.perf_counter()
        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host='127.0.0.1',
                          dashboard_address=None) as lc, Client(lc) as client:
            res = sweep.execute(spec, Path(tmp) / 'dask', base=base, scheduler=client)
            res['wall_s'] = time.perf_counter() - t_start       # with the cluster's start
            rows = pd.read_csv(Path(tmp) / 'dask' / 'results.csv').to_dict('records')
            out['dask_2_workers'] = _figures(res, rows, 2)
            res = sweep.execute(spec, Path(tmp) / 'dask_warm', base=base, scheduler=client)
            rows = pd.read_csv(Path(tmp) / 'dask_warm' / 'results.csv').to_dict('records')
            out['dask_2_workers_warm'] = _figures(res, rows, 2)
    out['meta']['load_end'] = os.getloadavg()
    ref = out['baseline_in_process']['platform_s_per_s']
    print(f'sweep throughput, {args.runs} runs x {args.sim_s:g} s of x-sine '
          f'(load {out["meta"]["load_start"][0]:.1f} -> {out["meta"]["load_end"][0]:.1f})')
    print(f'  {"executor":26s} {"platform-s/s":>12s} {"x baseline":>10s} {"wall [s]":>9s} '
          f'{"overhead/run [s]":>16s}')
    print(f'  {"one run in process":26s} {ref:12.2f} {1.0:10.2f} {one:9.2f} {"-":>16s}')
    for key, label in (('local_2_workers', 'local pool, 2 workers'),
                       ('dask_2_workers', 'Dask LocalCluster, 2'),
                       ('dask_2_workers_warm', 'the same cluster, warm')):
        f = out[key]
        print(f'  {label:26s} {f["platform_s_per_s"]:12.2f} {f["platform_s_per_s"] / ref:10.2f} '
              f'{f["wall_s"]:9.2f} {f["overhead_per_run_s"]:16.3f}')
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
