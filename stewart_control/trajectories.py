# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Pose trajectory generators with analytic derivatives (ROS-free).

Every generator evaluates a trajectory at sample times ``t`` (N,) [s] and returns a
:class:`PoseTrajectory` ``(poses, rates, accels)``, each (N, 6): the absolute pose
``(x, y, z, roll, pitch, yaw)`` of {p} in {b} [m, rad] and its first and second time derivatives
[m/s, rad/s; m/s^2, rad/s^2] (derivatives of the pose coordinates, not the twist: convert with
:func:`stewart_platform.dynamics.euler_rates_to_twist`). The motion is an offset along one axis
(or a sum of them) from a ``centre`` pose:

* ``centre=None``: the home pose of the default preset (``ubc_1997``);
* a :class:`stewart_platform.preset.Platform` or :class:`~stewart_platform.preset.Geometry`: its
  home pose;
* a pose (6,) [m, rad].

Axes are named ``'x', 'y', 'z', 'roll', 'pitch', 'yaw'`` (or given as an index 0..5); amplitudes
are in m for x, y, z and rad for the angles.

Fade-in (``smooth_start_s = T > 0``): the offset is multiplied by the raised cosine
``w(t) = (1 - cos(pi t / T)) / 2`` for ``0 <= t < T`` (``w = 0`` before, ``w = 1`` after), so the
pose and its rate start from rest and are continuous everywhere. The acceleration is continuous at
``t = 0`` when the offset and its rate vanish there (a sine of phase 0), and at ``t = T`` it jumps
by ``-(pi / T)^2 / 2`` times the offset at ``T`` (zero when ``T`` is a whole number of half
periods of a phase-0 sine). Without a fade-in a sine of phase 0 starts at its natural zero
crossing: the pose is continuous but the rate steps from 0 to ``A 2 pi f`` at ``t = 0`` if the
caller holds the pose still before.

Time ``t`` must be finite and strictly increasing. Bad input raises
:class:`stewart_platform.errors.InputError` with the offending value.
"""

import math
from pathlib import Path
from typing import NamedTuple

import numpy as np

from stewart_platform.conventions import AXES
from stewart_platform.errors import InputError

#: Columns of a trajectory CSV file (:func:`from_csv`).
CSV_COLUMNS = ('t',) + AXES


class PoseTrajectory(NamedTuple):
    """A sampled pose trajectory; unpacks as ``poses, rates, accels``.

    :param poses: (N, 6) [m, rad].
    :param rates: (N, 6) first time derivatives [m/s, rad/s].
    :param accels: (N, 6) second time derivatives [m/s^2, rad/s^2].
    """

    poses: np.ndarray
    rates: np.ndarray
    accels: np.ndarray


class TimedTrajectory(NamedTuple):
    """A pose trajectory with its sample times (:func:`from_csv`); unpacks as 4 arrays.

    :param t: (N,) [s]; :param poses, rates, accels: (N, 6), as :class:`PoseTrajectory`.
    """

    t: np.ndarray
    poses: np.ndarray
    rates: np.ndarray
    accels: np.ndarray


# -- validation -----------------------------------------------------------------------------

def axis_index(axis):
    """Index 0..5 of an axis name (``'x'`` .. ``'yaw'``) or index.

    :raises InputError: for anything else.
    """
    if isinstance(axis, str):
        key = axis.strip().lower()
        if key in AXES:
            return AXES.index(key)
    elif isinstance(axis, (int, np.integer)) and not isinstance(axis, bool) and 0 <= axis < 6:
        return int(axis)
    raise InputError(f'axis {axis!r} is not one of {", ".join(AXES)} (or an index 0..5)')


def _finite(name, value, *, low=None, positive=False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f'{name} = {value!r} is not a number') from None
    if not math.isfinite(v):
        raise InputError(f'{name} = {value!r} is not finite')
    if positive and v <= 0.0:
        raise InputError(f'{name} = {value!r} must be > 0')
    if low is not None and v < low:
        raise InputError(f'{name} = {value!r} must be >= {low:g}')
    return v


def as_times(t):
    """Sample times as a float64 array (N,): finite and strictly increasing.

    :param t: scalar or 1-D array [s].
    :raises InputError: naming the first bad sample.
    """
    try:
        arr = np.asarray(t, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f'sample times must be numeric, got {t!r}') from None
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or arr.size == 0:
        raise InputError(f'sample times must be a non-empty 1-D array, got shape {np.shape(t)}')
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise InputError(f'sample time t[{bad[0]}] = {arr[bad[0]]!r} is not finite')
    step = np.diff(arr)
    bad = np.flatnonzero(~(step > 0.0))
    if bad.size:
        k = int(bad[0])
        raise InputError(f'sample times must be strictly increasing: t[{k}] = {arr[k]!r} s, '
                         f't[{k + 1}] = {arr[k + 1]!r} s')
    return arr


def centre_pose(centre=None):
    """Return the centre pose (6,) [m, rad] of a generator (see the module docstring)."""
    if centre is None:
        from stewart_platform.preset import load_preset
        return np.array(load_preset().geometry.home_pose, dtype=np.float64)
    geo = getattr(centre, 'geometry', centre)
    if hasattr(geo, 'home_pose'):
        return np.array(geo.home_pose, dtype=np.float64)
    try:
        arr = np.asarray(centre, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f'centre must be a pose (6,), a Geometry or a Platform, got '
                         f'{centre!r}') from None
    if arr.shape != (6,) or not np.all(np.isfinite(arr)):
        raise InputError(f'centre must be a finite pose (6,) [m, rad], got {centre!r}')
    return arr.copy()


def sample_times(duration_s, period_s):
    """Return times ``0, T_s, 2 T_s, ...`` below ``duration_s``: ``round(duration / T_s)`` of them.

    :param duration_s: > 0 [s]; :param period_s: sample period > 0 [s].
    """
    duration_s = _finite('duration_s', duration_s, positive=True)
    period_s = _finite('period_s', period_s, positive=True)
    n = max(1, int(round(duration_s / period_s)))
    return np.arange(n) * period_s


# -- building blocks ------------------------------------------------------------------------

def fade_in(t, duration_s):
    """Raised-cosine fade-in ``w(t)`` and its two derivatives, each (N,).

    ``w = (1 - cos(pi t / T)) / 2`` on ``[0, T)``, 0 before, 1 after; ``T = 0`` gives ``w = 1``.

    :param t: (N,) [s]; :param duration_s: T >= 0 [s].
    :returns: ``(w, w_dot [1/s], w_ddot [1/s^2])``.
    """
    t = np.asarray(t, dtype=np.float64)
    duration_s = _finite('smooth_start_s', duration_s, low=0.0)
    if duration_s == 0.0:
        return np.ones_like(t), np.zeros_like(t), np.zeros_like(t)
    c = math.pi / duration_s
    inside = (t >= 0.0) & (t < duration_s)
    arg = c * np.clip(t, 0.0, duration_s)
    w = np.where(t >= duration_s, 1.0, np.where(inside, 0.5 * (1.0 - np.cos(arg)), 0.0))
    wd = np.where(inside, 0.5 * c * np.sin(arg), 0.0)
    wdd = np.where(inside, 0.5 * c * c * np.cos(arg), 0.0)
    return w, wd, wdd


def _assemble(t, centre, offsets, smooth_start_s):
    """Poses from per-axis offsets ``{axis: (s, s_dot, s_ddot)}`` with the optional fade-in."""
    n = t.size
    poses = np.tile(centre_pose(centre), (n, 1))
    rates = np.zeros((n, 6))
    accels = np.zeros((n, 6))
    w, wd, wdd = fade_in(t, smooth_start_s)
    for j, (s, sd, sdd) in offsets.items():
        poses[:, j] += w * s
        rates[:, j] += wd * s + w * sd
        accels[:, j] += wdd * s + 2.0 * wd * sd + w * sdd
    return PoseTrajectory(poses, rates, accels)


def _sine_terms(t, amplitude, freq_hz, phase):
    om = 2.0 * math.pi * freq_hz
    arg = om * t + phase
    s, c = np.sin(arg), np.cos(arg)
    return amplitude * s, amplitude * om * c, -amplitude * om * om * s


# -- generators -----------------------------------------------------------------------------

def sine(t, axis, amplitude, freq_hz, centre=None, phase=0.0, *, smooth_start_s=0.0):
    """``centre + A sin(2 pi f t + phase)`` along one axis.

    :param t: sample times (N,) [s].
    :param axis: axis name or index.
    :param amplitude: A [m or rad].
    :param freq_hz: f >= 0 [Hz].
    :param centre: centre pose (see the module docstring).
    :param phase: [rad]; 0 starts at the zero crossing, moving towards +A.
    :param smooth_start_s: raised-cosine fade-in time T >= 0 [s] (0: none).
    :returns: :class:`PoseTrajectory`.
    """
    t = as_times(t)
    j = axis_index(axis)
    amplitude = _finite('amplitude', amplitude)
    freq_hz = _finite('freq_hz', freq_hz, low=0.0)
    phase = _finite('phase', phase)
    return _assemble(t, centre, {j: _sine_terms(t, amplitude, freq_hz, phase)}, smooth_start_s)


def multi_sine(t, components, centre=None, *, smooth_start_s=0.0):
    """Sum sines: ``centre + sum_k A_k sin(2 pi f_k t + phase_k)`` on their axes.

    :param t: sample times (N,) [s].
    :param components: iterable of ``(axis, amplitude, freq_hz)`` or
        ``(axis, amplitude, freq_hz, phase)``; several may share an axis.
    :param centre: centre pose; :param smooth_start_s: fade-in time [s] (applied to the sum).
    :returns: :class:`PoseTrajectory`.
    """
    t = as_times(t)
    offsets = {}
    comps = list(components)
    if not comps:
        raise InputError('multi_sine needs at least one (axis, amplitude, freq_hz[, phase])')
    for k, comp in enumerate(comps):
        if len(comp) not in (3, 4):
            raise InputError(f'component {k} = {comp!r} must be (axis, amplitude, freq_hz'
                             '[, phase])')
        j = axis_index(comp[0])
        amp = _finite(f'component {k} amplitude', comp[1])
        freq = _finite(f'component {k} freq_hz', comp[2], low=0.0)
        phase = _finite(f'component {k} phase', comp[3]) if len(comp) == 4 else 0.0
        terms = _sine_terms(t, amp, freq, phase)
        if j in offsets:
            terms = tuple(a + b for a, b in zip(offsets[j], terms))
        offsets[j] = terms
    return _assemble(t, centre, offsets, smooth_start_s)


def step(t, axis, amplitude, t0=0.0, centre=None, *, rise_s=0.0):
    """Step by ``amplitude`` along one axis at ``t0``.

    With ``rise_s = 0`` (an ideal step) the pose jumps at ``t0`` (``t >= t0`` is the new value)
    and the rates and accelerations are zero at every sample: the step's derivatives are impulses
    at ``t0``, which a sampled array cannot hold. With ``rise_s > 0`` the step is a raised-cosine
    transition over ``[t0, t0 + rise_s]`` with analytic, continuous rates (peak
    ``pi A / (2 rise_s)``).

    :param t: sample times (N,) [s]; :param axis: axis name or index; :param amplitude: [m, rad].
    :param t0: step time [s]; :param centre: centre pose (the value before the step).
    :param rise_s: transition time >= 0 [s].
    :returns: :class:`PoseTrajectory`.
    """
    t = as_times(t)
    j = axis_index(axis)
    amplitude = _finite('amplitude', amplitude)
    t0 = _finite('t0', t0)
    rise_s = _finite('rise_s', rise_s, low=0.0)
    if rise_s == 0.0:
        s = np.where(t >= t0, amplitude, 0.0)
        zero = np.zeros_like(t)
        offsets = {j: (s, zero, zero)}
    else:
        w, wd, wdd = fade_in(t - t0, rise_s)
        offsets = {j: (amplitude * w, amplitude * wd, amplitude * wdd)}
    return _assemble(t, centre, offsets, 0.0)


CHIRP_METHODS = ('linear', 'logarithmic')


def chirp(t, axis, amplitude, f0, f1, centre=None, *, duration_s=None, method='linear',
          phase=0.0, smooth_start_s=0.0):
    """Sweep a sine ``A sin(theta(t) + phase)`` from ``f0`` to ``f1`` over ``[0, duration_s]``.

    Instantaneous frequency ``f(t) = theta_dot / (2 pi)``: ``f0 + (f1 - f0) t / D`` (``'linear'``)
    or ``f0 (f1 / f0)^(t / D)`` (``'logarithmic'``, needs ``f0, f1 > 0``) for ``0 <= t <= D``;
    ``f0`` before 0 and ``f1`` after ``D``, with ``theta`` continuous (``theta(0) = 0``). The rates
    are continuous; the acceleration jumps by ``A cos(theta + phase) theta_ddot`` at 0 and ``D``
    where the sweep rate ``theta_ddot`` starts and stops.

    :param t: sample times (N,) [s]; :param axis: axis name or index; :param amplitude: [m, rad].
    :param f0, f1: start and end frequency >= 0 [Hz].
    :param centre: centre pose.
    :param duration_s: sweep time D > 0 [s]; default the last sample time.
    :param method: ``'linear'`` or ``'logarithmic'``.
    :param phase: [rad]; :param smooth_start_s: fade-in time [s].
    :returns: :class:`PoseTrajectory`.
    """
    t = as_times(t)
    j = axis_index(axis)
    amplitude = _finite('amplitude', amplitude)
    f0 = _finite('f0', f0, low=0.0)
    f1 = _finite('f1', f1, low=0.0)
    phase = _finite('phase', phase)
    dur = _finite('duration_s', t[-1] if duration_s is None else duration_s, positive=True)
    if method not in CHIRP_METHODS:
        raise InputError(f'chirp method {method!r} is not one of {", ".join(CHIRP_METHODS)}')
    tau = np.clip(t, 0.0, dur)
    inside = (t >= 0.0) & (t <= dur)
    if method == 'linear':
        rate = (f1 - f0) / dur
        theta_in = 2.0 * math.pi * (f0 * tau + 0.5 * rate * tau ** 2)
        f_in = f0 + rate * tau
        fdot_in = np.full_like(t, rate)
    else:
        if f0 <= 0.0 or f1 <= 0.0:
            raise InputError(f'a logarithmic chirp needs f0, f1 > 0, got {f0!r}, {f1!r}')
        if f0 == f1:
            theta_in = 2.0 * math.pi * f0 * tau
            f_in = np.full_like(t, f0)
            fdot_in = np.zeros_like(t)
        else:
            k = math.log(f1 / f0) / dur
            f_in = f0 * np.exp(k * tau)
            theta_in = 2.0 * math.pi * f0 * np.expm1(k * tau) / k
            fdot_in = k * f_in
    theta = theta_in + 2.0 * math.pi * np.where(t < 0.0, f0 * t, 0.0) \
        + 2.0 * math.pi * np.where(t > dur, f1 * (t - dur), 0.0)
    freq = np.where(t < 0.0, f0, np.where(t > dur, f1, f_in))
    theta_d = 2.0 * math.pi * freq
    theta_dd = np.where(inside, 2.0 * math.pi * fdot_in, 0.0)
    s, c = np.sin(theta + phase), np.cos(theta + phase)
    terms = (amplitude * s, amplitude * c * theta_d,
             amplitude * (c * theta_dd - s * theta_d ** 2))
    return _assemble(t, centre, {j: terms}, smooth_start_s)


def chirp_frequency(t, f0, f1, duration_s, method='linear'):
    """Instantaneous frequency [Hz] of :func:`chirp` at ``t`` (N,) (for plots and analysis)."""
    t = np.asarray(t, dtype=np.float64)
    tau = np.clip(t, 0.0, duration_s)
    if method == 'linear':
        return f0 + (f1 - f0) * tau / duration_s
    if method == 'logarithmic':
        return f0 * (f1 / f0) ** (tau / duration_s)
    raise InputError(f'chirp method {method!r} is not one of {", ".join(CHIRP_METHODS)}')


# -- recorded trajectories ------------------------------------------------------------------

def from_csv(path, *, unwrap_angles=True):
    """Read timestamped poses ``t, x, y, z, roll, pitch, yaw`` (comma-separated) [s, m, rad].

    A first line that is not numeric is taken as a header (its names are not interpreted: the
    columns are positional). Rates and accelerations are second-order finite differences on the
    (possibly non-uniform) time grid, one-sided at the ends (``numpy.gradient``, ``edge_order=2``),
    so a quadratic motion is differentiated exactly. With ``unwrap_angles`` the angle columns are
    unwrapped first (a yaw passing +/-pi stays continuous; the returned angles are the unwrapped
    ones, the same rotations).

    :param path: file path.
    :returns: :class:`TimedTrajectory` ``(t (N,), poses, rates, accels (N, 6))``, N >= 3.
    :raises InputError: on a wrong column count, a non-numeric or non-finite value (naming the
        line and column), fewer than 3 samples, or non-increasing time.
    :raises OSError: if the file cannot be read.
    """
    path = Path(path)
    rows = []
    header_allowed = True
    with open(path, 'r', encoding='utf-8') as fh:
        for lineno, raw in enumerate(fh, start=1):
            line = raw.strip()
            if not line or line.startswith('#'):
                continue
            first, header_allowed = header_allowed, False
            cells = [c.strip() for c in line.split(',')]
            try:
                values = [float(c) for c in cells]
            except ValueError:
                if first:
                    continue  # header
                raise InputError(f'{path}:{lineno}: non-numeric value in {line!r}') from None
            if len(values) != len(CSV_COLUMNS):
                raise InputError(f'{path}:{lineno}: expected {len(CSV_COLUMNS)} columns '
                                 f'({", ".join(CSV_COLUMNS)}), got {len(values)}')
            for col, v in zip(CSV_COLUMNS, values):
                if not math.isfinite(v):
                    raise InputError(f'{path}:{lineno}: column {col} = {v!r} is not finite')
            rows.append(values)
    if len(rows) < 3:
        raise InputError(f'{path}: needs at least 3 samples for the derivatives, got {len(rows)}')
    data = np.array(rows, dtype=np.float64)
    t = as_times(data[:, 0])
    poses = data[:, 1:].copy()
    if unwrap_angles:
        poses[:, 3:] = np.unwrap(poses[:, 3:], axis=0)
    rates = np.gradient(poses, t, axis=0, edge_order=2)
    accels = np.gradient(rates, t, axis=0, edge_order=2)
    return TimedTrajectory(t, poses, rates, accels)


def to_csv(path, t, poses):
    """Write ``t, x, y, z, roll, pitch, yaw`` with a header line (as :func:`from_csv` reads).

    :param t: (N,) [s]; :param poses: (N, 6) [m, rad].
    """
    t = as_times(t)
    poses = np.asarray(poses, dtype=np.float64)
    if poses.shape != (t.size, 6):
        raise InputError(f'poses must be ({t.size}, 6), got {poses.shape}')
    np.savetxt(path, np.column_stack([t, poses]), delimiter=',', header=','.join(CSV_COLUMNS),
               comments='', fmt='%.12g')
    return Path(path)
