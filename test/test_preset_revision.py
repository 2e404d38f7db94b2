# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The revised default preset (issue 12; docs/preset.md section 7) against its derivation.

* the valve's null region, lap plus laminar leakage, gives the datasheet-typical null leakage
  (0.6 L/min) and pressure gain (50 % of P_s per 1 % of X_max), and ``null_region_for`` finds
  the preset's U and C_l from them;
* the describing-function flow gain: closed forms for a critically lapped valve (the mean of the
  two lands' gains) and inside the lap (both lands);
* the leg mass split from the rod's and piston's steel and the chosen eye;
* V_u (eq. 20/24): the modulus of the linear models is ``beta - P_c``, 0.26 % on the heave mode.
"""

import math

import pytest
from first_reconstruction import first_reconstruction

from stewart_control import analysis
from stewart_platform import hydraulics as hyd
from stewart_platform.preset import load_preset
from stewart_sim import linearize as lin

pytestmark = pytest.mark.model

LEAKAGE = 0.6 / 60000.0            # m^3/s: 0.6 L/min
PRESSURE_GAIN_PCT = 50.0


@pytest.fixture(scope='module')
def platform():
    return load_preset()


def test_null_region_gives_the_datasheet_numbers(platform):
    null = hyd.null_characteristics(platform)
    assert null.leakage == pytest.approx(LEAKAGE, rel=1e-3)
    assert null.pressure_gain_pct == pytest.approx(PRESSURE_GAIN_PCT, rel=1e-3)
    # K_c of the lap's two orifices plus 2 C_l; the gain doubles inside the lap only
    act = platform.actuator
    assert null.k_c > 2.0 * act.leakage_conductance
    assert null.k_q / analysis.flow_gain(platform) == pytest.approx(2.04, abs=0.01)


def test_null_region_for_finds_the_preset_values(platform):
    u, c_l = hyd.null_region_for(first_reconstruction(), LEAKAGE, PRESSURE_GAIN_PCT)
    assert u == pytest.approx(platform.actuator.underlap, rel=2e-3)
    assert c_l == pytest.approx(platform.actuator.leakage_conductance, rel=2e-3)
    with pytest.raises(Exception, match='no underlap'):
        hyd.null_region_for(platform, LEAKAGE, 20.0)       # too low for this leakage


def test_effective_flow_gain_closed_forms(platform):
    zero = platform.replace(valve__underlap_m=0.0, valve__leakage_conductance_m3pspa=0.0)
    hp = hyd.pack_hydraulics(zero)
    p_c = analysis.static_pressure(zero)
    k1 = hp[hyd.H_KOR] * hyd.orifice(zero.actuator.supply_pressure - p_c, 2e5)
    k2 = hp[hyd.H_KOR] * hyd.orifice(p_c, 2e5)
    assert analysis.effective_flow_gain(zero, 5e-5) == pytest.approx(0.5 * (k1 + k2), rel=1e-9)
    lapped = platform.replace(valve__underlap_m=5e-6)
    inside = hyd.operating_point(lapped, p_c).k_q
    assert analysis.effective_flow_gain(lapped, 1e-6) == pytest.approx(inside, rel=1e-9)
    # the revised null: within 6 % of the outside-lap gain from 20 um of spool up
    ratio = analysis.effective_flow_gain(platform, 2e-5) / analysis.flow_gain(platform)
    assert 1.0 < ratio < 1.06


def test_leg_mass_split_from_the_geometry(platform):
    rho, d, bore = 7850.0, platform.actuator.rod_diameter, platform.actuator.bore_diameter
    rod = rho * math.pi / 4 * d ** 2 * 0.75
    piston = rho * math.pi / 4 * (bore ** 2 - d ** 2) * 0.03
    legs = platform.legs
    assert legs.m_l == pytest.approx(rod + piston + 0.30, abs=5e-4)
    assert legs.m_u + legs.m_l == pytest.approx(15.0, abs=1e-9)
    com = (rod * 0.375 + piston * 0.735 + 0.30 * 0.02) / (rod + piston + 0.30)
    assert legs.l_l == pytest.approx(com, abs=1e-4)
    assert legs.i_u == pytest.approx(legs.m_u * 0.75 ** 2 / 12, abs=5e-4)


def test_uncompressed_volume_on_the_heave_mode(platform):
    act = platform.actuator
    assert act.uncompressed_volume
    p_c0 = hyd.home_pressure(platform, legs='none')
    assert hyd.effective_bulk_modulus(platform) == pytest.approx(act.bulk_modulus - p_c0)
    off = platform.replace(fluid__uncompressed_volume=False)
    f_on = [m for m in lin.oil_spring_modes(platform) if m.motion == 'z'][0].frequency_hz
    f_off = [m for m in lin.oil_spring_modes(off) if m.motion == 'z'][0].frequency_hz
    assert f_on / f_off - 1.0 == pytest.approx(-0.0026, abs=1e-4)
