# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Link-space leg control laws (paper section 5), pure and vectorised over the legs.

Each law is an object with ``reset()`` and ``update(setpoint, measured, feedforward=None)``:

* ``setpoint``: desired leg lengths ``l_d``, shape (n,) [m];
* ``measured``: the ``leg_state`` layout, shape (n, 3): length [m], velocity [m/s], blind-end
  pressure [Pa] per leg;
* ``feedforward`` (``model_based`` only): shape (n, 2): the blind-end pressure the desired motion
  needs ``P_c,ff`` [Pa] and the desired leg velocity [m/s]; ``None`` means none.

It returns the normalised spool command ``u = X_v / X_max`` in [-1, 1], shape (n,). A non-finite
setpoint, measurement or feed-forward gives the safe output (spool at null, ``u = 0``) for that
leg and sets :attr:`LegLaw.fault` (a per-leg bool array) until the next clean update.

Laws (gains in physical units):

* ``p``: ``X_v = K_p A (l_d - l)``;
* ``pressure_feedback``: eq. 38-39, ``X_v = K_p A (l_d - l) - K_p A (l_d - L) P_c / beta`` with the
  absolute ``P_c`` (L: the length at which the blind chamber's volume would be zero,
  ``l_min - V_dead / A``, not the stroke); the static offset of this form is
  ``-(l_d - L) P_c0 / beta`` (about -1.8 mm for the default preset);
* ``model_based``: pressure feedback on ``P_c - P_c,ff``, which removes that offset, plus an
  optional velocity feed-forward ``X_v,ff = k_ff A l_dot_d / K_q``.
"""

import math

import numpy as np

from stewart_platform.errors import InputError

LAW_NAMES = ('p', 'pressure_feedback', 'model_based')


def _check_gain(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f'gain {name} = {value!r} is not a number') from None
    if not math.isfinite(v) or v < 0.0:
        raise InputError(f'gain {name} = {value!r} must be finite and >= 0')
    return v


class LegLaw:
    """Common parts: gains, saturation, the safe output and the fault flag.

    :param platform: :class:`stewart_platform.preset.Platform` (areas, X_max, beta, L).
    :param kp: position gain K_p [1/m^2] (``X_v = K_p A e``).
    :param n_legs: number of legs (6 on the platform, 1 for the single-cylinder studies).
    """

    name = ''
    #: Names of the gains :meth:`set_gains` may change.
    gain_names = ('kp',)

    def __init__(self, platform, kp, n_legs=6):
        act = platform.actuator
        self.area = act.bore_area
        self.spool_max = act.spool_max
        self.beta = act.bulk_modulus
        self.zero_volume_length = act.zero_volume_length(platform.geometry.l_min)
        self.n_legs = int(n_legs)
        self.kp = _check_gain('kp', kp)
        self.fault = np.zeros(self.n_legs, dtype=bool)
        self.last_command = np.zeros(self.n_legs)

    def set_gains(self, **gains):
        """Change gains at run time; each is validated (finite, >= 0) before any is applied."""
        for key in gains:
            if key not in self.gain_names:
                raise InputError(f'{self.name} has no gain {key!r}; its gains are '
                                 f'{", ".join(self.gain_names)}')
        checked = {k: _check_gain(k, v) for k, v in gains.items()}
        for key, value in checked.items():
            setattr(self, key, value)

    def reset(self):
        """Forget faults and the last command (the laws are static: no other state)."""
        self.fault[:] = False
        self.last_command = np.zeros(self.n_legs)

    def _inputs(self, setpoint, measured):
        l_d = np.asarray(setpoint, dtype=np.float64).reshape(-1)
        y = np.asarray(measured, dtype=np.float64)
        if l_d.shape != (self.n_legs,) or y.shape != (self.n_legs, 3):
            raise InputError(f'setpoint must be ({self.n_legs},) and measured ({self.n_legs}, 3), '
                             f'got {np.shape(setpoint)} and {np.shape(measured)}')
        return l_d, y

    def _spool(self, l_d, y, feedforward):
        raise NotImplementedError

    def update(self, setpoint, measured, feedforward=None):
        """One control step: normalised spool commands (n,) in [-1, 1] (see module docstring)."""
        l_d, y = self._inputs(setpoint, measured)
        with np.errstate(invalid='ignore', over='ignore'):
            x_v = self._spool(l_d, y, feedforward)  # non-finite legs are masked below
        bad = ~np.isfinite(x_v) | ~np.isfinite(l_d) | ~np.all(np.isfinite(y), axis=1)
        if feedforward is not None and isinstance(self, ModelBasedLaw):
            bad |= ~np.all(np.isfinite(np.asarray(feedforward, dtype=np.float64)), axis=1)
        self.fault = bad
        u = np.where(bad, 0.0, np.clip(x_v / self.spool_max, -1.0, 1.0))
        self.last_command = u
        return u


class ProportionalLaw(LegLaw):
    """Plain P control: ``X_v = K_p A (l_d - l)``."""

    name = 'p'

    def _spool(self, l_d, y, feedforward):
        return self.kp * self.area * (l_d - y[:, 0])


class PressureFeedbackLaw(LegLaw):
    """Eq. 39: ``X_v = K_p A (l_d - l) - K_p A (l_d - L) P_c / beta`` (absolute P_c)."""

    name = 'pressure_feedback'

    def _spool(self, l_d, y, feedforward):
        ka = self.kp * self.area
        return ka * (l_d - y[:, 0]) - ka * (l_d - self.zero_volume_length) * y[:, 2] / self.beta


class ModelBasedLaw(LegLaw):
    """Pressure feedback on ``P_c - P_c,ff`` plus an optional velocity feed-forward.

    :param kq: flow gain K_q [m^2/s] used by the velocity feed-forward (default: the preset's
        large-signal value at the static operating point, computed by the caller).
    :param kff: velocity feed-forward weight in [0, 1] (0: off).
    """

    name = 'model_based'
    gain_names = ('kp', 'kq', 'kff')

    def __init__(self, platform, kp, n_legs=6, kq=1.85, kff=0.0):
        super().__init__(platform, kp, n_legs)
        self.kq = _check_gain('kq', kq)
        self.kff = _check_gain('kff', kff)

    def _spool(self, l_d, y, feedforward):
        if feedforward is None:
            raise InputError('model_based needs a feed-forward (P_c,ff, l_dot_d) per leg')
        ff = np.asarray(feedforward, dtype=np.float64)
        if ff.shape != (self.n_legs, 2):
            raise InputError(f'feedforward must be ({self.n_legs}, 2), got {ff.shape}')
        ka = self.kp * self.area
        x_v = ka * (l_d - y[:, 0]) - ka * (l_d - self.zero_volume_length) * (y[:, 2] - ff[:, 0]) \
            / self.beta
        if self.kff > 0.0:
            x_v = x_v + self.kff * self.area * ff[:, 1] / self.kq
        return x_v


LAWS = {'p': ProportionalLaw, 'pressure_feedback': PressureFeedbackLaw,
        'model_based': ModelBasedLaw}


def make_law(name, platform, kp=None, n_legs=6, **kwargs):
    """Build a law by name; ``kp`` defaults to the preset's gain for that law.

    :raises InputError: for an unknown name or a bad gain.
    """
    if name not in LAWS:
        raise InputError(f'unknown control law {name!r}; choose one of {", ".join(LAW_NAMES)}')
    if kp is None:
        kp = platform.control.kp_p_only if name == 'p' else platform.control.kp_pressure_feedback
    return LAWS[name](platform, kp, n_legs=n_legs, **kwargs)
