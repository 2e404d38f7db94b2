# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""A small in-process ROS test rig: a private rclpy Context, an executor, a probe node.

Every rig puts its nodes in a namespace of its own and remaps ``/clock`` into it, so tests in one
process (and one ROS_DOMAIN_ID, set by conftest.py) never see each other's topics. The executor
is always spun with timeouts (``spin_once(timeout_sec=...)``), which the EventsExecutor needs.
"""

import itertools
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

_COUNTER = itertools.count()


class Rig:
    """Nodes under test plus a probe node that publishes inputs and records outputs.

    :param executor: ``'single'`` (SingleThreadedExecutor) or ``'events'`` (EventsExecutor).
    """

    def __init__(self, executor='single'):
        self.ns = f'/rig{next(_COUNTER)}_{int(time.monotonic() * 1e3) % 100000}'
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        if executor == 'events':
            from rclpy.experimental import EventsExecutor
            self.executor = EventsExecutor(context=self.context)
        else:
            self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes = []
        self.probe = Node('probe', namespace=self.ns, context=self.context,
                          cli_args=self.cli_args())
        self.executor.add_node(self.probe)
        self.records = {}

    def cli_args(self):
        """ROS arguments that move ``/clock`` into the rig's namespace."""
        return ['--ros-args', '-r', f'/clock:={self.ns}/clock']

    def add(self, node_class, **params):
        """Create ``node_class`` in the rig with ``params`` as parameter overrides."""
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        node = node_class(context=self.context, namespace=self.ns, cli_args=self.cli_args(),
                          parameter_overrides=overrides)
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def make(self, node_class, **params):
        """Construct ``node_class`` without adding it (for constructor failures)."""
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        return node_class(context=self.context, namespace=self.ns, cli_args=self.cli_args(),
                          parameter_overrides=overrides)

    def publisher(self, msg_type, topic, qos_profile):
        """Create a publisher on the probe node; ``topic`` is relative to the rig namespace."""
        return self.probe.create_publisher(msg_type, topic, qos_profile)

    def record(self, msg_type, topic, qos_profile, convert=None):
        """Record every message on ``topic`` (converted by ``convert``) into a list."""
        out = []
        self.records[topic] = out

        def cb(msg):
            out.append(convert(msg) if convert is not None else msg)

        self.probe.create_subscription(msg_type, topic, cb, qos_profile)
        return out

    def spin_until(self, condition, timeout=5.0, step=0.005):
        """Spin until ``condition()`` is true or ``timeout`` [s] passes; returns it."""
        end = time.monotonic() + timeout
        while True:
            if condition():
                return True
            if time.monotonic() > end:
                return bool(condition())
            self.executor.spin_once(timeout_sec=step)

    def spin_for(self, seconds, step=0.005):
        """Spin for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=step)

    def wait_matched(self, *endpoints, timeout=5.0):
        """Spin until every publisher has a subscriber and every subscription a publisher."""
        def matched():
            for e in endpoints:
                count = e.get_subscription_count() if hasattr(e, 'get_subscription_count') \
                    else e.get_publisher_count()
                if count == 0:
                    return False
            return True
        assert self.spin_until(matched, timeout), 'endpoints did not match'

    def close(self):
        """Destroy every node and shut the context down."""
        for node in self.nodes:
            self.executor.remove_node(node)
            node.destroy_node()
        self.executor.remove_node(self.probe)
        self.probe.destroy_node()
        self.executor.shutdown(timeout_sec=1.0)
        rclpy.try_shutdown(context=self.context)
