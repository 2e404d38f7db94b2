# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Frequency-domain identification of the valve and the cylinder (paper section 4, Figures 6, 7).

Pure functions of sampled time series (numpy arrays), so the same code runs on simulator output
and on a rosbag recorded on the real rig: nothing here knows about the plant.

* :func:`lowpass_noise`: the excitation, low-pass filtered Gaussian white noise (the paper's
  "low-pass filtered white noise as the valve input signal").
* :func:`frequency_response`: SISO H1 estimate ``H = S_uy / S_uu`` (Welch averages) and the
  ordinary coherence. :func:`frequency_response_matrix`: the MIMO H1 estimate
  ``H = S_yu S_uu^-1`` per frequency and the multiple coherence of each output.
* :func:`fit_valve`: eq. 30, ``X_v / u = K / (s^2/w_e^2 + 2 xi_e s / w_e + 1)``.
* :func:`fit_cylinder`: eq. 31 without the valve, ``l / X_v = G / (s (s^2/w_h^2 + 2 xi_h s / w_h
  + 1))`` with ``G = K_q / A``.
* :func:`fit_leg_space_model`: the MIMO spool-to-length matrix as ``(s H(s))^-1 = C_0 + C_1 s +
  C_2 s^2`` (leg space: ``C_2 / C_0`` is the modal mass over the oil stiffness) and
  :func:`quadratic_modes`, its modes (the oil-spring modes of the platform).

Choices, documented once here:

* **Drift of the leg length.** ``l / X_v`` holds an integrator, so the length wanders under noise.
  The estimators detrend every Welch segment linearly (``detrend='linear'``), which removes the
  drift's mean and slope within each segment; the Hann window's side lobes (falling as f^-3) keep
  the remaining low-frequency power out of the band of interest. The estimate is therefore made
  on the leg length itself, as the paper does (no differentiation, which would amplify
  measurement noise). Keep the record's drift bounded anyway (e.g. a weak position loop): the oil
  volume, and with it ``omega_h``, changes with the mean length.
* **Inputs measured, not assumed.** H1 divides by the measured input's spectrum, so the input may
  include feedback (a weak position loop) as long as the measured signal is the one actually
  applied: the estimate stays unbiased when the noise is on the output only.
* **Sample and hold.** A command applied through a zero-order hold (a D/A converter, or the
  simulator's control period) reaches the valve ``T/2`` late on average: pass ``hold_s=T`` to
  :func:`fit_valve` to include the hold ``(1 - e^{-sT}) / (sT)`` in the model, and ``delay_s`` for
  a pure transport or computation delay. Both are known, not fitted.
* **Fit.** Weighted least squares on the complex logarithm ``log H`` (log magnitude and phase in
  rad, equally weighted), so decades of magnitude count the same; the weights are
  ``sqrt(gamma^2 / (1 - gamma^2))`` (the inverse standard deviation of the H1 estimate, capped)
  times ``sqrt(df / f)`` (as if the bins were log-spaced). Parameters are fitted as logarithms,
  so they stay positive. ``scipy.optimize.least_squares`` from a closed-form initial guess.
"""

import math
from dataclasses import dataclass

import numpy as np

from stewart_platform.errors import InputError

#: Cap on ``gamma^2 / (1 - gamma^2)`` in the fit weights (coherence 0.9999).
MAX_COHERENCE_WEIGHT = 1.0e4


# -- input checks ------------------------------------------------------------------------------
def _series(name, x, ndim=1):
    arr = np.asarray(x, dtype=np.float64)
    if ndim == 1 and arr.ndim != 1:
        raise InputError(f'{name} must be a 1-D time series, got shape {arr.shape}')
    if ndim == 2:
        if arr.ndim == 1:
            arr = arr[:, None]
        if arr.ndim != 2:
            raise InputError(f'{name} must be (N, channels), got shape {arr.shape}')
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.reshape(arr.shape[0], -1)).any(axis=1))[0])
        raise InputError(f'{name} holds non-finite values (first at sample {bad})')
    return arr


def _positive(name, value):
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise InputError(f'{name} = {value!r} must be finite and positive')
    return value


def _segment(n, fs, nperseg):
    if nperseg is None:
        # about 4 s segments (0.25 Hz resolution), at least 8 averages with 50 % overlap
        nperseg = min(int(2 ** round(math.log2(4.0 * fs))), max(16, n // 4))
    nperseg = int(nperseg)
    if nperseg < 16 or nperseg > n:
        raise InputError(f'nperseg = {nperseg} must be in [16, {n}] (the record length)')
    return nperseg


# -- excitation --------------------------------------------------------------------------------
def lowpass_noise(n, fs, cutoff_hz, rms, seed=None, order=4):
    """Low-pass filtered Gaussian white noise with a given RMS.

    The white noise is filtered forwards and backwards (zero phase) by a Butterworth low-pass, then
    scaled so its sample RMS is exactly ``rms`` and its mean zero.

    :param n: number of samples.
    :param fs: sampling rate [Hz].
    :param cutoff_hz: -3 dB frequency of the filter (one pass) [Hz], below ``fs / 2``.
    :param rms: RMS of the result (units of the signal).
    :param seed: seed or :class:`numpy.random.Generator` (reproducible records).
    :param order: Butterworth order.
    :returns: shape (n,).
    """
    from scipy import signal
    n = int(n)
    fs = _positive('fs', fs)
    cutoff_hz = _positive('cutoff_hz', cutoff_hz)
    rms = float(rms)
    if n < 16:
        raise InputError(f'n = {n} must be at least 16 samples')
    if cutoff_hz >= 0.5 * fs:
        raise InputError(f'cutoff_hz = {cutoff_hz:g} must be below fs / 2 = {0.5 * fs:g} Hz')
    if not (math.isfinite(rms) and rms >= 0.0):
        raise InputError(f'rms = {rms!r} must be finite and >= 0')
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    sos = signal.butter(int(order), cutoff_hz, fs=fs, output='sos')
    x = signal.sosfiltfilt(sos, rng.standard_normal(n))
    x -= x.mean()
    return x * (rms / math.sqrt(np.mean(x * x))) if rms > 0.0 else np.zeros(n)


# -- spectral estimates ------------------------------------------------------------------------
@dataclass(frozen=True)
class FrequencyResponse:
    """A SISO frequency-response estimate.

    :param f: frequencies, shape (F,) [Hz].
    :param H: H1 estimate ``S_uy / S_uu``, complex (F,) [units of y per unit of u].
    :param coherence: ordinary coherence ``|S_uy|^2 / (S_uu S_yy)``, (F,) in [0, 1].
    :param averages: effective number of Welch segments.
    """

    f: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    averages: int


def _check_pair(u, y, name_u='u', name_y='y'):
    if u.shape[0] != y.shape[0]:
        raise InputError(f'{name_u} and {name_y} must have the same number of samples, got '
                         f'{u.shape[0]} and {y.shape[0]}')


def frequency_response(u, y, fs, nperseg=None, detrend='linear', window='hann'):
    """H1 estimate of the response from ``u`` to ``y`` with its coherence (Welch averages).

    ``H = S_uy / S_uu`` (scipy's ``csd(u, y)``, 50 % overlap): unbiased by noise on ``y``.

    :param u: input, shape (N,).
    :param y: output, shape (N,).
    :param fs: sampling rate [Hz].
    :param nperseg: segment length; default about 4 s (0.25 Hz resolution), shortened to give at
        least 4 segments.
    :param detrend: per-segment detrending (``'linear'`` handles an integrating output).
    :param window: window name.
    :returns: :class:`FrequencyResponse`.
    :raises InputError: on mismatched lengths, non-finite samples, a constant input.
    """
    from scipy import signal
    u = _series('u', u)
    y = _series('y', y)
    _check_pair(u, y)
    fs = _positive('fs', fs)
    nperseg = _segment(u.shape[0], fs, nperseg)
    kw = dict(fs=fs, window=window, nperseg=nperseg, detrend=detrend)
    f, s_uu = signal.welch(u, **kw)
    _, s_yy = signal.welch(y, **kw)
    _, s_uy = signal.csd(u, y, **kw)
    if not np.any(s_uu > 0.0):
        raise InputError('the input u has no power (constant signal)')
    with np.errstate(divide='ignore', invalid='ignore'):
        h = s_uy / s_uu
        coh = np.abs(s_uy) ** 2 / (s_uu * s_yy)
    averages = 1 + (u.shape[0] - nperseg) // (nperseg // 2)
    return FrequencyResponse(f, h, np.clip(np.nan_to_num(coh), 0.0, 1.0), int(averages))


@dataclass(frozen=True)
class FrequencyResponseMatrix:
    """A MIMO frequency-response estimate.

    :param f: frequencies, shape (F,) [Hz].
    :param H: H1 estimate ``S_yu S_uu^-1``, complex (F, p, m): ``H[k, i, j]`` from input j to
        output i.
    :param coherence: multiple coherence of each output, (F, p) in [0, 1]: the share of the
        output's power explained linearly by all inputs together.
    :param condition: condition number of the input spectral matrix ``S_uu``, (F,).
    :param averages: effective number of Welch segments.
    """

    f: np.ndarray
    H: np.ndarray
    coherence: np.ndarray
    condition: np.ndarray
    averages: int


def frequency_response_matrix(u, y, fs, nperseg=None, detrend='linear', window='hann'):
    """H1 estimate of a MIMO response ``Y = H U`` per frequency, with multiple coherence.

    With the cross-spectral matrices ``S_uu[j, k] = E[U_j U_k^*]`` and ``S_yu[i, j] =
    E[Y_i U_j^*]``, ``H = S_yu S_uu^-1``; the inputs must be partly independent (``S_uu``
    invertible), e.g. independent noise on every input.

    :param u: inputs, shape (N, m).
    :param y: outputs, shape (N, p).
    :param fs: sampling rate [Hz].
    :param nperseg: segment length (see :func:`frequency_response`).
    :returns: :class:`FrequencyResponseMatrix`.
    :raises InputError: on mismatched lengths, non-finite samples, or more inputs than segments.
    """
    from scipy import signal
    u = _series('u', u, ndim=2)
    y = _series('y', y, ndim=2)
    _check_pair(u, y)
    fs = _positive('fs', fs)
    n, m = u.shape
    nperseg = _segment(n, fs, nperseg)
    averages = 1 + (n - nperseg) // (nperseg // 2)
    if averages < m:
        raise InputError(f'{averages} Welch segments cannot resolve {m} inputs; use a longer '
                         'record or a shorter nperseg')
    kw = dict(fs=fs, window=window, nperseg=nperseg, detrend=detrend, axis=-1)
    ut, yt = u.T, y.T
    # csd(x, y) = E[conj(X) Y], broadcast: [a, b] = csd(u_b, .._a) = E[(.._a) conj(U_b)]
    f, s_uu = signal.csd(ut[None, :, :], ut[:, None, :], **kw)      # (m, m, F): E[U_j U_k^*]
    _, s_uy = signal.csd(ut[None, :, :], yt[:, None, :], **kw)      # (p, m, F): E[Y_i U_j^*]
    _, s_yy = signal.welch(yt, **kw)                                 # (p, F)
    s_uu = np.moveaxis(s_uu, -1, 0)                                  # (F, m, m): [j, k]
    s_yu = np.moveaxis(s_uy, -1, 0)                                  # (F, p, m): [i, j]
    s_yy = np.moveaxis(s_yy, -1, 0)                                  # (F, p)
    cond = np.linalg.cond(s_uu)
    ok = np.isfinite(cond) & (cond < 1.0e12)
    h = np.full(s_yu.shape, np.nan + 0j)
    # H S_uu = S_yu  <=>  S_uu^T H^T = S_yu^T
    h[ok] = np.swapaxes(np.linalg.solve(np.swapaxes(s_uu[ok], 1, 2),
                                        np.swapaxes(s_yu[ok], 1, 2)), 1, 2)
    explained = np.real(np.einsum('fij,fij->fi', h, np.conj(s_yu)))  # diag(H S_uu H^H)
    with np.errstate(divide='ignore', invalid='ignore'):
        coh = explained / s_yy
    coh = np.clip(np.nan_to_num(coh), 0.0, 1.0)
    return FrequencyResponseMatrix(f, h, coh, cond, int(averages))


# -- parametric fits ---------------------------------------------------------------------------
@dataclass(frozen=True)
class _SecondOrderFit:
    """Fields shared by the fitted models: gain, natural frequency and damping of a 2nd order.

    :param rms_log_error: RMS of the weighted complex log error over the fitted band [-].
    :param band_hz: (fmin, fmax) fitted [Hz]; :param success: the optimiser converged.
    """

    gain: float
    omega: float
    damping: float
    rms_log_error: float
    band_hz: tuple
    success: bool

    @property
    def frequency_hz(self):
        """Omega / 2 pi [Hz]."""
        return self.omega / (2.0 * math.pi)


class ValveFit(_SecondOrderFit):
    """Eq. 30 fitted: ``X_v / u = K / (s^2 / w_e^2 + 2 xi_e s / w_e + 1)``.

    ``gain``: K [units of X_v per unit of u, e.g. m per normalised command]; ``omega``: w_e
    [rad/s]; ``damping``: xi_e [-].
    """

    def response(self, f, hold_s=0.0, delay_s=0.0):
        """The fitted model at ``f`` (F,) [Hz], complex, with the same hold and delay."""
        return valve_response(f, self.gain, self.omega, self.damping, hold_s, delay_s)


class CylinderFit(_SecondOrderFit):
    """Eq. 31 (valve removed) fitted: ``l / X_v = G / (s (s^2/w_h^2 + 2 xi_h s / w_h + 1))``.

    ``gain``: G = K_q / A [1/s for l and X_v both in m]; ``omega``: w_h [rad/s]; ``damping``:
    xi_h [-].
    """

    def response(self, f, hold_s=0.0, delay_s=0.0):
        """The fitted model at ``f`` (F,) [Hz], complex."""
        return cylinder_response(f, self.gain, self.omega, self.damping, hold_s, delay_s)


def _second_order(s, omega, damping):
    return 1.0 / ((s / omega) ** 2 + 2.0 * damping * s / omega + 1.0)


def _hold_delay(s, hold_s, delay_s):
    out = np.exp(-s * delay_s) if delay_s else np.ones_like(s)
    if hold_s:
        st = s * hold_s
        out = out * (1.0 - np.exp(-st)) / np.where(st == 0, 1.0, st)
    return out


def valve_response(f, gain, omega, damping, hold_s=0.0, delay_s=0.0):
    """Eq. 30 at frequencies ``f`` (F,) [Hz], with an optional zero-order hold and delay [s]."""
    s = 2j * math.pi * np.asarray(f, dtype=np.float64)
    return gain * _second_order(s, omega, damping) * _hold_delay(s, hold_s, delay_s)


def cylinder_response(f, gain, omega, damping, hold_s=0.0, delay_s=0.0):
    """``G / (s (s^2/w_h^2 + 2 xi_h s/w_h + 1))`` at ``f`` (F,) [Hz] (infinite at f = 0)."""
    s = 2j * math.pi * np.asarray(f, dtype=np.float64)
    with np.errstate(divide='ignore', invalid='ignore'):
        return gain / s * _second_order(s, omega, damping) * _hold_delay(s, hold_s, delay_s)


def _band(f, h, coherence, fmin, fmax):
    f = _series('f', f)
    h = np.asarray(h, dtype=np.complex128)
    coherence = _series('coherence', coherence)
    if h.shape != f.shape or coherence.shape != f.shape:
        raise InputError(f'f, H and coherence must have the same shape, got {f.shape}, '
                         f'{h.shape}, {coherence.shape}')
    fmin, fmax = _positive('fmin', fmin), _positive('fmax', fmax)
    if fmax <= fmin:
        raise InputError(f'fmax = {fmax:g} must be above fmin = {fmin:g} Hz')
    sel = (f >= fmin) & (f <= fmax) & np.isfinite(h) & (np.abs(h) > 0.0)
    if np.count_nonzero(sel) < 6:
        raise InputError(f'only {np.count_nonzero(sel)} usable frequency bins in '
                         f'[{fmin:g}, {fmax:g}] Hz; need at least 6')
    fs, hs, cs = f[sel], h[sel], np.clip(coherence[sel], 0.0, 1.0)
    ratio = np.minimum(cs / np.maximum(1.0 - cs, 1.0 / MAX_COHERENCE_WEIGHT),
                       MAX_COHERENCE_WEIGHT)
    df = np.gradient(fs) if fs.size > 1 else np.ones(1)
    weight = np.sqrt(ratio * np.abs(df) / fs)
    return fs, hs, weight / weight.max()


def _fit_log(fs, hs, weight, model, p0):
    from scipy.optimize import least_squares
    log_h = np.log(hs)

    def residual(theta):
        err = np.log(model(fs, *np.exp(theta))) - log_h
        err.imag = (err.imag + np.pi) % (2.0 * np.pi) - np.pi   # phase error wrapped
        return np.concatenate([weight * err.real, weight * err.imag])

    sol = least_squares(residual, np.log(p0), method='lm', xtol=1e-12, ftol=1e-12)
    r = residual(sol.x)
    rms = float(np.sqrt(np.sum(r ** 2) / np.sum(weight ** 2) / 2.0))
    return np.exp(sol.x), rms, bool(sol.success)


def _damping_guess(peak_ratio):
    return float(np.clip(0.5 / max(peak_ratio, 1e-3), 0.02, 1.5))


def fit_valve(f, H, coherence, fmin, fmax, hold_s=0.0, delay_s=0.0):
    """Fit eq. 30 to a measured command-to-spool response.

    :param f: frequencies, shape (F,) [Hz].
    :param H: measured response, complex (F,) [X_v units per u unit].
    :param coherence: (F,) in [0, 1] (weights; bins of zero coherence are ignored).
    :param fmin, fmax: fitted band [Hz]; include the corner (up to about 2 w_e) to pin xi_e.
    :param hold_s: zero-order-hold period of the command [s] (0: none), known.
    :param delay_s: pure delay of the command [s], known.
    :returns: :class:`ValveFit`.
    :raises InputError: on mismatched shapes or fewer than 6 usable bins in the band.
    """
    hold_s, delay_s = float(hold_s), float(delay_s)
    fs, hs, w = _band(f, H, coherence, fmin, fmax)
    h0 = hs / _hold_delay(2j * math.pi * fs, hold_s, delay_s)
    gain0 = float(np.abs(h0[0]))
    phase = np.unwrap(np.angle(h0))
    k = int(np.argmin(np.abs(phase + 0.5 * np.pi)))
    omega0 = 2.0 * math.pi * fs[k]
    damping0 = _damping_guess(np.abs(h0[k]) / gain0)

    def model(ff, gain, omega, damping):
        return valve_response(ff, gain, omega, damping, hold_s, delay_s)

    (gain, omega, damping), rms, ok = _fit_log(fs, hs, w, model, [gain0, omega0, damping0])
    return ValveFit(float(gain), float(omega), float(damping), rms, (float(fmin), float(fmax)),
                    ok)


def fit_cylinder(f, H, coherence, fmin, fmax, hold_s=0.0, delay_s=0.0):
    """Fit eq. 31 (without the valve) to a measured spool-to-length response.

    :param f: frequencies, shape (F,) [Hz].
    :param H: measured response, complex (F,) [m of length per m of spool, per second].
    :param coherence: (F,) in [0, 1].
    :param fmin, fmax: fitted band [Hz]; include the resonance and about an octave above it.
    :param hold_s, delay_s: known hold and delay between the two signals [s] (normally 0: the
        spool and the length are sampled together).
    :returns: :class:`CylinderFit` with ``gain = K_q / A``.
    :raises InputError: on mismatched shapes or fewer than 6 usable bins in the band.
    """
    hold_s, delay_s = float(hold_s), float(delay_s)
    fs, hs, w = _band(f, H, coherence, fmin, fmax)
    s = 2j * math.pi * fs
    sh = np.abs(hs * s / _hold_delay(s, hold_s, delay_s))     # |s H|: G x resonance
    gain0 = float(sh[0])
    k = int(np.argmax(sh))
    omega0 = 2.0 * math.pi * fs[k]
    damping0 = _damping_guess(sh[k] / gain0)

    def model(ff, gain, omega, damping):
        return cylinder_response(ff, gain, omega, damping, hold_s, delay_s)

    (gain, omega, damping), rms, ok = _fit_log(fs, hs, w, model, [gain0, omega0, damping0])
    return CylinderFit(float(gain), float(omega), float(damping), rms,
                       (float(fmin), float(fmax)), ok)


# -- MIMO: leg-space model and its modes -------------------------------------------------------
@dataclass(frozen=True)
class LegSpaceModel:
    """``(s H(s))^-1 = C_0 + C_1 s + C_2 s^2`` fitted to a spool-to-length matrix ``H``.

    For the linearised legs (``M_l`` the leg-space mass matrix, ``B`` viscous friction, ``K_c``
    the valve's flow-pressure coefficient, ``V_0`` the oil volume) the exact form is
    ``K_q (s H)^-1 = (A + K_c B / A) I + (V_0 B / (beta A) I + K_c M_l / A) s
    + V_0 / (beta A) M_l s^2``, so ``C_0^-1 C_2 = M_l / k_h`` and the modes are the roots of
    ``det(C_0 + C_1 s + C_2 s^2)``.

    :param c0, c1, c2: real matrices (m, m) [s/m-units as H^-1].
    :param median_rel_error: median over the band's bins of ``|s H Z - I|_F / sqrt(m)``, with
        ``Z`` the fitted ``(s H)^-1``: the per-element mismatch, estimate noise included [-].
    :param band_hz: (fmin, fmax) [Hz].
    """

    c0: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    median_rel_error: float
    band_hz: tuple


def fit_leg_space_model(f, H, fmin, fmax, hold_s=0.0, delay_s=0.0):
    """Linear least-squares fit of ``(s H)^-1 = C_0 + C_1 s + C_2 s^2`` (real matrices).

    :param f: frequencies (F,) [Hz]; :param H: complex (F, m, m).
    :param fmin, fmax: band [Hz] (cover all the modes and some margin).
    :param hold_s, delay_s: known hold and delay of the inputs [s], divided out first (a hold's
        half-sample lag would otherwise read as negative damping).
    :returns: :class:`LegSpaceModel`.
    """
    f = _series('f', f)
    h = np.asarray(H, dtype=np.complex128)
    if h.ndim != 3 or h.shape[0] != f.shape[0] or h.shape[1] != h.shape[2]:
        raise InputError(f'H must be (F, m, m) with F = {f.shape[0]}, got {h.shape}')
    fmin, fmax = _positive('fmin', fmin), _positive('fmax', fmax)
    sel = (f >= fmin) & (f <= fmax) & np.all(np.isfinite(h), axis=(1, 2))
    if np.count_nonzero(sel) < 6:
        raise InputError(f'only {np.count_nonzero(sel)} usable bins in [{fmin:g}, {fmax:g}] Hz')
    s = 2j * math.pi * f[sel]
    h = h[sel] / _hold_delay(s, float(hold_s), float(delay_s))[:, None, None]
    z = np.linalg.inv(s[:, None, None] * h)                             # (F, m, m)
    m = h.shape[1]
    # z[k] = C0 + C1 s_k + C2 s_k^2, real C: stack real and imaginary parts, weight 1/|z|
    scale = 1.0 / np.linalg.norm(z, axis=(1, 2))
    basis = np.stack([np.ones_like(s), s, s * s], axis=1) * scale[:, None]  # (F, 3)
    rows = np.concatenate([basis.real, basis.imag], axis=0)                # (2F, 3)
    rhs = (z * scale[:, None, None]).reshape(len(s), m * m)
    rhs = np.concatenate([rhs.real, rhs.imag], axis=0)                     # (2F, m*m)
    coef, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
    c0, c1, c2 = (coef[i].reshape(m, m) for i in range(3))
    zfit = c0[None] + c1[None] * s[:, None, None] + c2[None] * (s * s)[:, None, None]
    err = np.einsum('fij,fjk->fik', s[:, None, None] * h, zfit) - np.eye(m)[None]
    rel = float(np.median(np.sqrt(np.sum(np.abs(err) ** 2, axis=(1, 2)) / m)))
    return LegSpaceModel(c0, c1, c2, rel, (float(fmin), float(fmax)))


def quadratic_modes(c0, c1, c2):
    """Oscillatory roots of ``det(C_0 + C_1 s + C_2 s^2) = 0``, sorted by frequency.

    :returns: list of ``(frequency_hz, damping_ratio, eigenvector (m,) complex)``, one per
        conjugate pair (the root with positive imaginary part), ``frequency = |s| / 2 pi``,
        ``damping = -Re(s) / |s|``.
    """
    from scipy import linalg
    c0, c1, c2 = (np.asarray(c, dtype=np.float64) for c in (c0, c1, c2))
    m = c0.shape[0]
    # companion form: [0 I; -C0 -C1] q = s [I 0; 0 C2] q with q = (x, s x)
    a = np.block([[np.zeros((m, m)), np.eye(m)], [-c0, -c1]])
    b = np.block([[np.eye(m), np.zeros((m, m))], [np.zeros((m, m)), c2]])
    lam, vec = linalg.eig(a, b)
    out = []
    for k in np.flatnonzero(np.isfinite(lam) & (lam.imag > 0.0)):
        s = lam[k]
        out.append((float(abs(s) / (2.0 * math.pi)), float(-s.real / abs(s)), vec[:m, k]))
    out.sort(key=lambda row: row[0])
    return out


def band_stats(f, coherence, fmin, fmax):
    """Minimum and mean coherence over ``[fmin, fmax]`` Hz: ``{'min', 'mean', 'band_hz'}``."""
    f = np.asarray(f)
    c = np.asarray(coherence)
    sel = (f >= fmin) & (f <= fmax)
    if not np.any(sel):
        raise InputError(f'no frequency bins in [{fmin:g}, {fmax:g}] Hz')
    c = c[sel] if c.ndim == 1 else c[sel].reshape(np.count_nonzero(sel), -1)
    return {'min': float(np.min(c)), 'mean': float(np.mean(c)),
            'band_hz': [float(fmin), float(fmax)]}


# -- the whole chain: command to length (no spool measurement) --------------------------------
class ValveCylinderFit:
    """Eq. 30 times eq. 31 fitted to a command-to-length response (the spool not measured):
    ``l / u = K / (s (s^2/w_e^2 + 2 xi_e s/w_e + 1) (s^2/w_h^2 + 2 xi_h s/w_h + 1))``.

    ``gain``: K = X_max K_q / A [m/s per unit of u]; ``omega_e``, ``xi_e``: the valve;
    ``omega_h``, ``xi_h``: the cylinder; ``rms_log_error``, ``band_hz``, ``success`` as in
    :class:`ValveFit`.
    """

    def __init__(self, gain, omega_e, xi_e, omega_h, xi_h, rms_log_error, band_hz, success):
        self.gain, self.omega_e, self.xi_e = float(gain), float(omega_e), float(xi_e)
        self.omega_h, self.xi_h = float(omega_h), float(xi_h)
        self.rms_log_error, self.band_hz, self.success = float(rms_log_error), band_hz, success

    @property
    def valve_frequency_hz(self):
        """omega_e / 2 pi [Hz]."""
        return self.omega_e / (2.0 * math.pi)

    @property
    def cylinder_frequency_hz(self):
        """omega_h / 2 pi [Hz]."""
        return self.omega_h / (2.0 * math.pi)

    def response(self, f, hold_s=0.0, delay_s=0.0):
        """The fitted model at ``f`` (F,) [Hz], complex, with the given hold and delay."""
        return valve_cylinder_response(f, self.gain, self.omega_e, self.xi_e, self.omega_h,
                                       self.xi_h, hold_s, delay_s)


def valve_cylinder_response(f, gain, omega_e, xi_e, omega_h, xi_h, hold_s=0.0, delay_s=0.0):
    """``K / (s E(s) C(s))`` at ``f`` (F,) [Hz]: the valve's (eq. 30) and the cylinder's (eq. 31)
    second orders, an integrator, and an optional zero-order hold and delay [s].
    """
    s = 2j * math.pi * np.asarray(f, dtype=np.float64)
    with np.errstate(divide='ignore', invalid='ignore'):
        return (gain / s * _second_order(s, omega_e, xi_e) * _second_order(s, omega_h, xi_h)
                * _hold_delay(s, hold_s, delay_s))


def fit_valve_cylinder(f, H, coherence, fmin, fmax, hold_s=0.0, delay_s=0.0, guesses=()):
    """Fit :func:`valve_cylinder_response` to a measured command-to-length response.

    Same weighted log least squares as :func:`fit_valve` and :func:`fit_cylinder`. Starts: a
    closed-form guess (gain and ``omega_h`` from the peak of ``|s H|``, ``omega_e`` from the
    remaining phase lag) and every ``(gain, omega_e, xi_e, omega_h, xi_h)`` of ``guesses`` (e.g.
    a model's values); the fit of least weighted error wins, with ``omega_e > omega_h`` (the two
    second orders are otherwise interchangeable).

    :param f, H, coherence: (F,) [Hz], complex [m per unit of u], [0, 1].
    :param fmin, fmax: fitted band [Hz]: include the resonance and the valve's corner.
    :param hold_s, delay_s: known zero-order hold and delay of the command [s].
    :returns: :class:`ValveCylinderFit`.
    :raises InputError: on mismatched shapes or fewer than 6 usable bins in the band.
    """
    hold_s, delay_s = float(hold_s), float(delay_s)
    fs, hs, w = _band(f, H, coherence, fmin, fmax)
    s = 2j * math.pi * fs
    sh = hs * s / _hold_delay(s, hold_s, delay_s)
    gain0 = float(np.abs(sh[0]))
    k = int(np.argmax(np.abs(sh)))
    omega_h0 = 2.0 * math.pi * fs[k]
    xi_h0 = _damping_guess(np.abs(sh[k]) / gain0)
    # the valve's lag: phase left after the cylinder's guess, -90 deg at omega_e
    rest = np.unwrap(np.angle(sh / _second_order(s, omega_h0, xi_h0)))
    j = int(np.argmin(np.abs(rest + 0.5 * math.pi)))
    omega_e0 = 2.0 * math.pi * fs[j] if j > 0 else 4.0 * omega_h0
    starts = [(gain0, max(omega_e0, 1.5 * omega_h0), 0.7, omega_h0, xi_h0)]
    starts += [tuple(float(x) for x in g) for g in guesses]

    def model(ff, gain, omega_e, xi_e, omega_h, xi_h):
        return valve_cylinder_response(ff, gain, omega_e, xi_e, omega_h, xi_h, hold_s, delay_s)

    best = None
    for p0 in starts:
        params, rms, ok = _fit_log(fs, hs, w, model, list(p0))
        gain, we, xe, wh, xh = params
        if we < wh:                                    # name the faster one the valve
            we, xe, wh, xh = wh, xh, we, xe
        if best is None or rms < best[1]:
            best = ((gain, we, xe, wh, xh), rms, ok)
    (gain, we, xe, wh, xh), rms, ok = best
    return ValveCylinderFit(gain, we, xe, wh, xh, rms, (float(fmin), float(fmax)), ok)
