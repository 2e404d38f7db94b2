# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The real-time levers of stewart_platform.realtime in real processes: CPU affinity and the CPU
wake-up latency request, from the environment a node process reads and from the command lines.
"""

import os
import subprocess
import sys
import textwrap

import pytest

from stewart_platform import realtime
from stewart_platform.app.bringup import RunConfig
from stewart_platform.app.bringup.commands import node_environment

ALLOWED = sorted(os.sched_getaffinity(0))

CHILD = textwrap.dedent("""
    import os, sys, threading, time
    from stewart_platform import realtime
    started = threading.Event()
    t = threading.Thread(target=lambda: (started.set(), time.sleep(30)), daemon=True)
    t.start(); started.wait()
    out = realtime.apply_from_environment(log=lambda text: print('log:', text, flush=True))
    late = threading.Thread(target=lambda: time.sleep(30), daemon=True)
    late.start()
    for tid in realtime.thread_ids():
        print('cpus', tid, sorted(os.sched_getaffinity(tid)), flush=True)
    print('ready', out['affinity'], out['cpu_latency'], flush=True)
    sys.stdin.read()
""")


def _child(env):
    return subprocess.Popen([sys.executable, '-c', CHILD], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, **env))


def _until_ready(proc):
    lines = []
    for line in proc.stdout:
        lines.append(line.strip())
        if line.startswith('ready'):
            return lines
    raise AssertionError(f'the child ended: {lines}')


@pytest.mark.parametrize('text, cpus', [('0', (0,)), (' 0 ', (0,)), ('0,0', (0,)),
                                        ('0-0', (0,))])
def test_cpu_lists_parse_to_sorted_tuples(text, cpus):
    assert realtime.parse_cpus(text) == cpus


@pytest.mark.parametrize('text, named', [('', "''"), ('x', "'x'"), ('1-0', "'1-0'"),
                                         ('0,', "'0,'"), ('1-', "'1-'"),
                                         ('4096', 'CPU 4096'),
                                         ('-1', "'-1'")])
def test_a_bad_cpu_list_names_the_text_and_the_cpus_allowed(text, named):
    with pytest.raises(ValueError) as err:
        realtime.parse_cpus(text)
    assert named in str(err.value) and 'allowed here: ' in str(err.value), str(err.value)


def test_the_environment_pins_every_thread_of_the_process_and_the_later_ones():
    cpu = ALLOWED[-1]
    proc = _child({realtime.CPUS_ENV: str(cpu)})
    try:
        lines = _until_ready(proc)
    finally:
        proc.kill()
        proc.wait()
    pinned = [line for line in lines if line.startswith('cpus')]
    assert len(pinned) >= 3, lines           # the main thread, one before, one after
    assert all(line.endswith(f'[{cpu}]') for line in pinned), lines
    assert lines[-1] == 'ready True False', lines


@pytest.mark.parametrize('key, value', [(realtime.CPUS_ENV, '9999'),
                                        (realtime.CPUS_ENV, 'one'),
                                        (realtime.CPU_LATENCY_ENV, '-5'),
                                        (realtime.CPU_LATENCY_ENV, 'low'),
                                        (realtime.PRIORITY_ENV, '100')])
def test_a_malformed_lever_in_the_environment_names_the_variable(key, value):
    with pytest.raises(ValueError) as err:
        realtime.check_environment({key: value})
    assert key in str(err.value) and repr(value) in str(err.value), str(err.value)


def _latency_device_writable():
    try:
        os.close(os.open(realtime.CPU_LATENCY_DEVICE, os.O_WRONLY))
        return True
    except OSError:
        return False


def test_the_latency_request_lasts_as_long_as_the_process():
    """While a process holds 0 us the kernel's value is 0; once it is killed (no clean-up of
    its own) the kernel drops the request and the value is back to what it was.
    """
    if not _latency_device_writable():
        # where it is refused the lever says so and the node runs on
        ok, text = realtime.hold_cpu_latency(0)
        assert not ok and 'refused' in text, text
        pytest.skip(f'{realtime.CPU_LATENCY_DEVICE} is not writable here: {text}')
    before = realtime.current_cpu_latency()
    proc = _child({realtime.CPU_LATENCY_ENV: '0'})
    try:
        lines = _until_ready(proc)
        assert lines[-1] == 'ready False True', lines
        assert realtime.current_cpu_latency() == 0
    finally:
        proc.kill()
        proc.wait()
    assert realtime.current_cpu_latency() == before


def test_hold_cpu_latency_checks_its_value():
    for bad in (-1, realtime.CPU_LATENCY_MAX_US + 1, 1.5, True):
        with pytest.raises(ValueError, match='CPU latency'):
            realtime.hold_cpu_latency(bad)


def test_a_run_puts_the_loop_on_its_cpus_and_every_other_process_on_the_rest():
    cfg = RunConfig(preset_file='unused.yaml', realtime_priority=80,
                    realtime_cpus=(ALLOWED[-1],), cpu_latency_us=0)
    rest = ','.join(str(c) for c in ALLOWED[:-1])
    plant = node_environment(cfg, 'plant_node')
    assert plant == {realtime.PRIORITY_ENV: '80', realtime.CPUS_ENV: str(ALLOWED[-1]),
                     realtime.CPU_LATENCY_ENV: '0'}
    assert node_environment(cfg, 'controller_node')[realtime.CPUS_ENV] == str(ALLOWED[-1])
    for name in ('kinematics_node', 'trajectory_node'):
        env = node_environment(cfg, name)
        assert env.get(realtime.CPUS_ENV) == (rest or None), env
        assert realtime.CPU_LATENCY_ENV not in env and env[realtime.PRIORITY_ENV] == '70'
    assert node_environment(RunConfig(preset_file='unused.yaml'), 'plant_node') == {}
