# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The x-sine experiment (Figures 8 and 9): the paper's claims and the linear predictions."""

import argparse
import json
import math

import numpy as np
import pytest
from first_reconstruction import first_reconstruction

from stewart_platform.errors import InputError
from stewart_sim.experiments import x_sine

pytestmark = pytest.mark.model

W = 2 * math.pi            # 1 Hz
AMP = 0.05
AREA = math.pi / 4 * 0.0381 ** 2
L_ZERO = 0.95 - 5.0e-5 / AREA
BETA = 0.7e9
SUMMARY_KEYS = {'experiment', 'paper', 'preset', 'trajectory', 'error_sign', 'legs', 'axes',
                'commanded', 'operating_point', 'reference', 'cases', 'done_when', 'files'}


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


@pytest.fixture(scope='module')
def run(platform, tmp_path_factory):
    out = tmp_path_factory.mktemp('x_sine')
    return x_sine.run(platform, out, None), out


@pytest.fixture(scope='module')
def summary(run):
    return run[0]


def test_files_and_json(run):
    summary, out = run
    assert set(summary) == SUMMARY_KEYS
    for name in summary['files'].values():
        assert (out / name).stat().st_size > 10_000 or name.endswith('.json')
    for key in ('legs_plot', 'cartesian_plot', 'errors_plot'):
        assert (out / summary['files'][key]).read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    on_disk = json.loads((out / summary['files']['data']).read_text())
    assert on_disk == summary
    assert set(summary['cases']) == set(x_sine.CASES)
    assert summary['trajectory']['statistics_window_s'] == [1.0, 4.0]
    assert summary['trajectory']['statistics_periods'] == 3


def test_commanded_motion(summary):
    com = summary['commanded']
    amp = np.array(com['leg_amplitude_m'])
    # the geometry is symmetric about the xz plane: legs A = F, B = E, C = D
    np.testing.assert_allclose(amp, amp[::-1], rtol=1e-9)
    np.testing.assert_allclose(amp, np.array(x_sine.REFERENCE['leg_amplitudes_mm']) * 1e-3,
                               atol=0.06e-3)
    # peak leg speed ~ leg amplitude * w for the large-moving legs (first order in x)
    speed = np.array(com['peak_leg_speed_mps'])
    assert com['peak_leg_speed_max_mps'] == pytest.approx(0.159, abs=0.5e-3)
    np.testing.assert_allclose(speed[[0, 1]], amp[[0, 1]] * W, rtol=0.02)
    assert com['peak_flow_lpm'] == pytest.approx(AREA * 0.159 * 6e4, rel=0.01)   # 10.9 L/min


def test_pressure_feedback_tracks_like_a_velocity_lag(summary):
    pf = summary['cases']['pressure_feedback']
    k_v = pf['k_v_per_s']
    assert k_v == pytest.approx(40.0, rel=0.02)
    x_amp = pf['axes']['amplitude'][0]
    predicted = AMP * W / math.hypot(W, k_v)
    assert predicted == pytest.approx(7.7e-3, abs=0.1e-3)
    assert x_amp <= 8e-3                                   # done-when
    assert x_amp == pytest.approx(predicted, rel=0.05)
    # a first-order lag: the error leads the command by 90 - atan(w / K_v) ~ 81 deg
    assert pf['axes']['phase_deg'][0] == pytest.approx(90 - math.degrees(math.atan(W / k_v)),
                                                       abs=3.0)
    assert pf['axes']['lag_deg'][0] == pytest.approx(math.degrees(math.atan(W / k_v)), abs=1.0)
    # the big legs follow the same law (the small legs C, D carry the underlap's square wave)
    legs = np.array(pf['legs']['amplitude'])
    cmd = np.array(pf['legs']['command_amplitude'])
    np.testing.assert_allclose(legs[[0, 1, 4, 5]], cmd[[0, 1, 4, 5]] * W / math.hypot(W, k_v),
                               rtol=0.05)
    assert summary['done_when']['pf_x_error_amplitude_ok']


def test_static_offset_and_model_based_mean(summary):
    d = summary['done_when']
    p_c0 = np.array(summary['operating_point']['p_c0_pa'])
    offset = -(1.25 - L_ZERO) * p_c0 / BETA                 # about -1.74 mm with the legs' weight
    np.testing.assert_allclose(d['pf_static_offset_predicted_m'], offset, rtol=1e-3)
    # the absolute-P_c form holds its offset while tracking, within 0.05 mm
    np.testing.assert_allclose(d['pf_mean_leg_offset_m'], offset, atol=0.05e-3)
    assert np.all(np.array(d['pf_mean_leg_offset_m']) < -1.6e-3)
    for name in ('model_based_kff0', 'model_based_kff1'):
        mean = np.array(summary['cases'][name]['legs']['mean'])
        assert np.max(np.abs(mean)) < 0.1e-3                # done-when
    assert d['model_based_mean_ok']
    # the offset shows in the Cartesian z: legs 1.8 mm short lift the platform by ~1.8 / cos
    z_mean = summary['cases']['pressure_feedback']['axes']['mean'][2]
    assert z_mean == pytest.approx(np.mean(offset) * 1.25 / 1.0501, rel=0.05)


def test_velocity_feedforward_and_plain_p(summary):
    cases = summary['cases']
    mb0 = cases['model_based_kff0']['axes']['amplitude'][0]
    mb1 = cases['model_based_kff1']['axes']['amplitude'][0]
    assert mb1 < mb0 / 5
    p = cases['p_only']
    assert p['k_v_per_s'] == pytest.approx(20.0, rel=0.02)
    assert p['axes']['amplitude'][0] == pytest.approx(
        AMP * W / math.hypot(W, p['k_v_per_s']), rel=0.05)
    # plain P: no pressure term, no static offset
    assert np.max(np.abs(p['legs']['mean'])) < 0.1e-3


def test_symmetry_and_forward_kinematics(summary):
    for name, case in summary['cases'].items():
        fk = case['forward_kinematics']
        assert fk['all_converged'] and fk['max_residual_m'] < 1e-9
        assert fk['max_error_vs_true_pose'] < 1e-9
        # a motion in the symmetry plane keeps y, roll and yaw at zero
        for j in (1, 3, 5):
            assert case['axes']['peak'][j] < 1e-9, (name, j)


def test_hydraulic_margins(summary, platform):
    p_s = platform.actuator.supply_pressure
    for name, case in summary['cases'].items():
        lo, hi = case['pressure_range_all_pa']
        assert 0.2 * p_s < lo < hi < 0.8 * p_s, name          # no cavitation, far from P_s
        assert max(case['peak_spool_fraction']) < 0.3, name   # ~19 % of X_max
        assert case['saturated_samples'] == 0 and case['fault_samples'] == 0
    pf = summary['cases']['pressure_feedback']
    assert max(pf['peak_spool_fraction']) == pytest.approx(0.19, abs=0.02)


def test_fit_sinusoid_recovers_a_known_signal():
    t = np.arange(3000) * 1e-3
    y = 0.3 + 2.0 * np.sin(W * t + 0.4) + 0.1 * np.sin(2 * W * t)
    fit = x_sine.fit_sinusoid(t, y, 1.0)
    assert fit['mean'] == pytest.approx(0.3, abs=1e-12)
    assert fit['amplitude'] == pytest.approx(2.0, abs=1e-12)
    assert fit['phase'] == pytest.approx(0.4, abs=1e-12)
    assert fit['residual_rms'] == pytest.approx(0.1 / math.sqrt(2), rel=1e-9)
    stats = x_sine.tracking_stats(t, np.column_stack([np.sin(W * t)] * 2),
                                  np.column_stack([0.9 * np.sin(W * t - 0.1)] * 2), 1.0)
    assert stats['lag_deg'][0] == pytest.approx(math.degrees(0.1), abs=1e-9)
    assert stats['measured_amplitude'][1] == pytest.approx(0.9, abs=1e-12)


def test_options_and_args(platform, tmp_path):
    parser = argparse.ArgumentParser()
    x_sine.add_arguments(parser)
    args = parser.parse_args(['--duration-s', '2', '--settle-s', '0.5', '--smooth-start-s', '0',
                              '--ff-legs', 'none'])
    opts = x_sine.options_from(args)
    assert opts['duration_s'] == 2.0 and opts['ff_legs'] == 'none'
    assert opts['kp_pf'] is None and opts['amplitude_m'] == AMP
    for bad in (dict(duration_s=1.0, settle_s=1.0), dict(frequency_hz=0.0),
                dict(amplitude_m=float('nan')), dict(ff_legs='heavy'), dict(kp_pf=-1.0)):
        with pytest.raises(InputError):
            x_sine.options_from(argparse.Namespace(**bad))


def test_text_and_report(summary):
    text = x_sine.text_summary(summary)
    assert 'pressure feedback' in text and 'done-when' in text
    md = x_sine.report_section(summary, 'x_sine/')
    assert '![legs](x_sine/x_sine_legs.png)' in md and '| leg |' in md
