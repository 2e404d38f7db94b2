# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The cueing node in process (real rclpy node, real DDS on the rig's private context).

A ``/clock`` that jumps back (a restarted lockstep plant: sim time starts at 0 again) gives a
new run: the node parks, builds a new engine at home, and, since the motion was enabled
(``auto_enable``), engages again with its fade-in; before, it stayed parked until someone
called ``~/enable``, though its log said "starting again".
"""

import numpy as np
import pytest

pytest.importorskip('rclpy')

from geometry_msgs.msg import PoseStamped  # noqa: E402
from ros_rig import Rig  # noqa: E402
from rosgraph_msgs.msg import Clock as ClockMsg  # noqa: E402

from stewart_control.cueing_node import CueingNode  # noqa: E402
from stewart_platform.ros import messages as ros_io  # noqa: E402
from stewart_platform.ros import qos  # noqa: E402

pytestmark = pytest.mark.ros


def _z(msg):
    return msg.pose.position.z


def test_a_clock_jumping_back_parks_and_engages_the_new_run_again():
    rig = Rig()
    try:
        node = rig.add(CueingNode, use_sim_time=True, source='maneuver',
                       maneuver='lane_change', auto_enable=True)
        clock = rig.publisher(ClockMsg, '/clock', qos.CLOCK)
        poses = rig.record(PoseStamped, 'pose_command', qos.POSE_COMMAND)
        rig.wait_matched(clock)

        def run(t0_s, seconds):
            for k in range(int(seconds * 100)):
                clock.publish(ClockMsg(clock=ros_io.ns_to_stamp(int((t0_s + 0.01 * k) * 1e9))))
                rig.spin_for(0.002)

        run(0.0, 3.0)
        assert node.engine.enabled
        first = len(poses)
        assert first > 100
        run(0.0, 3.0)                   # sim time starts at 0 again
        assert node.counts['clock jumps'] == 1
        rig.spin_for(0.2)
        assert node.engine.enabled, 'the new run was not engaged again'
        # the new run moves: its poses leave home as the first run's did
        y_new = np.array([m.pose.position.y for m in poses[first:]])
        y_old = np.array([m.pose.position.y for m in poses[:first]])
        assert np.ptp(y_old) > 1e-3
        assert np.ptp(y_new) > 0.3 * np.ptp(y_old), (np.ptp(y_new), np.ptp(y_old))
    finally:
        rig.close()
