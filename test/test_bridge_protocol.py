# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The valve I/O protocol against msg_docs/valve_io_protocol.md, byte by byte (ROS-free).

The reference packets are assembled here by hand from the documented offsets (not with the
module's struct layouts), so a layout change that the page does not describe fails.
"""

import math
import struct
import zlib

import numpy as np
import pytest

from stewart_sim.bridge import protocol as P

pytestmark = pytest.mark.model


def _le(fmt, *values):
    return struct.pack('<' + fmt, *values)


def _reference_command(flags, session, seq, t_ns, q):
    """A command packet from the documented offsets, field by field."""
    body = (b'SWPL' + bytes([1, 0, 1, flags]) + _le('I', session) + _le('I', seq) +
            _le('Q', t_ns) + b''.join(_le('h', v) for v in q) + bytes(24))
    assert len(body) == 60
    return body + _le('I', zlib.crc32(body))


def test_crc32_is_the_zlib_ethernet_crc():
    assert P.crc32(b'123456789') == 0xCBF43926           # the CRC-32/ISO-HDLC check value
    assert P.crc32(b'') == 0


def test_command_packet_layout_byte_by_byte():
    u = np.array([1.0, -1.0, 0.5, 0.0, -0.25, 1.0 / 32767])
    cmd = P.Command(u, P.FLAG_ENABLE | P.FLAG_RESET, 0xDEADBEEF, 7, 123456789012345)
    data = P.pack_command(cmd)
    assert len(data) == P.COMMAND_SIZE == 64
    q = [32767, -32767, 16384, 0, -8192, 1]
    assert data == _reference_command(0x05, 0xDEADBEEF, 7, 123456789012345, q)
    assert data[:4] == b'SWPL' and data[4] == 1 and data[5] == 0 and data[6] == 1
    assert data[24:26] == b'\xff\x7f' and data[26:28] == b'\x01\x80'   # little-endian int16
    back = P.unpack_command(data)
    assert (back.flags, back.session, back.seq, back.host_time_ns) == \
        (0x05, 0xDEADBEEF, 7, 123456789012345)
    assert back.enable and back.reset and not back.estop
    np.testing.assert_array_equal(back.spool, np.array(q) / 32767.0)
    assert np.max(np.abs(back.spool - u)) <= 0.5 / 32767


def test_sensor_packet_layout_byte_by_byte():
    lengths = np.array([1.25, 1.26, 1.27, 1.28, 1.29, math.nan])
    pressures = np.array([3.5e6, 3.6e6, 3.7e6, 3.8e6, 3.9e6, 4.0e6])
    s = P.Sensor(lengths, pressures, 6.895e6, session=0x01020304, seq=2 ** 32 - 1,
                 device_time_ns=5_000_000_000, echo_seq=41, echo_session=0xDEADBEEF,
                 echo_host_time_ns=99, status=P.ST_ENABLED | P.ST_SIMULATED,
                 faults=P.fault_length(5), rx_rejected=3, rx_lost=4, held_ticks=5)
    data = P.pack_sensor(s)
    assert len(data) == P.SENSOR_SIZE == 128
    body = (b'SWPL' + bytes([1, 0, 2, 0]) + _le('I', 0x01020304) + _le('I', 2 ** 32 - 1) +
            _le('Q', 5_000_000_000) + _le('I', 41) + _le('I', 0xDEADBEEF) + _le('Q', 99) +
            _le('H', 0x0021) + _le('H', 0x0020) + _le('6f', *lengths) + _le('6f', *pressures) +
            _le('f', 6.895e6) + _le('III', 3, 4, 5) + bytes(16))
    assert len(body) == 124
    assert data == body + _le('I', zlib.crc32(body))
    back = P.unpack_sensor(data)
    assert back.seq == 2 ** 32 - 1 and back.echo_seq == 41 and back.held_ticks == 5
    assert back.status_names() == ['enabled', 'simulated']
    assert math.isnan(back.lengths[5]) and back.faults == 1 << 5
    np.testing.assert_allclose(back.pressures, pressures, rtol=1e-7)   # float32 on the wire
    assert back.supply == np.float32(6.895e6)


def _valid_command():
    return P.pack_command(P.Command(np.full(6, 0.1), P.FLAG_ENABLE, 1, 2, 3))


@pytest.mark.parametrize('mutate, reason', [
    (lambda d: d[:-1], 'size'),
    (lambda d: d + b'\0', 'size'),
    (lambda d: b'XWPL' + d[4:], 'magic'),
    (lambda d: d[:4] + bytes([2]) + d[5:], 'version'),
    (lambda d: d[:6] + bytes([2]) + d[7:], 'type'),
    (lambda d: d[:-4] + bytes(4), 'crc'),
])
def test_malformed_command_packets_are_dropped_with_their_reason(mutate, reason):
    with pytest.raises(P.PacketError) as exc:
        P.unpack_command(mutate(_valid_command()))
    assert exc.value.reason == reason


def test_every_single_bit_flip_is_caught():
    for data, unpack in ((_valid_command(), P.unpack_command),
                         (P.pack_sensor(P.Sensor(np.ones(6), np.ones(6), 1.0)), P.unpack_sensor)):
        for bit in range(8 * len(data)):
            b = bytearray(data)
            b[bit // 8] ^= 1 << (bit % 8)
            with pytest.raises(P.PacketError):
                unpack(bytes(b))


def test_a_minor_version_and_reserved_bytes_are_accepted():
    """Versioning: same major, any minor; reserved bytes are ignored."""
    q = [0] * 6
    body = bytearray(_reference_command(1, 1, 1, 1, q)[:60])
    body[5] = 7                                 # minor 7
    body[40] = 0xAA                             # a reserved byte
    data = bytes(body) + _le('I', zlib.crc32(bytes(body)))
    assert P.unpack_command(data).seq == 1


def test_invalid_q15_and_unsendable_commands():
    body = bytearray(_reference_command(1, 1, 1, 1, [-32768, 0, 0, 0, 0, 0])[:60])
    data = bytes(body) + _le('I', zlib.crc32(bytes(body)))
    with pytest.raises(P.PacketError) as exc:
        P.unpack_command(data)
    assert exc.value.reason == 'value'
    for bad in ([math.nan] + [0.0] * 5, [1.0001] + [0.0] * 5, [-math.inf] + [0.0] * 5,
                [0.0] * 5):
        with pytest.raises(P.PacketError, match='finite values in'):
            P.pack_command(P.Command(np.array(bad), P.FLAG_ENABLE))


def test_sequence_numbers_wrap_and_gaps_old_duplicates_sessions():
    t = P.SequenceTracker()
    assert t.accept(5, 2 ** 32 - 2) == 'first'
    assert t.accept(5, 2 ** 32 - 1) == 'new'
    assert t.accept(5, 0) == 'new'                 # wrap: 0 follows 2^32 - 1
    assert t.accept(5, 0) == 'duplicate'
    assert t.accept(5, 2 ** 32 - 1) == 'old'
    assert t.accept(5, 4) == 'new' and t.lost == 3  # 1, 2, 3 never came
    assert t.accept(5, 2) == 'old'                 # a late one is not applied
    assert t.accept(5, 4 + 2 ** 31) == 'old'       # half the circle away counts as older
    assert t.accept(6, 1) == 'session' and t.last == 1
    assert t.accept(6, 2) == 'new' and t.lost == 3
    assert P.seq_delta(0, 2 ** 32 - 1) == 1 and P.seq_delta(2 ** 32 - 1, 0) == -1
