# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The gain-margin experiment: largest stable K_v of P and PF measured on the nonlinear models.

Paper (section 5): PF allows 4-5x the gain of plain P. The measured limits are compared with the
discrete linear analysis (an independent computation, :mod:`stewart_control.analysis`).
"""

import argparse
import json

import numpy as np
import pytest
from first_reconstruction import first_reconstruction

from stewart_control import analysis as an
from stewart_control.laws import make_law
from stewart_sim.closed_loop import run_closed_loop
from stewart_sim.experiments import gain_margin as gm

pytestmark = pytest.mark.model


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


@pytest.fixture(scope='module')
def lapped(platform):
    return gm.valve_variant(platform, 'critically_lapped')


def limit(plant, law, definition, model, guess, resolution=0.02):
    return gm.measure_limit(plant, law, definition, model, guess, resolution, keep=False)


def test_trim_starts_at_rest_and_pf_offset_is_physical(platform):
    plant = gm.make_plant(platform, 'single_leg')
    for law in ('p', 'pressure_feedback'):
        run = gm.step_run(plant, law, 40.0, [0.0], 0.3)
        assert np.max(np.abs(run['deviation'])) < 1e-9
    # without the trim, the absolute-pressure PF law settles at -(l - L) P_c0 / beta
    x0, u0 = plant.equilibrium()
    law = make_law('pressure_feedback', platform, n_legs=1)
    res = run_closed_loop(plant, law, np.full((600, 1), x0[0]), x0=x0, u0=u0)
    act = platform.actuator
    offset = -(x0[0] - act.zero_volume_length(platform.geometry.l_min)) * x0[2] \
        / act.bulk_modulus
    assert res.length[-1, 0] - x0[0] == pytest.approx(offset, rel=0.03)


def test_platform_trim_and_perturbation(platform):
    plant = gm.make_plant(platform, 'platform')
    run = gm.step_run(plant, 'pressure_feedback', 40.0, np.zeros(6), 0.2)
    assert np.max(np.abs(run['deviation'])) < 1e-9
    step = gm.mode_perturbation(plant, 2e-6)
    assert np.max(np.abs(step)) == pytest.approx(2e-6)
    # every oil-spring mode gets a share of the perturbation
    from stewart_platform.kinematics import jacobian
    jac = jacobian(platform.geometry, platform.geometry.home_pose)
    for mode in an.oil_spring_modes(platform, mass_model='exact'):
        shape = jac @ mode.shape
        assert abs(shape @ step) / (np.linalg.norm(shape) * np.linalg.norm(step)) > 0.2


def test_single_leg_critically_lapped_matches_analysis_and_paper(lapped):
    # U = 0 is what the linear analysis models: the local limits agree with it, and they give
    # the paper's 4-5x and docs/preset.md's margins at K_v = 40 (P under 2, PF over 5)
    plant = gm.make_plant(lapped, 'single_leg')
    p = limit(plant, 'p', 'local', 'single_leg', 70.0)['kv_max']
    pf = limit(plant, 'pressure_feedback', 'local', 'single_leg', 340.0)['kv_max']
    assert p == pytest.approx(an.kv_max(lapped, 'p'), rel=0.05)
    assert pf == pytest.approx(an.kv_max(lapped, 'pressure_feedback'), rel=0.05)
    assert 4.0 <= pf / p <= 5.0
    assert p / 40.0 < 2.0 and pf / 40.0 > 5.0


def test_single_leg_underlap_halves_the_local_limits(platform):
    # inside the 5 um lap both lands act: the small-signal flow gain doubles, so in outside-lap
    # K_v the local limits are those of the analysis with the doubled gain; the ratio stays
    plant = gm.make_plant(platform, 'single_leg')
    lap = an.lap_gain_ratio(platform)
    p = limit(plant, 'p', 'local', 'single_leg', 37.0)['kv_max']
    pf = limit(plant, 'pressure_feedback', 'local', 'single_leg', 175.0)['kv_max']
    assert p == pytest.approx(an.kv_max(platform, 'p', underlap_gain=lap), rel=0.05)
    assert pf == pytest.approx(an.kv_max(platform, 'pressure_feedback', underlap_gain=lap),
                               rel=0.05)
    assert 4.0 <= pf / p <= 5.0
    assert p < 40.0   # plain P at K_p = 21.6 (K_v = 40) is not stable about its equilibrium


def test_buzz_and_clean_steps(platform, lapped):
    # 1 mm steps, residual peak-to-peak over 0.4-0.5 s: the lap's limit cycle (docs/preset.md 4.4)
    def residual(pl, law, kv):
        run = gm.step_run(gm.make_plant(pl, 'single_leg'), law, kv, [1e-3], 0.5)
        return float(gm.window_peak_to_peak(run['t'], run['deviation'], 0.4, 0.5)[0])

    assert residual(platform, 'p', 40.0) > 2e-4
    assert residual(lapped, 'p', 40.0) < 5e-6
    assert residual(platform, 'pressure_feedback', 160.0) < 2e-5
    assert residual(platform, 'pressure_feedback', 340.0) > 2e-4


def test_platform_limits_sway_bound(platform):
    # six independent leg loops: plain P is limited by the sway modes (modal mass ~5x the heave
    # mass), PF hardly moves, so the ratio is far above the single leg's 4-5x
    plant = gm.make_plant(platform, 'platform')
    lap = an.lap_gain_ratio(platform)
    table = an.modal_table(platform, 40.0, mass_model='exact', underlap_gain=lap)
    p = limit(plant, 'p', 'local', 'platform', 7.0, 0.05)['kv_max']
    pf = limit(plant, 'pressure_feedback', 'local', 'platform', 170.0, 0.05)['kv_max']
    assert p == pytest.approx(min(r['kv_max_p'] for r in table), rel=0.1)
    assert pf == pytest.approx(min(r['kv_max_pf'] for r in table), rel=0.1)
    assert pf / p > 15.0
    assert p < 20.0   # not even the preset's "usable" P gain is stable on the platform


def test_judge_definitions():
    t = np.arange(1000) * 1e-3
    grow = 1e-6 * np.exp(2.0 * t) * np.sin(2 * np.pi * 30 * t)
    decay = 1e-6 * np.exp(-2.0 * t) * np.sin(2 * np.pi * 30 * t)
    step = np.array([2e-6])
    assert not gm.judge({'t': t, 'deviation': grow[:, None], 'step': step}, 'local',
                        'single_leg')[0]
    assert gm.judge({'t': t, 'deviation': decay[:, None], 'step': step}, 'local',
                    'single_leg')[0]
    t5 = t[:500]
    settled = 1e-3 + 5e-6 * np.sin(2 * np.pi * 30 * t5)   # 1 % peak-to-peak
    buzz = 1e-3 + 1e-4 * np.sin(2 * np.pi * 30 * t5)
    one_mm = np.array([1e-3])
    assert gm.judge({'t': t5, 'deviation': settled[:, None], 'step': one_mm}, 'small_motion',
                    'single_leg')[0]
    assert not gm.judge({'t': t5, 'deviation': buzz[:, None], 'step': one_mm},
                        'small_motion', 'single_leg')[0]


def test_run_writes_files(platform, tmp_path):
    args = argparse.Namespace(resolution=0.1, no_platform=True)
    summary = gm.run(platform, tmp_path, args)
    for name in gm.FILES.values():
        if name != gm.FILES['platform_plot']:
            assert (tmp_path / name).stat().st_size > 1000
    data = json.loads((tmp_path / gm.FILES['data']).read_text())
    assert data['experiment'] == 'gain-margin' and data['platform'] is None
    for valve in ('nominal', 'critically_lapped'):
        for definition in gm.DEFINITIONS:
            r = data['single_leg'][valve][definition]
            assert 0.0 < r['p']['kv_max'] < r['pf']['kv_max']
            lo, hi = r['p']['bracket']
            assert hi / lo - 1.0 <= 0.1 + 1e-9
    assert summary['claims'].keys() == data['claims'].keys()
    assert 'single_leg' in gm.text_summary(summary)
    assert 'PF / P' in gm.report_section(summary)
