# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart sweep SPEC.yaml --out DIR``: a parameter sweep of the closed loop (docs/sweeps.md).

The spec (:func:`stewart_sim.sweep.load_spec`) is checked first (an unknown field, a value
outside its range, an empty grid: one line, exit 2). The runs go to all local cores (``--workers
N`` to use fewer) or, with ``--scheduler tcp://host:port``, to a Dask distributed scheduler (an
unreachable one: one line, exit 2); the spec is the same either way. Every completed run is
appended to ``DIR/results.csv`` at once; started again on the same ``DIR``, the sweep skips the
runs already there (a killed sweep resumes where it stopped). A progress bar goes to stderr when
it is a terminal (``--no-progress`` turns it off). At the end: ``DIR/report.md``, the figures and
``DIR/summary.json``. Exit status 0; 1 when a run failed (its worker died ``retries + 1`` times).
"""

import sys
from pathlib import Path

from stewart_platform.app.argtypes import positive_float, positive_int

EXIT_FAILED_RUNS = 1


def configure_parser(parser):
    """Add the options of ``stewart sweep`` to ``parser``."""
    parser.add_argument('spec', metavar='SPEC.yaml', help='the sweep spec (docs/sweeps.md)')
    parser.add_argument('--out', required=True, metavar='DIR',
                        help='sweep directory: results.csv, report.md, figures (resumed if it '
                             "holds this spec's sweep)")
    parser.add_argument('--workers', type=positive_int, default=None, metavar='N',
                        help='local worker processes (default: every core)')
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='Dask distributed scheduler, e.g. tcp://127.0.0.1:8786 (default: '
                             'local cores)')
    parser.add_argument('--connect-timeout', type=positive_float, default=10.0, metavar='S',
                        help='how long to try to reach --scheduler [s] (default 10)')
    parser.add_argument('--limit', type=positive_int, default=None, metavar='N',
                        help='run at most N of the remaining runs, then report')
    parser.add_argument('--no-progress', action='store_true',
                        help='no progress bar (it is off anyway when stderr is not a terminal)')


def _progress_bar(total, enabled):
    if not enabled or total == 0 or not sys.stderr.isatty():
        return None, None
    import shutil

    from tqdm import tqdm
    cols = shutil.get_terminal_size((80, 24)).columns or 80   # a pty of size 0: 80
    bar = tqdm(total=total, file=sys.stderr, unit='run', ncols=cols)

    def update(done, remaining):
        bar.total = remaining
        bar.n = done
        bar.refresh()
    return bar, update


def command(args, platform):
    """Run ``stewart sweep`` (``platform``: the preset of --preset / --config)."""
    from stewart_sim import sweep, sweep_report
    spec = sweep.load_spec(args.spec)
    base = sweep.base_platform(spec, platform)
    sweep.check_points(spec, base)
    scheduler = None
    if args.scheduler is not None:
        scheduler = sweep.connect(args.scheduler, args.connect_timeout)
    n_todo = len(sweep.points(spec))
    bar, update = _progress_bar(n_todo, not args.no_progress)
    try:
        result = sweep.execute(spec, args.out, base=base, workers=args.workers,
                               scheduler=scheduler, progress=update, limit=args.limit)
    finally:
        if bar is not None:
            bar.close()
        if scheduler is not None:
            scheduler.close()
    summary = sweep_report.write_report(args.out, spec)
    out = Path(args.out)
    if args.json:
        from stewart_sim.report import dumps
        print(dumps({'command': 'sweep', 'out': str(out), 'run': result, 'summary': summary}))
    else:
        print(f'sweep {spec["name"]}: {result["total"]} runs, {result["skipped"]} already done, '
              f'ran {result["ran"]} in {result["wall_s"]:.1f} s ({result["ok"]} ok, '
              f'{result["errors"]} errors, {result["failed"]} failed)')
        print(f'table: {out / sweep.FILES["results"]}')
        print(f'report: {out / sweep_report.REPORT_FILES["report"]}')
    if summary['failed']:
        print(f'stewart: {summary["failed"]} run(s) failed: their workers died (see the report)',
              file=sys.stderr)
        return EXIT_FAILED_RUNS
    return 0
