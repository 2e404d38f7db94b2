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
  optional velocity feed-forward ``X_v,ff = k_ff A l_dot_d / K_q``;
* ``modal_pressure_feedback`` (beyond the paper): eq. 39 plus a pressure feedback per oil-spring
  mode, ``- K_p A (l_d - L) / beta * sum_j (g_j - 1) phi_j phi_j^T (P_c - P_c0)``, with the
  leg-space mode shapes ``phi_j`` of the platform at home (orthonormal eigenvectors of the
  leg-space mass matrix ``J^-T M J^-1``; :func:`leg_space_modes`), optionally high-passed
  (``washout_hz``). ``g_j = 1`` is the paper's law
  in that mode; ``g_j > 1`` adds a modal damping ``~ (g_j - 1) K_v m_j`` (docs/nodes.md). The
  default raises only the two sway modes (``g_sway = 2.5``), so the heave loop is the paper's.

Every law takes the bulk modulus it assumes, ``bulk_modulus`` [Pa] (default the preset's; a scalar
or one per leg), as the attribute :attr:`LegLaw.beta`, which
:class:`stewart_control.estimators.AdaptiveBulkModulusLaw` updates on line.
"""

import math

import numpy as np

from stewart_platform.errors import InputError

LAW_NAMES = ('p', 'pressure_feedback', 'model_based', 'modal_pressure_feedback')


def _check_gain(name, value):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f'gain {name} = {value!r} is not a number') from None
    if not math.isfinite(v) or v < 0.0:
        raise InputError(f'gain {name} = {value!r} must be finite and >= 0')
    return v


def check_bulk_modulus(value, n_legs):
    """A bulk modulus [Pa] a law may assume: a finite positive scalar (float) or ``(n_legs,)``.

    :raises InputError: naming the value.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f'bulk_modulus = {value!r} is not a number') from None
    if arr.shape not in ((), (n_legs,)) or not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise InputError(f'bulk_modulus = {value!r} must be finite and > 0 [Pa], one value or '
                         f'{n_legs}')
    return float(arr) if arr.shape == () else arr.copy()


class LegLaw:
    """Common parts: gains, saturation, the safe output and the fault flag.

    :param platform: :class:`stewart_platform.preset.Platform` (areas, X_max, beta, L).
    :param kp: position gain K_p [1/m^2] (``X_v = K_p A e``).
    :param n_legs: number of legs (6 on the platform, 1 for the single-cylinder studies).
    :param bulk_modulus: the bulk modulus the law assumes [Pa], a scalar or (n,) (default: the
        preset's ``fluid.bulk_modulus_pa``).
    """

    name = ''
    #: Names of the gains :meth:`set_gains` may change.
    gain_names = ('kp',)

    def __init__(self, platform, kp, n_legs=6, bulk_modulus=None):
        act = platform.actuator
        self.area = act.bore_area
        self.spool_max = act.spool_max
        self.n_legs = int(n_legs)
        self.beta = check_bulk_modulus(act.bulk_modulus if bulk_modulus is None
                                       else bulk_modulus, self.n_legs)
        self.zero_volume_length = act.zero_volume_length(platform.geometry.l_min)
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

    def __init__(self, platform, kp, n_legs=6, kq=1.85, kff=0.0, bulk_modulus=None):
        super().__init__(platform, kp, n_legs, bulk_modulus)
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


#: Default corner of the modal law's optional washout on the pressure deviation [Hz] (0: none).
#: A washout keeps the quasi-static pressures of slow motions out of the modal term (at 2 Hz: the
#: x-sine error 7.69 instead of 8.07 mm) but takes damping from the lap's 9 Hz hump (x peak
#: +3.7 instead of +2.9 dB; docs/nodes.md): off by default.
WASHOUT_HZ = 0.0
#: Default modal pressure gains ``g_j`` by mode name (docs/nodes.md: the choice).
MODAL_GAINS = {'sway': 2.5, 'yaw': 1.0, 'roll/pitch': 1.0, 'heave': 1.0}


def leg_space_modes(platform, payload_mass=0.0, mass_model='exact'):
    """The oil-spring modes of the platform at home in leg coordinates.

    With the same oil stiffness ``k_h`` on every leg, ``K = k_h J^T J`` against ``M`` has the
    leg-space shapes ``phi_j = J v_j``: the eigenvectors of ``J^-T M J^-1``, orthogonal.

    :param payload_mass: extra mass at the platform CoM [kg].
    :param mass_model: see :func:`stewart_control.analysis.oil_spring_modes`.
    :returns: ``(names, shapes)``: mode names (6,) (``'sway'``, ``'yaw'``, ``'roll/pitch'``,
        ``'heave'``) by increasing frequency and the unit leg-space shapes as columns (6, 6).
    """
    from stewart_control.analysis import oil_spring_modes
    from stewart_platform.kinematics import jacobian
    geo = platform.geometry
    jac = jacobian(geo, geo.home_pose)
    modes = oil_spring_modes(platform, payload_mass, mass_model=mass_model)
    shapes = np.column_stack([jac @ m.shape for m in modes])
    shapes /= np.linalg.norm(shapes, axis=0)
    return tuple(m.name for m in modes), shapes


class ModalPressureFeedbackLaw(PressureFeedbackLaw):
    """Eq. 39 plus a pressure feedback per oil-spring mode (see the module docstring).

    ``X_v = eq. 39 - K_p A (l_d - L) / beta * Phi diag(g - 1) Phi^T (P_c - P_c0)``. The modal
    term needs all six pressures: a sample with a non-finite one holds the last modal term (and
    the leg of that pressure goes to null, as with every law). With ``n_legs = 1`` (the paper's
    single cylinder) the one mode is heave.

    :param modal_gains: ``g_j`` by mode name (missing names: :data:`MODAL_GAINS`), each finite and
        in [0, 20].
    :param p_static: the static pressures ``P_c0`` (n,) [Pa] the modal term is taken about
        (default: the holding pressures at home, exact legs, no payload).
    :param payload_mass: payload [kg] the mode shapes are computed with (default 0).
    :param washout_hz: corner of a first-order high pass on ``P_c - P_c0`` before the modal
        projection [Hz] (:data:`WASHOUT_HZ`; 0: none).
    """

    name = 'modal_pressure_feedback'
    gain_names = ('kp', 'g_sway', 'g_yaw', 'g_roll_pitch', 'g_heave')
    _GAIN_KEYS = {'sway': 'g_sway', 'yaw': 'g_yaw', 'roll/pitch': 'g_roll_pitch',
                  'heave': 'g_heave'}

    def __init__(self, platform, kp, n_legs=6, modal_gains=None, p_static=None,
                 payload_mass=0.0, bulk_modulus=None, washout_hz=WASHOUT_HZ):
        if int(n_legs) not in (1, 6):
            raise InputError(f'{self.name} acts on the six legs of the platform (or the single '
                             f'leg of the heave mode), got n_legs = {n_legs!r}')
        super().__init__(platform, kp, n_legs, bulk_modulus)
        gains = dict(MODAL_GAINS)
        for key, value in (modal_gains or {}).items():
            if key not in gains:
                raise InputError(f'modal gain for unknown mode {key!r}; modes: '
                                 f'{", ".join(gains)}')
            gains[key] = value
        for key, value in gains.items():
            v = _check_gain(self._GAIN_KEYS[key], value)
            if v > 20.0:
                raise InputError(f'gain {self._GAIN_KEYS[key]} = {value!r} must be <= 20')
            setattr(self, self._GAIN_KEYS[key], v)
        from stewart_platform.hydraulics import holding_pressures
        if self.n_legs == 1:
            # the single cylinder of the paper: its one mode is heave
            self.mode_names, self.shapes = ('heave',), np.ones((1, 1))
            p_default = [float(np.mean(holding_pressures(platform, legs='exact')))]
        else:
            self.mode_names, self.shapes = leg_space_modes(platform, payload_mass)
            p_default = holding_pressures(platform, legs='exact')
            if np.ptp(p_default) <= 1e-9 * np.mean(p_default):
                # a symmetric platform: equal up to round-off, made equal (so that equal
                # measured pressures have exactly no modal part)
                p_default = np.full(6, np.mean(p_default))
        p0 = np.asarray(p_default if p_static is None else p_static, dtype=np.float64)
        if p0.shape != (self.n_legs,) or not np.all(np.isfinite(p0)):
            raise InputError(f'p_static must be {self.n_legs} finite pressures [Pa], got '
                             f'{p_static!r}')
        self.p_static = p0.copy()
        w = float(washout_hz)
        if not (math.isfinite(w) and w >= 0.0):
            raise InputError(f'washout_hz = {washout_hz!r} must be finite and >= 0 [Hz]')
        self.washout_hz = w
        self._alpha = 1.0 / (1.0 + 2.0 * math.pi * w * platform.control.sample_period)
        self.reset()

    def _modal_term(self, dp):
        """``Phi diag(g - 1) Phi^T dp`` over the modes with ``g != 1``; a mode orthogonal to
        equal pressures on all legs projects ``dp - dp[0]`` (the same in exact arithmetic), so
        equal pressures give exactly zero.
        """
        out = np.zeros(self.n_legs)
        ones = np.ones(self.n_legs)
        for j, g in enumerate(self.modal_gain_vector):
            if g == 1.0:
                continue
            phi = self.shapes[:, j]
            d = dp - dp[0] if abs(phi @ ones) < 1e-9 else dp
            out += (g - 1.0) * (phi @ d) * phi
        return out

    def reset(self):
        """As :meth:`LegLaw.reset`, and the washout and the held modal term back to zero."""
        super().reset()
        self._modal = np.zeros(self.n_legs)
        self._dp_last = None
        self._dp_hp = np.zeros(self.n_legs)

    def set_gains(self, **gains):
        """As :meth:`LegLaw.set_gains`; the modal gains must also be <= 20."""
        for key, value in gains.items():
            if key.startswith('g_') and _check_gain(key, value) > 20.0:
                raise InputError(f'gain {key} = {value!r} must be <= 20')
        super().set_gains(**gains)

    @property
    def modal_gain_vector(self):
        """``g_j`` (6,) in the order of :attr:`mode_names`."""
        return np.array([getattr(self, self._GAIN_KEYS[n]) for n in self.mode_names])

    def _spool(self, l_d, y, feedforward):
        ka = self.kp * self.area
        dp = y[:, 2] - self.p_static
        if np.all(np.isfinite(dp)):
            if self.washout_hz > 0.0:
                # first-order high pass (backward Euler), starting at rest on the first sample
                last = dp if self._dp_last is None else self._dp_last
                self._dp_hp = self._alpha * (self._dp_hp + dp - last)
                self._dp_last = dp
                dp = self._dp_hp
            self._modal = self._modal_term(dp)
        # else: the modal term needs every pressure; hold the last one over this sample (the
        # leg with the bad pressure goes to null in update())
        modal = self._modal
        return super()._spool(l_d, y, feedforward) \
            - ka * (l_d - self.zero_volume_length) * modal / self.beta


LAWS = {'p': ProportionalLaw, 'pressure_feedback': PressureFeedbackLaw,
        'model_based': ModelBasedLaw, 'modal_pressure_feedback': ModalPressureFeedbackLaw}


def make_law(name, platform, kp=None, n_legs=6, **kwargs):
    """Build a law by name; ``kp`` defaults to the preset's gain for that law.

    :raises InputError: for an unknown name or a bad gain.
    """
    if name not in LAWS:
        raise InputError(f'unknown control law {name!r}; choose one of {", ".join(LAW_NAMES)}')
    if kp is None:
        kp = platform.control.kp_p_only if name == 'p' else platform.control.kp_pressure_feedback
    return LAWS[name](platform, kp, n_legs=n_legs, **kwargs)
