# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The virtual rig: the device side of the valve I/O protocol, the nonlinear plant in real time.

``stewart rig --bind 127.0.0.1 --port N`` runs one :class:`VirtualRig` as a process of its own
(it could as well run on another machine). On its own clock, every control period ``T_s``
(:class:`stewart_platform.realtime.Ticker`, sleep-then-spin, ``SCHED_FIFO`` where permitted):

1. read every command packet that arrived (:mod:`~stewart_sim.bridge.protocol`): a malformed one
   (size, magic, version, type, CRC, a Q15 value of -32768) or an old / repeated sequence
   number is dropped and counted (``rx_rejected``); a gap is counted (``rx_lost``); the newest
   valid packet wins, and its sender becomes the peer the sensor packets go to;
2. decide the spool command: the newest packet's commands if the valves are enabled (ENABLE
   set, no latched e-stop, no latched watchdog), else null (spool command 0, the safe state);
   ESTOP latches the e-stop, RESET clears the latches (and never enables in the same packet);
   the watchdog trips when no valid command arrived for ``watchdog_s`` while enabled (spools to
   null, status bit set, latched until RESET); enabled ticks without a new command are counted
   (``held_ticks``; those whose previous tick was less than 0.9 ``T_s`` before, so that the host
   had less than that to answer the rig's own late packet, also as ``held_ticks_short``, to
   tell the rig's jitter from the host's); the command is quantised to the preset's D/A converter
   (``valve.dac_bits``);
3. measure (sensor models: gain, offset, Gaussian noise, quantisation to the converter's bits
   over its range, saturation at its ends; :class:`Channel`) and send the sensor packet of
   ``x(t_k)`` with the echo of the command applied;
4. integrate the plant (:class:`stewart_sim.plant.Plant`, exact legs) over ``[t_k, t_{k+1})``
   with that command. A command answering the sensor packet of tick ``k`` is thus applied from
   ``t_{k+1}``: one sample of delay, as ``control.delay_samples = 1`` emulates.

The rig starts at rest at the static equilibrium of ``rest_pose`` (default home lowered by
0.1 m), with the valves disabled; with the spools at null the platform creeps (with the
default preset's underlap every leg shortens by about 0.53 mm/s from the default rest pose: the
platform rises). Device time is ``k T_s`` (the plant's time).

Unit faults (``silence``, ``stuck``, ``nan``, ``range``, ``frozen``, ``supply``) and the network
faults of :mod:`~stewart_sim.bridge.faults` act here too (``faults=``).

Sensor models: ``stewart_platform/sensors.py`` (the preset's sensor fields) did not exist when
this was written; :class:`Channel` is the minimal model the rig needs, behind one interface
(``measure(true, rng)``), to be replaced by it.
"""

import math
import socket
import time
from dataclasses import dataclass, field

import numpy as np

from stewart_platform import hydraulics
from stewart_platform.errors import InputError
from stewart_platform.realtime import Ticker
from stewart_sim.bridge import protocol
from stewart_sim.bridge.faults import (
    UNIT_KINDS,
    DelayQueue,
    NetworkFaults,
    channel_index,
    is_enabling_command,
)

#: Default rest pose offset from home: 0.1 m lower (z down), the platform lowered for boarding.
REST_OFFSET = (0.0, 0.0, -0.1, 0.0, 0.0, 0.0)


@dataclass
class Channel:
    """A sensor channel: ``q(gain * true + offset + noise)`` with ``q`` a ``bits``-bit converter
    over ``[low, high]`` (saturating at its ends).

    :param bits: converter resolution; :param low, high: its range (SI units).
    :param noise: standard deviation of the Gaussian noise (SI units, before quantisation).
    :param offset: (n,) or scalar offset; :param gain: (n,) or scalar gain.
    """

    bits: int
    low: float
    high: float
    noise: float = 0.0
    offset: object = 0.0
    gain: object = 1.0

    @property
    def lsb(self):
        """One converter step (SI units)."""
        return (self.high - self.low) / (2 ** self.bits - 1)

    def measure(self, true, rng):
        """The reading(s) of ``true`` (SI units): quantised, saturated."""
        v = np.asarray(self.gain) * np.asarray(true, dtype=np.float64) + np.asarray(self.offset)
        if self.noise > 0.0:
            v = v + self.noise * rng.standard_normal(np.shape(v))
        codes = np.clip(np.rint((v - self.low) / self.lsb), 0, 2 ** self.bits - 1)
        return self.low + codes * self.lsb


@dataclass
class RigConfig:
    """Settings of a :class:`VirtualRig` (SI units).

    :param watchdog_s: no valid command for this long while enabled trips the watchdog.
    :param rest_offset: rest pose = home + this (6,) [m, rad].
    :param length_bits, pressure_bits: converter resolutions of the length and pressure
        sensors (lengths over the stroke +/- 10 mm, pressures over [0, 1.25 P_s]).
    :param length_noise_m, pressure_noise_pa: noise standard deviations.
    :param length_offset_m, pressure_offset_pa, supply_offset_pa: sensor offsets ((6,), (6,),
        scalar), what the preset's calibration removes.
    :param supply_low_fraction: supply reading below this x nominal sets ``ST_SUPPLY_LOW``.
    :param peer_timeout_s: stop sending to a peer not heard for this long.
    :param spin_s: length of the spin before each tick.
    :param seed: seed of the sensor noise and the random faults.
    :param faults: :class:`~stewart_sim.bridge.faults.Fault` s.
    """

    watchdog_s: float = 0.1
    rest_offset: tuple = REST_OFFSET
    length_bits: int = 20
    pressure_bits: int = 14
    length_noise_m: float = 1e-6
    pressure_noise_pa: float = 2e3
    length_offset_m: tuple = (0.0,) * 6
    pressure_offset_pa: tuple = (0.0,) * 6
    supply_offset_pa: float = 0.0
    supply_low_fraction: float = 0.7
    peer_timeout_s: float = 1.0
    spin_s: float = 1e-4
    seed: int = 0
    faults: list = field(default_factory=list)

    def check(self):
        """Raise :class:`InputError` naming the first bad setting."""
        checks = [('watchdog_s', self.watchdog_s, 1e-3, 10.0),
                  ('length_bits', self.length_bits, 8, 32),
                  ('pressure_bits', self.pressure_bits, 8, 32),
                  ('length_noise_m', self.length_noise_m, 0.0, 0.01),
                  ('pressure_noise_pa', self.pressure_noise_pa, 0.0, 1e6),
                  ('supply_low_fraction', self.supply_low_fraction, 0.0, 1.0),
                  ('peer_timeout_s', self.peer_timeout_s, 0.01, 3600.0),
                  ('spin_s', self.spin_s, 0.0, 1e-3)]
        for name, value, lo, hi in checks:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and
                    lo <= value <= hi):
                raise InputError(f'rig setting {name} = {value!r} is outside [{lo:g}, {hi:g}]')
        for name, value in (('length_offset_m', self.length_offset_m),
                            ('pressure_offset_pa', self.pressure_offset_pa)):
            v = np.asarray(value, dtype=np.float64)
            if v.shape != (6,) or not np.all(np.isfinite(v)):
                raise InputError(f'rig setting {name} must be 6 finite values, got {value!r}')


class VirtualRig:
    """The device side of the protocol around the nonlinear plant (see the module docstring).

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param config: :class:`RigConfig`.
    :param bind: ``(host, port)`` to listen on (port 0: any free one, see :attr:`address`).
    """

    def __init__(self, platform, config=None, bind=('127.0.0.1', 0)):
        from stewart_sim.plant import Plant
        self.platform = platform
        self.cfg = config or RigConfig()
        self.cfg.check()
        self.period_s = float(platform.control.sample_period)
        self.period_ns = int(round(self.period_s * 1e9))
        self.plant = Plant(platform, legs='exact')
        geo = platform.geometry
        self.rest_pose = np.asarray(geo.home_pose, dtype=np.float64) + \
            np.asarray(self.cfg.rest_offset, dtype=np.float64)
        self.x, _ = self.plant.equilibrium(self.rest_pose)
        self.supply_nominal = float(self.plant.params.hp[hydraulics.H_PS])
        act = platform.actuator
        c = self.cfg
        self.ch_length = Channel(c.length_bits, geo.l_min - 0.01, geo.l_max + 0.01,
                                 c.length_noise_m, np.asarray(c.length_offset_m, dtype=float))
        self.ch_pressure = Channel(c.pressure_bits, 0.0, 1.25 * act.supply_pressure,
                                   c.pressure_noise_pa,
                                   np.asarray(c.pressure_offset_pa, dtype=float))
        self.ch_supply = Channel(c.pressure_bits, 0.0, 1.25 * act.supply_pressure,
                                 c.pressure_noise_pa, float(c.supply_offset_pa))
        # a bipolar D/A converter of dac_bits: 2^(bits-1) - 1 steps per side
        self.dac_steps = 2 ** (int(act.dac_bits) - 1) - 1
        self.rng = np.random.default_rng(c.seed)
        self.unit_faults = [f for f in c.faults if f.kind in UNIT_KINDS]
        self.net = NetworkFaults(c.faults, c.seed + 1)
        self.out_queue = DelayQueue()
        self.in_queue = DelayQueue()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind)
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()
        self.session = int.from_bytes(np.random.default_rng().bytes(4), 'little') or 1
        self.tracker = protocol.SequenceTracker()
        # device state
        self.k = 0
        self.seq = 0
        self.peer = None
        self.peer_wall = -math.inf
        self.last_cmd = None            # the newest valid Command
        self.last_cmd_wall = -math.inf
        self.new_cmd = False
        self.estop = False
        self.watchdog = False
        self.enabled = False
        self.enabled_at = None          # wall time of the first enabling command (faults)
        self.u = np.zeros(6)            # spool command applied over the current period
        self.last_reading = None        # (lengths, pressures, supply) of the previous tick
        self.last_packet = None
        self.counts = {'rx': 0, 'rx_rejected': 0, 'rx_lost': 0, 'held_ticks': 0,
                       'held_ticks_short': 0, 'tx': 0, 'watchdog trips': 0, 'e-stops': 0,
                       'ticks': 0}
        self._prev_tick = -math.inf     # wall time of the previous tick (held_ticks_short)
        self.reject_reasons = {}
        self.tick_walls = []
        self.events = []                # (seconds since the fault epoch, text)
        self.on_event = None            # on_event(t, text): e.g. print a line
        self.on_idle = None             # called between ticks (e.g. read injected faults)
        # compile / load the kernels now, not on the first tick
        self.plant.step_zoh(self.x.copy(), np.zeros(6))

    # -- faults ------------------------------------------------------------------------------
    def _note(self, now, text):
        """An event of the unit (enable, disable and why), kept and passed to ``on_event``."""
        t = self.elapsed(now)
        self.events.append((t, text))
        del self.events[:-1000]
        if self.on_event is not None:
            self.on_event(t, text)

    def inject(self, faults, now=None):
        """Add faults at run time: their START counts from ``now`` (the fault epoch, the first
        enabling command, starts now if it has not yet).
        """
        import dataclasses
        now = time.monotonic() if now is None else now
        if self.enabled_at is None:
            self.enabled_at = now
        base = now - self.enabled_at
        shifted = [dataclasses.replace(f, start_s=base + f.start_s) for f in faults]
        self.unit_faults += [f for f in shifted if f.kind in UNIT_KINDS]
        self.net.faults += [f for f in shifted if f.kind not in UNIT_KINDS]
        self._note(now, 'injected ' + ', '.join(f.kind for f in faults))

    def elapsed(self, now):
        """Seconds since the first enabling command (``None`` before)."""
        return None if self.enabled_at is None else now - self.enabled_at

    def _active(self, kind, now):
        t = self.elapsed(now)
        return [f for f in self.unit_faults if f.kind == kind and f.active(t)]

    def _supply_fraction(self, now):
        frac = 1.0
        t = self.elapsed(now)
        for f in self.unit_faults:
            if f.kind == 'supply' and t is not None and t >= f.start_s:
                ramp = min(1.0, (t - f.start_s) / 0.05)
                if t < f.start_s + f.duration_s:
                    frac = min(frac, 1.0 - ramp * (1.0 - f.value))
        return frac

    # -- one tick ----------------------------------------------------------------------------
    def _receive(self, now):
        while True:
            try:
                data, addr = self.sock.recvfrom(2048)
            except OSError:             # BlockingIOError: drained
                break
            if self.enabled_at is None and is_enabling_command(data):
                self.enabled_at = now
            for due, pkt in self.net.route(data, 'down', now, self.elapsed(now)):
                self.in_queue.put(due, (pkt, addr))
        for data, addr in self.in_queue.due(now):
            self.counts['rx'] += 1
            try:
                cmd = protocol.unpack_command(data)
            except protocol.PacketError as exc:
                self._reject(exc.reason)
                continue
            verdict = self.tracker.accept(cmd.session, cmd.seq)
            if verdict in ('old', 'duplicate'):
                self._reject(verdict)
                continue
            self.counts['rx_lost'] = self.tracker.lost
            # the flags act on every valid packet, in sequence order; the spools follow the
            # newest only
            if cmd.estop:
                if not self.estop:
                    self.counts['e-stops'] += 1
                self.estop = True
            elif cmd.reset:
                self.estop = False
                self.watchdog = False
            self.last_cmd, self.last_cmd_wall, self.new_cmd = cmd, now, True
            self.peer, self.peer_wall = addr, now

    def _reject(self, reason):
        self.counts['rx_rejected'] += 1
        self.reject_reasons[reason] = self.reject_reasons.get(reason, 0) + 1

    def _decide(self, now):
        cmd = self.last_cmd
        enable = cmd is not None and cmd.enable and not cmd.reset and not self.estop and \
            not self.watchdog
        if enable and now - self.last_cmd_wall > self.cfg.watchdog_s:
            self.watchdog = True
            self.counts['watchdog trips'] += 1
            enable = False
        if enable:
            if not self.new_cmd and self.enabled:
                self.counts['held_ticks'] += 1
                if now - self._prev_tick < 0.9 * self.period_s:
                    self.counts['held_ticks_short'] += 1
            u = np.rint(np.clip(cmd.spool, -1.0, 1.0) * self.dac_steps) / self.dac_steps
        else:
            u = np.zeros(6)
        if enable != self.enabled:
            why = 'enabled' if enable else (
                'disabled: watchdog' if self.watchdog else 'disabled: e-stop' if self.estop
                else 'disabled: reset' if cmd is not None and cmd.reset else 'disabled')
            self._note(now, why)
        self.enabled = enable
        self.new_cmd = False
        self.u = u

    def _status(self, supply_reading):
        st = protocol.ST_SIMULATED
        if self.enabled:
            st |= protocol.ST_ENABLED
        if self.estop:
            st |= protocol.ST_ESTOP
        if self.watchdog:
            st |= protocol.ST_WATCHDOG
        if not supply_reading >= self.cfg.supply_low_fraction * self.supply_nominal:
            st |= protocol.ST_SUPPLY_LOW
        return st

    def _measure(self, now):
        y = self.plant.leg_state(self.x)
        lengths = self.ch_length.measure(y[:, 0], self.rng)
        pressures = self.ch_pressure.measure(y[:, 2], self.rng)
        supply = float(self.ch_supply.measure(self.plant.params.hp[hydraulics.H_PS], self.rng))
        faults = 0
        readings = {'l': lengths, 'p': pressures}
        for f in self._active('frozen', now):
            if self.last_reading is not None:
                kind, leg = channel_index(f.value)
                prev = dict(zip(('l', 'p', 'ps'), self.last_reading))
                if kind == 'ps':
                    supply = prev['ps']
                else:
                    readings[kind][leg] = prev[kind][leg]
        self.last_reading = (lengths.copy(), pressures.copy(), supply)
        for f in self._active('range', now):
            kind, leg = channel_index(f.value)
            if kind == 'ps':
                supply = -1e7
            elif kind == 'l':
                lengths[leg] = -1.0
            else:
                pressures[leg] = -1e7
        for f in self._active('nan', now):
            kind, leg = channel_index(f.value)
            if kind == 'ps':
                supply = math.nan
                faults |= protocol.FAULT_SUPPLY
            elif kind == 'l':
                lengths[leg] = math.nan
                faults |= protocol.fault_length(leg)
            else:
                pressures[leg] = math.nan
                faults |= protocol.fault_pressure(leg)
        return lengths, pressures, supply, faults

    def _send(self, now):
        if self.peer is None or now - self.peer_wall > self.cfg.peer_timeout_s:
            return
        if self._active('silence', now):
            return
        if self._active('stuck', now) and self.last_packet is not None:
            data = self.last_packet
        else:
            lengths, pressures, supply, faults = self._measure(now)
            status = self._status(supply)
            if faults:
                status |= protocol.ST_SENSOR_FAULT
            cmd = self.last_cmd
            self.seq = (self.seq + 1) % protocol.U32
            pkt = protocol.Sensor(
                lengths=lengths, pressures=pressures, supply=supply, session=self.session,
                seq=self.seq, device_time_ns=self.k * self.period_ns,
                echo_seq=cmd.seq if cmd else 0, echo_session=cmd.session if cmd else 0,
                echo_host_time_ns=cmd.host_time_ns if cmd else 0, status=status, faults=faults,
                rx_rejected=self.counts['rx_rejected'], rx_lost=self.counts['rx_lost'],
                held_ticks=self.counts['held_ticks'])
            data = protocol.pack_sensor(pkt)
            self.last_packet = data
        for due, pkt in self.net.route(data, 'up', now, self.elapsed(now)):
            self.out_queue.put(due, pkt)
        self._flush(now)

    def _flush(self, now):
        for pkt in self.out_queue.due(now):
            try:
                self.sock.sendto(pkt, self.peer)
                self.counts['tx'] += 1
            except OSError:
                pass

    def tick(self, now=None):
        """One control period at wall time ``now`` [s] (see the module docstring)."""
        now = time.monotonic() if now is None else now
        self._receive(now)
        self._decide(now)
        frac = self._supply_fraction(now)
        self.plant.params.hp[hydraulics.H_PS] = frac * self.supply_nominal
        self._send(now)
        self.plant.step_zoh(self.x, self.u)
        self._prev_tick = now
        self.k += 1
        self.counts['ticks'] += 1

    def idle(self, now):
        """Between ticks: apply what the delay faults made due (both directions)."""
        self._flush(now)

    # -- the loop ----------------------------------------------------------------------------
    def run(self, stop=lambda: False, duration_s=None):
        """Tick every ``T_s`` until ``stop()`` (or ``duration_s`` of wall time) [s]."""
        ticker = Ticker(self.period_s, self.cfg.spin_s)
        ticker.start()
        end = math.inf if duration_s is None else time.monotonic() + duration_s
        walls = self.tick_walls

        def nap(seconds):
            delayed = bool(self.out_queue.items or self.in_queue.items)
            time.sleep(min(seconds, 0.0002) if delayed else seconds)
            if delayed:
                self.idle(time.monotonic())

        idle_every = max(1, int(round(0.01 / self.period_s)))

        while not stop():
            now = ticker.wait(sleep=nap)
            if now >= end:
                break
            walls.append(now)
            self.tick(now)
            if self.on_idle is not None and self.k % idle_every == 0:
                self.on_idle()
        self.ticker = ticker
        return self.stats()

    def stats(self):
        """Counts and tick-period statistics of the run (SI units)."""
        out = dict(self.counts)
        out['reject reasons'] = dict(self.reject_reasons)
        out['network faults'] = dict(self.net.counts)
        out['estop'], out['watchdog'], out['enabled'] = self.estop, self.watchdog, self.enabled
        out['events'] = [(None if t is None else round(t, 6), text) for t, text in self.events]
        dt = np.diff(np.asarray(self.tick_walls))
        if dt.size:
            out.update({'period median [s]': float(np.median(dt)),
                        'period p99 [s]': float(np.percentile(dt, 99)),
                        'period max [s]': float(dt.max()),
                        'missed deadlines': int(np.count_nonzero(dt > 1.5 * self.period_s))})
        return out

    def close(self):
        """Close the socket."""
        self.sock.close()

    def true_pose(self):
        """The plant's pose (6,) [m, rad] (ground truth, for tests)."""
        from stewart_sim.plant import pose_of_state
        return pose_of_state(self.x)
