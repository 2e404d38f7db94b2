# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The bandwidth experiment: small-motion closed-loop frequency response of the nonlinear models.

Paper (section 5): about 9 Hz vertical small-motion bandwidth with pressure feedback and a 140 kg
payload. Stepped sines on reduced frequency grids keep this file fast; the linear analysis
(:mod:`stewart_control.analysis`) is the independent reference.
"""

import json
import math

import numpy as np
import pytest
from first_reconstruction import first_reconstruction

from stewart_control import analysis as an
from stewart_sim.experiments import bandwidth as bw
from stewart_sim.experiments import gain_margin as gm

pytestmark = pytest.mark.model


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


def case(platform, key, **changes):
    c = {c['key']: c for c in bw.case_list(platform)}[key]
    return dict(c, **changes)


def measure(platform, key, freqs, **changes):
    return bw.measure_case(platform, case(platform, key, **changes), dict(bw.DEFAULTS), freqs)


def test_fit_sine_recovers_phasor():
    t = np.arange(2000) * 1e-3
    y = 0.7e-3 * np.sin(2 * math.pi * 9.0 * t - 0.5) + 3e-3 + 1e-4 * t
    phasor, rms = bw.fit_sine(t, y, 9.0)
    assert phasor / 1e-3 == pytest.approx(0.7 * np.exp(-0.5j), abs=1e-9)
    assert rms < 1e-12


def test_single_leg_pf_bandwidth_critically_lapped(platform):
    # the single cylinder with a critically lapped valve: within 5 % of docs/preset.md's 8.87 Hz
    r = measure(platform, 'single_leg_pf_u0', (1.0, 5.0, 8.0, 8.5, 9.0, 9.5, 10.0, 12.0))
    m = r['measured']
    assert m['f_3db_hz'] == pytest.approx(8.87, rel=0.05)
    assert m['peak_db'] < 0.1
    assert m['f_3db_hz'] == pytest.approx(r['analysis']['f_3db_hz'], rel=0.05)


def test_single_leg_lap_makes_bandwidth_amplitude_dependent(platform):
    # with the 5 um underlap the small-signal flow gain doubles: smaller motions see a higher
    # loop gain; large ones approach the outside-lap analysis
    freqs = (1.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 16.0)
    sweep = bw.amplitude_sweep(platform, dict(bw.DEFAULTS), (1e-3, 3e-3, 1e-2), freqs)
    f3 = [r['f_3db_hz'] for r in sweep['rows']]
    assert f3[0] > f3[1] > f3[2]
    assert f3[0] > 1.2 * sweep['analysis']['outside_lap']['f_3db_hz']
    assert f3[2] == pytest.approx(sweep['analysis']['outside_lap']['f_3db_hz'], rel=0.1)


def test_platform_heave_pf_bandwidth(platform):
    # done-when: PF at K_v = 40 at least 9 Hz with no resonant peak above +3 dB, also with an
    # 80 kg rider (None: no -3 dB crossing on the grid, i.e. above its last frequency)
    freqs = (1.0, 5.0, 8.0, 9.0, 10.0, 12.0, 14.0, 15.0, 16.0, 20.0, 25.0, 27.5, 30.0, 32.5)
    for key in ('heave_pf', 'heave_pf_rider'):
        r = measure(platform, key, freqs)
        m = r['measured']
        assert m['f_3db_hz'] is None or m['f_3db_hz'] >= 9.0, key
        assert m['peak_db'] <= 3.0, key
        assert r['stability']['stable'], key


def test_platform_heave_pf_critically_lapped_matches_analysis(platform):
    r = measure(platform, 'heave_pf_u0', (1.0, 5.0, 8.0, 8.5, 9.0, 9.5, 10.0, 12.0, 30.0))
    m = r['measured']
    expected = an.bandwidth_of(np.geomspace(1.0, 40.0, 800), np.abs(an.cartesian_response(
        gm.valve_variant(platform, 'critically_lapped'), 'pressure_feedback', 40.0,
        np.geomspace(1.0, 40.0, 800), 2)))['f_3db_hz']
    assert m['f_3db_hz'] == pytest.approx(expected, rel=0.05)
    assert m['peak_db'] < 1.0


def test_platform_p_at_40_unstable_pf_stable(platform):
    res = bw.p_at_40(platform, duration_s=1.0)
    assert not res['p']['stable']
    assert res['p']['max_leg_p2p_m'] > 1e-4   # grew from 2 um to a sway limit cycle
    assert res['pf']['stable']
    assert res['pf']['max_leg_p2p_m'] < 2e-6


def test_horizontal_sway_peak_and_its_damping(platform):
    freqs = (1.0, 12.0, 14.0, 15.0, 16.0, 17.0, 18.0, 20.0)
    plain = measure(platform, 'x_pf', freqs)['measured']
    assert plain['peak_db'] > 6.0
    assert 14.0 <= plain['f_peak_hz'] <= 18.0
    damped = measure(platform, 'x_pf_damped', freqs)
    assert damped['measured']['peak_db'] < plain['peak_db'] - 3.0
    assert damped['stability']['stable']


def test_run_writes_files(platform, tmp_path, monkeypatch):
    monkeypatch.setattr(bw, 'FREQS_HZ', (1.0, 9.0, 16.0))
    monkeypatch.setattr(bw, 'SWEEP_AMPLITUDES_M', (1e-3, 3e-3))
    summary = bw.run(platform, tmp_path)
    for name in bw.FILES.values():
        assert (tmp_path / name).stat().st_size > 1000
    data = json.loads((tmp_path / bw.FILES['data']).read_text())
    assert data['experiment'] == 'bandwidth'
    assert set(data['cases']) == {c['key'] for c in bw.case_list(platform)}
    assert data['method']['freqs_hz'] == [1.0, 9.0, 16.0]
    assert data['claims']['p_at_kv_40_platform_unstable']
    assert summary['cases'].keys() == data['cases'].keys()
    assert 'K_v' in bw.text_summary(summary)
    assert '-3 dB' in bw.report_section(summary)
