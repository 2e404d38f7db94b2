# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The controller node's ``identify_bulk_modulus`` option and its ``modal_pressure_feedback``
law, in process over real DDS (loopback, the per-run ROS_DOMAIN_ID of conftest.py).

Expected values come from the ROS-free objects fed with the same samples.
"""

import numpy as np
import pytest

pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from ros_rig import Rig  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from stewart_control.controller_node import ControllerNode  # noqa: E402
from stewart_control.estimators import AdaptiveBulkModulusLaw  # noqa: E402
from stewart_control.laws import make_law  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402
from stewart_platform.ros import messages as ros_io  # noqa: E402
from stewart_platform.ros import qos  # noqa: E402
from stewart_platform.ros.params import ParameterError  # noqa: E402
from stewart_sim.closed_loop import run_closed_loop  # noqa: E402
from stewart_sim.experiments import gain_margin as gm  # noqa: E402
from stewart_sim.plant import Plant  # noqa: E402

pytestmark = pytest.mark.ros

PLATFORM = load_preset()


@pytest.fixture
def rig():
    r = Rig('single')
    yield r
    r.close()


def _node(rig, **params):
    # no fade-in on engaging (issue 15 item 1's guard): the commands are the offline law's
    params.setdefault('engage_time_s', 0.0)
    node = rig.add(ControllerNode, use_sim_time=True, diagnostics_period_s=0.1, **params)
    pubs = {t: rig.publisher(Float64MultiArray, t, qos.LOOP)
            for t in ('leg_state', 'leg_length_setpoint')}
    clock = rig.publisher(ClockMsg, '/clock', qos.CLOCK)
    cmds = rig.record(Float64MultiArray, 'valve_command', qos.LOOP, ros_io.read_leg_vector)
    diags = rig.record(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
    rig.wait_matched(*pubs.values(), clock, node.pub_command)
    clock.publish(ClockMsg(clock=ros_io.ns_to_stamp(1_000_000)))
    assert rig.spin_until(lambda: node.get_clock().now().nanoseconds == 1_000_000)
    return node, pubs, cmds, diags


def _samples(n=60):
    """leg_states and setpoints of a real closed-loop run (a 20 um step: pressures move)."""
    plant = Plant(PLATFORM)
    law = make_law('pressure_feedback', PLATFORM)
    x0, u0 = plant.equilibrium()
    sp = np.tile(gm.trim_setpoint(plant, law, x0, u0) + 2e-5, (n, 1))
    res = run_closed_loop(plant, law, sp, x0=x0, u0=u0)
    return res.leg_state, sp


@pytest.mark.parametrize('law', ['pressure_feedback', 'modal_pressure_feedback'])
def test_node_commands_are_the_offline_laws(rig, law):
    node, pubs, cmds, diags = _node(rig, law=law, identify_bulk_modulus=True)
    offline = AdaptiveBulkModulusLaw(make_law(law, PLATFORM, bulk_modulus=None), PLATFORM)
    ys, sp = _samples()
    pubs['leg_length_setpoint'].publish(ros_io.leg_vector_msg(sp[0]))
    assert rig.spin_until(lambda: node.counts['setpoints'] == 1)
    for y in ys:
        n = len(cmds)
        pubs['leg_state'].publish(ros_io.leg_state_msg(y))
        assert rig.spin_until(lambda: len(cmds) == n + 1)
        assert np.array_equal(cmds[-1], offline.update(sp[0], y))
    assert np.all(offline.estimator.updates > 0)          # the step moved the pressures
    np.testing.assert_array_equal(node.law.estimator.beta, offline.estimator.beta)

    def reported():
        for arr in reversed(diags):
            for st in arr.status:
                for kv in st.values:
                    if kv.key == 'bulk modulus estimate [Pa]':
                        return kv.value
        return None
    assert rig.spin_until(lambda: reported() is not None, 3.0)


def test_identification_refused_with_law_p(rig):
    with pytest.raises(ParameterError, match='identify_bulk_modulus = true needs a law with '
                                             'pressure feedback'):
        rig.add(ControllerNode, law='p', identify_bulk_modulus=True)
