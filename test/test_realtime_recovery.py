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
