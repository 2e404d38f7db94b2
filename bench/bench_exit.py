#!/usr/bin/env python3
# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Signal-to-exit time of every node process, against a bare rclpy process in the same run.

    python bench/bench_exit.py                 # 3 rounds
    python bench/bench_exit.py --repeat 5 --json out/bench_exit.json

Each round starts every node process at once (``python -m <module>``, a namespace each, the
shipped preset; the recorder on the project's topics), waits until each node answers
``list_parameters`` (its executor spins), sends SIGINT (SIGTERM to every other one) and times
the process's end from the parent (``Popen.wait``). Baseline in the same round: a bare
``python -c 'import rclpy'`` process that exits normally on the signal (the interpreter's own
finalisation). Reports median and max per process and their ratio to the baseline's median.
Target (issue 14): every process within 1 s. Always exits 0 when it ran.
"""

import argparse
import json
import os
import signal
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '97')

TARGET_S = 1.0
PRESET = ['--params-file', str(ROOT / 'config' / 'ubc_1997.yaml')]
#: label -> (module, node answering list_parameters, extra ROS arguments)
NODES = {
    'plant_node': ('stewart_sim.plant_node', 'plant_node', ['-p', 'mode:=realtime']),
    'controller_node': ('stewart_control.controller_node', 'controller_node', []),
    'kinematics_node': ('stewart_control.kinematics_node', 'kinematics_node', []),
    'trajectory_node': ('stewart_control.trajectory_node', 'trajectory_node', []),
    'cueing_node': ('stewart_control.cueing_node', 'cueing_node', []),
    'viz_node': ('stewart_sim.viz_node', 'viz_node', []),
    'composed': ('stewart_platform.app.bringup.composed', 'controller_node',
                 ['-p', 'plant_node:mode:=realtime']),
}
BASELINE = ('import rclpy, signal, sys\n'
            'signal.signal(signal.SIGINT, lambda *a: sys.exit(0))\n'
            'signal.signal(signal.SIGTERM, lambda *a: sys.exit(0))\n'
            'print("up", flush=True)\n'
            'signal.pause()\n')


class Child:
    """A process whose output is drained by a thread."""

    def __init__(self, cmd, env):
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True, env=env, start_new_session=True)
        self.lines = []
        self.ended = None
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()
        self.waiter = threading.Thread(target=self._wait, daemon=True)
        self.waiter.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append(line.rstrip('\n'))

    def _wait(self):
        self.proc.wait()
        self.ended = time.monotonic()      # when the process ended, each on its own thread


def wait_spinning(names, timeout_s):
    """Wait until each node answers ``list_parameters``; returns the ones that did not."""
    import rclpy
    from rcl_interfaces.srv import ListParameters
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('bench_exit_probe', context=ctx)
    exe = rclpy.executors.SingleThreadedExecutor(context=ctx)
    exe.add_node(node)
    try:
        clients = {n: node.create_client(ListParameters, f'{n}/list_parameters') for n in names}
        pending, futures = set(names), {}
        end = time.monotonic() + timeout_s
        while pending and time.monotonic() < end:
            for n in list(pending):
                if n in futures and futures[n].done():
                    pending.discard(n)
                elif n not in futures and clients[n].service_is_ready():
                    futures[n] = clients[n].call_async(ListParameters.Request())
            exe.spin_once(timeout_sec=0.05)
        return pending
    finally:
        exe.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


def one_round(k, tmp, up_timeout_s):
    """Start everything, signal it, return ``{label: (seconds, status, traceback seen)}``."""
    sys.path.insert(0, str(ROOT))
    from stewart_platform.ros.dds import use_fastdds_profile
    env = dict(os.environ, PYTHONUNBUFFERED='1')
    use_fastdds_profile(env)
    children, names = {}, {}
    for label, (module, node, extra) in NODES.items():
        ns = f'/bexit{os.getpid()}_{k}_{label}'
        children[label] = Child([sys.executable, '-m', module, '--ros-args', '-r',
                                 f'__ns:={ns}', '-r', f'/clock:={ns}/clock', *PRESET, *extra],
                                env)
        names[label] = f'{ns}/{node}'
    ns = f'/bexit{os.getpid()}_{k}_rec'
    bag = Path(tmp) / f'bag{k}'
    children['recorder'] = Child([sys.executable, '-m', 'stewart_platform.app.bag.record',
                                  str(bag), '--namespace', ns], env)
    names['recorder'] = f'{ns}/stewart_bag_record'
    children['bare rclpy'] = Child([sys.executable, '-c', BASELINE], env)
    try:
        missing = wait_spinning([n for label, n in names.items()], up_timeout_s)
        while 'up' not in children['bare rclpy'].lines:
            time.sleep(0.01)
        time.sleep(0.5)
        results = {}
        sent = {}
        for i, (label, child) in enumerate(children.items()):
            sent[label] = time.monotonic()
            child.proc.send_signal(signal.SIGINT if i % 2 == 0 else signal.SIGTERM)
        for label, child in children.items():
            try:
                status = child.proc.wait(timeout=60.0)
            except subprocess.TimeoutExpired:
                status = None
            child.waiter.join(timeout=5.0)
            results[label] = ((child.ended or time.monotonic()) - sent[label], status)
        for label, child in children.items():
            child.thread.join(timeout=5.0)
            s, status = results[label]
            if any('Traceback' in x for x in child.lines):
                print(f'{label}: traceback:\n' + '\n'.join(child.lines[-20:]), flush=True)
            results[label] = (s, status, any('Traceback' in x for x in child.lines),
                              label in {lb for lb, n in names.items() if n in missing})
        return results
    finally:
        for child in children.values():
            if child.proc.poll() is None:
                os.killpg(child.proc.pid, signal.SIGKILL)
                child.proc.wait()


def main():
    """Run the rounds and print the table."""
    import tempfile
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=3)
    ap.add_argument('--up-timeout', type=float, default=300.0)
    ap.add_argument('--json', default=None)
    a = ap.parse_args()
    load0 = os.getloadavg()
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(a.repeat):
            rounds.append(one_round(k, tmp, a.up_timeout))
            print(f'round {k + 1}/{a.repeat}: ' + ', '.join(
                f'{lb} {r[0]:.3f} s' for lb, r in rounds[-1].items()), flush=True)
    labels = list(rounds[0])
    base = statistics.median(r['bare rclpy'][0] for r in rounds)
    table = {}
    print(f'\nSignal to exit over {a.repeat} rounds (load average {load0[0]:.1f} -> '
          f'{os.getloadavg()[0]:.1f}); baseline: a bare `import rclpy` process, median '
          f'{base:.3f} s')
    print(f'  {"process":<16} {"median [s]":>10} {"max [s]":>8} {"x baseline":>10} '
          f'{"status":>8} {"traceback":>9} {"<= 1 s":>6}')
    for lb in labels:
        times = [r[lb][0] for r in rounds]
        med, mx = statistics.median(times), max(times)
        statuses = sorted({r[lb][1] for r in rounds}, key=str)
        tb = any(r[lb][2] for r in rounds)
        not_up = sum(r[lb][3] for r in rounds)
        table[lb] = {'median_s': med, 'max_s': mx, 'all_s': times, 'ratio': med / base,
                     'statuses': statuses, 'traceback': tb, 'not_up': not_up}
        print(f'  {lb:<16} {med:>10.3f} {mx:>8.3f} {med / base:>10.2f} '
              f'{",".join(map(str, statuses)):>8} {str(tb):>9} {str(mx <= TARGET_S):>6}'
              + (f'  ({not_up} round(s) not up in time)' if not_up else ''))
    if a.json:
        Path(a.json).write_text(json.dumps({'meta': {'load': [load0, os.getloadavg()],
                                                     'repeat': a.repeat}, 'exit': table},
                                           indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
