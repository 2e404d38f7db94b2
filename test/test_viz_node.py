# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The view node over real DDS: leg_state and a pose in, platform_markers out."""

import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from geometry_msgs.msg import PoseStamped  # noqa: E402
from ros_rig import Rig  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from visualization_msgs.msg import Marker, MarkerArray  # noqa: E402

from stewart_platform.kinematics import leg_lengths  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402
from stewart_platform.ros import messages as ros_io  # noqa: E402
from stewart_platform.ros import qos  # noqa: E402
from stewart_sim.viz_node import VizNode  # noqa: E402

pytestmark = pytest.mark.ros

PLATFORM = load_preset()
GEO = PLATFORM.geometry
HOME = np.array(GEO.home_pose)


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_markers_of_a_pose_and_a_leg_state(rig):
    node = rig.add(VizNode, display_rate_hz=50.0, color_by='pressure')
    pose_pub = rig.publisher(PoseStamped, 'platform_pose', qos.POSE)
    state_pub = rig.publisher(Float64MultiArray, 'leg_state', qos.LOOP)
    out = rig.record(MarkerArray, 'platform_markers', qos.DISPLAY)
    rig.wait_matched(pose_pub, state_pub)
    pose = HOME + np.array([0.02, 0.0, 0.03, 0.0, 0.0, 0.1])
    y = np.zeros((6, 3))
    y[:, 0] = leg_lengths(GEO, pose)
    y[:, 2] = PLATFORM.actuator.supply_pressure           # every leg at supply: red
    state_pub.publish(ros_io.leg_state_msg(y))
    rig.spin_until(lambda: node.leg_state is not None)
    pose_pub.publish(ros_io.pose_msg(pose, 1_234_000_000))
    assert rig.spin_until(lambda: out, timeout=5.0)
    msg = out[-1]
    by_ns = {m.ns: m for m in msg.markers}
    assert set(by_ns) == {'base', 'platform', 'joints', 'barrels', 'rods'}
    assert all(m.header.frame_id == 'stewart_base' for m in msg.markers)
    assert ros_io.stamp_to_ns(msg.markers[0].header.stamp) == 1_234_000_000
    plat = by_ns['platform']
    assert plat.type == Marker.LINE_STRIP and len(plat.points) == 7
    centre = np.mean([[p.x, p.y, p.z] for p in plat.points[:6]], axis=0)
    np.testing.assert_allclose(centre, pose[:3], atol=1e-9)   # the joints' centroid is {p}
    rods = by_ns['rods']
    assert len(rods.points) == 12 and len(rods.colors) == 12
    assert all(c.r > 0.85 and c.b < 0.2 for c in rods.colors)


def test_bad_poses_are_counted_and_the_last_scene_stays(rig):
    node = rig.add(VizNode, display_rate_hz=50.0)
    pub = rig.publisher(PoseStamped, 'platform_pose', qos.POSE)
    out = rig.record(MarkerArray, 'platform_markers', qos.DISPLAY)
    rig.wait_matched(pub)
    pub.publish(ros_io.pose_msg(HOME, 1_000_000))
    assert rig.spin_until(lambda: out, timeout=5.0)
    bad = ros_io.pose_msg(HOME, 2_000_000)
    bad.pose.position.x = math.nan
    pub.publish(bad)                       # the reader keeps the newest only: one at a time
    assert rig.spin_until(lambda: node.rejects.total == 1, timeout=5.0)
    pub.publish(ros_io.pose_msg(HOME, 3_000_000, frame_id='world'))
    assert rig.spin_until(lambda: node.rejects.total == 2, timeout=5.0)
    rig.spin_for(0.1)
    assert ros_io.stamp_to_ns(out[-1].markers[0].header.stamp) == 1_000_000
    assert np.array_equal(node.pose, ros_io.roundtrip_pose(HOME))
