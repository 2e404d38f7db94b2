# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The bridge's valve loop in a process of its own, with the controller's law beside it.

In one process with the ROS nodes, the bridge's receive thread (the valve loop) shares the
interpreter lock with the publisher thread, the executor and the nodes' callbacks: traced on the
2-core machine, it waited for the lock thousands of times in 14 s and the unit held its command
on 7-27 % of its ticks (docs/measurements.md). :class:`ProcessHost` moves the loop out: a child
process (``python -m stewart_sim.bridge.valve_process``, no rclpy imported) runs the
:class:`~stewart_sim.bridge.host.BridgeHost` (socket, calibration, checks, limits, engage,
park, safe state) and the controller's own per-sample work
(:class:`stewart_control.controller_core.ControllerCore`, built from the controller node's
parameter values): each sensor packet is answered by its command from that process's receive
thread, which has nothing to share the lock with. The ROS process keeps everything else (the
lifecycle, the topics, the parameters, the diagnostics, the kinematics node), as
ros2_control's controller manager runs its controllers in its real-time loop and the nodes
beside it.

Between the two processes, no system call in the loop: shared memory only (an anonymous
``memfd`` both map, :data:`LAYOUT`).

* Setpoints (ROS -> loop): a seqlock of 7 doubles ``[sequence, l_1..l_6]`` [m]; the loop reads
  it on every sample and takes a new setpoint when the sequence has changed and reads the same
  before and after the values (the writer bumps it after the values).
* Samples (loop -> ROS): a ring of :data:`RING` slots of :data:`SLOT` doubles (leg state (6, 3),
  supply [Pa], wall time [s, CLOCK_MONOTONIC], state index in
  :data:`~stewart_sim.bridge.host.STATES`, the command sent (6,)) and 2 int64 (device time [ns],
  the unit's sequence); the slot count, written last, is the number of samples so far. The ROS
  process polls it (:meth:`ProcessHost.poll`) and publishes what it finds; a reader that falls
  :data:`RING` samples behind loses the oldest (counted).
* Calls (ROS -> loop: configure, activate, deactivate, e-stop, status, gains): a socket pair
  (pickled messages); the blocking ones (:data:`BLOCKING_CALLS`) each served by a thread of
  its own in the child, the others at once (an e-stop is served while an engage blocks); the
  child's log lines come back on it. Its end is the child's end too: the ROS process
  gone, the child disables the valves (the safe state, then the socket closed) and exits; the
  child gone, every call fails with one line and the node goes to the safe state.
"""

import itertools
import mmap
import os
import socket
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from stewart_platform.errors import StewartError
from stewart_sim.bridge import host as bridge_host
from stewart_sim.bridge.host import BridgeError

#: Samples the ring holds (4 s at 1 kHz).
RING = 4096
#: Doubles per sample slot: leg state 18, supply, wall, state index, command 6.
SLOT = 27
#: Calls that block (an engage, a park, a connect): each served by a thread of its own.
BLOCKING_CALLS = ('configure', 'activate', 'deactivate')
#: Longest wait for the child to start [s] (a fresh interpreter importing numpy, the model).
START_TIMEOUT_S = 60.0


class ValveProcessError(BridgeError):
    """The valve-loop process failed or is gone (one line)."""


#: The shared memory: (name, dtype, shape) in order, 8-byte items.
LAYOUT = (('setpoint', np.float64, (7,)), ('ring', np.float64, (RING, SLOT)),
          ('ring_i', np.int64, (RING, 2)), ('count', np.int64, (1,)))
SHARED_BYTES = 8 * sum(int(np.prod(shape)) for _, _, shape in LAYOUT)


def _views(buffer):
    """``{name: array}`` views of :data:`LAYOUT` on ``buffer`` (an mmap of the memfd)."""
    out, offset = {}, 0
    for name, dtype, shape in LAYOUT:
        n = int(np.prod(shape))
        out[name] = np.frombuffer(buffer, dtype=dtype, count=n, offset=offset).reshape(shape)
        offset += 8 * n
    return out


class ProcessHost:
    """A :class:`~stewart_sim.bridge.host.BridgeHost` and the controller's core in a child
    process (see the module docstring); the calls of a ``BridgeHost`` that the bridge node
    makes, the same answers.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param settings: :class:`~stewart_sim.bridge.host.BridgeSettings`.
    :param controller_values: the controller node's parameter values ``{name: value}``
        (:class:`~stewart_control.controller_core.ControllerCore`).
    :param on_sample: called with each :class:`~stewart_sim.bridge.host.Sample` (and its
        command, :attr:`Sample.command`) from :meth:`poll`'s thread.
    :param log: ``log(level, text)``.
    :raises ValveProcessError: the child did not start.
    """

    def __init__(self, platform, settings, controller_values, on_sample=None, log=None):
        settings.check(platform)
        self.cfg = settings
        self.on_sample = on_sample
        self.log = log or (lambda level, text: None)
        self.counts = {'samples': 0, 'samples lost (ring)': 0}
        # anonymous shared memory (a memfd, inherited by the child: no name to leak)
        fd = os.memfd_create('stewart-valve-loop', 0)
        os.ftruncate(fd, SHARED_BYTES)
        self._mem = mmap.mmap(fd, SHARED_BYTES)
        self._v = _views(self._mem)
        self._read = 0
        self._sp_seq = 0
        self._ids = itertools.count(1)
        self._waiting = {}                   # call id -> [event, reply]
        self._send_lock = threading.Lock()
        self._gone = ''
        # a fresh interpreter running this module (not a fork of a process with DDS threads,
        # and not multiprocessing's spawn, which re-runs the parent's main script)
        ours, theirs = socket.socketpair()
        env = dict(os.environ)
        root = str(Path(__file__).resolve().parents[2])       # where stewart_sim is
        env['PYTHONPATH'] = os.pathsep.join(filter(None, (root, env.get('PYTHONPATH'))))
        try:
            self.proc = subprocess.Popen(
                [sys.executable, '-m', 'stewart_sim.bridge.valve_process',
                 str(theirs.fileno()), str(fd)], pass_fds=(theirs.fileno(), fd),
                stdin=subprocess.DEVNULL, env=env)
        except OSError as exc:
            ours.close()
            raise ValveProcessError(f'the valve-loop process did not start ({exc})') from None
        finally:
            theirs.close()
            os.close(fd)
        self._conn = Connection(ours.detach())
        self._conn.send(('init', platform, settings, dict(controller_values)))
        self._reader = threading.Thread(target=self._read_replies, name='valve-loop-calls',
                                        daemon=True)
        self._reader.start()
        self.pid = self.proc.pid
        try:
            self._call('ping', timeout_s=START_TIMEOUT_S)
        except ValveProcessError:
            self.close()
            raise

    # -- the calls -------------------------------------------------------------------------
    def _read_replies(self):
        while True:
            try:
                msg = self._conn.recv()
            except (EOFError, OSError):
                break
            if msg[0] == 'log':
                self.log(msg[1], msg[2])
                continue
            slot = self._waiting.get(msg[1])
            if slot is not None:
                slot[1] = msg
                slot[0].set()
        code = self.proc.returncode if self._wait_ok() else None
        self._gone = 'the valve-loop process ended' + \
            (f' (exit status {code})' if code is not None else '')
        for slot in list(self._waiting.values()):
            slot[0].set()

    def _call(self, name, *args, timeout_s=10.0):
        if self._gone:
            raise ValveProcessError(self._gone)
        call = next(self._ids)
        slot = [threading.Event(), None]
        self._waiting[call] = slot
        try:
            with self._send_lock:
                self._conn.send(('call', call, name, args))
            if not slot[0].wait(timeout_s):
                raise ValveProcessError(f'the valve-loop process did not answer {name} within '
                                        f'{timeout_s:g} s')
        except (OSError, ValueError) as exc:
            raise ValveProcessError(f'the valve-loop process is gone ({exc})') from None
        finally:
            self._waiting.pop(call, None)
        reply = slot[1]
        if reply is None:
            raise ValveProcessError(self._gone or f'no answer to {name}')
        _, _, ok, value = reply
        if ok:
            return value
        kind, text = value
        if kind == 'BridgeError':
            raise BridgeError(text)
        if kind == 'ValueError':
            raise ValueError(text)
        raise ValveProcessError(f'{name} failed in the valve-loop process: {text}')

    def configure(self):
        """Connect, read sensors only (:meth:`BridgeHost.configure`); returns the rest pose."""
        pose = self._call('configure', timeout_s=self.cfg.connect_timeout_s + 30.0)
        self.poll()
        return pose

    def activate(self, timeout_s=None):
        """Engage (:meth:`BridgeHost.activate`); blocks; ``(ok, text)``."""
        try:
            return self._call('activate', timeout_s, timeout_s=3600.0)
        except ValveProcessError as exc:
            return False, str(exc)

    def deactivate(self, timeout_s=None):
        """Park (:meth:`BridgeHost.deactivate`); blocks; ``(ok, text)``."""
        try:
            return self._call('deactivate', timeout_s, timeout_s=3600.0)
        except ValveProcessError as exc:
            return False, str(exc)

    def estop(self, reason='e-stop requested'):
        """E-stop at once (:meth:`BridgeHost.estop`); ``(ok, text)``."""
        try:
            return self._call('estop', reason)
        except ValveProcessError as exc:
            return False, str(exc)

    def go_safe(self, reason):
        """The safe state, for ``reason``."""
        try:
            self._call('go_safe', reason)
        except ValveProcessError:
            pass                        # the child is gone: its valves are off with it

    def status(self):
        """The host's diagnostics snapshot (:meth:`BridgeHost.status`) and the ring's count."""
        try:
            st = self._call('status')
        except ValveProcessError as exc:
            return {'bridge state': bridge_host.SAFE, 'reason': str(exc), 'handover': '',
                    'sensor faults': 'unknown', 'unit status': 'unknown',
                    'samples lost (ring)': self.counts['samples lost (ring)']}
        st['samples lost (ring)'] = self.counts['samples lost (ring)']
        st['valve-loop process'] = self.pid
        return st

    def loss_rate(self, now, window_s=1.0):
        """Fraction of sensor packets lost over the last second (:meth:`BridgeHost.loss_rate`)."""
        try:
            return self._call('loss_rate', now, window_s)
        except ValveProcessError:
            return 0.0

    def controller_status(self):
        """The controller core's diagnostics snapshot (:meth:`ControllerCore.status`)."""
        return self._call('controller_status')

    def set_controller_parameters(self, changed):
        """Apply changed controller parameters in the loop (:meth:`ControllerCore.
        set_parameters`); returns the gains applied; raises ``ValueError`` when refused.
        """
        return self._call('set_controller_parameters', dict(changed))

    def close(self):
        """Valves disabled, the child's link closed, the child ended."""
        if not self._gone:
            try:
                self._call('close', timeout_s=5.0)
            except ValveProcessError:
                pass
            try:
                with self._send_lock:
                    self._conn.send(('exit',))
            except (OSError, ValueError):
                pass
        if not self._wait_ok():
            self.proc.kill()
            self.proc.wait(timeout=2.0)
        self._conn.close()

    @property
    def state(self):
        """The host's state (one of :data:`~stewart_sim.bridge.host.STATES`)."""
        try:
            return self._call('state')
        except ValveProcessError:
            return bridge_host.SAFE

    @property
    def ended(self):
        """Why the child ended (``''`` while it runs)."""
        return self._gone

    @property
    def alive(self):
        """Whether the child process runs."""
        return not self._gone and self.proc.poll() is None

    def _wait_ok(self, timeout_s=2.0):
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return False
        return True

    # -- shared memory -----------------------------------------------------------------------
    def on_setpoint(self, lengths):
        """The latest ``leg_length_setpoint`` (6,) [m]: for the loop's controller and the
        handover (written to the seqlock; the loop takes it on its next sample).
        """
        sp = self._v['setpoint']
        self._sp_seq += 1
        sp[0] = -self._sp_seq               # negative: being written (the reader waits)
        sp[1:7] = lengths
        sp[0] = self._sp_seq

    def poll(self):
        """Read the samples the loop wrote since the last call, hand each to ``on_sample``;
        returns how many. One thread calls it.
        """
        count = int(self._v['count'][0])
        start = self._read
        if count - start > RING - 16:            # fallen behind: the oldest are overwritten
            lost = count - start - (RING - 16)
            self.counts['samples lost (ring)'] += lost
            start += lost
        ring, ring_i = self._v['ring'], self._v['ring_i']
        for k in range(start, count):
            row = ring[k % RING]
            stamp_ns, seq = (int(v) for v in ring_i[k % RING])
            state = bridge_host.STATES[int(row[20])]
            s = bridge_host.Sample(row[:18].reshape(6, 3).copy(), float(row[18]), stamp_ns,
                                   float(row[19]), seq, state)
            s.command = row[21:27].copy()
            self.counts['samples'] = k + 1
            if self.on_sample is not None:
                self.on_sample(s)
        self._read = count
        self.counts['samples'] = count
        return count - start


# -- the child ---------------------------------------------------------------------------------
class _Loop:
    """The child's side: the host, the controller core, the shared memory."""

    def __init__(self, conn, buffer, platform, settings, values):
        from stewart_control.controller_core import ControllerCore
        self.conn = conn
        self.send_lock = threading.Lock()
        self.v = _views(buffer)
        self.core = ControllerCore(platform, values)
        self.core_lock = threading.Lock()
        self.host = bridge_host.BridgeHost(platform, settings, self.on_sample, self.log)
        self.state_index = {s: i for i, s in enumerate(bridge_host.STATES)}
        self.sp_seq = 0
        self.count = 0

    def log(self, level, text):
        self.send(('log', level, text))

    def send(self, msg):
        try:
            with self.send_lock:
                self.conn.send(msg)
        except (OSError, ValueError):
            pass                    # the ROS process is gone: the main thread ends us

    def take_setpoint(self):
        sp = self.v['setpoint']
        seq = sp[0]
        if seq <= 0 or seq == self.sp_seq:
            return None
        values = sp[1:7].copy()
        if sp[0] != seq:
            return None             # written meanwhile: the next sample takes it
        self.sp_seq = seq
        return values

    def on_sample(self, sample):
        """The receive thread, each sensor sample: the controller's command to the unit at
        once, then the sample to the ring.
        """
        now_ns = time.monotonic_ns()
        host, core = self.host, self.core
        u = np.zeros(6)
        with self.core_lock:
            sp = self.take_setpoint()
            if sp is not None:
                try:
                    core.on_setpoint(sp, now_ns)
                    host.on_setpoint(sp)            # the handover: only a setpoint the law took
                except StewartError:    # outside the stroke (the node refused it already)
                    core.counts['setpoints refused'] += 1
            y = sample.leg_state
            for yk in core.on_sample(y, sample.wall):
                u = core.answer(yk, now_ns)
        host.on_command(u)
        sent = host.u_sent                       # what went out last (0: disabled)
        k = self.count % RING
        row = self.v['ring'][k]
        row[:18] = y.ravel()
        row[18] = sample.supply
        row[19] = sample.wall
        row[20] = self.state_index[host.state]
        row[21:27] = sent
        self.v['ring_i'][k] = (sample.stamp_ns, sample.seq)
        self.count += 1
        self.v['count'][0] = self.count          # last: the reader sees whole slots only

    def call(self, name, args):
        host = self.host
        if name == 'ping':
            return 'pong'
        if name == 'configure':
            pose = host.configure()
            return None if pose is None else np.asarray(pose)
        if name == 'state':
            return host.state
        if name == 'controller_status':
            with self.core_lock:
                return self.core.status()
        if name == 'set_controller_parameters':
            with self.core_lock:
                return self.core.set_parameters(args[0])
        if name in ('activate', 'deactivate', 'estop', 'go_safe', 'status', 'loss_rate', 'close'):
            return getattr(host, name)(*args)
        raise ValueError(f'no call {name!r}')

    def serve(self, call, name, args):
        try:
            reply = ('reply', call, True, self.call(name, args))
        except BridgeError as exc:
            reply = ('reply', call, False, ('BridgeError', str(exc)))
        except ValueError as exc:
            reply = ('reply', call, False, ('ValueError', str(exc)))
        except Exception as exc:  # noqa: BLE001 - one line back, never a traceback
            reply = ('reply', call, False, (type(exc).__name__, repr(exc)))
        self.send(reply)

    def run(self):
        """Serve the calls until ``exit``, the pipe's end or SIGTERM; then the valves off."""
        why = 'the ROS process of the bridge is gone'
        try:
            while True:
                try:
                    msg = self.conn.recv()
                except (EOFError, OSError):
                    break                       # the ROS process is gone
                if msg[0] == 'exit':
                    why = 'closed'
                    break
                _, call, name, args = msg
                if name in BLOCKING_CALLS:  # seconds: a thread of its own (an e-stop meanwhile)
                    threading.Thread(target=self.serve, args=(call, name, args), daemon=True,
                                     name=f'valve-loop-{name}').start()
                else:                       # quick: here, no thread started per call
                    self.serve(call, name, args)
        except SystemExit:
            why = 'the valve-loop process was stopped (SIGTERM)'
        finally:
            self.host.go_safe(why)
            self.host.close()


def warm_up(platform, values):
    """Compile (numba) what the loop and its engage call, before the child answers its first
    call: with a cold cache (a fresh clone) forward kinematics alone compiled for seconds
    under load, inside the configure call's time limit.
    """
    from stewart_control.controller_core import ControllerCore
    from stewart_platform.kinematics import forward_kinematics, leg_lengths
    geo = platform.geometry
    home = np.asarray(geo.home_pose, dtype=np.float64)
    lengths = leg_lengths(geo, home)
    forward_kinematics(geo, lengths, home)
    core = ControllerCore(platform, values)          # a throwaway: its state is not kept
    y = np.column_stack([lengths, np.zeros(6),
                         np.full(6, 0.5 * platform.actuator.supply_pressure)])
    core.on_sample(y, 0.0)
    core.on_setpoint(lengths, 0)
    core.answer(y, 0)


def main(argv=None):
    """The valve-loop process (started by :class:`ProcessHost`): ``python -m
    stewart_sim.bridge.valve_process SOCKET_FD MEMFD``.
    """
    import signal

    from stewart_platform.realtime import freeze_heap
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # Ctrl-C is the ROS process's to handle
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(0))    # valves off, then end
    argv = sys.argv[1:] if argv is None else argv
    conn = Connection(int(argv[0]))
    buffer = mmap.mmap(int(argv[1]), SHARED_BYTES)
    try:
        _, platform, settings, values = conn.recv()
    except (EOFError, OSError):
        return 1
    warm_up(platform, values)
    loop = _Loop(conn, buffer, platform, settings, values)
    freeze_heap()
    loop.run()
    return 0


if __name__ == '__main__':
    sys.exit(main())
