# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Executors and the ``main()`` of every node: one way to spin, one way to exit.

Measured on these machines: the SingleThreadedExecutor sustains about 5 kHz; the EventsExecutor
about 20 kHz but runs callbacks only when spun with a timeout; the MultiThreadedExecutor loses
most samples at 1 kHz and is not used.
"""

import time

from rclpy.executors import SingleThreadedExecutor

from stewart_platform.ros import messages as ros_io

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


def spin_node(node, executor='single', timeout_s=SPIN_TIMEOUT_S, until=None, companions=()):
    """Spin ``node`` (and ``companions``, on the same executor) with timeouts until the context
    shuts down (or ``until()`` is true).

    Always ``spin_once(timeout_sec=...)``: the EventsExecutor runs no callbacks without a
    timeout, and a timeout lets a SIGINT / SIGTERM shutdown end the loop promptly. An
    ``ExternalShutdownException`` propagates to the caller (the node's ``main()``); a
    ``RuntimeError`` raised by ``spin_once`` once the context is shut down ends the loop.

    A node with ``tick_period_s`` and ``ticking()`` true (the plant in realtime with ``tick:
    spin``) is ticked from this loop instead of an rclpy timer: sleep-then-spin
    (:class:`stewart_platform.realtime.Ticker`): the executor runs callbacks (commands) while it
    waits for the next deadline (``spin_once`` with the time left, then without waiting for
    the last ``tick_spin_s``), then ``realtime_tick(now)``. With ``tick_gc == 'manual'`` the
    garbage collector is off while ticking and collects its youngest generation in the slack
    after a tick.

    :param executor: ``'single'``, ``'events'`` or an executor instance.
    :param timeout_s: spin timeout [s].
    :param until: optional callable; the loop ends when it returns true.
    :param companions: more nodes on the same executor (a composed process).
    """
    import gc

    from stewart_platform.realtime import Ticker
    ctx = node.context
    exe = make_executor(executor, ctx) if isinstance(executor, str) else executor
    nodes = [node, *companions]
    for n in nodes:
        exe.add_node(n)
    ticking = next((n for n in nodes if getattr(n, 'tick_period_s', None)), None)
    ticker = None
    gc_was = gc.isenabled()
    try:
        while ctx.ok() and not (until is not None and until()):
            try:
                if ticking is None or not ticking.ticking():
                    if ticker is not None:
                        ticker = None
                        if gc_was:
                            gc.enable()
                    exe.spin_once(timeout_sec=timeout_s)
                    continue
                if ticker is None:
                    ticker = Ticker(ticking.tick_period_s, ticking.tick_spin_s)
                    ticker.start()
                    ticking.ticker = ticker
                    if ticking.tick_gc == 'manual':
                        gc.disable()
                rest = ticker.remaining()
                if rest > ticker.spin_s:
                    exe.spin_once(timeout_sec=min(rest - ticker.spin_s, timeout_s))
                elif rest > 0.0:
                    exe.spin_once(timeout_sec=0.0)
                else:
                    ticking.realtime_tick(ticker.tick(time.monotonic()))
                    if ticking.tick_gc == 'manual' and gc.get_count()[0] > 700 and \
                            ticker.remaining() > 0.5 * ticker.period_s:
                        gc.collect(0)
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
        if gc_was:
            gc.enable()
        for n in nodes:
            exe.remove_node(n)
        if isinstance(executor, str):
            exe.shutdown(timeout_sec=1.0)


def guard_clock(node, rejects):
    """Check every ``/clock`` message before rclpy's time source of ``node`` takes it.

    rclpy's ``TimeSource.clock_callback`` raises ``ValueError`` out of the executor for a clock
    with a negative ``sec`` (one rogue publisher on ``/clock`` ends every node under
    ``use_sim_time``) and takes an unnormalised ``nanosec >= 1e9`` as it is. Such a message is
    rejected here instead (:func:`stewart_platform.ros.messages.read_clock`, reason
    ``'stamp'``), counted once in ``rejects`` (topic ``/clock``) and the node's time stays
    where it was. Applies to the clock subscription the time source has now and to the one it
    creates when ``use_sim_time`` is turned on later. (rclpy has no public hook for this: the
    wrapper goes on the node's ``_time_source``.)

    :param node: an rclpy node; :param rejects: its :class:`~stewart_platform.ros.messages
        .RejectLog`.
    """
    source = node._time_source
    take = type(source).clock_callback.__get__(source)

    def on_clock(msg):
        try:
            ros_io.read_clock(msg)
        except ros_io.MessageError as exc:
            rejects.reject('/clock', exc)
            return
        take(msg)

    source.clock_callback = on_clock
    if source._clock_sub is not None:
        source._clock_sub.callback = on_clock


def peek_parameter(node_name, name, default=None):
    """The value of parameter ``name`` that node ``node_name`` would get from the command line
    and parameter files (``--ros-args -p``, ``--params-file``), before the node is built;
    ``default`` if none is given. Needs ``rclpy.init`` done.

    A probe node of that name reads its overrides and is destroyed at once: ``main()`` uses it
    to choose the node class (the plant: a lifecycle node with the bridge backend).
    """
    from rclpy.node import Node
    probe = Node(node_name, start_parameter_services=False, enable_rosout=False)
    try:
        override = (getattr(probe, '_parameter_overrides', {}) or {}).get(name)
        return default if override is None else override.value
    finally:
        probe.destroy_node()


def run_node(node_class, name, args=None, until=None, companions=()):
    """The ``main()`` of every node: init, build, spin (:func:`spin_node`), shut down.

    Jazzy has no ``with rclpy.init()``: ``try/except (KeyboardInterrupt,
    ExternalShutdownException)/finally: rclpy.try_shutdown()``, as in ros2/demos.

    Real-time levers (:mod:`stewart_platform.realtime`): ``STEWART_RT_PRIORITY`` (``SCHED_FIFO``
    for every thread of the process, set once the node is built: a start-up at a real-time
    priority would hold a core for seconds) and ``STEWART_RT_MLOCK``; a malformed value is exit
    status 2, a lever the OS refuses one line on stderr and the node runs on.
    Once the node is built, :func:`~stewart_platform.realtime.freeze_heap` moves the objects of
    the imports (numba, scipy, rclpy) out of the collector: the loop's collections stay short,
    and the exit no longer walks them (measured: teardown after ``main()`` 1.0 s -> 0.2 s idle).

    :param node_class: the node's class, or a factory (called without arguments after init).
    :param name: executable name, for the one-line error.
    :param until: optional ``until(node) -> bool`` that ends the spin (e.g. the plant's
        ``max_samples``).
    :param companions: more node classes built after it and spun on the same executor (a
        composed process: the plant and the controller in one).
    :returns: exit status: 0; 2 on a bad parameter (one line on stderr); 1 when the node ended
        itself on a failure (its ``failed`` text, one line on stderr).
    """
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from stewart_platform import realtime
    from stewart_platform.ros.params import ParameterError

    def log(text):
        print(f'{name}: {text}', file=sys.stderr, flush=True)

    try:
        realtime.check_environment()
    except ValueError as exc:
        log(f'error: {exc}')
        return 2
    rclpy.init(args=args)
    node = None
    others = []
    status = 0
    try:
        node = node_class()
        for companion in companions:
            others.append(companion())
        realtime.freeze_heap()
        # after the start-up (imports, compilation, discovery threads): every thread of the
        # process, and those created later inherit it
        realtime.apply_from_environment(log=log)
        spin_node(node, node.executor_kind,
                  until=None if until is None else (lambda: until(node)), companions=others)
        if getattr(node, 'done', False) and getattr(node, 'failed', ''):
            log(f'error: {node.failed}')
            status = 1
    except ParameterError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        for n in reversed([node] + others):
            if n is not None:
                n.destroy_node()
        rclpy.try_shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
    return status
