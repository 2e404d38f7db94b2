# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart run``: the four nodes as processes, the figures, clean stops, no process left.

Run as a user would (``python -m stewart_platform.app.cli run ...``), with the per-run
``ROS_DOMAIN_ID`` of conftest.py, ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a namespace of
its own per test (so no two runs share a topic or a ``/clock``).
"""

import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip('rclpy')

# Separate node processes on a shared 2-core machine: a rare scheduling stall is retried once
# (pytest-rerunfailures); a real fault fails both runs.
pytestmark = [pytest.mark.ros, pytest.mark.flaky(reruns=1)]

REPO = Path(__file__).resolve().parent.parent
NODE_NAMES = ('trajectory_node', 'kinematics_node', 'controller_node', 'plant_node')
_RUN = itertools.count()


def _namespace():
    return f'bringup{os.getpid()}_{next(_RUN)}'


def _command(*args):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env['PYTHONPATH'] = os.pathsep.join([str(REPO)] + [p for p in [env.get('PYTHONPATH')] if p])
    return [sys.executable, '-m', 'stewart_platform.app.cli', 'run', *map(str, args)], env


def _node_pids(namespace):
    """PIDs of processes whose command line holds ``__ns:=/<namespace>``."""
    needle = f'__ns:=/{namespace}'.encode()
    pids = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / 'cmdline').read_bytes()
        except OSError:
            continue
        if needle in cmdline.split(b'\0'):
            pids.append(int(entry.name))
    return pids


def _no_node_left(namespace, timeout=5.0):
    end = time.monotonic() + timeout
    while _node_pids(namespace) and time.monotonic() < end:
        time.sleep(0.1)
    return _node_pids(namespace) == []


def test_run_for_a_duration_prints_the_figures_and_leaves_no_process():
    ns = _namespace()
    # --sync: deterministic figures (the default set-up's tracking depends on machine load)
    cmd, env = _command('--duration', 1, '--namespace', ns, '--json', '--sync')
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    fig = json.loads(proc.stdout)
    assert fig['samples'] == 1000 and fig['commands'] == 1000
    assert fig['exit_codes'] == dict.fromkeys(NODE_NAMES, 0)
    assert len(fig['leg_rms_error_m']) == len(fig['leg_peak_error_m']) == 6
    # tracking: the legs follow the 0.05 m x-sine to a small fraction of it
    assert 0.0 < max(fig['leg_peak_error_m']) < 0.25 * 0.05
    assert 0.0 < fig['x_error_amplitude_m'] < 0.5 * 0.05
    assert 0.0 < fig['command_abs_max'] <= 1.0
    assert fig['wall_per_sample_s'] > 0.0 and fig['realtime_factor'] > 0.0
    assert _no_node_left(ns)


def test_realtime_mode_reports_the_plant_period_statistics():
    ns = _namespace()
    cmd, env = _command('--duration', 1, '--namespace', ns, '--mode', 'realtime')
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert 'samples' in proc.stdout and 'period median [s] =' in proc.stdout
    assert 'RMS [mm]' in proc.stdout
    assert _no_node_left(ns)


def test_composed_process_takes_its_parameters_under_a_namespace_and_links_in_process(
        tmp_path):
    """The plant and the controller in one process (``compose``) under the run's namespace: the
    parameters reach both nodes (a ``-p plant_node:mode:=...`` rule did not: the plant ran in
    lockstep with its defaults), and the in-process link answers every realtime tick, so no
    tick applies a held command.
    """
    from pipeline_rig import run_config

    from stewart_platform.app import bringup
    from stewart_platform.preset import load_preset
    res = bringup.run(run_config('composed', mode='realtime', duration_s=1.0, compose=True,
                                 tick='spin', log_dir=str(tmp_path),
                                 extra_params={'controller_node': [('kp_per_m2', '20.0')]}),
                      load_preset())
    assert res.exit_codes and set(res.exit_codes.values()) == {0}, res.exit_codes
    diag = res.plant_diag
    assert diag['mode'] == 'realtime' and int(diag['steps']) == 1000, diag
    assert int(float(diag['tick periods (run)'])) == 999          # ticked by the spin loop
    assert int(float(diag.get('late commands', 0))) == 0, diag
    assert int(diag['commands']) >= 999
    log = (tmp_path / 'plant_node.log').read_text()
    assert 'kp = 20 1/m^2' in log, log
    fig = res.figures()           # tracking in real time depends on the load: see bench/
    assert 0.0 < fig['command_abs_max'] <= 1.0


@pytest.mark.parametrize('sig, keep', [(signal.SIGINT, None), (signal.SIGTERM, 0.2)])
def test_a_signal_mid_run_stops_every_node_cleanly(sig, keep, tmp_path):
    """A run until Ctrl-C stops every node cleanly on SIGINT or SIGTERM; its figures cover
    the newest ``--keep`` seconds of samples (200 at 1 kHz), and it says so.
    """
    ns = _namespace()
    cmd, env = _command('--namespace', ns, '--log-dir', tmp_path,
                        *(['--keep', keep] if keep else []))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, cwd=REPO, start_new_session=True)
    try:
        head = [proc.stdout.readline() for _ in range(2)]     # blocks until the loop runs
        assert head[1].startswith('stewart run: running'), head
        assert len(_node_pids(ns)) == 4
        time.sleep(1.0)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 0, err
    samples = int(out.split(' samples,', 1)[0].split()[-1])
    assert 'RMS [mm]' in out
    if keep is None:
        assert samples > 100 and 'figures over the newest' not in out
    else:
        assert samples == 200, out
        received = int(out.split('figures over the newest 200 of ', 1)[1].split()[0])
        assert received > 200, out
    assert _no_node_left(ns)
    for name in NODE_NAMES:
        assert 'Traceback' not in (tmp_path / f'{name}.log').read_text()


def test_a_bad_node_parameter_is_refused_before_any_node_starts():
    """Issue 15 item 15: a --param value the node would refuse is checked against what the node
    declares before anything starts (before: the plant process started, refused it and exited
    1, ``plant_node exited``): one line naming it, status 2, no node process.
    """
    ns = _namespace()
    cmd, env = _command('--duration', 1, '--namespace', ns, '--param', 'plant_node:legs:=bogus')
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        'stewart: error: --param plant_node:legs:=bogus')
    assert "'bogus' is not allowed" in lines[0]
    assert _no_node_left(ns)


def test_bad_param_syntax_is_a_usage_error():
    cmd, env = _command('--param', 'nobody:x:=1')
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=60)
    assert proc.returncode == 2 and proc.stderr.count('\n') == 1
