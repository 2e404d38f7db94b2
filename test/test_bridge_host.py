# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The bridge's ROS-free parts: the rig's device logic ticked by hand, the host's limits and
calibration, the sensor model, against a real rig process where it runs on its own clock.
"""

import math
import re
import socket
import subprocess
import sys

import numpy as np
import pytest

from stewart_platform.errors import InputError
from stewart_platform.kinematics import leg_lengths
from stewart_platform.preset import load_preset
from stewart_sim.bridge import protocol as P
from stewart_sim.bridge.faults import FaultSpecError, parse_fault
from stewart_sim.bridge.host import BridgeHost, BridgeSettings, quintic
from stewart_sim.bridge.rig import Channel, RigConfig, VirtualRig

pytestmark = pytest.mark.model

PLATFORM = load_preset()
HOME_L = leg_lengths(PLATFORM.geometry, PLATFORM.geometry.home_pose)


@pytest.fixture
def rig():
    r = VirtualRig(PLATFORM, RigConfig(watchdog_s=0.05, length_noise_m=0.0,
                                       pressure_noise_pa=0.0))
    host = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    host.bind(('127.0.0.1', 0))
    host.settimeout(1.0)
    yield r, host
    r.close()
    host.close()


def _send(host, rig, u, flags, seq, session=7):
    host.sendto(P.pack_command(P.Command(np.asarray(u, float), flags, session, seq, seq)),
                rig.address)


def _recv(host):
    return P.unpack_sensor(host.recv(2048))


def test_rig_enable_watchdog_estop_reset_ticked_by_hand(rig):
    r, host = rig
    t = 100.0
    _send(host, r, np.full(6, 0.5), P.FLAG_ENABLE, 1)
    r.tick(t)
    s = _recv(host)
    assert s.status & P.ST_ENABLED and s.echo_seq == 1 and s.status & P.ST_SIMULATED
    # the DAC of valve.dac_bits = 12: 2047 steps per side
    assert r.u[0] == round(0.5 * 2047) / 2047
    # no command for longer than the watchdog: spools to null, latched
    r.tick(t + 0.03)
    assert r.enabled and r.counts['held_ticks'] == 1
    r.tick(t + 0.06)
    s = _recv(host), _recv(host)
    assert not r.enabled and r.watchdog and np.all(r.u == 0.0)
    assert s[1].status & P.ST_WATCHDOG and not s[1].status & P.ST_ENABLED
    _send(host, r, np.full(6, 0.5), P.FLAG_ENABLE, 2)
    r.tick(t + 0.061)
    assert not r.enabled                                  # latched until RESET
    # RESET and ENABLE in the same period: RESET clears, the newest (ENABLE) enables
    _send(host, r, np.zeros(6), P.FLAG_RESET | P.FLAG_ENABLE, 3)
    _send(host, r, np.full(6, 0.25), P.FLAG_ENABLE, 4)
    r.tick(t + 0.062)
    assert r.enabled and not r.watchdog and r.u[0] == round(0.25 * 2047) / 2047
    # ESTOP latches; an old packet (seq 2) is dropped and counted
    _send(host, r, np.full(6, 0.25), P.FLAG_ENABLE | P.FLAG_ESTOP, 5)
    _send(host, r, np.full(6, 0.25), P.FLAG_ENABLE, 2)
    r.tick(t + 0.063)
    assert r.estop and not r.enabled and r.reject_reasons == {'old': 1}
    # malformed packets are dropped and counted by reason
    host.sendto(b'\0' * 64, r.address)
    data = bytearray(P.pack_command(P.Command(np.zeros(6), P.FLAG_ENABLE, 7, 6, 6)))
    data[30] ^= 1
    host.sendto(bytes(data), r.address)
    r.tick(t + 0.064)
    assert r.reject_reasons == {'old': 1, 'magic': 1, 'crc': 1} and r.estop


def test_rig_faults_change_what_it_sends(rig):
    r, host = rig
    _send(host, r, np.zeros(6), 0, 1)
    r.tick(10.0)
    ref = _recv(host)
    r.inject([parse_fault('nan=l-B'), parse_fault('range=p-C'), parse_fault('supply=0.2')],
             now=10.0)
    r.tick(10.001)
    r.tick(10.1)                                          # the supply ramp (50 ms) is done
    _recv(host)
    s = _recv(host)
    assert math.isnan(s.lengths[1]) and s.faults == P.fault_length(1) | 0
    assert s.status & P.ST_SENSOR_FAULT and s.status & P.ST_SUPPLY_LOW
    assert s.pressures[2] < 0.0 and abs(s.supply - 0.2 * ref.supply) < 1e4
    with pytest.raises(FaultSpecError, match='channel'):
        parse_fault('nan=l-G')
    with pytest.raises(FaultSpecError, match='probability'):
        parse_fault('loss=2')


def test_sensor_channel_quantises_saturates_and_offsets():
    ch = Channel(bits=4, low=0.0, high=15.0, noise=0.0, offset=0.2)
    rng = np.random.default_rng(0)
    np.testing.assert_array_equal(ch.measure([0.0, 3.4, 7.6, 20.0, -5.0], rng),
                                  [0.0, 4.0, 8.0, 15.0, 0.0])
    noisy = Channel(bits=20, low=0.0, high=1.0, noise=1e-3)
    readings = noisy.measure(np.full(20000, 0.5), rng)
    assert abs(readings.std() - 1e-3) < 5e-5 and abs(readings.mean() - 0.5) < 5e-5


def _host(**settings):
    dev = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dev.bind(('127.0.0.1', 0))
    h = BridgeHost(PLATFORM, BridgeSettings(unit=dev.getsockname(), **settings))
    return h, dev


def test_host_limits_every_enabled_command():
    h, dev = _host(slew_per_s=100.0, stroke_margin_m=0.02)
    try:
        h.y = np.column_stack([HOME_L, np.zeros(6), np.full(6, 3.5e6)])
        h.u_sent = np.zeros(6)
        u = h._limit(np.array([1.0, -1.0, math.nan, math.inf, 0.05, 0.0]))
        np.testing.assert_allclose(u, [0.1, -0.1, 0.0, 0.0, 0.05, 0.0])    # 100/s * 1 ms
        assert h.counts['slew limited'] == 1
        # near the top of the stroke a command that extends is set to 0, one that retracts
        # passes
        h.y[0, 0] = PLATFORM.geometry.l_max - 0.01
        h.y[1, 0] = PLATFORM.geometry.l_min + 0.01
        h.u_sent = np.array([0.05, -0.05, 0.0, 0.0, 0.0, 0.0])
        u = h._limit(np.array([0.05, -0.05, 0.0, 0.0, 0.0, 0.0]))
        assert u[0] == 0.0 and u[1] == 0.0 and h.counts['soft limit'] == 1
        u = h._limit(np.array([-0.05, 0.05, 0.0, 0.0, 0.0, 0.0]))
        assert u[0] == -0.05 and u[1] == 0.05
    finally:
        dev.close()


def test_host_settings_name_the_field_and_its_range():
    for field, value in (('sensor_timeout_s', 0.0), ('slew_per_s', -1.0),
                         ('engage_speed_mps', math.nan), ('handover', 'soon')):
        with pytest.raises(InputError, match=field):
            BridgeSettings(unit=('127.0.0.1', 5600), **{field: value}).check(PLATFORM)
    with pytest.raises(InputError, match='port'):
        BridgeSettings(unit=('127.0.0.1', 0)).check(PLATFORM)


def test_quintic_ramp():
    assert quintic(-1.0) == 0.0 and quintic(0.0) == 0.0 and quintic(1.0) == 1.0
    assert quintic(0.5) == 0.5 and quintic(2.0) == 1.0
    h = 1e-6
    assert abs((quintic(0.5 + h) - quintic(0.5 - h)) / (2 * h) - 1.875) < 1e-6   # peak slope


def test_calibration_from_the_preset_removes_the_rigs_sensor_offsets():
    """A rig process whose sensors read 10 mm long and 0.2 MPa high; the preset's calibration
    gives the true values back.
    """
    offsets_l = [0.01, 0.012, 0.008, 0.01, 0.011, 0.009]
    offsets_p = [2e5] * 6
    proc = subprocess.Popen(
        [sys.executable, '-m', 'stewart_platform.app.cli', 'rig', '--port', '0',
         '--length-noise', '0', '--pressure-noise', '0', '--length-offset',
         *map(str, offsets_l), '--pressure-offset', *map(str, offsets_p)],
        stdout=subprocess.PIPE, text=True)
    try:
        port = int(re.search(r':(\d+) ', proc.stdout.readline()).group(1))
        true = leg_lengths(PLATFORM.geometry, PLATFORM.geometry.home_pose +
                           np.array([0, 0, -0.1, 0, 0, 0]))
        raw_host = BridgeHost(PLATFORM, BridgeSettings(unit=('127.0.0.1', port)))
        cal = PLATFORM.replace(calibration__length_offset_m=tuple(-v for v in offsets_l),
                               calibration__pressure_offset_pa=tuple(-v for v in offsets_p))
        cal_host = BridgeHost(cal, BridgeSettings(unit=('127.0.0.1', port)))
        raw_host.configure()
        y_raw = raw_host.y.copy()
        raw_host.close()
        cal_host.configure()
        y_cal = cal_host.y.copy()
        cal_host.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)
    lsb = 0.62 / (2 ** 20 - 1)
    # The rig's platform creeps (about 0.2 mm/s at rest, the same on every leg in heave) for as
    # long as a loaded machine takes to start it: compare the two reads with each other (a few
    # tenths of a second apart), and the calibrated one with the rest pose up to that creep.
    np.testing.assert_allclose(y_raw[:, 0] - y_cal[:, 0], offsets_l, atol=2e-4)
    creep = y_cal[:, 0] - true
    assert np.ptp(creep) < 2e-4 + 2 * lsb, creep
    assert np.all(np.abs(creep) < 5e-3), creep
    assert np.all(np.abs(y_cal[:, 2] - (y_raw[:, 2] - 2e5)) < 2e3)


def test_round_trips_and_unit_status_are_tracked_again_after_a_reconfigure():
    """Cleanup + configure opens a new link whose commands count from 1 again: the host must
    take their echoes (the round trip, and whether the unit has answered a RESET, which gates
    its e-stop / watchdog / supply-low bits) at once, not only once the new sequence numbers
    pass those of the previous link. The unit is played here over a real UDP socket: one
    sensor packet per millisecond, echoing the newest command.
    """
    import threading
    import time
    dev = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    dev.bind(('127.0.0.1', 0))
    dev.settimeout(0.05)
    stop = threading.Event()
    y = np.column_stack([HOME_L, np.zeros(6), np.full(6, 3.5e6)])

    def unit():
        seq, peer, last = 0, None, None
        while not stop.is_set():
            try:
                data, peer = dev.recvfrom(2048)
                last = P.unpack_command(data)
            except (TimeoutError, socket.timeout):
                pass
            if peer is None:
                continue
            seq += 1
            dev.sendto(P.pack_sensor(P.Sensor(
                y[:, 0], y[:, 2], PLATFORM.actuator.supply_pressure, session=5, seq=seq,
                device_time_ns=seq * 1_000_000, echo_seq=last.seq, echo_session=last.session,
                echo_host_time_ns=last.host_time_ns, status=P.ST_SIMULATED)), peer)
            time.sleep(0.001)

    thread = threading.Thread(target=unit, daemon=True)
    thread.start()
    h = BridgeHost(PLATFORM, BridgeSettings(unit=dev.getsockname(), sensor_timeout_s=1.0))
    try:
        h.configure()
        end = time.monotonic() + 30.0
        while len(h.rtt_ns) < 1000 and time.monotonic() < end:
            time.sleep(0.01)
        assert len(h.rtt_ns) >= 1000
        h.close()
        h.configure()                                   # a new link: sequence from 1 again
        n = len(h.rtt_ns)
        end = time.monotonic() + 30.0
        while h.link.seq < 100 and time.monotonic() < end:
            time.sleep(0.01)
        sent = h.link.seq
        assert sent >= 100
        # the echoes of the new link are counted (about one per command; before the fix none
        # until its sequence passed the old link's 1000)
        assert len(h.rtt_ns) - n >= sent // 2, (len(h.rtt_ns) - n, sent)
        assert all(0 < v < 1e9 for v in h.rtt_ns[n:])
    finally:
        h.close()
        stop.set()
        thread.join(timeout=2.0)
        dev.close()
