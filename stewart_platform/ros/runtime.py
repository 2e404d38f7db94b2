# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Executors and the ``main()`` of every node: one way to spin, one way to exit.

Measured on these machines: the SingleThreadedExecutor sustains about 5 kHz; the EventsExecutor
about 20 kHz but runs callbacks only when spun with a timeout; the MultiThreadedExecutor loses
most samples at 1 kHz and is not used.
"""

import time

from rclpy.executors import SingleThreadedExecutor

EXECUTORS = ('single', 'events')
#: Default spin timeout [s]: bounds how late a shutdown (SIGINT / SIGTERM) is noticed.
SPIN_TIMEOUT_S = 0.1


def make_executor(kind='single', context=None):
    """Make a SingleThreadedExecutor (``'single'``) or the EventsExecutor (``'events'``).

    Falls back to the SingleThreadedExecutor if ``rclpy.experimental`` has no EventsExecutor.

    :raises ValueError: for an unknown kind.
    """
    if kind not in EXECUTORS:
        raise ValueError(f'executor {kind!r} is not one of {", ".join(EXECUTORS)}')
    if kind == 'events':
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:  # pragma: no cover - older rclpy
            return SingleThreadedExecutor(context=context)
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def spin_node(node, executor='single', timeout_s=SPIN_TIMEOUT_S, until=None):
    """Spin ``node`` with timeouts until its context shuts down (or ``until()`` is true).

    Always ``spin_once(timeout_sec=...)``: the EventsExecutor runs no callbacks without a
    timeout, and a timeout lets a SIGINT / SIGTERM shutdown end the loop promptly. An
    ``ExternalShutdownException`` propagates to the caller (the node's ``main()``); a
    ``RuntimeError`` raised by ``spin_once`` once the context is shut down ends the loop.

    :param executor: ``'single'``, ``'events'`` or an executor instance.
    :param timeout_s: spin timeout [s].
    :param until: optional callable; the loop ends when it returns true.
    """
    ctx = node.context
    exe = make_executor(executor, ctx) if isinstance(executor, str) else executor
    exe.add_node(node)
    try:
        while ctx.ok() and not (until is not None and until()):
            try:
                exe.spin_once(timeout_sec=timeout_s)
            except RuntimeError:
                # a SIGINT that lands while the EventsExecutor converts a message raises
                # 'Unable to convert call argument' (the KeyboardInterrupt, swallowed by
                # pybind11) just before rclpy's handler shuts the context down: that is the
                # shutdown; anything else is re-raised
                end = time.monotonic() + 1.0
                while ctx.ok() and time.monotonic() < end:
                    time.sleep(0.01)
                if ctx.ok():
                    raise
                break
    finally:
        exe.remove_node(node)
        if isinstance(executor, str):
            exe.shutdown(timeout_sec=1.0)


def run_node(node_class, name, args=None, until=None):
    """The ``main()`` of every node: init, build, spin (:func:`spin_node`), shut down.

    Jazzy has no ``with rclpy.init()``: ``try/except (KeyboardInterrupt,
    ExternalShutdownException)/finally: rclpy.try_shutdown()``, as in ros2/demos.

    :param node_class: the node's class (its constructor takes no arguments here).
    :param name: executable name, for the one-line error.
    :param until: optional ``until(node) -> bool`` that ends the spin (e.g. the plant's
        ``max_samples``).
    :returns: exit status: 0, or 2 on a bad parameter (one line on stderr).
    """
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from stewart_platform.ros.params import ParameterError
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        spin_node(node, node.executor_kind,
                  until=None if until is None else (lambda: until(node)))
    except ParameterError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
