# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The monitor of ``stewart run``: a node in a private context that records a platform's topics."""

import collections
import time

import numpy as np

from stewart_platform.ros.topics import clock_topic


class Monitor:
    """A node in a private context that records a platform's topics.

    :param namespace: the platform's namespace (``''``: none).
    :param executor: ``'single'`` or ``'events'``.
    :param raw: the run's result keeps the ``leg_state`` wire bytes too.
    :param pose_topic: the pose recorded (``platform_pose``: the simulator's true pose;
        ``platform_pose_estimate``: the kinematics node's FK of the measured lengths, all a
        bridge to hardware has).
    :param samples: record ``leg_state``, ``joint_states`` and ``valve_command`` (``False``: the
        pose and diagnostics only; three topics at the loop rate are a steady load for an
        ordinary-priority process, see docs/bridge.md, real-time levers).
    :param keep: keep the newest ``keep`` messages of each topic only (``None``: all);
        :attr:`leg_state_received` counts every ``leg_state``.

    ``leg_state``, ``joint_states`` (its stamped companion: the sample times) and
    ``valve_command`` are kept as the bytes on the wire (``raw=True`` subscriptions) and decoded
    after the run: the monitor costs the loop little CPU.
    """

    def __init__(self, namespace='', executor='events', raw=False, pose_topic='platform_pose',
                 samples=True, keep=None):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        from stewart_platform.ros import messages as ros_io
        from stewart_platform.ros import qos
        self._rclpy = rclpy
        self._ros_io = ros_io
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        ns = namespace.strip('/')
        self.ns = f'/{ns}' if ns else ''
        self.node = rclpy.create_node(
            'stewart_run_monitor', namespace=self.ns or '/', context=self.context,
            cli_args=['--ros-args', '-r', f'/clock:={clock_topic(ns)}'])
        from stewart_platform.ros import runtime
        self.executor = runtime.make_executor(executor, self.context)
        self.executor.add_node(self.node)
        self.raw = raw
        # keep: the newest messages only (a run until Ctrl-C), else every one
        kept = (lambda: collections.deque(maxlen=int(keep))) if keep else list
        self.leg_state = kept()        # wire bytes
        self.valve_command = kept()    # wire bytes
        self.joint_states = kept()     # wire bytes
        self.leg_state_wall = kept()   # arrival wall time [s]
        self.pose = kept()             # (stamp ns, x, y, z)
        self.leg_state_received = 0    # every leg_state, kept or not
        self.plant_diag = {}
        self.plant_diag_level = None
        node = self.node
        # a deep reader history: the monitor is not paced by the loop and may lag behind it
        deep = qos.DEEP_READER
        if samples:
            node.create_subscription(Float64MultiArray, 'leg_state', self._on_leg_state, deep,
                                     raw=True)
            node.create_subscription(JointState, 'joint_states', self._on_joint_states,
                                     deep, raw=True)
            node.create_subscription(Float64MultiArray, 'valve_command',
                                     self._on_valve_command, deep, raw=True)
        node.create_subscription(PoseStamped, pose_topic, self._on_pose, deep)
        node.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag, qos.DIAGNOSTICS)

    def topic(self, name):
        """Fully qualified name of the platform's relative topic ``name``."""
        return f'{self.ns}/{name}'

    # rclpy reads a callback's signature (a deque's append has none): methods of their own
    def _on_joint_states(self, msg):
        self.joint_states.append(msg)

    def _on_valve_command(self, msg):
        self.valve_command.append(msg)

    def _on_leg_state(self, msg):
        self.leg_state_received += 1
        self.leg_state_wall.append(time.monotonic())
        self.leg_state.append(msg)

    def _on_pose(self, msg):
        p = msg.pose.position
        self.pose.append((self._ros_io.stamp_to_ns(msg.header.stamp), p.x, p.y, p.z))

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name.endswith(': plant'):
                self.plant_diag = {kv.key: kv.value for kv in st.values}
                self.plant_diag_level = int.from_bytes(st.level, 'little') \
                    if isinstance(st.level, bytes) else int(st.level)
                self.plant_diag['message'] = st.message

    def leg_state_arrays(self):
        """Recorded ``leg_state`` as (K, 6, 3) [m, m/s, Pa]."""
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import Float64MultiArray
        return np.array([self._ros_io.read_leg_state(
            deserialize_message(b, Float64MultiArray), allow_nonfinite=True)
            for b in self.leg_state]).reshape(-1, 6, 3)

    def joint_state_arrays(self):
        """Recorded ``joint_states``: ``(stamp_ns (M,), position (M, 6) [m], velocity (M, 6)
        [m/s], effort (M, 6) [N])``; messages of other joints or lengths are left out (counted
        in :attr:`joint_states_rejected`).
        """
        from stewart_platform.app.bag.cdr import joint_state_arrays
        from stewart_platform.errors import StewartError
        try:
            return joint_state_arrays(self.joint_states)
        except StewartError:        # a foreign publisher's message: decode one by one
            pass
        rows, self.joint_states_rejected = [], 0
        for b in self.joint_states:
            try:
                rows.append(joint_state_arrays([b]))
            except StewartError:
                self.joint_states_rejected += 1
        if not rows:
            return np.zeros(0, dtype=np.int64), *(np.zeros((0, 6)) for _ in range(3))
        return tuple(np.concatenate(parts) for parts in zip(*rows))

    #: ``joint_states`` messages :meth:`joint_state_arrays` left out.
    joint_states_rejected = 0

    def valve_command_arrays(self):
        """Recorded ``valve_command`` values, a list of arrays (any length, as sent)."""
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import Float64MultiArray
        return [np.asarray(deserialize_message(b, Float64MultiArray).data, dtype=np.float64)
                for b in self.valve_command]

    def count(self, topic, publishers):
        """Publishers (or subscriptions) of the platform's relative ``topic`` in the graph."""
        name = self.topic(topic) if not topic.startswith('/') else topic
        return self.node.count_publishers(name) if publishers else \
            self.node.count_subscribers(name)

    def spin_for(self, seconds, step=0.01):
        """Spin the monitor for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while True:
            self.executor.spin_once(timeout_sec=step)
            if time.monotonic() >= end:
                return

    def close(self):
        """Destroy the node and shut the context down (the recordings stay)."""
        if self.node is None:
            return
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown(timeout_sec=1.0)
        self._rclpy.try_shutdown(context=self.context)
        self.node = None
