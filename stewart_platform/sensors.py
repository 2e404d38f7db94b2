# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Sensor and converter models: what a transducer and an A/D or D/A converter make of a value.

ROS-free, for the simulated plant and for a hardware virtual rig alike. One channel::

    measured = quantise(gain * true + offset + noise, bits, full_scale)

* :func:`quantise` rounds to the nearest code of an ideal ``bits``-bit converter (mid-tread,
  clipped to its range): unipolar ``[0, full_scale]`` with ``LSB = full_scale / 2^bits`` or bipolar
  ``[-full_scale, full_scale)`` with ``LSB = 2 full_scale / 2^bits``; 0 bits: no quantisation.
* :class:`Channels`: gains, offsets (per channel), white Gaussian noise from a seeded
  ``numpy.random.Generator`` (a given seed always gives the same sequence), and a converter.
* :class:`LegSensors`: the leg length and pressure channels of a preset
  (:class:`stewart_platform.preset.Sensors`), applied to a ``leg_state`` (n, 3) array
  (length [m], velocity [m/s], pressure [Pa]); the velocity is passed through scaled by the
  length gain (it is the rate of the measured length, without its noise).
* :func:`quantise_command`: the spool command through the valve's D/A converter
  (``valve.dac_bits`` over ``+/- valve.dac_full_scale_v``, i.e. ``u`` in [-1, 1]).

The offset of a pressure transducer shows up as a static length error under pressure feedback
(``docs/preset.md`` section 7.5).
"""

import math

import numpy as np
from numba import njit

from stewart_platform.errors import InputError


@njit(cache=True, nogil=True)
def _measure_kernel(y, gain, offset, noise, draws, steps, tops, out):
    """``out = quantise(gain * y[:, (0, 2)] + offset + noise * draws)`` per channel column
    (``steps[k] = 0``: not quantised); the rate column scaled by the length gain.
    """
    for i in range(y.shape[0]):
        out[i, 1] = gain[i, 0] * y[i, 1]
        for k in range(2):
            v = gain[i, k] * y[i, 2 * k] + offset[i, k] + noise[k] * draws[k, i]
            if steps[k] > 0.0:
                v = min(max(np.rint(v / steps[k]), 0.0), tops[k]) * steps[k]
            out[i, 2 * k] = v


@njit(cache=True, nogil=True)
def _bipolar_kernel(u, step, lo, hi, out):
    for i in range(u.shape[0]):
        out[i] = min(max(np.rint(u[i] / step), lo), hi) * step


def lsb(bits, full_scale, bipolar=False):
    """Size of one code of a ``bits``-bit converter over ``full_scale`` [unit of full_scale]."""
    if isinstance(bits, bool) or int(bits) != bits or not 0 < bits <= 52:
        raise InputError(f'bits = {bits!r} must be an integer in [1, 52]')
    if not (math.isfinite(full_scale) and full_scale > 0.0):
        raise InputError(f'full_scale = {full_scale!r} must be finite and positive')
    return (2.0 if bipolar else 1.0) * full_scale / 2.0 ** int(bits)


def quantise(value, bits, full_scale, bipolar=False):
    """``value`` as an ideal ``bits``-bit converter reads it (any shape; 0 bits: unchanged).

    Rounds to the nearest code ``k LSB`` (ties to even) and clips to the converter's codes:
    ``k`` in ``[0, 2^bits - 1]`` (unipolar) or ``[-2^(bits-1), 2^(bits-1) - 1]`` (bipolar).

    :param value: float or array [unit of ``full_scale``].
    :param bits: resolution; 0 returns ``value`` as float64.
    :param full_scale: range [unit]; :param bipolar: signed converter.
    """
    v = np.asarray(value, dtype=np.float64)
    if bits == 0:
        return v.copy() if v.ndim else float(v)
    step = lsb(bits, full_scale, bipolar)
    top = 2.0 ** int(bits) - 1.0
    lo, hi = (-(top + 1.0) / 2.0, (top - 1.0) / 2.0) if bipolar else (0.0, top)
    out = np.clip(np.round(v / step), lo, hi) * step
    return out if out.ndim else float(out)


def quantise_command(u, bits, bipolar_full_scale=1.0):
    """A normalised command ``u`` (in [-1, 1]) through a ``bits``-bit bipolar D/A converter:
    :func:`quantise` with ``bipolar=True`` (compiled for a 1-D array).
    """
    if bits == 0:
        return quantise(u, 0, bipolar_full_scale)
    v = np.asarray(u, dtype=np.float64)
    if v.ndim != 1:
        return quantise(v, bits, bipolar_full_scale, bipolar=True)
    top = 2.0 ** int(bits) - 1.0
    out = np.empty(v.shape[0])
    _bipolar_kernel(v, lsb(bits, bipolar_full_scale, True), -(top + 1.0) / 2.0,
                    (top - 1.0) / 2.0, out)
    return out


class Channels:
    """``n`` measurement channels of one kind: gain, offset, noise and converter.

    :param gain: (n,) or scalar [-]; :param offset: (n,) or scalar [unit].
    :param noise_std: standard deviation of the white Gaussian noise [unit] (0: none).
    :param bits: converter resolution (0: none); :param full_scale: converter range [unit],
        unipolar ``[0, full_scale]``.
    :param rng: a ``numpy.random.Generator`` (shared by the channels of one rig), or a seed.
    :param n: number of channels.
    """

    def __init__(self, n, gain=1.0, offset=0.0, noise_std=0.0, bits=0, full_scale=1.0,
                 rng=0):
        self.n = int(n)
        self.gain = np.broadcast_to(np.asarray(gain, dtype=np.float64), (self.n,)).copy()
        self.offset = np.broadcast_to(np.asarray(offset, dtype=np.float64), (self.n,)).copy()
        for name, arr in (('gain', self.gain), ('offset', self.offset)):
            if not np.all(np.isfinite(arr)):
                raise InputError(f'{name} = {arr!r} must be finite')
        if not (math.isfinite(noise_std) and noise_std >= 0.0):
            raise InputError(f'noise_std = {noise_std!r} must be finite and >= 0')
        self.noise_std = float(noise_std)
        self.bits = int(bits)
        if self.bits:
            lsb(self.bits, full_scale)
        self.full_scale = float(full_scale)
        self.rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)

    def measure(self, true):
        """Measured values (n,) of the true values ``true`` (n,); draws new noise each call."""
        v = self.gain * np.asarray(true, dtype=np.float64) + self.offset
        if self.noise_std:
            v = v + self.noise_std * self.rng.standard_normal(self.n)
        return quantise(v, self.bits, self.full_scale)


class LegSensors:
    """Length and pressure transducers of ``n`` legs from a preset's ``sensors.*`` fields.

    :param spec: :class:`stewart_platform.preset.Sensors`.
    :param n: number of legs (6, or 1 for the single leg: its first channel).
    """

    def __init__(self, spec, n=6):
        self.spec = spec
        self.n = int(n)
        self.reset()

    def reset(self):
        """Restart the noise sequence from the seed."""
        sp, n = self.spec, self.n
        rng = np.random.default_rng(sp.seed)
        self.length = Channels(n, sp.length_gain[:n], sp.length_offset[:n], sp.length_noise,
                               sp.length_bits, sp.length_full_scale, rng)
        self.pressure = Channels(n, sp.pressure_gain[:n], sp.pressure_offset[:n],
                                 sp.pressure_noise, sp.pressure_bits, sp.pressure_full_scale, rng)

        # the two channels side by side, for one vectorised pass per measurement
        self._gain = np.column_stack([self.length.gain, self.pressure.gain])
        self._offset = np.column_stack([self.length.offset, self.pressure.offset])
        self._noise = np.array([self.length.noise_std, self.pressure.noise_std])
        chans = (self.length, self.pressure)
        self._steps = np.array([lsb(c.bits, c.full_scale) if c.bits else 0.0 for c in chans])
        self._tops = np.array([2.0 ** c.bits - 1.0 for c in chans])
        self._zero = np.zeros((2, n))
        self._rng = rng

    def measure(self, leg_state):
        """The measured ``leg_state`` (n, 3) of the true one (n, 3): length, rate, pressure.

        The model of :meth:`Channels.measure` on each channel in one vectorised pass; every call
        draws the noise of both channels (length first), even where one has none.
        """
        y = np.ascontiguousarray(leg_state, dtype=np.float64)
        if y.shape != (self.n, 3):
            raise InputError(f'leg_state must be ({self.n}, 3), got {y.shape}')
        draws = self._rng.standard_normal((2, self.n)) if self._noise.any() else self._zero
        out = np.empty((self.n, 3))
        _measure_kernel(y, self._gain, self._offset, self._noise, draws, self._steps,
                        self._tops, out)
        return out
