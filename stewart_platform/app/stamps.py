# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Sample times of recorded ``leg_state`` and the samples a recording missed (ROS-free).

``leg_state`` (Float64MultiArray) carries no time; ``joint_states`` (sensor_msgs/JointState,
``msg_docs/joint_states.md``) is its stamped companion, published right after it with the same
lengths and velocities (bit for bit) and stamped with the sample time. Both ``stewart run``'s
figures and ``stewart bag analyze`` place each ``leg_state`` sample in time with
:func:`pair_stamps` and say how many samples they did not receive with :func:`coverage`.
"""

import numpy as np

#: Time bases of the sample times, as the summaries name them.
TIME_BASES = {
    'joint_states': 'joint_states stamps (the sample time of each leg_state)',
    'clock': '/clock, one per leg_state sample',
    'log': 'log (receive) times: no stamps, the missed count is unknown',
    'index': 'the n-th message received is sample n: no stamps, the missed count is unknown',
}


def _keys(position, velocity):
    """One bytes key per row of (N, 6) lengths and (N, 6) velocities (bit patterns: NaN-safe)."""
    a = np.ascontiguousarray(np.concatenate(
        [np.asarray(position, dtype=np.float64).reshape(-1, 6),
         np.asarray(velocity, dtype=np.float64).reshape(-1, 6)], axis=1))
    return [r.tobytes() for r in a.view(np.uint8).reshape(a.shape[0], -1)]


def pair_stamps(leg_state, js_stamp_ns, js_position, js_velocity):
    """The ``joint_states`` stamp of each ``leg_state`` sample.

    Each leg_state (in order) is paired with the next unpaired ``joint_states`` message (in
    order) of the same lengths and velocities, bit for bit; a ``leg_state`` whose companion was
    not received (or a ``joint_states`` whose leg_state was not) stays unpaired. Two samples of
    identical values (a platform exactly at rest) whose companions are lost can pair one sample
    apart; their values are the same.

    :param leg_state: (N, 6, 3) [m, m/s, Pa].
    :param js_stamp_ns: (M,) stamps of the joint_states messages [ns].
    :param js_position: (M, 6) their positions (lengths) [m].
    :param js_velocity: (M, 6) their velocities [m/s].
    :returns: ``stamps (N,) int64`` [ns], ``-1`` where unpaired.
    """
    ls = np.asarray(leg_state, dtype=np.float64).reshape(-1, 6, 3)
    js_stamp_ns = np.asarray(js_stamp_ns, dtype=np.int64).reshape(-1)
    out = np.full(ls.shape[0], -1, dtype=np.int64)
    if ls.shape[0] == 0 or js_stamp_ns.size == 0:
        return out
    pos = np.asarray(js_position, dtype=np.float64).reshape(-1, 6)
    vel = np.asarray(js_velocity, dtype=np.float64).reshape(-1, 6)
    if pos.shape[0] == ls.shape[0]:        # the common case: every sample paired, in order
        a = np.concatenate([ls[:, :, 0], ls[:, :, 1]], axis=1).view(np.uint64)
        b = np.concatenate([pos, vel], axis=1).view(np.uint64)
        if np.array_equal(a, b):
            return js_stamp_ns.copy()
    by_key = {}
    for j, key in enumerate(_keys(pos, vel)):
        by_key.setdefault(key, []).append(j)
    cursor = {}          # per key: index into its list of the next candidate
    last = -1            # the last joint_states paired: pairs keep their order
    for i, key in enumerate(_keys(ls[:, :, 0], ls[:, :, 1])):
        cand = by_key.get(key)
        if cand is None:
            continue
        c = cursor.get(key, 0)
        while c < len(cand) and cand[c] <= last:
            c += 1
        if c < len(cand):
            last = cand[c]
            out[i] = js_stamp_ns[last]
            c += 1
        cursor[key] = c
    return out


def coverage(t_ns, period_s):
    """How many samples a recording with sample times ``t_ns`` received and missed.

    Expected: the samples of period ``period_s`` from the first to the last time,
    ``round((t_last - t_first) / T) + 1``; received: the distinct times; missed: the
    difference. Samples lost before the first or after the last received one are not seen.

    :param t_ns: (N,) sample times [ns] (any order; negative entries, unpaired samples, are left
        out).
    :param period_s: the control period T_s [s].
    :returns: dict ``expected``, ``received``, ``missed``, ``missed_fraction``, ``gaps``
        (runs of missed samples), ``largest_gap`` (samples), ``duplicates`` (times received
        twice), ``off_grid`` (times not on the grid ``t_first + k T`` within 1 % of T),
        ``first_s``, ``last_s``, ``period_s``.
    """
    t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
    t = np.sort(t[t >= 0])
    period_ns = int(round(float(period_s) * 1e9))
    u = np.unique(t)
    out = {'period_s': float(period_s), 'received': int(u.size),
           'duplicates': int(t.size - u.size)}
    if u.size == 0 or period_ns <= 0:
        out.update({'expected': 0, 'missed': 0, 'missed_fraction': 0.0, 'gaps': 0,
                    'largest_gap': 0, 'off_grid': 0, 'first_s': None, 'last_s': None})
        return out
    k = (u - u[0]) / period_ns
    kr = np.round(k).astype(np.int64)
    expected = int(kr[-1]) + 1
    steps = np.diff(kr)
    out.update({'expected': expected, 'missed': int(expected - np.unique(kr).size),
                'gaps': int(np.count_nonzero(steps > 1)),
                'largest_gap': int(max(0, int(steps.max()) - 1)) if steps.size else 0,
                'off_grid': int(np.count_nonzero(np.abs(k - kr) > 0.01)),
                'first_s': float(u[0]) * 1e-9, 'last_s': float(u[-1]) * 1e-9})
    out['missed_fraction'] = out['missed'] / expected
    return out


def coverage_line(cov, time_base):
    """One line of text: ``received of expected samples (missed ...), time base ...``."""
    base = TIME_BASES.get(time_base, time_base)
    if time_base not in ('joint_states', 'clock') or not cov or not cov.get('expected'):
        return f'sample times from {base}'
    line = (f'{cov["received"]} of {cov["expected"]} samples received, {cov["missed"]} missed '
            f'({100.0 * cov["missed_fraction"]:.3g} %')
    if cov['missed']:
        line += f', {cov["gaps"]} gaps, the largest {cov["largest_gap"]} samples'
    line += f'); sample times from {base}'
    if cov.get('unpaired'):
        line += f'; {cov["unpaired"]} leg_state samples without a stamp left out'
    if cov['off_grid']:
        line += f'; {cov["off_grid"]} times off the {cov["period_s"]:g} s grid'
    return line
