# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart bag play``: an rclpy node that republishes a bag's messages.

::

    stewart bag play BAG [--rate R] [--loop] [--start-offset S] [--topics T ...]
                         [--remap A:=B ...] [--no-clock] [--clock-rate HZ] [--follow-clock]
                         [--namespace NS] [--delay S] [--executor events|single]
    python -m stewart_platform.app.bag.play BAG ...            # the same, standalone

The messages are published as recorded: the CDR bytes of the bag (rclpy's ``Publisher.publish``
takes serialized bytes), so a replay is bit-identical to the recording. Each publisher's QoS is
the bag's recorded offered QoS (reliability, durability; RELIABLE / VOLATILE when unknown),
KEEP_LAST with a depth of at least 10. Message classes are imported from the type name
(``std_msgs/msg/String`` -> ``std_msgs.msg.String``); a topic whose type is not installed is
skipped with a warning, and nothing left to play is a :class:`BagError`.

Topic names: ``--topics`` takes absolute names, or relative ones resolved in the bag (in
``--namespace``, else the one ``/<any ns>/<name>`` of the bag) and published in ``--namespace``.
Without ``--topics`` every topic is played under its recorded name, except that with
``--namespace`` a project topic ``/<ns>/<name>`` moves to ``/<NS>/<name>``. ``--remap A:=B``
then renames (``A`` the recorded or the output name, relative names in ``--namespace``).

Two ways to play:

* timed (default): from ``--start-offset`` seconds into the bag, each message at its bag log
  time scaled by ``1 / --rate`` in wall time after the start (once the publishers have
  ``--wait-for-subscribers`` matched subscriptions, and ``--delay`` seconds more);
  ``/clock`` (``/<NS>/clock`` with a namespace) carries the bag time at ``--clock-rate`` Hz of
  wall time, unless ``--no-clock``. The bag's own recorded ``/clock``
  is then not republished (two clock sources). ``--loop`` starts over at the end.
* ``--follow-clock``: lockstep replay into a running pipeline. No ``/clock`` of its own (the
  recorded one is not republished either); the player subscribes the pipeline's ``/clock``
  (RELIABLE, :data:`stewart_platform.ros.qos.CLOCK`) and on each clock message ``t`` publishes
  every selected message whose header stamp (stamped types; the bag log time otherwise) is in
  ``(t_last, t]``, exactly as ``trajectory_node`` does with ``use_sim_time`` for its grid: a
  ``pose_command`` recorded from a ``--sync`` run replays bit for bit. A clock that jumps back
  starts the bag over. It runs until SIGINT / SIGTERM.

At the end it waits (``--ack-timeout``) until every RELIABLE subscriber acknowledged every
message, then prints one line: messages per topic, and the wall time from the first to the last
publish against the bag time they span. With the LOCALHOST discovery range the process uses the
Fast DDS profile of ``stewart run`` (``config/fastdds_profile.xml``).
"""

import argparse
import os
import signal
import sys
import time

from stewart_platform.app.argtypes import bounded_float, bounded_int, namespace, standalone_main
from stewart_platform.app.bag import bagio
from stewart_platform.app.bag.bagio import BagError
from stewart_platform.ros.dds import use_fastdds_profile
from stewart_platform.ros.topics import CLOCK, PROJECT_TOPICS, message_class, resolve_topic

PROG = 'stewart bag play'
_PROJECT_RELATIVE = tuple(n for n, _ in PROJECT_TOPICS if not n.startswith('/'))


def configure_parser(parser):
    """Add the player's arguments to ``parser`` (an argparse (sub)parser)."""
    parser.add_argument('bag', metavar='BAG', help='bag directory, or a .mcap / .db3 file')
    parser.add_argument('--rate', type=bounded_float(1e-3, 1e3), default=1.0, metavar='R',
                        help='play R times as fast as recorded (default 1; 0.001 to 1000)')
    parser.add_argument('--loop', action='store_true', help='start over at the end')
    parser.add_argument('--start-offset', type=bounded_float(0.0, 1e7, 's'), default=0.0,
                        metavar='S',
                        help='start S seconds into the bag (default 0)')
    parser.add_argument('--topics', nargs='+', metavar='T', default=None,
                        help='topics to play (default: all)')
    parser.add_argument('--remap', nargs='+', metavar='A:=B', default=[], action='extend',
                        type=_remap, help='publish topic A as B')
    parser.add_argument('--no-clock', action='store_true',
                        help='publish no /clock (the recorded /clock is then played if selected)')
    parser.add_argument('--clock-rate', type=bounded_float(0.1, 1e4, 'Hz'), default=100.0,
                        metavar='HZ',
                        help='/clock publications per wall second (default 100)')
    parser.add_argument('--follow-clock', action='store_true',
                        help='lockstep: publish on each /clock of a running pipeline the '
                             'messages stamped up to it')
    parser.add_argument('--namespace', default='', type=namespace, metavar='NS',
                        help='namespace to play into (relative topics and /clock)')
    parser.add_argument('--delay', type=bounded_float(0.0, 3600.0, 's'), default=0.0,
                        metavar='S',
                        help='wait S wall seconds after creating the publishers (discovery)')
    parser.add_argument('--wait-for-subscribers', type=bounded_int(0, 1000), default=0,
                        metavar='N',
                        help='before playing, wait until the publishers have N matched '
                             'subscriptions in all (default 0: do not wait; discovery of a new '
                             'process takes 0.5-4 s here)')
    parser.add_argument('--ack-timeout', type=bounded_float(0.0, 3600.0, 's'), default=2.0,
                        metavar='S',
                        help='at the end, wait up to S seconds until every RELIABLE subscriber '
                             'acknowledged every message (default 2)')
    parser.add_argument('--executor', choices=('events', 'single'), default='events',
                        help='executor with --follow-clock (default events)')
    return parser


def _remap(text):
    a, sep, b = text.partition(':=')
    if not sep or not a or not b:
        raise argparse.ArgumentTypeError(f'{text!r} is not FROM:=TO')
    return a, b


def _warn(text):
    print(f'{PROG}: warning: {text}', file=sys.stderr, flush=True)


def _is_clock(info):
    return info.msgtype == CLOCK and (info.name == '/clock' or
                                            info.name.endswith('/clock'))


def _stamped(msgtype):
    """Whether ``msgtype``'s first field is a ``std_msgs/msg/Header``."""
    if not bagio.known_type(msgtype):
        return False
    fields = bagio.typestore().fielddefs[msgtype][1]
    return bool(fields) and fields[0][0] == 'header' and \
        fields[0][1][1] == 'std_msgs/msg/Header'


def header_stamp_ns(msgtype, data):
    """The header stamp [ns] of a stamped message's CDR ``data``."""
    b = bytes(data[:12])
    if len(b) == 12 and b[1] == 1:                     # CDR little endian
        sec = int.from_bytes(b[4:8], 'little', signed=True)
        nsec = int.from_bytes(b[8:12], 'little')
        return sec * 1_000_000_000 + nsec
    st = bagio.decode(msgtype, data).header.stamp
    return st.sec * 1_000_000_000 + st.nanosec


def publisher_qos(profiles):
    """The rclpy ``QoSProfile`` of a republisher from the recorded offered profiles."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    rel = [p.reliability.name.lower() for p in profiles]
    dur = [p.durability.name.lower() for p in profiles]
    depth = max([10] + [int(p.depth) for p in profiles])
    reliability = ReliabilityPolicy.BEST_EFFORT if 'best_effort' in rel else \
        ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.TRANSIENT_LOCAL if dur and \
        all(d == 'transient_local' for d in dur) else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)


def plan(bag, topics=None, remaps=(), namespace='', clock=True, follow_clock=False):
    """What to play: ``{bag topic: output topic}``, and the warnings (skipped topics).

    :raises BagError: a selected topic is missing, or nothing is left to play.
    """
    ns = namespace.strip('/')
    out, warnings = {}, []
    if topics:
        for name in topics:
            try:
                src = bag.resolve(name, ns)
            except BagError:
                if not ns or name.startswith('/'):
                    raise
                src = bag.resolve(name, '')
            out[src] = resolve_topic(name, ns)
    else:
        for name, info in bag.topics.items():
            if info.count == 0:
                continue
            dst = name
            if ns:
                rel = name.rsplit('/', 1)[-1]
                if rel in _PROJECT_RELATIVE or _is_clock(info):
                    dst = resolve_topic(rel if rel != 'clock' else '/clock', ns)
            out[name] = dst
    own_clock = clock and not follow_clock
    for src in list(out):
        info = bag.topics[src]
        if _is_clock(info) and (own_clock or follow_clock):
            del out[src]
            why = '--follow-clock' if follow_clock else 'the player publishes /clock'
            warnings.append(f'{src}: the recorded clock is not republished ({why}; give '
                            '--no-clock to play it)')
    for a, b in remaps:
        a_full = resolve_topic(a, ns)
        b_full = resolve_topic(b, ns)
        hit = [s for s, d in out.items() if a in (s, d) or a_full in (s, d)]
        if not hit:
            warnings.append(f'--remap {a}:={b}: no such topic is played')
        for s in hit:
            out[s] = b_full
    for src in list(out):
        msgtype = bag.topics[src].msgtype
        if message_class(msgtype) is None:
            warnings.append(f'{src}: message type {msgtype} is not installed; skipped')
            del out[src]
    if not out:
        detail = '; '.join(warnings) or 'no topic selected'
        raise BagError(f'bag {bag.path}: nothing to play ({detail})')
    return out, warnings


class Player:
    """The playing node, in a context of its own (see the module docstring).

    :raises BagError: a bad bag, topic, start offset, or nothing to play.
    """

    def __init__(self, bag_path, topics=None, remaps=(), namespace='', rate=1.0, loop=False,
                 start_offset_s=0.0, clock=True, clock_rate_hz=100.0, follow_clock=False,
                 executor='events'):
        self.bag = bagio.open_bag(bag_path)
        try:
            self.bag.require_complete('bag play')
            self.out, self.warnings = plan(self.bag, topics, remaps, namespace, clock,
                                           follow_clock)
        except BaseException:
            self.bag.close()
            raise
        self.rate = float(rate)
        self.loop = loop
        self.follow = follow_clock
        self.clock = clock and not follow_clock
        self.clock_period_s = 1.0 / clock_rate_hz
        self.start_ns = self.bag.start_ns + int(round(start_offset_s * 1e9))
        if self.bag.message_count and self.start_ns > self.bag.end_ns:
            self.bag.close()
            raise BagError(f'--start-offset {start_offset_s:g} s is beyond the end of bag '
                           f'{bag_path} ({self.bag.duration_s:.3f} s long)')
        self.executor_kind = executor
        ns = namespace.strip('/')
        self.clock_topic = resolve_topic('/clock', ns)
        self.counts = dict.fromkeys(self.out, 0)
        self.first_wall = self.last_wall = None
        self.first_bag = self.last_bag = None
        self.stop_requested = False

        import rclpy
        from rclpy.signals import SignalHandlerOptions
        self._rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        self.node = None
        try:
            self.node = rclpy.create_node('stewart_bag_play', namespace=f'/{ns}' if ns else '/',
                                          context=self.context)
            self.pubs = {}
            for src, dst in self.out.items():
                info = self.bag.topics[src]
                self.pubs[src] = self.node.create_publisher(message_class(info.msgtype), dst,
                                                            publisher_qos(info.qos))
            self.pub_clock = None
            if self.clock:
                from rosgraph_msgs.msg import Clock

                from stewart_platform.ros import qos
                self.pub_clock = self.node.create_publisher(Clock, self.clock_topic, qos.CLOCK)
                self._clock_msg = Clock()
        except BaseException:
            self.close()
            raise

    # -- shared -----------------------------------------------------------------------------
    def _publish(self, src, t_bag, data):
        self.pubs[src].publish(bytes(data))
        now = time.monotonic()
        if self.first_wall is None:
            self.first_wall, self.first_bag = now, t_bag
        self.last_wall, self.last_bag = now, t_bag
        self.counts[src] += 1

    def _messages(self):
        return self.bag.messages(list(self.out), start_ns=self.start_ns)

    def summary(self):
        """One line: messages per topic, wall time against bag time."""
        total = sum(self.counts.values())
        parts = ', '.join(f'{self.out[s]} {n}' for s, n in self.counts.items())
        wall = (self.last_wall - self.first_wall) if self.first_wall is not None else 0.0
        span = (self.last_bag - self.first_bag) * 1e-9 if self.first_bag is not None else 0.0
        ratio = f'{wall / span:.3f}' if span > 0 else 'n/a'
        return (f'{PROG}: {self.bag.path}: {total} messages ({parts}) in {wall:.3f} s wall for '
                f'{span:.3f} s of bag time (wall/bag {ratio}, rate {self.rate:g})')

    # -- timed ------------------------------------------------------------------------------
    def _publish_clock(self, t_ns):
        t_ns = int(t_ns)
        c = self._clock_msg.clock
        c.sec, c.nanosec = t_ns // 1_000_000_000, t_ns % 1_000_000_000
        self.pub_clock.publish(self._clock_msg)

    def play_timed(self):
        """Play with the bag's timing (until the end, or forever with ``loop``)."""
        import itertools
        while not self.stop_requested:
            messages = self._messages()
            first = next(messages, None)             # storage opened before the clock starts
            if first is None:
                return
            w0 = time.monotonic_ns()
            next_clock = w0
            for src, _, t_ns, data in itertools.chain([first], messages):
                due = w0 + (t_ns - self.start_ns) / self.rate
                while True:
                    now = time.monotonic_ns()
                    if self.stop_requested:
                        return
                    if self.pub_clock is not None and now >= next_clock:
                        self._publish_clock(self.start_ns + (now - w0) * self.rate)
                        next_clock += self.clock_period_s * 1e9
                        if next_clock < now:
                            next_clock = now + self.clock_period_s * 1e9
                    if now >= due:
                        break
                    wake = min(due, next_clock) if self.pub_clock is not None else due
                    time.sleep(max(0.0, min(0.05, (wake - now) * 1e-9)))
                self._publish(src, t_ns, data)
            if not self.loop:
                return

    # -- lockstep ---------------------------------------------------------------------------
    def _load_keyed(self):
        """Selected messages as ``(key_ns, bag topic, t_ns, data)`` sorted by key."""
        stamped = {s: _stamped(self.bag.topics[s].msgtype) for s in self.out}
        items = []
        for i, (src, msgtype, t_ns, data) in enumerate(self._messages()):
            key = header_stamp_ns(msgtype, data) if stamped[src] else t_ns
            items.append((key, i, src, t_ns, bytes(data)))
        items.sort()
        return items

    def play_following(self, until=None):
        """Publish on each pipeline ``/clock`` the messages stamped in ``(t_last, t]``."""
        from rosgraph_msgs.msg import Clock

        from stewart_platform.ros import messages as ros_io
        from stewart_platform.ros import qos
        items = self._load_keyed()
        state = {'i': 0, 'last': None}

        def on_clock(msg):
            t = ros_io.stamp_to_ns(msg.clock)
            if state['last'] is not None and t < state['last']:
                state['i'], state['last'] = 0, None          # a restarted pipeline
            i = state['i']
            while i < len(items) and items[i][0] <= t:
                key, _, src, t_ns, data = items[i]
                if state['last'] is None or key > state['last']:
                    self._publish(src, t_ns, data)
                i += 1
            state['i'], state['last'] = i, t

        self.node.create_subscription(Clock, self.clock_topic, on_clock, qos.CLOCK)
        from stewart_platform.ros import runtime
        exe = runtime.make_executor(self.executor_kind, self.context)
        exe.add_node(self.node)
        try:
            while self.context.ok() and not self.stop_requested and \
                    not (until is not None and until()):
                exe.spin_once(timeout_sec=0.05)
        finally:
            exe.remove_node(self.node)
            exe.shutdown(timeout_sec=1.0)

    def subscriptions(self):
        """Matched subscriptions of the players' publishers, in all."""
        return sum(p.get_subscription_count() for p in self.pubs.values())

    def wait_for_acks(self, timeout_s):
        """Wait up to ``timeout_s`` until every subscriber acknowledged every message (a
        process that exits at once would lose what is still in flight); whether all did.
        """
        from rclpy.duration import Duration
        end = time.monotonic() + timeout_s
        ok = True
        for pub in self.pubs.values():
            left = max(0.0, end - time.monotonic())
            ok = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and ok
        return ok

    def close(self):
        """Destroy the node and close the bag."""
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
        if getattr(self, 'context', None) is not None:
            self._rclpy.try_shutdown(context=self.context)
        self.bag.close()


def play(args):
    """Run the player for parsed ``args``; returns the exit status (0)."""
    player = None

    def handler(signum, frame):
        if player is not None:
            player.stop_requested = True
        else:
            raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    use_fastdds_profile(os.environ)
    try:
        player = Player(args.bag, args.topics, args.remap, args.namespace, args.rate, args.loop,
                        args.start_offset, not args.no_clock, args.clock_rate,
                        args.follow_clock, args.executor)
        try:
            for w in player.warnings:
                _warn(w)
            mode = 'following ' + player.clock_topic if player.follow else \
                f'at rate {player.rate:g}'
            print(f'{PROG}: playing {len(player.out)} topics of {args.bag} {mode}', flush=True)
            while player.subscriptions() < args.wait_for_subscribers and \
                    not player.stop_requested:
                time.sleep(0.02)
            end = time.monotonic() + args.delay
            while time.monotonic() < end and not player.stop_requested:
                time.sleep(min(0.05, end - time.monotonic()) if end > time.monotonic() else 0)
            if player.follow:
                player.play_following()
            else:
                player.play_timed()
            if not player.wait_for_acks(args.ack_timeout):
                _warn(f'not every subscriber acknowledged every message within '
                      f'{args.ack_timeout:g} s')
        finally:
            player.close()
        print(player.summary(), flush=True)
        return 0
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


def command(args):
    """``stewart bag play``: returns the exit status; :class:`BagError` for bad input."""
    return play(args)


def main(argv=None):
    """Standalone entry point (``python -m stewart_platform.app.bag.play``): one line
    ``stewart bag play: error: ...`` and status 2 on bad input.
    """
    return standalone_main(PROG, 'python -m stewart_platform.app.bag.play',
                           'Republish a rosbag2 bag (see stewart bag play).',
                           configure_parser, command, argv)


if __name__ == '__main__':
    sys.exit(main())
