# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 bags: read and write (:mod:`.bagio`), record and replay (ROS nodes), info, analysis
and identification from a recording.

:mod:`.bagio` needs only the ``rosbags`` library (no ROS install); the recorder and the player
are rclpy nodes.
"""
