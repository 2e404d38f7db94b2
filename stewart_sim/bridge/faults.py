# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Fault injection between the bridge and the valve I/O unit (ROS-free).

A fault is written ``KIND[=VALUE][@START][+DURATION][/DIRECTION]`` (e.g. ``loss=0.1+2``,
``burst=30@1.5/up``, ``nan=l-A@2+0.5``):

* ``START`` and ``DURATION`` [s] count from the first command packet with the ENABLE flag (the
  moment the valves are first enabled); without ``@`` the fault acts from the start, without
  ``+`` until the end;
* ``DIRECTION`` is ``up`` (sensor packets, unit -> host), ``down`` (commands, host -> unit) or
  ``both`` (default) for the network faults.

Network faults (:class:`FaultProxy`, a UDP relay between the bridge and the rig, or any unit):

=============  ======================================================  =======================
kind           what                                                    VALUE
=============  ======================================================  =======================
``loss``       each packet dropped with probability VALUE              probability (0, 1]
``burst``      VALUE consecutive packets dropped at START              packets
``reorder``    a packet held back and sent after the next, prob. VALUE probability
``duplicate``  a packet sent twice, probability VALUE                  probability
``corrupt``    one random bit flipped (the CRC catches it), prob. VALUE probability
``delay``      every packet delayed by VALUE seconds                   s
=============  ======================================================  =======================

Unit faults (the virtual rig, :mod:`stewart_sim.bridge.rig`):

=============  ======================================================  =======================
kind           what                                                    VALUE
=============  ======================================================  =======================
``silence``    the unit sends nothing (it keeps running)               -
``stuck``      the unit re-sends its last sensor packet unchanged      -
``nan``        a channel reads NaN (its fault bit set)                 channel, e.g. ``l-A``
``range``      a channel reads far outside its range (no fault bit)    channel
``frozen``     a channel repeats its last reading (fresh packets)      channel
``supply``     the supply pressure falls to VALUE x nominal (50 ms)    fraction [0, 1)
=============  ======================================================  =======================

Channels: ``l-A`` .. ``l-F`` (leg lengths), ``p-A`` .. ``p-F`` (blind-end pressures), ``ps``
(supply pressure).
"""

import random
import re
import select
import socket
import time
from dataclasses import dataclass

from stewart_sim.bridge import protocol

NETWORK_KINDS = ('loss', 'burst', 'reorder', 'duplicate', 'corrupt', 'delay')
UNIT_KINDS = ('silence', 'stuck', 'nan', 'range', 'frozen', 'supply')
KINDS = NETWORK_KINDS + UNIT_KINDS
DIRECTIONS = ('both', 'up', 'down')
CHANNELS = tuple(f'l-{c}' for c in 'ABCDEF') + tuple(f'p-{c}' for c in 'ABCDEF') + ('ps',)
_SPEC = re.compile(r'^(?P<kind>[a-z]+)(=(?P<value>[^@/+]+))?(@(?P<start>[0-9.eE-]+))?'
                   r'(\+(?P<duration>[0-9.eE-]+))?(/(?P<dir>[a-z]+))?$')


class FaultSpecError(ValueError):
    """A fault specification that does not parse (the message names it)."""


@dataclass(frozen=True)
class Fault:
    """One parsed fault (see the module docstring)."""

    kind: str
    value: object = None
    start_s: float = 0.0
    duration_s: float = float('inf')
    direction: str = 'both'

    def active(self, t):
        """Whether the fault acts at ``t`` [s] after the first enable (``None``: not yet)."""
        return t is not None and self.start_s <= t < self.start_s + self.duration_s

    def applies(self, direction):
        """Whether the fault acts on packets going ``direction`` (``'up'`` or ``'down'``)."""
        return self.direction in ('both', direction)


def _number(spec, text, what, low, high, integer=False):
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise FaultSpecError(f'fault {spec!r}: {what} {text!r} is not a number') from None
    if not (low <= v <= high) or (integer and not v.is_integer()):
        kind = 'an integer' if integer else 'a number'
        raise FaultSpecError(f'fault {spec!r}: {what} {text} is not {kind} in [{low:g}, {high:g}]')
    return int(v) if integer else v


def parse_fault(spec):
    """Parse one fault ``spec`` into a :class:`Fault` (raises :class:`FaultSpecError`)."""
    m = _SPEC.match(spec.strip())
    if not m:
        raise FaultSpecError(f'fault {spec!r} is not KIND[=VALUE][@START][+DURATION][/DIR]')
    kind, value = m['kind'], m['value']
    if kind not in KINDS:
        raise FaultSpecError(f'fault {spec!r}: kind {kind!r} is not one of {", ".join(KINDS)}')
    if kind in ('loss', 'reorder', 'duplicate', 'corrupt'):
        value = _number(spec, value, 'probability', 1e-9, 1.0)
    elif kind == 'burst':
        value = _number(spec, value, 'packet count', 1, 1e6, integer=True)
    elif kind == 'delay':
        value = _number(spec, value, 'delay', 0.0, 10.0)
    elif kind == 'supply':
        value = _number(spec, value, 'fraction', 0.0, 0.999)
    elif kind in ('nan', 'range', 'frozen'):
        if value not in CHANNELS:
            raise FaultSpecError(f'fault {spec!r}: channel {value!r} is not one of '
                                 f'{", ".join(CHANNELS)}')
    elif value is not None:
        raise FaultSpecError(f'fault {spec!r}: {kind} takes no value')
    start = _number(spec, m['start'], 'start', 0.0, 1e6) if m['start'] else 0.0
    duration = _number(spec, m['duration'], 'duration', 0.0, 1e6) if m['duration'] else \
        float('inf')
    direction = m['dir'] or 'both'
    if direction not in DIRECTIONS:
        raise FaultSpecError(f'fault {spec!r}: direction {direction!r} is not one of '
                             f'{", ".join(DIRECTIONS)}')
    return Fault(kind, value, start, duration, direction)


def parse_faults(specs, kinds=KINDS):
    """Parse several specs; each kind must be one of ``kinds``."""
    out = []
    for spec in specs or ():
        f = parse_fault(spec)
        if f.kind not in kinds:
            raise FaultSpecError(f'fault {spec!r}: {f.kind} is not injected here (here: '
                                 f'{", ".join(kinds)})')
        out.append(f)
    return out


def channel_index(channel):
    """``('l' | 'p' | 'ps', leg index or None)`` of a channel name."""
    if channel == 'ps':
        return 'ps', None
    kind, leg = channel.split('-')
    return kind, 'ABCDEF'.index(leg)


class NetworkFaults:
    """The network faults of a list, applied to packets one at a time (proxy and rig alike).

    :param faults: :class:`Fault` s (the network kinds act; the others are ignored).
    :param seed: seed of the random faults.
    """

    def __init__(self, faults=(), seed=0):
        self.faults = [f for f in faults if f.kind in NETWORK_KINDS]
        self.rng = random.Random(seed)
        self.held = {'up': None, 'down': None}       # reordering: one packet held back
        self.burst_left = {}                          # fault index -> packets still to drop
        self.counts = dict.fromkeys(
            ('dropped', 'reordered', 'duplicated', 'corrupted', 'delayed'), 0)

    def route(self, data, direction, now, t):
        """What to send for one packet going ``direction`` at ``now`` [s], ``t`` [s] after the
        first enable (``None`` before): a list of ``(due time [s], bytes)``.
        """
        delay = 0.0
        copies = 1
        for i, f in enumerate(self.faults):
            if not (f.applies(direction) and f.active(t)):
                continue
            if f.kind == 'loss' and self.rng.random() < f.value:
                self.counts['dropped'] += 1
                return []
            if f.kind == 'burst':
                left = self.burst_left.setdefault(i, f.value)
                if left > 0:
                    self.burst_left[i] = left - 1
                    self.counts['dropped'] += 1
                    return []
            if f.kind == 'corrupt' and self.rng.random() < f.value:
                b = bytearray(data)
                bit = self.rng.randrange(8 * len(b))
                b[bit // 8] ^= 1 << (bit % 8)
                data = bytes(b)
                self.counts['corrupted'] += 1
            if f.kind == 'duplicate' and self.rng.random() < f.value:
                copies = 2
                self.counts['duplicated'] += 1
            if f.kind == 'delay':
                delay = max(delay, f.value)
            if f.kind == 'reorder' and self.held[direction] is None and \
                    self.rng.random() < f.value:
                self.held[direction] = data
                self.counts['reordered'] += 1
                return []
        if delay > 0.0:
            self.counts['delayed'] += 1
        out = [(now + delay, data)] * copies
        held, self.held[direction] = self.held[direction], None
        if held is not None:
            out.append((now + delay, held))        # the held packet goes after this one
        return out


class DelayQueue:
    """Packets due at a later time: ``put(due, item)``, ``due(now)`` pops those due."""

    def __init__(self):
        self.items = []

    def put(self, due, item):
        """Queue ``item`` for ``due`` [s]."""
        self.items.append((due, item))

    def next_due(self):
        """Earliest due time, or ``None``."""
        return min((d for d, _ in self.items), default=None)

    def due(self, now):
        """Pop the items due at ``now``, in the order they were queued."""
        if not self.items:
            return []
        ready = [it for d, it in self.items if d <= now]
        if ready:
            self.items = [(d, it) for d, it in self.items if d > now]
        return ready


def is_enabling_command(data):
    """Whether ``data`` looks like a command packet with the ENABLE flag (no CRC check)."""
    return len(data) == protocol.COMMAND_SIZE and data[:4] == protocol.MAGIC and \
        data[6] == protocol.TYPE_COMMAND and bool(data[7] & protocol.FLAG_ENABLE)


class FaultProxy:
    """A UDP relay between the bridge (host) and a unit that injects network faults.

    The host sends its commands to the proxy's address; the proxy forwards them to ``unit`` and
    relays the unit's sensor packets back to the host it last heard from. Faults act per
    direction (see the module docstring); times count from the first command packet with the
    ENABLE flag that passes through.

    :param listen: ``(host, port)`` the bridge talks to (port 0: any; see :attr:`address`).
    :param unit: ``(host, port)`` of the unit.
    :param faults: :class:`Fault` s (network kinds only).
    :param seed: seed of the random faults.
    """

    def __init__(self, listen, unit, faults=(), seed=0):
        for f in faults:
            if f.kind not in NETWORK_KINDS:
                raise FaultSpecError(f'the proxy injects network faults only, not {f.kind}')
        self.net = NetworkFaults(faults, seed)
        self.unit = unit
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(listen)
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.bind((listen[0], 0))
        self.front.setblocking(False)
        self.back.setblocking(False)
        self.address = self.front.getsockname()
        self.host = None
        self.enabled_at = None
        self.queue = DelayQueue()
        self.counts = {'up': 0, 'down': 0}

    def close(self):
        """Close both sockets."""
        self.front.close()
        self.back.close()

    def elapsed(self, now):
        """Seconds since the first enabling command (``None`` before it)."""
        return None if self.enabled_at is None else now - self.enabled_at

    def inject(self, faults, now=None):
        """Add network faults at run time, their START counted from ``now``."""
        import dataclasses
        now = time.monotonic() if now is None else now
        for f in faults:
            if f.kind not in NETWORK_KINDS:
                raise FaultSpecError(f'the proxy injects network faults only, not {f.kind}')
        if self.enabled_at is None:
            self.enabled_at = now
        base = now - self.enabled_at
        self.net.faults += [dataclasses.replace(f, start_s=base + f.start_s) for f in faults]

    def poll(self, timeout_s=0.001):
        """Relay what arrives within ``timeout_s``; returns the number of packets read."""
        now = time.monotonic()
        wait = timeout_s
        nxt = self.queue.next_due()
        if nxt is not None:
            wait = max(0.0, min(wait, nxt - now))
        ready, _, _ = select.select([self.front, self.back], [], [], wait)
        n = 0
        for sock in ready:
            while True:
                try:
                    data, addr = sock.recvfrom(2048)
                except OSError:      # BlockingIOError: drained
                    break
                n += 1
                now = time.monotonic()
                if sock is self.front:
                    self.host = addr
                    self.counts['down'] += 1
                    if self.enabled_at is None and is_enabling_command(data):
                        self.enabled_at = now
                    direction, out, dest = 'down', self.back, self.unit
                else:
                    self.counts['up'] += 1
                    direction, out, dest = 'up', self.front, self.host
                if dest is None:
                    continue
                for due, pkt in self.net.route(data, direction, now, self.elapsed(now)):
                    self.queue.put(due, (out, pkt, dest))
        for out, pkt, dest in self.queue.due(time.monotonic()):
            try:
                out.sendto(pkt, dest)
            except OSError:
                pass
        return n

    def run(self, stop, on_idle=None):
        """Relay until ``stop()`` is true (``on_idle()`` about every 10 ms)."""
        last = time.monotonic()
        while not stop():
            self.poll(0.001)
            if on_idle is not None and time.monotonic() - last >= 0.01:
                last = time.monotonic()
                on_idle()


class LineReader:
    """Complete lines of a file descriptor (stdin), read without blocking."""

    def __init__(self, fd):
        import os
        self.fd = fd
        self.buf = b''
        self.closed = False         # end of file: the writer went away
        os.set_blocking(fd, False)

    def lines(self):
        """The complete lines that arrived (decoded, stripped); ``[]`` if none."""
        import os
        try:
            chunk = os.read(self.fd, 4096)
        except (BlockingIOError, InterruptedError):
            return []
        except OSError:
            return []
        if not chunk:
            self.closed = True
            return []
        self.buf += chunk
        *done, self.buf = self.buf.split(b'\n')
        return [ln.decode(errors='replace').strip() for ln in done if ln.strip()]
