# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The RLS bulk-modulus estimator, the adaptive law and the modal pressure-feedback law against
the nonlinear plant and the linear analysis.
"""

import numpy as np
import pytest

from stewart_control import analysis, modal_analysis
from stewart_control.estimators import AdaptiveBulkModulusLaw, BulkModulusRLS, ValveModel
from stewart_control.laws import ModalPressureFeedbackLaw, leg_space_modes, make_law
from stewart_platform.errors import InputError
from stewart_platform.preset import load_preset
from stewart_sim.closed_loop import run_closed_loop
from stewart_sim.experiments import bandwidth as bw
from stewart_sim.experiments import gain_margin as gm
from stewart_sim.plant import SL_XV, Plant

pytestmark = pytest.mark.model

PLATFORM = load_preset()
BETA = PLATFORM.actuator.bulk_modulus


@pytest.fixture(scope='module')
def step_run():
    """A 0.1-0.6 mm leg step under eq. 39 on the platform, states recorded (0.3 s)."""
    plant = Plant(PLATFORM)
    law = make_law('pressure_feedback', PLATFORM)
    x0, u0 = plant.equilibrium()
    sp = np.tile(gm.trim_setpoint(plant, law, x0, u0) + 1e-4 * np.arange(1, 7), (300, 1))
    return run_closed_loop(plant, law, sp, x0=x0, u0=u0, record_states=True)


def test_valve_model_follows_the_plants_spool(step_run):
    vm = ValveModel(PLATFORM)
    vm.start(step_run.states[0, SL_XV])
    worst = 0.0
    for k in range(299):
        vm.advance(step_run.command[k])
        worst = max(worst, float(np.max(np.abs(vm.position - step_run.states[k + 1, SL_XV]))))
    span = float(np.ptp(step_run.states[:, SL_XV]))
    assert span > 1e-7 and worst < 1e-4 * span


@pytest.mark.parametrize('ratio', [1.3, 0.6])
def test_rls_converges_from_a_wrong_initial_value(step_run, ratio):
    est = BulkModulusRLS(PLATFORM, initial=ratio * BETA)
    for k in range(300):
        est.observe(step_run.leg_state[k])
        est.sent(step_run.command[k])
    assert np.all(est.updates > 50)
    np.testing.assert_allclose(est.beta / BETA, 1.0, atol=0.01)


def test_rls_learns_nothing_at_rest_and_skips_bad_samples():
    plant = Plant(PLATFORM)
    x0, u0 = plant.equilibrium()
    y = plant.leg_state(x0)
    est = BulkModulusRLS(PLATFORM, initial=1.3 * BETA)
    for _ in range(50):
        est.observe(y)
        est.sent(u0)
    bad = y.copy()
    bad[2, 2] = np.nan
    est.observe(bad)
    assert np.all(est.updates == 0) and np.all(est.beta == 1.3 * BETA)


def test_estimator_rejects_bad_options():
    with pytest.raises(InputError, match='forgetting'):
        BulkModulusRLS(PLATFORM, forgetting=1.5)
    with pytest.raises(InputError, match='window'):
        BulkModulusRLS(PLATFORM, window=0)
    with pytest.raises(InputError, match='initial bulk modulus'):
        BulkModulusRLS(PLATFORM, initial=-1.0)
    with pytest.raises(InputError, match='not p'):
        AdaptiveBulkModulusLaw(make_law('p', PLATFORM), PLATFORM)
    with pytest.raises(InputError, match='bulk_modulus'):
        make_law('pressure_feedback', PLATFORM, bulk_modulus=0.0)


def test_adaptive_law_feeds_its_estimate_to_the_pressure_term():
    law = AdaptiveBulkModulusLaw(make_law('pressure_feedback', PLATFORM,
                                          bulk_modulus=1.3 * BETA), PLATFORM)
    ref = make_law('pressure_feedback', PLATFORM, bulk_modulus=1.3 * BETA)
    y = np.column_stack([np.full(6, 1.25), np.zeros(6), np.full(6, 3.5e6)])
    np.testing.assert_array_equal(law.update(np.full(6, 1.251), y),
                                  ref.update(np.full(6, 1.251), y))
    law.estimator.theta[:] = 1.0 / 1.3                     # as if it had learnt the truth
    true = make_law('pressure_feedback', PLATFORM)
    np.testing.assert_allclose(law.update(np.full(6, 1.251), y),
                               true.update(np.full(6, 1.251), y), rtol=1e-12)
    assert law.kp == ref.kp and law.name == 'pressure_feedback'


def test_modal_term_acts_on_its_mode_only():
    names, shapes = leg_space_modes(PLATFORM)
    assert names.count('sway') == 2 and names[-1] == 'heave'
    np.testing.assert_allclose(shapes.T @ shapes, np.eye(6), atol=1e-9)
    modal = ModalPressureFeedbackLaw(PLATFORM, 21.6, washout_hz=0.0)
    pf = make_law('pressure_feedback', PLATFORM, kp=21.6)
    l_d = np.full(6, 1.25)
    act = PLATFORM.actuator
    lever = 1.25 - act.zero_volume_length(PLATFORM.geometry.l_min)
    for j, name in enumerate(names):
        dp = 1e5 * shapes[:, j]
        y = np.column_stack([np.full(6, 1.25), np.zeros(6), modal.p_static + dp])
        extra = (modal.update(l_d, y) - pf.update(l_d, y)) * act.spool_max
        g = modal.modal_gain_vector[j]
        np.testing.assert_allclose(extra, -(g - 1.0) * 21.6 * act.bore_area * lever * dp / BETA,
                                   atol=1e-12)
        assert (g == 1.0) == (name != 'sway')


def test_modal_analysis_reduces_to_the_link_space_analysis():
    f = np.geomspace(1.0, 40.0, 12)
    for axis in (0, 2, 5):
        np.testing.assert_allclose(
            modal_analysis.modal_response(PLATFORM, 40.0, f, axis, {'sway': 1.0}),
            analysis.cartesian_response(PLATFORM, 'pressure_feedback', 40.0, f, axis),
            rtol=1e-12)
    # heave does not see the sway gain; x does
    def bw(axis, gains=None):
        return modal_analysis.modal_bandwidth(PLATFORM, 40.0, axis, gains, f_min=2.0,
                                              f_max=40.0, n=200)
    assert bw(2) == bw(2, {'sway': 1.0})
    assert bw(0)['peak_db'] < 1.0 < bw(0, {'sway': 1.0})['peak_db']


def test_modal_law_damps_the_sway_resonance_on_the_plant():
    """X at the sway peak (16 Hz, 1 mm): the paper's law rings above +5 dB (+5.6 dB with the
    revised preset of issue 12; +10.5 dB with the old 5 um underlap), the modal law is at least
    8 dB lower; heave at 9 Hz is the same law for both (equal to 1e-6).
    """
    plant = Plant(PLATFORM)
    opts = dict(bw.DEFAULTS, settle_s=0.6, measure_s=0.2)
    h = {}
    for name in ('pressure_feedback', 'modal_pressure_feedback'):
        h[name, 'x'] = bw.sine_run(plant, make_law(name, PLATFORM), 16.0, 1e-3, 0, opts)['h']
        h[name, 'z'] = bw.sine_run(plant, make_law(name, PLATFORM), 9.0, 1e-3, 2, opts)['h']
    db = {k: 20 * np.log10(abs(v)) for k, v in h.items()}
    assert db['pressure_feedback', 'x'] > 5.0
    assert db['modal_pressure_feedback', 'x'] < db['pressure_feedback', 'x'] - 8.0
    assert abs(h['modal_pressure_feedback', 'z'] / h['pressure_feedback', 'z'] - 1.0) < 1e-6
