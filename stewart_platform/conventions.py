# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Names fixed by the project's conventions (``docs/architecture.md``), written once.

Legs are A..F in the order of the preset's joint table (index 0..5); a pose is
``(x, y, z, roll, pitch, yaw)`` [m, m, m, rad, rad, rad] of {p} in {b}; {b} is the frame
``stewart_base`` on every topic.
"""

#: Leg names, index 0..5.
LEG_NAMES = 'ABCDEF'
#: Pose coordinates, in order.
AXES = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
#: SI unit of each pose coordinate.
AXIS_UNITS = ('m', 'm', 'm', 'rad', 'rad', 'rad')
#: Frame id of {b}, the base frame at the centroid of the ceiling joints.
BASE_FRAME = 'stewart_base'
