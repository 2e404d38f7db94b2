# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart bag analyze``: tracking, pressures, spool usage and events of a recorded run.

ROS-free: reads the bag with :mod:`stewart_platform.app.bag.bagio` (the ``rosbags`` library).

What is computed (``msg_docs/`` for every topic):

* **Sample times** of ``leg_state`` (it has no stamp; :mod:`stewart_platform.app.stamps`):
  the stamp of its ``joint_states`` companion (the same lengths and velocities, bit for bit);
  a ``leg_state`` whose companion is not in the bag is left out (counted). Without
  ``joint_states`` (older bags, ``publish_joint_states`` false): when the bag holds as many
  ``/clock`` messages as ``leg_state`` messages (lockstep: one ``/clock`` right after each
  sample), sample i is at ``/clock`` i, exactly; otherwise at its log time. The summary names
  the time base (``time_source``).
* **Missed samples**: with stamps (``joint_states`` or ``/clock``), the samples of the preset's
  control period between the first and the last sample time against those in the bag
  (``coverage``: expected, received, missed, gaps); unknown with log times.
* **Leg tracking**: the setpoint as the controller saw it (the latest ``leg_length_setpoint``
  logged at or before the sample) minus the measured length: RMS and peak per leg. And the
  desired lengths from the inverse kinematics of ``pose_command``, interpolated by its header
  stamps at the sample times (position linearly, orientation by slerp; samples outside the
  stamps' span are left out), minus the measured length.
* **Cartesian**: forward kinematics (Newton, batched and warm-started:
  :func:`stewart_platform.kinematics.forward_kinematics`) of the measured lengths against
  ``pose_command`` and, when recorded, against ``platform_pose`` (the simulator's ground truth,
  stamped with the sample time): per-axis RMS and peak errors (angles wrapped to [-pi, pi)).
* **Pressures**: blind-end ``P_c`` per leg, min / max / mean against the preset's supply and tank
  pressures (samples at or beyond them are counted).
* **Spool usage**: ``|u|`` of ``valve_command`` per leg (percentiles, histogram, RMS) and the
  fraction saturated, ``|u| >= 0.999``.
* **Events**: every change of a ``diagnostics`` status to WARN / ERROR / STALE (or of its message
  while not OK), with its time and message, and the final values of the counters (``timeouts``,
  ``late commands``, ``rejected ...``, ``holds``, ``missed deadlines`` ...).

Files: ``report.md`` (with the plots), ``summary.json`` (every number, also returned),
``legs.png``, ``leg_errors.png``, ``cartesian.png``, ``pressures.png``, ``spool.png``: lines, or
for a long run the band between each block's minimum and maximum
(:func:`stewart_sim.report.plot_series`); a panel whose values are zero to rounding says so on a
fixed scale instead of drawing the noise. Every number uses every sample.

Every decoded value is checked against a physical range (:data:`RANGES`): a finite value no
platform can have (a pressure of 1e45 Pa) is a corrupt bag, refused with one line.

A bag without ``leg_state`` is a :class:`~stewart_platform.app.bag.BagError`; missing optional
topics are listed in the report, not errors.
"""

import re
import time

import numpy as np

from stewart_platform.app import stamps as stamps_
from stewart_platform.app.argtypes import namespace
from stewart_platform.app.bag import bagio
from stewart_platform.conventions import AXES, AXIS_UNITS, LEG_NAMES
from stewart_platform.kinematics import forward_kinematics, leg_lengths
from stewart_platform.rotations import poses_of_pose7, wrap_angle
from stewart_sim.metrics import error_stats

#: ``|u|`` at or above this counts as saturated.
SATURATION = 0.999
FILES = {'report': 'report.md', 'data': 'summary.json', 'legs_plot': 'legs.png',
         'errors_plot': 'leg_errors.png', 'cartesian_plot': 'cartesian.png',
         'pressure_plot': 'pressures.png', 'spool_plot': 'spool.png'}
OPTIONAL = ('leg_length_setpoint', 'pose_command', 'platform_pose', 'valve_command',
            'diagnostics')
LEVEL_NAMES = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}
#: Diagnostic keys reported as counters (their final values).
COUNTER_RE = re.compile(r'timeout|late|reject|hold|missed|limit|fault|no feed|sync|skipp|drop',
                        re.IGNORECASE)
#: Most events kept in the summary (all are counted).
MAX_EVENTS = 500


# -- output directory --------------------------------------------------------------------------
def prepare_out_dir(out_dir, force=False, bag_path=None, create=True, files=()):
    """The bag tools' output directory: :func:`stewart_sim.report.prepare_out_dir` with their
    rule that an existing non-empty directory needs ``force``; errors are ``BagError`` s.

    With ``force`` the tool's own files of the same names are replaced; nothing else is
    replaced or deleted.
    """
    from stewart_sim import report
    return report.prepare_out_dir(out_dir, force, files=files, empty_or_force=True,
                                  error=bagio.BagError, create=create,
                                  protect=() if bag_path is None else (bag_path,))


# -- reading -----------------------------------------------------------------------------------
def _clock_topic(bag, namespace):
    ns = namespace.strip('/')
    if ns and f'/{ns}/clock' in bag.topics:      # the remap of two platforms side by side
        return f'/{ns}/clock'
    return '/clock' if '/clock' in bag.topics else None


def read_run(bag, namespace='', topics=OPTIONAL, stamps=True):
    """One pass over the bag: the run's topics as arrays.

    :returns: dict with ``topics`` ({relative name: full name}), ``missing`` (optional topics
        absent), ``leg_state`` (N, 6, 3), ``log_ns`` (N,), ``t_ns`` (N,) sample times,
        ``time_source`` ('joint_states', 'clock' or 'log'), ``unpaired`` (leg_state samples
        without their joint_states, left out), and for each present topic its arrays:
        ``setpoint`` (log_ns, (M, 6)), ``pose_command`` / ``platform_pose`` (stamp_ns, pose7,
        log_ns), ``valve_command`` (log_ns, (M, 6)), ``diagnostics`` (log_ns, datas).
    :param stamps: read ``joint_states`` for the sample times (when the bag has it; its absence
        is a note, not a missing topic: older bags have none).
    :raises BagError: no ``leg_state``; a message of a wrong layout.
    """
    names = bag.require(['leg_state'], namespace)
    missing = []
    if stamps:
        try:
            names['joint_states'] = bag.resolve('joint_states', namespace)
        except bagio.BagError:
            pass
    for name in topics:
        try:
            names[name] = bag.resolve(name, namespace)
        except bagio.BagError:
            missing.append(name)
    clock = _clock_topic(bag, namespace)
    if clock is not None:
        names['/clock'] = clock
    else:
        missing.append('/clock')
    raw = bag.read(list(names.values()))
    times = {k: raw[v][0] for k, v in names.items()}
    datas = {k: raw[v][1] for k, v in names.items()}
    run = {'topics': names, 'missing': missing,
           'counts': {k: int(len(v)) for k, v in datas.items()}}
    if not datas['leg_state']:
        raise bagio.BagError(f'bag {bag.path}: {names["leg_state"]} has no messages')
    ls, _ = bagio.float64_arrays(datas.pop('leg_state'), (6, 3), names['leg_state'])
    run['leg_state'], run['log_ns'] = ls, times['leg_state']
    run['time_source'] = 'log'
    run['t_ns'] = run['log_ns']
    run['unpaired'] = 0
    clk = bagio.clock_ns(datas.pop('/clock')) if '/clock' in datas else None
    js = datas.pop('joint_states', None)
    if js:
        js_t, js_pos, js_vel, _ = bagio.joint_state_arrays(js, names['joint_states'])
        t_js = stamps_.pair_stamps(ls, js_t, js_pos, js_vel)
        paired = t_js >= 0
        if np.any(paired):
            order = np.argsort(t_js[paired], kind='stable')
            run['leg_state'] = ls[paired][order]
            run['log_ns'] = np.asarray(times['leg_state'])[paired][order]
            run['t_ns'] = t_js[paired][order]
            run['time_source'] = 'joint_states'
            run['unpaired'] = int(np.count_nonzero(~paired))
    if run['time_source'] == 'log' and clk is not None and clk.size == ls.shape[0]:
        run['t_ns'] = np.sort(clk)
        run['time_source'] = 'clock'
    for key, field, shape in (('leg_length_setpoint', 'setpoint', (6,)),
                              ('valve_command', 'valve_command', (6,))):
        if key in datas and datas[key]:
            v, _ = bagio.float64_arrays(datas.pop(key), shape, names[key])
            run[field] = (times[key], v)
    for key in ('pose_command', 'platform_pose'):
        if key in datas and datas[key]:
            stamps, pose7, frames = bagio.pose_arrays(datas.pop(key), names[key])
            run[key] = (stamps, pose7, times[key])
            run[key + '_frames'] = sorted(frames)
    if 'diagnostics' in datas and datas['diagnostics']:
        run['diagnostics'] = (times['diagnostics'], datas.pop('diagnostics'))
    for key in list(run['counts']):
        if run['counts'][key] == 0 and key != 'leg_state' and key not in run['missing']:
            run['missing'].append(f'{key} (no messages)')
    check_ranges(run, bag.path)
    return run


#: Physical ranges of the recorded values: a finite value outside them can only come from a
#: corrupt bag (or a foreign publisher breaking the topic's contract, ``msg_docs/``).
RANGES = {'length': (0.0, 100.0, 'm'), 'velocity': (-100.0, 100.0, 'm/s'),
          'pressure': (-1e6, 1e9, 'Pa'), 'command': (-1.0 - 1e-9, 1.0 + 1e-9, '-'),
          'setpoint': (0.0, 100.0, 'm'), 'position': (-100.0, 100.0, 'm'),
          'quaternion norm': (0.5, 1.5, '-')}


def _out_of_range(values, what, topic, bag_path, t_ns, legs=True):
    """:class:`BagError` naming the first finite value of ``values`` (N, ...) outside
    :data:`RANGES` ``[what]``.
    """
    lo, hi, unit = RANGES[what]
    v = np.asarray(values, dtype=np.float64)
    bad = np.isfinite(v) & ((v < lo) | (v > hi))
    if not np.any(bad):
        return
    idx = tuple(int(i) for i in np.argwhere(bad)[0])
    leg = f' of leg {LEG_NAMES[idx[1]]}' if legs and len(idx) > 1 else ''
    t = (int(t_ns[idx[0]]) - int(t_ns[0])) * 1e-9 if len(t_ns) else 0.0
    raise bagio.BagError(f'bag {bag_path}: {topic} message {idx[0]} (t = {t:.4f} s): {what}'
                         f'{leg} = {v[idx]:.6g} {unit} is outside the physical range '
                         f'[{lo:g}, {hi:g}] {unit} (a corrupt bag, or a publisher breaking the '
                         "topic's contract)")


def check_ranges(run, bag_path):
    """Refuse decoded values that no platform can have (see :data:`RANGES`).

    :raises BagError: naming the topic, the message, the quantity and the value.
    """
    names = run['topics']
    ls, t = run['leg_state'], run['log_ns']
    for j, what in enumerate(('length', 'velocity', 'pressure')):
        _out_of_range(ls[:, :, j], what, names['leg_state'], bag_path, t)
    if 'setpoint' in run:
        _out_of_range(run['setpoint'][1], 'setpoint', names['leg_length_setpoint'], bag_path,
                      run['setpoint'][0])
    if 'valve_command' in run:
        _out_of_range(run['valve_command'][1], 'command', names['valve_command'], bag_path,
                      run['valve_command'][0])
    for key in ('pose_command', 'platform_pose'):
        if key in run:
            _, pose7, log = run[key]
            _out_of_range(pose7[:, :3], 'position', names[key], bag_path, log, legs=False)
            _out_of_range(np.linalg.norm(pose7[:, 3:7], axis=1), 'quaternion norm', names[key],
                          bag_path, log, legs=False)


# -- arithmetic --------------------------------------------------------------------------------
def latest_at_or_before(log_ns, at_ns):
    """Index of the latest of ``log_ns`` (sorted) at or before each of ``at_ns``; -1: none."""
    return np.searchsorted(log_ns, at_ns, side='right') - 1


def interpolate_poses(stamp_ns, pose7, t_ns):
    """Poses (N, 6) of stamped pose7 at the times ``t_ns``: position linear, orientation slerp.

    Stamps are sorted and duplicates dropped (the last kept). Times outside the stamps' span
    are NaN.

    :returns: ``(poses (N, 6), valid (N,) bool)``.
    """
    from scipy.spatial.transform import Rotation, Slerp
    t_ns = np.asarray(t_ns, dtype=np.int64)
    out = np.full((t_ns.size, 6), np.nan)
    if len(stamp_ns) == 0:
        return out, np.zeros(t_ns.size, dtype=bool)
    o = np.argsort(stamp_ns, kind='stable')
    s, p = np.asarray(stamp_ns)[o], np.asarray(pose7)[o]
    keep = np.append(s[1:] != s[:-1], True)
    s, p = s[keep], p[keep]
    valid = (t_ns >= s[0]) & (t_ns <= s[-1])
    if not np.any(valid):
        return out, valid
    t0 = s[0]
    ts = (s - t0).astype(np.float64)
    tv = (t_ns[valid] - t0).astype(np.float64)
    if s.size == 1:
        out[valid] = poses_of_pose7(p)[0]
        return out, valid
    # exact where the sample time is a stamp (the lockstep case): no interpolation noise
    idx = np.clip(np.searchsorted(s, t_ns[valid]), 0, s.size - 1)
    exact = s[idx] == t_ns[valid]
    pos = np.column_stack([np.interp(tv, ts, p[:, i]) for i in range(3)])
    quat = p[:, 3:7] / np.linalg.norm(p[:, 3:7], axis=1, keepdims=True)
    q = np.empty((tv.size, 4))
    if np.any(exact):
        q[exact] = quat[idx[exact]]
        pos[exact] = p[idx[exact], :3]
    if not np.all(exact):
        q[~exact] = Slerp(ts, Rotation.from_quat(quat))(tv[~exact]).as_quat()
    out[valid] = poses_of_pose7(np.column_stack([pos, q]))
    return out, valid


def pose_error(a, b):
    """``a - b`` of (N, 6) poses with the angle differences wrapped to [-pi, pi)."""
    d = np.asarray(a) - np.asarray(b)
    d[:, 3:] = wrap_angle(d[:, 3:])
    return d


def _leg_stats(err):
    st = error_stats(err)
    if st['samples']:
        e = err[np.all(np.isfinite(err), axis=1)]
        st['rms_all'] = float(np.sqrt(np.mean(e * e)))
        st['peak_all'] = float(np.max(np.abs(e)))
        st['peak_leg'] = LEG_NAMES[int(np.argmax(st['peak']))]
    return st


def spool_usage(u, saturation=SATURATION, bins=20):
    """``|u|`` statistics per leg of commands ``u`` (M, 6)."""
    a = np.abs(np.asarray(u, dtype=np.float64))
    edges = np.linspace(0.0, 1.0, bins + 1)
    hist = [np.histogram(np.clip(a[:, i], 0.0, 1.0), bins=edges)[0].tolist() for i in range(6)]
    pct = np.percentile(a, [50.0, 90.0, 99.0], axis=0)
    return {'samples': int(a.shape[0]), 'saturation_threshold': saturation,
            'saturated_fraction': np.mean(a >= saturation, axis=0).tolist(),
            'saturated_fraction_any_leg': float(np.mean(np.any(a >= saturation, axis=1))),
            'max_abs': np.max(a, axis=0).tolist(), 'rms': np.sqrt(np.mean(a * a, axis=0)).tolist(),
            'p50_abs': pct[0].tolist(), 'p90_abs': pct[1].tolist(), 'p99_abs': pct[2].tolist(),
            'histogram': {'edges': edges.tolist(), 'counts': hist}}


def pressure_stats(p_c, supply, tank):
    """Blind-end pressure (N, 6) [Pa] per leg against supply and tank."""
    p = np.asarray(p_c, dtype=np.float64)
    fin = np.where(np.isfinite(p), p, np.nan)
    return {'supply_pa': float(supply), 'tank_pa': float(tank),
            'min_pa': np.nanmin(fin, axis=0).tolist(), 'max_pa': np.nanmax(fin, axis=0).tolist(),
            'mean_pa': np.nanmean(fin, axis=0).tolist(),
            'min_margin_to_tank_pa': float(np.nanmin(fin) - tank),
            'min_margin_to_supply_pa': float(supply - np.nanmax(fin)),
            'samples_at_or_below_tank': np.sum(p <= tank, axis=0).tolist(),
            'samples_at_or_above_supply': np.sum(p >= supply, axis=0).tolist()}


def _number(text):
    try:
        v = float(text)
    except (TypeError, ValueError):
        return text
    return int(v) if v.is_integer() and 'e' not in str(text).lower() and '.' not in str(text) \
        else v


def diagnostics_events(log_ns, datas, t0_ns=0, max_events=MAX_EVENTS):
    """Events (WARN / ERROR / STALE statuses) and final counters of ``diagnostics`` messages.

    An event is a status entering a non-OK level, or changing its message while non-OK;
    repeats of the same (level, message) are counted on the event, not listed again.
    """
    events, last, counters, final = [], {}, {}, {}
    total = 0
    for t_log, data in zip(np.asarray(log_ns).tolist(), datas):
        msg = bagio.decode('diagnostic_msgs/msg/DiagnosticArray', data)
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        for st in msg.status:
            level = int(st.level) if not isinstance(st.level, bytes) else st.level[0]
            key = (level, st.message)
            values = {kv.key: kv.value for kv in st.values}
            final[st.name] = {'level': LEVEL_NAMES.get(level, str(level)),
                              'message': st.message}
            cnt = {k: _number(v) for k, v in values.items() if COUNTER_RE.search(k)}
            if cnt:
                counters[st.name] = cnt
            prev = last.get(st.name)
            if level != 0 and (prev is None or prev[0] != key):
                total += 1
                if len(events) < max_events:
                    events.append({'time_s': (t_log - t0_ns) * 1e-9,
                                   'stamp_s': stamp * 1e-9, 'status': st.name,
                                   'level': LEVEL_NAMES.get(level, str(level)),
                                   'message': st.message, 'repeats': 1,
                                   'values': values})
                    last[st.name] = (key, events[-1])
                else:
                    last[st.name] = (key, None)
            elif level != 0:
                if prev[1] is not None:
                    prev[1]['repeats'] += 1
            else:
                last[st.name] = (key, None)
    return {'messages': len(datas), 'events': events, 'events_total': total,
            'events_listed': len(events), 'counters': counters, 'final': final}


# -- the analysis ------------------------------------------------------------------------------
def compute(run, platform):
    """Every number of the analysis from :func:`read_run`'s arrays (a dict; plot data under
    ``'_plot'``).
    """
    geo, act = platform.geometry, platform.actuator
    ls = run['leg_state']
    n = ls.shape[0]
    t_ns = run['t_ns']
    t0 = int(t_ns[0])
    t = (t_ns - t0) * 1e-9
    length = ls[:, :, 0]
    source = run['time_source']
    cov = None
    if source in ('joint_states', 'clock'):
        cov = stamps_.coverage(t_ns, platform.control.sample_period)
        cov['unpaired'] = int(run.get('unpaired', 0))
    out = {'samples': n, 'time_source': source,
           'time_base': stamps_.TIME_BASES[source],
           'samples_expected': None if cov is None else cov['expected'],
           'samples_missed': None if cov is None else cov['missed'],
           'coverage': cov, 'coverage_line': stamps_.coverage_line(cov, source),
           'start_ns': t0, 'duration_s': float(t[-1]) if n else 0.0,
           'period_s_median': float(np.median(np.diff(t))) if n > 1 else None}
    plot = {'t': t, 'length': length, 'pressure': ls[:, :, 2]}
    notes = []
    if cov is not None and cov['off_grid']:
        notes.append(f'{cov["off_grid"]} sample times are off the grid of the preset\'s control '
                     f'period {platform.control.sample_period:g} s (another preset?): the missed '
                     'count is rounded')
    if run.get('unpaired'):
        notes.append(f'{run["unpaired"]} leg_state samples without their joint_states (not '
                     'recorded) left out: no sample time')
    if source != 'joint_states' and 'joint_states' not in run['topics']:
        notes.append(f'no joint_states (an older bag, or publish_joint_states false): sample '
                     f'times from {stamps_.TIME_BASES[source]}')

    # legs against the setpoint as the controller saw it
    legs = {}
    if 'setpoint' in run:
        sp_log, sp = run['setpoint']
        idx = latest_at_or_before(sp_log, run['log_ns'])
        seen = np.full((n, 6), np.nan)
        ok = idx >= 0
        seen[ok] = sp[idx[ok]]
        err = seen - length
        legs['vs_setpoint'] = _leg_stats(err)
        legs['vs_setpoint']['samples_before_first_setpoint'] = int(np.count_nonzero(~ok))
        plot['setpoint'], plot['setpoint_error'] = seen, err
    else:
        notes.append('no leg_length_setpoint: leg errors against the setpoint not computed')

    cart = {}
    # desired lengths and poses from pose_command
    cmd_pose = None
    if 'pose_command' in run:
        stamps, pose7, pc_log = run['pose_command']
        if stamps.size and np.all(stamps == 0):
            stamps = pc_log
            notes.append('pose_command stamps are all zero ("now"): its log times used')
        cmd_pose, valid = interpolate_poses(stamps, pose7, t_ns)
        if not np.any(valid):
            notes.append('pose_command stamps do not overlap the sample times (another time '
                         'base?): no desired lengths or Cartesian errors against it')
        desired = np.full((n, 6), np.nan)
        if np.any(valid):
            desired[valid] = leg_lengths(geo, cmd_pose[valid])
        err = desired - length
        legs['vs_pose_command_ik'] = _leg_stats(err)
        legs['vs_pose_command_ik']['samples_outside_stamps'] = int(np.count_nonzero(~valid))
        plot['desired'], plot['desired_error'] = desired, err
        cart['pose_command_frames'] = run.get('pose_command_frames', [])
    else:
        notes.append('no pose_command: desired lengths and Cartesian errors against the '
                     'command not computed')

    # forward kinematics of the measured lengths
    fin = np.all(np.isfinite(length) & (length > 0.0), axis=1)
    fk_pose = np.full((n, 6), np.nan)
    if np.any(fin):
        fk = forward_kinematics(geo, np.ascontiguousarray(length[fin]))
        conv = np.asarray(fk.converged)
        rows = np.flatnonzero(fin)
        fk_pose[rows[conv]] = fk.pose[conv]
        cart['fk'] = {'samples': int(np.count_nonzero(fin)),
                      'converged_fraction': float(np.mean(conv)),
                      'max_residual_m': float(np.max(fk.residual)),
                      'mean_iterations': float(np.mean(fk.iterations))}
    else:
        cart['fk'] = {'samples': 0, 'converged_fraction': None}
    if not np.all(fin):
        notes.append(f'{int(np.count_nonzero(~fin))} leg_state samples with non-finite lengths '
                     'left out of forward kinematics')
    plot['fk_pose'] = fk_pose
    cart['axes'] = list(AXES)
    cart['units'] = list(AXIS_UNITS)
    if cmd_pose is not None:
        e = pose_error(fk_pose, cmd_pose)
        cart['vs_pose_command'] = error_stats(e)
        plot['cart_error_cmd'] = e
        plot['cmd_pose'] = cmd_pose
    if 'platform_pose' in run:
        stamps, pose7, _ = run['platform_pose']
        truth, _ = interpolate_poses(stamps, pose7, t_ns)
        e = pose_error(fk_pose, truth)
        cart['vs_platform_pose'] = error_stats(e)
        plot['cart_error_truth'] = e
        if cmd_pose is not None:
            cart['platform_pose_vs_pose_command'] = error_stats(pose_error(truth, cmd_pose))
    else:
        notes.append('no platform_pose (ground truth): FK not compared with it')
    out['legs'] = legs
    out['cartesian'] = cart

    out['pressures'] = pressure_stats(ls[:, :, 2], act.supply_pressure, act.tank_pressure)
    if 'valve_command' in run:
        u_log, u = run['valve_command']
        plot['u_t'] = (np.asarray(u_log) - int(run['log_ns'][0])) * 1e-9
        out['spool'] = spool_usage(u)
        plot['u'] = u
    else:
        notes.append('no valve_command: spool usage not computed')
    if 'diagnostics' in run:
        out['diagnostics'] = diagnostics_events(*run['diagnostics'], t0_ns=t0)
    else:
        notes.append('no diagnostics: no events or counters')
    out['notes'] = notes
    out['_plot'] = plot
    return out


# -- plots -------------------------------------------------------------------------------------
#: Below these |values| a panel is zero to rounding (marked, not drawn as data): errors in mm
#: and mrad, lengths in m, pressures in MPa.
ZERO_FLOOR = {'mm': 1e-6, 'mrad': 1e-6, 'm': 1e-9, 'MPa': 1e-9}
#: Fixed margins of the 3 x 2 grids (``tight_layout`` costs more than the drawing).
_GRID = dict(left=0.09, right=0.98, bottom=0.07, top=0.9, wspace=0.24, hspace=0.32)
#: Line width and style of each role in the leg grids.
_STYLE = {'measured': (1.3, '-'), 'reference': (1.0, '--'), 'other': (1.0, ':')}


def _decimation_note(n, k, t):
    if k <= 1:
        return ''
    block = (t[-1] - t[0]) * k / max(n - 1, 1)
    return (f'\n{n} samples: the band between the minimum and the maximum of each '
            f'{block:.3g} s ({k} samples)')


def _leg_grid(path, t, series, ylabel, unit, title, hlines=()):
    """A 3 x 2 grid of legs A..F: ``series`` ``[(label, values (N, 6) or None, colour, role),
    ...]``; a panel whose series are all zero to rounding says so.
    """
    from stewart_sim import report
    fig = report.new_figure((10.0, 8.0))
    axes = fig.subplots(3, 2, sharex=True)
    k = 1
    for i in range(6):
        ax = axes[i // 2, i % 2]
        drawn = []
        for label, y, color, role in series:
            if y is not None:
                lw, ls = _STYLE[role]
                k = report.plot_series(ax, t, y[:, i], color, label, lw=lw, ls=ls)
                drawn.append(y[:, i])
        if drawn and unit in ZERO_FLOOR and not hlines:
            report.mark_if_zero(ax, np.concatenate(drawn), ZERO_FLOOR[unit], unit)
        for value, style in hlines:
            ax.axhline(value, color='0.3', ls=style, lw=0.8)
        report.style_leg_axis(ax, i, ylabel)
    axes[0, 0].legend(fontsize=7, loc='best')
    fig.suptitle(title + _decimation_note(len(t), k, t), fontsize=10)
    fig.subplots_adjust(**_GRID)
    report.save_figure(fig, path)


def _cartesian(path, t, p):
    """FK of the measured lengths against ``pose_command`` (left) and against
    ``platform_pose`` (right), one row per axis, each on its own scale.
    """
    from stewart_sim import report
    cols = [(key, what, color) for key, what, color in
            (('cart_error_cmd', 'FK - pose_command', 'C0'),
             ('cart_error_truth', 'FK - platform_pose (ground truth)', 'C3')) if key in p]
    fig = report.new_figure((10.0 if len(cols) == 2 else 6.0, 10.0))
    axes = np.asarray(fig.subplots(6, len(cols), sharex=True)).reshape(6, len(cols))
    k = 1
    for c, (key, what, color) in enumerate(cols):
        for j in range(6):
            ax = axes[j, c]
            unit = 'mm' if j < 3 else 'mrad'
            y = 1e3 * p[key][:, j]
            k = report.plot_series(ax, t, y, color, lw=1.0)
            report.mark_if_zero(ax, y, ZERO_FLOOR[unit], unit)
            ax.set_ylabel(f'{AXES[j]} [{unit}]', fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(True, alpha=0.3)
        axes[0, c].set_title(what, fontsize=9)
        axes[-1, c].set_xlabel('time [s]')
    fig.suptitle('Cartesian errors of the forward kinematics of the measured lengths' +
                 _decimation_note(len(t), k, t), fontsize=10)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.06, top=0.92, wspace=0.3, hspace=0.25)
    report.save_figure(fig, path)


def _spool(path, t, u, sp):
    """``u`` of each leg over time (full scale dashed), and the saturated fraction per leg."""
    from stewart_sim import report
    fig = report.new_figure((10.0, 4.8))
    ax, axs = fig.subplots(1, 2, gridspec_kw={'width_ratios': [3, 1]})
    n = min(len(t), u.shape[0])
    k = 1
    for i in range(6):
        k = report.plot_series(ax, t[:n], u[:n, i], f'C{i}', f'leg {LEG_NAMES[i]}', lw=0.9)
    peak = float(np.nanmax(np.abs(u))) if u.size else 0.0
    top = max(0.05, 1.15 * peak)
    if top > 0.8:
        top = 1.1
        for s in (1.0, -1.0):
            ax.axhline(s * SATURATION, color='r', lw=0.8, ls='--')
    ax.set_ylim(-top, top)
    ax.set_xlabel('time [s]')
    ax.set_ylabel('valve command u [-] (full scale: 1)')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=3, loc='upper right')
    ax.set_title(f'max |u| = {peak:.3g}' + ('' if k <= 1 else
                                          f' (band: min and max of {k}-sample blocks)'),
                 fontsize=9)
    frac = 100.0 * np.asarray(sp['saturated_fraction'])
    axs.bar(list(LEG_NAMES), frac, color='C3')
    axs.set_ylim(0.0, max(1.0, 1.15 * float(frac.max())))
    axs.set_ylabel(f'saturated (|u| >= {SATURATION}) [%]')
    if not np.any(frac > 0):
        axs.text(0.5, 0.5, 'no sample saturated', transform=axs.transAxes, ha='center',
                 va='center', fontsize=9, color='0.3')
    fig.suptitle('Spool command usage (valve_command)', fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.12, top=0.86, wspace=0.3)
    report.save_figure(fig, path)


def write_plots(out, result):
    """The PNGs of :data:`FILES` into ``out`` (those the bag has data for); their names."""
    p = result['_plot']
    t = p['t']
    written = {}
    _leg_grid(out / FILES['legs_plot'], t,
              [('measured', p['length'], 'C0', 'measured'),
               ('setpoint (as seen)', p.get('setpoint'), 'C1', 'reference'),
               ('IK of pose_command', p.get('desired'), 'C2', 'other')],
              'length [m]', 'm', 'Leg lengths: measured, setpoint, IK of pose_command')
    written['legs_plot'] = FILES['legs_plot']
    if 'setpoint_error' in p or 'desired_error' in p:
        _leg_grid(out / FILES['errors_plot'], t,
                  [('setpoint - measured', None if 'setpoint_error' not in p
                    else 1e3 * p['setpoint_error'], 'C1', 'measured'),
                   ('IK(pose_command) - measured', None if 'desired_error' not in p
                    else 1e3 * p['desired_error'], 'C2', 'reference')],
                  'error [mm]', 'mm', 'Leg tracking errors')
        written['errors_plot'] = FILES['errors_plot']
    if 'cart_error_cmd' in p or 'cart_error_truth' in p:
        _cartesian(out / FILES['cartesian_plot'], t, p)
        written['cartesian_plot'] = FILES['cartesian_plot']
    pr = result['pressures']
    _leg_grid(out / FILES['pressure_plot'], t, [('P_c', 1e-6 * p['pressure'], 'C0', 'measured')],
              'P_c [MPa]', 'MPa', 'Blind-end pressures (dashed: supply, dotted: tank)',
              hlines=((1e-6 * pr['supply_pa'], '--'), (1e-6 * pr['tank_pa'], ':')))
    written['pressure_plot'] = FILES['pressure_plot']
    if 'u' in p:
        _spool(out / FILES['spool_plot'], p.get('u_t', t), p['u'], result['spool'])
        written['spool_plot'] = FILES['spool_plot']
    return written


# -- report ------------------------------------------------------------------------------------
def _f(x, spec='.4g', scale=1.0):
    from stewart_sim.report import fmt
    return fmt(None if x is None else x * scale, spec)


def _leg_table(stats, scale=1e3):
    from stewart_sim.report import markdown_table
    rows = [[LEG_NAMES[i], _f(stats['rms'][i], '.4g', scale), _f(stats['peak'][i], '.4g', scale)]
            for i in range(6)]
    rows.append(['all', _f(stats.get('rms_all'), '.4g', scale),
                 _f(stats.get('peak_all'), '.4g', scale)])
    return markdown_table(['leg', 'RMS [mm]', 'peak [mm]'], rows)


def _axis_table(stats):
    from stewart_sim.report import markdown_table
    rows = []
    for j, ax in enumerate(AXES):
        unit = 'mm' if j < 3 else 'mrad'
        rows.append([f'{ax} [{unit}]', _f(stats['rms'][j], '.4g', 1e3),
                     _f(stats['peak'][j], '.4g', 1e3)])
    return markdown_table(['axis', 'RMS', 'peak'], rows)


def report_markdown(summary):
    """The text of ``report.md``."""
    from stewart_sim.report import markdown_table
    s = summary
    files = s['files']
    lines = [f'# Bag analysis: {s["bag"]}', '',
             f'Preset `{s["preset"]}`; namespace `{s["namespace"] or "/"}`; '
             f'{s["samples"]} leg_state samples over {s["duration_s"]:.3f} s (median period '
             f'{_f(s["period_s_median"], ".6g")} s): {s["coverage_line"]}.', '',
             '## Topics', '',
             markdown_table(['topic', 'messages'],
                            [[name, s['counts'].get(rel, '-')]
                             for rel, name in s['topics'].items()]), '']
    if s['missing']:
        lines += ['Missing (optional): ' + ', '.join(f'`{m}`' for m in s['missing']) + '.', '']
    for w in s.get('bag_warnings', []):
        lines += [f'**Warning**: {w}', '']
    for note in s['notes']:
        lines.append(f'- {note}')
    if s['notes']:
        lines.append('')
    legs = s['legs']
    lines += ['## Leg tracking', '']
    if 'vs_setpoint' in legs:
        lines += ['Setpoint as the controller saw it (latest `leg_length_setpoint` at or before '
                  'the sample) minus the measured length:', '', _leg_table(legs['vs_setpoint']),
                  '']
    if 'vs_pose_command_ik' in legs:
        v = legs['vs_pose_command_ik']
        lines += [f'IK of `pose_command` (interpolated by its stamps at the sample times; '
                  f'{v.get("samples_outside_stamps", 0)} samples outside its span left out) minus '
                  'the measured length:', '', _leg_table(v), '']
    if 'legs_plot' in files:
        lines += [f'![legs]({files["legs_plot"]})', '']
    if 'errors_plot' in files:
        lines += [f'![leg errors]({files["errors_plot"]})', '']
    c = s['cartesian']
    lines += ['## Cartesian (forward kinematics of the measured lengths)', '']
    fk = c.get('fk', {})
    lines += [f'FK: {fk.get("samples", 0)} samples, converged fraction '
              f'{_f(fk.get("converged_fraction"))}, max residual '
              f'{_f(fk.get("max_residual_m"), ".3g")} m.', '']
    if 'vs_pose_command' in c:
        lines += ['Against `pose_command`:', '', _axis_table(c['vs_pose_command']), '']
    if 'vs_platform_pose' in c:
        lines += ['Against `platform_pose` (ground truth):', '',
                  _axis_table(c['vs_platform_pose']), '']
    if 'cartesian_plot' in files:
        lines += [f'![cartesian]({files["cartesian_plot"]})', '']
    p = s['pressures']
    lines += ['## Pressures', '',
              f'Supply {p["supply_pa"] * 1e-6:.4g} MPa, tank {p["tank_pa"] * 1e-6:.4g} MPa.', '',
              markdown_table(['leg', 'min [MPa]', 'max [MPa]', 'mean [MPa]', 'at/below tank',
                              'at/above supply'],
                             [[LEG_NAMES[i], _f(p['min_pa'][i], '.4g', 1e-6),
                               _f(p['max_pa'][i], '.4g', 1e-6), _f(p['mean_pa'][i], '.4g', 1e-6),
                               p['samples_at_or_below_tank'][i],
                               p['samples_at_or_above_supply'][i]] for i in range(6)]), '']
    if 'pressure_plot' in files:
        lines += [f'![pressures]({files["pressure_plot"]})', '']
    if 'spool' in s:
        u = s['spool']
        lines += ['## Spool usage', '',
                  markdown_table(['leg', 'RMS |u|', 'p99 |u|', 'max |u|',
                                  f'saturated (>= {SATURATION}) [%]'],
                                 [[LEG_NAMES[i], _f(u['rms'][i]), _f(u['p99_abs'][i]),
                                   _f(u['max_abs'][i]),
                                   _f(100.0 * u['saturated_fraction'][i], '.3g')]
                                  for i in range(6)]), '']
        if 'spool_plot' in files:
            lines += [f'![spool]({files["spool_plot"]})', '']
    if 'diagnostics' in s:
        d = s['diagnostics']
        lines += ['## Events (diagnostics)', '',
                  f'{d["messages"]} diagnostics messages; {d["events_total"]} WARN / ERROR / '
                  f'STALE events' + (f' (first {d["events_listed"]} listed)'
                                     if d['events_listed'] < d['events_total'] else '') + '.', '']
        if d['events']:
            lines += [markdown_table(['time [s]', 'status', 'level', 'message', 'repeats'],
                                     [[f'{e["time_s"]:.3f}', e['status'], e['level'],
                                       e['message'], e['repeats']] for e in d['events']]), '']
        if d['counters']:
            rows = [[name, key, value] for name, cnt in d['counters'].items()
                    for key, value in cnt.items()]
            lines += ['Counters (final values):', '',
                      markdown_table(['status', 'counter', 'value'], rows, align='llr'), '']
        if d['final']:
            lines += ['Final status:', '',
                      markdown_table(['status', 'level', 'message'],
                                     [[k, v['level'], v['message']]
                                      for k, v in d['final'].items()], align='lll'), '']
    lines += [f'Timing: read {s["timing_s"]["read"]:.2f} s, compute '
              f'{s["timing_s"]["compute"]:.2f} s, plots {s["timing_s"]["plots"]:.2f} s.', '']
    return '\n'.join(lines)


def analyze(bag_path, out_dir, platform, namespace='', force=False, plots=True):
    """Analyse the run recorded in ``bag_path``; write ``report.md``, ``summary.json`` and the
    PNGs into ``out_dir``.

    :param platform: :class:`stewart_platform.preset.Platform` (geometry for IK / FK, supply and
        tank pressures).
    :param namespace: namespace of the relative topic names (default: the root, or the only
        namespace holding ``leg_state``).
    :param force: write into an existing non-empty ``out_dir`` (replacing files of the same
        names).
    :param plots: write the PNGs (and link them).
    :returns: the summary dict (as written to ``summary.json``).
    :raises BagError: an unreadable bag, no ``leg_state``, an existing output without ``force``.
    """
    from stewart_sim import report
    prepare_out_dir(out_dir, force, bag_path, create=False, files=FILES.values())
    t_start = time.perf_counter()
    with bagio.open_bag(bag_path) as bag:
        bag.require_complete('bag analyze')
        run = read_run(bag, namespace)
        run['bag_warnings'] = list(bag.warnings)
    t_read = time.perf_counter()
    result = compute(run, platform)
    t_compute = time.perf_counter()
    out = prepare_out_dir(out_dir, force, bag_path, files=FILES.values())
    files = {'report': FILES['report'], 'data': FILES['data']}
    if plots:
        files.update(write_plots(out, result))
    t_plots = time.perf_counter()
    summary = {'bag': str(bag_path), 'namespace': namespace, 'preset': platform.name,
               'topics': run['topics'], 'counts': run['counts'], 'missing': run['missing'],
               'bag_warnings': run.get('bag_warnings', [])}
    summary.update({k: v for k, v in result.items() if not k.startswith('_')})
    summary['files'] = files
    summary['timing_s'] = {'read': t_read - t_start, 'compute': t_compute - t_read,
                           'plots': t_plots - t_compute}
    summary = report.json_safe(summary)
    report.write_text(out / FILES['report'], report_markdown(summary))
    report.write_json(out / FILES['data'], summary)
    return summary


# -- CLI ---------------------------------------------------------------------------------------
def add_bag_out_options(parser, files):
    """BAG, ``--out``, ``--force`` and ``--namespace``: the options of every bag report tool.

    :param files: what ``--out`` receives, for the help text.
    """
    parser.add_argument('bag', metavar='BAG', help='bag directory, or a .mcap / .db3 file')
    parser.add_argument('--out', required=True, metavar='DIR',
                        help=f'output directory for {files} (must not exist or be empty, '
                             'unless --force)')
    parser.add_argument('--force', action='store_true',
                        help='write into an existing non-empty --out (the files of the same '
                             'names that stewart wrote there are replaced; no other file)')
    parser.add_argument('--namespace', default='', type=namespace, metavar='NS',
                        help='namespace of the topics (default: the root namespace)')


def configure_parser(parser):
    """Add the options of ``stewart bag analyze`` to ``parser``."""
    add_bag_out_options(parser, 'report.md, summary.json and the PNGs')
    parser.add_argument('--no-plots', dest='plots', action='store_false',
                        help='skip the PNGs (numbers only)')


def text_summary(s):
    """A few terminal lines of the summary."""
    lines = [f'bag {s["bag"]}: {s["samples"]} samples, {s["duration_s"]:.3f} s, preset '
             f'{s["preset"]}', f'  {s["coverage_line"]}']
    for key, what in (('vs_setpoint', 'setpoint'), ('vs_pose_command_ik', 'IK(pose_command)')):
        v = s['legs'].get(key)
        if v and v.get('samples'):
            lines.append(f'  legs vs {what}: RMS {1e3 * v["rms_all"]:.4g} mm, peak '
                         f'{1e3 * v["peak_all"]:.4g} mm (leg {v["peak_leg"]})')
    for key, what in (('vs_pose_command', 'pose_command'), ('vs_platform_pose', 'platform_pose')):
        v = s['cartesian'].get(key)
        if v and v.get('samples'):
            lines.append(f'  FK vs {what}: RMS ' + ', '.join(
                f'{a} {_f(r, ".3g", 1e3)}' for a, r in zip(AXES, v['rms'])) + ' [mm, mrad]')
    p = s['pressures']
    lines.append(f'  P_c {min(p["min_pa"]) * 1e-6:.4g} .. {max(p["max_pa"]) * 1e-6:.4g} MPa '
                 f'(tank {p["tank_pa"] * 1e-6:.3g}, supply {p["supply_pa"] * 1e-6:.3g})')
    if 'spool' in s:
        lines.append(f'  |u| max {max(s["spool"]["max_abs"]):.4g}, saturated '
                     f'{100.0 * s["spool"]["saturated_fraction_any_leg"]:.3g} % of samples')
    if 'diagnostics' in s:
        lines.append(f'  diagnostics: {s["diagnostics"]["events_total"]} events')
    if s['missing']:
        lines.append('  missing: ' + ', '.join(s['missing']))
    lines.append(f'  wrote {s.get("out", "")}')
    return '\n'.join(lines)


def command(args, platform):
    """``stewart bag analyze BAG --out DIR [--force] [--namespace NS]``; returns 0.

    :raises BagError / StewartError: one line (the CLI prints it and exits 2).
    """
    summary = analyze(args.bag, args.out, platform, namespace=args.namespace or '',
                      force=bool(args.force), plots=getattr(args, 'plots', True))
    warn_bag(summary.get('bag_warnings', []))
    return print_summary(summary, args, text_summary)


def warn_bag(warnings_):
    """Print a bag's warnings on stderr, one line each (``stewart: warning: ...``)."""
    import sys
    for w in warnings_:
        print(f'stewart: warning: {w}', file=sys.stderr)


def print_summary(summary, args, text):
    """Print a bag tool's summary (one JSON object with ``--json``, else ``text(summary)``);
    returns 0.
    """
    import json
    summary['out'] = str(args.out)
    if getattr(args, 'json', False):
        print(json.dumps(summary, allow_nan=False))
    else:
        print(text(summary))
    return 0


__all__ = ['analyze', 'command', 'configure_parser', 'read_run', 'compute', 'interpolate_poses',
           'spool_usage', 'pressure_stats', 'diagnostics_events', 'prepare_out_dir',
           ]
