# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The electrohydraulic actuator of one leg (paper eq. 15-36) against closed forms.

References: the turbulent orifice law ``C_d w x sqrt(2 dp / rho)`` written here from the preset's
raw fields, central differences of the library's own flow function, the numbers of
``docs/preset.md`` sections 4.1-4.2 (derived there by hand from the parameter table), and the
transfer functions of eq. 30-31 multiplied out by hand.
"""

import math

import numpy as np
import pytest
from first_reconstruction import first_reconstruction

from stewart_platform import hydraulics as hyd
from stewart_platform.errors import InputError, PresetError
from stewart_platform.preset import platform_from_values
from stewart_platform.schema import FIELDS_BY_NAME

pytestmark = pytest.mark.model

#: docs/preset.md 4.1: loaded null pressure at home P_c0 [Pa].
P_C0 = 3.591e6
M3S_TO_LPM = 60000.0


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


@pytest.fixture(scope='module')
def hp(platform):
    return hyd.pack_hydraulics(platform)


def _turbulent(act, opening, dp):
    """Textbook orifice flow ``C_d w x sqrt(2 dp / rho)`` [m^3/s], from the raw preset fields."""
    return act.discharge_coefficient * act.port_width * opening * math.sqrt(2.0 * dp / act.density)


# --------------------------------------------------------------------------- orifice

def test_orifice_turbulent_far_from_zero(platform):
    """For |dp| >> p_cr the regularised orifice is the turbulent law (1 % at dp = 50 p_cr).

    Checked on ``orifice`` itself (against sqrt(dp)) and through ``valve_flow`` on a critically
    lapped valve (against ``C_d w x sqrt(2 dp / rho)``), for flow in (P_s -> chamber) and out
    (chamber -> tank).
    """
    p_cr = 1e5                  # so that 50 p_cr = 5 MPa fits inside P_s = 6.895 MPa
    pl = platform.replace(fluid__laminar_pressure_pa=p_cr, valve__underlap_m=0.0)
    act, hp = pl.actuator, hyd.pack_hydraulics(pl)
    dp = 50.0 * p_cr
    assert hyd.orifice(dp, p_cr) == pytest.approx(math.sqrt(dp), rel=0.01)
    assert hyd.orifice(-dp, p_cr) == pytest.approx(-math.sqrt(dp), rel=0.01)
    # the regularisation error shrinks as dp grows
    errs = [abs(hyd.orifice(k * p_cr, p_cr) / math.sqrt(k * p_cr) - 1.0) for k in (5, 50, 500)]
    assert errs[0] > errs[1] > errs[2]
    x = 0.5 * act.spool_max
    q_in = hyd.valve_flow(x, act.supply_pressure - dp, hp)       # P_s -> blind end
    assert q_in == pytest.approx(_turbulent(act, x, dp), rel=0.01)
    q_out = hyd.valve_flow(-x, dp, hp)                           # blind end -> tank (P_t = 0)
    assert q_out == pytest.approx(-_turbulent(act, x, dp - act.tank_pressure), rel=0.01)


def test_orifice_odd_finite_slope_monotone():
    """Odd in dp; slope 1/sqrt(p_cr) at 0 (finite); orifice_slope = central difference; monotone.

    Monotone on a grid over +/- 50 p_cr; the slope is also checked at points on both sides.
    """
    p_cr = 2e5
    grid = np.linspace(-50.0 * p_cr, 50.0 * p_cr, 2001)
    q = np.array([hyd.orifice(d, p_cr) for d in grid])
    q_neg = np.array([hyd.orifice(-d, p_cr) for d in grid])
    np.testing.assert_array_equal(q, -q_neg)
    assert hyd.orifice(0.0, p_cr) == 0.0
    assert np.all(np.diff(q) > 0.0)
    assert hyd.orifice_slope(0.0, p_cr) == pytest.approx(1.0 / math.sqrt(p_cr), rel=1e-12)
    for dp in (0.0, 0.3 * p_cr, -1.7 * p_cr, 4.0 * p_cr, 40.0 * p_cr, -25.0 * p_cr):
        eps = 1e-4 * p_cr
        fd = (hyd.orifice(dp + eps, p_cr) - hyd.orifice(dp - eps, p_cr)) / (2.0 * eps)
        assert hyd.orifice_slope(dp, p_cr) == pytest.approx(fd, rel=1e-6)
        assert hyd.orifice_slope(dp, p_cr) > 0.0


# --------------------------------------------------------------------------- valve

def test_null_spool_gives_zero_flow(platform, hp):
    """At ``null_spool(P_c)`` the two underlapped lands' flows cancel, over the supply range."""
    act = platform.actuator
    scale = hp[hyd.H_KOR] * act.spool_max * math.sqrt(act.supply_pressure)   # ~ full flow
    for p_c in np.linspace(0.1, 0.9, 9) * act.supply_pressure:
        x0 = hyd.null_spool(p_c, hp)
        assert abs(x0) < act.underlap            # inside the lap
        assert abs(hyd.valve_flow(x0, p_c, hp)) < 1e-12 * scale
    # below / above the null balance the chamber fills / empties (the null is not trivially 0)
    x0 = hyd.null_spool(P_C0, hp)
    assert hyd.valve_flow(x0 + 1e-7, P_C0, hp) > 0.0 > hyd.valve_flow(x0 - 1e-7, P_C0, hp)
    # a critically lapped valve has its null at 0 for any pressure
    hp0 = hyd.pack_hydraulics(platform.replace(valve__underlap_m=0.0))
    assert hyd.null_spool(P_C0, hp0) == 0.0
    assert hyd.valve_flow(0.0, P_C0, hp0) == 0.0


def test_flow_gain_inside_lap_is_twice_outside(platform, hp):
    """docs/preset.md 4.1: K_q = 1.853 m^2/s outside the lap, 3.785 inside (both lands), +/-2 %.

    The library's ``operating_point`` gains are checked against central differences of
    ``valve_flow`` at the null (inside the lap) and at 0.2 mm (outside), and against the numbers.
    """
    act = platform.actuator
    x_null = hyd.null_spool(P_C0, hp)
    dx = 1e-8
    kq_in = (hyd.valve_flow(x_null + dx, P_C0, hp) - hyd.valve_flow(x_null - dx, P_C0, hp)) / (
        2 * dx)
    x_out = 0.2e-3
    kq_out = (hyd.valve_flow(x_out + dx, P_C0, hp) - hyd.valve_flow(x_out - dx, P_C0, hp)) / (
        2 * dx)
    assert kq_out == pytest.approx(1.853, rel=0.02)
    assert kq_in == pytest.approx(3.785, rel=0.02)
    assert 1.9 < kq_in / kq_out < 2.1
    op = hyd.operating_point(platform, P_C0)
    assert op.x_v == pytest.approx(x_null, rel=1e-12)
    assert op.k_q == pytest.approx(kq_in, rel=1e-6)
    assert op.k_q_outside_lap == pytest.approx(kq_out, rel=1e-6)
    # same as the turbulent land gain written from the raw fields (p_cr << P_s - P_c0)
    assert op.k_q_outside_lap == pytest.approx(
        _turbulent(act, 1.0, act.supply_pressure - P_C0), rel=0.005)


def test_flow_pressure_coefficient_at_null(platform, hp):
    """docs/preset.md 4.1: K_c(null) = -dQ/dP_c = 2.75e-12 m^3/(s Pa) (5 %) at P_c0 = 3.591 MPa.

    Also equal to a central difference of ``valve_flow`` in P_c, and positive (flow falls as the
    chamber pressure rises).
    """
    op = hyd.operating_point(platform, P_C0)
    dp = 10.0
    fd = -(hyd.valve_flow(op.x_v, P_C0 + dp, hp) - hyd.valve_flow(op.x_v, P_C0 - dp, hp)) / (
        2 * dp)
    assert op.k_c > 0.0
    assert op.k_c == pytest.approx(fd, rel=1e-5)
    assert op.k_c == pytest.approx(2.75e-12, rel=0.05)


def test_flow_saturates_and_no_load_flows(platform, hp):
    """The spool opening saturates at +/- X_max; full-opening flows are +56.1 / -58.5 L/min.

    docs/preset.md 4.1 computes those "no-load" flows at the loaded null pressure P_c0 = 3.591 MPa
    (lands seeing P_s - P_c0 = 3.30 MPa in and P_c0 = 3.59 MPa out, i.e. the static weight held,
    no extra load), with the opening U + X_max of the one open land; +/- 2 %.
    """
    act = platform.actuator
    xm = act.spool_max
    q_ext = hyd.valve_flow(xm, P_C0, hp)
    q_ret = hyd.valve_flow(-xm, P_C0, hp)
    assert q_ext * M3S_TO_LPM == pytest.approx(56.1, rel=0.02)
    assert q_ret * M3S_TO_LPM == pytest.approx(-58.5, rel=0.02)
    # leg speeds at full opening: 0.82 / 0.86 m/s
    assert q_ext / act.bore_area == pytest.approx(0.82, rel=0.02)
    assert q_ret / act.bore_area == pytest.approx(-0.86, rel=0.02)
    for k in (1.0001, 1.5, 10.0):
        assert hyd.valve_flow(k * xm, P_C0, hp) == q_ext
        assert hyd.valve_flow(-k * xm, P_C0, hp) == q_ret
    # below saturation the flow still grows with the opening
    assert hyd.valve_flow(0.9 * xm, P_C0, hp) < q_ext
    assert hyd.valve_flow(-0.9 * xm, P_C0, hp) > q_ret


# --------------------------------------------------------------------------- static pressure

@pytest.mark.parametrize('legs', ['none', 'paper', 'exact'])
def test_holding_pressures_balance_the_platform_at_rest(platform, legs):
    """``A P_c - a P_s`` along the legs holds the platform: ``J^T f = h`` (the rest bias, gravity)
    at home and at a tilted pose; a payload m adds ``m g / (6 cos alpha)`` of tension per leg.
    """
    from stewart_platform import dynamics as dyn
    from stewart_platform.kinematics import mean_leg_cosine
    act, geo = platform.actuator, platform.geometry
    for pose in (geo.home_pose, geo.home_pose + np.array([0.02, -0.01, 0.03, 0.05, -0.04, 0.1])):
        p_c = hyd.holding_pressures(platform, pose, legs=legs)
        assert p_c.shape == (6,)
        _, bias, jac = dyn.mass_matrix_and_bias(platform, pose, np.zeros(6), legs=legs)
        force = act.bore_area * p_c - act.annulus_area * act.supply_pressure
        np.testing.assert_allclose(jac.T @ force, bias, rtol=1e-9, atol=1e-6 * np.abs(bias).max())
    p0 = hyd.home_pressure(platform, legs=legs)
    assert isinstance(p0, float)
    assert p0 == pytest.approx(np.mean(hyd.holding_pressures(platform, legs=legs)), rel=1e-15)
    drop = p0 - hyd.home_pressure(platform, legs=legs, payload_mass=80.0)
    assert drop == pytest.approx(80.0 * platform.gravity / (6.0 * mean_leg_cosine(geo))
                                 / act.bore_area, rel=1e-9)
    if legs == 'none':
        assert p0 == pytest.approx(P_C0, rel=5e-4)         # docs/preset.md 4.1


# --------------------------------------------------------------------------- linear model

@pytest.mark.parametrize('mass, omega_h, xi_h', [(38.1, 246.9, 0.106), (57.0, 201.9, 0.087)])
def test_leg_linear_model_numbers(platform, mass, omega_h, xi_h):
    """docs/preset.md 4.2: omega_h, xi_h at the heave-equivalent mass (nominal, 80 kg rider), 1 %.

    Also omega_h = sqrt(k_h / M) with k_h = beta A^2 / V_0 and V_0 = A (l_home - L) written from
    the preset here.
    """
    model = hyd.leg_linear_model(platform, mass)
    assert model.omega_h == pytest.approx(omega_h, rel=0.01)
    assert model.xi_h == pytest.approx(xi_h, rel=0.01)
    act, geo = platform.actuator, platform.geometry
    big_l = geo.l_min - act.dead_volume / act.bore_area
    v0 = act.bore_area * (0.5 * (geo.l_min + geo.l_max) - big_l)
    assert model.volume == pytest.approx(v0, rel=1e-12)
    k_h = act.bulk_modulus * act.bore_area ** 2 / v0
    assert model.omega_h == pytest.approx(math.sqrt(k_h / mass), rel=1e-12)


def test_oil_volume_and_stiffness(platform, hp):
    """``V_0 = A (l - L)`` with the zero-volume length ``L`` (the plant's chamber volume inside
    the stroke), mid-stroke by default; ``k_h = beta A^2 / V_0``, the force per metre of a
    sealed column (``dF = A dP = A beta A dl / V_0``).
    """
    act, geo = platform.actuator, platform.geometry
    big_l = act.zero_volume_length(geo.l_min)
    for length in (geo.l_min, 1.1, geo.l_max):
        vol = hyd.oil_volume(platform, length)
        assert vol == pytest.approx(act.bore_area * (length - big_l), rel=1e-12)
        assert vol == pytest.approx(hyd.chamber_volume(length, hp), rel=1e-12)
        dp = act.bulk_modulus * act.bore_area * 1e-6 / vol              # 1 um of compression
        assert hyd.oil_stiffness(platform, length) == pytest.approx(act.bore_area * dp / 1e-6,
                                                                    rel=1e-12)
    assert hyd.oil_volume(platform) == hyd.oil_volume(platform, 0.5 * (geo.l_min + geo.l_max))
    assert hyd.leg_linear_model(platform, 38.1, length=1.1).volume == hyd.oil_volume(platform,
                                                                                    1.1)


def _ss_freqresp(ss, w, out=0, inp=0):
    """``C (jw I - A)^-1 B + D`` of a scipy StateSpace, one output/input, at frequencies w."""
    a, b, c, d = ss.A, ss.B, ss.C, ss.D
    n = a.shape[0]
    return np.array([c[out] @ np.linalg.solve(1j * wk * np.eye(n) - a, b[:, inp]) + d[out, inp]
                     for wk in w])


def _tf_at(tf, w):
    s = 1j * np.asarray(w)
    return np.polyval(tf.num, s) / np.polyval(tf.den, s)


def test_state_space_matches_transfer_functions(platform):
    """Without K_c the 5th-order state space equals eq. 30 x eq. 31 (spool_tf x length_per_spool).

    Compared at frequencies from 0.3 to 200 Hz: command -> length against the product and against
    ``length_tf``; command -> spool against ``spool_tf``; force -> length against
    ``compliance_tf``. With K_c the response differs (so the comparison can fail).
    """
    model = hyd.leg_linear_model(platform, 38.1)
    ss = model.state_space(include_kc=False)
    w = 2 * np.pi * np.array([0.3, 3.0, 20.0, 39.0, 70.0, 200.0])
    g_ss = _ss_freqresp(ss, w, 0, 0)
    g_prod = _tf_at(model.spool_tf(), w) * _tf_at(model.length_per_spool_tf(), w)
    np.testing.assert_allclose(g_ss, g_prod, rtol=1e-9)
    np.testing.assert_allclose(_tf_at(model.length_tf(), w), g_prod, rtol=1e-9)
    np.testing.assert_allclose(_ss_freqresp(ss, w, 1, 0), _tf_at(model.spool_tf(), w), rtol=1e-9)
    np.testing.assert_allclose(_ss_freqresp(ss, w, 0, 1), _tf_at(model.compliance_tf(), w),
                               rtol=1e-9)
    # the spool DC gain is X_max per unit command; the length is an integrator K_q X_max / A
    assert _tf_at(model.spool_tf(), [0.0])[0].real == pytest.approx(model.spool_max)
    w_low = 1e-3
    assert abs(g_ss[0]) > 0.0
    assert (1j * w_low * _ss_freqresp(ss, [w_low])[0]).real == pytest.approx(
        model.k_q * model.spool_max / model.area, rel=1e-6)
    g_kc = _ss_freqresp(model.state_space(include_kc=True), w, 0, 0)
    assert np.max(np.abs(g_kc / g_prod - 1.0)) > 1e-6


@pytest.mark.parametrize('kc_scale', [0.0, 1.0, 30.0])
def test_leaky_cylinder_is_the_state_space_with_kc(platform, kc_scale):
    """``leaky_cylinder``'s ``G / (s (s^2/w^2 + 2 xi s/w + 1))`` equals spool -> length of the
    state space with K_c (its (l, l_dot, P_c) block driven by X_v); K_c = 0 is eq. 31.
    """
    base = hyd.leg_linear_model(platform, 39.6)
    from dataclasses import replace
    model = replace(base, k_c=kc_scale * base.k_c)
    gain, omega, xi = model.leaky_cylinder()
    ss = model.state_space(include_kc=True)
    a3, b3 = ss.A[:3, :3], ss.A[:3, 3]
    w = 2 * np.pi * np.array([0.3, 3.0, 20.0, 39.0, 70.0, 200.0])
    s = 1j * w
    h_ss = np.array([np.linalg.solve(sk * np.eye(3) - a3, b3)[0] for sk in s])
    h = gain / (s * (s * s / omega ** 2 + 2.0 * xi * s / omega + 1.0))
    np.testing.assert_allclose(h, h_ss, rtol=1e-9)
    if kc_scale == 0.0:
        assert (gain, omega, xi) == pytest.approx((model.k_q / model.area, model.omega_h,
                                                   model.xi_h), rel=1e-12)
    # the arguments override the model's coefficients
    assert model.leaky_cylinder(k_c=0.0, k_q=2.0 * model.k_q) == pytest.approx(
        (2.0 * model.k_q / model.area, model.omega_h, model.xi_h), rel=1e-12)


def test_volume_tf_dc_gain(platform):
    """Eq. 36: an injected oil volume V_u moves the leg by V_u / A at DC when p_s_annulus = 0."""
    model = hyd.leg_linear_model(platform, 38.1)
    tf = model.volume_tf(p_s_annulus=0.0)
    assert _tf_at(tf, [0.0])[0].real == pytest.approx(1.0 / platform.actuator.bore_area,
                                                      rel=1e-12)
    # its poles are the hydraulic resonance
    poles = np.roots(tf.den)
    assert np.abs(poles) == pytest.approx([model.omega_h] * 2, rel=1e-9)
    act = platform.actuator
    f_a = act.annulus_area * act.supply_pressure
    assert _tf_at(model.volume_tf(p_s_annulus=f_a), [0.0])[0].real < 1.0 / act.bore_area


def test_leg_linear_model_rejects_bad_mass(platform):
    """A non-positive or non-finite load mass is an InputError."""
    for mass in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(InputError):
            hyd.leg_linear_model(platform, mass)


# --------------------------------------------------------------------------- bad parameters

@pytest.mark.parametrize('field, value', [
    ('fluid.bulk_modulus_pa', 0.0),
    ('fluid.bulk_modulus_pa', -7e8),
    ('actuator.dead_volume_m3', 0.0),
    ('actuator.dead_volume_m3', -1e-5),
    ('actuator.bore_diameter_m', 0.0),
    ('actuator.bore_diameter_m', -0.01),
    ('actuator.rod_diameter_m', 0.0),
    ('valve.underlap_m', -1e-6),
])
def test_bad_actuator_parameters_rejected(platform, field, value):
    """Non-positive beta, V_dead, bore or rod (areas), negative underlap: PresetError.

    The message names the field, the value and the schema's allowed range.
    """
    with pytest.raises(PresetError) as info:
        platform.replace(**{field.replace('.', '__'): value})
    err = info.value
    allowed = FIELDS_BY_NAME[field].allowed()
    assert err.field == field
    assert err.allowed == allowed
    assert field in str(err) and allowed in str(err)
    # the same through platform_from_values
    values = dict(platform.values)
    values[field] = value
    with pytest.raises(PresetError) as info:
        platform_from_values(values)
    assert info.value.field == field


@pytest.mark.parametrize('rod', [0.0381, 0.05])
def test_rod_not_smaller_than_bore_rejected(platform, rod):
    """Rod >= bore (annulus not smaller than the bore, no blind-end area left): PresetError.

    It names ``actuator.rod_diameter_m`` and its allowed range ``(0, bore)``.
    """
    bore = platform.actuator.bore_diameter
    with pytest.raises(PresetError) as info:
        platform.replace(actuator__rod_diameter_m=rod)
    err = info.value
    assert err.field == 'actuator.rod_diameter_m'
    assert 'actuator.rod_diameter_m' in str(err) and 'actuator.bore_diameter_m' in str(err)
    assert err.allowed == f'(0, {bore:g}) m'
    assert f'{bore!r}' in str(err)
    # just below the bore is accepted
    assert platform.replace(actuator__rod_diameter_m=0.99 * bore).actuator.annulus_area > 0.0
