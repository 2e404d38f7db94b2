# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The plant's fidelity parts (issue 12), each against a closed form or an independent reference.

* off: the plant with every part off reproduces literal results of the code before the parts
  (the preset of that time, ``test/fixtures/presets/ubc_1997_before_issue12.yaml``);
* valve: laminar leakage (null flow, K_c, blocked-port pressure gain), spool slew limit (the
  slew rate), flow saturation (the leg speed ``Q_max / A``);
* oil column: line volume, entrained air, pressure-dependent oil and the paper's V_u, each on the
  ringing frequency of a shut single leg, ``A sqrt(beta_eff / (V M))``; the air law against a
  numerical derivative of the gas-plus-oil volume;
* joint friction: its power against ``omega . tau`` summed joint by joint;
* supply: the accumulator's polytropic law against a volume balance, the compensator, the relief
  and the line resistance against their steady states, the platform at rest on the supply;
* sensors and converters: LSB, rounding and clipping, noise statistics and seeding, offsets on
  the plant's measurement, the spool command's D/A codes.
"""

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from stewart_platform import hydraulics as hyd
from stewart_platform import sensors
from stewart_platform.dynamics import static_leg_forces
from stewart_platform.preset import load_preset
from stewart_platform.rotations import rotation_matrix
from stewart_sim.plant import SL_SUPPLY, Plant
from stewart_sim.single_leg import SingleLegPlant

pytestmark = pytest.mark.model

BEFORE = Path(__file__).parent / 'fixtures' / 'presets' / 'ubc_1997_before_issue12.yaml'


@pytest.fixture(scope='module')
def before():
    return load_preset(BEFORE)


def _noise(n, seed, rms):
    rng = np.random.default_rng(seed)
    out = rng.standard_normal((n, 6)) * rms
    for k in range(1, n):
        out[k] = 0.9 * out[k - 1] + 0.1 * out[k]
    return out


def test_parts_off_reproduce_the_plant_before_them(before):
    """Literal values computed by the code before issue 12 (1500 ms of filtered noise on the
    valves from home); the parts' defaults must leave every bit in place.
    """
    plant = Plant(before, legs='exact')
    assert plant.state_size == 31 and plant.sensors is None and plant.dac_bits == 0
    x0, u0 = plant.equilibrium()
    x = plant.simulate(x0, u0 + _noise(1500, 1, 0.05))[-1]
    ref = [1.3245486095568538e-03, 6.6513924340345617e-03, -1.0494371101057562e+00,
           3.8934014282550383e+06, 3.0765348931016559e+06, 2.5695137672783589e-06]
    np.testing.assert_allclose(x[[0, 1, 2, 13, 14, 19]], ref, rtol=1e-12, atol=0.0)


# -- valve --------------------------------------------------------------------------------------
def test_leakage_null_flow_kc_and_pressure_gain(before):
    """Laminar leakage ``C_l dp`` per land: zero net flow at the null spool, ``K_c`` gains
    ``2 C_l``, the supply land carries the null leakage, and a critically lapped valve's
    blocked-port pressure gain is ``K_q / K_c = C_d w sqrt(2 (P_s - P_c) / rho) / (2 C_l)``.
    """
    c_l = 2e-12
    leaky = before.replace(valve__leakage_conductance_m3pspa=c_l)
    hp, hp0 = hyd.pack_hydraulics(leaky), hyd.pack_hydraulics(before)
    p_c = 3.2e6
    x0 = hyd.null_spool(p_c, hp)
    assert abs(hyd.valve_flow(x0, p_c, hp)) < 1e-18
    kc = hyd.operating_point(leaky, p_c).k_c
    assert kc == pytest.approx(hyd.operating_point(before, p_c, x0).k_c + 2.0 * c_l, rel=1e-12)
    dp = 10.0
    fd = -(hyd.valve_flow(x0, p_c + dp, hp) - hyd.valve_flow(x0, p_c - dp, hp)) / (2 * dp)
    assert fd == pytest.approx(kc, rel=1e-6)
    land = hyd.supply_land_flow(x0, p_c, before.actuator.supply_pressure, hp)
    ps = before.actuator.supply_pressure
    open_flow = hp0[hyd.H_KOR] * (before.actuator.underlap + x0) * hyd.orifice(ps - p_c, 2e5)
    assert land == pytest.approx(open_flow + c_l * (ps - p_c), rel=1e-12)
    # critically lapped: the blocked-port pressure gain
    zl = leaky.replace(valve__underlap_m=0.0)
    hz = hyd.pack_hydraulics(zl)
    pc0 = ps / 2.0
    assert hyd.null_spool(pc0, hz) == pytest.approx(0.0, abs=1e-15)
    dx = 1e-9
    pc1 = brentq(lambda pc: hyd.valve_flow(dx, pc, hz), pc0, ps)
    gain = hz[hyd.H_KOR] * hyd.orifice(ps - pc0, 2e5) / (2.0 * c_l)
    assert (pc1 - pc0) / dx == pytest.approx(gain, rel=1e-3)


def test_spool_slew_limit_gives_the_slew_rate(before):
    """A full step with ``v_max``: the spool travels at exactly ``v_max`` once the valve's own
    transient (``1 / (2 xi_e w_e)``) is over; without the limit eq. 30 is far faster.
    """
    v_max = 0.02
    leg = SingleLegPlant(before.replace(valve__max_spool_velocity_mps=v_max))
    s, _ = leg.equilibrium()
    speeds = []
    for _ in range(20):
        leg.step_zoh(s, np.array([1.0]))
        speeds.append(s[4])
    assert s[3] < 0.4e-3                                    # still slewing towards 0.5 mm
    assert speeds[-1] == pytest.approx(v_max, rel=1e-4)     # 12 time constants in
    assert max(speeds) <= v_max * (1.0 + 1e-6)
    free = SingleLegPlant(before)
    s, _ = free.equilibrium()
    free.step_zoh(s, np.array([1.0]))
    assert s[4] > 3 * v_max


def test_flow_saturation_limits_the_leg_speed(before):
    """With ``Q_max`` below the open valve's flow a fully open leg extends at ``Q_max / A``."""
    q_max = 3e-4
    pf = before.replace(valve__max_flow_m3ps=q_max)
    leg = SingleLegPlant(pf, mass=40.0)
    s, _ = leg.equilibrium(length=1.0)
    for _ in range(100):
        leg.step_zoh(s, np.array([1.0]))
    l0, p0 = s[0], s[2]
    for _ in range(100):
        leg.step_zoh(s, np.array([1.0]))
        assert hyd.valve_flow(s[3], s[2], leg.hp) == q_max
    act = pf.actuator
    vol = act.bore_area * (0.5 * (l0 + s[0]) - pf.geometry.l_min) + act.dead_volume
    # flow balance over the 100 ms: Q_max T = A (l1 - l0) + V / beta (P1 - P0)
    expected = (q_max * 0.1 - vol / act.bulk_modulus * (s[2] - p0)) / act.bore_area
    assert s[0] - l0 == pytest.approx(expected, rel=5e-4)
    assert (s[0] - l0) / 0.1 == pytest.approx(q_max / act.bore_area, rel=5e-3)


# -- the oil column ----------------------------------------------------------------------------
def _air_reference(p, beta, alpha, n, p_a):
    """beta_eff = -V dp/dV of oil (V_o (1 - p / beta)) plus air (polytropic), by differences."""
    def volume(pp):
        return (1.0 - alpha) * (1.0 - pp / beta) + alpha * (p_a / (pp + p_a)) ** (1.0 / n)
    dp = 1.0
    return -volume(p) * 2 * dp / (volume(p + dp) - volume(p - dp))


@pytest.mark.parametrize('alpha', [0.001, 0.01, 0.05])
@pytest.mark.parametrize('p', [0.5e6, 3.6e6, 6.9e6])
def test_air_bulk_modulus_against_the_volume_law(before, alpha, p):
    pf = before.replace(fluid__air_fraction=alpha, fluid__bulk_modulus_pa=1.5e9)
    got = hyd.bulk_modulus(p, hyd.pack_hydraulics(pf))
    assert got == pytest.approx(_air_reference(p, 1.5e9, alpha, 1.4, 101325.0), rel=6e-3)


def _ringing_hz(pf, mass=40.0):
    """Free oscillation of a shut, critically lapped, undamped single leg: frequency [Hz] from
    the zero crossings of the velocity over 0.4 s.
    """
    shut = pf.replace(valve__underlap_m=0.0, actuator__viscous_friction_nspm=0.0)
    leg = SingleLegPlant(shut, mass=mass, control_period_s=1e-4)
    s, u = leg.equilibrium()
    s[1] = 1e-4                                     # 0.1 mm/s: a 0.4 um oscillation
    v = []
    for _ in range(4000):
        leg.step_zoh(s, u)
        v.append(s[1])
    v = np.array(v)
    idx = np.flatnonzero((v[:-1] > 0) & (v[1:] <= 0))
    frac = v[idx] / (v[idx] - v[idx + 1])
    t = (idx + frac) * 1e-4
    return (len(t) - 1) / (t[-1] - t[0]), float(s[2])


@pytest.mark.parametrize('override', [
    {}, {'fluid__line_volume_m3': 4e-4}, {'fluid__air_fraction': 0.004},
    {'fluid__bulk_modulus_pressure_coefficient': 8.0}, {'fluid__uncompressed_volume': True}])
def test_oil_column_parts_set_the_ringing_frequency(before, override):
    """``omega = A sqrt(beta_eff / (V M))`` with ``V = A (l - l_min) + V_dead + V_line`` and
    ``beta_eff`` written out here: air and oil law at ``P_c``, ``beta - P_c`` for V_u.
    """
    pf = before.replace(**override)
    act, geo = pf.actuator, pf.geometry
    f, p_c = _ringing_hz(pf)
    vol = act.bore_area * 0.5 * (geo.l_max - geo.l_min) + act.dead_volume + act.line_volume
    beta = act.bulk_modulus + act.bulk_modulus_slope * p_c
    if act.air_fraction:
        pa = act.atmospheric_pressure
        r = act.air_fraction / (1 - act.air_fraction) * (pa / (p_c + pa)) ** (1 / 1.4)
        beta = (1 + r) / (1 / beta + r / (1.4 * (p_c + pa)))
    if act.uncompressed_volume:
        beta -= p_c
    expected = act.bore_area * np.sqrt(beta / (vol * 40.0)) / (2 * np.pi)
    assert f == pytest.approx(expected, rel=2e-3)
    assert hyd.oil_stiffness(pf, p_c=p_c) == pytest.approx(beta * act.bore_area ** 2 / vol,
                                                           rel=1e-9)


# -- friction ----------------------------------------------------------------------------------
def test_joint_friction_power_is_the_sum_over_joints(before):
    """``nu . Q = sum_i omega_i . tau_b,i + P_i (omega_i - omega) . tau_p,i <= 0``, the leg
    rates computed here from the leg vectors (eq. 1, 4) by differences along the twist.
    """
    pf = before.replace(actuator__joint_viscous_friction_nmsprad=3.0,
                        actuator__joint_coulomb_friction_nm=2.0)
    hp = hyd.pack_hydraulics(pf)
    geo = pf.geometry
    rng = np.random.default_rng(3)
    rot = np.ascontiguousarray(rotation_matrix(np.array([0.02, -0.03, 0.05])))
    d = geo.home_pose[:3] + np.array([0.01, -0.02, 0.03])
    b, p = np.ascontiguousarray(geo.b_b_i), np.ascontiguousarray(geo.p_p_i)

    def unit_legs(dd, rr):
        a = (rr @ p.T).T + dd - b
        return a / np.linalg.norm(a, axis=1)[:, None]

    def torque(w):
        return -(3.0 + 2.0 / np.sqrt(w @ w + 0.01 ** 2)) * w

    for _ in range(5):
        nu = rng.standard_normal(6) * np.array([0.2, 0.2, 0.2, 0.5, 0.5, 0.5])
        out, tau = np.empty(6), np.empty(3)
        hyd.joint_friction_wrench(b, p, d, rot, nu, hp, out, tau)
        h = 1e-7
        w = nu[3:]
        wx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
        n1 = unit_legs(d + h * nu[:3], rot + h * wx @ rot)
        n0 = unit_legs(d - h * nu[:3], rot - h * wx @ rot)
        n = unit_legs(d, rot)
        power = 0.0
        for i in range(6):
            om = np.cross(n[i], (n1[i] - n0[i]) / (2 * h))
            rel = om - w
            rel = rel - (rel @ n[i]) * n[i]
            power += om @ torque(om) + rel @ torque(rel)
        assert nu @ out == pytest.approx(power, rel=1e-6)
        assert nu @ out < 0.0


def test_seal_friction_coulomb_and_stribeck(before):
    """``B v + F_c tanh(v / v_t) (1 + (r - 1) exp(-(v / v_s)^2))``: ``F_c`` beyond ``v_s``,
    the breakaway ``r F_c`` just above ``v_t``.
    """
    pf = before.replace(actuator__coulomb_friction_n=150.0, actuator__stribeck_ratio=1.5,
                        actuator__stribeck_velocity_mps=0.01,
                        actuator__friction_smoothing_velocity_mps=1e-4)
    hp = hyd.pack_hydraulics(pf)
    b = pf.actuator.viscous_friction
    assert hyd.friction_force(0.2, hp) == pytest.approx(150.0 + b * 0.2, rel=1e-9)
    assert hyd.friction_force(-0.2, hp) == pytest.approx(-150.0 - b * 0.2, rel=1e-9)
    v = np.linspace(1e-4, 0.05, 2000)
    dry = np.array([hyd.friction_force(x, hp) for x in v]) - b * v
    assert dry.max() == pytest.approx(1.5 * 150.0, rel=0.02)      # breakaway near v_t
    assert dry[-1] == pytest.approx(150.0, rel=1e-3)


# -- supply ------------------------------------------------------------------------------------
SUPPLY = dict(supply__dynamic=True, supply__accumulator_volume_m3=1e-3,
              supply__accumulator_precharge_pa=4.5e6)


def _integrate_supply(hp, p0, draw, seconds, h=1e-5):
    """RK4 of the supply's state alone (the legs replaced by a constant ``draw``)."""
    p = p0
    for _ in range(int(round(seconds / h))):
        k1 = hyd.supply_rate(p, draw, hp)
        k2 = hyd.supply_rate(p + 0.5 * h * k1, draw, hp)
        k3 = hyd.supply_rate(p + 0.5 * h * k2, draw, hp)
        k4 = hyd.supply_rate(p + h * k3, draw, hp)
        p += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return p


def test_accumulator_follows_the_polytropic_law(before):
    """A pump of 1e-12 m^3/s (none), a constant draw for 0.4 s: the volume drawn equals the gas
    expansion ``V_0 ((p_0/p_1)^(1/n) - (p_0/p_2)^(1/n))`` plus the manifold's oil
    decompression ``V_m / beta (p_1 - p_2)``.
    """
    pf = before.replace(supply__pump_max_flow_m3ps=1e-12, **SUPPLY)
    hp = hyd.pack_hydraulics(pf)
    sup = pf.supply
    q, seconds, p0 = 1e-4, 0.4, 6.5e6
    p_v = _integrate_supply(hp, p0, q, seconds)
    pa, n, beta = 101325.0, 1.4, pf.actuator.bulk_modulus
    pre = sup.accumulator_precharge + pa
    hose = sup.manifold_volume / beta

    def gas(pp):
        return sup.accumulator_volume * (pre / (pp + pa)) ** (1 / n)

    def balance(pp):
        return (gas(pp) - gas(p0)) + hose * (p0 - pp) - q * seconds
    assert p_v == pytest.approx(brentq(balance, 1e6, p0), rel=1e-8)
    assert p_v < 0.97 * p0


def test_compensator_and_line_in_steady_flow(before):
    """A steady draw ``Q < Q_max``: the pump sits on its compensator's line,
    ``p_n = P_s - band Q / Q_max``, and the manifold ``R Q`` below it.
    """
    pf = before.replace(supply__dynamic=True)
    hp = hyd.pack_hydraulics(pf)
    sup = pf.supply
    q = 0.4 * sup.pump_max_flow
    p_v = _integrate_supply(hp, 5e6, q, 0.05)
    p_n = pf.actuator.supply_pressure - sup.compensator_band * q / sup.pump_max_flow
    assert hyd.pump_node_pressure(p_v, hp) == pytest.approx(p_n, rel=1e-9)
    assert p_v == pytest.approx(p_n - sup.line_resistance * q, rel=1e-9)
    # beyond the pump's flow the pump node is a flow source: p_n = p_v + R Q_max
    assert hyd.pump_node_pressure(1e6, hp) == pytest.approx(1e6 + sup.line_resistance
                                                            * sup.pump_max_flow, rel=1e-12)


def test_relief_and_line_take_returned_flow(before):
    """Oil pushed back into the supply (the annuli of extending legs) above the compensator's
    setting: the relief passes it, ``p_n = p_crack + Q / K_r``, ``p_v = p_n + R Q``.
    """
    pf = before.replace(**SUPPLY)
    hp = hyd.pack_hydraulics(pf)
    sup = pf.supply
    q = 2e-4
    p_v = _integrate_supply(hp, sup.relief_pressure, -q, 0.5)
    p_n = sup.relief_pressure + q / sup.relief_conductance
    assert hyd.pump_node_pressure(p_v, hp) == pytest.approx(p_n, rel=1e-6)
    assert p_v == pytest.approx(p_n + sup.line_resistance * q, rel=1e-6)


def test_platform_rests_on_the_compensated_supply(before):
    """At the equilibrium the legs draw their null leakage: the pump node sits on the
    compensator's line ``P_s - band Q / Q_max``, the manifold ``R Q`` lower, every rate ~0, and
    a 100 ms rest moves nothing.
    """
    pf = before.replace(**SUPPLY)
    plant = Plant(pf)
    assert plant.state_size == 32
    x0, u0 = plant.equilibrium()
    hp = plant.params.hp
    p_v = x0[31]
    draw = sum(hyd.supply_land_flow(x0[19 + i], x0[13 + i], p_v, hp) for i in range(6))
    sup = pf.supply
    p_n = hyd.pump_node_pressure(p_v, hp)
    assert p_n == pytest.approx(6.895e6 - sup.compensator_band * draw / sup.pump_max_flow,
                                rel=1e-9)
    assert p_n - p_v == pytest.approx(sup.line_resistance * draw, rel=1e-6)
    forces = static_leg_forces(pf, legs='exact')
    np.testing.assert_allclose(x0[13:19], hyd.static_pressures(pf, forces, p_v), rtol=1e-9)
    assert p_v < pf.actuator.supply_pressure
    xs = plant.simulate(x0, np.tile(u0, (100, 1)))
    assert np.max(np.abs(xs[-1, SL_SUPPLY] - x0[SL_SUPPLY])) < 1.0          # Pa
    assert np.max(np.abs(xs[-1, :3] - x0[:3])) < 1e-8
    # a manifold sag moves every leg's force by a dP (eq. 21 with the annulus on the manifold)
    f0, f1 = np.empty(6), np.empty(6)
    for i in range(6):
        f0[i] = hyd.leg_force_at(x0[13 + i], p_v, 1.25, 0.0, hp)
        f1[i] = hyd.leg_force_at(x0[13 + i], p_v - 1e5, 1.25, 0.0, hp)
    np.testing.assert_allclose(f1 - f0, pf.actuator.annulus_area * 1e5, rtol=1e-9)


# -- sensors and converters --------------------------------------------------------------------
def test_quantise_codes_rounding_and_clipping():
    assert sensors.lsb(12, 10.0, bipolar=True) == 20.0 / 4096
    assert sensors.lsb(16, 2.0) == 2.0 / 65536
    q = sensors.quantise(np.array([-1.0, 0.0, 0.3, 1.0, 2.5]), 4, 2.0)   # LSB 0.125
    np.testing.assert_array_equal(q, [0.0, 0.0, 0.25, 1.0, 15 * 0.125])
    qb = sensors.quantise(np.array([-2.0, -0.07, 0.06, 0.99, 1.2]), 4, 1.0, bipolar=True)
    np.testing.assert_array_equal(qb, [-1.0, -0.125, 0.0, 0.875, 0.875])
    assert sensors.quantise(0.123, 0, 1.0) == 0.123
    with pytest.raises(Exception, match='bits'):
        sensors.lsb(0, 1.0)
    with pytest.raises(Exception, match='full_scale'):
        sensors.lsb(8, -1.0)


def test_channels_noise_is_seeded_and_has_its_std():
    ch = sensors.Channels(6, gain=2.0, offset=np.arange(6.0), noise_std=0.1, rng=42)
    draws = np.array([ch.measure(np.ones(6)) for _ in range(4000)])
    np.testing.assert_allclose(draws.mean(axis=0), 2.0 + np.arange(6.0), atol=0.01)
    np.testing.assert_allclose(draws.std(axis=0), 0.1, rtol=0.06)
    again = sensors.Channels(6, gain=2.0, offset=np.arange(6.0), noise_std=0.1, rng=42)
    np.testing.assert_array_equal(again.measure(np.ones(6)), draws[0])


def test_leg_sensors_are_the_channels_side_by_side(before):
    """:class:`LegSensors` gives what two :class:`Channels` on one generator give."""
    pf = before.replace(sensors__pressure_offset_pa=(1e5,) * 6, sensors__length_noise_m=1e-5,
                        sensors__pressure_noise_pa=3e4, sensors__pressure_bits=12,
                        sensors__length_bits=16, sensors__seed=11)
    legs = sensors.LegSensors(pf.sensors)
    sp = pf.sensors
    rng = np.random.default_rng(11)
    length = sensors.Channels(6, sp.length_gain, sp.length_offset, sp.length_noise,
                              sp.length_bits, sp.length_full_scale, rng)
    pressure = sensors.Channels(6, sp.pressure_gain, sp.pressure_offset, sp.pressure_noise,
                                sp.pressure_bits, sp.pressure_full_scale, rng)
    y = np.column_stack([np.linspace(1.1, 1.4, 6), np.linspace(-0.1, 0.1, 6),
                         np.linspace(2e6, 5e6, 6)])
    for _ in range(3):
        got = legs.measure(y)
        np.testing.assert_array_equal(got[:, 0], length.measure(y[:, 0]))
        np.testing.assert_array_equal(got[:, 2], pressure.measure(y[:, 2]))
        np.testing.assert_array_equal(got[:, 1], y[:, 1])


def test_plant_measures_through_its_sensors(before):
    """Offsets, gains and quantisation on the plant's ``leg_state``; the truth unchanged."""
    off = (1e5, -2e5, 0.0, 0.0, 0.0, 3e5)
    pf = before.replace(sensors__pressure_offset_pa=off, sensors__length_bits=16,
                        sensors__length_full_scale_m=2.0, sensors__length_gain=(1.01,) * 6)
    plant = Plant(pf)
    x0, _ = plant.equilibrium()
    true = plant.true_leg_state(x0)
    y = plant.leg_state(x0)
    np.testing.assert_array_equal(y[:, 2], true[:, 2] + np.array(off))
    step = 2.0 / 65536
    np.testing.assert_allclose(y[:, 0], np.round(1.01 * true[:, 0] / step) * step, rtol=0,
                               atol=1e-15)
    assert np.all(np.abs(y[:, 0] - 1.01 * true[:, 0]) <= step / 2 + 1e-15)


def test_command_quantisation_is_the_dac(before):
    """``valve.quantise_command``: the plant integrates the 12-bit code of the command."""
    q_pf = before.replace(valve__quantise_command=True)
    plant, ref = Plant(q_pf), Plant(before)
    x0, u0 = plant.equilibrium()
    u = u0 + np.array([1e-4, 3e-4, -2e-4, 0.01, 0.3, -0.7])
    xa, xb = x0.copy(), x0.copy()
    plant.step_zoh(xa, u)
    ref.step_zoh(xb, sensors.quantise(u, 12, 1.0, bipolar=True))
    np.testing.assert_array_equal(xa, xb)
    coded = sensors.quantise_command(u, 12)
    assert np.all(np.abs(coded * 2048 - np.round(coded * 2048)) == 0.0)
    assert np.all(np.abs(coded - u) <= 0.5 / 2048)


def test_linearised_supply_mode(before):
    """With the shared supply the linear model has 31 tangent states; the supply's own mode is
    real at ``-g / C``: the line in series with the compensator, ``g = 1 / (R + band / Q_max)``,
    against the accumulator's and the manifold's capacitance at the rest pressure.
    """
    from stewart_sim import linearize as lin
    pf = before.replace(**SUPPLY)
    plant = Plant(pf)
    x0, u0 = plant.equilibrium()
    ss = lin.linearize(plant, x0, u0)
    assert ss.A.shape == (31, 31)
    supply = [m for m in lin.modes(ss) if m.kind == 'supply']
    assert len(supply) == 1
    sup, hp = pf.supply, plant.params.hp
    cap = hyd.accumulator_capacitance(x0[31], hp) + sup.manifold_volume / pf.actuator.bulk_modulus
    g = 1.0 / (sup.line_resistance + sup.compensator_band / sup.pump_max_flow)
    assert supply[0].eigenvalue.real == pytest.approx(-g / cap, rel=0.02)
    assert supply[0].eigenvalue.imag == 0.0


def test_new_fields_are_validated(before):
    """Every new field is checked with its unit and range, and the supply as a whole."""
    from stewart_platform.errors import PresetError
    cases = [({'valve__leakage_conductance_m3pspa': -1e-12}, 'valve.leakage_conductance_m3pspa'),
             ({'fluid__air_fraction': 0.7}, 'fluid.air_fraction'),
             ({'sensors__pressure_bits': 40}, 'sensors.pressure_bits'),
             ({'sensors__length_gain': (1.0,) * 5}, 'sensors.length_gain'),
             ({'supply__dynamic': 'yes'}, 'supply.dynamic'),
             ({'supply__dynamic': True, 'supply__relief_pressure_pa': 6e6},
              'supply.relief_pressure_pa'),
             ({'supply__dynamic': True, 'supply__compensator_band_pa': 7e6},
              'supply.compensator_band_pa')]
    for override, field in cases:
        with pytest.raises(PresetError, match=field.replace('.', r'\.')) as err:
            before.replace(**override)
        assert err.value.field == field
