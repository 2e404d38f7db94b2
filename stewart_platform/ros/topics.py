# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The project's topics, written once: names, message types, array layouts, name resolution.

ROS-free (no rclpy import), so the bag tools and the model venv use it too. ``msg_docs/``
documents every topic; ``docs/architecture.md`` has the table.

Names are relative (a namespace or a remap moves them) except ``/clock``, which a namespace moves
to ``/<ns>/clock`` only through the remap ``/clock:=/<ns>/clock`` that every node of a platform
gets (:func:`clock_topic`, :func:`resolve_topic`).
"""

import importlib

from stewart_platform.conventions import LEG_NAMES

#: The project's topics (relative names, ``/clock`` absolute) and their types, in the order
#: ``stewart bag record`` lists them.
PROJECT_TOPICS = (
    ('pose_command', 'geometry_msgs/msg/PoseStamped'),
    ('leg_length_setpoint', 'std_msgs/msg/Float64MultiArray'),
    ('leg_force_feedforward', 'std_msgs/msg/Float64MultiArray'),
    ('leg_state', 'std_msgs/msg/Float64MultiArray'),
    ('joint_states', 'sensor_msgs/msg/JointState'),
    ('valve_command', 'std_msgs/msg/Float64MultiArray'),
    ('platform_pose', 'geometry_msgs/msg/PoseStamped'),
    ('platform_pose_estimate', 'geometry_msgs/msg/PoseStamped'),
    ('diagnostics', 'diagnostic_msgs/msg/DiagnosticArray'),
    ('/clock', 'rosgraph_msgs/msg/Clock'),
    # the cueing input (issue 10): the pose's optional feed-forward, the cueing node's input
    ('pose_command_velocity', 'geometry_msgs/msg/TwistStamped'),
    ('pose_command_acceleration', 'geometry_msgs/msg/AccelStamped'),
    ('cueing_input', 'sensor_msgs/msg/Imu'),
)
#: ``{name: type}`` of :data:`PROJECT_TOPICS`.
PROJECT_TYPES = dict(PROJECT_TOPICS)
FLOAT64_ARRAY = 'std_msgs/msg/Float64MultiArray'
POSE_STAMPED = 'geometry_msgs/msg/PoseStamped'
CLOCK = 'rosgraph_msgs/msg/Clock'
JOINT_STATE = 'sensor_msgs/msg/JointState'
#: ``joint_states`` (the stamped companion of ``leg_state``): one prismatic joint per leg, A..F;
#: position = length [m], velocity [m/s], effort = leg force [N], stamped with the sample time.
LEG_JOINT_NAMES = tuple(f'leg_{c}' for c in LEG_NAMES)

#: ``leg_length_setpoint`` and ``valve_command``: one value per leg, ``layout.dim``
#: ``((label, size, stride), ...)``.
LEG_VECTOR_DIMS = (('leg', 6, 6),)
#: ``leg_state``: (6, 3) row-major, fields length [m], velocity [m/s], blind-end pressure [Pa].
LEG_STATE_DIMS = (('leg', 6, 18), ('field', 3, 3))
#: ``leg_force_feedforward``: (6, 2) row-major, fields leg force [N], desired leg velocity [m/s].
FEEDFORWARD_DIMS = (('leg', 6, 12), ('field', 2, 2))
#: ``layout.dim`` of each array topic.
ARRAY_DIMS = {'leg_length_setpoint': LEG_VECTOR_DIMS, 'valve_command': LEG_VECTOR_DIMS,
              'leg_state': LEG_STATE_DIMS, 'leg_force_feedforward': FEEDFORWARD_DIMS}


def clock_topic(namespace):
    """The ``/clock`` topic of a platform in ``namespace`` (``'/clock'`` without one)."""
    ns = namespace.strip('/')
    return f'/{ns}/clock' if ns else '/clock'


def resolve_topic(name, namespace=''):
    """Fully qualified name of ``name``: absolute as given; relative in ``namespace``;
    ``/clock`` moves to ``/<ns>/clock`` with a namespace.
    """
    ns = namespace.strip('/')
    if name == '/clock':
        return clock_topic(ns)
    if name.startswith('/'):
        return name
    return f'/{ns}/{name}' if ns else f'/{name}'


def project_types(namespace=''):
    """``{fully qualified name: type}`` of the project's topics in ``namespace``."""
    return {resolve_topic(n, namespace): t for n, t in PROJECT_TOPICS}


def message_class(msgtype):
    """The rclpy message class of ``msgtype`` (``'std_msgs/msg/String'``), or ``None``."""
    pkg, _, name = msgtype.rpartition('/')
    pkg = pkg.replace('/', '.')
    try:
        return getattr(importlib.import_module(pkg), name)
    except (ImportError, AttributeError, ValueError):
        return None
