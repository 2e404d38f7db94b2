# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Frequency-response identification: estimators, fits, and the Figures 6/7 experiment."""

import json
import math

import numpy as np
import pytest
from scipy import signal

from stewart_platform.errors import InputError
from stewart_platform.preset import load_preset
from stewart_sim import linearize as lin
from stewart_sim import report
from stewart_sim import sysid as ident
from stewart_sim.experiments import noise_identification as ident_exp
from stewart_sim.plant import Plant

pytestmark = pytest.mark.model

FS = 1000.0


def zoh_response(num, den, u, fs=FS):
    """Samples of a continuous system driven through a zero-order hold (exact discretisation)."""
    a, b, c, d, dt = signal.cont2discrete(signal.tf2ss(num, den), 1.0 / fs, method='zoh')
    _, y, _ = signal.dlsim((a, b, c, d, dt), u)
    return y.ravel()


@pytest.fixture(scope='module')
def noise():
    return ident.lowpass_noise(40000, FS, 200.0, 1.0, seed=7)


def test_lowpass_noise():
    x = ident.lowpass_noise(20000, FS, 50.0, 0.3, seed=3)
    assert x.shape == (20000,)
    assert math.sqrt(np.mean(x ** 2)) == pytest.approx(0.3, rel=1e-12)
    assert abs(x.mean()) < 1e-12
    assert np.array_equal(x, ident.lowpass_noise(20000, FS, 50.0, 0.3, seed=3))
    f, p = signal.welch(x, fs=FS, nperseg=1024)
    # the zero-phase order-4 Butterworth: -48 dB per octave, doubled by the two passes
    assert p[(f > 150.0)].max() < 1e-4 * p[(f > 1.0) & (f < 20.0)].mean()
    with pytest.raises(InputError, match='cutoff_hz'):
        ident.lowpass_noise(1000, FS, 600.0, 1.0)


def test_fit_valve_recovers_a_known_second_order(noise):
    gain, omega, damping = 2.0, 2 * math.pi * 55.0, 0.55
    y = zoh_response([gain], [1 / omega ** 2, 2 * damping / omega, 1.0], noise)
    fr = ident.frequency_response(noise, y, FS)
    fit = ident.fit_valve(fr.f, fr.H, fr.coherence, 1.0, 150.0, hold_s=1.0 / FS)
    assert fit.success
    assert fit.gain == pytest.approx(gain, rel=0.02)
    assert fit.omega == pytest.approx(omega, rel=0.02)
    assert fit.damping == pytest.approx(damping, rel=0.02)
    # ignoring the hold shows up as a phase error: a worse fit and a lower omega
    no_hold = ident.fit_valve(fr.f, fr.H, fr.coherence, 1.0, 150.0)
    assert no_hold.rms_log_error > 10 * fit.rms_log_error
    assert no_hold.omega < fit.omega


def test_fit_cylinder_recovers_an_integrator_and_resonance(noise):
    gain, omega, damping = 1200.0, 2 * math.pi * 30.0, 0.08
    den = [1 / omega ** 2, 2 * damping / omega, 1.0, 0.0]
    y = zoh_response([gain], den, noise)
    y += np.linspace(0.0, 5.0 * np.std(y), y.size)          # slow drift of the integrator
    fr = ident.frequency_response(noise, y, FS)
    fit = ident.fit_cylinder(fr.f, fr.H, fr.coherence, 1.0, 100.0, hold_s=1.0 / FS)
    assert fit.gain == pytest.approx(gain, rel=0.02)
    assert fit.omega == pytest.approx(omega, rel=0.02)
    assert fit.damping == pytest.approx(damping, rel=0.02)


def test_coherence_is_one_without_noise_and_drops_with_it(noise):
    omega = 2 * math.pi * 40.0
    y = zoh_response([1.0], [1 / omega ** 2, 1.4 / omega, 1.0], noise)
    clean = ident.frequency_response(noise, y, FS)
    band = (clean.f >= 1.0) & (clean.f <= 100.0)
    assert clean.coherence[band].min() > 0.999
    rng = np.random.default_rng(11)
    out_noise = 0.3 * np.std(y) * rng.standard_normal(y.size)
    noisy = ident.frequency_response(noise, y + out_noise, FS)
    # expected: gamma^2 = S_yy / (S_yy + S_nn), from the separate spectra
    kw = dict(fs=FS, nperseg=4096, detrend='linear')
    _, s_yy = signal.welch(y, **kw)
    _, s_nn = signal.welch(out_noise, **kw)
    expected = s_yy / (s_yy + s_nn)
    assert np.all(noisy.coherence[band] < clean.coherence[band] + 1e-9)
    assert np.mean(np.abs(noisy.coherence[band] - expected[band])) < 0.05
    # H1 stays unbiased by output noise
    fit = ident.fit_valve(noisy.f, noisy.H, noisy.coherence, 1.0, 100.0, hold_s=1.0 / FS)
    assert fit.omega == pytest.approx(omega, rel=0.03)


def test_frequency_response_matrix_and_leg_space_modes():
    # a 3-DOF mass-spring-damper chain in "leg space": (s H)^-1 = C0 + C1 s + C2 s^2
    mass = np.diag([2.0, 1.0, 1.5])
    chain = np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, -1.0], [0.0, -1.0, 1.0]])
    stiff = 4e4 * chain + 1e4 * np.eye(3)
    damp = 2e-3 * stiff + 2.0 * np.eye(3)
    n = 3
    # y = z / s with M z'' + C z' + K z = u: states (y, z, z'), H = (K + C s + M s^2)^-1 / s
    zero = np.zeros((n, n))
    a = np.block([[zero, np.eye(n), zero], [zero, zero, np.eye(n)],
                  [zero, -np.linalg.solve(mass, stiff), -np.linalg.solve(mass, damp)]])
    b = np.vstack([np.zeros((n, n)), np.zeros((n, n)), np.linalg.inv(mass)])
    c = np.hstack([np.eye(n), np.zeros((n, 2 * n))])
    u = np.stack([ident.lowpass_noise(40000, FS, 200.0, 1.0, seed=20 + i) for i in range(n)],
                 axis=1)
    ad, bd, cd, dd, dt = signal.cont2discrete((a, b, c, np.zeros((n, n))), 1.0 / FS, 'zoh')
    _, y, _ = signal.dlsim((ad, bd, cd, dd, dt), u)
    frm = ident.frequency_response_matrix(u, y, FS)
    assert frm.H.shape == (frm.f.size, n, n)
    band = (frm.f >= 1.0) & (frm.f <= 100.0)
    # noise-free, so only the integrator's leakage near 1 Hz keeps it below 1
    assert frm.coherence[band].min() > 0.98
    k = int(np.argmin(np.abs(frm.f - 10.0)))
    s = 2j * math.pi * frm.f[k]
    hold = (1.0 - np.exp(-s / FS)) / (s / FS)            # the inputs are held for 1 / FS
    exact = np.linalg.inv(stiff + damp * s + mass * s * s) / s * hold
    assert np.abs(frm.H[k] - exact).max() < 0.01 * np.abs(exact).max()
    model = ident.fit_leg_space_model(frm.f, frm.H, 1.0, 100.0, hold_s=1.0 / FS)
    found = ident.quadratic_modes(model.c0, model.c1, model.c2)
    ref = ident.quadratic_modes(stiff, damp, mass)
    assert len(found) == len(ref) == n
    for (f1, z1, _), (f2, z2, _) in zip(found, ref):
        assert f1 == pytest.approx(f2, rel=0.01)
        assert z1 == pytest.approx(z2, rel=0.05)
    # the undamped frequencies of K against M
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(mass, stiff)).real)
    assert [r[0] for r in ref] == pytest.approx(list(np.sqrt(w2) / (2 * math.pi)), rel=0.01)


def _bode_case():
    """A lag (three poles at 20 Hz, 2 ms delay) turned so that its phase at the first bin above
    0 Hz is just below +180 deg, measured with one bad bin, and a model curve 0.02 rad ahead:
    just past +180 deg there, i.e. at -180 deg + 0.01 rad before unwrapping.
    """
    f = np.linspace(0.0, 250.0, 501)
    s = 2j * np.pi * f
    lag = np.exp(-0.002 * s) / (1.0 + s / (2 * np.pi * 20.0)) ** 3
    lag_phase = -3.0 * np.arctan(f / 20.0) - 2 * np.pi * f * 0.002                # [rad]
    true = np.pi - 0.01 + lag_phase - lag_phase[1]
    measured = np.exp(1j * (np.pi - 0.01 - lag_phase[1])) * lag
    measured[7] = np.nan
    curve = np.exp(1j * (np.pi + 0.01 - lag_phase[1])) * lag
    return f, measured, curve, true


@pytest.mark.parametrize('phase', ['wrapped', 'unwrapped'])
def test_bode_panels_phase_treatment(phase):
    """Wrapped: every phase in [-330, 30) deg and equal to the true one modulo 360. Unwrapped:
    the measurement is the continuous phase and the curve is put on its branch (0.02 rad
    ahead, not a turn away), the axis spanning the curve as drawn. Bins with f = 0 or a non-finite
    measurement are left out; the magnitude is 20 log10 |H| (or scale |H| on log axes).
    """
    f, measured, curve, true = _bode_case()
    keep = (f > 0) & np.isfinite(measured)
    fig = report.new_figure()
    axes = report.bode_panels(fig, f, measured, np.full(f.size, 0.95), [('model', curve, 'C1-')],
                              (1.0, 100.0), '|H|', 0.9, phase=phase, db=(phase == 'wrapped'),
                              scale=1.0 if phase == 'wrapped' else 1e-3)
    (m_mag, c_mag), (m_ph, c_ph) = axes[0].get_lines(), axes[1].get_lines()
    np.testing.assert_array_equal(m_mag.get_xdata(), f[keep])
    if phase == 'wrapped':
        np.testing.assert_allclose(m_mag.get_ydata(), 20 * np.log10(np.abs(measured[keep])))
        for line, offset in ((m_ph, 0.0), (c_ph, 0.02)):
            y = line.get_ydata()
            assert np.all((y >= -330.0) & (y < 30.0))
            turns = (y - np.degrees(true[keep] + offset)) / 360.0
            np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)
        assert axes[1].get_ylim() == (-330.0, 30.0)
    else:
        assert axes[0].get_yscale() == 'log'
        np.testing.assert_allclose(c_mag.get_ydata(), 1e-3 * np.abs(curve[keep]))
        np.testing.assert_allclose(m_ph.get_ydata(), np.degrees(true[keep]), atol=1e-9)
        np.testing.assert_allclose(c_ph.get_ydata(), np.degrees(true[keep] + 0.02), atol=1e-9)
        lo, hi = axes[1].get_ylim()
        assert lo % 60.0 == 0.0 and hi % 60.0 == 0.0
        assert lo <= c_ph.get_ydata().min() - 60.0 and hi >= c_ph.get_ydata().max() + 60.0
        assert hi - lo < np.ptp(c_ph.get_ydata()) + 240.0
    coherence = axes[2].get_lines()[0].get_ydata()
    assert np.isnan(coherence[6]) and np.all(coherence[np.arange(coherence.size) != 6] == 0.95)
    assert axes[2].get_xlim()[1] == 250.0
    with pytest.raises(ValueError, match='phase'):
        report.bode_panels(report.new_figure(), f, measured, f, [], (1.0, 2.0), '', 0.9,
                           phase='folded')


def test_bad_input_raises_clear_errors():
    u = np.zeros(1000)
    u[::7] = 1.0
    with pytest.raises(ValueError, match='same number of samples'):
        ident.frequency_response(u, u[:-1], FS)
    nan = u.copy()
    nan[123] = np.nan
    with pytest.raises(ValueError, match='non-finite.*sample 123'):
        ident.frequency_response(u, nan, FS)
    with pytest.raises(ValueError, match='fs'):
        ident.frequency_response(u, u, -1.0)
    with pytest.raises(ValueError, match='same number of samples'):
        ident.frequency_response_matrix(np.zeros((100, 2)), np.zeros((99, 2)), FS)
    with pytest.raises(ValueError, match='segments cannot resolve'):
        ident.frequency_response_matrix(np.ones((64, 6)), np.ones((64, 6)), FS, nperseg=32)
    f = np.linspace(0.0, 500.0, 101)
    h = np.ones(101, dtype=complex)
    with pytest.raises(ValueError, match='usable frequency bins'):
        ident.fit_valve(f, h, np.ones(101), 1.0, 10.0)
    with pytest.raises(ValueError, match='same shape'):
        ident.fit_cylinder(f, h[:-1], np.ones(101), 1.0, 100.0)


@pytest.fixture(scope='module')
def experiment(tmp_path_factory):
    platform = load_preset('ubc_1997')
    out = tmp_path_factory.mktemp('identify')
    return platform, out, ident_exp.run(platform, out, {'duration_s': 20.0})


def test_identify_experiment_recovers_the_model(experiment):
    platform, _, summary = experiment
    heave = summary['heave']
    act = platform.actuator
    # the reference: the linearised plant's heave mode (an independent path: FD of plant.rhs)
    plant = Plant(platform, legs='exact')
    modes = lin.modes(lin.linearize(plant), lin.pose_weights(plant))
    heave_mode = [m for m in modes if m.kind == 'oil-spring'][-1]
    assert heave_mode.motion == 'z'
    fitted = heave['cylinder']['fitted']
    assert fitted['omega_h_hz'] == pytest.approx(heave_mode.frequency_hz, rel=0.05)
    assert fitted['xi_h'] == pytest.approx(heave_mode.damping, rel=0.05)
    valve = heave['valve']['fitted']
    assert valve['omega_e_hz'] == pytest.approx(act.valve_frequency_hz, rel=0.05)
    assert valve['xi_e'] == pytest.approx(act.valve_damping, rel=0.05)
    assert valve['gain_m'] == pytest.approx(act.spool_max, rel=0.05)
    # the fitted flow gain lies between the outside-lap and in-lap values
    model = heave['cylinder']['model']
    assert model['gain_per_s_outside_lap'] < fitted['gain_per_s'] < model['gain_per_s_in_lap']
    # heave modal mass with rotating legs is above docs/preset.md's m_p/(6 cos^2) + m_rod
    assert model['mass_kg'] > model['parameters_md']['mass_kg']
    for name in ('valve', 'cylinder'):
        assert heave['coherence'][name]['min'] > 0.9
        assert heave['coherence'][name]['band_hz'] == [1.0, 40.0]
    assert heave['checks']['passed']
    # the weak position loop kept the legs far from the stroke ends
    assert max(abs(v) for v in heave['record']['length_deviation_m']) < 0.01


def test_identify_experiment_mimo_modes(experiment):
    summary = experiment[2]
    rows = summary['mimo']['modes']
    assert len(rows) == 6
    for row in rows:
        assert row['frequency_hz'] == pytest.approx(row['model_frequency_hz'], rel=0.02)
    assert rows[-1]['motion'] == 'z'
    assert {rows[0]['motion'], rows[1]['motion']} == {'x', 'y'}


def test_identify_experiment_files(experiment):
    _, out, summary = experiment
    data = json.loads((out / 'identify.json').read_text())
    assert data['experiment'] == 'identify'
    assert data['heave']['errors_pct'] == summary['heave']['errors_pct']
    for key in ('valve_plot', 'cylinder_plot', 'mimo_plot'):
        path = out / summary['files'][key]
        assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert 'Figure 6' in ident_exp.report_section(summary)
    assert 'omega_h' in ident_exp.text_summary(summary)


def test_identify_options():
    with pytest.raises(InputError, match='noise_rms'):
        ident_exp.options_from({'noise_rms': 2.0})
    with pytest.raises(InputError, match='legs'):
        ident_exp.options_from({'legs': 'rubber'})
    assert ident_exp.options_from(None)['duration_s'] == 60.0
