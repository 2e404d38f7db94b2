# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The view node: the platform as RViz / Foxglove markers, live or from a bag.

Topics (relative names; ``msg_docs/platform_markers.md`` has the details):

* subscribes ``leg_state`` (Float64MultiArray (6, 3), BEST_EFFORT depth 1: the newest sample
  only, so the loop's writers are never held up) and the pose topic ``pose_topic`` (default
  ``platform_pose``, the simulator's ground truth; ``platform_pose_estimate`` for a hardware
  bridge, the kinematics node's forward kinematics);
* publishes ``platform_markers`` (visualization_msgs/MarkerArray in ``frame_id``, default
  ``stewart_base``) at ``display_rate_hz`` (wall clock, default 30 Hz) whenever a new pose
  arrived, stamped with that pose's stamp, and ``diagnostics``.

The scene (joints, plates, legs, colours) is :func:`stewart_sim.scene.scene`; legs are coloured by
stroke use (``color_by: stroke``, default) or by blind-end pressure (``color_by: pressure``). A
malformed message is rejected, counted and reported on diagnostics; the last good scene stays.

Start (RViz: ``rviz2 -d share/stewart_platform/config/stewart.rviz``; Foxglove: the layout
``config/foxglove_layout.json``)::

    python -m stewart_sim.viz_node --ros-args -p use_sim_time:=true
"""

import collections
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

from stewart_platform.errors import StewartError
from stewart_platform.ros import messages as ros_io
from stewart_platform.ros import qos, runtime
from stewart_platform.ros.params import NodeParameters
from stewart_platform.schema import Param
from stewart_sim.scene import COLOUR_MODES, leg_colours, scene

PARAMS = (
    Param('pose_topic', 'string', 'platform_pose', read_only=True,
          choices=('platform_pose', 'platform_pose_estimate'),
          description='pose drawn: the simulator ground truth or the forward-kinematics estimate'),
    Param('display_rate_hz', 'float', 30.0, 'Hz', 1.0, 120.0, read_only=True,
          description='largest marker publication rate (wall clock)'),
    Param('color_by', 'string', 'stroke', choices=COLOUR_MODES,
          description='leg colours: stroke use or blind-end pressure'),
    Param('leg_diameter_m', 'float', 0.04, 'm', 0.001, 0.5, low_open=True,
          description='drawn rod diameter (a barrel is 1.6 times as wide)'),
)


class VizNode(Node):
    """The view node (see the module docstring).

    :param kwargs: passed to :class:`rclpy.node.Node` (``context=``, ``parameter_overrides=``).
    :raises ParameterError: on a bad parameter (named, with its range).
    """

    def __init__(self, node_name='viz_node', **kwargs):
        super().__init__(node_name, **kwargs)
        self.params = NodeParameters(self, PARAMS)
        prm = self.params
        self.platform = prm.platform
        self.frame_id = prm['frame_id']
        self.executor_kind = prm['executor']
        self.pose = None            # (6,) [m, rad]
        self.pose_ns = 0
        self.leg_state = None       # (6, 3)
        self._dirty = False
        self.counts = collections.Counter()
        self.rejects = ros_io.RejectLog(self.get_logger())
        runtime.guard_clock(self, self.rejects)
        self.pub_markers = self.create_publisher(MarkerArray, 'platform_markers', qos.DISPLAY)
        self.pub_diag = self.create_publisher(DiagnosticArray, 'diagnostics', qos.DIAGNOSTICS)
        self.create_subscription(Float64MultiArray, 'leg_state', self._on_leg_state, qos.LATEST)
        self.create_subscription(PoseStamped, prm['pose_topic'], self._on_pose, qos.LATEST)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(1.0 / prm['display_rate_hz'], self._on_timer, clock=steady)
        self.create_timer(prm['diagnostics_period_s'], self._publish_diag, clock=steady)

    def _on_leg_state(self, msg):
        try:
            self.leg_state = ros_io.read_leg_state(msg, allow_nonfinite=True)
        except ros_io.MessageError as exc:
            self.rejects.reject('leg_state', exc)
            return
        self.counts['leg states'] += 1

    def _on_pose(self, msg):
        try:
            self.pose, self.pose_ns = ros_io.read_pose(msg, self.frame_id)
        except ros_io.MessageError as exc:
            self.rejects.reject(self.params['pose_topic'], exc)
            return
        self.counts['poses'] += 1
        self._dirty = True

    def _on_timer(self):
        if not self._dirty:
            return
        self._dirty = False
        prm = self.params
        try:
            sc = scene(self.platform, self.pose, self.leg_state)
        except StewartError as exc:           # a pose the IK cannot take: keep the last scene
            self.rejects.reject(prm['pose_topic'], exc)
            return
        rgb = leg_colours(sc, self.platform, prm['color_by'])
        self.pub_markers.publish(ros_io.platform_markers(
            sc, rgb, self.pose_ns, self.frame_id, prm['leg_diameter_m']))
        self.counts['scenes'] += 1

    def _publish_diag(self):
        level, text = ros_io.OK, 'drawing the platform'
        if self.pose is None:
            level, text = ros_io.WARN, f'no {self.params["pose_topic"]} yet'
        values = {'scenes': self.counts['scenes'], 'poses': self.counts['poses'],
                  'leg states': self.counts['leg states'], 'pose_topic': self.params['pose_topic'],
                  'color_by': self.params['color_by'], 'leg_state': self.leg_state is not None}
        values.update(self.rejects.values())
        status = ros_io.diagnostic_status(f'{self.get_name()}: view', level, text, values)
        self.pub_diag.publish(ros_io.diagnostic_array([status],
                                                      self.get_clock().now().nanoseconds))


def main(args=None):
    """Run the view node until shutdown; exit status 2 on a bad parameter."""
    return runtime.run_node(VizNode, 'viz_node', args)


if __name__ == '__main__':
    sys.exit(main())
