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
  QoS, EventsExecutor; ``bench_ros.ping_pong``), a bare Python 1 kHz loop alone
  (``run_bare_loop``: the floor of any realtime case on this machine) and lockstep
  (deterministic, the x error amplitude every realtime case is compared with);
* realtime, one lever added at a time: ``SCHED_FIFO`` (``--realtime-priority``), the plant's
  sleep-then-spin tick (``tick: spin``), manual garbage collection in the loop (``tick_gc:
  manual``; every process freezes its start-up heap anyway), the controller and the plant
  composed into one process (``compose``), fewer wake-ups of the other nodes (``/clock`` and
  ``platform_pose`` every 10th sample, no FK estimate in the kinematics node);
* lockstep with the levers that apply to it (composed, ``SCHED_FIFO``) against the ping-pong:
  without ``sync``, so that the loop is the plant <-> controller round trip the ping-pong
  stands for (the best of those cases is judged);
* the hardware bridge against a virtual rig (``run_bridge``): separate processes, composed
  (bridge, controller, kinematics in one process) and with the valve loop in a process of its
  own (``--valve-process``), each beside its floor measured in the same run: the rig and the
  valve-loop process alone, no ROS (``run_valve_loop_alone``), and the VM's steal.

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

#: The loop's CPU (the last one this process may use; measured on this VM: a spinning thread at
#: SCHED_FIFO saw gaps of up to 2.8 ms in 5 s on CPU 0, none on CPU 1), and the CPUs left for
#: everything else.
LOOP_CPU = max(os.sched_getaffinity(0))
OTHER_CPUS = ','.join(str(c) for c in sorted(os.sched_getaffinity(0) - {LOOP_CPU}))

#: The rig's CPU levers: on the loop's CPU, idle CPUs polling while it runs.
RIG_CPU_LEVERS = ['--cpus', str(LOOP_CPU), '--cpu-latency-us', '0']

FEWER_WAKEUPS = {'plant_node': [('clock_every_n', '10'), ('pose_every_n', '10')],
                 'kinematics_node': [('estimate_pose', 'false')]}


def _merge(*extras):
    """Node parameters ``{node: [(name, value)]}`` merged, a later value of a name replacing
    an earlier one.
    """
    out = {}
    for extra in extras:
        for node, params in extra.items():
            merged = dict(out.get(node, ()))
            merged.update(params)
            out[node] = list(merged.items())
    return out


def _levers():
    """The realtime cases, one lever added at a time: ``[(name, RunConfig options)]``."""
    steps = [
        ('timer tick (today)', {}, {}),
        ('+ SCHED_FIFO', {'realtime_priority': PRIORITY}, {}),
        ('+ sleep-then-spin tick', {'tick': 'spin'}, {}),
        ('+ manual gc in the loop', {}, {'plant_node': [('tick_gc', 'manual')]}),
        ('+ plant and controller composed', {'compose': True}, {}),
        ('+ fewer wake-ups', {}, FEWER_WAKEUPS),
        ('+ the loop on a CPU of its own', {'realtime_cpus': (LOOP_CPU,)}, {}),
        ('+ idle CPUs poll (latency 0)', {'cpu_latency_us': 0}, {}),
        # the kinematics node's playout delay (one pose interval, 9 ms at 100 Hz) is lag the
        # x error counts; without it the playout goes on along the last tangent between poses,
        # and a tick does not wait for a pose that comes at the stream's rate (it went out a
        # tick late: 9.2-9.9 against 9.0-9.4 mm of x error)
        ('+ no playout delay', {}, {'kinematics_node': [('max_interpolation_delay_s', '0.0'),
                                                        ('pose_wait_s', '0.0')]}),
        # the kinematics node ticks on /clock: at every 10th sample its setpoints are a 100 Hz
        # staircase (measured: 10.7 against 9.2-9.3 mm of x error)
        ('+ /clock at every sample', {}, {'plant_node': [('clock_every_n', '1')]}),
    ]
    out, options, params = [], {}, {}
    for name, more, more_params in steps:
        options = dict(options, **more)
        params = _merge(params, more_params)
        out.append((name, dict(options, extra_params=params) if params else dict(options)))
    return out


#: The realtime cases, one lever added at a time: (name, RunConfig options).
LEVERS = _levers()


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


def _failed(text):
    """The figures of a case that failed: its reason, no numbers."""
    return {'failed': text, 'ticks': 0, 'missed_fraction': float('nan'),
            'held_fraction': float('nan'), 'p99_run_s': float('nan'),
            'x_error_amplitude_m': float('nan')}


def run_realtime(platform, preset_file, tag, duration, options):
    from stewart_platform.errors import StewartError
    try:
        fig, res = bench_ros.run_case(platform, preset_file, tag, mode='realtime',
                                      duration_s=duration, executor='events', **options)
    except StewartError as exc:                  # a case that failed is reported, not fatal
        return dict(_failed(str(exc)), exit_codes_ok=False)
    out = realtime_figures(fig, res.plant_diag)
    out['exit_codes_ok'] = fig['exit_codes_ok']
    return out


def run_bridge(platform, preset_file, tag, duration_s, start_timeout_s=120.0, log_dir=None,
               timeouts=None, controller_params=(), compose=False, estimate_every_n=1,
               joint_states=True, compose_kinematics=False, trajectory_priority=None,
               publish_every_n=1, valve_process=False, cpus=False, playout_delay_s=None):
    """The 1 Hz x-sine on the wall clock through the hardware bridge to a virtual rig.

    Real processes on loopback: ``stewart rig`` (port 0, ``SCHED_FIFO`` ``PRIORITY``), the
    plant node with ``backend:=bridge`` and ``autostart:=true`` (engage: the ramp from the
    rig's rest pose to home, then the bumpless handover), the controller (its default fade-in
    ``engage_time_s``: a resume after a stale setpoint fades in, it does not jump), the
    kinematics node (its FK estimate of the measured lengths is the pose: a bridge to hardware
    has no other) and the trajectory node (``time_origin: zero`` on the wall clock, so the
    desired x at a stamp is the sine at that time); the plant (started once the others listen)
    at ``PRIORITY - 5``, the controller at ``PRIORITY - 10``, the kinematics and trajectory
    nodes at ``PRIORITY - 20`` (the kinematics at ``PRIORITY - 10`` did worse: 1 of 2 tries
    engaged). Measured
    from one second after the handover for ``duration_s``; the tick figures are the rig's (its
    ``--stats``: periods, missed deadlines); held commands are the unit's ticks without a new
    command over the measured window (the bridge's ``unit: held ticks`` on diagnostics, against
    its samples), ``state_at_end`` the bridge's state at its end.
    ``log_dir``: keep each process's output there (default: a temporary directory).
    ``timeouts``: ``(sensor, command, rig watchdog)`` [s] (default: the bridge's and the rig's
    own, 0.02, 0.05 and 0.1 s; the bridge tests use 0.1, 0.2 and 0.3 s).
    ``controller_params``: more ``NAME:=VALUE`` of the controller (e.g. a lower gain).
    ``compose``: the bridge plant and the controller in one process
    (:mod:`stewart_platform.app.bringup.composed`, linked in-process: each command computed
    and sent in the bridge's receive thread) at ``PRIORITY - 5``, instead of two.
    ``compose_kinematics`` (with ``compose``): the kinematics node in that process too
    (``--kinematics``: its setpoint tick and FK estimate in the receive thread, before the
    controller). ``estimate_every_n``: the kinematics node's FK estimate (the measured pose) on
    every n-th ``leg_state`` only. ``joint_states``: whether the bridge publishes them.
    ``publish_every_n``: the bridge's graph rate (its ``publish_every_n``).
    ``valve_process`` (with ``compose``): the valve loop and the controller's law in a process
    of its own (``--valve-process``; its receive thread at ``PRIORITY - 2``, the ROS process at
    ``PRIORITY - 10``).
    ``cpus``: the CPU levers: the rig and the bridge's receive thread on ``LOOP_CPU``, every
    ROS process on the others (``OTHER_CPUS``), the rig holding the CPU wake-up latency at 0.
    ``playout_delay_s``: the kinematics node's ``max_interpolation_delay_s``, its ticks not
    waiting for a pose (``pose_wait_s`` 0); default: its own.
    ``trajectory_priority``: the pose source's ``SCHED_FIFO`` priority (default
    ``PRIORITY - 20``; above the loop's processes, ``PRIORITY - 3``, its light 100 Hz work is
    never starved by theirs).
    """
    import re
    import signal
    import subprocess
    import tempfile
    import time

    import numpy as np

    from stewart_platform.app.bringup import RunConfig, ros_args
    from stewart_platform.app.bringup.commands import params_file_text
    from stewart_platform.app.bringup.figures import pose_source
    from stewart_platform.app.bringup.monitor import Monitor
    from stewart_platform.ros.dds import use_fastdds_profile
    from stewart_sim.metrics import half_peak_to_peak
    cfg = RunConfig(preset_file=str(preset_file), namespace=tag, executor='events')
    tmp = tempfile.TemporaryDirectory(prefix='bench_bridge_')
    work = Path(log_dir or tmp.name)
    work.mkdir(parents=True, exist_ok=True)
    procs = {}

    base_env = dict(os.environ)
    use_fastdds_profile(base_env)       # the project's DDS profile, as stewart run's processes

    if cpus and OTHER_CPUS:
        base_env['STEWART_RT_CPUS'] = OTHER_CPUS

    def spawn(name, cmd, priority):
        env = dict(base_env, STEWART_RT_PRIORITY=str(priority)) if priority else base_env
        with open(work / f'{name}.log', 'wb') as log:
            procs[name] = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log,
                                           stderr=subprocess.STDOUT, env=env,
                                           start_new_session=True)

    def tail(name):
        """The process's last error line (its last line when it has none): a throttled
        warning of another thread can come after the line that says why it ended.
        """
        lines = (work / f'{name}.log').read_text(errors='replace').strip().splitlines()
        errors = [line for line in lines if 'error' in line.lower()]
        return (errors or lines or [''])[-1]

    def running_until(deadline, why):
        """Raise for a process that exited, or ``why()`` once past ``deadline``."""
        dead = [n for n, p in procs.items() if p.poll() is not None]
        if dead:
            raise RuntimeError(f'{dead[0]} exited: {tail(dead[0])}')
        if time.monotonic() > deadline:
            raise RuntimeError(why())

    py = sys.executable
    monitor = None
    failed = None
    try:
        rig_extra, plant_extra = [], []
        if timeouts:
            sensor_s, command_s, watchdog_s = timeouts
            rig_extra = ['--watchdog', f'{watchdog_s:g}']
            plant_extra = [f'sensor_timeout_s:={float(sensor_s)!r}',
                           f'command_timeout_s:={float(command_s)!r}']
        spawn('rig', [py, '-m', 'stewart_platform.app.cli', 'rig', '--port', '0',
                      '--realtime-priority', str(PRIORITY), '--stats', str(work / 'rig.json'),
                      '--duration', f'{duration_s + start_timeout_s + 30.0:g}', *rig_extra,
                      *(RIG_CPU_LEVERS if cpus else [])], 0)
        end = time.monotonic() + 60.0
        port = None
        while port is None and time.monotonic() < end and procs['rig'].poll() is None:
            m = re.search(r'listening on [\d.]+:(\d+) ', (work / 'rig.log').read_text())
            port = int(m.group(1)) if m else time.sleep(0.1)
        if port is None:
            raise RuntimeError(f'the rig did not start: {tail("rig")}')
        base = ros_args(cfg)
        spawn('trajectory_node', [py, '-m', 'stewart_control.trajectory_node', *base,
                                  '-p', 'generator:=sine', '-p', 'axis:=x',
                                  '-p', 'amplitude:=0.05', '-p', 'frequency_hz:=1.0',
                                  '-p', 'rate_hz:=100.0', '-p', 'time_origin:=zero'],
              trajectory_priority or PRIORITY - 20)
        kin_params = [f'estimate_every_n:={int(estimate_every_n)}']
        if playout_delay_s is not None:     # and no wait for a pose (the levers' case)
            kin_params += [f'max_interpolation_delay_s:={float(playout_delay_s)!r}',
                           'pose_wait_s:=0.0']
        compose_kinematics = compose and compose_kinematics
        if not compose_kinematics:
            spawn('kinematics_node', [py, '-m', 'stewart_control.kinematics_node', *base,
                                      *[a for p in kin_params for a in ('-p', p)]],
                  PRIORITY - 20)
        ctl_params = list(controller_params)
        if not compose:
            spawn('controller_node', [py, '-m', 'stewart_control.controller_node', *base,
                                      *[a for p in ctl_params for a in ('-p', p)]],
                  PRIORITY - 10)
        # the pose and diagnostics only: three topics at 1 kHz into this ordinary-priority
        # process starve under the real-time ones, and the kernel's fair server then runs it
        # ahead of them (docs/bridge.md, real-time levers)
        monitor = Monitor(tag, 'events', pose_topic='platform_pose_estimate', samples=False)
        # the engage after the others' start-up (imports, compilation, discovery: seconds of
        # both cores), as an operator activates a rig once its nodes run
        end = time.monotonic() + start_timeout_s
        readers = (0 if compose_kinematics else 1) + (0 if compose else 1)  # kinematics, ctl
        while monitor.count('leg_state', False) < readers or \
                monitor.count('pose_command', True) < 1:
            monitor.spin_for(0.1)
            running_until(end, lambda: f'the nodes did not start within {start_timeout_s:g} s')
        valve_process = compose and valve_process
        plant_params = ['backend:=bridge', f'unit_port:={port}', 'autostart:=true',
                        f'realtime_priority:={PRIORITY - (2 if valve_process else 5)}',
                        f'publish_joint_states:={str(bool(joint_states)).lower()}',
                        f'publish_every_n:={int(publish_every_n)}', *plant_extra,
                        *([f'realtime_cpus:={LOOP_CPU}'] if cpus else [])]
        if compose:         # each node's parameters under its /** key
            (work / 'composed.yaml').write_text(params_file_text(
                {node: [p.split(':=', 1) for p in params]
                 for node, params in (('plant_node', plant_params),
                                      ('controller_node', ctl_params),
                                      ('kinematics_node', kin_params))}))
            cmd = [py, '-m', 'stewart_platform.app.bringup.composed',
                   *(['--kinematics'] if compose_kinematics else []),
                   *(['--valve-process'] if valve_process else []), *base, '--params-file',
                   str(work / 'composed.yaml')]
        else:
            cmd = [py, '-m', 'stewart_sim.plant_node', *base,
                   *[a for p in plant_params for a in ('-p', p)]]
        spawn('plant_node', cmd, PRIORITY - (10 if valve_process else 5))
        while monitor.plant_diag.get('bridge state') != 'active':
            monitor.spin_for(0.1)
            if monitor.plant_diag.get('bridge state') in ('safe', 'e-stop'):
                raise RuntimeError('the safe state before the measurement began: '
                                   f'{monitor.plant_diag.get("message", "")}')
            running_until(end, lambda: f'no handover within {start_timeout_s:g} s: '
                          f'{monitor.plant_diag.get("message", "no plant diagnostics")}')
        t_handover = time.time()
        monitor.spin_for(1.0)
        diag_start = dict(monitor.plant_diag)     # the unit's counters at the window's start
        cpu_start = _cpu_times()
        monitor.spin_for(duration_s)
        diag = dict(monitor.plant_diag)
        steal = _steal_fraction(cpu_start, _cpu_times())
    except RuntimeError as exc:
        failed = str(exc)
        diag = {}
        steal = float('nan')
    finally:
        for name in ('trajectory_node', 'kinematics_node', 'controller_node', 'plant_node',
                     'rig'):
            proc = procs.get(name)
            if proc is not None and proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in procs.values():
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        if monitor is not None:
            monitor.close()
    try:
        rig = json.loads((work / 'rig.json').read_text())
    except (OSError, ValueError):
        rig = {}
    tmp.cleanup()
    if failed:
        return _failed(failed)
    pose = np.array(monitor.pose, dtype=float).reshape(-1, 4)
    t = pose[:, 0] * 1e-9
    keep = (t >= t_handover + 1.0) & (t <= t_handover + 1.0 + duration_s)
    src = pose_source(cfg, platform)
    x_d = np.array([src.pose_at(ts)[0] for ts in t[keep]])
    ticks = int(rig.get('ticks', 0)) or 1

    def window(key):        # a counter of the plant's diagnostics over the measured window
        try:
            return int(float(diag[key])) - int(float(diag_start[key]))
        except (KeyError, ValueError):
            return 0
    samples = window('samples') or 1
    return {'ticks': ticks, 'missed': int(rig.get('missed deadlines', 0)),
            'missed_fraction': int(rig.get('missed deadlines', 0)) / ticks,
            'held': window('unit: held ticks'),
            'held_fraction': window('unit: held ticks') / samples,
            # over the rig's whole run: held ticks that followed a full period (the host's
            # share; the others followed a late tick of the rig itself)
            'held_full_period_fraction': (int(rig.get('held_ticks', 0)) -
                                          int(rig.get('held_ticks_short', 0))) / ticks,
            'p99_run_s': float(rig.get('period p99 [s]', 'nan')),
            'x_error_amplitude_m': half_peak_to_peak(x_d - pose[keep, 1]),
            'samples_seen': int(keep.sum()), 'rig': rig,
            'window_samples': samples, 'state_at_end': diag.get('bridge state', ''),
            'steal_fraction': steal,
            'round_trip': {k: v for k, v in diag.items() if 'round trip' in k}}


BARE_LOOP = """
import json, os, sys, time
import numpy as np
from stewart_platform.realtime import Ticker, freeze_heap, hold_cpu_latency
os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(sys.argv[1])))
if len(sys.argv) > 3:                    # the CPU levers: a CPU of its own, idle CPUs poll
    os.sched_setaffinity(0, {int(sys.argv[3])})
    hold_cpu_latency(0)
freeze_heap()
ticker = Ticker(1e-3, 2e-4)
walls = []
end = time.monotonic() + float(sys.argv[2])
ticker.start()
while True:
    now = ticker.wait()
    if now >= end:
        break
    walls.append(now)
    x = np.zeros(18)                     # a token of work: a small array, as a tick makes
dt = np.diff(walls)
print(json.dumps({'ticks': len(walls), 'missed': int(np.count_nonzero(dt > 1.5e-3)),
                  'p99_period_s': float(np.percentile(dt, 99)), 'max_period_s': float(dt.max())}))
"""


def run_bare_loop(duration_s, cpus=False):
    """The floor of any Python 1 kHz loop here: a bare sleep-then-spin :class:`Ticker` at
    ``SCHED_FIFO`` ``PRIORITY`` in a process of its own, nothing else running, ``duration_s``;
    its missed deadlines, its p99 period, the VM's steal over it. ``cpus``: the CPU levers
    (on ``LOOP_CPU`` only, the CPU wake-up latency held at 0).
    """
    import subprocess
    cpu0 = _cpu_times()
    proc = subprocess.run([sys.executable, '-c', BARE_LOOP, str(PRIORITY), f'{duration_s:g}',
                           *([str(LOOP_CPU)] if cpus else [])],
                          capture_output=True, text=True, timeout=duration_s + 60.0)
    steal = _steal_fraction(cpu0, _cpu_times())
    if proc.returncode != 0:
        return _failed(proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else
                       f'exit status {proc.returncode}')
    r = json.loads(proc.stdout)
    r['missed_fraction'] = r['missed'] / max(1, r['ticks'])
    r['steal_fraction'] = steal
    return r


def run_valve_loop_alone(platform, duration_s, amplitude_m=0.01, cpus=False):
    """The floor of the bridge on this machine: the rig and the valve-loop process with no ROS.

    ``stewart rig`` (port 0, ``SCHED_FIFO`` ``PRIORITY``) and a
    :class:`stewart_sim.bridge.valve_process.ProcessHost` (its receive thread at ``PRIORITY -
    2``) driven from this process: engage, hand over, then every leg follows a 1 Hz sine of
    ``amplitude_m`` about home for ``duration_s`` (setpoints at 500 Hz through the shared
    memory). Whatever the ROS pipeline adds comes on top of these figures: held commands
    (the unit's counter over the window), the rig's missed deadlines and the share of its held
    ticks that followed a full period, the round trip, the VM's steal. ``cpus``: the CPU
    levers (the rig and the receive thread on ``LOOP_CPU``, the rig holding the CPU wake-up
    latency at 0).
    """
    import re
    import subprocess
    import tempfile
    import time

    import numpy as np

    from stewart_control import controller_node
    from stewart_platform.kinematics import leg_lengths
    from stewart_sim.bridge.host import ACTIVE, BridgeSettings
    from stewart_sim.bridge.valve_process import ProcessHost
    home = leg_lengths(platform.geometry, platform.geometry.home_pose)
    values = controller_node.parameter_values(platform)
    with tempfile.TemporaryDirectory(prefix='bench_loop_') as tmp:
        stats = Path(tmp) / 'rig.json'
        rig = subprocess.Popen(
            [sys.executable, '-m', 'stewart_platform.app.cli', 'rig', '--port', '0',
             '--realtime-priority', str(PRIORITY), '--stats', str(stats), '--duration',
             f'{duration_s + 60.0:g}', *(RIG_CPU_LEVERS if cpus else [])],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, start_new_session=True)
        host = None
        try:
            port = None
            for line in rig.stdout:
                m = re.search(r'listening on [\d.]+:(\d+) ', line)
                if m:
                    port = int(m.group(1))
                    break
            if port is None:
                return _failed('the rig did not start')
            host = ProcessHost(platform, BridgeSettings(
                unit=('127.0.0.1', port), realtime_priority=PRIORITY - 2,
                realtime_cpus=(LOOP_CPU,) if cpus else ()), values)
            host.configure()
            ok, text = host.activate()
            if not ok:
                return _failed(f'engage: {text}')
            end = time.monotonic() + 10.0
            while host.state != ACTIVE and time.monotonic() < end:
                host.on_setpoint(home)
                time.sleep(0.002)
            t0 = time.monotonic()
            st0 = host.status()
            cpu0 = _cpu_times()
            while time.monotonic() - t0 < duration_s:
                t = time.monotonic() - t0
                host.on_setpoint(home + amplitude_m * np.sin(2.0 * np.pi * t))
                host.poll()
                time.sleep(0.002)
            st = host.status()
            steal = _steal_fraction(cpu0, _cpu_times())
        finally:
            if host is not None:
                host.close()
            rig.terminate()
            try:
                rig.wait(timeout=30)
            except subprocess.TimeoutExpired:
                rig.kill()
                rig.wait()
        r = json.loads(stats.read_text())
    samples = (int(st['samples']) - int(st0['samples'])) or 1
    ticks = int(r.get('ticks', 0)) or 1
    return {'state_at_end': st['bridge state'], 'window_samples': samples,
            'held_fraction': (int(st['unit: held ticks']) - int(st0['unit: held ticks'])) /
            samples,
            'held_full_period_fraction': (int(r.get('held_ticks', 0)) -
                                          int(r.get('held_ticks_short', 0))) / ticks,
            'missed_fraction': int(r.get('missed deadlines', 0)) / ticks,
            'p99_run_s': float(r.get('period p99 [s]', 'nan')),
            'round_trip': {k: v for k, v in st.items() if 'round trip' in k},
            'steal_fraction': steal, 'rig': r}


def _cpu_times():
    """The machine's CPU time counters (``/proc/stat``, the ``cpu`` line; ``[]`` elsewhere)."""
    try:
        with open('/proc/stat') as f:
            return [int(v) for v in f.readline().split()[1:]]
    except (OSError, ValueError):
        return []


def _steal_fraction(before, after):
    """Share of the CPU time the hypervisor took (steal) between two :func:`_cpu_times`: a
    virtual machine's CPUs lost to other guests, which no trace inside it shows.
    """
    if len(before) < 8 or len(after) < 8:
        return float('nan')
    d = [b - a for a, b in zip(before, after)]
    total = sum(d[:8])
    return d[7] / total if total > 0 else float('nan')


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
    for key, cpus, how in (('bare loop', False, ''),
                           ('bare loop, CPU levers', True,
                            f', on CPU {LOOP_CPU} only, idle CPUs polling')):
        bare = run_bare_loop(lever_s, cpus=cpus)
        out[key] = bare
        print(f'bare Python 1 kHz loop (SCHED_FIFO {PRIORITY}, sleep-then-spin, alone{how}; '
              'the floor of every realtime case): ' +
              ('FAILED: ' + bare['failed'] if 'failed' in bare else
               f'missed {100 * bare["missed_fraction"]:.3f} %, p99 '
               f'{1e3 * bare["p99_period_s"]:.3f} ms, VM steal '
               f'{100 * bare["steal_fraction"]:.1f} %'))

    print(f'\nLockstep, {final_s:g} s of sim time')
    out['lockstep'] = {}
    # 'sync' is the deterministic recipe (the trajectory at the plant rate, sync_setpoints):
    # the tracking every realtime case is compared with. Without it the trajectory node's
    # poses race the lockstep plant (its x error measures that race, not the loop) and the
    # loop is the plant <-> controller round trip alone: the 0.82 ms against the
    # ping-pong, the case the lockstep ratio is judged on.
    lockstep_cases = [('separate processes, sync', {'sync': True}),
                      ('separate processes (the loop)', {}),
                      ('composed (the loop)', {'compose': True}),
                      ('composed + SCHED_FIFO (the loop)', {'compose': True,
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
    x_ref = out['lockstep']['separate processes, sync']['x_error_amplitude_m']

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
              f'{1e3 * r["x_error_amplitude_m"]:10.3f} {100 * dx:+10.1f}%' +
              (f'  (VM steal {100 * r["steal_fraction"]:.1f} %; held after a full period '
               f'{100 * r["held_full_period_fraction"]:.3f} %)' if 'steal_fraction' in r
               else ''))

    for i, (name, options) in enumerate(LEVERS):
        r = run_realtime(platform, preset_file, f'{tag}_lv{i}', lever_s, options)
        out['levers'][name] = r
        row(name, r)

    for key, cpus, how in (('valve loop alone', False, ''),
                           ('valve loop alone, CPU levers', True,
                            f', the loop on CPU {LOOP_CPU}, idle CPUs polling')):
        r = run_valve_loop_alone(platform, final_s, cpus=cpus)
        out[key] = r
        print(f'The valve loop and the rig alone, no ROS ({final_s:g} s{how}; the floor of the '
              'bridge here): ' + ('FAILED: ' + r['failed'] if 'failed' in r else
                                  f'held {100 * r["held_fraction"]:.2f} % (after a full period '
                                  f'{100 * r["held_full_period_fraction"]:.3f} %), rig missed '
                                  f'{100 * r["missed_fraction"]:.3f} %, p99 '
                                  f'{1e3 * r["p99_run_s"]:.2f} ms, VM steal '
                                  f'{100 * r["steal_fraction"]:.1f} %'))
    print(f"\nBridge + virtual rig (wall clock, {final_s:g} s after the handover; the rig's "
          'ticks)')
    print(head)
    r = run_bridge(platform, preset_file, f'{tag}_br', final_s)
    out['bridge'] = r
    row('bridge + rig', r)
    # the best variant of docs/measurements.md: bridge, controller and kinematics composed,
    # the FK estimate at 100 Hz, the pose source above the loop's processes, the graph's
    # copies of the loop-rate topics at 100 Hz
    r = run_bridge(platform, preset_file, f'{tag}_brc', final_s, compose=True,
                   compose_kinematics=True, estimate_every_n=10,
                   trajectory_priority=PRIORITY - 3, publish_every_n=10)
    out['bridge composed'] = r
    row('bridge + rig, composed', r)
    # the same with the valve loop and the controller's law in a process of their own
    r2 = run_bridge(platform, preset_file, f'{tag}_brv', final_s, compose=True,
                    compose_kinematics=True, estimate_every_n=10,
                    trajectory_priority=PRIORITY - 3, publish_every_n=10, valve_process=True)
    out['bridge valve process'] = r2
    row('bridge + rig, valve process', r2)
    # + the CPU levers (the rig and the valve loop on LOOP_CPU, the ROS processes on the
    # others, idle CPUs polling) and no playout delay
    r3 = run_bridge(platform, preset_file, f'{tag}_brl', final_s, compose=True,
                    compose_kinematics=True, estimate_every_n=10,
                    trajectory_priority=PRIORITY - 3, publish_every_n=10, valve_process=True,
                    cpus=True, playout_delay_s=0.0)
    out['bridge valve process, every lever'] = r3
    row('bridge + rig, valve process, all', r3)
    for name, res in (('composed', r), ('valve process', r2), ('valve process, all', r3)):
        if res.get('round_trip'):
            print(f'  bridge round trip, {name}: ' +
                  ', '.join(f'{k} {v}' for k, v in res['round_trip'].items()))

    final_name, final_options = LEVERS[-1]
    print(f'\nFinal set-up ({final_name[2:]}, every lever), {final_s:g} s')
    print(head)
    r = run_realtime(platform, preset_file, f'{tag}_final', final_s, final_options)
    out['final'] = r
    row('all levers', r)
    ls = min((v for k, v in out['lockstep'].items() if '(the loop)' in k),
             key=lambda v: v['ratio_vs_ping_pong'])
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
