# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The discrete linear leg-loop analysis against closed forms and docs/preset.md 4.3, 4.6, 5.

The numbers of docs/preset.md are independent results of its own script (not in this
repository); the code here recomputes them from the preset. docs/preset.md's tables use half the
valve's null K_c (``kc_scale=0.5``, see :mod:`stewart_control.analysis`); its U = 0 row needs no
scaling.
"""

import math

import numpy as np
import pytest
from first_reconstruction import first_reconstruction

from stewart_control import analysis as an
from stewart_platform.errors import InputError

pytestmark = pytest.mark.model

DOC = {'kc_scale': 0.5}


def close(value, expected, rel=0.05):
    return value == pytest.approx(expected, rel=rel)


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


@pytest.fixture(scope='module')
def critically_lapped(platform):
    return platform.replace(valve__underlap_m=0.0)


def test_operating_point_numbers(platform):
    # docs/preset.md 4.1 / 4.2: heave mass 38.1 kg, K_q 1.853 outside the lap, 2x inside
    assert close(an.heave_mass(platform), 38.1, 0.01)
    assert close(an.heave_mass(platform, 80.0), 57.0, 0.01)
    assert close(an.static_pressure(platform), 3.591e6, 0.005)
    assert close(an.flow_gain(platform), 1.853, 0.01)
    assert close(an.lap_gain_ratio(platform), 2.0, 0.05)
    assert close(an.kv_from_kp(platform, platform.control.kp_pressure_feedback), 40.0, 0.01)
    assert an.kp_from_kv(platform, 40.0) == pytest.approx(
        40.0 / an.flow_gain(platform), rel=1e-12)


def test_routh_limit_of_the_ideal_loop(platform):
    # ideal valve, no K_c, no delay, fast sampling: s^3 + 2 xi w s^2 + w^2 s + K_v w^2 is
    # stable iff K_v < 2 xi_h w_h = B / M (docs/preset.md 4.3: 52.5 1/s)
    fast = platform.replace(valve__natural_frequency_hz=1.0e4)
    mass = an.heave_mass(platform)
    k = an.kv_max(fast, 'p', mass, kc_scale=0.0, period=1e-5, delay=0)
    assert k == pytest.approx(platform.actuator.viscous_friction / mass, rel=0.01)
    # with PF the same ideal loop has no mechanical limit (first-order z loop)
    assert an.kv_max(fast, 'pressure_feedback', mass, kc_scale=0.0, period=1e-5, delay=0,
                     kv_hi=2000.0) == math.inf


def test_pf_loop_factorises_in_the_ideal_limit(platform):
    # l / l_d = K_v / (s + K_v) * w_h^2 / (s^2 + 2 xi_h w_h s + w_h^2)  (docs/preset.md 4.3)
    fast = platform.replace(valve__natural_frequency_hz=1.0e4)
    mass = an.heave_mass(platform)
    model = an.leg_model(platform, mass)
    f = np.array([1.0, 5.0, 9.0, 20.0, 39.0])
    h = an.closed_loop_response(fast, 'pressure_feedback', 40.0, f, mass, kc_scale=0.0,
                                period=1e-5, delay=0)
    s = 2j * np.pi * f
    w, xi = model.omega_h, model.xi_h
    ideal = 40.0 / (s + 40.0) * w ** 2 / (s ** 2 + 2 * xi * w * s + w ** 2)
    assert np.allclose(h, ideal, rtol=1e-2)   # the 10 kHz valve lags 0.5 % at 39 Hz


def test_section_4_3_single_leg(platform):
    s = {law: an.kv_max(platform, law, **DOC) for law in an.LAWS}
    assert close(s['p'], 74.6)
    assert close(s['pressure_feedback'], 353.6)
    assert close(s['pressure_feedback'] / s['p'], 4.74)
    assert close(s['p'] / 40.0, 1.9)
    assert close(s['pressure_feedback'] / 40.0, 8.8)
    p40 = an.bandwidth(platform, 'p', 40.0, **DOC)
    pf40 = an.bandwidth(platform, 'pressure_feedback', 40.0, **DOC)
    assert close(p40['f_3db_hz'], 9.22) and close(p40['peak_db'], 2.9)
    assert close(pf40['f_3db_hz'], 8.87) and pf40['peak_db'] < 0.1
    assert close(an.bandwidth(platform, 'p', 20.0, **DOC)['f_3db_hz'], 3.64)
    assert close(an.bandwidth(platform, 'pressure_feedback', 20.0, **DOC)['f_3db_hz'], 3.58)
    assert p40['stable'] and pf40['stable']
    assert close(an.gain_margin(platform, 'p', 40.0, **DOC), 1.9)


def test_section_5_critically_lapped_row(critically_lapped):
    p = an.kv_max(critically_lapped, 'p')
    pf = an.kv_max(critically_lapped, 'pressure_feedback')
    assert close(p, 72.6) and close(pf, 346.7) and close(pf / p, 4.78)
    b = an.bandwidth(critically_lapped, 'p', 40.0)
    assert close(b['f_3db_hz'], 9.22) and close(b['peak_db'], 3.6)
    assert close(an.bandwidth(critically_lapped, 'pressure_feedback', 40.0)['f_3db_hz'], 8.87)


def test_rider_row(platform):
    mass = an.heave_mass(platform, 80.0)
    assert close(an.kv_max(platform, 'p', mass, **DOC), 47.7)
    assert close(an.kv_max(platform, 'pressure_feedback', mass, **DOC), 350.9)
    pf40 = an.bandwidth(platform, 'pressure_feedback', 40.0, mass, **DOC)
    assert close(pf40['f_3db_hz'], 9.49) and close(pf40['peak_db'], 1.9)
    assert close(an.bandwidth(platform, 'p', 40.0, mass, **DOC)['peak_db'], 15.8)
    s = an.summary(platform, 40.0, payload_mass=80.0)
    assert s['mass_kg'] == pytest.approx(mass)
    assert s['p_c_pa'] < an.static_pressure(platform)   # more tension, lower blind pressure
    assert s['ratio'] == pytest.approx(s['pressure_feedback']['kv_max'] / s['p']['kv_max'])
    assert s['p']['gain_margin'] == pytest.approx(s['p']['kv_max'] / 40.0)


def test_section_4_6_modal_table(platform):
    # mode: (f [Hz], m_j [kg], P K_v,max, PF K_v,max, ratio, PF peak at K_v = 40 [dB])
    doc = {'sway': (17.7, 187.7, 14.1, 349.3, 24.74, 10.8),
           'yaw': (27.5, 77.7, 33.8, 350.1, 10.35, 4.4),
           'roll/pitch': (34.3, 50.0, 55.2, 351.4, 6.37, 0.8),
           'heave': (39.3, 38.1, 74.6, 353.6, 4.74, None)}
    rows = an.modal_table(platform, 40.0, **DOC)
    assert [r['name'] for r in rows] == ['sway', 'yaw', 'roll/pitch', 'heave']
    assert [r['multiplicity'] for r in rows] == [2, 1, 2, 1]
    for r in rows:
        f, m, p, pf, ratio, peak = doc[r['name']]
        assert close(r['frequency_hz'], f) and close(r['modal_mass_kg'], m)
        assert close(r['kv_max_p'], p) and close(r['kv_max_pf'], pf) and close(r['ratio'], ratio)
        if peak is None:
            assert r['pf_at_kv']['peak_db'] < 0.1
            assert close(r['pf_at_kv']['f_3db_hz'], 8.87)
        elif peak < 1.0:
            assert r['pf_at_kv']['peak_db'] == pytest.approx(peak, abs=0.1)
        else:
            assert close(r['pf_at_kv']['peak_db'], peak)
    sway = rows[0]['pf_at_kv']
    assert close(sway['f_peak_hz'], 17.7, 0.05)


def test_modes_are_k_over_m(platform):
    k_h = an.oil_stiffness(platform)
    assert close(k_h, 2.32e6, 0.01)
    for mode in an.oil_spring_modes(platform, mass_model='exact'):
        w = 2 * math.pi * mode.frequency_hz
        assert mode.modal_mass == pytest.approx(k_h / w ** 2, rel=1e-9)
    # the legs' rotation (exact model) adds inertia: every mode is lower than docs/preset.md's
    doc = an.oil_spring_modes(platform)
    exact = an.oil_spring_modes(platform, mass_model='exact')
    assert all(e.frequency_hz < d.frequency_hz for e, d in zip(exact, doc))


def test_cartesian_heave_is_the_heave_mode(platform):
    f = np.array([2.0, 8.0, 9.0, 15.0])
    mass = an.heave_mass(platform)
    h_z = an.cartesian_response(platform, 'pressure_feedback', 40.0, f, 2,
                                mass_model='parameters')
    h_leg = an.closed_loop_response(platform, 'pressure_feedback', 40.0, f, mass)
    assert np.allclose(h_z, h_leg, rtol=1e-6)
    # a horizontal command excites the sway modes: resonant peak near 17.7 Hz
    fx = np.geomspace(1.0, 40.0, 400)
    h_x = an.cartesian_response(platform, 'pressure_feedback', 40.0, fx, 0,
                                mass_model='parameters', **DOC)
    bx = an.bandwidth_of(fx, np.abs(h_x))
    assert bx['peak_db'] > 8.0 and 16.0 < bx['f_peak_hz'] < 19.0


def test_lap_gain_halves_the_limits(platform):
    lap = an.lap_gain_ratio(platform)
    for law in an.LAWS:
        assert an.kv_max(platform, law, underlap_gain=lap) == pytest.approx(
            an.kv_max(platform, law) / lap, rel=0.05)


def test_bandwidth_of_interpolates():
    f = np.array([1.0, 2.0, 4.0, 8.0])
    db = np.array([0.0, -1.0, -2.0, -5.0])
    out = an.bandwidth_of(f, 10 ** (db / 20.0))
    assert out['f_3db_hz'] == pytest.approx(math.exp(math.log(4.0) + math.log(2.0) / 3.0))
    assert out['peak_db'] == pytest.approx(0.0) and out['f_peak_hz'] == 1.0
    assert an.bandwidth_of(f, np.ones(4))['f_3db_hz'] is None


def test_bad_input(platform):
    with pytest.raises(InputError):
        an.discrete_loop(platform, 'pd', 40.0)
    with pytest.raises(InputError):
        an.discrete_loop(platform, 'p', -1.0)
    with pytest.raises(InputError):
        an.discrete_loop(platform, 'p', 40.0, underlap_gain=0.0)
    with pytest.raises(InputError):
        an.oil_spring_modes(platform, mass_model='wrong')
