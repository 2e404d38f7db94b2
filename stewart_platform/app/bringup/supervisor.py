# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The node processes of one ``stewart run``: start, watch, stop (see the package docstring)."""

import math
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

from stewart_platform.app.bringup.commands import (
    MONITOR_LINGER_S,
    RECORDER,
    RECORDER_DRAIN_S,
    NodeFailedError,
    composed_params_text,
    max_samples,
    monitor_keep,
    node_command,
    node_environment,
    node_names,
    recorder_command,
)
from stewart_platform.app.bringup.figures import RunResult
from stewart_platform.app.bringup.monitor import Monitor
from stewart_platform.ros.dds import use_fastdds_profile

#: After the plant's final diagnostics, the wall time without a new sample that ends a run [s].
DONE_QUIET_S = 2.0


def stop_process(proc, timeout_s=5.0, sigint_sent=False):
    """SIGINT to ``proc``'s process group, then SIGTERM and SIGKILL after ``timeout_s`` each.

    :param sigint_sent: the SIGINT was already sent: only wait, then escalate.
    :returns: the exit status.
    """
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if proc.poll() is not None:
            break
        try:
            if not (sig == signal.SIGINT and sigint_sent):
                os.killpg(proc.pid, sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            continue
    return proc.wait()


class Bringup:
    """The four node processes and the monitor of one platform (see the module docstring).

    :param cfg: :class:`RunConfig`.
    :param platform: the preset (:class:`~stewart_platform.preset.Platform`) of ``cfg``.
    :param env: environment of the node processes (default ``os.environ``; discovery is kept on
        the machine: ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to ``LOCALHOST``).
    """

    def __init__(self, cfg, platform, env=None):
        self.cfg = cfg
        self.platform = platform
        self.period_s = float(platform.control.sample_period)
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self.env.setdefault('PYTHONUNBUFFERED', '1')
        self._tmp = None
        self._params_tmp = None         # the composed process's parameter file (compose)
        use_fastdds_profile(self.env)
        if cfg.log_dir is None:
            self._tmp = tempfile.TemporaryDirectory(prefix='stewart_run_')
            self.log_dir = Path(self._tmp.name)
        else:
            self.log_dir = Path(cfg.log_dir)
            self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs = {}
        self.monitor = None
        self.stop_requested = False
        self._done_count, self._done_wall = None, 0.0
        self.plant_finished = False
        self.exit_codes = {}
        self.record_summary = None

    # -- processes ----------------------------------------------------------------------------
    def _spawn(self, name):
        log = open(self.log_dir / f'{name}.log', 'wb')
        params_file = None
        if name == 'plant_node' and self.cfg.compose:
            if self._params_tmp is None:
                self._params_tmp = tempfile.TemporaryDirectory(prefix='stewart_params_')
            params_file = Path(self._params_tmp.name) / 'composed.yaml'
            params_file.write_text(composed_params_text(self.cfg, self.period_s))
        command = recorder_command(self.cfg) if name == RECORDER else \
            node_command(self.cfg, name, self.period_s, params_file)
        env = dict(self.env, **node_environment(self.cfg, name))
        try:
            self.procs[name] = subprocess.Popen(
                command, stdin=subprocess.DEVNULL,
                stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True)
        finally:
            log.close()

    def label(self, name):
        """How errors name process ``name`` (the player stands in for trajectory_node)."""
        if name == 'trajectory_node' and self.cfg.replay:
            return 'bag_play (replacing trajectory_node)'
        return name

    @property
    def node_names(self):
        """The node processes (``plant_node`` holds the controller with ``compose``)."""
        return node_names(self.cfg)

    @property
    def process_names(self):
        """The node names, and the recorder's with ``record``."""
        return self.node_names + ((RECORDER,) if self.cfg.record else ())

    def log_tail(self, name, lines=1):
        """The last ``lines`` non-empty lines of node ``name``'s output."""
        try:
            text = (self.log_dir / f'{name}.log').read_text(errors='replace')
        except OSError:
            return ''
        kept = [ln.strip() for ln in text.splitlines() if ln.strip()]
        return ' | '.join(kept[-lines:])

    def _check_alive(self, names):
        for name in names:
            proc = self.procs.get(name)
            if proc is not None and proc.poll() is not None:
                raise NodeFailedError(f'{self.label(name)} exited with status '
                                      f'{proc.returncode}: '
                                      f'{self.log_tail(name) or "(no output)"}')

    def request_stop(self):
        """Ask :meth:`run` to stop (safe from a signal handler)."""
        self.stop_requested = True

    def start(self):
        """Start the monitor and the four nodes, and wait for the first ``leg_state``.

        All four start at once: in lockstep the plant itself waits until the others are
        matched (``wait_for_controller``, ``wait_for_subscribers``,
        ``wait_for_clock_subscribers``). With ``sync`` the plant starts only once the graph
        also shows the setpoint chain (``pose_command``, ``leg_length_setpoint``) connected.

        :returns: ``False`` if a stop was requested meanwhile.
        :raises NodeFailedError: a node exited, or no ``leg_state`` arrived within
            ``start_timeout_s``.
        """
        cfg = self.cfg
        self._check_bags()
        self.monitor = Monitor(cfg.namespace, cfg.executor, cfg.raw,
                               keep=monitor_keep(cfg, self.period_s))
        end = time.monotonic() + cfg.start_timeout_s
        if cfg.record:
            # first: the plant's start gate counts its leg_state and /clock subscriptions
            self._spawn(RECORDER)
        if cfg.sync:
            # the setpoint chain must be connected before sample 0 (the plant's gate sees only
            # its own endpoints): start the plant once the graph shows it
            for name in self.node_names[:-1]:
                self._spawn(name)
            m = self.monitor
            chain = [('pose_command', True), ('pose_command', False),
                     ('leg_length_setpoint', True)]
            if not cfg.compose:     # composed, the controller starts with the plant
                chain.append(('leg_length_setpoint', False))
            while not all(m.count(topic, pub) >= 1 for topic, pub in chain):
                self._check_alive(self.node_names[:-1] + self._extra_names())
                if self.stop_requested:
                    return False
                if time.monotonic() > end:
                    raise NodeFailedError(f'the setpoint chain was not connected within '
                                          f'{cfg.start_timeout_s:g} s of the start')
                m.executor.spin_once(timeout_sec=0.02)
            self._spawn('plant_node')
        else:
            for name in self.node_names:
                self._spawn(name)
        while not self.monitor.leg_state:
            self._check_alive(self.process_names)
            if self.stop_requested:
                return False
            if time.monotonic() > end:
                raise NodeFailedError(f'no leg_state within {cfg.start_timeout_s:g} s of the '
                                      'start (nodes not connected)')
            self.monitor.executor.spin_once(timeout_sec=0.02)
        return True

    def loop(self, wall_timeout_s=None):
        """Spin the monitor until the plant is done or a stop is requested.

        :param wall_timeout_s: also stop after this much wall time [s] (``None``: no limit).
        :raises NodeFailedError: a node died during the run.
        """
        plant = self.procs['plant_node']
        end = math.inf if wall_timeout_s is None else time.monotonic() + wall_timeout_s
        while not self.stop_requested and time.monotonic() < end:
            self.monitor.executor.spin_once(timeout_sec=0.02)
            if plant.poll() is not None or self._plant_done():
                if plant.poll() is not None and plant.returncode != 0:
                    self._check_alive(['plant_node'])
                self.monitor.spin_for(0.3)                # the last samples in flight
                self.plant_finished = True
                return
            self._check_alive(self.node_names[:-1] + self._extra_names())
        if not self.stop_requested:
            raise NodeFailedError(f'the plant was not done after {wall_timeout_s:g} s of wall '
                                  f'time (a {self.cfg.duration_s:g} s realtime run): stopped')

    def wall_timeout_s(self):
        """Wall-time bound of a realtime run with a duration [s] (``None``: no bound): three
        times its duration, the monitor's linger and a minute; a loop starved of the CPU (a
        real-time priority process spinning on a small machine) ends instead of hanging.
        """
        if self.cfg.mode != 'realtime' or not self.cfg.duration_s:
            return None
        return 3.0 * self.cfg.duration_s + MONITOR_LINGER_S + 60.0

    def _extra_names(self):
        """The processes besides the nodes (the recorder)."""
        return self.process_names[len(self.node_names):]

    def _check_bags(self):
        """Bad ``record`` / ``replay`` bags fail before anything starts (one-line BagError)."""
        cfg = self.cfg
        if cfg.record:
            from stewart_platform.app.bag.bagio import STORAGES, BagError
            from stewart_platform.app.bag.record import _check_output
            if cfg.record_storage not in STORAGES:
                raise BagError(f'storage {cfg.record_storage!r} is not one of '
                               f'{", ".join(STORAGES)}')
            _check_output(cfg.record, cfg.record_force)
            if cfg.replay and os.path.abspath(cfg.replay) == os.path.abspath(cfg.record):
                raise BagError(f'--record {cfg.record} would replace the --replay bag')
        if cfg.replay:
            from stewart_platform.app.bag.bagio import open_bag
            from stewart_platform.app.bag.play import plan
            with open_bag(cfg.replay) as bag:     # what the player will play, or BagError
                plan(bag, ['pose_command'], namespace=cfg.namespace, follow_clock=True)

    def _plant_done(self):
        """The plant lingers after its last sample (``linger_s``): done is what the monitor saw,
        every sample, or the plant's final diagnostics and then no new sample for
        :data:`DONE_QUIET_S` (a sample the plant never published is not waited for).
        """
        k = max_samples(self.cfg, self.period_s)
        m = self.monitor
        if not k:
            return False
        if len(m.leg_state) >= k:
            return True
        if m.plant_diag.get('message') != 'done':
            self._done_count = None
            return False
        now = time.monotonic()
        if self._done_count != len(m.leg_state):
            self._done_count, self._done_wall = len(m.leg_state), now
        return now - self._done_wall >= DONE_QUIET_S

    def _stop_recorder(self):
        """SIGINT to the recorder once the nodes are stopped: it writes what it received, closes
        the bag and prints its summary (kept in :attr:`record_summary`).
        """
        proc = self.procs.get(RECORDER)
        if proc is None or RECORDER in self.exit_codes:
            return
        self.exit_codes[RECORDER] = stop_process(proc, timeout_s=RECORDER_DRAIN_S + 10.0)
        self.record_summary = self.log_tail(RECORDER)

    def shutdown(self):
        """Stop every node process (SIGINT, SIGTERM, SIGKILL), then the recorder, and close the
        monitor. A run that finished stops the recorder first, while the (lingering) plant's
        writers still hold what the recorder has not taken yet; the pose source goes before it:
        a stream that keeps publishing (a wall-clock source, an external cueing node in its
        place) kept the recorder's drain, which waits for 0.1 s without a message, going for
        its whole 60 s.
        """
        if self.plant_finished:
            source = self.node_names[0]
            proc = self.procs.get(source)
            if proc is not None:
                self.exit_codes[source] = stop_process(proc)
            self._stop_recorder()
        for name in reversed(self.node_names):
            proc = self.procs.get(name)
            if proc is not None and proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        for name in reversed(self.node_names):
            proc = self.procs.get(name)
            if proc is not None:
                self.exit_codes[name] = stop_process(proc, sigint_sent=True)
        self._stop_recorder()
        if self.monitor is not None:
            self.monitor.close()

    def close(self):
        """Remove the temporary log directory."""
        for tmp in (self._tmp, self._params_tmp):
            if tmp is not None:
                tmp.cleanup()
        self._tmp = self._params_tmp = None

    # -- results ------------------------------------------------------------------------------
    def result(self):
        """The :class:`RunResult` of what the monitor recorded."""
        return RunResult.from_bringup(self)


def run(cfg, platform, env=None, on_started=None):
    """Run one bring-up to the end (see :class:`Bringup`); returns the :class:`RunResult`.

    SIGINT and SIGTERM to this process request a clean stop while it runs.

    :param on_started: called with the :class:`Bringup` once every process is started.
    """
    from stewart_platform.app.warmup import warm_up
    warm_up(platform)            # the kernels compiled once here, not in four processes at once
    b = Bringup(cfg, platform, env)
    previous = {}

    def handler(signum, frame):
        b.request_stop()

    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, handler)
    try:
        try:
            if b.start():
                if on_started is not None:
                    on_started(b)
                b.loop(b.wall_timeout_s())
        finally:
            b.shutdown()
        return b.result()
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        b.close()
