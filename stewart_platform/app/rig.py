# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart rig``: the virtual valve I/O unit as a process, or a fault-injection proxy.

::

    stewart rig --bind 127.0.0.1 --port 5600                 # the virtual rig
    stewart rig --port 5600 --fault loss=0.1 --fault nan=p-B@2
    stewart rig --port 5601 --proxy-to 127.0.0.1:5600 --fault burst=30@1/up

The rig (:mod:`stewart_sim.bridge.rig`) runs the nonlinear plant of the preset in real time on
its own clock and speaks the valve I/O protocol (``msg_docs/valve_io_protocol.md``); the plant
node's ``bridge`` backend connects to it. It prints one line when it listens (with the port, also
for ``--port 0``) and one line of counts when it ends (SIGINT, SIGTERM or ``--duration``).
``--fault`` specs: :mod:`stewart_sim.bridge.faults`.
"""

import json
import math
import signal
import sys

from stewart_platform.app.argtypes import (
    bounded_int,
    cpu_list,
    finite_float,
    nonnegative_float,
    one_line,
)
from stewart_platform.realtime import CPU_LATENCY_MAX_US

#: Priority of ``--realtime-priority`` suggested in the help.
SUGGESTED_PRIORITY = 80


def _port(text):
    import argparse
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a port number') from None
    if not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f'{port} is outside [0, 65535]')
    return port


def _address(text):
    import argparse
    host, sep, port = text.rpartition(':')
    if not sep or not host:
        raise argparse.ArgumentTypeError(f'{text!r} is not HOST:PORT')
    p = _port(port)
    if p == 0:
        raise argparse.ArgumentTypeError(f'{text!r}: port 0 is not an address')
    return host, p


def _priority(text):
    import argparse
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if not 0 <= value <= 99:
        raise argparse.ArgumentTypeError(f'{value} is outside [0, 99] (0: off)')
    return value


def add_parser(sub, common, epilog):
    """Add ``stewart rig`` to the subparsers ``sub``."""
    p = sub.add_parser(
        'rig', parents=[common], help='the virtual valve I/O unit (or a fault proxy) on UDP',
        description='Run the virtual rig: the nonlinear plant of the preset in real time, '
                    'behind the valve I/O protocol (msg_docs/valve_io_protocol.md), with its '
                    'own watchdog and sensor models, until Ctrl-C (SIGINT or SIGTERM) or '
                    '--duration. With --proxy-to it is a UDP proxy to another unit that '
                    'injects network faults instead. Point the plant node at it: '
                    'plant_node --ros-args -p backend:=bridge -p unit_port:=PORT.',
        epilog=epilog)
    p.add_argument('--bind', default='127.0.0.1', metavar='ADDR',
                   help='address to listen on (default 127.0.0.1: this machine only)')
    p.add_argument('--port', type=_port, default=5600, metavar='N',
                   help='UDP port (default 5600; 0: any free port, printed)')
    p.add_argument('--watchdog', type=finite_float, default=0.1, metavar='S',
                   help='no valid command for S seconds while enabled: spools to null, '
                        "watchdog bit set (default 0.1: longer than the bridge's 0.05 s "
                        'command timeout, so the host acts first)')
    p.add_argument('--rest-z', type=finite_float, default=-0.1, metavar='M',
                   help='rest pose: home moved by M along z [m] (default -0.1: lowered)')
    p.add_argument('--fault', action='append', default=[], metavar='SPEC',
                   help='inject a fault, KIND[=VALUE][@START][+DURATION][/up|down|both]; '
                        'START counts from the first enabling command; repeatable (kinds: '
                        'loss, burst, reorder, duplicate, corrupt, delay, silence, stuck, nan, '
                        'range, frozen, supply)')
    p.add_argument('--seed', type=int, default=0, help='seed of the noise and faults')
    p.add_argument('--length-noise', type=nonnegative_float, default=1e-6, metavar='M',
                   help='length sensor noise, standard deviation [m] (default 1e-6)')
    p.add_argument('--pressure-noise', type=nonnegative_float, default=2e3, metavar='PA',
                   help='pressure sensor noise, standard deviation [Pa] (default 2000)')
    p.add_argument('--length-offset', type=finite_float, nargs=6, default=None,
                   metavar='M', help='length sensor offsets A..F [m] (default 0)')
    p.add_argument('--pressure-offset', type=finite_float, nargs=6, default=None,
                   metavar='PA', help='pressure sensor offsets A..F [Pa] (default 0)')
    p.add_argument('--realtime-priority', type=_priority, default=0, metavar='P',
                   help=f'SCHED_FIFO priority of the loop (0: off, the default; '
                        f'{SUGGESTED_PRIORITY} for a rehearsal; needs root or CAP_SYS_NICE)')
    p.add_argument('--lock-memory', action='store_true',
                   help='mlockall the process (no page faults in the loop)')
    p.add_argument('--cpus', type=cpu_list, default=None, metavar='LIST',
                   help='run on these CPUs only, e.g. 1 or 0,2-3 (default: every CPU)')
    p.add_argument('--cpu-latency-us', type=bounded_int(0, CPU_LATENCY_MAX_US, 'us'),
                   default=None, metavar='US',
                   help="hold the CPUs' wake-up latency at most US microseconds while it "
                        'runs (/dev/cpu_dma_latency; 0: idle CPUs poll; needs root)')
    p.add_argument('--spin', type=nonnegative_float, default=1e-4, metavar='S',
                   help='busy-wait this long before each tick [s] (default 1e-4)')
    p.add_argument('--duration', type=nonnegative_float, default=0.0, metavar='S',
                   help='stop after S seconds of wall time (default 0: until Ctrl-C)')
    p.add_argument('--stats', default=None, metavar='FILE',
                   help="write the run's counts and tick statistics as JSON to FILE at the end")
    p.add_argument('--proxy-to', type=_address, default=None, metavar='HOST:PORT',
                   help='be a fault-injection proxy to the unit at HOST:PORT instead of a rig')
    p.add_argument('--faults-from-stdin', action='store_true',
                   help='read fault specs from stdin while running, one line of SPECs at a '
                        "time; their START counts from the line's arrival; the end of stdin "
                        'ends the process')
    p.set_defaults(handler=command)
    return p


def _stop_on_signals():
    flag = {'stop': False}

    def handler(signum=None, frame=None):
        flag['stop'] = True

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, handler)
    stop = lambda: flag['stop']  # noqa: E731
    stop.set = handler
    return stop


def _levers(args):
    from stewart_platform import realtime
    for ok, text in ([realtime.set_realtime(args.realtime_priority)]
                     if args.realtime_priority else []) + \
            ([realtime.set_affinity(args.cpus, all_threads=True)] if args.cpus else []) + \
            ([realtime.hold_cpu_latency(args.cpu_latency_us)]
             if args.cpu_latency_us is not None else []) + \
            ([realtime.lock_memory()] if args.lock_memory else []):
        print(f'stewart rig: {text}', file=sys.stderr if not ok else sys.stdout, flush=True)


def command(args):
    """``stewart rig`` (see the module docstring)."""
    from stewart_sim.bridge import faults as fl
    try:
        specs = fl.parse_faults(args.fault)
    except fl.FaultSpecError as exc:
        raise ValueError(str(exc)) from None
    stop = _stop_on_signals()
    if args.proxy_to is not None:
        return _proxy(args, specs, stop)
    from pathlib import Path

    from stewart_platform.preset import load_preset
    from stewart_platform.realtime import freeze_heap
    from stewart_sim.bridge.rig import RigConfig, VirtualRig
    platform = load_preset(Path(args.config) if args.config else args.preset)
    cfg = RigConfig(watchdog_s=args.watchdog, rest_offset=(0.0, 0.0, args.rest_z, 0.0, 0.0, 0.0),
                    length_noise_m=args.length_noise, pressure_noise_pa=args.pressure_noise,
                    spin_s=args.spin, seed=args.seed, faults=specs)
    if args.length_offset:
        cfg.length_offset_m = tuple(args.length_offset)
    if args.pressure_offset:
        cfg.pressure_offset_pa = tuple(args.pressure_offset)
    try:
        rig = VirtualRig(platform, cfg, (args.bind, args.port))
    except OSError as exc:
        raise ValueError(f'--bind {args.bind} --port {args.port}: {exc.strerror or exc}') \
            from None
    host, port = rig.address
    faults = ', '.join(args.fault) or 'none'
    print(f'stewart rig: listening on {host}:{port} (preset {platform.name}, T_s = '
          f'{1e3 * rig.period_s:g} ms, watchdog {args.watchdog:g} s, rest z = '
          f'{rig.rest_pose[2]:.4f} m, faults: {faults})', flush=True)
    _levers(args)
    rig.on_event = _print_event
    if args.faults_from_stdin:
        rig.on_idle = _stdin_injector(rig.inject, fl, stop.set)
    freeze_heap()
    try:
        stats = rig.run(stop, args.duration or None)
    finally:
        rig.close()
    _report(args, stats)
    return 0


def _print_event(t, text):
    when = 'before enable' if t is None else f't = {t:.4f} s'
    print(f'stewart rig: {when}: {text}', flush=True)


def _stdin_injector(inject, fl, stop_flag):
    reader = fl.LineReader(sys.stdin.fileno())

    def on_idle():
        lines = reader.lines()
        if reader.closed:           # the process that feeds the faults went away: end too
            stop_flag()
        for line in lines:
            try:
                inject(fl.parse_faults(line.split()))
            except fl.FaultSpecError as exc:
                print(f'stewart rig: refused: {exc}', flush=True)
            else:
                print(f'stewart rig: injected {line}', flush=True)
    return on_idle


def _report(args, stats):
    med = stats.get('period median [s]', math.nan)
    p99 = stats.get('period p99 [s]', math.nan)
    print(f'stewart rig: {stats["ticks"]} ticks (period median {1e3 * med:.3f} ms, p99 '
          f'{1e3 * p99:.3f} ms, {stats.get("missed deadlines", 0)} missed), '
          f'{stats["rx"]} commands received, {stats["rx_rejected"]} rejected, '
          f'{stats["rx_lost"]} lost, {stats["held_ticks"]} held ticks '
          f'({stats["held_ticks_short"]} after a late tick of the rig), '
          f'{stats["watchdog trips"]} watchdog trips, {stats["e-stops"]} e-stops', flush=True)
    if args.stats:
        try:
            with open(args.stats, 'w') as fh:
                json.dump(stats, fh, indent=1, default=str)
        except OSError as exc:
            print(f'stewart: error: --stats {args.stats}: {one_line(exc)}', file=sys.stderr)


def _proxy(args, specs, stop):
    from stewart_sim.bridge import faults as fl
    from stewart_sim.bridge.faults import NETWORK_KINDS, FaultProxy
    bad = [f.kind for f in specs if f.kind not in NETWORK_KINDS]
    if bad:
        raise ValueError(f'--fault {bad[0]}: a proxy injects network faults only '
                         f'({", ".join(NETWORK_KINDS)})')
    try:
        proxy = FaultProxy((args.bind, args.port), args.proxy_to, specs, args.seed)
    except OSError as exc:
        raise ValueError(f'--bind {args.bind} --port {args.port}: {exc.strerror or exc}') \
            from None
    host, port = proxy.address
    print(f'stewart rig: proxy on {host}:{port} -> {args.proxy_to[0]}:{args.proxy_to[1]} '
          f'(faults: {", ".join(args.fault) or "none"})', flush=True)
    _levers(args)
    import time
    end = time.monotonic() + args.duration if args.duration else math.inf
    on_idle = _stdin_injector(proxy.inject, fl, stop.set) if args.faults_from_stdin else None
    try:
        proxy.run(lambda: stop() or time.monotonic() >= end, on_idle)
    finally:
        proxy.close()
    c = dict(proxy.counts, **proxy.net.counts)
    print('stewart rig: proxy relayed ' + ', '.join(f'{k} {v}' for k, v in c.items()),
          flush=True)
    return 0
