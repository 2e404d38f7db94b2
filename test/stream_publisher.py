# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""A test helper process: publish a numbered stream of ``leg_state`` and ``/clock``.

``python test/stream_publisher.py NS RATE_HZ SECONDS``: message i (i = 0, 1, ...) is a
``leg_state`` whose lengths are ``1.25 + 1e-6 i`` m (velocities 0, pressures 3 MPa), then a
``/NS/clock`` at ``i / RATE_HZ`` s, every ``1 / RATE_HZ`` s of wall time; prints ``published
N`` every second and at the end. A recording of it can be checked message by message.
"""

import sys
import time

import rclpy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from stewart_platform.ros import qos


def main():
    ns, rate, seconds = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    context = rclpy.Context()
    rclpy.init(args=[], context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node('stream_publisher', namespace='/' + ns, context=context)
    pub = node.create_publisher(Float64MultiArray, 'leg_state', qos.LOOP)
    clk = node.create_publisher(Clock, f'/{ns}/clock', qos.CLOCK)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label='leg', size=6, stride=18),
                      MultiArrayDimension(label='field', size=3, stride=3)]
    c = Clock()
    t0 = time.monotonic()
    i, last_print = 0, t0
    while time.monotonic() - t0 < seconds:
        due = t0 + i / rate
        now = time.monotonic()
        if now < due:
            time.sleep(min(due - now, 0.01))
            continue
        msg.data = [1.25 + 1e-6 * i, 0.0, 3e6] * 6
        pub.publish(msg)
        ns_ = int(round(i * 1e9 / rate))
        c.clock.sec, c.clock.nanosec = ns_ // 1_000_000_000, ns_ % 1_000_000_000
        clk.publish(c)
        i += 1
        if now - last_print >= 1.0:
            print(f'published {i}', flush=True)
            last_print = now
    print(f'published {i}', flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=context)


if __name__ == '__main__':
    main()
