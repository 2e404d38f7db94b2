# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The valve I/O protocol: fixed-size binary UDP packets between the bridge and the unit.

``msg_docs/valve_io_protocol.md`` documents every byte; this module is its one implementation,
on both sides (the bridge host and the virtual rig). Two packets, little-endian throughout:

* **command** (host -> unit, :data:`COMMAND_SIZE` = 64 bytes): magic, version, type, flags
  (enable, e-stop, reset), host session, sequence number, host time, six spool commands as Q15
  integers (``round(u * 32767)``: a non-finite or out-of-range command cannot be encoded), CRC-32;
* **sensor** (unit -> host, :data:`SENSOR_SIZE` = 128 bytes): magic, version, type, device
  session, sequence number, device time, the echo of the last command applied (its sequence,
  session and host time: the round trip without book-keeping), status and fault bits, six leg
  lengths [m], six blind-end pressures [Pa] and the supply pressure [Pa] as float32 (NaN: a
  failed channel), the unit's counters (rejected, lost, held), CRC-32.

CRC-32 is the one of zlib / Ethernet (CRC-32/ISO-HDLC: polynomial 0x04C11DB7 reflected, initial
value and final XOR 0xFFFFFFFF; ``crc32(b'123456789') == 0xCBF43926``) over every byte before the
CRC field, stored little-endian in the last four bytes.

Sequence numbers are u32 and wrap; "newer" is serial-number arithmetic (RFC 1982): ``b`` is
newer than ``a`` when ``0 < (b - a) mod 2^32 < 2^31``. A receiver applies only newer packets of
the session it tracks (:class:`SequenceTracker`): an older or repeated one is dropped and counted,
a gap is accepted (the newest packet wins) and counted as lost, and a new session (the peer
restarted) resets the tracking.
"""

import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

#: First four bytes of every packet.
MAGIC = b'SWPL'
#: Protocol version of this implementation: a receiver accepts the same major version only.
VERSION_MAJOR = 1
VERSION_MINOR = 0
#: Packet types (byte 6).
TYPE_COMMAND = 1
TYPE_SENSOR = 2

#: Command flags (byte 7 of a command).
FLAG_ENABLE = 0x01       # valves follow the spool commands (else spools at null)
FLAG_ESTOP = 0x02        # emergency stop: spools at null, latched in the unit until RESET
FLAG_RESET = 0x04        # clear the unit's latched e-stop and watchdog (honoured without ENABLE)

#: Status bits (bytes 40-41 of a sensor packet).
ST_ENABLED = 0x0001      # the valves follow the commands
ST_ESTOP = 0x0002        # e-stop latched
ST_WATCHDOG = 0x0004     # watchdog tripped (no valid command in time), latched until RESET
ST_SUPPLY_LOW = 0x0008   # supply pressure below the unit's threshold
ST_SENSOR_FAULT = 0x0010  # at least one fault bit set
ST_SIMULATED = 0x0020    # the unit is a virtual rig
STATUS_NAMES = {ST_ENABLED: 'enabled', ST_ESTOP: 'e-stop', ST_WATCHDOG: 'watchdog',
                ST_SUPPLY_LOW: 'supply low', ST_SENSOR_FAULT: 'sensor fault',
                ST_SIMULATED: 'simulated'}


def fault_length(leg):
    """Fault bit of the length sensor of leg ``leg`` (0..5 = A..F)."""
    return 1 << leg


def fault_pressure(leg):
    """Fault bit of the blind-end pressure sensor of leg ``leg`` (0..5 = A..F)."""
    return 1 << (6 + leg)


#: Fault bit of the supply pressure sensor.
FAULT_SUPPLY = 1 << 12

#: Full scale of a Q15 spool command: ``u = q / SPOOL_SCALE``; -32768 is invalid.
SPOOL_SCALE = 32767

# layouts (struct, little-endian, no padding)
_COMMAND = struct.Struct('<4sBBBBIIQ6h24x')
_SENSOR = struct.Struct('<4sBBBBIIQIIQHH6f6ffIII16x')
_CRC = struct.Struct('<I')
#: Packet sizes [bytes], CRC included.
COMMAND_SIZE = _COMMAND.size + _CRC.size
SENSOR_SIZE = _SENSOR.size + _CRC.size
assert COMMAND_SIZE == 64 and SENSOR_SIZE == 128
#: Largest u32.
U32 = 2 ** 32


class PacketError(ValueError):
    """A packet that must be dropped; ``reason`` is its counter's key.

    Reasons: ``'size'``, ``'magic'``, ``'version'``, ``'type'``, ``'crc'``, ``'value'``.
    """

    def __init__(self, message, reason):
        super().__init__(message)
        self.reason = reason


def crc32(data):
    """CRC-32/ISO-HDLC of ``data`` (the zlib / Ethernet CRC) as an unsigned int."""
    return zlib.crc32(data) & 0xFFFFFFFF


@dataclass
class Command:
    """A command packet (host -> unit).

    :param spool: six normalised spool commands in [-1, 1] (legs A..F); on the wire Q15.
    :param flags: :data:`FLAG_ENABLE`, :data:`FLAG_ESTOP`, :data:`FLAG_RESET` or'ed.
    :param session: the host's session number (u32, chosen at random when the host starts).
    :param seq: sequence number (u32), one more per packet sent.
    :param host_time_ns: the host's monotonic time when sent [ns] (u64), echoed by the unit.
    """

    spool: np.ndarray
    flags: int = 0
    session: int = 0
    seq: int = 0
    host_time_ns: int = 0

    @property
    def enable(self):
        """The ENABLE flag."""
        return bool(self.flags & FLAG_ENABLE)

    @property
    def estop(self):
        """The ESTOP flag."""
        return bool(self.flags & FLAG_ESTOP)

    @property
    def reset(self):
        """The RESET flag."""
        return bool(self.flags & FLAG_RESET)


@dataclass
class Sensor:
    """A sensor packet (unit -> host). Lengths [m], pressures [Pa]; NaN: a failed channel.

    :param lengths: (6,) leg lengths, legs A..F, as the unit measured them (uncalibrated; a
        tuple of floats when unpacked, any sequence when packed).
    :param pressures: (6,) blind-end pressures.
    :param supply: supply pressure.
    :param status: ``ST_*`` bits; :param faults: per-channel fault bits.
    :param echo_seq, echo_session, echo_host_time_ns: the last valid command the unit applied
        (0 before any).
    :param rx_rejected: command packets the unit dropped as malformed or old (u32, wraps).
    :param rx_lost: command packets the unit never received (gaps in the sequence).
    :param held_ticks: the unit's control ticks that found no new command while enabled.
    """

    lengths: np.ndarray
    pressures: np.ndarray
    supply: float
    session: int = 0
    seq: int = 0
    device_time_ns: int = 0
    echo_seq: int = 0
    echo_session: int = 0
    echo_host_time_ns: int = 0
    status: int = 0
    faults: int = 0
    rx_rejected: int = 0
    rx_lost: int = 0
    held_ticks: int = 0

    def status_names(self):
        """Names of the status bits set, in bit order."""
        return [name for bit, name in STATUS_NAMES.items() if self.status & bit]


def encode_spool(u):
    """Q15 integers (6,) of spool commands ``u`` (6,) in [-1, 1].

    :raises PacketError: (reason ``'value'``) for a wrong shape, a non-finite value or one
        outside [-1, 1]: such a command is never sent.
    """
    values = np.asarray(u, dtype=np.float64).reshape(-1).tolist()
    # plain floats: a comparison chain is false for NaN, so NaN and +/-inf are refused too
    if len(values) != 6 or not all(-1.0 <= v <= 1.0 for v in values):
        raise PacketError(f'spool commands must be 6 finite values in [-1, 1], got '
                          f'{np.array2string(np.atleast_1d(u), precision=4)}', 'value')
    return [round(v * SPOOL_SCALE) for v in values]


def decode_spool(q):
    """Spool commands (6,) in [-1, 1] of Q15 integers; -32768 is invalid (``'value'``)."""
    q = np.asarray(q, dtype=np.int64)
    if np.any(q < -SPOOL_SCALE):
        raise PacketError(f'spool value {int(q.min())} is not a valid Q15 command', 'value')
    return q / float(SPOOL_SCALE)


def _seal(body):
    return body + _CRC.pack(crc32(body))


def _check(data, size, kind, ptype):
    if len(data) != size:
        raise PacketError(f'{kind} packet of {len(data)} bytes (expected {size})', 'size')
    if data[:4] != MAGIC:
        raise PacketError(f'{kind} packet with magic {bytes(data[:4])!r}', 'magic')
    if data[4] != VERSION_MAJOR:
        raise PacketError(f'{kind} packet of protocol version {data[4]}.{data[5]} (this side '
                          f'speaks {VERSION_MAJOR}.x)', 'version')
    if data[6] != ptype:
        raise PacketError(f'packet of type {data[6]} where a {kind} packet ({ptype}) was '
                          'expected', 'type')
    (crc,) = _CRC.unpack_from(data, size - 4)
    if crc != crc32(data[:size - 4]):
        raise PacketError(f'{kind} packet with a bad CRC', 'crc')


def pack_command(cmd):
    """The 64 bytes of a :class:`Command` (raises :class:`PacketError` on a bad spool value)."""
    q = encode_spool(cmd.spool)
    body = _COMMAND.pack(MAGIC, VERSION_MAJOR, VERSION_MINOR, TYPE_COMMAND, cmd.flags & 0xFF,
                         cmd.session % U32, cmd.seq % U32, cmd.host_time_ns % 2 ** 64, *q)
    return _seal(body)


def unpack_command(data):
    """The :class:`Command` of 64 bytes, or :class:`PacketError` naming why it is dropped."""
    _check(data, COMMAND_SIZE, 'command', TYPE_COMMAND)
    f = _COMMAND.unpack_from(data)
    return Command(decode_spool(f[8:14]), f[4], f[5], f[6], f[7])


def pack_sensor(s):
    """The 128 bytes of a :class:`Sensor`."""
    lengths = np.asarray(s.lengths, dtype=np.float64)
    pressures = np.asarray(s.pressures, dtype=np.float64)
    body = _SENSOR.pack(MAGIC, VERSION_MAJOR, VERSION_MINOR, TYPE_SENSOR, 0,
                        s.session % U32, s.seq % U32, s.device_time_ns % 2 ** 64,
                        s.echo_seq % U32, s.echo_session % U32, s.echo_host_time_ns % 2 ** 64,
                        s.status & 0xFFFF, s.faults & 0xFFFF, *lengths.tolist(),
                        *pressures.tolist(), float(s.supply), s.rx_rejected % U32,
                        s.rx_lost % U32, s.held_ticks % U32)
    return _seal(body)


def unpack_sensor(data):
    """The :class:`Sensor` of 128 bytes, or :class:`PacketError` naming why it is dropped."""
    _check(data, SENSOR_SIZE, 'sensor', TYPE_SENSOR)
    f = _SENSOR.unpack_from(data)
    return Sensor(lengths=f[13:19], pressures=f[19:25], supply=f[25],
                  session=f[5], seq=f[6], device_time_ns=f[7], echo_seq=f[8],
                  echo_session=f[9], echo_host_time_ns=f[10], status=f[11], faults=f[12],
                  rx_rejected=f[26], rx_lost=f[27], held_ticks=f[28])


def seq_delta(new, old):
    """``(new - old) mod 2^32`` as a signed difference in ``[-2^31, 2^31)``."""
    d = (new - old) % U32
    return d - U32 if d >= 2 ** 31 else d


@dataclass
class SequenceTracker:
    """The receiver's sequence check of one peer (see the module docstring).

    :meth:`accept` returns one of ``'first'`` (the first packet), ``'new'``, ``'session'`` (a
    new peer session: the peer restarted; tracking restarts with it), ``'duplicate'`` or
    ``'old'`` (drop these). :attr:`lost` counts the packets a gap skipped.
    """

    session: int = None
    last: int = None
    lost: int = 0
    counts: dict = field(default_factory=dict)

    def accept(self, session, seq):
        """Classify packet ``seq`` of ``session``; a ``'new'``/``'first'``/``'session'`` one is
        taken as the latest.
        """
        if self.session is None:
            verdict = 'first'
        elif session != self.session:
            verdict = 'session'
        else:
            d = seq_delta(seq, self.last)
            if d == 0:
                verdict = 'duplicate'
            elif d < 0:
                verdict = 'old'
            else:
                verdict = 'new'
                self.lost += d - 1
        self.counts[verdict] = self.counts.get(verdict, 0) + 1
        if verdict in ('first', 'session', 'new'):
            self.session, self.last = session, seq
        return verdict
