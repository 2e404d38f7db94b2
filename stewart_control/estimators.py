# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Online identification of the bulk modulus: recursive least squares on each leg's pressure.

The blind chamber of every leg obeys (eq. 18-20, :func:`stewart_platform.hydraulics.
pressure_rate`)::

    dP_c/dt = beta / V(l) * (Q(X_v, P_c) - A l_dot),     V(l) = A (l - l_min) + V_dead

with ``Q`` the valve's flow (eq. 15-17, 27-29, :func:`stewart_platform.hydraulics.valve_flow`).
The pressure, the length and the velocity are measured (``leg_state``); the spool position is
not, so :class:`ValveModel` runs eq. 30 (exact zero-order-hold discretisation) on the commands
the controller itself sent, delayed by the preset's computation delay. The equation is linear in
``beta``; to keep the sensor noise out of a numerical derivative, both sides are integrated over
a window of ``N`` periods (the valve's flow by Simpson's rule per period, the spool at the
period's midpoint from the valve model: it moves at 70 Hz, faster than anything measured; the
piston's flow exactly from the measured length change, ``A (l_k - l_{k-1}) / V``)::

    Y_k = P_k - P_{k-N}  =  beta * Phi_k,     Phi_k = integral of phi over the window,
    phi = (Q(X_v, P_c) - A l_dot) / V(l)                                          [1/s]

and :class:`BulkModulusRLS` estimates ``beta`` per leg by recursive least squares with a
forgetting factor ``lambda`` (memory ``T_s / (1 - lambda)``, 0.2 s at the defaults), updating
only while the window carries information (``|beta_hat Phi| >= threshold``: the pressure
moved), the estimate clamped to [0.2, 5] x its initial value and the covariance bounded (no
wind-up at rest).

What it needs: a valve model that predicts the flow to well within the compressibility share of it
(``V / beta dP/dt`` against ``A l_dot``: under 1 % at 1 Hz motions, tens of % in the oil-spring
oscillations that a wrong ``beta`` lets grow), so it identifies best exactly when the loop needs
it. On the simulator the valve model is the plant's own; on hardware its error biases the
estimate (docs/sweeps.md).

:class:`AdaptiveBulkModulusLaw` wraps a pressure-feedback law (``pressure_feedback``,
``model_based``, ``modal_pressure_feedback``) and sets its assumed ``beta`` (:attr:`LegLaw.beta`)
to the estimate before every control step: the pressure-feedback gain follows the oil.
"""

import math

import numpy as np
from scipy import linalg

from stewart_platform import hydraulics
from stewart_platform.errors import InputError

#: Defaults of the estimator.
DEFAULTS = {'forgetting': 0.995, 'window': 10, 'threshold_pa': 1e3, 'bounds': (0.2, 5.0)}


class ValveModel:
    """Eq. 30 of each leg's spool, driven by the commands sent, exact ZOH per period.

    :param platform: preset (omega_e, xi_e, X_max, the computation delay).
    :param n_legs: number of legs.
    :param period: control period [s] (default the preset's).
    :param delay: computation delay [samples] (default the preset's).
    """

    def __init__(self, platform, n_legs=6, period=None, delay=None):
        act = platform.actuator
        self.period = float(platform.control.sample_period if period is None else period)
        self.delay = int(platform.control.delay_samples if delay is None else delay)
        self.n_legs = int(n_legs)
        self.spool_max = act.spool_max
        we, xi = act.omega_e, act.valve_damping
        a = np.array([[0.0, 1.0], [-we * we, -2.0 * xi * we]])
        b = np.array([0.0, we * we * act.spool_max])
        aug = np.zeros((3, 3))
        aug[:2, :2] = a * self.period
        aug[:2, 2] = b * self.period
        e = linalg.expm(aug)
        self._ad, self._bd = e[:2, :2], e[:2, 2]
        e = linalg.expm(0.5 * aug)
        self._ad_half, self._bd_half = e[:2, :2], e[:2, 2]
        self.state = None           # (2, n): spool position [m] and velocity [m/s]
        self.midpoint = None        # (n,): spool position half a period after the last sample
        self._queue = []

    def start(self, x_v):
        """Start at rest at spool positions ``x_v`` (n,) [m], that command queued."""
        x_v = np.asarray(x_v, dtype=np.float64)
        self.state = np.vstack([x_v, np.zeros(self.n_legs)])
        self._queue = [x_v / self.spool_max] * self.delay

    @property
    def position(self):
        """Estimated spool positions (n,) [m] at the current sample."""
        return self.state[0]

    def advance(self, u):
        """The command ``u`` (n,) was just computed: step the spool to the next sample."""
        u = np.clip(np.asarray(u, dtype=np.float64), -1.0, 1.0)
        if self.delay:
            self._queue.append(u)
            u = self._queue.pop(0)
        self.midpoint = (self._ad_half @ self.state + np.outer(self._bd_half, u))[0]
        self.state = self._ad @ self.state + np.outer(self._bd, u)


class BulkModulusRLS:
    """Per-leg recursive least squares of ``beta`` (see the module docstring).

    :param platform: preset (areas, volumes, valve, supply; the initial ``beta``).
    :param n_legs: number of legs.
    :param initial: initial estimate [Pa], scalar or (n,) (default the preset's bulk modulus).
    :param forgetting: ``lambda`` in (0.9, 1].
    :param window: integration window ``N`` [samples], 1..1000.
    :param threshold_pa: smallest ``|beta_hat Phi|`` that updates [Pa].
    """

    def __init__(self, platform, n_legs=6, initial=None, forgetting=DEFAULTS['forgetting'],
                 window=DEFAULTS['window'], threshold_pa=DEFAULTS['threshold_pa']):
        act = platform.actuator
        beta0 = act.bulk_modulus if initial is None else initial
        beta0 = np.broadcast_to(np.asarray(beta0, dtype=np.float64), (int(n_legs),)).copy()
        if not np.all(np.isfinite(beta0)) or np.any(beta0 <= 0.0):
            raise InputError(f'initial bulk modulus {initial!r} must be finite and > 0 [Pa]')
        if not (isinstance(forgetting, (int, float)) and 0.9 < forgetting <= 1.0):
            raise InputError(f'forgetting = {forgetting!r} must be in (0.9, 1]')
        if isinstance(window, bool) or int(window) != window or not 1 <= window <= 1000:
            raise InputError(f'window = {window!r} must be an integer in [1, 1000] samples')
        if not (math.isfinite(threshold_pa) and threshold_pa >= 0.0):
            raise InputError(f'threshold_pa = {threshold_pa!r} must be finite and >= 0')
        self.n_legs = int(n_legs)
        self.beta0 = beta0
        self.forgetting = float(forgetting)
        self.window = int(window)
        self.threshold = float(threshold_pa)
        self.hp = hydraulics.pack_hydraulics(platform)
        self.area = act.bore_area
        self.period = platform.control.sample_period
        self.valve = ValveModel(platform, n_legs)
        self.bounds = DEFAULTS['bounds']
        #: covariance of theta = beta / beta0 at the start, per leg [1/Pa^2]
        self.p_max = 1e-8
        self.reset()

    def reset(self):
        """Back to the initial estimate; the valve model restarts at the next sample."""
        self.theta = np.ones(self.n_legs)
        self.cov = np.full(self.n_legs, self.p_max)
        self.updates = np.zeros(self.n_legs, dtype=np.int64)
        self._p = []            # pressure change over each period of the window [Pa]
        self._phi = []          # integral of phi over each period [-]
        self._y_last = None
        self._phi_last = None
        self.valve.state = None

    @property
    def beta(self):
        """The estimate (n,) [Pa]."""
        return self.theta * self.beta0

    def _flow_term(self, y, x_v):
        """``Q(X_v, P_c) / V(l)`` per leg [1/s]."""
        out = np.empty(self.n_legs)
        for i in range(self.n_legs):
            out[i] = hydraulics.valve_flow(x_v[i], y[i, 2], self.hp) / \
                hydraulics.chamber_volume(y[i, 0], self.hp)
        return out

    def observe(self, y):
        """Take the ``leg_state`` (n, 3) of this sample; update the estimate where it informs.

        A sample with a non-finite value restarts the windows (no update from it).
        """
        y = np.asarray(y, dtype=np.float64)
        if not np.all(np.isfinite(y)):
            self._p, self._phi, self._y_last = [], [], None
            return self.beta
        if self.valve.state is None:
            self.valve.start([hydraulics.null_spool(p, self.hp) for p in y[:, 2]])
        phi = self._flow_term(y, self.valve.position)
        if self._y_last is not None and self.valve.midpoint is not None:
            # over the last period: the valve's flow by Simpson's rule, the spool at its midpoint
            # from the valve model and the pressure and length at the mean of their two
            # samples; the piston's flow exactly, A (l_k - l_{k-1}), over the mean volume
            mid_y = 0.5 * (y + self._y_last)
            mid = self._flow_term(mid_y, self.valve.midpoint)
            v_mid = np.array([hydraulics.chamber_volume(x, self.hp) for x in mid_y[:, 0]])
            self._phi.append(self.period / 6.0 * (self._phi_last + 4.0 * mid + phi)
                             - self.area * (y[:, 0] - self._y_last[:, 0]) / v_mid)
            self._p.append(y[:, 2] - self._y_last[:, 2])
        self._y_last, self._phi_last = y.copy(), phi
        if len(self._p) > self.window:
            self._p.pop(0)
            self._phi.pop(0)
        if len(self._p) == self.window:
            self._update(np.sum(self._p, axis=0), self.beta0 * np.sum(self._phi, axis=0))
        return self.beta

    def _update(self, dp, big):
        use = np.abs(self.theta * big) >= self.threshold
        if not np.any(use):
            return
        lam = self.forgetting
        err = dp - self.theta * big
        gain = self.cov * big / (lam + big * self.cov * big)
        theta = np.clip(self.theta + gain * err, *self.bounds)
        cov = np.minimum((self.cov - gain * big * self.cov) / lam, self.p_max)
        self.theta = np.where(use, theta, self.theta)
        self.cov = np.where(use, cov, self.cov)
        self.updates += use

    def sent(self, u):
        """The command (n,) the controller just sent (advances the valve model)."""
        if self.valve.state is not None:
            self.valve.advance(np.where(np.isfinite(u), u, 0.0))


class AdaptiveBulkModulusLaw:
    """A pressure-feedback law whose assumed ``beta`` is the on-line estimate.

    Behaves as the wrapped law (``reset``, ``update``, ``fault``, ``kp``, ``set_gains``, ...);
    :attr:`estimator` is the :class:`BulkModulusRLS`.

    :param law: a law of :mod:`stewart_control.laws` with a pressure term (not ``p``).
    :param platform: preset of the estimator's models.
    :param initial: initial estimate [Pa] (default: the law's own ``beta``).
    :param estimator_options: keywords of :class:`BulkModulusRLS`.
    """

    def __init__(self, law, platform, initial=None, **estimator_options):
        if law.name == 'p':
            raise InputError('bulk-modulus identification needs a law with pressure feedback, '
                             'not p')
        self.law = law
        start = law.beta if initial is None else initial
        self.estimator = BulkModulusRLS(platform, law.n_legs, start, **estimator_options)
        self.law.beta = self.estimator.beta

    def __getattr__(self, name):
        return getattr(self.__dict__['law'], name)

    def reset(self):
        """Reset the law and the estimate (back to the initial value)."""
        self.law.reset()
        self.estimator.reset()
        self.law.beta = self.estimator.beta

    def update(self, setpoint, measured, feedforward=None):
        """Estimate, set the law's ``beta``, run the law; returns its commands (n,)."""
        self.law._inputs(setpoint, measured)       # the law's shape check first
        self.law.beta = self.estimator.observe(measured)
        u = self.law.update(setpoint, measured, feedforward)
        self.estimator.sent(u)
        return u
