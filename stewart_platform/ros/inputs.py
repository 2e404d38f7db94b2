# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Inputs from other people's nodes: a subscription that takes either reliability.

A RELIABLE subscription never hears a BEST_EFFORT publisher (the only sign is rclpy's generic
"incompatible QoS" warning), and a BEST_EFFORT one hears a RELIABLE publisher without its
retransmissions. :class:`AnyQos` subscribes BEST_EFFORT at once (:data:`qos.INPUT_BEST_EFFORT`)
and adds a RELIABLE subscription (:data:`qos.INPUT_RELIABLE`) as soon as the graph shows a
RELIABLE publisher on the topic (checked every ``poll_s`` of wall time). A RELIABLE publisher's
messages then arrive on both; each is delivered once: a message equal to one delivered within
the last ``dedup_s`` (wall clock) is dropped and counted as a duplicate. Equal means the same
``key(msg)``, by default the message's ``repr`` (every field, NaN written as ``nan``; rclpy's
``serialize_message`` is no key: Fast CDR leaves its padding bytes uninitialised,
``docs/ros2_on_pypi.md``).

Measured on the project's machine (``docs/cueing.md``): either kind of publisher connects, a
RELIABLE publisher loses nothing in lockstep, no QoS warning is printed unless publishers of
both kinds publish on the topic at once (then the BEST_EFFORT one warns about the RELIABLE
subscription).

``mode`` ``'reliable'`` or ``'best_effort'`` subscribes that one only.
"""

import collections
import struct
import time

from rclpy.clock import Clock, ClockType
from rclpy.qos import ReliabilityPolicy

from stewart_platform.ros import qos

MODES = ('auto', 'reliable', 'best_effort')


class AnyQos:
    """A subscription that takes messages from RELIABLE and BEST_EFFORT publishers.

    :param node: the rclpy node.
    :param msg_type: message class; :param topic: topic name (relative names resolve in the
        node's namespace).
    :param callback: called with each message once.
    :param mode: one of :data:`MODES`.
    :param poll_s: wall-clock period of the graph check [s].
    :param dedup_s: wall-clock window of the duplicate check [s].
    :param key: ``key(msg)`` -> a hashable that equal messages share (default ``repr``).
    """

    def __init__(self, node, msg_type, topic, callback, mode='auto', poll_s=0.1,
                 dedup_s=0.5, key=repr):
        if mode not in MODES:
            raise ValueError(f'mode {mode!r} is not one of {", ".join(MODES)}')
        self._node = node
        self._type = msg_type
        self._callback = callback
        self.mode = mode
        self.dedup_s = float(dedup_s)
        self._key = key
        self.duplicates = 0
        self.best_effort = None
        self.reliable = None
        self._recent = collections.OrderedDict()          # bytes -> wall time
        if mode in ('auto', 'best_effort'):
            self.best_effort = node.create_subscription(msg_type, topic, self._on_message,
                                                        qos.INPUT_BEST_EFFORT)
        if mode == 'reliable':
            self.reliable = node.create_subscription(msg_type, topic, self._on_message,
                                                     qos.INPUT_RELIABLE)
        self.topic = (self.best_effort or self.reliable).topic_name
        self._timer = None
        if mode == 'auto':
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self._timer = node.create_timer(poll_s, self._poll, clock=steady)
            self._poll()

    def get_publisher_count(self):
        """Publishers matched by the subscriptions (a RELIABLE publisher counts once)."""
        counts = [s.get_publisher_count() for s in (self.best_effort, self.reliable) if s]
        return max(counts) if counts else 0

    def publishers(self):
        """``(reliable, best_effort)`` publisher counts on the topic, from the graph."""
        rel = be = 0
        for info in self._node.get_publishers_info_by_topic(self.topic):
            if info.qos_profile.reliability == ReliabilityPolicy.RELIABLE:
                rel += 1
            else:
                be += 1
        return rel, be

    def _poll(self):
        if self.reliable is not None:
            return
        rel, _ = self.publishers()
        if rel:
            self.reliable = self._node.create_subscription(self._type, self.topic,
                                                           self._on_message, qos.INPUT_RELIABLE)
            self._timer.cancel()

    def _on_message(self, msg):
        if self.mode == 'auto':
            # also before the RELIABLE subscription exists: a RELIABLE writer may send it what
            # the BEST_EFFORT one already delivered
            key = self._key(msg)
            now = time.monotonic()
            recent = self._recent
            while recent and now - next(iter(recent.values())) > self.dedup_s:
                recent.popitem(last=False)
            if key in recent:
                self.duplicates += 1
                del recent[key]
                return
            recent[key] = now
        self._callback(msg)


def pose_key(msg):
    """The duplicate key of a ``PoseStamped``: stamp, frame and the bytes of the seven numbers
    (bytes: a NaN equals itself).
    """
    st, p, o = msg.header.stamp, msg.pose.position, msg.pose.orientation
    return (st.sec, st.nanosec, msg.header.frame_id,
            struct.pack('7d', p.x, p.y, p.z, o.x, o.y, o.z, o.w))
