# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""rosbag2 bags: read and write (:mod:`.bagio`), record and replay (ROS nodes), info, analysis
and identification from a recording.

:mod:`.bagio` needs only the ``rosbags`` library (no ROS install); the recorder and the player
are rclpy nodes.
"""

from stewart_platform.errors import StewartError


class BagError(StewartError, ValueError):
    """A bag cannot be read or written as asked; the message is one line naming the problem."""


class TopicTypeError(BagError):
    """A project topic recorded with another message type than the tools need."""
