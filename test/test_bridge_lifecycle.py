# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The plant node with the bridge backend against a virtual rig: real processes, real sockets.

The rig (``stewart rig``) and the plant node (``backend:=bridge``) are processes of their own;
the test drives the node with rclpy's lifecycle client (``change_state``, ``get_state``) and the
``~/estop`` service, as ``ros2 lifecycle`` and ``ros2 service call`` do, and reads what the rig
itself printed (its enable / disable events) to time the safe state at the valves.
"""

import os
import signal
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

import bridge_rig  # noqa: E402

from stewart_platform.kinematics import leg_lengths  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402
from stewart_sim.backends import leg_forces  # noqa: E402

pytestmark = [pytest.mark.ros]

PLATFORM = load_preset()
GEO = PLATFORM.geometry
HOME_L = leg_lengths(GEO, GEO.home_pose)
REST_Z = -0.05
REST_L = leg_lengths(GEO, GEO.home_pose + np.array([0, 0, REST_Z, 0, 0, 0]))
#: Timeouts of the plant node and the rig here: the defaults (0.02, 0.05 and 0.1 s) hold on an
#: idle machine; a shared 2-core machine under load stalls even SCHED_FIFO processes for tens of
#: milliseconds now and then (the CPU budget of real-time tasks), so the test uses 0.2, 0.2 and
#: 0.5 s and asserts the outcomes against these values.
SENSOR_TIMEOUT_S, COMMAND_TIMEOUT_S, WATCHDOG_S = 0.2, 0.2, 0.5


def _lengths(m):
    return m.lengths()


def test_lifecycle_engage_handover_timeout_estop_park_cleanup():
    rig, port = bridge_rig.rig('--rest-z', str(REST_Z), '--watchdog', str(WATCHDOG_S))
    ns = bridge_rig.namespace()
    plant = bridge_rig.plant(ns, port, 'engage_speed_mps:=0.2', 'realtime_priority:=75',
                             f'sensor_timeout_s:={SENSOR_TIMEOUT_S}',
                             f'command_timeout_s:={COMMAND_TIMEOUT_S}', 'settle_timeout_s:=10.0')
    m = bridge_rig.Manager(ns)
    ctl = None
    try:
        assert m.lifecycle_state() == 'unconfigured'
        assert m.wait_diag(lambda lv, msg, v: msg.startswith('unconfigured'), 10.0)

        # configure: connect and read sensors only
        ok, _ = m.transition('configure')
        assert ok and m.lifecycle_state() == 'inactive'
        assert m.spin_until(lambda: m.n_states > 200, 10.0)
        rest = _lengths(m)               # at rest (creeping at about 0.2 mm/s, spools null)
        assert np.max(np.abs(rest - REST_L)) < 0.015 and np.min(np.abs(rest - HOME_L)) > 0.02
        assert m.wait_diag(lambda lv, msg, v: msg.startswith('inactive'), 5.0)
        assert 'enabled' not in rig.text()                         # no valve was enabled

        # joint_states: the stamped companion of leg_state
        joints = m.joints(100)
        stamps = [s for s, _, _ in joints]
        assert all(b > a for a, b in zip(stamps, stamps[1:]))
        _, y, effort = joints[-1]
        assert np.all((y[:, 0] > GEO.l_min) & (y[:, 0] < GEO.l_max))
        # effort = A P_c - a P_s: about the static leg force (the platform's weight share)
        y_last = m.states(1)[0][1]
        np.testing.assert_allclose(effort, leg_forces(PLATFORM, y_last), rtol=0.05, atol=50.0)
        assert np.all(y_last[:, 2] > 1e6) and np.all(np.abs(effort) < 2e3)

        # a controller process (it starts meanwhile; its commands are ignored until the
        # handover)
        ctl = bridge_rig.controller(ns)

        # activate: the engage ramp from the measured rest pose to home, then holding
        ok, seconds = m.transition('activate')
        assert ok and m.lifecycle_state() == 'active'
        assert 0.9 < seconds < 12.0                                 # a 1 s ramp (+ settling)
        m.spin(0.2)
        assert np.max(np.abs(_lengths(m) - HOME_L)) < 5e-3
        assert m.wait_diag(lambda lv, msg, v: msg.startswith('holding home'), 5.0)
        rig.wait_line(r': enabled$')

        # the bumpless handover: a controller (a process) answers every leg_state; once a
        # setpoint at the platform is fresh its commands drive the valves; SIGKILLed, the
        # command timeout gives the safe state (valves disabled at the rig, not its watchdog)
        try:
            assert m.spin_until(lambda: m.node.count_publishers(f'{ns}/valve_command') == 1,
                                90.0)
            # discovery under load takes a while: its commands reach the plant (ignored)
            assert m.wait_diag(lambda lv, msg, v: int(v.get('ignored commands', 0)) > 100,
                               60.0), m.last_diag()
            for _ in range(30):
                m.setpoint(HOME_L)
                m.spin(0.02)
            assert m.wait_diag(lambda lv, msg, v: v.get('bridge state') == 'active', 5.0), \
                (m.last_diag()[1], {k: v for k, v in m.last_diag()[2].items()
                                    if 'command' in k or 'setpoint' in k})
            assert 'handover' in plant.text()
            m.spin(0.5)
            assert int(m.last_diag()[2]['external commands']) > 300
            assert np.max(np.abs(_lengths(m) - HOME_L)) < 5e-3
            t_kill = time.monotonic()
            os.killpg(ctl.proc.pid, signal.SIGKILL)
        finally:
            ctl.stop()
        assert m.wait_diag(lambda lv, msg, v: lv == bridge_rig.ERROR and 'valve_command' in msg,
                           5.0), m.last_diag()
        t_disabled, _ = rig.wait_line(r': disabled$', after=t_kill)
        assert t_disabled - t_kill < COMMAND_TIMEOUT_S + 0.1        # timeout + delivery

        # deactivate from the safe state, activate again: engages from where it is
        assert m.transition('deactivate')[0] and m.lifecycle_state() == 'inactive'
        assert m.transition('activate')[0] and m.lifecycle_state() == 'active'

        # e-stop: at once, in any state; the rig latches it
        t0 = time.monotonic()
        res = m.estop()
        assert res.success and 'e-stop' in res.message
        t_e, _ = rig.wait_line(r': disabled: e-stop$', after=t0)
        assert t_e - t0 < 0.1
        assert m.wait_diag(lambda lv, msg, v: lv == bridge_rig.ERROR and msg.startswith('e-stop'),
                           5.0)
        assert m.transition('deactivate')[0]
        assert m.transition('activate')[0]                          # RESET clears the latch
        assert np.max(np.abs(_lengths(m) - HOME_L)) < 5e-3

        # deactivate: park back at the rest pose, then valves disabled
        t0 = time.monotonic()
        ok, seconds = m.transition('deactivate')
        assert ok and m.lifecycle_state() == 'inactive' and seconds > 0.9
        rig.wait_line(r': disabled$', after=t0)
        m.spin(0.1)
        assert np.max(np.abs(_lengths(m) - rest)) < 5e-3            # the rest of configure

        # a transition not available is refused, and the node lives on
        assert not m.transition('deactivate')[0]
        assert m.lifecycle_state() == 'inactive'

        # cleanup: the link closed, nothing is published after it (whatever this process's
        # lag behind the 1 kHz topics: nothing stamped later arrives)
        assert m.transition('cleanup')[0] and m.lifecycle_state() == 'unconfigured'
        t_cleanup = time.time_ns()
        assert m.wait_diag(lambda lv, msg, v: msg.startswith('unconfigured'), 5.0)
        m.spin(1.0)
        assert max(s for s, _, _ in m.joints(50)) < t_cleanup + 50_000_000
        t0 = time.monotonic()
        assert plant.stop() == 0
        assert time.monotonic() - t0 < 2.0
    finally:
        m.close()
        if ctl is not None:
            ctl.stop()
        plant.stop()
        rig.stop()
        print(plant.text()[-4000:])
        print(rig.text()[-2000:])


@pytest.mark.parametrize('kinematics, valve_process', [(False, False), (True, False),
                                                       (True, True)],
                         ids=['controller', 'and-kinematics', 'valve-process'])
def test_composed_bridge_is_linked_in_process(tmp_path, kinematics, valve_process):
    """The bridge plant and the controller (and the kinematics node) in one process: each
    command computed and sent in the bridge's receive thread (no valve_command subscription;
    with the kinematics node no leg_state or leg_length_setpoint subscription either: its
    setpoint of each sample goes straight to the controller and to the bridge's handover), every
    topic still published for the graph (with the kinematics node at a tenth of the loop rate,
    ``publish_every_n`` 10); a foreign valve_command publisher still gives the safe state.
    ``valve_process``: the host and the controller's law in a child process, the same contract
    seen from the graph; the child killed, the unit disables the valves and the bridge says so.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Float64MultiArray

    from stewart_platform.ros import messages as ros_io
    from stewart_platform.ros import qos
    rig, port = bridge_rig.rig('--rest-z', str(REST_Z), '--watchdog', str(WATCHDOG_S))
    ns = bridge_rig.namespace()
    proc = bridge_rig.composed(
        ns, port, tmp_path, ('engage_speed_mps: 0.2', 'realtime_priority: 75',
                             f'sensor_timeout_s: {SENSOR_TIMEOUT_S}',
                             f'command_timeout_s: {COMMAND_TIMEOUT_S}', 'settle_timeout_s: 10.0',
                             f'publish_every_n: {10 if kinematics else 1}'),
        kinematics=kinematics, valve_process=valve_process)
    m = bridge_rig.Manager(ns)
    commands, setpoints = [], []
    m.node.create_subscription(Float64MultiArray, 'valve_command', commands.append, qos.LOOP)
    m.node.create_subscription(Float64MultiArray, 'leg_length_setpoint', setpoints.append,
                               qos.LOOP)
    pub_pose = m.node.create_publisher(PoseStamped, 'pose_command', qos.POSE)
    ctl_diag = []       # the controller's diagnostics (values)
    m.node.create_subscription(
        DiagnosticArray, 'diagnostics',
        lambda msg: ctl_diag.extend({kv.key: kv.value for kv in st.values} for st in msg.status
                                    if st.name.endswith(': controller')), qos.DIAGNOSTICS)

    def feed(n):
        """``n`` turns of 20 ms: the home pose (stamped now) or the home lengths."""
        for _ in range(n):
            if kinematics:
                pub_pose.publish(ros_io.pose_msg(GEO.home_pose, time.time_ns()))
            else:
                m.setpoint(HOME_L)
            m.spin(0.02)

    def readers(topic):
        return sorted(s.node_name for s in m.node.get_subscriptions_info_by_topic(f'{ns}/{topic}'))

    try:
        assert m.transition('configure', timeout=120.0)[0]
        ok, _ = m.transition('activate')
        assert ok and m.lifecycle_state() == 'active'
        # the controller answers every sample through the link, ignored until the handover;
        # one publisher (the linked controller) on valve_command, its commands reach the graph
        assert m.wait_diag(lambda lv, msg, v: int(v.get('ignored commands', 0)) > 100, 30.0), \
            m.last_diag()
        assert m.node.count_publishers(f'{ns}/valve_command') == 1
        assert m.spin_until(lambda: len(commands) > 50, 30.0)
        assert readers('valve_command') == ['manager']
        assert readers('leg_state') == ['manager_data']     # the linked nodes read none
        assert readers('leg_length_setpoint') == (['manager'] if kinematics else
                                                  ['controller_node', 'manager', 'plant_node'])
        feed(30)
        assert m.wait_diag(lambda lv, msg, v: v.get('bridge state') == 'active', 5.0), \
            m.last_diag()[1]
        values = m.last_diag()[2]
        before, samples0 = int(values['external commands']), int(values['samples'])
        states0, setpoints0 = m.n_states, len(setpoints)
        feed(25)
        values = m.last_diag()[2]
        assert int(values['external commands']) - before > 200      # about 500 in 0.5 s
        # the graph's copies: every sample, or every 10th (the loop ran at every sample)
        per = (m.n_states - states0) / (int(values['samples']) - samples0)
        per_sp = (len(setpoints) - setpoints0) / (int(values['samples']) - samples0)
        if kinematics:
            assert 0.05 < per < 0.2 and 0.05 < per_sp < 0.2, (per, per_sp)
        else:
            assert per > 0.7, per
        if valve_process:       # the loop and its law in another process than the node's
            child = int(values['valve-loop process'])
            assert child != proc.proc.pid and os.path.exists(f'/proc/{child}')
            assert m.spin_until(lambda: any('law runs in' in v for v in ctl_diag), 5.0)
            last = ctl_diag[-1]
            assert int(last['samples']) > 1000 and last['holding'] == 'False', last
        else:
            assert int(values['commands']) >= int(values['external commands'])
        assert np.max(np.abs(_lengths(m) - HOME_L)) < 5e-3
        if kinematics:          # its setpoints reach the graph
            assert len(setpoints) > 20
            np.testing.assert_allclose(ros_io.read_leg_vector(setpoints[-1]), HOME_L,
                                       atol=1e-6)
        if valve_process:       # the loop's process killed: the unit's watchdog, said so
            os.kill(child, signal.SIGKILL)
            rig.wait_line(r'disabled: watchdog', timeout=10.0)
            assert m.wait_diag(lambda lv, msg, v: lv == bridge_rig.ERROR and
                               'valve-loop process' in msg, 10.0), m.last_diag()[1]
            assert proc.stop() == 0
            return
        # a second publisher on valve_command: refused, the safe state at once
        m.command(np.zeros(6))
        assert m.wait_diag(lambda lv, msg, v: lv == bridge_rig.ERROR and
                           'publishers on valve_command' in msg, 10.0), m.last_diag()[1]
        rig.wait_line(r': disabled$')
        assert proc.stop() == 0
    finally:
        m.close()
        proc.stop()
        rig.stop()
        print(proc.text()[-4000:])


def test_a_unit_that_does_not_answer_is_one_clear_error_at_configure():
    import socket
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()                                                       # nothing listens there
    plant = bridge_rig.plant(bridge_rig.namespace(), port, 'autostart:=true',
                             'connect_timeout_s:=0.5', priority=0)
    try:
        plant.proc.wait(timeout=60)
    finally:
        plant.stop()
    assert plant.proc.returncode == 1
    errors = [ln for ln in plant.text().splitlines() if 'error:' in ln]
    assert len(errors) == 1, plant.text()
    assert f'127.0.0.1:{port}' in errors[0] and 'within 0.5 s' in errors[0]
    assert 'Traceback' not in plant.text()


@pytest.mark.parametrize('param, name', [
    (None, 'unit_port'),
    ('engage_speed_mps:=5.0', 'engage_speed_mps'),
    ('sensor_timeout_s:=0.0', 'sensor_timeout_s'),
    ('mode:=lockstep', 'mode'),
])
def test_a_bad_bridge_parameter_names_the_field_and_its_range(param, name):
    import subprocess
    import sys
    cmd = [sys.executable, '-m', 'stewart_sim.plant_node', '--ros-args', '-p',
           'backend:=bridge']
    if name != 'unit_port':
        cmd += ['-p', 'unit_port:=5600']
    if param:
        cmd += ['-p', param]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120,
                          env=bridge_rig.node_env(0))
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and name in err[0] and 'allowed' in err[0], proc.stderr
    assert 'Traceback' not in proc.stderr
