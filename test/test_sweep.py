# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The sweep engine (stewart_sim.sweep): the spec, the points, the sensors, the physics of a run.

ROS-free and without pandas or Dask (the ``model`` tests run against the oldest deps); the
executors, the table, a killed and resumed sweep and Dask are in test/test_sweep_engine.py.
"""

import math

import numpy as np
import pytest

from stewart_sim import sweep

pytestmark = pytest.mark.model


def _spec(**doc):
    doc.setdefault('grid', {'law.bulk_modulus_ratio': [1.0]})
    return sweep.validate_spec(doc, 'test.yaml')


@pytest.mark.parametrize('doc, match', [
    ({'grid': {'fluid.bulk_modulus': [1e9]}}, r"unknown field 'fluid.bulk_modulus'"),
    ({'grid': {'fluid.bulk_modulus_pa': [-1.0]}},
     r'fluid.bulk_modulus_pa = -1.0 is out of range; allowed \[1e\+07, 1e\+11\] Pa'),
    ({'grid': {'sensor.pressure_noise_pa': [-5.0]}},
     r'sensor.pressure_noise_pa = -5.0 is out of range; allowed \[0, 1e\+07\] Pa'),
    ({'grid': {'law': ['pid']}}, r'parameter law = .pid. is not allowed'),
    ({'grid': {'payload_kg': []}}, r'payload_kg: the grid is empty'),
    ({'grid': {'payload_kg': {'start': 0, 'stop': 1, 'num': 0}}}, r'the grid is empty'),
    ({'grid': {}}, r'the grid is empty \(no grid and no random draws\)'),
    ({'grid': {'payload_kg': [0.0]}, 'colour': 'red'}, r"unknown key 'colour'"),
    ({'grid': {'law.kv_per_s': [40.0]}, 'fixed': {'law.kp_per_m2': 20.0}},
     r'give law.kv_per_s or law.kp_per_m2, not both'),
    ({'grid': {'payload_kg': [0.0]}, 'fixed': {'payload_kg': 1.0}}, r'more than once'),
    ({'grid': {'payload_kg': [0.0]}, 'probes': ['bode']}, r"unknown probe 'bode'"),
    ({'grid': {'payload_kg': [0.0]}, 'options': {'x_sine_duration_s': 0.1}},
     r'x_sine_duration_s = 0.1 is out of range'),
    ({'random': {'n': 3, 'fields': {'payload_kg': {'normal': [0, 1]}}}},
     r'must be one of \{uniform'),
    ({'random': {'n': 3, 'fields': {'payload_kg': {'uniform': [0.0, 2e4]}}}},
     r'payload_kg = 20000.0 is out of range'),
])
def test_bad_specs_name_the_problem(doc, match):
    with pytest.raises(sweep.SpecError, match=match) as info:
        sweep.validate_spec(doc, 'test.yaml')
    assert '\n' not in str(info.value) and str(info.value).startswith('test.yaml')


def test_grid_points_are_the_product_in_order():
    spec = _spec(fixed={'valve.underlap_m': 0.0},
                 grid={'law.bulk_modulus_ratio': [0.8, 1.3],
                       'payload_kg': {'start': 0.0, 'stop': 80.0, 'num': 3}})
    pts = sweep.points(spec)
    assert len(pts) == 6
    assert [(p['law.bulk_modulus_ratio'], p['payload_kg']) for p in pts] == \
        [(0.8, 0.0), (0.8, 40.0), (0.8, 80.0), (1.3, 0.0), (1.3, 40.0), (1.3, 80.0)]
    assert all(p['valve.underlap_m'] == 0.0 for p in pts)
    log = _spec(grid={'sensor.pressure_noise_pa': {'start': 1e3, 'stop': 1e5, 'num': 3,
                                                   'scale': 'log'}})
    np.testing.assert_allclose([p['sensor.pressure_noise_pa'] for p in sweep.points(log)],
                               [1e3, 1e4, 1e5], rtol=1e-12)


def test_random_draws_are_reproducible_and_inside_their_bounds():
    doc = {'grid': {'law.bulk_modulus_ratio': [0.9, 1.1]}, 'seed': 7,
           'random': {'n': 50, 'fields': {'payload_kg': {'uniform': [0.0, 100.0]},
                                          'sensor.pressure_noise_pa': {'loguniform':
                                                                       [1e2, 1e5]},
                                          'plant.legs': {'choice': ['exact', 'none']}}}}
    a, b = sweep.points(sweep.validate_spec(doc)), sweep.points(sweep.validate_spec(doc))
    assert a == b and len(a) == 100
    pay = np.array([p['payload_kg'] for p in a])
    noise = np.array([p['sensor.pressure_noise_pa'] for p in a])
    assert pay.min() >= 0.0 and pay.max() <= 100.0 and pay.std() > 20.0
    assert noise.min() >= 1e2 and noise.max() <= 1e5
    assert {p['plant.legs'] for p in a} == {'exact', 'none'}
    other = sweep.points(sweep.validate_spec(dict(doc, seed=8)))
    assert [p['payload_kg'] for p in other] != list(pay)


def test_spec_hash_tells_specs_and_presets_apart():
    assert sweep.spec_hash(_spec()) == sweep.spec_hash(_spec())
    assert sweep.spec_hash(_spec()) != sweep.spec_hash(_spec(seed=1))
    pl = sweep.base_platform(_spec())
    other = pl.replace(supply__supply_pressure_pa=7.0e6)
    assert sweep.spec_hash(_spec(), pl) == sweep.spec_hash(_spec(), sweep.base_platform(_spec()))
    assert sweep.spec_hash(_spec(), pl) != sweep.spec_hash(_spec(), other)


def test_sensor_model_offsets_and_noise():
    y = np.column_stack([np.full(6, 1.25), np.zeros(6), np.full(6, 3.5e6)])
    s = sweep.SensorModel((1e-3, 0.0, 2e4), (0.0, 0.0, 0.0))
    np.testing.assert_array_equal(s.apply(y), y + [1e-3, 0.0, 2e4])
    rng = np.random.default_rng(3)
    noisy = sweep.SensorModel((0.0, 0.0, 0.0), (1e-5, 1e-3, 5e3), rng)
    draws = np.array([noisy.apply(y) - y for _ in range(20000)])
    np.testing.assert_allclose(draws.reshape(-1, 3).std(axis=0), [1e-5, 1e-3, 5e3], rtol=0.02)
    mean = draws.reshape(-1, 3).mean(axis=0)
    assert np.all(np.abs(mean) < np.array([1e-5, 1e-3, 5e3]) * 0.02)
    assert noisy.without_noise().rng is None


@pytest.fixture(scope='module')
def base():
    return sweep.base_platform(_spec())


def _run(base, probes, **point):
    spec = _spec(probes=probes, options={'x_sine_duration_s': 2.0, 'x_sine_settle_s': 1.0})
    row = sweep.run_point(spec, point, 0, base)
    assert row['status'] == 'ok', row['message']
    return row


def test_the_audit_claim_bulk_modulus_30_percent_high_destabilises_the_sway_modes(base):
    """K_v = 40: the law's beta 1.3 x the true one is unstable, 0.7 x is not. With the revised
    preset of issue 12 the claim holds for the preset's valve (the small-signal loop inside its
    lap, flow gain x 2.04): the linear analysis puts the limit between 1.25 (K_v,max 40.9) and
    1.3 (35.5). (With a critically lapped valve the leakage of the revised preset damps the
    loop: its limit at 1.3 is 71 1/s; the audit's arithmetic had no leakage.)
    """
    kv = {'law.kv_per_s': 40.0}
    high = _run(base, ['stability'], **kv, **{'law.bulk_modulus_ratio': 1.3})
    low = _run(base, ['stability'], **kv, **{'law.bulk_modulus_ratio': 0.7})
    assert not high['stable'] and high['decay_rate_per_s'] > 0.0
    assert low['stable'] and low['decay_rate_per_s'] < -5.0
    assert sweep.platform_kv_limit(base, 1.3) < 40.0 < sweep.platform_kv_limit(base, 1.25)
    assert sweep.platform_kv_limit(base, 0.7) > 100.0
    pl0 = base.replace(valve__underlap_m=0.0)
    assert sweep.platform_kv_limit(pl0, 1.3) > 40.0


def test_static_offset_follows_eq_39(base):
    """At rest eq. 39 holds ``l_d - l = (l_d - L) P_c / beta_law`` (l: what the law measures):
    the offset scales with 1 / beta_law, a pressure-sensor offset adds ``(l_d - L) dP /
    beta``, a length-sensor offset adds itself.
    """
    act = base.actuator
    ref = _run(base, ['x_sine'])['static_offset_m']
    lever = 1.25 - act.zero_volume_length(base.geometry.l_min)
    half = _run(base, ['x_sine'], **{'law.bulk_modulus_ratio': 0.5})['static_offset_m']
    assert half / ref == pytest.approx(2.0, rel=0.02)
    dp = 2e5
    shifted = _run(base, ['x_sine'], **{'sensor.pressure_offset_pa': dp})['static_offset_m']
    assert shifted - ref == pytest.approx(lever * dp / act.bulk_modulus, rel=0.05)
    dl = 1e-3
    moved = _run(base, ['x_sine'], **{'sensor.length_offset_m': dl})['static_offset_m']
    assert moved - ref == pytest.approx(dl, rel=0.02)
    assert 1.5e-3 < ref < 2.1e-3


def test_noise_is_seeded_by_the_run(base):
    spec = _spec(probes=['stability'], options={'stability_duration_s': 0.5})
    pt = {'sensor.pressure_noise_pa': 2e4}
    a = sweep.run_point(spec, pt, 3, base)
    b = sweep.run_point(spec, pt, 3, base)
    c = sweep.run_point(spec, pt, 4, base)
    assert a['decay_rate_per_s'] == b['decay_rate_per_s'] != c['decay_rate_per_s']


def test_a_physics_error_is_a_row_not_a_crash(base):
    spec = _spec(probes=['stability'])
    row = sweep.run_point(spec, {'payload_kg': 3000.0}, 0, base)   # legs in tension: P_c < 0
    assert row['status'] == 'error' and 'outside the supply range' in row['message']
    assert math.isfinite(row['wall_s'])
