# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The bridge's valve loop in a process of its own (stewart_sim.bridge.valve_process), without
ROS: a real rig process on loopback, the real child process, the shared memory and the pipe.
"""

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import bridge_rig  # noqa: E402

from stewart_platform.kinematics import leg_lengths  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402
from stewart_sim.bridge import host as bridge_host  # noqa: E402
from stewart_sim.bridge.valve_process import ProcessHost, ValveProcessError  # noqa: E402

PLATFORM = load_preset()
HOME_L = leg_lengths(PLATFORM.geometry, PLATFORM.geometry.home_pose)
SETTINGS = dict(sensor_timeout_s=0.2, command_timeout_s=0.3, engage_speed_mps=0.2,
                settle_timeout_s=10.0, realtime_priority=75)


def controller_values(**overrides):
    """The controller node's parameter values with its defaults (as the node resolves them)."""
    from stewart_control.controller_node import parameter_values
    return parameter_values(PLATFORM, **overrides)


def _allowed_cpus(pid):
    """``{thread id: its allowed CPU list}`` of process ``pid`` (``/proc``)."""
    out = {}
    for task in Path(f'/proc/{pid}/task').iterdir():
        for line in (task / 'status').read_text().splitlines():
            if line.startswith('Cpus_allowed_list:'):
                out[int(task.name)] = line.split(':', 1)[1].strip()
    return out


def _alive(pid):
    """Whether process ``pid`` runs (a zombie does not)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return False
    return state != 'Z'


def test_the_loop_engages_hands_over_and_tracks_from_its_own_process():
    """Configure / activate through the pipe; the setpoint through shared memory; each sensor
    packet answered by the child's law (the handover, then the external commands); every sample
    back through the ring; a gain refused there is one ValueError; the safe state on request,
    then an engage again; an e-stop answered at once while the park blocks; close ends the
    child.
    """
    rig, port = bridge_rig.rig('--watchdog', '0.3')
    samples = []
    logs = []
    loop_cpu = max(os.sched_getaffinity(0))   # the receive thread's CPU of its own
    host = ProcessHost(PLATFORM, bridge_host.BridgeSettings(unit=('127.0.0.1', port),
                                                            realtime_cpus=(loop_cpu,),
                                                            **SETTINGS),
                       controller_values(engage_time_s=0.0), samples.append,
                       lambda level, text: logs.append((level, text)))
    try:
        assert host.pid != os.getpid() and _alive(host.pid)
        everywhere = _allowed_cpus(host.pid)[host.pid]
        pose = host.configure()
        assert pose is not None and abs(pose[2] - PLATFORM.geometry.home_pose[2]) < 0.5
        # the receive thread alone is moved to its CPU; the child's main thread keeps its own
        cpus = _allowed_cpus(host.pid)
        assert list(cpus.values()).count(str(loop_cpu)) == 1 or everywhere == str(loop_cpu), \
            cpus
        assert cpus[host.pid] == everywhere, cpus
        ok, text = host.activate()
        assert ok, text
        assert host.state == bridge_host.HOLDING
        end = time.monotonic() + 10.0
        while host.state != bridge_host.ACTIVE and time.monotonic() < end:
            host.on_setpoint(HOME_L)
            host.poll()
            time.sleep(0.005)
        assert host.state == bridge_host.ACTIVE, host.status()['handover']
        n0 = host.counts['samples']
        before = samples[-1].leg_state[:, 0].copy()
        for _ in range(100):                      # 0.5 s of setpoints at 200 Hz
            host.on_setpoint(HOME_L + 0.002)
            host.poll()
            time.sleep(0.005)
        host.poll()
        st = host.status()
        assert st['bridge state'] == bridge_host.ACTIVE
        assert int(st['external commands']) > 300            # one per sample, about 500
        assert host.counts['samples'] - n0 > 300
        assert samples and samples[-1].state == bridge_host.ACTIVE
        assert np.all(np.abs(samples[-1].command) <= 1.0)
        # the controller in the child follows the 2 mm step (its load offset cancels)
        ctl = host.controller_status()
        assert ctl['holding'] is False and ctl['samples'] > 300
        moved = samples[-1].leg_state[:, 0] - before
        assert np.max(np.abs(moved - 0.002)) < 0.3e-3, moved
        # the samples of the ring are whole and in order (the unit's sequence)
        seqs = [s.seq for s in samples[-200:]]
        assert np.all(np.diff(seqs) >= 1)
        with pytest.raises(ValueError, match='kq'):
            host.set_controller_parameters({'kq_m2ps': 1.0})   # pressure_feedback has none
        assert host.set_controller_parameters({'kp_per_m2': 10.0}) == {'kp': 10.0}
        assert host.controller_status()['kp [1/m^2]'] == 10.0
        assert any('handover' in text for _, text in logs), logs
        # the safe state asked for from the ROS side (a foreign valve_command publisher, a
        # linked node's failure): the valves off at once; deactivate, then engage again
        t_safe = time.monotonic()
        host.go_safe('test safe state')
        assert host.state == bridge_host.SAFE
        rig.wait_line(r': disabled$', timeout=5.0, after=t_safe)
        assert host.status()['reason'] == 'test safe state'
        assert host.deactivate()[0] and host.state == bridge_host.INACTIVE
        ok, text = host.activate()
        assert ok and host.state == bridge_host.HOLDING, text
        # the park blocks (a thread of its own in the child): an e-stop is served meanwhile
        park = []
        parking = threading.Thread(target=lambda: park.append(host.deactivate()))
        parking.start()
        end = time.monotonic() + 5.0
        while host.state != bridge_host.PARKING and time.monotonic() < end:
            time.sleep(0.01)
        t0 = time.monotonic()
        ok, text = host.estop('test e-stop')
        assert ok and time.monotonic() - t0 < 1.0, text
        rig.wait_line(r'disabled: e-stop', timeout=5.0)
        parking.join(timeout=20.0)
        assert park and park[0][0] is False, park
        assert host.state == bridge_host.ESTOP
    finally:
        host.close()
        rig.stop()
    assert not _alive(host.pid)
    with pytest.raises(ValveProcessError):
        host.controller_status()


PARENT = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {test_dir!r})
    from test_valve_process import PLATFORM, SETTINGS, HOME_L, controller_values
    from stewart_sim.bridge import host as bridge_host
    from stewart_sim.bridge.valve_process import ProcessHost
    host = ProcessHost(PLATFORM, bridge_host.BridgeSettings(unit=('127.0.0.1', {port}),
                                                            **SETTINGS),
                       controller_values(engage_time_s=0.0))
    host.configure()
    ok, text = host.activate()
    while host.state != bridge_host.ACTIVE:
        host.on_setpoint(HOME_L)
        time.sleep(0.005)
    print('active', host.pid, flush=True)
    while True:
        host.on_setpoint(HOME_L)
        time.sleep(0.005)
""")


@pytest.mark.parametrize('victim', ['owner', 'loop'])
def test_the_loop_disables_the_valves_when_it_or_its_ros_process_ends(victim):
    """While the valves are driven: the process that owns the loop SIGKILLed (the child sees
    the pipe's end), or the loop's process sent SIGTERM: the valves are disabled at once (the
    unit is disabled without its watchdog) and the child exits.
    """
    rig, port = bridge_rig.rig('--watchdog', '2.0')
    parent = subprocess.Popen(
        [sys.executable, '-c', PARENT.format(test_dir=str(Path(__file__).resolve().parent),
                                             port=port)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        line = ''
        end = time.monotonic() + 120.0
        while not line.startswith('active') and time.monotonic() < end:
            line = parent.stdout.readline()
            assert line or parent.poll() is None, 'the parent ended before the handover'
        assert line.startswith('active'), line
        child = int(line.split()[1])
        rig.wait_line(r': enabled$')
        killed = time.monotonic()
        if victim == 'owner':
            parent.send_signal(signal.SIGKILL)
            parent.wait(timeout=10)
        else:
            os.kill(child, signal.SIGTERM)
        arrival, _ = rig.wait_line(r': disabled$', timeout=5.0, after=killed)
        assert arrival - killed < 1.0          # not the 2 s watchdog
        end = time.monotonic() + 5.0
        while _alive(child) and time.monotonic() < end:
            time.sleep(0.05)
        assert not _alive(child)
        assert 'disabled: watchdog' not in rig.text()
    finally:
        if parent.poll() is None:
            parent.kill()
        rig.stop()

