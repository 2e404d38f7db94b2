#!/usr/bin/env python3
# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the four-process ROS loop against baselines measured in the same run.

    python bench/bench_ros.py                          # about 2 minutes
    python bench/bench_ros.py --quick                  # shorter runs (about a minute)
    python bench/bench_ros.py --realtime-duration 60   # the issue's 60 s realtime run at 1 kHz
    python bench/bench_ros.py --json out.json          # also write every figure as JSON

Cases (each ``stewart_platform.app.bringup``, i.e. ``stewart run``, four node processes and a
monitor, x-sine 0.05 m at 1 Hz):

* lockstep, per executor (``events``, ``single``), the default set-up (trajectory at 100 Hz, no
  ``sync_setpoints``: one plant <-> controller round trip per sample) and ``--sync``
  (trajectory at the plant rate and ``sync_setpoints``: plant -> trajectory -> kinematics ->
  controller -> plant per sample, bit-exact);
* realtime (events): the plant's tick period statistics from its diagnostics (median, p99, max,
  missed deadlines) and the monitor's ``leg_state`` inter-arrival statistics over the whole run.

Baselines: a minimal two-process ping-pong of ``Float64MultiArray`` (18 values out, 6 back, the
``leg_state`` / ``valve_command`` sizes) at the loop's QoS (RELIABLE, KEEP_LAST 10) with the same
executor, and the offline closed loop (:func:`stewart_sim.closed_loop.run_closed_loop`) per
sample. Ratios: wall time per lockstep sample over one ping-pong round trip. Always exits 0 when
the benchmark ran (timings are not pass/fail material). Set ``ROS_DOMAIN_ID`` (default here 97)
and keep ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (the default here).
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
try:
    import stewart_platform  # noqa: F401  (installed, e.g. the make venv)
except ImportError:  # a bare checkout: use the source tree
    sys.path.insert(0, str(HERE.parent))

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '97')

import numpy as np  # noqa: E402

STATE_VALUES = 18
COMMAND_VALUES = 6


# -- the ping-pong baseline -----------------------------------------------------------------

def _echo_main(namespace, executor):
    """Child: answer every ``ping`` (18 values) with a ``pong`` (6 values)."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from std_msgs.msg import Float64MultiArray

    from stewart_platform.ros import qos
    rclpy.init(args=[])
    node = rclpy.create_node('echo', namespace=namespace)
    out = Float64MultiArray(data=[0.0] * COMMAND_VALUES)
    pub = node.create_publisher(Float64MultiArray, 'pong', qos.LOOP)

    def on_ping(msg):
        out.data[0] = msg.data[0]
        pub.publish(out)

    node.create_subscription(Float64MultiArray, 'ping', on_ping, qos.LOOP)
    try:
        from stewart_platform.ros import runtime
        runtime.spin_node(node, executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def ping_pong(executor, n, namespace):
    """Round trips of a two-process ping-pong: ``{median_us, p99_us, mean_us}``."""
    import rclpy
    from std_msgs.msg import Float64MultiArray

    from stewart_platform.app.bringup import stop_process
    from stewart_platform.ros import qos
    child = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), '--echo',
                              '--executor', executor, '--namespace', namespace],
                             start_new_session=True, stdin=subprocess.DEVNULL)
    ctx = rclpy.Context()
    rclpy.init(args=[], context=ctx)
    node = rclpy.create_node('pinger', namespace=namespace, context=ctx)
    from stewart_platform.ros import runtime
    exe = runtime.make_executor(executor, ctx)
    exe.add_node(node)
    got = []
    node.create_subscription(Float64MultiArray, 'pong', lambda m: got.append(m.data[0]),
                             qos.LOOP)
    pub = node.create_publisher(Float64MultiArray, 'ping', qos.LOOP)
    msg = Float64MultiArray(data=[0.0] * STATE_VALUES)
    try:
        end = time.monotonic() + 30.0
        while (pub.get_subscription_count() == 0 or node.count_publishers(
                f'{namespace}/pong') == 0) and time.monotonic() < end:
            exe.spin_once(timeout_sec=0.05)
        exe.spin_once(timeout_sec=0.5)
        dts = []
        for i in range(n + 100):
            msg.data[0] = float(i)
            count = len(got)
            t0 = time.perf_counter()
            pub.publish(msg)
            deadline = time.monotonic() + 2.0
            while len(got) == count and time.monotonic() < deadline:
                exe.spin_once(timeout_sec=0.01)
            if i >= 100:                       # the first 100 warm up
                dts.append(time.perf_counter() - t0)
    finally:
        exe.remove_node(node)
        node.destroy_node()
        exe.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=ctx)
        stop_process(child)
    dt = np.array(dts) * 1e6
    return {'n': len(dts), 'median_us': float(np.median(dt)),
            'p99_us': float(np.percentile(dt, 99)), 'mean_us': float(dt.mean())}


def offline_per_sample(platform, k_total=1000):
    """Wall time per sample of the offline closed loop (in process, no ROS) [s]."""
    from stewart_control.laws import make_law
    from stewart_platform.app.bringup import RunConfig, reference_setpoints
    from stewart_sim.closed_loop import run_closed_loop
    from stewart_sim.plant import Plant
    sp = reference_setpoints(RunConfig(preset_file=''), platform, k_total)
    plant, law = Plant(platform), make_law('pressure_feedback', platform)
    run_closed_loop(plant, law, sp[:10])
    t0 = time.perf_counter()
    run_closed_loop(plant, law, sp)
    return (time.perf_counter() - t0) / k_total


# -- the four-process runs ------------------------------------------------------------------

def run_case(platform, preset_file, namespace, **cfg):
    """One bring-up run; returns its figures (and the arrival statistics of leg_state)."""
    from stewart_platform.app import bringup
    config = bringup.RunConfig(preset_file=str(preset_file), namespace=namespace, **cfg)
    res = bringup.run(config, platform)
    fig = res.figures()
    fig.pop('exit_codes', None)
    fig['exit_codes_ok'] = all(v == 0 for v in res.exit_codes.values())
    return fig, res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='shorter runs')
    ap.add_argument('--duration', type=float, default=None,
                    help='sim seconds per lockstep case (default 5, quick 2)')
    ap.add_argument('--realtime-duration', type=float, default=None,
                    help='sim seconds of the realtime case (default 10, quick 3; the issue: 60)')
    ap.add_argument('--pings', type=int, default=None,
                    help='ping-pong round trips per executor (default 3000, quick 1000)')
    ap.add_argument('--json', metavar='FILE', help='write all figures as JSON to FILE')
    ap.add_argument('--echo', action='store_true', help=argparse.SUPPRESS)
    ap.add_argument('--executor', default='events', help=argparse.SUPPRESS)
    ap.add_argument('--namespace', default='/bench', help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.echo:
        return _echo_main(args.namespace, args.executor)

    signal.signal(signal.SIGTERM, signal.default_int_handler)
    from stewart_platform.preset import config_dir, load_preset
    platform = load_preset()
    preset_file = config_dir() / 'ubc_1997.yaml'
    duration = args.duration or (2.0 if args.quick else 5.0)
    rt_duration = args.realtime_duration or (3.0 if args.quick else 10.0)
    pings = args.pings or (1000 if args.quick else 3000)
    tag = f'b{os.getpid()}'
    out = {'meta': {'python': sys.version.split()[0], 'cpus': os.cpu_count(),
                    'domain_id': os.environ['ROS_DOMAIN_ID'], 'duration_s': duration,
                    'realtime_duration_s': rt_duration,
                    'period_s': platform.control.sample_period}}

    print(f'ROS loop benchmark (ROS_DOMAIN_ID {os.environ["ROS_DOMAIN_ID"]}, '
          f'{os.cpu_count()} CPUs, T_s = {1e3 * platform.control.sample_period:g} ms)')
    print('\nBaselines')
    out['offline_us_per_sample'] = 1e6 * offline_per_sample(platform)
    print(f'  offline closed loop (run_closed_loop, in process): '
          f'{out["offline_us_per_sample"]:.1f} us per sample')
    out['ping_pong'] = {}
    for kind in ('events', 'single'):
        pp = ping_pong(kind, pings, f'/{tag}_pp_{kind}')
        out['ping_pong'][kind] = pp
        print(f'  two-process ping-pong, {kind:6s}: median {pp["median_us"]:.0f} us, p99 '
              f'{pp["p99_us"]:.0f} us, mean {pp["mean_us"]:.0f} us per round trip')

    print(f'\nLockstep, {duration:g} s of sim time per case (real-time factor > 1: faster '
          'than real time)')
    print(f'  {"set-up":34s} {"ms/sample":>10s} {"RT factor":>10s} {"x ping-pong":>12s} '
          f'{"max leg RMS [mm]":>17s}')
    out['lockstep'] = {}
    cases = [('events', False, {}), ('single', False, {}), ('events', True, {}),
             ('single', True, {}),
             ('events', False, {'kinematics_node': [('estimate_pose', 'false')]})]
    for i, (kind, sync, extra) in enumerate(cases):
        name = f'{kind}, {"sync (bit-exact)" if sync else "default (100 Hz poses)"}'
        if extra:
            name = f'{kind}, default, no FK estimate'
        fig, _ = run_case(platform, preset_file, f'{tag}_ls{i}', mode='lockstep',
                          duration_s=duration, executor=kind, sync=sync, extra_params=extra)
        ratio = fig['wall_per_sample_s'] * 1e6 / out['ping_pong'][kind]['mean_us']
        fig['ratio_vs_ping_pong_mean'] = ratio
        out['lockstep'][name] = fig
        print(f'  {name:34s} {1e3 * fig["wall_per_sample_s"]:10.3f} '
              f'{fig["realtime_factor"]:10.2f} {ratio:12.2f} '
              f'{1e3 * max(fig["leg_rms_error_m"]):17.3f}')

    print(f'\nRealtime (events), {rt_duration:g} s at {1 / platform.control.sample_period:g} Hz')
    fig, res = run_case(platform, preset_file, f'{tag}_rt', mode='realtime',
                        duration_s=rt_duration, executor='events')
    out['realtime'] = fig
    for key in ('plant period median [s]', 'plant period p99 [s]', 'plant period max [s]',
                'plant missed deadlines', 'plant late commands', 'plant timeouts'):
        if key in fig:
            span = 'last 2000 ticks' if 'period' in key or key.endswith('deadlines') else \
                'whole run'
            print(f'  {key[6:]:34s} {fig[key]}  (plant diagnostics, {span})')
    missed_run = res.plant_diag.get('missed deadlines (run)', '0')
    out['realtime']['plant missed deadlines (run)'] = missed_run
    print(f'  {"missed deadlines (whole run)":34s} {missed_run}  (plant diagnostics; periods '
          f'> 1.5 T_s)')
    arr = np.diff(res.arrival_s)
    if arr.size:
        out['realtime']['leg_state arrival period'] = {
            'median_s': float(np.median(arr)), 'p99_s': float(np.percentile(arr, 99)),
            'max_s': float(arr.max()), 'over_1.5_T_s': int(np.sum(arr > 1.5 * res.period_s))}
        a = out['realtime']['leg_state arrival period']
        print(f'  {"leg_state arrival (monitor, run)":34s} median {1e3 * a["median_s"]:.3f} ms, '
              f'p99 {1e3 * a["p99_s"]:.3f} ms, max {1e3 * a["max_s"]:.3f} ms, '
              f'{a["over_1.5_T_s"]} gaps > 1.5 T_s')
    print(f'  samples {fig["samples"]}, max leg RMS error {1e3 * max(fig["leg_rms_error_m"]):.3f}'
          f' mm, x error amplitude {1e3 * fig["x_error_amplitude_m"]:.3f} mm')
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2, default=str))
        print(f'\nwrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
