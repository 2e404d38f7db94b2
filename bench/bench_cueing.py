#!/usr/bin/env python3
# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The cueing node's cost per sample: the ROS-free engine (classical and MPC washout) and the node.

    python bench/bench_cueing.py                 # engine 1000 steps per round, node 300
    python bench/bench_cueing.py --quick         # a few seconds
    python bench/bench_cueing.py --no-node       # the ROS-free cases only
    python bench/bench_cueing.py --json out.json

Cases (each round interleaved with the baselines, best of N and median, ``timing.compare``):

* :class:`stewart_control.cueing.CueingEngine` per cueing sample, ``algorithm`` ``classical``
  and ``mpc`` (the defaults of ``config/cueing/default.yaml``, 100 Hz): one ``sample`` (the
  input check) and one ``step`` (scaling, washout, the pose at the head, fade, the workspace
  limit through the IK, the rate limits), along the built-in ``demo`` manoeuvre (lane change,
  braking, bump, rumble: 20 s), enabled from the first step, the engine's state carried over
  from round to round (it loops the manoeuvre);
* the per-step latency of each (p50, p99, max over one pass of ``steps`` steps): the MPC
  re-plans once per horizon step (every 5th cueing step by default), so its cost comes in
  spikes;
* the node in process (``--node``, default on when rclpy imports): a
  :class:`stewart_control.cueing_node.CueingNode` (``source: maneuver``), its per-step method
  called directly (the engine step plus building and publishing ``pose_command`` and
  ``cueing_input``; no executor, no subscriber).

Each case is timed twice, round-robin with the baselines: on the wall clock (``timing.compare``)
and in the process's CPU time (:func:`cpu_compare`), which does not count the waits for a core
on a machine shared with other work.

Baselines measured in the same run: one inverse-kinematics solve of one pose from Python
(``stewart_platform.kinematics.leg_lengths``) and one control period of the plant as the plant
node runs it (``Plant.step_zoh`` then ``Plant.leg_state``, 1 ms of simulated time). ``run.py``
runs the ROS-free cases as its benchmark 6. Always exits 0 when the benchmark ran (timings on a
shared machine are reported, not asserted). See bench/README.md.
"""

import argparse
import json
import os
import sys
import time
from pathlib import Path

# the MPC's small matrix products: one BLAS thread, as the cueing node sets it
os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
try:
    import stewart_platform  # noqa: F401
except ImportError:
    sys.path.insert(1, str(HERE.parent))

import numpy as np  # noqa: E402
from timing import compare  # noqa: E402

from stewart_control import vehicle_motion  # noqa: E402
from stewart_control.cueing import ALGORITHMS, CueingEngine  # noqa: E402
from stewart_platform.kinematics import leg_lengths  # noqa: E402
from stewart_sim.plant import Plant  # noqa: E402

SIZES = {'full': dict(cueing_steps=1000, node_steps=300, repeat=5),
         'quick': dict(cueing_steps=200, node_steps=100, repeat=3)}


class _EngineLoop:
    """A cueing engine stepped along a manoeuvre that loops (the state carries over)."""

    def __init__(self, platform, algorithm, motion):
        self.engine = CueingEngine(platform, {'algorithm': algorithm})
        self.dt = self.engine.dt
        self.f = motion.specific_force
        self.w = motion.angular_velocity
        self.k = 0
        self.engine.enable(True, 0.0)

    def step(self):
        k = self.k
        i = k % len(self.f)
        t = k * self.dt
        self.engine.sample(t, self.f[i], self.w[i])
        pose = self.engine.step(t)
        self.k = k + 1
        return pose

    def run(self, n):
        for _ in range(n):
            self.step()


def cpu_compare(cases, repeat):
    """Like ``timing.compare`` with the process's CPU time (``time.process_time``) instead of
    the wall clock: on a machine shared with other work a process waits for a core, which the
    wall clock counts and the CPU time does not. Returns ``{name: best CPU time per item [s]}``.
    """
    for fn, _ in cases.values():
        fn()
    best = {name: float('inf') for name in cases}
    for _ in range(repeat):
        for name, (fn, items) in cases.items():
            t0 = time.process_time()
            fn()
            best[name] = min(best[name], (time.process_time() - t0) / items)
    return best


def _latency_us(fn, n):
    """Per-call wall times [us] of ``n`` calls: p50, p99, max."""
    lat = np.empty(n)
    for j in range(n):
        t0 = time.perf_counter()
        fn()
        lat[j] = time.perf_counter() - t0
    lat *= 1e6
    return {'p50_us': float(np.percentile(lat, 50)), 'p99_us': float(np.percentile(lat, 99)),
            'max_us': float(np.max(lat))}


def _baselines(platform, n):
    """The two baselines as ``compare`` cases, and the numbers they compute (checked)."""
    geo = platform.geometry
    home = np.array(geo.home_pose, dtype=np.float64)
    rng = np.random.default_rng(3)
    poses = home + rng.uniform(-1.0, 1.0, (n, 6)) * np.array([0.05, 0.05, 0.03, 0.05, 0.05,
                                                              0.05])

    def ik():
        for j in range(n):
            leg_lengths(geo, poses[j])

    plant = Plant(platform)
    x0, u0 = plant.equilibrium()
    x = x0.copy()

    def plant_period():
        for _ in range(n):
            plant.step_zoh(x, u0)
            plant.leg_state(x)

    # the baselines compute what the library computes: one IK pose against the batched call
    ik_diff = float(np.max(np.abs(np.array([leg_lengths(geo, p) for p in poses[:50]]) -
                                  leg_lengths(geo, poses[:50]))))
    return {'ik_one_pose': (ik, n), 'plant_period': (plant_period, n)}, ik_diff


def bench_engine(platform, steps, repeat):
    """The engine per sample, classical and MPC, against the baselines; a JSON-ready dict."""
    motion = vehicle_motion.maneuver('demo', 100.0)
    loops = {alg: _EngineLoop(platform, alg, motion) for alg in ALGORITHMS}
    cases, ik_diff = _baselines(platform, steps)
    for alg, lp in loops.items():
        cases[alg] = (lambda lp=lp: lp.run(steps), steps)
    timings = compare(cases, repeat)
    cpu = cpu_compare(cases, repeat)
    base_ik, base_plant = timings['ik_one_pose'], timings['plant_period']
    out = {'steps_per_round': steps, 'repeat': repeat, 'rate_hz': 100.0,
           'baseline_ik_max_abs_diff_m': ik_diff, 'cases': {}}
    for name, tm in timings.items():
        c = {'us_per_sample_best': tm.best_per_item * 1e6,
             'us_per_sample_median': tm.median_per_item * 1e6,
             'x_ik_one_pose_best': tm.best_per_item / base_ik.best_per_item,
             'x_plant_period_best': tm.best_per_item / base_plant.best_per_item,
             'cpu_us_per_sample_best': cpu[name] * 1e6,
             'cpu_x_ik_one_pose': cpu[name] / cpu['ik_one_pose'],
             'cpu_x_plant_period': cpu[name] / cpu['plant_period'],
             'timing': tm.as_dict(1e6, 'us')}
        if name in loops:
            lp = loops[name]
            c['latency'] = _latency_us(lp.step, steps)
            c['share_of_cueing_period_best'] = tm.best_per_item / lp.dt
            eng = lp.engine
            c['state'] = eng.state
            c['workspace_limited'] = int(eng.workspace.limited)
            c['held_stroke'] = int(eng.counts['held (stroke)'])
            c['inside_stroke'] = bool(eng.workspace.inside(eng.pose))
        out['cases'][name] = c
    return out


def bench_node(platform, steps, repeat):
    """The cueing node in process: its per-step method (the engine step, building and
    publishing pose_command and cueing_input), against the engine alone in the same run.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from stewart_control.cueing_node import CueingNode

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        out = {}
        for alg in ALGORITHMS:
            node = CueingNode(context=ctx, parameter_overrides=[
                Parameter('source', value='maneuver'), Parameter('maneuver', value='demo'),
                Parameter('loop', value=True), Parameter('auto_enable', value=True),
                Parameter('algorithm', value=alg)])
            period = node.period_ns
            state = {'n': 0}

            def node_steps(node=node, period=period, state=state):
                n = state['n']
                for j in range(steps):
                    node._step((n + j) * period)
                state['n'] = n + steps

            lp = _EngineLoop(platform, alg, vehicle_motion.maneuver('demo', 100.0))
            pair = {'node': (node_steps, steps), 'engine': (lambda lp=lp: lp.run(steps), steps)}
            tm = compare(pair, repeat)
            cpu = cpu_compare(pair, repeat)
            out[alg] = {'us_per_sample_best': tm['node'].best_per_item * 1e6,
                        'us_per_sample_median': tm['node'].median_per_item * 1e6,
                        'engine_us_per_sample_best': tm['engine'].best_per_item * 1e6,
                        'x_engine_best': tm['node'].best_per_item / tm['engine'].best_per_item,
                        'cpu_us_per_sample_best': cpu['node'] * 1e6,
                        'cpu_engine_us_per_sample_best': cpu['engine'] * 1e6,
                        'cpu_x_engine': cpu['node'] / cpu['engine'],
                        'poses_published': int(node.counts['poses'])}
            node.destroy_node()
        return out
    finally:
        rclpy.try_shutdown(context=ctx)


def report_engine(r):
    """Print benchmark 6 (the ROS-free cases)."""
    c = r['cases']
    print(f"\n[6] Cueing engine per sample ({r['steps_per_round']:,} steps per round along the "
          f"20 s demo manoeuvre at {r['rate_hz']:g} Hz)")
    rows = []
    labels = (('classical', 'CueingEngine, classical washout'),
              ('mpc', 'CueingEngine, MPC washout'),
              ('ik_one_pose', 'leg_lengths of one pose (baseline)'),
              ('plant_period', 'plant period: step_zoh + leg_state (baseline)'))
    for name, label in labels:
        x = c[name]
        lat = x.get('latency')
        rows.append((label, f"{x['us_per_sample_best']:.3g}", f"{x['us_per_sample_median']:.3g}",
                     f"x {x['x_ik_one_pose_best']:.3g}", f"x {x['x_plant_period_best']:.3g}",
                     f"{lat['p50_us']:.3g} / {lat['p99_us']:.3g} / {lat['max_us']:.3g}"
                     if lat else '-',
                     f"{100 * x['share_of_cueing_period_best']:.2g} %"
                     if 'share_of_cueing_period_best' in x else '-'))
    widths = [max(len(str(row[i])) for row in rows + [_HEADER]) for i in range(len(_HEADER))]
    fmt = '  '.join(f'{{:<{w}}}' if i == 0 else f'{{:>{w}}}' for i, w in enumerate(widths))
    print('  ' + fmt.format(*_HEADER))
    print('  ' + '  '.join('-' * w for w in widths))
    for row in rows:
        print('  ' + fmt.format(*row))
    print('  CPU time per sample (time.process_time, best of N; the wall clock also counts the '
          'waits for a core):')
    for name, label in labels:
        x = c[name]
        print(f"    {label}: {x['cpu_us_per_sample_best']:.3g} us, x {x['cpu_x_ik_one_pose']:.3g} "
              f"one IK, x {x['cpu_x_plant_period']:.3g} the plant period")
    print(f"  engines inside the stroke at the end: classical {c['classical']['inside_stroke']}, "
          f"mpc {c['mpc']['inside_stroke']}; baseline IK agrees with the batched call to "
          f"{r['baseline_ik_max_abs_diff_m']:.1e} m")


_HEADER = ('case', 'us/sample best', 'median', 'vs one IK', 'vs plant period',
           'latency p50 / p99 / max [us]', 'of the 10 ms period')


def report_node(r):
    """Print the node cases."""
    print('\n[6b] Cueing node in process, per sample (its step: engine, pose_command and '
          'cueing_input built and published)')
    for alg, x in r.items():
        print(f"  {alg}: {x['us_per_sample_best']:.3g} us best (median "
              f"{x['us_per_sample_median']:.3g}), x {x['x_engine_best']:.3g} the engine alone "
              f"({x['engine_us_per_sample_best']:.3g} us, same run); CPU "
              f"{x['cpu_us_per_sample_best']:.3g} us, x {x['cpu_x_engine']:.3g} the engine's "
              f"{x['cpu_engine_us_per_sample_best']:.3g} us")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='small sizes (a few seconds)')
    ap.add_argument('--no-node', dest='node', action='store_false',
                    help='leave the node in process out (ROS-free cases only)')
    ap.add_argument('--repeat', type=int, help='timed rounds per case (default 5, quick 3)')
    ap.add_argument('--json', metavar='FILE', help='write the figures as JSON to FILE')
    args = ap.parse_args(argv)
    sizes = dict(SIZES['quick' if args.quick else 'full'])
    if args.repeat:
        sizes['repeat'] = max(1, args.repeat)
    from stewart_platform.preset import load_preset
    platform = load_preset()
    print(f'cueing benchmark: {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f}')
    res = {'meta': {'sizes': sizes, 'loadavg_start': list(os.getloadavg()),
                    'date_utc': time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}}
    res['engine'] = bench_engine(platform, sizes['cueing_steps'], sizes['repeat'])
    report_engine(res['engine'])
    if args.node:
        try:
            import rclpy  # noqa: F401
        except ImportError:
            print('\n(no rclpy: the node case is left out)')
        else:
            res['node'] = bench_node(platform, sizes['node_steps'], sizes['repeat'])
            report_node(res['node'])
    res['meta']['loadavg_end'] = list(os.getloadavg())
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + '\n')
        print(f'figures written to {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
