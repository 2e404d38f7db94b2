# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""What a rider feels: a vestibular model of the otoliths and the semicircular canals (ROS-free).

Motion cueing is judged by what the rider perceives, not by what the platform does. The
models are the linear ones the cueing literature uses (Reid and Nahon 1985, Telban and Cardullo
2005, NASA/CR-2005-213747), one per head axis:

* **otoliths** sense the specific force ``f = a - g`` (m/s^2; at rest (0, 0, +g)); Young and
  Meiry's transfer function
  ``f_hat / f = K (tau_a s + 1) / ((tau_L s + 1)(tau_s s + 1))`` with ``tau_a = 13.2 s``,
  ``tau_L = 5.33 s``, ``tau_s = 0.66 s`` and ``K = 0.4`` (the gain is 0.4 at DC, 0.89 at its
  peak near 0.07 Hz, 0.43 at 0.5 Hz: sustained and fast changes of specific force are felt
  less than those of a few seconds);
* **semicircular canals** sense the angular velocity ``omega`` (rad/s) with adaptation;
  ``omega_hat / omega = tau_a tau_L s^2 / ((tau_a s + 1)(tau_L s + 1)(tau_s s + 1))`` with
  ``tau_L = 5.73 s``, ``tau_s = 0.005 s`` and ``tau_a = 80 s`` (unit gain from about 0.03 to
  30 Hz; a sustained rotation fades in tens of seconds).

Perception thresholds (Reid and Nahon): specific force 0.17 m/s^2 along x and y, 0.28 m/s^2
along z; angular velocity 3.0, 3.6 and 2.6 deg/s about x, y and z (roll, pitch, yaw).

:func:`perceived` filters a motion sampled uniformly; :func:`compare` gives the perceived
errors of a simulator against the vehicle it imitates: per-axis RMS and peak errors, false
cues (the simulator felt above threshold where the vehicle is not, or the opposite way) and
missed cues (the vehicle felt, the simulator not). Axes of the head frame: x forward, y left,
z up (REP 103).
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from stewart_platform.errors import InputError

#: Otolith time constants [s] and gain (Young and Meiry).
OTOLITH_TAU_A, OTOLITH_TAU_L, OTOLITH_TAU_S = 13.2, 5.33, 0.66
OTOLITH_GAIN = 0.4
#: Semicircular canal time constants [s].
CANAL_TAU_A, CANAL_TAU_L, CANAL_TAU_S = 80.0, 5.73, 0.005
#: Perception thresholds: specific force [m/s^2] (x, y, z), angular velocity [rad/s] (x, y, z).
FORCE_THRESHOLD = np.array([0.17, 0.17, 0.28])
RATE_THRESHOLD = np.radians([3.0, 3.6, 2.6])
GRAVITY = 9.81


def otolith_tf():
    """``(num, den)`` of the otolith model (continuous, descending powers of s)."""
    num = [OTOLITH_GAIN * OTOLITH_TAU_A, OTOLITH_GAIN]
    den = np.polymul([OTOLITH_TAU_L, 1.0], [OTOLITH_TAU_S, 1.0])
    return np.array(num), den


def canal_tf():
    """``(num, den)`` of the semicircular canal model."""
    num = [CANAL_TAU_A * CANAL_TAU_L, 0.0, 0.0]
    den = np.polymul(np.polymul([CANAL_TAU_A, 1.0], [CANAL_TAU_L, 1.0]), [CANAL_TAU_S, 1.0])
    return np.array(num), den


def _discrete(tf, dt):
    num, den = tf
    b, a, _ = signal.cont2discrete((num, den), dt, method='bilinear')
    return np.ravel(b), np.ravel(a)


def _uniform(t, name):
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)):
        raise InputError(f'{name}: times must be a finite 1-D array of at least 2 samples')
    dt = float(np.median(np.diff(t)))
    if not dt > 0.0 or np.max(np.abs(np.diff(t) - dt)) > 0.01 * dt + 1e-9:
        raise InputError(f'{name}: times must be uniform (resample first, see resample())')
    return dt


def resample(t, values, dt):
    """Values (N, ...) at times ``t`` (N,) linearly interpolated onto ``t[0] + k dt``.

    :returns: ``(t_uniform (K,), values (K, ...))``.
    """
    t = np.asarray(t, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if t.size < 2 or not np.all(np.diff(t) > 0):
        raise InputError('resample: times must increase')
    tu = t[0] + np.arange(int(math.floor((t[-1] - t[0]) / dt)) + 1) * dt
    flat = v.reshape(len(t), -1)
    out = np.column_stack([np.interp(tu, t, flat[:, j]) for j in range(flat.shape[1])])
    return tu, out.reshape((len(tu),) + v.shape[1:])


@dataclass(frozen=True)
class Perceived:
    """A perceived motion, sampled uniformly.

    :param t: times (K,) [s].
    :param specific_force: perceived specific force (K, 3) [m/s^2] (head frame).
    :param angular_velocity: perceived angular velocity (K, 3) [rad/s].
    """

    t: np.ndarray
    specific_force: np.ndarray
    angular_velocity: np.ndarray


def perceived(t, specific_force, angular_velocity):
    """The vestibular responses to a motion sampled at uniform times ``t`` (K,) [s].

    The filters start at rest in gravity: they act on the change of the specific force from
    (0, 0, g) (a rider sitting still feels (0, 0, g)) and on the angular velocity.

    :param specific_force: (K, 3) [m/s^2] in the head frame.
    :param angular_velocity: (K, 3) [rad/s] in the head frame.
    :raises InputError: on bad shapes, non-uniform or non-finite input.
    """
    dt = _uniform(t, 'perceived')
    f = np.asarray(specific_force, dtype=np.float64)
    w = np.asarray(angular_velocity, dtype=np.float64)
    if f.shape != (len(t), 3) or w.shape != (len(t), 3):
        raise InputError(f'perceived: specific_force and angular_velocity must be ({len(t)}, 3), '
                         f'got {f.shape} and {w.shape}')
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(w))):
        raise InputError('perceived: non-finite motion')
    bo, ao = _discrete(otolith_tf(), dt)
    bc, ac = _discrete(canal_tf(), dt)
    rest = np.array([0.0, 0.0, GRAVITY])
    f_hat = np.empty_like(f)
    w_hat = np.empty_like(w)
    for j in range(3):
        # the model acts on the change from rest in gravity (where the rider has been sitting)
        f_hat[:, j] = rest[j] + signal.lfilter(bo, ao, f[:, j] - rest[j])
        w_hat[:, j] = signal.lfilter(bc, ac, w[:, j])
    return Perceived(np.asarray(t, dtype=np.float64), f_hat, w_hat)


def _axis_stats(err, sim, ref, threshold):
    above_sim = np.abs(sim) > threshold
    above_ref = np.abs(ref) > threshold
    false = above_sim & (~above_ref | (np.sign(sim) != np.sign(ref)))
    missed = above_ref & ~above_sim
    return {'rms': np.sqrt(np.mean(err ** 2, axis=0)), 'peak': np.max(np.abs(err), axis=0),
            'false_cue_fraction': np.mean(false, axis=0),
            'missed_cue_fraction': np.mean(missed, axis=0)}


def compare(vehicle, simulator):
    """Perceived-motion errors of ``simulator`` against ``vehicle`` (both :class:`Perceived`,
    the same times).

    :returns: dict ``specific_force`` and ``angular_velocity``, each with per-axis arrays (3,)
        ``rms``, ``peak`` [m/s^2 or rad/s], ``false_cue_fraction`` (of the samples: the
        simulator felt above threshold where the vehicle is not, or with the opposite sign),
        ``missed_cue_fraction`` (the vehicle felt above threshold, the simulator not); and
        ``thresholds``.
    """
    if vehicle.t.shape != simulator.t.shape or not np.allclose(vehicle.t, simulator.t):
        raise InputError('compare: the two perceived motions must have the same times')
    out = {}
    for key, thr in (('specific_force', FORCE_THRESHOLD), ('angular_velocity', RATE_THRESHOLD)):
        sim = getattr(simulator, key)
        ref = getattr(vehicle, key)
        if key == 'specific_force':     # the gravity part is no cue
            sim = sim - np.array([0.0, 0.0, GRAVITY])
            ref = ref - np.array([0.0, 0.0, GRAVITY])
        out[key] = _axis_stats(sim - ref, sim, ref, thr)
    out['thresholds'] = {'specific_force_mps2': FORCE_THRESHOLD,
                         'angular_velocity_radps': RATE_THRESHOLD}
    return out
