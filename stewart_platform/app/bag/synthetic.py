# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Synthetic rosbag2 bags of a run, written as the nodes publish it (no ROS install needed).

:func:`write_run_bag` turns the arrays of an offline run (the closed-loop harness
:func:`stewart_sim.closed_loop.run_closed_loop`, or the identification experiment's heave record)
into a bag with the project's topics, so the bag tools (``stewart bag analyze``, ``stewart bag
identify``), their tests and the benchmark can read what a recording of the nodes would hold:

=========================  ==================================================================
topic                      written
=========================  ==================================================================
``leg_state``              one per sample k, log time ``t_k = k round(T_s 1e9)`` ns, (6, 3)
``joint_states``           (optional, with ``efforts``) one per sample, right after
                           ``leg_state(k)``, stamp and log time ``t_k``: its lengths and
                           velocities, effort = the leg forces
``/clock``                 one per sample, right after ``leg_state``, ``t_k``
``platform_pose``          one per sample (optional), stamp ``t_k``, after ``/clock``
``leg_length_setpoint``    one per sample (optional), log time ``t_k``, written before
                           ``leg_state(k)``: the setpoint the controller used for sample k
``valve_command``          one per sample, log time ``t_k``: the answer to ``leg_state(k)``
                           (applied by the plant over ``[t_{k+d}, t_{k+d+1})``,
                           ``d = control.delay_samples``; the harness's ``command``)
``pose_command``           (optional) stamps and log times as given
``diagnostics``            (optional) ``[(t_ns, [status dict, ...]), ...]``
=========================  ==================================================================

``drop_samples`` leaves samples out of ``leg_state`` and ``joint_states`` (what a recorder
that missed them holds; the other topics keep every sample).

The array layouts are :data:`stewart_platform.ros.topics.ARRAY_DIMS`, the ones the nodes use
(``msg_docs/``).

The messages are encoded in bulk (one template per topic, patched with numpy), not one
``serialize_cdr`` per message, so a 10-minute 1 kHz run writes in seconds.
"""

import numpy as np

from stewart_platform.app.bag import bagio, cdr
from stewart_platform.conventions import BASE_FRAME
from stewart_platform.ros.topics import (
    ARRAY_DIMS,
    CLOCK,
    FLOAT64_ARRAY,
    JOINT_STATE,
    POSE_STAMPED,
)
from stewart_platform.rotations import pose7_of_poses

#: DiagnosticStatus levels (``diagnostic_msgs/DiagnosticStatus``).
LEVELS = {'OK': 0, 'WARN': 1, 'ERROR': 2, 'STALE': 3}


def sample_times_ns(count, period_s):
    """``t_k = k round(T_s 1e9)`` ns, k = 0 .. count-1 (the plant's ``/clock``)."""
    return np.arange(int(count), dtype=np.int64) * int(round(float(period_s) * 1e9))


# -- bulk encoders -----------------------------------------------------------------------------
def _rows(block):
    return [r.tobytes() for r in block]


def array_messages(values, dims):
    """CDR bytes of one Float64MultiArray per row of ``values`` (N, ...) with layout ``dims``."""
    vals = np.ascontiguousarray(values, dtype=np.float64).reshape(len(values), -1)
    n = vals.shape[1]
    template = bagio.array_message(np.zeros(n), dims)
    head = np.frombuffer(template[:len(template) - 8 * n], dtype=np.uint8)
    block = np.empty((vals.shape[0], len(template)), dtype=np.uint8)
    block[:, :head.size] = head
    block[:, head.size:] = vals.view(np.uint8).reshape(vals.shape[0], 8 * n)
    return _rows(block)


def _stamp_block(block, stamp_ns, start=4):
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    sec, nsec = np.divmod(stamp_ns, 1_000_000_000)
    block[:, start:start + 4] = sec.astype('<i4').view(np.uint8).reshape(-1, 4)
    block[:, start + 4:start + 8] = nsec.astype('<u4').view(np.uint8).reshape(-1, 4)


def pose_messages(stamp_ns, pose7, frame_id=BASE_FRAME):
    """CDR bytes of one PoseStamped per row of ``pose7`` (N, 7), stamped ``stamp_ns`` (N,)."""
    pose7 = np.ascontiguousarray(pose7, dtype=np.float64).reshape(-1, 7)
    template = bagio.pose_message(0, [0, 0, 0, 0, 0, 0, 1], frame_id)
    block = np.tile(np.frombuffer(template, dtype=np.uint8), (pose7.shape[0], 1))
    _stamp_block(block, stamp_ns)
    block[:, len(template) - 56:] = pose7.view(np.uint8).reshape(-1, 56)
    return _rows(block)


def joint_state_messages(stamp_ns, position, velocity, effort, frame_id=''):
    """CDR bytes of one legs' JointState per sample: stamps (N,) [ns], position, velocity,
    effort (N, 6) each (:func:`stewart_platform.app.bag.cdr.joint_state_message`).
    """
    from stewart_platform.app.bag.cdr import _joint_state_layout
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64).reshape(-1)
    template = bagio.joint_state_message(0, np.zeros(6), np.zeros(6), np.zeros(6), frame_id)
    _, starts, size = _joint_state_layout(bagio.decode(JOINT_STATE, template))
    block = np.tile(np.frombuffer(template, dtype=np.uint8), (stamp_ns.size, 1))
    _stamp_block(block, stamp_ns)
    for s, v in zip(starts, (position, velocity, effort)):
        v = np.ascontiguousarray(v, dtype=np.float64).reshape(stamp_ns.size, 6)
        block[:, s:s + 48] = v.view(np.uint8).reshape(-1, 48)
    return _rows(block)


def clock_messages(stamp_ns):
    """CDR bytes of one rosgraph_msgs/Clock per time of ``stamp_ns`` (N,)."""
    stamp_ns = np.asarray(stamp_ns, dtype=np.int64)
    template = bagio.clock_message(0)
    block = np.tile(np.frombuffer(template, dtype=np.uint8), (stamp_ns.size, 1))
    _stamp_block(block, stamp_ns)
    return _rows(block)


def _text(v):
    if isinstance(v, (list, tuple, np.ndarray)):
        return '[' + ', '.join(_text(x) for x in v) + ']'
    if isinstance(v, (bool, np.bool_)):
        return str(bool(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return f'{float(v):.6g}'
    return str(v)


def diagnostics_message(stamp_ns, statuses):
    """CDR bytes of a DiagnosticArray.

    :param statuses: dicts ``{'name', 'level' (0-3 or 'OK'/'WARN'/'ERROR'/'STALE'), 'message',
        'hardware_id', 'values': {key: value}}`` (values as the nodes format them: numbers with
        6 significant digits, arrays as ``[a, b, ...]``).
    """
    ts = bagio.typestore()
    t = ts.types
    out = []
    for st in statuses:
        level = st.get('level', 0)
        level = LEVELS[level.upper()] if isinstance(level, str) else int(level)
        out.append(t['diagnostic_msgs/msg/DiagnosticStatus'](
            level=level, name=str(st.get('name', '')), message=str(st.get('message', '')),
            hardware_id=str(st.get('hardware_id', '')),
            values=[t['diagnostic_msgs/msg/KeyValue'](key=str(k), value=_text(v))
                    for k, v in (st.get('values') or {}).items()]))
    msg = t['diagnostic_msgs/msg/DiagnosticArray'](
        header=t['std_msgs/msg/Header'](stamp=cdr.time_message(ts, stamp_ns), frame_id=''),
        status=out)
    return bagio.encode('diagnostic_msgs/msg/DiagnosticArray', msg)


# -- the writer --------------------------------------------------------------------------------
def _topic(namespace, name):
    if name.startswith('/'):
        return name
    ns = namespace.strip('/')
    return f'/{ns}/{name}' if ns else f'/{name}'


def _stamped(arg, what):
    """``(stamp_ns (P,), pose7 (P, 7))`` of a tuple, or of an (P, 7) array (no stamps)."""
    stamps, pose7 = arg
    stamps = np.asarray(stamps, dtype=np.int64).reshape(-1)
    pose7 = np.asarray(pose7, dtype=np.float64)
    if pose7.ndim != 2 or pose7.shape != (stamps.size, 7):
        raise bagio.BagError(f'{what}: poses must be ({stamps.size}, 7), got {pose7.shape}')
    return stamps, pose7


def write_run_bag(path, period_s, leg_state, valve_command, setpoints=None, poses=None,
                  platform_pose=None, diagnostics=None, storage='mcap', force=False, *,
                  feedforward=None, namespace='', clock=True, frame_id=BASE_FRAME,
                  efforts=None, drop_samples=()):
    """Write a run as a bag of the project's topics (see the module docstring for the timing).

    :param path: bag directory to create (refused if it exists, unless ``force``).
    :param period_s: control period T_s [s]; sample k is at ``k round(T_s 1e9)`` ns.
    :param leg_state: (K, 6, 3) length [m], velocity [m/s], blind-end pressure [Pa].
    :param valve_command: (K, 6) commands answering each sample (the harness's ``command``).
    :param setpoints: (K, 6) leg-length setpoints the controller used at each sample [m].
    :param poses: ``(stamp_ns (P,), pose7 (P, 7))`` of ``pose_command`` (x, y, z, quaternion
        x, y, z, w), logged at their stamps.
    :param platform_pose: ground truth: (K, 7) pose7 at the sample times, or ``(stamp_ns,
        pose7)``.
    :param diagnostics: ``[(t_ns, [status dict, ...]), ...]`` (see :func:`diagnostics_message`).
    :param storage: ``'mcap'`` or ``'sqlite3'``.
    :param force: replace an existing ``path``.
    :param feedforward: (K, 6, 2) ``leg_force_feedforward`` per sample (optional).
    :param namespace: namespace of the relative topics (``/clock`` stays absolute).
    :param clock: write ``/clock`` (one per sample).
    :param efforts: (K, 6) leg forces [N]: write ``joint_states`` (one per sample).
    :param drop_samples: sample indices left out of ``leg_state`` and ``joint_states``.
    :returns: ``{topic: messages written}``.
    :raises BagError: on bad shapes or an existing ``path`` without ``force``.
    """
    ls = np.asarray(leg_state, dtype=np.float64)
    if ls.ndim != 3 or ls.shape[1:] != (6, 3):
        raise bagio.BagError(f'leg_state must be (K, 6, 3), got {ls.shape}')
    k = ls.shape[0]
    vc = None if valve_command is None else np.asarray(valve_command, dtype=np.float64)
    if vc is not None and vc.shape != (k, 6):
        raise bagio.BagError(f'valve_command must be ({k}, 6), got {vc.shape}')
    sp = None if setpoints is None else np.asarray(setpoints, dtype=np.float64)
    if sp is not None and sp.shape != (k, 6):
        raise bagio.BagError(f'setpoints must be ({k}, 6), got {sp.shape}')
    ff = None if feedforward is None else np.asarray(feedforward, dtype=np.float64)
    if ff is not None and ff.shape != (k, 6, 2):
        raise bagio.BagError(f'feedforward must be ({k}, 6, 2), got {ff.shape}')
    ef = None if efforts is None else np.asarray(efforts, dtype=np.float64)
    if ef is not None and ef.shape != (k, 6):
        raise bagio.BagError(f'efforts must be ({k}, 6), got {ef.shape}')
    t = sample_times_ns(k, period_s)
    kept = np.ones(k, dtype=bool)
    kept[np.asarray(drop_samples, dtype=np.int64).reshape(-1)] = False
    if platform_pose is not None:
        if isinstance(platform_pose, tuple):
            pp_t, pp = _stamped(platform_pose, 'platform_pose')
        else:
            pp = np.asarray(platform_pose, dtype=np.float64)
            if pp.shape != (k, 7):
                raise bagio.BagError(f'platform_pose must be ({k}, 7), got {pp.shape}')
            pp_t = t
    if poses is not None:
        pc_t, pc = _stamped(poses, 'poses')

    # per topic: (log times, messages); order of writing at equal times = order of this list
    streams = []
    if ff is not None:
        streams.append(('leg_force_feedforward', FLOAT64_ARRAY, t,
                        array_messages(ff, ARRAY_DIMS['leg_force_feedforward'])))
    if sp is not None:
        streams.append(('leg_length_setpoint', FLOAT64_ARRAY, t,
                        array_messages(sp, ARRAY_DIMS['leg_length_setpoint'])))
    streams.append(('leg_state', FLOAT64_ARRAY, t[kept],
                    array_messages(ls[kept], ARRAY_DIMS['leg_state'])))
    if ef is not None:
        streams.append(('joint_states', JOINT_STATE, t[kept],
                        joint_state_messages(t[kept], ls[kept, :, 0], ls[kept, :, 1],
                                             ef[kept])))
    if clock:
        streams.append(('/clock', CLOCK, t, clock_messages(t)))
    if platform_pose is not None:
        streams.append(('platform_pose', POSE_STAMPED, pp_t,
                        pose_messages(pp_t, pp, frame_id)))
    if vc is not None:
        streams.append(('valve_command', FLOAT64_ARRAY, t,
                        array_messages(vc, ARRAY_DIMS['valve_command'])))
    if poses is not None:
        streams.append(('pose_command', POSE_STAMPED, pc_t,
                        pose_messages(pc_t, pc, frame_id)))
    if diagnostics:
        d_t = np.array([int(tn) for tn, _ in diagnostics], dtype=np.int64)
        streams.append(('diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', d_t,
                        [diagnostics_message(tn, sts) for tn, sts in diagnostics]))

    # merge by log time, stable in stream order
    times = np.concatenate([s[2] for s in streams])
    which = np.concatenate([np.full(len(s[2]), i, dtype=np.int64)
                            for i, s in enumerate(streams)])
    index = np.concatenate([np.arange(len(s[2]), dtype=np.int64) for s in streams])
    order = np.lexsort((which, times))
    writer = bagio.BagWriter(path, storage=storage, force=force)
    try:
        topics = []
        for name, msgtype, _, _ in streams:
            topics.append(_topic(namespace, name))
            writer.add_topic(topics[-1], msgtype)
        datas = [s[3] for s in streams]
        write = writer.write
        for tn, w, i in zip(times[order].tolist(), which[order].tolist(), index[order].tolist()):
            write(topics[w], tn, datas[w][i])
    finally:
        writer.close()
    return dict(writer.counts)


def closed_loop_bag(path, platform, result, poses6=None, pose_stamps_ns=None,
                    joint_states=False, **kwargs):
    """Write a :class:`stewart_sim.closed_loop.ClosedLoopResult` as a bag.

    ``joint_states``: write it too, effort = :func:`stewart_sim.backends.leg_forces` of
    each sample (as the plant node publishes it).

    ``leg_state``, ``valve_command`` (the computed commands) and ``leg_length_setpoint`` from the
    result; ``platform_pose`` from its states when they were recorded; ``pose_command`` from
    ``poses6`` (P, 6) (stamped ``pose_stamps_ns``, default the sample times).
    """
    from stewart_sim.plant import pose_of_state
    period = platform.control.sample_period
    truth = None
    if result.states is not None:
        truth = pose7_of_poses(pose_of_state(result.states))
    poses = None
    if poses6 is not None:
        p6 = np.atleast_2d(poses6)
        stamps = sample_times_ns(p6.shape[0], period) if pose_stamps_ns is None \
            else np.asarray(pose_stamps_ns, dtype=np.int64)
        poses = (stamps, pose7_of_poses(p6))
    if joint_states:
        from stewart_sim.backends import leg_forces
        kwargs['efforts'] = np.array([leg_forces(platform, y) for y in result.leg_state])
    return write_run_bag(path, period, result.leg_state, result.command,
                         setpoints=result.setpoint, poses=poses, platform_pose=truth, **kwargs)


def heave_noise_bag(path, platform, duration_s=60.0, seed=1, noise_rms=None, cutoff_hz=None,
                    position_gain_per_s=None, legs='exact', **kwargs):
    """The identification experiment's heave run
    (:mod:`stewart_sim.experiments.noise_identification`) on the nonlinear plant, written as a bag.

    The record's command ``u_k`` is applied over ``[t_k, t_{k+1})``; a controller's answer to
    sample k is applied ``d = control.delay_samples`` samples later, so ``valve_command(k)`` is
    ``u_{k+d}`` (the last ``d`` samples are dropped).

    :returns: ``(counts, record)`` (the experiment's record dict).
    """
    from stewart_sim import sysid as ident
    from stewart_sim.experiments import noise_identification as exp
    from stewart_sim.plant import Plant
    plant = Plant(platform, legs=legs)
    fs = 1.0 / plant.control_period
    n = int(round(duration_s * fs))
    d = exp.DEFAULTS
    noise = ident.lowpass_noise(n, fs, cutoff_hz or d['cutoff_hz'], noise_rms or d['noise_rms'],
                                seed=seed)
    gain = d['position_gain_per_s'] if position_gain_per_s is None else position_gain_per_s
    rec = exp.record(plant, noise, gain)
    delay = int(platform.control.delay_samples)
    keep = n - delay
    ls = np.stack([rec['length'], np.zeros_like(rec['length']), rec['pressure']], axis=2)
    # leg velocities: the plant's own outputs are not in the record; central differences
    ls[:, :, 1] = np.gradient(rec['length'], plant.control_period, axis=0)
    counts = write_run_bag(path, plant.control_period, ls[:keep], rec['command'][delay:],
                           **kwargs)
    return counts, rec
