# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""What ``stewart run`` starts: the run's configuration and each process's command line."""

import os
import sys
from dataclasses import dataclass, field

from stewart_platform.errors import StewartError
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
#: Wall time the plant stays after its last sample for the monitor to take every sample [s].
MONITOR_LINGER_S = 30.0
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
    :param start_timeout_s: wall time for the nodes to come up [s] (generous: four node
        processes starting at once on a loaded 2-core machine took more than 30 s).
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
    :param compose: the plant and the controller in one process on one executor
        (:mod:`stewart_platform.app.bringup.composed`), started as ``plant_node``.
    :param tick: the plant's realtime ``tick`` (``'timer'`` or ``'spin'``: sleep-then-spin).
    :param realtime_priority: ``SCHED_FIFO`` priority of the loop's processes (the plant and
        the controller; the trajectory and kinematics nodes 10 below), set by each process once
        started (``STEWART_RT_PRIORITY``); 0: off.
    :param keep_s: without a duration (until Ctrl-C), the monitor keeps the newest ``keep_s``
        seconds of samples (sim time at the preset's rate) and the figures cover those: a run
        of hours stays within its memory (about 1 MB per second of samples kept).
    :param realtime_cpus: CPUs of the loop's processes (the plant and the controller); every
        other process of the run on the CPUs left (``STEWART_RT_CPUS``); ``()``: every CPU.
    :param cpu_latency_us: a CPU wake-up latency [us] the plant's process holds while it runs
        (``STEWART_RT_CPU_LATENCY_US``; 0: idle CPUs poll); ``None``: no request.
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
    start_timeout_s: float = 120.0
    log_dir: str = None
    record: str = None
    record_storage: str = 'mcap'
    record_force: bool = False
    record_topics: list = None
    replay: str = None
    compose: bool = False
    tick: str = 'timer'
    realtime_priority: int = 0
    realtime_cpus: tuple = ()
    cpu_latency_us: int = None
    keep_s: float = 600.0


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


def monitor_keep(cfg, period_s):
    """Samples the monitor keeps per topic (``None``: every one, a run with a duration)."""
    if cfg.duration_s > 0.0:
        return None
    return max(1, int(round(cfg.keep_s / period_s)))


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


#: Module of the composed plant + controller process (``RunConfig.compose``).
COMPOSED = 'stewart_platform.app.bringup.composed'


def node_names(cfg):
    """The node processes of ``cfg``, in start order (the controller is inside the plant's
    process with ``compose``).
    """
    return tuple(n for n in NODE_NAMES if not (cfg.compose and n == 'controller_node'))


#: The loop's processes: the realtime levers' priority and CPUs are theirs.
LOOP_NODES = ('plant_node', 'controller_node')


def node_priority(cfg, name):
    """``SCHED_FIFO`` priority of process ``name`` (0: off)."""
    if not cfg.realtime_priority:
        return 0
    if name in LOOP_NODES:
        return int(cfg.realtime_priority)
    return max(1, int(cfg.realtime_priority) - 10)


def node_environment(cfg, name):
    """The real-time levers of process ``name`` as the environment variables it reads
    (:mod:`stewart_platform.realtime`): its priority, its CPUs, the plant's latency request.
    """
    from stewart_platform import realtime
    env = {}
    priority = node_priority(cfg, name)
    if priority:
        env[realtime.PRIORITY_ENV] = str(priority)
    if cfg.realtime_cpus:
        rest = set(os.sched_getaffinity(0)).difference(cfg.realtime_cpus)
        cpus = cfg.realtime_cpus if name in LOOP_NODES else rest
        if cpus:
            env[realtime.CPUS_ENV] = realtime.cpu_text(cpus)
    if cfg.cpu_latency_us is not None and name == 'plant_node':
        env[realtime.CPU_LATENCY_ENV] = str(int(cfg.cpu_latency_us))
    return env


def node_command(cfg, name, period_s, params_file=None):
    """The command line of node ``name`` for ``cfg``.

    :param period_s: the preset's control period [s].
    :param params_file: with ``compose``, the file :func:`composed_params_text` was written to
        (the composed process's own parameters; required for its command line).
    """
    if name == 'trajectory_node' and cfg.replay:
        return player_command(cfg)
    if name == 'plant_node' and cfg.compose:
        if params_file is None:
            raise ValueError('the composed process needs its parameter file (params_file)')
        return [sys.executable, '-m', COMPOSED] + ros_args(cfg) + ['--params-file',
                                                                   str(params_file)]
    module = dict(NODES)[name]
    args = [sys.executable, '-m', module] + ros_args(cfg)
    for key, value in _node_params(cfg, name, period_s):
        args += ['-p', f'{key}:={value}']
    return args


def composed_params_text(cfg, period_s):
    """The parameter file (YAML text) of the composed plant + controller process: each node's
    own parameters under ``/**/<node name>`` (:func:`params_file_text`).

    :raises StewartError: for a value that is not one YAML scalar or flow sequence.
    """
    return params_file_text({node: _node_params(cfg, node, period_s)
                             for node in ('controller_node', 'plant_node')})


def params_file_text(node_params):
    """A parameter file (YAML text) with each node's parameters under ``/**/<node name>``.

    A command-line rule ``-p plant_node:mode:=realtime`` is matched against the node's fully
    qualified name, so under a namespace (``/run/plant_node``) it reaches no node of a composed
    process and the plant silently ran with its defaults (lockstep); the wildcard key matches in
    any namespace. Each value is written as its command-line text, so rcl types it as it types
    a ``-p`` value; a node without parameters gets no entry.

    :param node_params: ``{node name: [(parameter name, value text)]}``.
    :raises StewartError: for a value that is not one YAML scalar or flow sequence.
    """
    import yaml
    lines = []
    for node, params in node_params.items():
        params = list(params)
        if not params:
            continue
        lines += [f'/**/{node}:', '  ros__parameters:']
        lines += [f'    {key}: {value}' for key, value in params]
        try:
            got = yaml.safe_load('\n'.join(f'{k}: {v}' for k, v in params)) or {}
        except yaml.YAMLError:
            got = None
        if not isinstance(got, dict) or sorted(got) != sorted(k for k, _ in params):
            raise StewartError(f'a parameter value of {node} is not one YAML value: '
                               f'{", ".join(f"{k}:={v}" for k, v in params)}')
    return '\n'.join(lines) + '\n'


def _node_params(cfg, name, period_s):
    """``[(name, value text)]`` of node ``name``'s own parameters for ``cfg``."""
    params = []
    if name != 'plant_node' and 'use_sim_time' not in dict(cfg.extra_params.get(name, ())):
        params.append(('use_sim_time', 'true'))
    if name == 'trajectory_node':
        rate = 1.0 / (period_s * cfg.sync_every) if cfg.sync else cfg.trajectory_rate_hz
        params += [('generator', 'sine'), ('axis', cfg.axis),
                   ('amplitude', _ros_float(cfg.amplitude)),
                   ('frequency_hz', _ros_float(cfg.frequency_hz)),
                   ('rate_hz', _ros_float(rate)), ('time_origin', 'zero')]
    elif name == 'kinematics_node' and cfg.sync and cfg.sync_every > 1:
        # --sync-every N: one setpoint per pose, held by the controller over N samples
        params.append(('interpolation', 'none'))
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
        # a writer that exits takes the samples its readers have not taken yet with it: the
        # plant stays until the monitor (and the recorder, which may lag) has every sample
        params.append(('linger_s', _ros_float(RECORDER_DRAIN_S + 10.0 if cfg.record
                                              else MONITOR_LINGER_S)))
        params += [('mode', cfg.mode), ('max_samples', str(max_samples(cfg, period_s))),
                   ('start_delay_s', _ros_float(cfg.start_delay_s)),
                   ('wait_for_subscribers', str(n_state)),
                   ('wait_for_clock_subscribers', str(n_clock))]
        if cfg.tick != 'timer':
            params.append(('tick', cfg.tick))
    params += list(cfg.extra_params.get(name, ()))
    return params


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
               'joint_states': int(_flag(cfg, 'plant_node', 'publish_joint_states')),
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
