# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Bring-up: the four nodes as separate processes, a monitor, and the tracking figures.

:func:`run` starts ``trajectory_node``, ``kinematics_node`` and ``controller_node`` (each
``python -m <module>`` in a session of its own), waits until the graph shows them connected,
then starts ``plant_node`` (``max_samples`` from the duration, so it stops by itself) and records
``leg_state``, ``platform_pose``, ``valve_command`` and ``diagnostics`` with a :class:`Monitor`
node of its own. At the end (the plant done, a stop request, or a node that died) every process
gets SIGINT to its process group, then SIGTERM and SIGKILL after timeouts.

Every node runs with ``use_sim_time`` (the plant's ``/clock``, in both modes); with a namespace
``/clock`` is remapped to ``<ns>/clock`` on every node, the monitor included. Two set-ups:

* default: the trajectory at ``trajectory_rate_hz`` (100 Hz) without ``sync_setpoints``: a
  lockstep sample needs only the plant -> controller -> plant round trip;
* ``sync=True``: the trajectory at the plant rate / ``sync_every`` and ``sync_setpoints`` (the
  controller waits for the new setpoint on every ``sync_every``-th sample); in lockstep the leg
  states then equal :func:`stewart_sim.closed_loop.run_closed_loop` bit for bit
  (:func:`reference_setpoints`). ``sync_every=10`` (poses at 100 Hz) is deterministic at about
  the speed of the default (0.98 against 0.90 ms per sample, measured).

Bags (:mod:`stewart_platform.app.bag`):

* ``record=BAG``: the recorder (``python -m stewart_platform.app.bag.record BAG --use-sim-time
  --wait-for ...``) starts first. It subscribes the run's ``/clock`` only once its readers hear
  every publisher of the run (:func:`expected_publishers`), and the plant's start gate counts
  that subscription (and its leg_state one), so sample 0 is recorded. After the plant is done
  and the other nodes are stopped, it gets SIGINT: it writes what its readers still hold, closes
  the bag and prints one line of counts (:attr:`RunResult.record_summary`); its exit status is
  ``exit_codes['bag_record']``.
* ``replay=BAG``: ``python -m stewart_platform.app.bag.play BAG --topics pose_command
  --follow-clock`` takes the trajectory node's place: it publishes the recorded poses on each
  ``/clock`` by header stamp, exactly as the trajectory node does, so with ``sync`` the leg
  states of a replayed ``sync`` recording equal the recorded ones bit for bit. The figures
  still compare against the sine of ``cfg``.

The tracking error is ``l_d(t_k) - l(t_k)`` with ``l_d`` the inverse kinematics of the desired
pose at the sample time (the trajectory node's :class:`~stewart_control.setpoint.PoseSource`
with the same parameters), ``l`` the measured lengths of ``leg_state``.
"""

import math
import os
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stewart_platform.conventions import LEG_NAMES
from stewart_platform.errors import StewartError
from stewart_platform.ros.dds import use_fastdds_profile
from stewart_platform.ros.topics import PROJECT_TOPICS, clock_topic, resolve_topic

#: (executable, module) of the four nodes, in start order.
NODES = (('trajectory_node', 'stewart_control.trajectory_node'),
         ('kinematics_node', 'stewart_control.kinematics_node'),
         ('controller_node', 'stewart_control.controller_node'),
         ('plant_node', 'stewart_sim.plant_node'))
NODE_NAMES = tuple(n for n, _ in NODES)
#: With ``sync``: the controller's ``sync_timeout_s`` and the lockstep plant's
#: ``command_timeout_s`` [s] (wall clock; a pause this long breaks determinism).
SYNC_TIMEOUT_S = 2.0
SYNC_COMMAND_TIMEOUT_S = 5.0
#: Exit status of ``stewart run`` when a node fails to start or dies.
EXIT_NODE_FAILED = 1
#: Process name of the recorder (with ``RunConfig.record``).
RECORDER = 'bag_record'
#: Wall time the recorder may take after its SIGINT to write what it already received [s].
RECORDER_DRAIN_S = 60.0


class NodeFailedError(StewartError, RuntimeError):
    """A node process exited early or did not come up in time."""


@dataclass
class RunConfig:
    """What :func:`run` starts.

    :param preset_file: preset YAML (``/**: ros__parameters:`` layout) given to every node.
    :param mode: ``'lockstep'`` or ``'realtime'`` (the plant's ``mode``).
    :param duration_s: sim time to run [s] (0: until :meth:`Bringup.request_stop`).
    :param namespace: namespace of every node (``''``: none); moves ``/clock`` too.
    :param executor: ``'single'`` or ``'events'``, for every node and the monitor.
    :param axis: axis of the sine.
    :param amplitude: sine amplitude [m or rad].
    :param frequency_hz: sine frequency [Hz].
    :param sync: trajectory at the plant rate / ``sync_every`` plus ``sync_setpoints``
        (deterministic).
    :param sync_every: with ``sync``: plant samples per trajectory sample (1: every sample).
    :param trajectory_rate_hz: rate of ``pose_command`` without ``sync`` [Hz].
    :param start_delay_s: the plant's ``start_delay_s`` (lockstep) [s].
    :param extra_params: ``{node: [(name, value_text), ...]}`` extra ``-p name:=value``.
    :param raw: the monitor keeps ``leg_state`` as the bytes on the wire (else decoded).
    :param start_timeout_s: wall time for the nodes to come up [s].
    :param log_dir: where each node's output goes (default: a temporary directory).
    :param record: record the run into this rosbag2 bag (``python -m
        stewart_platform.app.bag.record ... --use-sim-time``, started first and counted by the
        plant's start gate, stopped with SIGINT after the other nodes).
    :param record_storage: ``'mcap'`` or ``'sqlite3'``.
    :param record_force: replace an existing ``record`` bag.
    :param record_topics: topics to record (default: every project topic).
    :param replay: a bag whose ``pose_command`` replaces ``trajectory_node`` (``python -m
        stewart_platform.app.bag.play BAG --topics pose_command --follow-clock``): published on
        each ``/clock`` by header stamp, as the trajectory node does.
    """

    preset_file: str
    mode: str = 'lockstep'
    duration_s: float = 0.0
    namespace: str = ''
    executor: str = 'events'
    axis: str = 'x'
    amplitude: float = 0.05
    frequency_hz: float = 1.0
    sync: bool = False
    sync_every: int = 1
    trajectory_rate_hz: float = 100.0
    start_delay_s: float = 0.5
    extra_params: dict = field(default_factory=dict)
    raw: bool = False
    start_timeout_s: float = 30.0
    log_dir: str = None
    record: str = None
    record_storage: str = 'mcap'
    record_force: bool = False
    record_topics: list = None
    replay: str = None


def _ros_float(value):
    text = repr(float(value))
    return text if any(c in text for c in '.en') else text + '.0'


def ros_args(cfg):
    """ROS arguments shared by every node: namespace, /clock remap, preset, executor."""
    args = ['--ros-args']
    ns = cfg.namespace.strip('/')
    if ns:
        args += ['-r', f'__ns:=/{ns}', '-r', f'/clock:={clock_topic(ns)}']
    args += ['--params-file', str(cfg.preset_file), '-p', f'executor:={cfg.executor}']
    return args


def max_samples(cfg, period_s):
    """The plant's ``max_samples`` for ``cfg.duration_s`` (0: unlimited)."""
    if cfg.duration_s <= 0.0:
        return 0
    return max(1, int(round(cfg.duration_s / period_s)))


def _flag(cfg, node, name, default=True):
    """A bool parameter of ``node`` as ``cfg.extra_params`` sets it (else ``default``)."""
    value = dict(cfg.extra_params.get(node, ())).get(name)
    if value is None:
        return default
    return value.strip().lower() not in ('false', '0', 'no', 'off')


def node_command(cfg, name, period_s):
    """The command line of node ``name`` for ``cfg``.

    :param period_s: the preset's control period [s].
    """
    if name == 'trajectory_node' and cfg.replay:
        return player_command(cfg)
    module = dict(NODES)[name]
    args = [sys.executable, '-m', module] + ros_args(cfg)
    params = []
    if name != 'plant_node' and 'use_sim_time' not in dict(cfg.extra_params.get(name, ())):
        params.append(('use_sim_time', 'true'))
    if name == 'trajectory_node':
        rate = 1.0 / (period_s * cfg.sync_every) if cfg.sync else cfg.trajectory_rate_hz
        params += [('generator', 'sine'), ('axis', cfg.axis),
                   ('amplitude', _ros_float(cfg.amplitude)),
                   ('frequency_hz', _ros_float(cfg.frequency_hz)),
                   ('rate_hz', _ros_float(rate)), ('time_origin', 'zero')]
    elif name == 'controller_node':
        params.append(('sync_setpoints', 'true' if cfg.sync else 'false'))
        if cfg.sync:      # generous wall-clock waits: a loaded machine must not break sync
            params += [('sync_timeout_s', _ros_float(SYNC_TIMEOUT_S)),
                       ('sync_every_n', str(int(cfg.sync_every)))]
    elif name == 'plant_node':
        # the plant starts once the controller, the monitor (and the kinematics node unless
        # estimate_pose is off) hear leg_state, and the trajectory node and the three sim-time
        # clocks hear /clock
        n_state = 2 + _flag(cfg, 'kinematics_node', 'estimate_pose')
        if cfg.replay:      # the player: one /clock subscription of its own, no sim time
            n_clock = sum(_flag(cfg, n, 'use_sim_time') for n in NODE_NAMES[1:3]) + 1
        else:
            n_clock = sum(_flag(cfg, n, 'use_sim_time') for n in NODE_NAMES[:3]) + \
                _flag(cfg, 'trajectory_node', 'use_sim_time')
        if cfg.record:      # the recorder's subscriptions, and its use_sim_time clock
            recorded = recorded_topics(cfg)
            n_state += resolve_topic('leg_state', cfg.namespace) in recorded
            n_clock += 1 + (clock_topic(cfg.namespace) in recorded)
        if cfg.sync and cfg.mode == 'lockstep':
            params.append(('command_timeout_s', _ros_float(SYNC_COMMAND_TIMEOUT_S)))
        if cfg.record:      # the recorder may lag: the plant's writers stay until it is done
            params.append(('linger_s', _ros_float(RECORDER_DRAIN_S + 10.0)))
        params += [('mode', cfg.mode), ('max_samples', str(max_samples(cfg, period_s))),
                   ('start_delay_s', _ros_float(cfg.start_delay_s)),
                   ('wait_for_subscribers', str(n_state)),
                   ('wait_for_clock_subscribers', str(n_clock))]
    params += list(cfg.extra_params.get(name, ()))
    for key, value in params:
        args += ['-p', f'{key}:={value}']
    return args


def recorded_topics(cfg):
    """Fully qualified names the recorder of ``cfg`` records."""
    names = cfg.record_topics or [n for n, _ in PROJECT_TOPICS]
    return {resolve_topic(n, cfg.namespace) for n in names}


def recorder_command(cfg):
    """The command line of the recorder for ``cfg.record`` (sim time, the run's namespace)."""
    args = [sys.executable, '-m', 'stewart_platform.app.bag.record', str(cfg.record),
            '--storage', cfg.record_storage, '--use-sim-time', '--executor', cfg.executor,
            '--drain', _ros_float(RECORDER_DRAIN_S)]
    if cfg.namespace.strip('/'):
        args += ['--namespace', cfg.namespace]
    if cfg.record_force:
        args.append('--force')
    if cfg.record_topics:
        args += ['--topics', *cfg.record_topics]
    wait = expected_publishers(cfg)
    if clock_topic(cfg.namespace) in recorded_topics(cfg) and wait:
        args += ['--wait-for', *(f'{t}={n}' for t, n in wait.items())]
    return args


def expected_publishers(cfg):
    """``{recorded topic: publishers}`` of the run's nodes (the recorder's ``--wait-for``).

    The recorder subscribes the run's ``/clock`` only once it hears all of them, and the
    plant's start gate counts that subscription: a reader that matches a writer late misses
    its first samples for good (KEEP_LAST 10 writers), so this is what makes "no sample
    missed" hold.
    """
    publish = {'pose_command': 1, 'leg_length_setpoint': 1, 'valve_command': 1,
               'leg_state': 1,
               'platform_pose': int(_flag(cfg, 'plant_node', 'publish_pose')),
               'platform_pose_estimate': int(_flag(cfg, 'kinematics_node', 'estimate_pose')),
               'leg_force_feedforward': int(_flag(cfg, 'kinematics_node', 'publish_feedforward',
                                                  False)),
               'diagnostics': 3 if cfg.replay else 4}
    recorded = recorded_topics(cfg)
    return {name: n for name, n in publish.items()
            if n > 0 and resolve_topic(name, cfg.namespace) in recorded}


def player_command(cfg):
    """The command line of the player that replaces ``trajectory_node`` for ``cfg.replay``."""
    args = [sys.executable, '-m', 'stewart_platform.app.bag.play', str(cfg.replay),
            '--topics', 'pose_command', '--follow-clock', '--executor', cfg.executor]
    if cfg.namespace.strip('/'):
        args += ['--namespace', cfg.namespace]
    return args


def pose_source(cfg, platform):
    """The trajectory node's :class:`PoseSource` for ``cfg`` (the desired poses)."""
    from stewart_control.setpoint import PoseSource
    return PoseSource('sine', platform.geometry.home_pose, axis=cfg.axis,
                      amplitude=cfg.amplitude, frequency_hz=cfg.frequency_hz, phase_rad=0.0,
                      smooth_start_s=0.0)


def reference_setpoints(cfg, platform, k_total):
    """Setpoints (K, 6) [m] the controller uses at samples ``0..K-1`` (with ``sync``).

    ``leg_lengths(geometry, roundtrip_pose(source.pose_at(j T_ns 1e-9)))`` with ``j`` = ``k``
    rounded down to a multiple of ``sync_every``: exactly what the trajectory and kinematics
    nodes compute for the last grid sample, held in between.
    """
    from stewart_platform.ros import messages as ros_io
    from stewart_platform.kinematics import leg_lengths
    src = pose_source(cfg, platform)
    period_ns = int(round(platform.control.sample_period * 1e9))
    n = int(cfg.sync_every)
    grid = [leg_lengths(platform.geometry, ros_io.roundtrip_pose(
        src.pose_at(j * period_ns * 1e-9))) for j in range(0, k_total, n)]
    return np.repeat(np.array(grid), n, axis=0)[:k_total]


def desired_lengths(cfg, platform, t_s):
    """Leg lengths (K, 6) [m] of the desired pose at times ``t_s`` (K,) [s]."""
    from stewart_platform.kinematics import leg_lengths
    src = pose_source(cfg, platform)
    return np.array([leg_lengths(platform.geometry, src.pose_at(t)) for t in t_s])


class Monitor:
    """A node in a private context that records a platform's topics.

    :param namespace: the platform's namespace (``''``: none).
    :param executor: ``'single'`` or ``'events'``.
    :param raw: the run's result keeps the ``leg_state`` wire bytes too.

    ``leg_state`` and ``valve_command`` are kept as the bytes on the wire (``raw=True``
    subscriptions) and decoded after the run: the monitor costs the loop little CPU.
    """

    def __init__(self, namespace='', executor='events', raw=False):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from rclpy.signals import SignalHandlerOptions
        from std_msgs.msg import Float64MultiArray

        from stewart_platform.ros import qos
        from stewart_platform.ros import messages as ros_io
        self._rclpy = rclpy
        self._ros_io = ros_io
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context,
                   signal_handler_options=SignalHandlerOptions.NO)
        ns = namespace.strip('/')
        self.ns = f'/{ns}' if ns else ''
        self.node = rclpy.create_node(
            'stewart_run_monitor', namespace=self.ns or '/', context=self.context,
            cli_args=['--ros-args', '-r', f'/clock:={clock_topic(ns)}'])
        from stewart_platform.ros import runtime
        self.executor = runtime.make_executor(executor, self.context)
        self.executor.add_node(self.node)
        self.raw = raw
        self.leg_state = []            # wire bytes
        self.valve_command = []        # wire bytes
        self.leg_state_wall = []       # arrival wall time [s]
        self.pose = []                 # (stamp ns, x, y, z)
        self.plant_diag = {}
        self.plant_diag_level = None
        node = self.node
        # a deep reader history: the monitor is not paced by the loop and may lag behind it
        deep = qos.DEEP_READER
        node.create_subscription(Float64MultiArray, 'leg_state', self._on_leg_state, deep,
                                 raw=True)
        node.create_subscription(PoseStamped, 'platform_pose', self._on_pose, deep)
        node.create_subscription(Float64MultiArray, 'valve_command',
                                 self.valve_command.append, deep, raw=True)
        node.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag, qos.DIAGNOSTICS)

    def topic(self, name):
        """Fully qualified name of the platform's relative topic ``name``."""
        return f'{self.ns}/{name}'

    def _on_leg_state(self, msg):
        self.leg_state_wall.append(time.monotonic())
        self.leg_state.append(msg)

    def _on_pose(self, msg):
        p = msg.pose.position
        self.pose.append((self._ros_io.stamp_to_ns(msg.header.stamp), p.x, p.y, p.z))

    def _on_diag(self, msg):
        for st in msg.status:
            if st.name.endswith(': plant'):
                self.plant_diag = {kv.key: kv.value for kv in st.values}
                self.plant_diag_level = int.from_bytes(st.level, 'little') \
                    if isinstance(st.level, bytes) else int(st.level)
                self.plant_diag['message'] = st.message

    def leg_state_arrays(self):
        """Recorded ``leg_state`` as (K, 6, 3) [m, m/s, Pa]."""
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import Float64MultiArray
        return np.array([self._ros_io.read_leg_state(
            deserialize_message(b, Float64MultiArray), allow_nonfinite=True)
            for b in self.leg_state]).reshape(-1, 6, 3)

    def valve_command_arrays(self):
        """Recorded ``valve_command`` values, a list of arrays (any length, as sent)."""
        from rclpy.serialization import deserialize_message
        from std_msgs.msg import Float64MultiArray
        return [np.asarray(deserialize_message(b, Float64MultiArray).data, dtype=np.float64)
                for b in self.valve_command]

    def count(self, topic, publishers):
        """Publishers (or subscriptions) of the platform's relative ``topic`` in the graph."""
        name = self.topic(topic) if not topic.startswith('/') else topic
        return self.node.count_publishers(name) if publishers else \
            self.node.count_subscribers(name)

    def spin_for(self, seconds, step=0.01):
        """Spin the monitor for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while True:
            self.executor.spin_once(timeout_sec=step)
            if time.monotonic() >= end:
                return

    def close(self):
        """Destroy the node and shut the context down (the recordings stay)."""
        if self.node is None:
            return
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown(timeout_sec=1.0)
        self._rclpy.try_shutdown(context=self.context)
        self.node = None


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
        self.plant_finished = False
        self.exit_codes = {}
        self.record_summary = None

    # -- processes ----------------------------------------------------------------------------
    def _spawn(self, name):
        log = open(self.log_dir / f'{name}.log', 'wb')
        command = recorder_command(self.cfg) if name == RECORDER else \
            node_command(self.cfg, name, self.period_s)
        try:
            self.procs[name] = subprocess.Popen(
                command, stdin=subprocess.DEVNULL,
                stdout=log, stderr=subprocess.STDOUT, env=self.env, start_new_session=True)
        finally:
            log.close()

    def label(self, name):
        """How errors name process ``name`` (the player stands in for trajectory_node)."""
        if name == 'trajectory_node' and self.cfg.replay:
            return 'bag_play (replacing trajectory_node)'
        return name

    @property
    def process_names(self):
        """The node names, and the recorder's with ``record``."""
        return NODE_NAMES + ((RECORDER,) if self.cfg.record else ())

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
        self.monitor = Monitor(cfg.namespace, cfg.executor, cfg.raw)
        end = time.monotonic() + cfg.start_timeout_s
        if cfg.record:
            # first: the plant's start gate counts its leg_state and /clock subscriptions
            self._spawn(RECORDER)
        if cfg.sync:
            # the setpoint chain must be connected before sample 0 (the plant's gate sees only
            # its own endpoints): start the plant once the graph shows it
            for name in NODE_NAMES[:3]:
                self._spawn(name)
            m = self.monitor
            chain = [('pose_command', True), ('pose_command', False),
                     ('leg_length_setpoint', True), ('leg_length_setpoint', False)]
            while not all(m.count(topic, pub) >= 1 for topic, pub in chain):
                self._check_alive(NODE_NAMES[:3] + self.process_names[4:])
                if self.stop_requested:
                    return False
                if time.monotonic() > end:
                    raise NodeFailedError(f'the setpoint chain was not connected within '
                                          f'{cfg.start_timeout_s:g} s of the start')
                m.executor.spin_once(timeout_sec=0.02)
            self._spawn('plant_node')
        else:
            for name in NODE_NAMES:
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
            self._check_alive(NODE_NAMES[:3] + self.process_names[4:])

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
        """With ``record`` the plant lingers after its last sample: done is what the monitor
        saw (every sample, or the plant's final diagnostics)."""
        k = max_samples(self.cfg, self.period_s)
        m = self.monitor
        return bool(self.cfg.record and k and (len(m.leg_state) >= k or
                                               m.plant_diag.get('message') == 'done'))

    def _stop_recorder(self):
        """SIGINT to the recorder once the nodes are stopped: it writes what it received, closes
        the bag and prints its summary (kept in :attr:`record_summary`)."""
        proc = self.procs.get(RECORDER)
        if proc is None or RECORDER in self.exit_codes:
            return
        self.exit_codes[RECORDER] = stop_process(proc, timeout_s=RECORDER_DRAIN_S + 10.0)
        self.record_summary = self.log_tail(RECORDER)

    def shutdown(self):
        """Stop every node process (SIGINT, SIGTERM, SIGKILL), then the recorder, and close the
        monitor. A run that finished stops the recorder first, while the (lingering) plant's
        writers still hold what the recorder has not taken yet."""
        if self.plant_finished:
            self._stop_recorder()
        for name in reversed(NODE_NAMES):
            proc = self.procs.get(name)
            if proc is not None and proc.poll() is None:
                try:
                    os.killpg(proc.pid, signal.SIGINT)
                except ProcessLookupError:
                    pass
        for name in reversed(NODE_NAMES):
            proc = self.procs.get(name)
            if proc is not None:
                self.exit_codes[name] = stop_process(proc, sigint_sent=True)
        self._stop_recorder()
        if self.monitor is not None:
            self.monitor.close()

    def close(self):
        """Remove the temporary log directory."""
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    # -- results ------------------------------------------------------------------------------
    def result(self):
        """The :class:`RunResult` of what the monitor recorded."""
        return RunResult.from_bringup(self)


@dataclass
class RunResult:
    """What a run recorded, and the tracking figures.

    :param leg_state: (K, 6, 3) recorded leg states, sample ``k`` at ``t_k = k T_s``.
    :param leg_state_raw: the wire bytes of each (with ``raw``), else ``None``.
    :param t: sample times (K,) [s].
    :param error: ``l_d(t_k) - l(t_k)`` (K, 6) [m].
    :param pose: (P, 4) platform_pose stamps [s] and x, y, z [m].
    :param wall_s: wall time from the first to the last leg_state received [s].
    :param plant_diag: the plant's last diagnostics key/values.
    :param command_abs_max: largest |valve command| seen.
    :param exit_codes: each node's exit status.
    :param arrival_s: monotonic arrival time of each leg_state at the monitor (K,) [s].
    :param record_summary: the recorder's last line (with ``record``), else ``None``.
    :param valve_command_raw: the wire bytes of each valve_command (with ``raw``), else ``None``.
    """

    leg_state: np.ndarray
    leg_state_raw: list
    t: np.ndarray
    error: np.ndarray
    pose: np.ndarray
    x_error: np.ndarray
    wall_s: float
    period_s: float
    plant_diag: dict
    command_abs_max: float
    commands: int
    exit_codes: dict
    cfg: RunConfig
    arrival_s: np.ndarray = None
    record_summary: str = None
    valve_command_raw: list = None

    @classmethod
    def from_bringup(cls, b):
        """The result of what ``b``'s monitor recorded."""
        m = b.monitor
        empty = np.zeros((0, 6, 3))
        if m is None:
            return cls(empty, None, np.zeros(0), np.zeros((0, 6)), np.zeros((0, 4)),
                       np.zeros(0), 0.0, b.period_s, {}, 0.0, 0, dict(b.exit_codes), b.cfg,
                       np.zeros(0), b.record_summary, None)
        ys = m.leg_state_arrays() if m.leg_state else empty
        t = np.arange(len(ys)) * b.period_s
        error = desired_lengths(b.cfg, b.platform, t) - ys[:, :, 0] if len(ys) else \
            np.zeros((0, 6))
        pose = np.array(m.pose, dtype=np.float64).reshape(-1, 4)
        if len(pose):
            pose[:, 0] = pose[:, 0] * 1e-9
        axis = 'xyz'.index(b.cfg.axis) if b.cfg.axis in 'xyz' else None
        x_error = np.zeros(0)
        if axis is not None and len(pose):
            src = pose_source(b.cfg, b.platform)
            x_d = np.array([src.pose_at(ts)[axis] for ts in pose[:, 0]])
            x_error = x_d - pose[:, 1 + axis]
        cmds = m.valve_command_arrays()
        cmd_max = max((float(np.max(np.abs(c))) for c in cmds if c.size), default=0.0)
        w = m.leg_state_wall
        wall = w[-1] - w[0] if len(w) > 1 else 0.0
        return cls(ys, list(m.leg_state) if m.raw else None, t, error, pose, x_error, wall,
                   b.period_s, dict(m.plant_diag), cmd_max, len(cmds),
                   dict(b.exit_codes), b.cfg, np.array(w), b.record_summary,
                   list(m.valve_command) if m.raw else None)

    @property
    def samples(self):
        """Number of leg_state samples recorded."""
        return len(self.leg_state)

    @property
    def sim_s(self):
        """Sim time covered [s]."""
        return max(0, self.samples - 1) * self.period_s

    @property
    def wall_per_sample_s(self):
        """Mean wall time per sample [s]."""
        return self.wall_s / (self.samples - 1) if self.samples > 1 else math.nan

    @property
    def realtime_factor(self):
        """Sim time over wall time (> 1: faster than real time)."""
        return self.sim_s / self.wall_s if self.wall_s > 0 else math.nan

    def figures(self):
        """The tracking figures as a dict (SI units)."""
        e = self.error
        settle = self.t >= min(1.0 / self.cfg.frequency_hz, 0.5 * self.sim_s) \
            if self.samples else np.zeros(0, bool)
        xe = self.x_error
        xs = self.pose[:, 0] >= min(1.0 / self.cfg.frequency_hz, 0.5 * self.sim_s) \
            if len(self.pose) else np.zeros(0, bool)
        out = {'samples': self.samples, 'sim_s': self.sim_s, 'wall_s': self.wall_s,
               'wall_per_sample_s': self.wall_per_sample_s,
               'realtime_factor': self.realtime_factor,
               'leg_rms_error_m': (np.sqrt(np.mean(e ** 2, axis=0)).tolist()
                                   if len(e) else []),
               'leg_peak_error_m': np.max(np.abs(e), axis=0).tolist() if len(e) else [],
               'x_error_amplitude_m': (float(0.5 * (xe[xs].max() - xe[xs].min()))
                                       if np.any(xs) else math.nan),
               'x_error_peak_m': float(np.max(np.abs(xe))) if len(xe) else math.nan,
               'command_abs_max': self.command_abs_max, 'commands': self.commands,
               'exit_codes': self.exit_codes}
        for key in ('period median [s]', 'period p99 [s]', 'period max [s]', 'missed deadlines',
                    'missed deadlines (run)', 'late commands', 'timeouts'):
            if key in self.plant_diag:
                out['plant ' + key] = self.plant_diag[key]
        if self.cfg.record:
            out['record'] = {'bag': str(self.cfg.record), 'storage': self.cfg.record_storage,
                             'exit_code': self.exit_codes.get(RECORDER),
                             'summary': self.record_summary}
        if self.cfg.replay:
            out['replay'] = str(self.cfg.replay)
        return out


def format_figures(fig, mode):
    """Text lines of :meth:`RunResult.figures`."""
    lines = [f'{fig["samples"]} samples, {fig["sim_s"]:.3f} s sim time in {fig["wall_s"]:.2f} s '
             f'wall ({mode}): {1e3 * fig["wall_per_sample_s"]:.3f} ms per sample, real-time '
             f'factor {fig["realtime_factor"]:.2f}']
    if fig['leg_rms_error_m']:
        lines.append('leg      ' + ''.join(f'{c:>10}' for c in LEG_NAMES))
        lines.append('RMS [mm] ' + ''.join(f'{1e3 * v:10.4f}' for v in fig['leg_rms_error_m']))
        lines.append('peak [mm]' + ''.join(f'{1e3 * v:10.4f}' for v in fig['leg_peak_error_m']))
    lines.append(f'x error amplitude {1e3 * fig["x_error_amplitude_m"]:.4f} mm (after the first '
                 f'period), peak {1e3 * fig["x_error_peak_m"]:.4f} mm')
    lines.append(f'valve commands: {fig["commands"]}, max |u| = {fig["command_abs_max"]:.4f}')
    stats = [f'{k[6:]} = {v}' for k, v in fig.items() if k.startswith('plant ')]
    if stats:
        lines.append('plant: ' + ', '.join(stats))
    if fig.get('replay'):
        lines.append(f'pose_command replayed from {fig["replay"]}')
    rec = fig.get('record')
    if rec:
        lines.append(rec['summary'] or f'recorder exited with status {rec["exit_code"]}')
        if rec['exit_code'] != 0:
            lines.append(f'recorder exited with status {rec["exit_code"]}')
    return lines


def run(cfg, platform, env=None, on_started=None):
    """Run one bring-up to the end (see :class:`Bringup`); returns the :class:`RunResult`.

    SIGINT and SIGTERM to this process request a clean stop while it runs.

    :param on_started: called with the :class:`Bringup` once every process is started.
    """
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
                b.loop()
        finally:
            b.shutdown()
        return b.result()
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        b.close()
