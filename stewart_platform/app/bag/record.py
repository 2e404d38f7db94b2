# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart bag record``: an rclpy node that records topics into a rosbag2 bag.

::

    stewart bag record OUT [--topics T ...] [--storage mcap|sqlite3] [--namespace NS] [--force]
                           [--use-sim-time] [--duration S] [--executor events|single]
    python -m stewart_platform.app.bag.record OUT ...          # the same, standalone

Default topics: every topic of :data:`~stewart_platform.app.bag.PROJECT_TOPICS`, relative
names resolved in ``--namespace`` and ``/clock`` remapped to ``/<ns>/clock`` with a namespace
(as ``stewart run`` does). A topic outside the project's list takes its type from the graph:
the recorder waits up to ``--discovery-timeout`` seconds for a publisher of it; a type that is
not installed, or that the rosbags typestore does not know, is refused with one line.

Every subscription is ``raw=True`` (the CDR bytes off the wire are what is written: rclpy's
re-serialisation is not byte-identical, see ``docs/ros2_on_pypi.md``), RELIABLE with a deep reader
history (:data:`stewart_platform.ros.qos.DEEP_READER`), so nothing is lost at 1 kHz. A topic's
connection is added to the bag with its first message, with the offered QoS profiles of its
publishers then in the graph (``get_publishers_info_by_topic``), else the project's profile.

Log time: the receive time on the system clock (as rosbag2), or the node's ROS clock with
``--use-sim-time`` (``/clock``, remapped with the namespace).

SIGINT or SIGTERM (or ``--duration`` seconds of wall time) stops it: the messages already
received by the reader are written first (until none arrived for 0.1 s, at most ``--drain``
seconds; a second signal skips that), then the bag is closed (``metadata.yaml`` written: always
readable after), and one line of per-topic counts is printed.

A recorder that is killed loses at most about a second: the bag's writer flushes its mcap chunk
(or commits sqlite3) at most a second after the first message in it, also while no message
arrives, and refreshes ``metadata.yaml`` (:class:`.bagio.BagWriter`); ``stewart bag reindex``
makes such a bag whole. A full disk (any write error) stops the recording: the bag keeps what
was written before it, the recorder prints its counts and one line ``stewart bag record: error:
recording stopped: ...``, exit status 1 (:data:`EXIT_FAILED`).

The output follows the bag rules of :func:`.bagio.prepare_output` (checked before any ROS
set-up): ``--force`` replaces only a bag that stewart wrote.

No sample missed: a reader that matches a writer late misses its first samples for good (the
project's writers keep 10), and a reader whose process is not scheduled for a while overflows the
shared-memory queues. ``--wait-for TOPIC=N`` holds back the recorded ``/clock`` subscription until
the readers hear their publishers (a lockstep plant that counts its ``/clock`` subscribers then
waits for the recorder; ``stewart run --record`` does this), and with the LOCALHOST discovery
range the process uses the larger Fast DDS buffers of ``stewart run``
(``config/fastdds_profile.xml``, :mod:`stewart_platform.ros.dds`; the writers need them too).
"""

import argparse
import os
import signal
import sys
import time

from stewart_platform.app.argtypes import bounded_float, namespace, standalone_main
from stewart_platform.app.bag import bagio
from stewart_platform.app.bag.bagio import BagError
from stewart_platform.ros.dds import use_fastdds_profile
from stewart_platform.ros.topics import PROJECT_TOPICS, message_class, project_types, resolve_topic

PROG = 'stewart bag record'
#: Exit status when recording stopped early (a full disk): the bag keeps what came before.
EXIT_FAILED = 1
#: Idle time that ends the drain after a stop request [s].
DRAIN_IDLE_S = 0.1


def configure_parser(parser):
    """Add the recorder's arguments to ``parser`` (an argparse (sub)parser)."""
    parser.add_argument('out', metavar='OUT', help='bag directory to create')
    parser.add_argument('--topics', nargs='+', metavar='T', default=None,
                        help='topics to record (relative names are resolved in --namespace; '
                             'default: every topic of the project)')
    parser.add_argument('--storage', choices=tuple(bagio.STORAGES), default='mcap',
                        help='storage plugin (default mcap)')
    parser.add_argument('--namespace', default='', type=namespace, metavar='NS',
                        help='namespace of the platform (relative topics and /clock move to it)')
    parser.add_argument('--force', action='store_true', help='replace OUT if it exists')
    parser.add_argument('--use-sim-time', action='store_true',
                        help='log time from the ROS clock (/clock) instead of the system clock')
    parser.add_argument('--duration', type=bounded_float(0.0, 1e6, 's'), default=0.0,
                        metavar='S', help='stop after S seconds of wall time (default 0: until '
                                          'Ctrl-C)')
    parser.add_argument('--executor', choices=('events', 'single'), default='events',
                        help='executor (default events: the EventsExecutor, spun with timeouts)')
    parser.add_argument('--discovery-timeout', type=bounded_float(0.0, 3600.0, 's'),
                        default=10.0, metavar='S',
                        help="wait this long for a publisher of a topic outside the project's "
                             'list, to learn its type (default 10)')
    parser.add_argument('--wait-for', nargs='+', type=_wait_for, default=None,
                        metavar='TOPIC[=N]',
                        help='subscribe the recorded clock only once each TOPIC has N (default '
                             '1) matched publishers, as the reader sees them (a lockstep '
                             'plant that counts its /clock subscribers then starts only once '
                             'the recorder hears every publisher: no sample missed)')
    parser.add_argument('--drain', type=bounded_float(0.0, 600.0, 's'), default=1.0,
                        metavar='S',
                        help='after a stop request, keep writing what the reader already '
                             'received for at most S seconds (default 1)')
    return parser


def _wait_for(text):
    name, sep, n = text.partition('=')
    try:
        count = int(n) if sep and len(n) < 10 else (1 if not sep else -1)
    except ValueError:
        count = -1
    if not name or not 1 <= count <= 1000:
        raise argparse.ArgumentTypeError(f'{text!r} is not TOPIC or TOPIC=N with N in 1..1000')
    return name, count


def _check_output(out, force):
    """:class:`BagError` if a bag may not be written at ``out``: it exists (without
    ``force``), it is not a bag that stewart wrote (``force`` or not), or its directory does not
    exist (the rules of :func:`.bagio.prepare_output`; nothing is touched).
    """
    bagio.prepare_output(out, force, create=False)


def _check_type(topic, msgtype):
    if message_class(msgtype) is None:
        raise BagError(f'topic {topic}: message type {msgtype} is not installed')
    if not bagio.known_type(msgtype):
        raise BagError(f'topic {topic}: message type {msgtype} is unknown to the bag writer '
                       '(not in the ROS 2 Jazzy typestore)')


class Recorder:
    """The recording node in a context of its own.

    :param out: bag directory to create.
    :param topics: names to record (default: the project's topics).
    :param storage: ``'mcap'`` or ``'sqlite3'``.
    :param namespace: the platform's namespace.
    :param force: replace ``out``.
    :param use_sim_time: log time from the ROS clock.
    :param executor: ``'events'`` or ``'single'``.
    :param discovery_timeout_s: wait for the type of a non-project topic [s].
    :param wait_for: ``[(topic, n), ...]``: the clock topic (if recorded) is subscribed only
        once each of these recorded topics has ``n`` matched publishers (:meth:`wait_ready`).
    :raises BagError: ``out`` exists (without ``force``), a type is unknown or not found.
    """

    def __init__(self, out, topics=None, storage='mcap', namespace='', force=False,
                 use_sim_time=False, executor='events', discovery_timeout_s=10.0,
                 wait_for=None):
        import rclpy
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        from stewart_platform.ros import qos
        if storage not in bagio.STORAGES:
            raise BagError(f'storage {storage!r} is not one of {", ".join(bagio.STORAGES)}')
        _check_output(out, force)
        self.out = out
        self.storage = storage
        self.force = force
        self.use_sim_time = use_sim_time
        ns = namespace.strip('/')
        known = project_types(ns)
        names = [resolve_topic(t, ns) for t in (topics or [n for n, _ in PROJECT_TOPICS])]
        self.topics = list(dict.fromkeys(names))
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.writer = None
        self.node = None
        try:
            overrides = [Parameter('use_sim_time', Parameter.Type.BOOL, True)] \
                if use_sim_time else []
            cli = ['--ros-args', '-r', f'/clock:={resolve_topic("/clock", ns)}'] if ns else None
            self.node = rclpy.create_node('stewart_bag_record', namespace=f'/{ns}' if ns else '/',
                                          context=self.context, cli_args=cli,
                                          parameter_overrides=overrides)
            self.types = {}
            for topic in self.topics:
                if topic in known:
                    self.types[topic] = known[topic]
            unknown = [t for t in self.topics if t not in self.types]
            if unknown:
                self.types.update(self._discover(unknown, discovery_timeout_s))
            for topic in self.topics:
                _check_type(topic, self.types[topic])
            self.wait_for = {}
            for name, n in wait_for or ():
                topic = resolve_topic(name, ns)
                if topic not in self.topics:
                    raise BagError(f'--wait-for {name}: {topic} is not recorded')
                if topic != resolve_topic('/clock', ns):
                    self.wait_for[topic] = n
            self.gated = resolve_topic('/clock', ns) if self.wait_for and \
                resolve_topic('/clock', ns) in self.topics else None
            from stewart_platform.ros import runtime
            self.executor = runtime.make_executor(executor, self.context)
            self.executor.add_node(self.node)
            self.writer = bagio.BagWriter(out, storage, force=force)
            self.counts = dict.fromkeys(self.topics, 0)
            self.received = 0
            self.dropped = 0
            self.failed = None
            self._system = not use_sim_time
            self._clock = self.node.get_clock()
            self._deep = qos.DEEP_READER
            self.subscriptions = {}
            for topic in self.topics:
                if topic != self.gated:
                    self._subscribe(topic)
        except BaseException:
            self._teardown()
            raise

    def _subscribe(self, topic):
        cls = message_class(self.types[topic])
        self.subscriptions[topic] = self.node.create_subscription(
            cls, topic, self._callback(topic), self._deep, raw=True)

    def waiting(self):
        """The ``wait_for`` topics still short of publishers: ``{topic: (have, want)}``."""
        have = {t: self.subscriptions[t].get_publisher_count() for t in self.wait_for}
        return {t: (have[t], n) for t, n in self.wait_for.items() if have[t] < n}

    def wait_ready(self, until):
        """Spin until every ``wait_for`` topic has its publishers (or ``until()``), then
        subscribe the gated clock topic; returns whether it is ready.
        """
        while self.context.ok() and self.waiting():
            if until():
                return False
            self.executor.spin_once(timeout_sec=0.02)
        if self.gated is not None and self.gated not in self.subscriptions:
            self._subscribe(self.gated)
        return True

    def _discover(self, names, timeout_s):
        """Types of ``names`` from the graph (waits up to ``timeout_s`` for each to appear)."""
        found = {}
        end = time.monotonic() + timeout_s
        while True:
            graph = dict(self.node.get_topic_names_and_types())
            for name in names:
                if name in graph and graph[name]:
                    if len(graph[name]) > 1:
                        raise BagError(f'topic {name} has several types in the graph: '
                                       f'{", ".join(graph[name])}')
                    found[name] = graph[name][0]
            missing = [n for n in names if n not in found]
            if not missing:
                return found
            if time.monotonic() >= end:
                raise BagError(f'topic{"s" if len(missing) > 1 else ""} {", ".join(missing)}: '
                               f'not a project topic and no publisher within {timeout_s:g} s '
                               '(its type is taken from the graph)')
            time.sleep(0.05)

    def _offered_qos(self, topic):
        try:
            infos = self.node.get_publishers_info_by_topic(topic)
        except Exception:    # noqa: BLE001 -- the graph query is best effort
            infos = []
        profiles = [i.qos_profile for i in infos if i.qos_profile is not None]
        if profiles:
            return profiles
        from stewart_platform.ros import qos
        return [qos.CLOCK if topic.endswith('/clock') else qos.LOOP]

    def _callback(self, topic):
        writer = self.writer
        counts = self.counts
        msgtype = self.types[topic]

        def on_message(data):
            if self.failed is not None:
                self.dropped += 1
                return
            t_ns = time.time_ns() if self._system else self._clock.now().nanoseconds
            try:
                if counts[topic] == 0:
                    writer.add_topic(topic, msgtype, qos=self._offered_qos(topic))
                writer.write(topic, t_ns, data)
            except OSError as exc:      # disk full (or another write error): stop recording
                self.failed = exc
                self.dropped += 1
                return
            counts[topic] += 1
            self.received += 1
        return on_message

    def spin(self, until, drain_s=1.0, drain_until=None):
        """Record until ``until()``; then drain (see the module docstring) for ``drain_s``."""
        if self.wait_for:
            self.wait_ready(until)
        while self.context.ok() and not until() and self.failed is None:
            self.executor.spin_once(timeout_sec=0.05)
            self._poll()
        if self.failed is not None:
            return
        end = time.monotonic() + drain_s
        last, idle_since = self.received, time.monotonic()
        while self.context.ok() and time.monotonic() < end and \
                not (drain_until is not None and drain_until()):
            self.executor.spin_once(timeout_sec=0.02)
            if self.failed is not None:
                return
            now = time.monotonic()
            if self.received != last:
                last, idle_since = self.received, now
            elif now - idle_since >= DRAIN_IDLE_S:
                break

    def _poll(self):
        """Flush the bag's open chunk (or commit) when it is old enough: a killed recorder
        loses at most about a second.
        """
        try:
            self.writer.poll()
        except OSError as exc:
            self.failed = exc

    def failure(self):
        """One line on why recording stopped early (``None`` when it did not)."""
        if self.failed is None:
            return None
        from stewart_platform.app.argtypes import describe_error
        return (f'recording stopped: {describe_error(self.failed)}; {sum(self.counts.values())} '
                f'messages before it are kept in {self.out}, {self.dropped} received after it '
                'were dropped')

    def summary(self):
        """One line: the bag and the count of each topic."""
        total = sum(self.counts.values())
        parts = ', '.join(f'{t} {n}' for t, n in self.counts.items())
        return f'{PROG}: {self.out} ({self.storage}): {total} messages: {parts}'

    def _teardown(self):
        if self.node is not None:
            try:
                ex = getattr(self, 'executor', None)
                if ex is not None:
                    ex.remove_node(self.node)
                    ex.shutdown(timeout_sec=1.0)
            except Exception:    # noqa: BLE001
                pass
            self.node.destroy_node()
            self.node = None
        self._rclpy.try_shutdown(context=self.context)
        self.context.destroy()          # the DDS participant (the process may os._exit next)

    def close(self):
        """Close the bag (``metadata.yaml``) and the node; a bag that cannot be finished (the
        disk is full) keeps what was written (:meth:`failure` says so).
        """
        try:
            if self.writer is not None:
                writer, self.writer = self.writer, None
                try:
                    writer.close()
                except OSError as exc:
                    self.failed = self.failed or exc
                if writer.failed is not None and self.failed is None:
                    self.failed = writer.failed
        finally:
            self._teardown()


def record(args, stop=None):
    """Run the recorder for parsed ``args``; returns the exit status (0).

    :param stop: a callable that requests the end (default: SIGINT / SIGTERM and --duration).
    """
    state = {'signals': 0}

    def handler(signum, frame):
        state['signals'] += 1

    previous = {}
    if stop is None:
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    use_fastdds_profile(os.environ)
    try:
        rec = Recorder(args.out, args.topics, args.storage, args.namespace, args.force,
                       args.use_sim_time, args.executor, args.discovery_timeout,
                       getattr(args, 'wait_for', None))
        try:
            print(f'{PROG}: recording {len(rec.topics)} topics to {args.out} '
                  f'({args.storage})', flush=True)
            end = time.monotonic() + args.duration if args.duration > 0 else None

            def until():
                return state['signals'] > 0 or (stop is not None and stop()) or \
                    (end is not None and time.monotonic() >= end)
            if rec.wait_for:
                if rec.wait_ready(until) and rec.gated:
                    print(f'{PROG}: every publisher heard; {rec.gated} subscribed', flush=True)
            rec.spin(until, args.drain, drain_until=lambda: state['signals'] > 1)
        finally:
            rec.close()
        print(rec.summary(), flush=True)
        failure = rec.failure()
        if failure is not None:
            print(f'{PROG}: error: {failure}', file=sys.stderr, flush=True)
            return EXIT_FAILED
        return 0
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def command(args):
    """``stewart bag record``: returns the exit status; :class:`BagError` for bad input (the
    output is checked before any ROS set-up).
    """
    _check_output(args.out, args.force)
    return record(args)


def main(argv=None):
    """Standalone entry point (``python -m stewart_platform.app.bag.record``): one line
    ``stewart bag record: error: ...`` and status 2 on bad input. Without ``argv`` (the
    process's main) the process ends with the status once the bag is closed
    (:func:`~stewart_platform.ros.runtime.leave_process`).
    """
    status = standalone_main(PROG, 'python -m stewart_platform.app.bag.record',
                             'Record topics into a rosbag2 bag (see stewart bag record).',
                             configure_parser, command, argv)
    if argv is None:
        # the process's own main: the bag is closed (record() closed it, metadata.yaml
        # written) and the summary printed; skip the interpreter's finalisation (seconds
        # under load, see stewart_platform.ros.runtime.leave_process)
        from stewart_platform.ros.runtime import leave_process
        leave_process(status)
    return status


if __name__ == '__main__':
    sys.exit(main())
