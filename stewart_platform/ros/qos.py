# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""QoS profiles, defined once for every node.

Measured on these machines (``docs/ros2_on_pypi.md``): lockstep needs RELIABLE on both ends (best
effort depth 1 drops samples at 1 kHz); the SingleThreadedExecutor sustains about 5 kHz; the
EventsExecutor about 20 kHz but runs callbacks only when spun with a timeout; the
MultiThreadedExecutor loses most samples at 1 kHz and is not used.

=================  =====================================================================  =====
profile            topics                                                                 depth
=================  =====================================================================  =====
:data:`LOOP`       leg_state, valve_command, leg_length_setpoint, leg_force_feedforward   10
:data:`POSE`       pose_command, platform_pose, platform_pose_estimate                    10
:data:`DIAGNOSTICS` diagnostics                                                           10
:data:`CLOCK`      /clock (published by the plant, subscribed by the trajectory node)     10
=================  =====================================================================  =====

All are RELIABLE, KEEP_LAST, VOLATILE: a RELIABLE publisher also serves BEST_EFFORT subscribers
(rclpy's own ``use_sim_time`` clock subscription is BEST_EFFORT depth 1).

Inputs from other people's nodes (``pose_command`` and its feed-forward topics, the vehicle
motion of the cueing node) are subscribed with :class:`stewart_platform.ros.inputs.AnyQos`:
BEST_EFFORT (:data:`INPUT_BEST_EFFORT`, which a publisher of either reliability serves) plus a
RELIABLE one (:data:`INPUT_RELIABLE`) once a RELIABLE publisher is seen, so a sensor-style
BEST_EFFORT publisher connects and a RELIABLE one loses nothing.
"""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def best_effort(depth):
    """A BEST_EFFORT, KEEP_LAST ``depth``, VOLATILE profile."""
    return QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT,
                      history=HistoryPolicy.KEEP_LAST, depth=depth,
                      durability=DurabilityPolicy.VOLATILE)


def reliable(depth):
    """A RELIABLE, KEEP_LAST ``depth``, VOLATILE profile (e.g. a deep recorder's reader)."""
    return QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                      depth=depth, durability=DurabilityPolicy.VOLATILE)


#: The control loop: leg_state, valve_command, leg_length_setpoint, leg_force_feedforward.
LOOP = reliable(10)
#: Pose topics: pose_command (in), platform_pose and platform_pose_estimate (out).
POSE = reliable(10)
#: The command pose stream (an alias of :data:`POSE`).
POSE_COMMAND = POSE
#: diagnostics (diagnostic_msgs/DiagnosticArray).
DIAGNOSTICS = reliable(10)
#: /clock as the plant publishes it and the trajectory node reads it (every tick matters).
CLOCK = reliable(10)
#: A reader that needs only the newest sample (a display): BEST_EFFORT, KEEP_LAST 1. It matches
#: the RELIABLE writers of the loop without asking them for anything.
LATEST = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                    depth=1, durability=DurabilityPolicy.VOLATILE)
#: Display topics (platform_markers): RELIABLE, KEEP_LAST 1 (only the newest scene matters).
DISPLAY = reliable(1)
#: Reader of a monitor or recorder that the loop does not pace (RELIABLE, KEEP_LAST 10000): it
#: may lag behind a 1 kHz loop for seconds without losing a sample.
DEEP_READER = reliable(10000)
#: An input from any publisher, the part that matches every publisher (BEST_EFFORT, depth 100).
INPUT_BEST_EFFORT = best_effort(100)
#: An input from any publisher, the part for RELIABLE publishers (RELIABLE, depth 100).
INPUT_RELIABLE = reliable(100)
