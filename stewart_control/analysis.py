# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Discrete-time linear analysis of one digital leg loop (docs/preset.md 4.3, 4.6, 5).

The plant is the paper's linear single-cylinder model (eq. 31) with the 70 Hz valve (eq. 30),
states ``(l, l_dot, P_c, X_v, X_v_dot)``::

    M l_ddot = A p - B l_dot,   (V_0 / beta) p_dot = K_q X_v - A l_dot - K_c p,
    X_v_ddot = w_e^2 (X_max u - X_v) - 2 xi_e w_e X_v_dot,

sampled with a zero-order hold at ``T_s`` (the preset's 1 ms) and closed through
``delay`` samples of computation delay (the preset's one sample): the command computed from the
sample at ``t_k`` is held over ``[t_{k+1}, t_{k+2})``, exactly as
:func:`stewart_sim.closed_loop.run_closed_loop` runs the nonlinear plant. The laws, as state
feedback on the sampled ``l`` and ``P_c`` (deviations from the operating point)::

    'p':                  X_c = K_p A (l_d - l)
    'pressure_feedback':  X_c = K_p [A (l_d - l) - g_p V_0 p / beta]     (docs/preset.md 4.3)

``K_v = K_p K_q`` with ``K_q`` the flow gain just *outside* the valve's lap at the static pressure
(docs/preset.md 4.4), so a gain given as ``K_v`` converts to the same ``K_p`` as the nonlinear
experiments use. ``underlap_gain`` multiplies the plant's flow gain, not ``K_p``: with
``underlap_gain = K_q(null) / K_q(outside)`` (about 2.04 for a 5 um underlap, where both lands
act) the same ``K_p`` gives the small-signal loop inside the lap. ``K_c`` is ``kc_scale`` times
the null value of the preset's valve (2.75e-12 m^3/(s Pa) for the 5 um underlap, zero for a
critically lapped valve). docs/preset.md's tables (4.3, 4.6 and the rows of 5 with U > 0) are
reproduced to 0.1 % with ``kc_scale = 0.5``, i.e. with half the null ``K_c`` it quotes in 4.1;
its U = 0 row needs no scaling. The default (1) is the valve's own null ``K_c``.
``g_p`` (``pressure_gain``, default 1) is the paper's law; ``g_p > 1`` over-compensates the oil
compression, which adds a damping ``~ (g_p - 1) K_v M`` to the mechanical resonance (a variant
beyond the paper).

The absolute-pressure law of :mod:`stewart_control.laws` differs from this linearisation only by
a static factor ``1 - P_c0 / beta`` (0.995) on ``l_d``: it does not change the poles, and the
bandwidth here is taken relative to the DC gain.

For the platform (docs/preset.md 4.6) each oil-spring mode behaves as a single leg with its modal
mass ``m_j = k_h / omega_j^2``: :func:`oil_spring_modes` and :func:`modal_table`.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from stewart_platform import hydraulics
from stewart_platform.dynamics import heave_mass, mode_mass_matrix
from stewart_platform.errors import InputError
from stewart_platform.kinematics import leg_lengths

LAWS = ('p', 'pressure_feedback')
#: Magnitude of the -3 dB point, 10^(-3/20).
MINUS_3DB = 10.0 ** (-3.0 / 20.0)


def _law(law):
    if law == 'model_based':
        return 'pressure_feedback'
    if law not in LAWS:
        raise InputError(f'law must be one of {LAWS} (or model_based), got {law!r}')
    return law


def static_pressure(platform, payload_mass=0.0):
    """Mean blind-end pressure holding the platform at home (eq. 14, massless legs) [Pa].

    :param payload_mass: extra mass at the platform CoM [kg].
    """
    return hydraulics.home_pressure(platform, legs='none', payload_mass=payload_mass)


def flow_gain(platform, p_c=None):
    """Large-signal flow gain ``K_q`` just outside the lap at ``p_c`` (default home) [m^2/s]."""
    p_c = static_pressure(platform) if p_c is None else float(p_c)
    return hydraulics.operating_point(platform, p_c).k_q_outside_lap


def lap_gain_ratio(platform, p_c=None):
    """``K_q(null) / K_q(outside the lap)``: 2.04 inside an underlap (both lands), 0 if U = 0.

    (With ``U = 0`` the null has no small-signal gain of its own: use 1.)
    """
    p_c = static_pressure(platform) if p_c is None else float(p_c)
    op = hydraulics.operating_point(platform, p_c)
    return op.k_q / op.k_q_outside_lap


def effective_flow_gain(platform, amplitude, p_c=None, samples=512):
    """Describing-function flow gain of the valve about its null for a spool sine of
    ``amplitude`` [m] at ``p_c`` (default home) [m^2/s]: the first harmonic of
    ``Q(x_0 + a sin theta)`` over ``a`` (midpoint rule over ``samples`` points of a period).

    The small-signal gain the model really has at that amplitude: the inside-lap gain (both
    lands) for ``a << U``, tending to the mean of the two lands' outside-lap gains for ``a >> U``;
    leakage does not change it.
    """
    if not (math.isfinite(amplitude) and amplitude > 0.0):
        raise InputError(f'amplitude = {amplitude!r} must be finite and positive [m]')
    p_c = static_pressure(platform) if p_c is None else float(p_c)
    hp = hydraulics.pack_hydraulics(platform)
    x0 = hydraulics.null_spool(p_c, hp)
    theta = (np.arange(samples) + 0.5) / samples * 2.0 * math.pi
    q = np.array([hydraulics.valve_flow(x0 + amplitude * math.sin(t), p_c, hp) for t in theta])
    return float(2.0 * np.mean(q * np.sin(theta)) / amplitude)


def kp_from_kv(platform, kv, p_c=None):
    """Position gain ``K_p = K_v / K_q(outside lap)`` [1/m^2] of a loop gain ``K_v`` [1/s]."""
    return float(kv) / flow_gain(platform, p_c)


def kv_from_kp(platform, kp, p_c=None):
    """Loop gain ``K_v = K_p K_q(outside lap)`` [1/s] of a position gain ``K_p`` [1/m^2]."""
    return float(kp) * flow_gain(platform, p_c)


@dataclass(frozen=True)
class DiscreteLoop:
    """A sampled closed leg loop ``z_{k+1} = phi z_k + gamma l_d,k``, ``l_k = c z_k``.

    :param phi: (n, n); :param gamma: (n,); :param c: (n,) (selects ``l``).
    :param kv: loop gain [1/s]; :param kp: position gain [1/m^2]; :param law: law name.
    :param period: sample period [s]; :param dc_gain: ``l / l_d`` at DC.
    """

    phi: np.ndarray
    gamma: np.ndarray
    c: np.ndarray
    kv: float
    kp: float
    law: str
    period: float

    @property
    def poles(self):
        """Closed-loop poles (eigenvalues of ``phi``)."""
        return np.linalg.eigvals(self.phi)

    @property
    def spectral_radius(self):
        """Largest pole magnitude (< 1: stable)."""
        return float(np.max(np.abs(self.poles)))

    def response(self, freqs_hz):
        """``l / l_d`` at ``freqs_hz`` (complex, shape of ``freqs_hz``), ``z = e^{j w T_s}``."""
        f = np.atleast_1d(np.asarray(freqs_hz, dtype=np.float64)).ravel()
        n = self.phi.shape[0]
        z = np.exp(2j * math.pi * f * self.period)
        mats = z[:, None, None] * np.eye(n) - self.phi
        rhs = np.broadcast_to(self.gamma.astype(complex), (f.size, n))[..., None]
        out = (np.linalg.solve(mats, rhs)[..., 0] @ self.c)
        return out.reshape(np.shape(freqs_hz)) if np.ndim(freqs_hz) else complex(out[0])

    @property
    def dc_gain(self):
        """``l / l_d`` at DC."""
        n = self.phi.shape[0]
        return float(np.real(self.c @ np.linalg.solve(np.eye(n) - self.phi, self.gamma)))


def leg_model(platform, mass=None, p_c=None):
    """The eq. 31 model at home with the outside-lap flow gain and the null ``K_c``.

    :param platform: preset.
    :param mass: moving mass [kg]; default the heave-equivalent mass
        (:func:`stewart_platform.dynamics.heave_mass`).
    :param p_c: static pressure [Pa]; default :func:`static_pressure`.
    :returns: :class:`stewart_platform.hydraulics.LegLinearModel`.
    """
    mass = heave_mass(platform) if mass is None else float(mass)
    p_c = static_pressure(platform) if p_c is None else float(p_c)
    return hydraulics.leg_linear_model(platform, mass, p_c=p_c, outside_lap=True)


def _plant_zoh(platform, mass, underlap_gain, p_c, period, kc_scale):
    """ZOH-sampled plant ``(a_d, b_d, model, k_q_ref)`` (independent of the gain)."""
    model = leg_model(platform, mass, p_c)
    k_q_ref = model.k_q
    model = _scaled(model, underlap_gain, kc_scale)
    ss = model.state_space(include_kc=True)
    a_c, b_c = ss.A, ss.B[:, 0]
    n = a_c.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = a_c * period
    aug[:n, n] = b_c * period
    e = linalg.expm(aug)
    return e[:n, :n], e[:n, n], model, k_q_ref


def _close(zoh, law, kv, period, delay, pressure_gain):
    a_d, b_d, model, k_q_ref = zoh
    n = a_d.shape[0]
    kp = kv / k_q_ref
    # u = k_r l_d - k_x x   (normalised spool command)
    scale = kp / model.spool_max
    k_x = np.zeros(n)
    k_x[0] = scale * model.area
    if law == 'pressure_feedback':
        k_x[2] = scale * pressure_gain * model.volume / model.beta
    k_r = scale * model.area
    m = n + delay
    phi = np.zeros((m, m))
    gamma = np.zeros(m)
    c = np.zeros(m)
    c[0] = 1.0
    if delay == 0:
        phi[:n, :n] = a_d - np.outer(b_d, k_x)
        gamma[:n] = b_d * k_r
    else:
        phi[:n, :n] = a_d
        phi[:n, n] = b_d               # w_1: the command applied over this period
        for j in range(1, delay):
            phi[n + j - 1, n + j] = 1.0
        phi[m - 1, :n] = -k_x          # w_d <- u_k
        gamma[m - 1] = k_r
    return DiscreteLoop(phi, gamma, c, kv, kp, law, period)


def _timing(platform, period, delay):
    period = float(platform.control.sample_period if period is None else period)
    delay = int(platform.control.delay_samples if delay is None else delay)
    if not (math.isfinite(period) and period > 0.0) or delay < 0:
        raise InputError(f'period = {period!r} s must be > 0 and delay = {delay!r} >= 0')
    return period, delay


def discrete_loop(platform, law, kv, mass=None, *, underlap_gain=1.0, p_c=None, period=None,
                  delay=None, kc_scale=1.0, pressure_gain=1.0):
    """Build the sampled closed loop of one leg (see the module docstring).

    :param platform: preset.
    :param law: ``'p'`` or ``'pressure_feedback'`` (``'model_based'`` is the same loop).
    :param kv: loop gain ``K_v = K_p K_q(outside lap)`` [1/s].
    :param mass: moving mass [kg] (default heave-equivalent).
    :param underlap_gain: multiplier of the plant's flow gain (see the module docstring).
    :param p_c: static pressure [Pa] (default home).
    :param period: sample period [s] (default the preset's).
    :param delay: computation delay [samples] (default the preset's).
    :param kc_scale: multiplier of the valve's null flow-pressure coefficient ``K_c`` (0: none;
        0.5 reproduces docs/preset.md's tables, see the module docstring).
    :param pressure_gain: multiplier ``g_p`` of the PF pressure term (1: the paper's law).
    :returns: :class:`DiscreteLoop`.
    """
    law = _law(law)
    kv = float(kv)
    if not (math.isfinite(kv) and kv >= 0.0):
        raise InputError(f'kv = {kv!r} must be finite and >= 0 [1/s]')
    period, delay = _timing(platform, period, delay)
    zoh = _plant_zoh(platform, mass, underlap_gain, p_c, period, kc_scale)
    return _close(zoh, law, kv, period, delay, pressure_gain)


def _scaled(model, underlap_gain, kc_scale):
    from dataclasses import replace
    g, c = float(underlap_gain), float(kc_scale)
    if not (math.isfinite(g) and g > 0.0):
        raise InputError(f'underlap_gain = {underlap_gain!r} must be finite and > 0')
    if not (math.isfinite(c) and c >= 0.0):
        raise InputError(f'kc_scale = {kc_scale!r} must be finite and >= 0')
    return replace(model, k_q=model.k_q * g, k_c=model.k_c * c)


def kv_max(platform, law, mass=None, *, underlap_gain=1.0, p_c=None, period=None, delay=None,
           kc_scale=1.0, pressure_gain=1.0, kv_hi=1e4, rtol=1e-7):
    """Largest ``K_v`` [1/s] with every closed-loop pole inside the unit circle.

    Scans ``K_v`` upwards on a 2 % geometric grid from 0.1 1/s for the first unstable gain, then
    bisects to ``rtol``. The other keywords: see :func:`discrete_loop`.

    :returns: ``K_v,max`` [1/s], or ``inf`` if stable up to ``kv_hi``.
    """
    law = _law(law)
    period, delay = _timing(platform, period, delay)
    zoh = _plant_zoh(platform, mass, underlap_gain, p_c, period, kc_scale)

    def radius(kv):
        return _close(zoh, law, kv, period, delay, pressure_gain).spectral_radius

    lo = 0.1
    if radius(lo) >= 1.0:
        return 0.0
    while True:
        hi = lo * 1.02
        if hi > kv_hi:
            return math.inf
        if radius(hi) >= 1.0:
            break
        lo = hi
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if radius(mid) >= 1.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def gain_margin(platform, law, kv, mass=None, **kwargs):
    """``K_v,max / K_v`` (see :func:`kv_max`)."""
    return kv_max(platform, law, mass, **kwargs) / float(kv)


def closed_loop_response(platform, law, kv, freqs, mass=None, **kwargs):
    """``l / l_d`` of the sampled loop at ``freqs`` [Hz] (complex; see :func:`discrete_loop`)."""
    return discrete_loop(platform, law, kv, mass, **kwargs).response(freqs)


def bandwidth_of(freqs, magnitude, reference=1.0):
    """-3 dB frequency and peak of a sampled magnitude response.

    :param freqs: increasing frequencies [Hz].
    :param magnitude: ``|H|`` at ``freqs``.
    :param reference: magnitude taken as 0 dB (e.g. the DC gain).
    :returns: dict ``f_3db_hz`` (first crossing below -3 dB, interpolated linearly in
        (log f, dB); ``None`` if none), ``peak_db`` (max gain in dB, relative), ``f_peak_hz``.
    """
    f = np.asarray(freqs, dtype=np.float64)
    db = 20.0 * np.log10(np.asarray(magnitude, dtype=np.float64) / reference)
    k = int(np.argmax(db))
    out = {'f_3db_hz': None, 'peak_db': float(db[k]), 'f_peak_hz': float(f[k])}
    below = np.nonzero(db < -3.0)[0]
    if below.size:
        i = int(below[0])
        if i == 0:
            out['f_3db_hz'] = float(f[0])
        else:
            x0, x1 = math.log(f[i - 1]), math.log(f[i])
            y0, y1 = db[i - 1], db[i]
            out['f_3db_hz'] = float(math.exp(x0 + (-3.0 - y0) * (x1 - x0) / (y1 - y0)))
    return out


def bandwidth(platform, law, kv, mass=None, *, f_min=0.05, f_max=None, n=4000, **kwargs):
    """-3 dB bandwidth and resonant peak of ``l / l_d`` relative to its DC gain.

    :param f_min, f_max: frequency range [Hz] (default up to 0.98 of Nyquist).
    :param n: number of log-spaced frequencies.
    :returns: dict ``f_3db_hz``, ``peak_db``, ``f_peak_hz``, ``dc_gain``, ``stable``,
        ``spectral_radius``, ``kv``, ``kp``.
    """
    loop = discrete_loop(platform, law, kv, mass, **kwargs)
    f_max = 0.49 / loop.period if f_max is None else float(f_max)
    f = np.geomspace(f_min, f_max, n)
    dc = loop.dc_gain
    out = bandwidth_of(f, np.abs(loop.response(f)), dc)
    out.update(dc_gain=dc, stable=loop.spectral_radius < 1.0,
               spectral_radius=loop.spectral_radius, kv=loop.kv, kp=loop.kp)
    return out


# -- the platform's oil-spring modes (docs/preset.md 4.2 and 4.6) -------------------------------
@dataclass(frozen=True)
class OilSpringMode:
    """One undamped oil-spring mode of the platform on its six oil columns.

    :param name: ``'sway'`` (x / y with roll / pitch), ``'yaw'``, ``'roll/pitch'`` or
        ``'heave'``.
    :param frequency_hz: [Hz]; :param modal_mass: ``k_h / omega^2`` [kg] (leg coordinates).
    :param shape: pose-space mode shape (6,), unit mass-normalised.
    """

    name: str
    frequency_hz: float
    modal_mass: float
    shape: np.ndarray


def oil_stiffness(platform):
    """Single-leg oil stiffness at home ``k_h = beta A^2 / V_0`` [N/m] (at the mean home leg
    length, :func:`stewart_platform.hydraulics.oil_stiffness`).
    """
    geo = platform.geometry
    return hydraulics.oil_stiffness(platform, float(np.mean(leg_lengths(geo, geo.home_pose))))


def oil_spring_modes(platform, payload_mass=0.0, mass_model='parameters'):
    """The six modes of ``K = k_h J^T J`` against the platform's mass matrix at home.

    :param payload_mass: extra mass at the platform CoM [kg].
    :param mass_model: ``'parameters'``: the platform alone plus ``m_rod J^T J`` (docs/preset.md
        4.2); ``'exact'`` or ``'paper'``: the plant's mass matrix with that leg model (the legs'
        rotation about their joints adds inertia to the sway modes).
    :returns: list of :class:`OilSpringMode`, by increasing frequency.
    """
    m_mat, jac = mode_mass_matrix(platform, mass_model=mass_model, payload_mass=payload_mass)
    k_h = oil_stiffness(platform)
    w2, vec = linalg.eigh(k_h * jac.T @ jac, m_mat)
    out = []
    for k in range(6):
        v = vec[:, k]
        energy = v ** 2 * np.diag(m_mat)
        dom = int(np.argmax(energy))
        name = {0: 'sway', 1: 'sway', 2: 'heave', 3: 'roll/pitch', 4: 'roll/pitch',
                5: 'yaw'}[dom]
        if name == 'roll/pitch' and energy[dom] < energy[:2].sum():
            name = 'sway'
        out.append(OilSpringMode(name, math.sqrt(w2[k]) / (2.0 * math.pi), k_h / w2[k], v))
    return out


def cartesian_response(platform, law, kv, freqs, axis, payload_mass=0.0, mass_model='exact',
                       **kwargs):
    """Pose response along ``axis`` to a small pose command along ``axis`` (complex, per freq).

    Six identical leg loops on a mass matrix ``M_l = J^-T M J^-1`` in leg coordinates with the
    same oil stiffness and friction on every leg decouple into the eigenvectors ``phi_j`` of
    ``M_l`` (modal masses ``m_j``), each a single-leg loop ``H_j`` of :func:`discrete_loop`::

        q / q_d = e^T J^-1 (sum_j phi_j H_j(m_j) phi_j^T) J e

    :param axis: 0..5 (x, y, z, roll, pitch, yaw).
    :param payload_mass: extra mass at the platform CoM [kg].
    :param mass_model: see :func:`oil_spring_modes` (default ``'exact'``, as the plant).
    :param kwargs: see :func:`discrete_loop`.
    """
    return modal_sum(platform, axis, freqs, lambda j, m_j: closed_loop_response(
        platform, law, kv, freqs, m_j, **kwargs), payload_mass, mass_model)


def modal_sum(platform, axis, freqs, loop, payload_mass=0.0, mass_model='exact'):
    """``e^T J^-1 (sum_j phi_j H_j phi_j^T) J e`` along ``axis`` (complex, per frequency) for
    the leg-space modes of ``M_l = J^-T M J^-1`` (:func:`cartesian_response`).

    :param loop: ``loop(j, m_j)``: the single-leg loop ``H_j`` of mode ``j`` (modes in
        ascending modal mass ``m_j`` [kg], as ``numpy.linalg.eigh`` orders them), complex per
        frequency of ``freqs`` [Hz].
    """
    m_mat, jac = mode_mass_matrix(platform, mass_model=mass_model, payload_mass=payload_mass)
    jinv = np.linalg.inv(jac)
    m_leg = jinv.T @ m_mat @ jinv
    m_j, phi = np.linalg.eigh(0.5 * (m_leg + m_leg.T))
    e = np.zeros(6)
    e[int(axis)] = 1.0
    d = jac @ e
    out = np.zeros(np.shape(np.atleast_1d(freqs)), dtype=complex)
    for j in range(6):
        w = (e @ jinv @ phi[:, j]) * (phi[:, j] @ d)
        if abs(w) > 1e-12:
            out = out + w * np.atleast_1d(loop(j, float(m_j[j])))
    return out


def modal_table(platform, kv=40.0, payload_mass=0.0, mass_model='parameters', **kwargs):
    """Per distinct mode: frequency, modal mass, ``K_v,max`` of P and PF, PF at ``kv``.

    :param kv: loop gain for the bandwidth column [1/s].
    :returns: list of dicts ``name``, ``frequency_hz``, ``modal_mass_kg``, ``kv_max_p``,
        ``kv_max_pf``, ``ratio``, ``pf_at_kv`` (see :func:`bandwidth`), by increasing frequency;
        the degenerate pairs appear once.
    """
    rows = []
    for mode in oil_spring_modes(platform, payload_mass, mass_model):
        if rows and rows[-1]['name'] == mode.name and \
                abs(rows[-1]['frequency_hz'] - mode.frequency_hz) < 1e-3 * mode.frequency_hz:
            rows[-1]['multiplicity'] += 1
            continue
        p_max = kv_max(platform, 'p', mode.modal_mass, **kwargs)
        pf_max = kv_max(platform, 'pressure_feedback', mode.modal_mass, **kwargs)
        rows.append({'name': mode.name, 'frequency_hz': mode.frequency_hz,
                     'modal_mass_kg': mode.modal_mass, 'multiplicity': 1,
                     'kv_max_p': p_max, 'kv_max_pf': pf_max, 'ratio': pf_max / p_max,
                     'pf_at_kv': bandwidth(platform, 'pressure_feedback', kv, mode.modal_mass,
                                           **kwargs)})
    return rows


def summary(platform, kv=40.0, payload_mass=0.0):
    """The section 4.3 numbers for one mass: limits, ratio, margins and bandwidths at ``kv``.

    :returns: JSON-ready dict.
    """
    mass = heave_mass(platform, payload_mass)
    p_c = static_pressure(platform, payload_mass)
    out = {'mass_kg': mass, 'p_c_pa': p_c, 'k_q_outside_lap': flow_gain(platform, p_c),
           'kv': kv}
    for law in LAWS:
        k_max = kv_max(platform, law, mass, p_c=p_c)
        out[law] = {'kv_max': k_max, 'gain_margin': k_max / kv,
                    'at_kv': bandwidth(platform, law, kv, mass, p_c=p_c)}
    out['ratio'] = out['pressure_feedback']['kv_max'] / out['p']['kv_max']
    return out
