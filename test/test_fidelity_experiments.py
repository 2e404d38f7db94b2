# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The fidelity experiments (:mod:`stewart_sim.experiments.fidelity`) against closed forms.

* sensor-offset: the static error per MPa of pressure offset is ``(l_d - L) / beta`` (0.491 mm
  for the default preset, the audit's 0.49); a length offset is a length error of its size;
* air-content: the linearised full plant's heave mode follows the hand method with
  ``beta_eff(P_c0)`` and falls with the air;
* supply: the leg force drop is ``a dP`` of the measured sag, the accumulator cuts the sag, and
  the claims rows of all four experiments keep the demo's contract.
"""

import numpy as np
import pytest

from stewart_platform.preset import load_preset
from stewart_sim.experiments import claims, fidelity
from stewart_sim.experiments.registry import EXPERIMENTS

pytestmark = pytest.mark.model


@pytest.fixture(scope='module')
def platform():
    return load_preset()


def test_registered(platform):
    for name in ('supply', 'friction', 'air-content', 'sensor-offset'):
        assert EXPERIMENTS[name].report_section is not None


def test_sensor_offset_static_error(platform, tmp_path):
    s = fidelity.run_sensor_offset(platform, tmp_path)
    act, geo = platform.actuator, platform.geometry
    closed = (1.25 - (geo.l_min - act.dead_volume / act.bore_area)) / act.bulk_modulus * 1e9
    assert s['closed_form_mm_per_mpa'] == pytest.approx(closed, rel=2e-3)
    assert s['slope_mm_per_mpa'] == pytest.approx(closed, rel=0.02)
    np.testing.assert_allclose(s['length_offset_0_1mm_error_mm'], -0.1, atol=2e-3)
    assert (tmp_path / 'sensor_offset.png').stat().st_size > 10_000
    row, = claims.claims_table({'sensor-offset': s})
    assert row['holds'] is True and row['why'] is None


def test_air_lowers_the_heave_mode(platform, tmp_path):
    s = fidelity.run_air(platform, tmp_path)
    hz = [r['heave_hz_full_plant'] for r in s['rows']]
    assert all(a > b for a, b in zip(hz, hz[1:]))
    for r in s['rows']:
        assert r['heave_hz_full_plant'] == pytest.approx(r['heave_hz_hand_method'], rel=0.01)
    # the modulus ratio sets the frequency ratio (oil spring: f ~ sqrt(beta)); the hand method
    # takes beta_eff at the eq. 14 pressure, the row at the exact-legs one (0.1 MPa apart)
    r0, r2 = s['rows'][0], s['rows'][-1]
    assert r2['heave_hz_hand_method'] / r0['heave_hz_hand_method'] == pytest.approx(
        np.sqrt(r2['beta_eff_pa'] / r0['beta_eff_pa']), rel=5e-3)


def test_supply_sag_and_coupling(platform, tmp_path):
    s = fidelity.run_supply(platform, tmp_path)
    h = s['heave']
    a = platform.actuator.annulus_area
    for case in h.values():
        assert case['force_drop_n'] == pytest.approx(
            a * (case['p_v_rest_pa'] - case['p_v_min_pa']), rel=1e-9)
    assert h['constant P_s']['sag_pct'] == 0.0
    assert 0.0 < h['shared, 1 L accumulator']['sag_pct'] < h['shared, no accumulator']['sag_pct']
    assert s['force_per_pct_sag_n'] == pytest.approx(43.7, abs=0.05)      # the number
    assert s['coupling']['constant P_s']['sag_pa'] == 0.0
    assert s['coupling_through_supply_mm'] > 0.0
    for row in claims.EXTRACTORS['supply'](s):
        assert row['holds'] is None and row['paper'].startswith('not studied')


def test_failing_rows_say_why():
    """A row whose claim fails carries one sentence of why (its own, or the fallback), shown in
    the markdown; a row that holds, or one beyond the paper, carries none.
    """
    sensor = {'closed_form_mm_per_mpa': 0.491, 'slope_mm_per_mpa': 0.6, 'slope_within_5pct': False}
    row, = claims.claims_table({'sensor-offset': sensor})
    assert row['holds'] is False and row['why'] == claims.UNEXPLAINED
    assert row['why'] in claims.markdown([row])
    sensor.update(slope_mm_per_mpa=0.49, slope_within_5pct=True)
    row, = claims.claims_table({'sensor-offset': sensor})
    assert row['holds'] is True and row['why'] is None
    assert all(isinstance(v, str) and v and '.' not in v[-1:] for v in claims.WHY.values())
