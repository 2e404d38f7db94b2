# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The host side of the valve I/O bridge: link, calibration, limits, engage / park, safe state.

ROS-free; the plant node with ``backend:=bridge``
(:class:`stewart_sim.plant_node.BridgePlantNode`) is a thin lifecycle shell over
:class:`BridgeHost`. Threads: a receive thread (real time, ``SCHED_FIFO``
where permitted) handles every sensor packet as it arrives; the caller's threads call
:meth:`BridgeHost.configure`, :meth:`~BridgeHost.activate`, :meth:`~BridgeHost.deactivate`,
:meth:`~BridgeHost.estop`, :meth:`~BridgeHost.on_command` and :meth:`~BridgeHost.on_setpoint`.
One lock guards the state; a command packet is sent from whichever thread decides it.

States (:data:`STATES`):

``unconfigured``
    no socket.
``inactive``
    connected (configure = connect and read sensors only): the unit streams sensor packets, the
    host answers each with a keep-alive (valves disabled, spool 0).
``engaging``
    activate: RESET, then ENABLE with the host's own leg law (``pressure_feedback`` at the
    preset's gain) tracking a quintic ramp in pose space from the measured rest pose (forward
    kinematics of the calibrated lengths) to home, at most ``engage_speed_mps`` on any leg;
    done when the ramp has ended and every leg is within ``engage_tolerance_m`` of home.
``holding``
    at home on the host's law, waiting for the handover: the first external command while the
    latest ``leg_length_setpoint`` is fresh and within ``handover_tolerance_m`` of the measured
    lengths on every leg (a bumpless transfer; ``handover='immediate'``: the first command).
``active``
    the external commands (``valve_command``) go to the valves, through the limits, as they
    arrive; none for ``command_timeout_s`` gives the safe state.
``parking``
    deactivate from engaging / holding / active: the same ramp back to the rest pose (measured
    at configure), then ``inactive`` (valves disabled).
``safe``
    a fault: valves disabled (spool 0, no ENABLE) at once, latched with its reason until
    deactivate (then activate engages again from the measured pose).
``e-stop``
    :meth:`BridgeHost.estop`: ESTOP packets at once and from then on (the unit latches it);
    cleared by deactivate + activate (which sends RESET).

Faults that give the safe state from engaging / holding / active / parking: no valid sensor
packet for ``sensor_timeout_s`` (stale); a new unit session (the unit restarted); the unit
reporting e-stop, watchdog or supply low; a channel with a fault bit, a non-finite reading, a
length beyond the stroke by more than ``stroke_tolerance_m``, a pressure outside
[``pressure_min_pa``, ``pressure_max_pa``], a supply below ``supply_min_fraction`` x nominal, or
a channel whose reading has not changed for ``stuck_timeout_s`` (0: off; needs sensor noise of
about one converter step); an engage that does not settle.

Limits on every command sent with ENABLE: non-finite -> 0, clipped to [-1, 1], the spool-command
slew limit ``slew_per_s`` (per sensor period), and the stroke soft limits: within
``stroke_margin_m`` of an end a command that moves the leg further towards it is set to 0
(positive spool extends). Nothing outside [-1, 1] or non-finite can be encoded
(:func:`~stewart_sim.bridge.protocol.encode_spool` refuses it).

Calibration (preset ``calibration.*``): ``calibrated = gain * raw + offset`` per channel. The leg
velocity of ``leg_state`` is a first-order filtered (``velocity_filter_s``) backward difference of
the calibrated lengths over the unit's timestamps.
"""

import math
import socket
import threading
import time
from dataclasses import dataclass

import numpy as np

from stewart_platform.errors import InputError, StewartError
from stewart_platform.kinematics import forward_kinematics, leg_lengths
from stewart_sim.bridge import protocol

UNCONFIGURED, INACTIVE, ENGAGING, HOLDING, ACTIVE, PARKING, SAFE, ESTOP = (
    'unconfigured', 'inactive', 'engaging', 'holding', 'active', 'parking', 'safe', 'e-stop')
STATES = (UNCONFIGURED, INACTIVE, ENGAGING, HOLDING, ACTIVE, PARKING, SAFE, ESTOP)
#: States in which the host enables the valves.
ENABLED_STATES = (ENGAGING, HOLDING, ACTIVE, PARKING)
#: Channels in fault order: lengths A..F, pressures A..F, supply.
CHANNEL_NAMES = tuple(f'length {c}' for c in 'ABCDEF') + \
    tuple(f'pressure {c}' for c in 'ABCDEF') + ('supply',)
#: Peak speed of the quintic ramp s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, per unit of D / T.
QUINTIC_PEAK = 1.875


class BridgeError(StewartError, RuntimeError):
    """The bridge cannot do what was asked (one line naming why)."""


@dataclass
class BridgeSettings:
    """Settings of a :class:`BridgeHost` (SI units; see the module docstring).

    :param unit: ``(host, port)`` of the valve I/O unit.
    """

    unit: tuple = ('127.0.0.1', 0)
    sensor_timeout_s: float = 0.02
    connect_timeout_s: float = 2.0
    command_timeout_s: float = 0.05
    stroke_margin_m: float = 0.02
    stroke_tolerance_m: float = 0.005
    pressure_min_pa: float = 0.0
    pressure_max_pa: float = None
    supply_min_fraction: float = 0.8
    slew_per_s: float = 200.0
    engage_speed_mps: float = 0.05
    engage_min_s: float = 1.0
    engage_tolerance_m: float = 0.005
    settle_timeout_s: float = 2.0
    handover: str = 'setpoint'
    handover_tolerance_m: float = 0.005
    setpoint_timeout_s: float = 0.1
    stuck_timeout_s: float = 0.5
    velocity_filter_s: float = 0.005
    realtime_priority: int = 0
    realtime_cpus: tuple = ()

    RANGES = {'sensor_timeout_s': (1e-3, 10.0), 'connect_timeout_s': (0.01, 60.0),
              'command_timeout_s': (1e-3, 60.0), 'stroke_margin_m': (0.0, 0.2),
              'stroke_tolerance_m': (0.0, 0.1), 'supply_min_fraction': (0.0, 1.0),
              'slew_per_s': (1.0, 1e6), 'engage_speed_mps': (1e-3, 1.0),
              'engage_min_s': (0.0, 60.0), 'engage_tolerance_m': (1e-4, 0.1),
              'settle_timeout_s': (0.0, 60.0), 'handover_tolerance_m': (1e-4, 0.1),
              'setpoint_timeout_s': (1e-3, 10.0), 'stuck_timeout_s': (0.0, 60.0),
              'velocity_filter_s': (0.0, 1.0)}

    def check(self, platform):
        """Raise :class:`InputError` naming the first bad setting and its allowed range."""
        for name, (lo, hi) in self.RANGES.items():
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or \
                    not (math.isfinite(v) and lo <= v <= hi):
                raise InputError(f'bridge setting {name} = {v!r} is outside [{lo:g}, {hi:g}]')
        if self.handover not in ('setpoint', 'immediate'):
            raise InputError(f'bridge setting handover = {self.handover!r} is not one of '
                             'setpoint, immediate')
        host, port = self.unit
        if not isinstance(port, int) or not 1 <= port <= 65535:
            raise InputError(f'bridge unit port {port!r} is outside [1, 65535]')
        if not isinstance(host, str) or not host:
            raise InputError(f'bridge unit address {host!r} is not a host name or address')
        p_s = platform.actuator.supply_pressure
        if self.pressure_max_pa is None:
            self.pressure_max_pa = 1.1 * p_s
        if not self.pressure_min_pa < self.pressure_max_pa:
            raise InputError(f'bridge pressure limits [{self.pressure_min_pa:g}, '
                             f'{self.pressure_max_pa:g}] Pa are empty')


class Calibration:
    """``calibrated = gain * raw + offset`` per channel, from the preset's ``calibration.*``."""

    def __init__(self, platform):
        v = platform.values
        get = v.get
        self.length_gain = np.asarray(get('calibration.length_gain', (1.0,) * 6), float)
        self.length_offset = np.asarray(get('calibration.length_offset_m', (0.0,) * 6), float)
        self.pressure_gain = np.asarray(get('calibration.pressure_gain', (1.0,) * 6), float)
        self.pressure_offset = np.asarray(get('calibration.pressure_offset_pa', (0.0,) * 6),
                                          float)
        self.supply_gain = float(get('calibration.supply_gain', 1.0))
        self.supply_offset = float(get('calibration.supply_offset_pa', 0.0))

    def apply(self, lengths, pressures, supply):
        """Calibrated ``(lengths (6,) [m], pressures (6,) [Pa], supply [Pa])``."""
        return (self.length_gain * lengths + self.length_offset,
                self.pressure_gain * pressures + self.pressure_offset,
                self.supply_gain * supply + self.supply_offset)


def quintic(tau):
    """Minimum-jerk ramp ``s(tau)`` in [0, 1] for ``tau`` clipped to [0, 1]."""
    t = min(1.0, max(0.0, tau))
    return t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)


class Link:
    """The UDP link to the unit: session, sequence numbers, packing, validation, counts.

    The socket is connected to the unit: the kernel drops datagrams from any other sender.

    :param unit: ``(host, port)``.
    """

    def __init__(self, unit):
        try:
            infos = socket.getaddrinfo(unit[0], unit[1], socket.AF_INET, socket.SOCK_DGRAM)
        except socket.gaierror as exc:
            raise BridgeError(f'valve I/O unit address {unit[0]!r}: {exc.strerror}') from None
        self.unit = infos[0][4]
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.connect(self.unit)
        self.sock.setblocking(False)
        import select
        self._poll = select.poll()
        self._poll.register(self.sock, select.POLLIN)
        self.session = int.from_bytes(np.random.default_rng().bytes(4), 'little') or 1
        self.seq = 0
        self.tracker = protocol.SequenceTracker()
        self.lock = threading.Lock()
        self.counts = {'sent': 0, 'received': 0, 'refused': 0}
        self.rejects = {}
        self.last_sent = None       # (u, flags, host_time_ns) of the last packet

    def close(self):
        """Close the socket."""
        self.sock.close()

    def send(self, u, flags):
        """Send one command packet (``u`` (6,) in [-1, 1]); raises :class:`PacketError` on a
        value that must never be sent (nothing is sent then).
        """
        with self.lock:
            t_ns = time.monotonic_ns()
            data = protocol.pack_command(protocol.Command(u, flags, self.session,
                                                          self.seq + 1, t_ns))
            self.seq += 1
            try:
                self.sock.send(data)
            except ConnectionRefusedError:
                self.counts['refused'] += 1
            except OSError:             # BlockingIOError: a full send buffer, counted
                self.counts['send errors'] = self.counts.get('send errors', 0) + 1
            self.counts['sent'] += 1
            self.last_sent = (np.array(u, dtype=float), flags, t_ns)

    def receive(self, timeout_s):
        """Valid sensor packets that arrive within ``timeout_s``, as ``(Sensor, verdict, wall)``
        (verdict ``'first'``, ``'new'`` or ``'session'``); the rest is counted in
        :attr:`rejects` by reason (``size``, ``magic``, ``version``, ``type``, ``crc``,
        ``old``, ``duplicate``).
        """
        out = []
        if not self._poll.poll(max(0, int(timeout_s * 1e3 + 0.5))):
            return out
        recv, unpack, accept = self.sock.recv, protocol.unpack_sensor, self.tracker.accept
        while True:
            try:
                data = recv(2048)
            except BlockingIOError:
                break
            except ConnectionRefusedError:
                self.counts['refused'] += 1
                break
            except OSError:
                break
            wall = time.monotonic()
            self.counts['received'] += 1
            try:
                pkt = unpack(data)
            except protocol.PacketError as exc:
                self._reject(exc.reason)
                continue
            verdict = accept(pkt.session, pkt.seq)
            if verdict in ('old', 'duplicate'):
                self._reject(verdict)
            else:
                out.append((pkt, verdict, wall))
        return out

    def _reject(self, reason):
        self.rejects[reason] = self.rejects.get(reason, 0) + 1


@dataclass
class Sample:
    """One sensor packet as the host read it.

    :param leg_state: (6, 3) calibrated length [m], velocity [m/s], blind-end pressure [Pa].
    :param supply: calibrated supply pressure [Pa].
    :param stamp_ns: the unit's time of the sample [ns].
    :param wall: host monotonic time of its arrival [s].
    :param seq: the unit's sequence number.
    :param state: the host's state after handling it.
    """

    leg_state: np.ndarray
    supply: float
    stamp_ns: int
    wall: float
    seq: int
    state: str


class BridgeHost:
    """The host side of the bridge (see the module docstring).

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param settings: :class:`BridgeSettings`.
    :param on_sample: called with each :class:`Sample` from the receive thread (publish here).
    :param log: ``log(level, text)`` with level ``'info'``, ``'warn'`` or ``'error'``.
    :raises InputError: on a bad setting (named, with its range).
    """

    def __init__(self, platform, settings, on_sample=None, log=None):
        from stewart_control.laws import make_law
        settings.check(platform)
        self.platform = platform
        self.cfg = settings
        self.on_sample = on_sample
        self.log = log or (lambda level, text: None)
        self.period_s = float(platform.control.sample_period)
        self.cal = Calibration(platform)
        geo = platform.geometry
        self.l_min, self.l_max = geo.l_min, geo.l_max
        self.home_pose = np.asarray(geo.home_pose, dtype=np.float64)
        self.home_lengths = leg_lengths(geo, self.home_pose)
        self.supply_nominal = platform.actuator.supply_pressure
        self.law = make_law('pressure_feedback', platform)
        self.lock = threading.RLock()
        self.changed = threading.Condition(self.lock)
        self.link = None
        self.thread = None
        self.running = False
        self.state = UNCONFIGURED
        self.reason = ''
        self.counts = {'samples': 0, 'commands sent': 0, 'external commands': 0,
                       'ignored commands': 0, 'soft limit': 0, 'slew limited': 0,
                       'safe states': 0, 'e-stops': 0, 'unit sessions': 0, 'engages': 0,
                       'parks': 0}
        self.events = []                   # (wall, text) of the latest events
        self._channel_arrays()
        self._reset_reading()
        self.rest_pose = None
        self.ramp = None                   # (start pose, end pose, t0 device ns, T [s])
        self.setpoint = None
        self.setpoint_wall = -math.inf
        self.handover_wait = 'no valve_command yet'   # why the handover has not come
        self.command_wall = -math.inf
        self.u_sent = np.zeros(6)
        self.rtt_ns = []                   # round trips (command out -> its echo back)
        self._echo_seen = 0
        self._reset_seq = 0                # sequence of the last RESET packet sent
        self._echo_after_reset = True      # the unit has answered a command sent after it
        self.loss_window = []              # (wall, cumulative lost) for the loss rate
        self.rx_gap_max = 0.0              # longest gap between two turns of the receive loop

    def _channel_arrays(self):
        """Per-channel calibration and limits, 13 channels: lengths, pressures, supply."""
        c, cfg = self.cal, self.cfg
        self._gain = np.concatenate([c.length_gain, c.pressure_gain, [c.supply_gain]])
        self._offset = np.concatenate([c.length_offset, c.pressure_offset, [c.supply_offset]])
        tol = cfg.stroke_tolerance_m
        self._low = np.array([self.l_min - tol] * 6 + [cfg.pressure_min_pa] * 6 + [-np.inf])
        self._high = np.array([self.l_max + tol] * 6 + [cfg.pressure_max_pa] * 6 + [np.inf])
        self._bits = np.arange(13)
        self._stuck_ns = int(cfg.stuck_timeout_s * 1e9)
        self._raw = np.empty(13)

    def _reset_reading(self):
        self.y = None                      # (6, 3) calibrated
        self.supply = math.nan
        self.stamp_ns = None
        self.packet_wall = -math.inf
        self.unit_status = 0
        self.unit_faults = 0
        self.unit_counters = (0, 0, 0)
        self.faults = []                   # channel names at fault now
        self._raw_prev = None
        self._same_since = None

    # -- events and states -----------------------------------------------------------------
    def _event(self, level, text):
        self.events.append((time.monotonic(), text))
        del self.events[:-20]
        self.log(level, text)

    def _set_state(self, state, reason=''):
        if state != self.state:
            self.state = state
            if reason:
                self.reason = reason
            self.changed.notify_all()

    def go_safe(self, reason):
        """Valves disabled at once, latched (from the enabled states), for ``reason``."""
        with self.lock:
            self._go_safe(reason)

    def _go_safe(self, reason):
        """Valves disabled at once, latched (from the enabled states)."""
        if self.state not in ENABLED_STATES:
            return
        self.counts['safe states'] += 1
        self._set_state(SAFE, reason)
        self._send(np.zeros(6), 0)
        self._event('error', f'safe state: {reason}')

    # -- configure / activate / deactivate / estop / close ---------------------------------
    def configure(self):
        """Connect, read sensors only; returns the measured rest pose (6,) [m, rad].

        :raises BridgeError: no valid sensor packet within ``connect_timeout_s`` (one line
            naming the address and why).
        """
        with self.lock:
            if self.state != UNCONFIGURED:
                raise BridgeError(f'configure from state {self.state}')
        link = Link(self.cfg.unit)
        end = time.monotonic() + self.cfg.connect_timeout_s
        got = []
        while time.monotonic() < end and not got:
            link.send(np.zeros(6), 0)
            got = link.receive(0.05)
        if not got:
            refused = link.counts['refused']
            rejected = sum(link.rejects.values())
            link.close()
            host, port = link.unit
            why = 'connection refused: nothing listens there' if refused else \
                f'{rejected} malformed packet(s)' if rejected else 'no answer'
            raise BridgeError(f'no valid sensor packet from the valve I/O unit at {host}:{port} '
                              f'within {self.cfg.connect_timeout_s:g} s ({why})')
        with self.lock:
            self.link = link
            # a new link numbers its commands from 1 again: the echoes of the previous link
            # (a configure after cleanup) must not hide those of this one
            self._echo_seen = 0
            self._reset_seq = 0
            self._echo_after_reset = True
            self._reset_reading()
            for pkt, verdict, wall in got:
                self._on_packet(pkt, verdict, wall)
            self._set_state(INACTIVE, '')
            self.reason = ''
            self.running = True
        self.thread = threading.Thread(target=self._run, name='bridge-rx', daemon=True)
        self.thread.start()
        pose = self.measured_pose()
        self.rest_pose = pose                  # the rest pose: where park returns to
        self._event('info', f'connected to the valve I/O unit at {link.unit[0]}:{link.unit[1]}'
                            f' (session {self.link.tracker.session:#010x}); rest pose z = '
                            f'{pose[2]:.4f} m' if pose is not None else
                            'connected; rest pose unknown (sensor fault)')
        return pose

    def measured_pose(self):
        """Forward kinematics of the latest calibrated lengths (``None`` if not available)."""
        with self.lock:
            if self.y is None or not np.all(np.isfinite(self.y[:, 0])):
                return None
            lengths = self.y[:, 0].copy()
        fk = forward_kinematics(self.platform.geometry, lengths, self.home_pose)
        return fk.pose if fk.converged else None

    def activate(self, timeout_s=None):
        """Engage: RESET, ENABLE, the ramp from the measured pose to home. Blocks until holding
        (returns ``(True, text)``) or a fault / timeout (``(False, reason)``; the valves are
        then disabled).
        """
        with self.lock:
            if self.state not in (INACTIVE,):
                return False, f'activate from state {self.state}'
            problem = self._not_ready()
            if problem:
                return False, problem
        pose = self.measured_pose()
        if pose is None:
            return False, 'the rest pose is unknown (forward kinematics of the lengths failed)'
        with self.lock:
            if self.rest_pose is None:
                self.rest_pose = pose          # where park returns to
            duration = self._ramp_duration(pose, self.home_pose)
            self.law.reset()
            self.u_sent = np.zeros(6)
            self._send(np.zeros(6), protocol.FLAG_RESET)
            self._reset_seq = self.link.seq
            self._echo_after_reset = False
            self.ramp = (pose, self.home_pose.copy(), self.stamp_ns, duration)
            self.counts['engages'] += 1
            self._set_state(ENGAGING, '')
            self.reason = ''
            self._event('info', f'engaging: {duration:.2f} s ramp from z = {pose[2]:.4f} m to '
                                f'home')
            limit = (timeout_s if timeout_s is not None else
                     duration + self.cfg.settle_timeout_s + 5.0)
            ok = self.changed.wait_for(lambda: self.state not in (ENGAGING,), limit)
            if ok and self.state in (HOLDING, ACTIVE):
                return True, f'engaged at home ({self.state})'
            if not ok:
                self._go_safe(f'engage not finished within {limit:g} s')
            return False, self.reason or f'engage ended in state {self.state}'

    def _not_ready(self):
        if self.stamp_ns is None or time.monotonic() - self.packet_wall > \
                self.cfg.sensor_timeout_s * 5:
            return 'no fresh sensor packet from the unit'
        if self.faults:
            return f'sensor fault: {", ".join(self.faults)}'
        if self.unit_status & protocol.ST_SUPPLY_LOW:
            return 'the unit reports supply pressure low'
        if not self.supply >= self.cfg.supply_min_fraction * self.supply_nominal:
            return f'supply pressure {self.supply:.4g} Pa is below ' \
                   f'{self.cfg.supply_min_fraction:g} x {self.supply_nominal:.4g} Pa'
        return ''

    def _ramp_duration(self, start, end):
        geo = self.platform.geometry
        dist = float(np.max(np.abs(leg_lengths(geo, end) - leg_lengths(geo, start))))
        return max(self.cfg.engage_min_s, QUINTIC_PEAK * dist / self.cfg.engage_speed_mps)

    def deactivate(self, timeout_s=None):
        """Park (from engaging / holding / active): the ramp to the rest pose, then valves
        disabled; from safe / e-stop: valves stay disabled. Blocks; returns ``(ok, text)``.
        """
        with self.lock:
            if self.state in (SAFE, ESTOP, INACTIVE):
                was = self.state
                self._set_state(INACTIVE, '')
                self._send(np.zeros(6), protocol.FLAG_ESTOP if was == ESTOP else 0)
                return True, f'deactivated from {was} (valves disabled)'
            if self.state not in (ENGAGING, HOLDING, ACTIVE):
                return False, f'deactivate from state {self.state}'
        pose = self.measured_pose()
        with self.lock:
            if pose is None:
                self._go_safe('park: the pose is unknown (forward kinematics failed)')
                self._set_state(INACTIVE)
                return False, 'parked into the safe state: the pose is unknown'
            if self.state not in (ENGAGING, HOLDING, ACTIVE):
                return False, f'deactivate from state {self.state}'
            target = self.rest_pose if self.rest_pose is not None else pose
            duration = self._ramp_duration(pose, target)
            self.ramp = (pose, target.copy(), self.stamp_ns, duration)
            self.counts['parks'] += 1
            self._set_state(PARKING, '')
            self._event('info', f'parking: {duration:.2f} s ramp to z = {target[2]:.4f} m')
            limit = (timeout_s if timeout_s is not None else
                     duration + self.cfg.settle_timeout_s + 5.0)
            ok = self.changed.wait_for(lambda: self.state != PARKING, limit)
            if not ok:
                self._go_safe(f'park not finished within {limit:g} s')
            parked = self.state == INACTIVE
            if self.state == SAFE:
                self._set_state(INACTIVE)
            return parked, ('parked at the rest pose; valves disabled' if parked else
                            f'park ended in the safe state: {self.reason}')

    def estop(self, reason='e-stop requested'):
        """Emergency stop at once: ESTOP packets (valves to null, latched in the unit)."""
        with self.lock:
            if self.state == UNCONFIGURED:
                return False, 'not connected'
            self.counts['e-stops'] += 1
            self._set_state(ESTOP, reason)
            self.reason = reason
            self._send(np.zeros(6), protocol.FLAG_ESTOP)
            self._event('error', f'e-stop: {reason}')
            return True, f'e-stop sent to the unit ({reason})'

    def close(self):
        """Valves disabled, the receive thread stopped, the socket closed (-> unconfigured)."""
        with self.lock:
            if self.link is None:
                return
            self.running = False
            try:
                self._send(np.zeros(6), protocol.FLAG_ESTOP if self.state == ESTOP else 0)
            except OSError:
                pass
        if self.thread is not None and self.thread is not threading.current_thread():
            self.thread.join(timeout=1.0)
        with self.lock:
            self.link.close()
            self.link = None
            self._set_state(UNCONFIGURED, '')

    # -- the external commands and setpoints ----------------------------------------------
    def on_setpoint(self, lengths):
        """The latest ``leg_length_setpoint`` (6,) [m] (used for the bumpless handover)."""
        with self.lock:
            self.setpoint = np.array(lengths, dtype=np.float64)
            self.setpoint_wall = time.monotonic()

    def on_command(self, u):
        """An external spool command (6,) in [-1, 1], already validated; returns whether it
        went to the valves.
        """
        with self.lock:
            now = time.monotonic()
            if self.state == HOLDING and self._handover_ok(now):
                self._set_state(ACTIVE, '')
                self._event('info', 'handover: the external commands drive the valves')
            if self.state != ACTIVE:
                self.counts['ignored commands'] += 1
                return False
            self.counts['external commands'] += 1
            self.command_wall = now
            self._send_enabled(np.asarray(u, dtype=np.float64))
            return True

    def _handover_ok(self, now):
        if self.cfg.handover == 'immediate':
            return True
        if self.setpoint is None:
            self.handover_wait = 'no leg_length_setpoint yet'
            return False
        age = now - self.setpoint_wall
        if age > self.cfg.setpoint_timeout_s:
            self.handover_wait = f'the latest leg_length_setpoint is {age:.2f} s old'
            return False
        err = np.abs(self.setpoint - self.y[:, 0])
        if err.max() > self.cfg.handover_tolerance_m:
            leg = 'ABCDEF'[int(np.argmax(err))]
            self.handover_wait = (f'leg_length_setpoint {1e3 * err.max():.1f} mm from leg {leg}'
                                  f' (> {1e3 * self.cfg.handover_tolerance_m:g} mm)')
            return False
        return True

    # -- sending -----------------------------------------------------------------------------
    def _limit(self, u):
        """The limits of every enabled command (see the module docstring)."""
        u = np.asarray(u, dtype=np.float64)
        if not np.isfinite(u).all():
            u = np.where(np.isfinite(u), u, 0.0)
        u = np.minimum(np.maximum(u, -1.0), 1.0)
        step = self.cfg.slew_per_s * self.period_s
        du = u - self.u_sent
        if np.abs(du).max() > step:
            self.counts['slew limited'] += 1
            u = self.u_sent + np.clip(du, -step, step)
        if self.y is not None:
            length = self.y[:, 0]
            m = self.cfg.stroke_margin_m
            block = ((length >= self.l_max - m) & (u > 0.0)) | \
                ((length <= self.l_min + m) & (u < 0.0))
            if block.any():
                self.counts['soft limit'] += 1
                u = np.where(block, 0.0, u)
        return u

    def _send_enabled(self, u):
        self._send(self._limit(u), protocol.FLAG_ENABLE)

    def _send(self, u, flags):
        if self.link is None:
            return
        try:
            self.link.send(u, flags)
        except protocol.PacketError as exc:     # never sent: disable instead
            self.link.send(np.zeros(6), 0)
            self._event('error', f'a command was refused before sending ({exc})')
            if self.state in ENABLED_STATES:
                self._set_state(SAFE, f'a command was refused before sending ({exc})')
            self.u_sent = np.zeros(6)
            return
        self.counts['commands sent'] += 1
        self.u_sent = np.array(u, dtype=np.float64) if flags & protocol.FLAG_ENABLE else \
            np.zeros(6)

    # -- the receive thread -------------------------------------------------------------------
    def _run(self):
        if self.cfg.realtime_priority:
            from stewart_platform.realtime import set_realtime
            ok, text = set_realtime(int(self.cfg.realtime_priority))
            self.log('info' if ok else 'warn', f'bridge receive thread: {text}')
        if self.cfg.realtime_cpus:
            from stewart_platform.realtime import set_affinity
            ok, text = set_affinity(self.cfg.realtime_cpus)
            self.log('info' if ok else 'warn', f'bridge receive thread: {text}')
        last = time.monotonic()
        while self.running:
            link = self.link
            if link is None:
                break
            got = link.receive(0.002)
            now = time.monotonic()
            gap = now - last
            last = now
            if gap > self.rx_gap_max:
                self.rx_gap_max = gap
            samples = []
            with self.lock:
                if not self.running:
                    break
                for pkt, verdict, wall in got:
                    s = self._on_packet(pkt, verdict, wall)
                    if s is not None:
                        samples.append(s)
                if got:
                    self._control()
                self._check_stale(time.monotonic())
                for s in samples:
                    s.state = self.state
            if self.on_sample is not None:
                for s in samples:
                    self.on_sample(s)

    def _on_packet(self, pkt, verdict, wall):
        if verdict == 'session':
            self._event('warn', f'the unit restarted (session {pkt.session:#010x})')
            self._go_safe('the unit restarted (a new session)')
            self._reset_reading()
        if verdict in ('first', 'session'):
            self.counts['unit sessions'] += 1
        raw = self._raw
        raw[:6] = pkt.lengths
        raw[6:12] = pkt.pressures
        raw[12] = pkt.supply
        vals = self._gain * raw + self._offset            # calibrated, 13 channels
        y = np.empty((6, 3))
        y[:, 0] = vals[:6]
        y[:, 2] = vals[6:12]
        if self.y is not None and self.stamp_ns is not None and \
                0 < pkt.device_time_ns - self.stamp_ns < 100_000_000:
            dt = (pkt.device_time_ns - self.stamp_ns) * 1e-9
            a = dt / (self.cfg.velocity_filter_s + dt)
            v = self.y[:, 1]
            v_raw = (vals[:6] - self.y[:, 0]) / dt        # NaN of a failed channel: no warning
            y[:, 1] = np.where(np.isfinite(v), v + a * (v_raw - v), v_raw)
        else:
            y[:, 1] = 0.0
        self.y = y
        self.supply = supply = float(vals[12])
        self.stamp_ns = pkt.device_time_ns
        self.packet_wall = wall
        self.unit_status = pkt.status
        self.unit_faults = pkt.faults
        self.unit_counters = (pkt.rx_rejected, pkt.rx_lost, pkt.held_ticks)
        self.counts['samples'] += 1
        if pkt.echo_session == self.link.session and \
                protocol.seq_delta(pkt.echo_seq, self._echo_seen) > 0:
            self._echo_seen = pkt.echo_seq
            self._echo_after_reset = protocol.seq_delta(pkt.echo_seq, self._reset_seq) >= 0
            self.rtt_ns.append(time.monotonic_ns() - pkt.echo_host_time_ns)
            if len(self.rtt_ns) > 200000:
                del self.rtt_ns[:100000]
        self._check_channels(raw, vals, pkt.device_time_ns)
        self._check_unit()
        return Sample(y.copy(), supply, pkt.device_time_ns, wall, pkt.seq, self.state)

    def _check_channels(self, raw, vals, t_ns):
        """Fault bits, non-finite or out-of-range readings, stuck channels, supply (13
        channels at once; the names only when something is wrong).
        """
        cfg = self.cfg
        bad = ~((vals >= self._low) & (vals <= self._high))           # NaN: bad too
        if self.unit_faults:
            bad |= ((self.unit_faults >> self._bits) & 1).astype(bool)
        stuck = None
        if cfg.stuck_timeout_s > 0.0:
            if self._raw_prev is None:
                self._same_since = np.full(13, t_ns, dtype=np.int64)
                self._raw_prev = raw.copy()
            else:
                changed = raw != self._raw_prev
                self._same_since[changed] = t_ns
                self._raw_prev[:] = raw
                stuck = (t_ns - self._same_since) >= self._stuck_ns
                bad |= stuck
        if not bad.any():
            if self.faults:
                self.faults = []
            if not vals[12] >= cfg.supply_min_fraction * self.supply_nominal:
                self._go_safe(f'supply pressure {vals[12]:.4g} Pa below '
                              f'{cfg.supply_min_fraction:g} x {self.supply_nominal:.4g} Pa')
            return
        idx = np.flatnonzero(bad)
        names = [CHANNEL_NAMES[i] for i in idx]
        if names != self.faults:
            self._event('error', f'sensor fault: {", ".join(names)}')
            self.faults = names
        if self.state in ENABLED_STATES:
            parts = []
            for i in idx[:3]:
                flag = ' (fault bit)' if self.unit_faults & (1 << int(i)) else \
                    ' (unchanged)' if stuck is not None and stuck[i] else ''
                parts.append(f'{CHANNEL_NAMES[i]} = {vals[i]:.6g}{flag}')
            self._go_safe(f'sensor fault: {", ".join(names)} ({", ".join(parts)})')

    def _check_unit(self):
        st = self.unit_status
        if self.state not in ENABLED_STATES or not self._echo_after_reset:
            return                  # the unit's status answers our RESET only once echoed
        if st & protocol.ST_ESTOP:
            self._go_safe('the unit reports an e-stop')
        elif st & protocol.ST_WATCHDOG:
            self._go_safe("the unit's watchdog tripped (no valid command in time)")
        elif st & protocol.ST_SUPPLY_LOW:
            self._go_safe('the unit reports supply pressure low')

    def _check_stale(self, now):
        if self.state in ENABLED_STATES and now - self.packet_wall > self.cfg.sensor_timeout_s:
            self._go_safe(f'no valid sensor packet for {1e3 * (now - self.packet_wall):.0f} ms'
                          f' (sensor_timeout_s = {self.cfg.sensor_timeout_s:g})')
        if self.state == ACTIVE and now - self.command_wall > self.cfg.command_timeout_s:
            self._go_safe(f'no valve_command for {1e3 * (now - self.command_wall):.0f} ms '
                          f'(command_timeout_s = {self.cfg.command_timeout_s:g})')

    def _control(self):
        """One control action for the newest sample (see the module docstring)."""
        state = self.state
        if state in (INACTIVE, SAFE, UNCONFIGURED):
            self._send(np.zeros(6), 0)
        elif state == ESTOP:
            self._send(np.zeros(6), protocol.FLAG_ESTOP)
        elif state in (ENGAGING, PARKING, HOLDING):
            if state == HOLDING:
                target = self.home_lengths
                done = False
            else:
                start, end, t0, duration = self.ramp
                tau = (self.stamp_ns - t0) * 1e-9 / duration
                pose = start + (end - start) * quintic(tau)
                target = leg_lengths(self.platform.geometry, pose)
                err = float(np.max(np.abs(self.y[:, 0] - leg_lengths(self.platform.geometry,
                                                                       end))))
                done = tau >= 1.0 and err <= self.cfg.engage_tolerance_m
                if tau >= 1.0 + self.cfg.settle_timeout_s / duration and not done:
                    what = 'engage' if state == ENGAGING else 'park'
                    self._go_safe(f'{what} did not settle: {1e3 * err:.1f} mm from its end '
                                  f'pose {self.cfg.settle_timeout_s:g} s after the ramp')
                    return
            u = self.law.update(target, self.y)
            if done and state == PARKING:
                self._send(np.zeros(6), 0)
                self._set_state(INACTIVE, '')
                self._event('info', 'parked; valves disabled')
                return
            self._send_enabled(u)
            if done and state == ENGAGING:
                self._set_state(HOLDING, '')
                self.command_wall = time.monotonic()
                self._event('info', 'engaged: holding home until the handover')

    # -- diagnostics -------------------------------------------------------------------------
    def status(self):
        """A snapshot for diagnostics: ``{key: value}`` (SI units)."""
        with self.lock:
            link = self.link
            out = {'bridge state': self.state, 'reason': self.reason,
                   'handover': self.handover_wait if self.state == HOLDING else '',
                   'sensor faults': ', '.join(self.faults) or 'none',
                   'unit status': ', '.join(protocol.Sensor(
                       np.zeros(6), np.zeros(6), 0.0, status=self.unit_status).status_names())
                   or 'none'}
            out.update(self.counts)
            if link is not None:
                out['unit'] = f'{link.unit[0]}:{link.unit[1]}'
                out['sensor packets lost'] = link.tracker.lost
                for k, v in sorted(link.rejects.items()):
                    out[f'sensor packets dropped ({k})'] = v
                out['command packets sent'] = link.counts['sent']
                rej, lost, held = self.unit_counters
                out['unit: commands rejected'] = rej
                out['unit: commands lost'] = lost
                out['unit: held ticks'] = held
            if self.y is not None:
                out['leg lengths [m]'] = self.y[:, 0].copy()
                out['blind-end pressures [Pa]'] = self.y[:, 2].copy()
                out['supply pressure [Pa]'] = self.supply
            if self.stamp_ns is not None:
                out['unit time [s]'] = self.stamp_ns * 1e-9
                out['sensor age [s]'] = time.monotonic() - self.packet_wall
            out['receive loop max gap [s]'] = self.rx_gap_max
            out['last spool command'] = self.u_sent.copy()
            rtt = np.asarray(self.rtt_ns[-2000:], dtype=np.float64) * 1e-9
            if rtt.size:
                out['round trip median [s]'] = float(np.median(rtt))
                out['round trip p99 [s]'] = float(np.percentile(rtt, 99))
            return out

    def loss_rate(self, now, window_s=1.0):
        """Fraction of sensor packets lost over the last ``window_s`` [s] (0 when unknown)."""
        with self.lock:
            if self.link is None:
                return 0.0
            lost = self.link.tracker.lost
            got = self.counts['samples']
            self.loss_window.append((now, lost, got))
            while len(self.loss_window) > 2 and self.loss_window[1][0] <= now - window_s:
                self.loss_window.pop(0)
            t0, lost0, got0 = self.loss_window[0]
            n = (lost - lost0) + (got - got0)
            return (lost - lost0) / n if n > 0 else 0.0
