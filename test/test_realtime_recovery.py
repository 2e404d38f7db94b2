# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Realtime pipeline recovery with real processes: a SIGKILLed controller restarted (issue 15,
item 12), a second valve_command publisher (item 2), and the plant's diagnostics telling a
past event from a present fault (item 16).
"""

import os
import signal

import numpy as np
import pytest

pytest.importorskip('rclpy')

from pipeline_rig import run_config, spin_until  # noqa: E402

from stewart_platform.app import bringup  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402

pytestmark = [pytest.mark.ros]

PLATFORM = load_preset()


def _config(**kwargs):
    return run_config('rtrec', **dict(dict(mode='realtime', amplitude=0.02), **kwargs))


_spin_until = spin_until


def _diag(b):
    return b.monitor.plant_diag


# one rerun, as the other process-restart tests: under CI load the restarted controller once
# did not reach 1000 commands within 60 s after Fast DDS refused the shared-memory port the
# SIGKILLed process had left locked ("open_and_lock_file failed"); 3 of 3 passed alone
@pytest.mark.flaky(reruns=1)
def test_realtime_controller_restarted_after_sigkill_reaches_the_plant():
    timeout_s = 0.2
    b = bringup.Bringup(_config(extra_params={'plant_node': [
        ('command_timeout_s', str(timeout_s)), ('diagnostics_period_s', '0.1')]}), PLATFORM)
    try:
        assert b.start()
        m = b.monitor
        assert _spin_until(b, lambda: len(m.valve_command) > 500, 60.0)
        ctl = b.procs['controller_node']
        os.killpg(ctl.pid, signal.SIGKILL)
        ctl.wait()
        assert _spin_until(b, lambda: _diag(b).get('safe state') == 'True', 10.0)
        b._spawn('controller_node')                       # the same name, a new process
        n_cmd = len(m.valve_command)
        assert _spin_until(b, lambda: len(m.valve_command) > n_cmd + 1000, 60.0), \
            b.log_tail('controller_node', 5)
        assert _spin_until(b, lambda: _diag(b).get('safe state') == 'False', 10.0)
        # the plant applies them: its count of commands received grows with them
        n = int(_diag(b)['commands'])
        assert _spin_until(b, lambda: int(_diag(b)['commands']) > n + 500, 30.0)
        cmds = np.array(m.valve_command_arrays()[-200:])
        assert np.all(np.isfinite(cmds)) and np.all(np.abs(cmds) <= 1.0)
    finally:
        b.shutdown()
        b.close()


def test_composed_plant_refuses_commands_while_a_foreign_publisher_is_on_valve_command():
    """The composed process takes its controller's commands in-process, not from DDS: a second
    ``valve_command`` publisher must still be noticed (counted on every command), refuse the
    commands with the safe state, and say so; once it is gone, the commands drive the plant
    again.
    """
    from std_msgs.msg import Float64MultiArray

    from stewart_platform.ros import messages as ros_io
    from stewart_platform.ros import qos
    b = bringup.Bringup(_config(compose=True, tick='spin', extra_params={'plant_node': [
        ('diagnostics_period_s', '0.1')]}), PLATFORM)
    try:
        assert b.start()
        m = b.monitor
        assert _spin_until(b, lambda: int(_diag(b).get('commands', 0)) > 300, 60.0)
        assert _diag(b).get('safe state') == 'False' and 'publishers' not in _diag(b)['message']
        pub = m.node.create_publisher(Float64MultiArray, 'valve_command', qos.LOOP)
        assert _spin_until(b, lambda: _diag(b).get('safe state') == 'True', 20.0), _diag(b)
        assert '2 publishers on valve_command' in _diag(b)['message']
        assert int(_diag(b).get('refusals', 0)) >= 1
        pub.publish(ros_io.leg_vector_msg(np.full(6, 0.5)))      # never applied
        m.node.destroy_publisher(pub)
        assert _spin_until(b, lambda: _diag(b).get('safe state') == 'False', 20.0), _diag(b)
        n = int(_diag(b)['commands'])
        assert _spin_until(b, lambda: int(_diag(b)['commands']) > n + 300, 30.0)
    finally:
        b.shutdown()
