# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Every node process stops cleanly on SIGINT and SIGTERM (issue 14, item 2).

Real processes (``python -m <module>``), each in a namespace of its own on the run's domain
(conftest.py), all started at once (their start-up, imports and the numba cache, dominates a
loaded machine). A process is *up* when its node answers ``list_parameters``: its executor
spins. Then a signal (SIGINT for some, SIGTERM for others; a second SIGINT right after the first
for some: a Ctrl-C in a terminal under ``ros2 launch`` reaches each node twice) and the checks:
exit status 0 within a generous bound (timings are for ``bench/bench_exit.py``), no traceback,
the recorder's bag complete (``stewart bag info --json``) with its summary line printed.
"""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip('rclpy')

from bridge_rig import Proc, namespace, node_env  # noqa: E402

pytestmark = pytest.mark.ros

#: Generous bound of the test [s]; the measured times are in bench/bench_exit.py.
EXIT_BOUND_S = 5.0
UP_TIMEOUT_S = 300.0
PRESET = ['--params-file', 'config/ubc_1997.yaml']

#: (label, module, node answering list_parameters, extra ROS arguments, signals sent)
NODES = (
    ('plant', 'stewart_sim.plant_node', 'plant_node', ['-p', 'mode:=realtime'],
     (signal.SIGINT,)),
    ('controller', 'stewart_control.controller_node', 'controller_node', [],
     (signal.SIGTERM,)),
    ('kinematics', 'stewart_control.kinematics_node', 'kinematics_node', [],
     (signal.SIGINT, signal.SIGINT)),
    ('trajectory', 'stewart_control.trajectory_node', 'trajectory_node', [],
     (signal.SIGTERM, signal.SIGINT)),
    ('cueing', 'stewart_control.cueing_node', 'cueing_node', [], (signal.SIGINT,)),
    ('viz', 'stewart_sim.viz_node', 'viz_node', [], (signal.SIGTERM,)),
    ('composed', 'stewart_platform.app.bringup.composed', 'controller_node',
     ['-p', 'plant_node:mode:=realtime'], (signal.SIGINT, signal.SIGINT)),
)


def _start(repo_root, tmp_path):
    procs = {}
    for label, module, node, extra, sigs in NODES:
        ns = namespace(f'exit_{label}_')
        cmd = [sys.executable, '-m', module, '--ros-args', '-r', f'__ns:={ns}',
               '-r', f'/clock:={ns}/clock', *PRESET, *extra]
        procs[label] = (Proc(cmd, env=node_env(priority=0)), f'{ns}/{node}', sigs)
    ns = namespace('exit_record_')
    bag = tmp_path / 'bag'
    cmd = [sys.executable, '-m', 'stewart_platform.app.bag.record', str(bag), '--namespace', ns]
    procs['recorder'] = (Proc(cmd, env=node_env(priority=0)), f'{ns}/stewart_bag_record',
                         (signal.SIGINT, signal.SIGINT))
    return procs, bag


def _wait_spinning(names):
    """Wait until each node answers ``list_parameters`` (the benchmark's own wait)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'bench'))
    from bench_exit import wait_spinning
    return wait_spinning(names, UP_TIMEOUT_S)


def test_every_node_process_exits_cleanly_on_sigint_and_sigterm(repo_root, tmp_path,
                                                                 monkeypatch):
    monkeypatch.chdir(repo_root)
    procs, bag = _start(repo_root, tmp_path)
    try:
        for label, (p, _, _) in procs.items():
            assert p.proc.poll() is None, f'{label} ended at start:\n{p.text()[-2000:]}'
        missing = _wait_spinning([name for _, name, _ in procs.values()])
        assert not missing, f'not up within {UP_TIMEOUT_S} s: {missing}'
        time.sleep(0.5)             # the recorder records a little
        sent = {}
        for label, (p, _, sigs) in procs.items():
            sent[label] = time.monotonic()
            for sig in sigs:
                p.proc.send_signal(sig)
                time.sleep(0.02)
        for label, (p, _, sigs) in procs.items():
            try:
                status = p.proc.wait(timeout=EXIT_BOUND_S + 10.0)
            except subprocess.TimeoutExpired:
                status = None
            took = time.monotonic() - sent[label]
            p._thread.join(timeout=5.0)
            out = p.text()
            assert status == 0, f'{label}: status {status}:\n{out[-3000:]}'
            assert took < EXIT_BOUND_S, f'{label}: exit {took:.1f} s after {sigs}'
            assert 'Traceback' not in out and 'KeyboardInterrupt' not in out, \
                f'{label}:\n{out[-3000:]}'
    finally:
        for p, _, _ in procs.values():
            p.stop(timeout=2.0)
    rec = procs['recorder'][0].text()
    assert 'stewart bag record: ' in rec and ' messages: ' in rec, rec
    info = subprocess.run([sys.executable, '-m', 'stewart_platform.app.cli', 'bag', 'info',
                           '--json', str(bag)], capture_output=True, text=True, timeout=120)
    assert info.returncode == 0, info.stderr
    doc = json.loads(info.stdout)
    assert doc['complete'] is True, doc
