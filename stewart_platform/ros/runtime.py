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
    stop = _ACTIVE_STOP
    if stop is not None:
        stop.quiet = True
    try:
        while ctx.ok() and not (until is not None and until()) and \
                not (stop is not None and stop.requested()):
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
                # a SIGINT that lands while an executor converts a message raises 'Unable to
                # convert call argument' (the KeyboardInterrupt of StopRequest, or of rclpy's
                # handler, swallowed by pybind11): that is the stop; anything else is re-raised
                if _ACTIVE_STOP is not None and _ACTIVE_STOP.requested():
                    break
                end = time.monotonic() + 1.0
                while ctx.ok() and time.monotonic() < end:
                    time.sleep(0.01)
                if ctx.ok():
                    raise
                break
    finally:
        if stop is not None:
            stop.quiet = False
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


def serialized(method):
    """Run a node's ``method`` under its ``_lock`` (a :class:`threading.Lock` the node makes).

    In a composed process the plant hands each sample to the controller and the kinematics
    node from its own thread (the bridge's receive thread), while the executor delivers their
    other callbacks (poses, setpoints, timers, parameter changes) meanwhile; uncontended the
    lock costs a fraction of a microsecond.
    """
    import functools

    @functools.wraps(method)
    def run(self, *args):
        with self._lock:
            return method(self, *args)
    return run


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


#: The :class:`StopRequest` of the running :func:`run_node` (``None`` outside it).
_ACTIVE_STOP = None


class interruptible:    # noqa: N801 -- used as a context manager, like contextlib's
    """Blocking work inside a callback (the bridge's engage, its park): a SIGINT or SIGTERM
    of :func:`run_node` raises ``KeyboardInterrupt`` here at once instead of waiting for the
    work to end (see :class:`StopRequest`). A no-op outside :func:`run_node`.
    """

    def __enter__(self):
        stop = _ACTIVE_STOP
        if stop is not None:
            stop.interruptible += 1
            if stop.requested() and not stop.tearing_down:
                stop.interruptible -= 1
                raise KeyboardInterrupt
        return self

    def __exit__(self, *exc):
        stop = _ACTIVE_STOP
        if stop is not None:
            stop.interruptible = max(0, stop.interruptible - 1)
        return False


class StopRequest:
    """SIGINT and SIGTERM of a node process, handled once (:func:`run_node`).

    rclpy's own handlers are not installed (``SignalHandlerOptions.NO``): they shut the context
    down from a thread and chain to Python's SIGINT handler, whose ``KeyboardInterrupt`` then
    lands wherever the main thread is, also in the teardown (the traceback seen under ``ros2
    launch``), and SIGTERM was not a ``KeyboardInterrupt`` at all. Here the first signal marks
    the stop, sets both signals to ``SIG_IGN`` (a second Ctrl-C, or launch's SIGTERM after its
    SIGINT, does nothing) and raises ``KeyboardInterrupt`` once, unless the teardown has begun
    (then it only ignores the rest): a start-up, a blocking transition (the bridge's engage) or
    the spin loop ends at once, and the teardown runs to its end.

    While :func:`spin_node` spins (``quiet``) the signal only marks the stop and the loop ends
    at its next turn (at most its spin timeout, 0.1 s, later): a ``KeyboardInterrupt`` raised in
    a callback made the EventsExecutor log a FATAL "Exception in 'timers' callback" with the
    handler's frame on every Ctrl-C of a busy node. Blocking work inside a callback (the bridge's
    engage and park) runs in :func:`interruptible`, where the signal raises as before.
    """

    SIGNALS = ('SIGINT', 'SIGTERM')

    def __init__(self):
        self.signum = None
        self.tearing_down = False
        self.quiet = False              # in spin_node's loop: mark the stop, raise nothing
        self.interruptible = 0          # blocking work inside a callback (interruptible())
        self._previous = {}

    def install(self):
        """Handle SIGINT and SIGTERM (main thread only); returns self."""
        import signal
        for name in self.SIGNALS:
            sig = getattr(signal, name)
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame):
        import signal
        first = self.signum is None
        if first:
            self.signum = signum
        for sig in self._previous:
            signal.signal(sig, signal.SIG_IGN)
        if first and not self.tearing_down and not (self.quiet and not self.interruptible):
            raise KeyboardInterrupt

    def requested(self):
        """Whether a signal asked for the stop."""
        return self.signum is not None

    def restore(self):
        """The handlers from before :meth:`install` (a node run inside another program)."""
        import signal
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)

    def teardown(self):
        """The teardown begins: signals are ignored from now on."""
        import signal
        self.tearing_down = True
        for sig in self._previous:
            signal.signal(sig, signal.SIG_IGN)


def leave_process(status):
    """End the process now with ``status`` (``os._exit``), skipping the interpreter's
    finalisation.

    Why: measured under load (``bench/bench_exit.py``, ``docs/measurements.md``), a node's
    ``main()`` returned within a fraction of a second of SIGINT, and the interpreter then took
    seconds to finalise the module graph (numba, llvmlite, scipy, rclpy: tens of thousands of
    objects deallocated and collected); ``ros2 launch`` escalated to SIGTERM and SIGKILL.
    ``os._exit`` skips ``atexit`` handlers, object finalisers and buffered output, so the caller
    must first have closed and flushed everything it owns: :func:`run_node` has destroyed the
    nodes (the bridge's valves disabled, its link closed), shut the context down (rclpy's
    logging flushed and closed by ``rclpy.try_shutdown``) and destroyed it (the DDS
    participant); the recorder has closed its bag (``metadata.yaml`` written). This function
    flushes Python's ``logging`` handlers, ``sys.stdout`` and ``sys.stderr``, then exits.
    """
    import logging
    import os
    import sys
    try:
        logging.shutdown()
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError):   # a closed pipe: nothing more can be written
                pass
        os._exit(status)


def run_node(node_class, name, args=None, until=None, companions=(), exit_process=None,
             setup=None):
    """The ``main()`` of every node: init, build, spin (:func:`spin_node`), shut down, exit.

    Jazzy has no ``with rclpy.init()``: ``try/except (KeyboardInterrupt,
    ExternalShutdownException)/finally: rclpy.try_shutdown()``, as in ros2/demos.

    Signals (:class:`StopRequest`): SIGINT and SIGTERM both stop the node, once; a second one
    during the teardown is ignored (no traceback). Exit: the nodes destroyed, the context shut
    down and destroyed, output flushed, then :func:`leave_process` (``os._exit``) when
    ``exit_process``: the interpreter's finalisation of the module graph is skipped; it took
    seconds under load (``bench/bench_exit.py``). A node owns no file of its own: rclpy's log
    files are flushed and closed by ``rclpy.try_shutdown``.

    Real-time levers (:mod:`stewart_platform.realtime`): ``STEWART_RT_PRIORITY`` (``SCHED_FIFO``
    for every thread of the process, set once the node is built: a start-up at a real-time
    priority would hold a core for seconds) and ``STEWART_RT_MLOCK``; a malformed value is exit
    status 2, a lever the OS refuses one line on stderr and the node runs on.
    Once the node is built, :func:`~stewart_platform.realtime.freeze_heap` moves the objects of
    the imports (numba, scipy, rclpy) out of the collector: the loop's collections stay short.

    :param node_class: the node's class, or a factory (called without arguments after init).
    :param name: executable name, for the one-line error.
    :param until: optional ``until(node) -> bool`` that ends the spin (e.g. the plant's
        ``max_samples``).
    :param companions: more node classes built after it and spun on the same executor (a
        composed process: the plant and the controller in one).
    :param setup: optional ``setup(nodes)`` called once every node is built, before the spin
        (a composed process links its nodes).
    :param exit_process: end the process with the status (:func:`leave_process`) instead of
        returning it; default: when ``args`` is ``None`` (the executable's ``main()``, reading
        ``sys.argv``). With explicit ``args`` (a node run inside another program) it returns.
    :returns: exit status: 0; 2 on a bad parameter (one line on stderr); 1 when the node ended
        itself on a failure (its ``failed`` text, one line on stderr).
    """
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from stewart_platform import realtime
    from stewart_platform.ros.params import ParameterError

    if exit_process is None:
        exit_process = args is None

    def log(text):
        print(f'{name}: {text}', file=sys.stderr, flush=True)

    def done(status):
        global _ACTIVE_STOP
        if exit_process:
            leave_process(status)
        if stop is not None:
            stop.restore()
        _ACTIVE_STOP = None
        return status

    stop = None

    try:
        realtime.check_environment()
    except ValueError as exc:
        log(f'error: {exc}')
        return done(2)
    global _ACTIVE_STOP
    stop = _ACTIVE_STOP = StopRequest().install()
    nodes = []
    status = 0

    def teardown():
        stop.teardown()
        while nodes:
            nodes.pop().destroy_node()
        rclpy.try_shutdown()
        if exit_process:
            rclpy.get_default_context().destroy()    # the DDS participant, before os._exit
        sys.stdout.flush()
        sys.stderr.flush()

    try:
        try:
            rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
            node = node_class()
            nodes.append(node)
            for companion in companions:
                nodes.append(companion())
            if setup is not None:
                setup(nodes)
            realtime.freeze_heap()
            # after the start-up (imports, compilation, discovery threads): every thread of
            # the process, and those created later inherit it
            realtime.apply_from_environment(log=log)
            spin_node(node, node.executor_kind,
                      until=None if until is None else (lambda: until(node)),
                      companions=nodes[1:])
            if getattr(node, 'done', False) and getattr(node, 'failed', ''):
                log(f'error: {node.failed}')
                status = 1
        except ParameterError as exc:
            print(f'{name}: error: {exc}', file=sys.stderr)
            status = 2
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        finally:
            teardown()
    except KeyboardInterrupt:       # landed at the very start of the teardown: run it again
        teardown()
    return done(status)
