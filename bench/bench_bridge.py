#!/usr/bin/env python3
# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The bridge round trip on loopback: command out to sensor packet back, against a bare UDP echo.

    python bench/bench_bridge.py                      # 4 rounds of 3 s per case and priority
    python bench/bench_bridge.py --quick              # 2 rounds of 1 s
    python bench/bench_bridge.py --priorities 0       # without SCHED_FIFO only
    python bench/bench_bridge.py --json out.json

Two processes on 127.0.0.1, started by the benchmark: a virtual rig (``stewart rig --port 0``)
and a bare UDP echo server (answers each 64-byte datagram at once with 128 bytes, the sizes of a
command and a sensor packet). In the benchmark process, measured in the same run and interleaved
round by round (echo, bridge idle, echo, bridge idle, ...; then one engaged phase):

* **UDP echo**: one 64-byte datagram to the echo server, wait for its 128-byte answer, at 1 kHz
  (the baseline: the kernel's loopback and two Python processes waking up);
* **bridge, idle**: a :class:`~stewart_sim.bridge.host.BridgeHost` configured to the rig
  (valves disabled: it answers each sensor packet with a keep-alive); the round trip is the
  host's own figure, ``now - echo host time`` of each sensor packet that echoes a new command
  (``BridgeHost.rtt_ns``, what diagnostics show as ``round trip median [s]``);
* **bridge, holding**: the same after activate (the engage ramp of the rig's virtual valves to
  home, then the host's pressure-feedback law holding it): the round trip with the law in the
  loop; then deactivate (park).

The rig samples on its own clock: a command that answers the sensor packet of tick ``k`` waits
in the rig until tick ``k + 1``, whose sensor packet echoes it (one sample of delay, as
``control.delay_samples = 1``). So the bridge round trip is about one control period ``T_s``
minus the host's reaction (sensor packet in -> command out), which is printed too, with the
sensor packet period at the host. ``SCHED_FIFO`` (``--priorities``, default ``0 80``: without,
then with) applies to the rig, the echo server, the host's receive thread and the echo client.
Always exits 0 when the benchmark ran (timings on a shared machine are reported, not asserted).
"""

import argparse
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
try:
    import stewart_platform  # noqa: F401
except ImportError:
    sys.path.insert(1, str(HERE.parent))

#: The echo server: bind 127.0.0.1, print the port, answer each datagram with 128 bytes.
ECHO_SERVER = r"""
import os, socket, sys
prio = int(sys.argv[1])
if prio:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    except OSError as exc:
        print(f'echo: SCHED_FIFO refused ({exc})', file=sys.stderr, flush=True)
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(('127.0.0.1', 0))
print(s.getsockname()[1], flush=True)
reply = bytes(128)
while True:
    data, addr = s.recvfrom(2048)
    s.sendto(reply, addr)
"""


#: The rig's watchdog here: that of test_bridge_lifecycle.py (a loaded shared machine stalls the
#: host for longer than the default 0.1 s now and then; the round trip does not depend on it).
WATCHDOG_S = 0.5


class Child:
    """A child process whose stdout lines are collected (its own process group)."""

    def __init__(self, cmd):
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True,
                                     start_new_session=True)
        self.lines = []
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        for line in iter(self.proc.stdout.readline, ''):
            self.lines.append(line.rstrip('\n'))

    def wait_line(self, pattern, timeout):
        """The first match of ``pattern`` in the output (RuntimeError on timeout or exit)."""
        rx = re.compile(pattern)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for line in list(self.lines):
                m = rx.search(line)
                if m:
                    return m
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        raise RuntimeError(f'no /{pattern}/ from {self.proc.args[:4]}: '
                           + ' | '.join(self.lines[-5:]))

    def stop(self):
        """SIGINT, then SIGKILL after 10 s; returns the output."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.thread.join(timeout=5)
        return '\n'.join(self.lines)


def stats_us(values_s):
    """``{median, p99, max, n}`` [us] of durations [s]."""
    a = np.asarray(values_s, dtype=np.float64) * 1e6
    if a.size == 0:
        return {'median_us': float('nan'), 'p99_us': float('nan'), 'max_us': float('nan'),
                'n': 0}
    return {'median_us': float(np.median(a)), 'p99_us': float(np.percentile(a, 99)),
            'max_us': float(a.max()), 'n': int(a.size)}


def echo_round(port, seconds, period_s=1e-3):
    """Round trips [s] of 64-byte pings to the echo server at ``1 / period_s``; and losses."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(('127.0.0.1', port))
    s.settimeout(0.1)
    out, lost = [], 0
    ping = bytes(64)
    nxt = time.monotonic()
    end = nxt + seconds
    while True:
        nxt += period_s
        if nxt >= end:
            break
        t0 = time.monotonic_ns()
        s.send(ping)
        try:
            s.recv(2048)
            out.append((time.monotonic_ns() - t0) * 1e-9)
        except socket.timeout:
            lost += 1
        rest = nxt - time.monotonic()
        if rest > 0:
            time.sleep(rest)
    s.close()
    return out, lost


class Reactions:
    """The host's reaction per sensor packet: its arrival -> the command sent for it [s]."""

    def __init__(self):
        self.host = None
        self.values = []
        self.arrivals = []

    def on_sample(self, sample):
        """Called by the host's receive thread after it handled ``sample``."""
        link = self.host.link if self.host is not None else None
        if link is None or link.last_sent is None:
            return
        self.arrivals.append(sample.wall)
        self.values.append(link.last_sent[2] * 1e-9 - sample.wall)


def bridge_round(host, reactions, seconds, engaged=False):
    """One phase with the host configured: ``(round trips [s], reactions [s], periods [s],
    info)``; ``engaged``: activate first, deactivate after.
    """
    n_rtt = len(host.rtt_ns)
    host.configure()
    info = {}
    try:
        if engaged:
            ok, text = host.activate()
            info['activate'] = text
            if not ok:                  # reported, not fatal: a loaded machine
                info['state'] = host.state
                return [], [], [], info
            n_rtt = len(host.rtt_ns)
        n_re, n_arr = len(reactions.values), len(reactions.arrivals)
        time.sleep(seconds)
        rtt = [v * 1e-9 for v in host.rtt_ns[n_rtt:]]
        re_ = reactions.values[n_re:]
        periods = np.diff(reactions.arrivals[n_arr:]).tolist()
        st = host.status()
        info['state'] = st['bridge state']
        info['sensor packets lost'] = st.get('sensor packets lost', 0)
        if engaged:
            info['deactivate'] = host.deactivate()[1]
    finally:
        host.close()
    return rtt, re_, periods, info


def run_priority(platform, priority, rounds, seconds, env):
    """Every case at one SCHED_FIFO ``priority`` (0: off)."""
    from stewart_platform.realtime import set_realtime
    from stewart_sim.bridge.host import BridgeHost, BridgeSettings
    rig = Child([sys.executable, '-m', 'stewart_platform.app.cli', 'rig', '--bind',
                 '127.0.0.1', '--port', '0', '--realtime-priority', str(priority), '--watchdog',
                 str(WATCHDOG_S)])
    echo = Child([sys.executable, '-c', ECHO_SERVER, str(priority)])
    out = {'priority': priority}
    try:
        port = int(rig.wait_line(r'listening on 127\.0\.0\.1:(\d+)', 600).group(1))
        echo_port = int(echo.wait_line(r'^(\d+)$', 60).group(1))
        if priority:
            ok, text = set_realtime(priority)          # the echo client (this thread)
            out['client scheduler'] = text
        reactions = Reactions()
        # the timeouts of a loaded shared machine (test_bridge_lifecycle.py)
        settings = BridgeSettings(unit=('127.0.0.1', port), sensor_timeout_s=0.2,
                                  engage_speed_mps=0.2, settle_timeout_s=10.0,
                                  realtime_priority=priority)
        host = BridgeHost(platform, settings, reactions.on_sample)
        reactions.host = host
        echo_rtt, echo_lost, idle = [], 0, ([], [], [])
        infos = []
        for _ in range(rounds):
            r, lost = echo_round(echo_port, seconds)
            echo_rtt += r
            echo_lost += lost
            rtt, re_, per, info = bridge_round(host, reactions, seconds)
            for acc, v in zip(idle, (rtt, re_, per)):
                acc += v
            infos.append(info)
        held = bridge_round(host, reactions, seconds * rounds / 2, engaged=True)
        out['echo'] = dict(stats_us(echo_rtt), lost=echo_lost)
        out['bridge idle'] = {'round trip': stats_us(idle[0]), 'reaction': stats_us(idle[1]),
                              'sensor period': stats_us(idle[2]), 'phases': infos}
        out['bridge holding'] = {'round trip': stats_us(held[0]),
                                 'reaction': stats_us(held[1]),
                                 'sensor period': stats_us(held[2]), 'phase': held[3]}
    finally:
        if priority:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        echo.stop()
        out['rig report'] = [ln for ln in rig.stop().splitlines() if 'ticks' in ln][-1:]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='2 rounds of 1 s per case')
    ap.add_argument('--rounds', type=int, default=None, help='interleaved rounds (default 4)')
    ap.add_argument('--seconds', type=float, default=None, help='s per case and round (3)')
    ap.add_argument('--priorities', type=int, nargs='+', default=[0, 80],
                    help='SCHED_FIFO priorities to run (0: off; default 0 80)')
    ap.add_argument('--json', metavar='FILE')
    args = ap.parse_args(argv)
    rounds = args.rounds or (2 if args.quick else 4)
    seconds = args.seconds or (1.0 if args.quick else 3.0)

    from stewart_platform.preset import load_preset
    platform = load_preset()
    # the plant node's setting: the receive thread gets the GIL within 0.2 ms
    sys.setswitchinterval(min(sys.getswitchinterval(), 2e-4))
    load0 = os.getloadavg()
    t_s = platform.control.sample_period
    out = {'meta': {'cpus': os.cpu_count(), 'loadavg_start': load0, 'rounds': rounds,
                    'seconds': seconds, 'sample_period_s': t_s}, 'cases': []}
    print(f'Bridge round trip on loopback ({os.cpu_count()} CPUs, load average '
          f'{load0[0]:.1f}; T_s = {1e3 * t_s:g} ms; {rounds} rounds of {seconds:g} s)')
    for prio in args.priorities:
        r = run_priority(platform, prio, rounds, seconds, os.environ)
        out['cases'].append(r)
        sched = f'SCHED_FIFO {prio}' if prio else 'default scheduler'
        print(f'\n{sched}            median [us]   p99 [us]   max [us]      n')

        def row(name, s):
            print(f'  {name:30s} {s["median_us"]:9.0f} {s["p99_us"]:10.0f} '
                  f'{s["max_us"]:10.0f} {s["n"]:6d}')

        row('UDP echo round trip', r['echo'])
        for case in ('bridge idle', 'bridge holding'):
            row(f'{case}: round trip', r[case]['round trip'])
            row(f'{case}: host reaction', r[case]['reaction'])
            row(f'{case}: sensor period', r[case]['sensor period'])
        e = r['echo']['median_us']
        print(f'  bridge round trip / UDP echo (medians): idle '
              f'{r["bridge idle"]["round trip"]["median_us"] / e:.1f}, holding '
              f'{r["bridge holding"]["round trip"]["median_us"] / e:.1f}; echo pings lost '
              f'{r["echo"]["lost"]}')
        print(f'  holding phase: {r["bridge holding"]["phase"]}')
        print(f'  rig: {" ".join(r["rig report"])}')
    out['meta']['loadavg_end'] = os.getloadavg()
    print(f'\nload average at the end {out["meta"]["loadavg_end"][0]:.1f}')
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2, default=str))
        print(f'wrote {args.json}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
