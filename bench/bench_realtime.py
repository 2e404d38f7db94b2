#!/usr/bin/env python3
# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The 1 kHz wall-clock loop: each real-time lever measured, lockstep and ping-pong beside it.

    python bench/bench_realtime.py                  # levers 10 s each, the final set-up 60 s
    python bench/bench_realtime.py --quick          # levers 3 s, final 10 s
    python bench/bench_realtime.py --json out.json

Every case is ``stewart run``'s machinery (:mod:`stewart_platform.app.bringup`): the trajectory,
kinematics, controller and plant nodes as processes, the 1 Hz 0.05 m x-sine, a monitor. Measured
in the same run:

* baselines: a bare two-process ping-pong of Float64MultiArray (the loop's message sizes and
  QoS, EventsExecutor; ``bench_ros.ping_pong``) and lockstep (deterministic, the x error
  amplitude every realtime case is compared with);
* realtime, one lever added at a time: ``SCHED_FIFO`` (``--realtime-priority``), the plant's
  sleep-then-spin tick (``tick: spin``), manual garbage collection in the loop (``tick_gc:
  manual``; every process freezes its start-up heap anyway), the controller and the plant
  composed into one process (``compose``), fewer wake-ups of the other nodes (``/clock`` and
  ``platform_pose`` every 10th sample, no FK estimate in the kinematics node);
* lockstep with the levers that apply to it (composed, ``SCHED_FIFO``) against the ping-pong.

Targets (issue 9), judged on the final set-up: missed deadlines (tick periods > 1.5 T_s) at most
0.01 % of the ticks, held commands (ticks without a fresh command) at most 0.1 %, p99 tick
period at most 1.1 ms (whole run), x error amplitude within 10 % of lockstep's; lockstep wall
time per sample at most 1.5 x the ping-pong round trip. Always exits 0 when the benchmark ran
(timings on a shared machine are reported, not asserted).
"""

import argparse
import json
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
try:
    import stewart_platform  # noqa: F401
except ImportError:
    sys.path.insert(1, str(HERE.parent))

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '96')

import bench_ros  # noqa: E402

#: Targets of the issue.
MISSED_MAX = 1e-4
HELD_MAX = 1e-3
P99_MAX_S = 1.1e-3
X_ERROR_TOLERANCE = 0.10
LOCKSTEP_PING_PONG_MAX = 1.5
PRIORITY = 80

FEWER_WAKEUPS = {'plant_node': [('clock_every_n', '10'), ('pose_every_n', '10')],
                 'kinematics_node': [('estimate_pose', 'false')]}


def _merge(*extras):
    out = {}
    for extra in extras:
        for node, params in extra.items():
            out.setdefault(node, []).extend(params)
    return out


#: The realtime cases, one lever added at a time: (name, RunConfig options).
LEVERS = [
    ('timer tick (today)', {}),
    ('+ SCHED_FIFO', {'realtime_priority': PRIORITY}),
    ('+ sleep-then-spin tick', {'realtime_priority': PRIORITY, 'tick': 'spin'}),
    ('+ manual gc in the loop', {'realtime_priority': PRIORITY, 'tick': 'spin',
                                 'extra_params': {'plant_node': [('tick_gc', 'manual')]}}),
    ('+ plant and controller composed', {'realtime_priority': PRIORITY, 'tick': 'spin',
                                         'compose': True,
                                         'extra_params': {'plant_node': [('tick_gc',
                                                                          'manual')]}}),
    ('+ fewer wake-ups', {'realtime_priority': PRIORITY, 'tick': 'spin', 'compose': True,
                          'extra_params': _merge({'plant_node': [('tick_gc', 'manual')]},
                                                 FEWER_WAKEUPS)}),
]


def realtime_figures(fig, diag):
    """The realtime figures of one run from the plant's diagnostics (whole run)."""
    ticks = int(float(diag.get('tick periods (run)', 0))) or 1
    missed = int(float(diag.get('missed deadlines (run)', 0)))
    held = int(float(diag.get('late commands', 0)))
    return {'ticks': ticks, 'missed': missed, 'missed_fraction': missed / ticks,
            'held': held, 'held_fraction': held / ticks,
            'p99_run_s': float(diag.get('period p99 (run) [s]', 'nan')),
            'p99_last_s': float(diag.get('period p99 [s]', 'nan')),
            'max_last_s': float(diag.get('period max [s]', 'nan')),
            'timeouts': int(float(diag.get('timeouts', 0))),
            'x_error_amplitude_m': fig['x_error_amplitude_m'],
            'samples_seen': fig['samples']}


def run_realtime(platform, preset_file, tag, duration, options):
    from stewart_platform.errors import StewartError
    try:
        fig, res = bench_ros.run_case(platform, preset_file, tag, mode='realtime',
                                      duration_s=duration, executor='events', **options)
    except StewartError as exc:                  # a case that failed is reported, not fatal
        return {'failed': str(exc), 'ticks': 0, 'missed_fraction': float('nan'),
                'held_fraction': float('nan'), 'p99_run_s': float('nan'),
                'x_error_amplitude_m': float('nan'), 'exit_codes_ok': False}
    out = realtime_figures(fig, res.plant_diag)
    out['exit_codes_ok'] = fig['exit_codes_ok']
    return out


def _verdict(ok):
    return 'met' if ok else 'MISSED'


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='levers 3 s, final 10 s')
    ap.add_argument('--lever-duration', type=float, default=None, help='s per lever case')
    ap.add_argument('--duration', type=float, default=None, help='s of the final set-up')
    ap.add_argument('--pings', type=int, default=None)
    ap.add_argument('--json', metavar='FILE')
    args = ap.parse_args(argv)

    from stewart_platform.preset import config_dir, load_preset
    platform = load_preset()
    preset_file = config_dir() / 'ubc_1997.yaml'
    lever_s = args.lever_duration or (3.0 if args.quick else 10.0)
    final_s = args.duration or (10.0 if args.quick else 60.0)
    pings = args.pings or (1000 if args.quick else 3000)
    tag = f'rt{os.getpid()}'
    load0 = os.getloadavg()
    out = {'meta': {'cpus': os.cpu_count(), 'loadavg_start': load0, 'lever_s': lever_s,
                    'final_s': final_s, 'domain_id': os.environ['ROS_DOMAIN_ID']}}
    print(f'Real-time benchmark (ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]}, '
          f'{os.cpu_count()} CPUs, load average {load0[0]:.1f})')

    pp = bench_ros.ping_pong('events', pings, f'/{tag}_pp')
    out['ping_pong'] = pp
    print(f'\nping-pong (two processes, events): median {pp["median_us"]:.0f} us, '
          f'p99 {pp["p99_us"]:.0f} us, mean {pp["mean_us"]:.0f} us')

    print(f'\nLockstep, {final_s:g} s of sim time')
    out['lockstep'] = {}
    # the deterministic recipe (sync: the trajectory at the plant rate, sync_setpoints): the
    # tracking every realtime case is compared with (without it the trajectory node's poses
    # race the lockstep plant and the error measures that race)
    lockstep_cases = [('separate processes (today)', {'sync': True}),
                      ('composed + SCHED_FIFO', {'sync': True, 'compose': True,
                                                 'realtime_priority': PRIORITY})]
    for i, (name, options) in enumerate(lockstep_cases):
        fig, _ = bench_ros.run_case(platform, preset_file, f'{tag}_ls{i}', mode='lockstep',
                                    duration_s=final_s if i == 0 else min(final_s, 10.0),
                                    executor='events', **options)
        ratio = fig['wall_per_sample_s'] * 1e6 / pp['mean_us']
        out['lockstep'][name] = {'wall_per_sample_s': fig['wall_per_sample_s'],
                                 'ratio_vs_ping_pong': ratio,
                                 'x_error_amplitude_m': fig['x_error_amplitude_m']}
        print(f'  {name:34s} {1e3 * fig["wall_per_sample_s"]:.3f} ms per sample, '
              f'x {ratio:.2f} ping-pong, x error amplitude '
              f'{1e3 * fig["x_error_amplitude_m"]:.3f} mm')
    x_ref = out['lockstep']['separate processes (today)']['x_error_amplitude_m']

    head = (f'  {"set-up":34s} {"ticks":>7s} {"missed":>8s} {"held":>8s} {"p99 [ms]":>9s} '
            f'{"x err [mm]":>10s} {"vs lockstep":>11s}')
    print(f'\nRealtime levers, {lever_s:g} s each (missed / held: fraction of the ticks)')
    print(head)
    out['levers'] = {}

    def row(name, r):
        dx = r['x_error_amplitude_m'] / x_ref - 1.0
        r['x_error_vs_lockstep'] = dx
        if 'failed' in r:
            print(f'  {name:34s} FAILED: {r["failed"]}')
            return
        print(f'  {name:34s} {r["ticks"]:7d} {100 * r["missed_fraction"]:7.3f}% '
              f'{100 * r["held_fraction"]:7.3f}% {1e3 * r["p99_run_s"]:9.3f} '
              f'{1e3 * r["x_error_amplitude_m"]:10.3f} {100 * dx:+10.1f}%')

    for i, (name, options) in enumerate(LEVERS):
        r = run_realtime(platform, preset_file, f'{tag}_lv{i}', lever_s, options)
        out['levers'][name] = r
        row(name, r)

    final_name, final_options = LEVERS[-1]
    print(f'\nFinal set-up ({final_name[2:]}, every lever), {final_s:g} s')
    print(head)
    r = run_realtime(platform, preset_file, f'{tag}_final', final_s, final_options)
    out['final'] = r
    row('all levers', r)
    ls = out['lockstep']['composed + SCHED_FIFO']
    targets = [('missed deadlines <= 0.01 %', r['missed_fraction'] <= MISSED_MAX),
               ('held commands <= 0.1 %', r['held_fraction'] <= HELD_MAX),
               ('p99 tick period <= 1.1 ms', r['p99_run_s'] <= P99_MAX_S),
               ('x error within 10 % of lockstep', abs(r['x_error_vs_lockstep']) <=
                X_ERROR_TOLERANCE),
               ('lockstep <= 1.5 x ping-pong', ls['ratio_vs_ping_pong'] <=
                LOCKSTEP_PING_PONG_MAX)]
    out['targets'] = dict(targets)
    print('\nTargets')
    for name, ok in targets:
        print(f'  {name:36s} {_verdict(ok)}')
    out['meta']['loadavg_end'] = os.getloadavg()
    print(f'\nload average at the end {out["meta"]["loadavg_end"][0]:.1f}')
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2, default=str))
        print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
