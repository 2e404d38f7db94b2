# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Pose trajectory generators: analytic derivatives, fade-in, CSV input, validation."""

import math

import numpy as np
import pytest

from stewart_control import trajectories as tr
from stewart_platform.errors import InputError
from stewart_platform.preset import load_preset

pytestmark = pytest.mark.model

DT = 1e-5


@pytest.fixture(scope='module')
def platform():
    return load_preset('ubc_1997')


def _central(fun, t):
    """Central differences of a generator ``fun(t) -> PoseTrajectory`` at ``t``, O(DT^2)."""
    lo, hi = fun(t - DT), fun(t + DT)
    return ((hi.poses - lo.poses) / (2 * DT), (hi.rates - lo.rates) / (2 * DT))


def _check_derivatives(fun, t, rtol=1e-6):
    traj = fun(t)
    rate_fd, accel_fd = _central(fun, t)
    scale_r = max(1.0, float(np.max(np.abs(traj.rates))))
    scale_a = max(1.0, float(np.max(np.abs(traj.accels))))
    np.testing.assert_allclose(traj.rates, rate_fd, atol=rtol * scale_r)
    np.testing.assert_allclose(traj.accels, accel_fd, atol=rtol * scale_a)
    return traj


# Sample times that avoid the kinks (fade ends, chirp ends, step times) by more than DT.
T_SMOOTH = np.linspace(0.0013, 2.9871, 211)


def test_sine_values_and_derivatives(platform):
    home = np.asarray(platform.geometry.home_pose)
    amp, f = 0.05, 1.0
    traj = _check_derivatives(lambda t: tr.sine(t, 'x', amp, f, platform), T_SMOOTH)
    # hand values: quarter period at +A, rate A w at the zero crossing, accel -A w^2 at the crest
    q = tr.sine(np.array([0.0, 0.25]), 'x', amp, f, platform)
    w = 2 * math.pi * f
    np.testing.assert_allclose(q.poses[:, 0] - home[0], [0.0, amp], atol=1e-15)
    np.testing.assert_allclose(q.rates[:, 0], [amp * w, 0.0], atol=1e-15)
    np.testing.assert_allclose(q.accels[:, 0], [0.0, -amp * w * w], atol=1e-12)
    # other axes stay at the centre, still
    others = [1, 2, 3, 4, 5]
    np.testing.assert_array_equal(traj.poses[:, others], np.tile(home[others], (211, 1)))
    assert not np.any(traj.rates[:, others]) and not np.any(traj.accels[:, others])


@pytest.mark.parametrize('axis', ['y', 'z', 'roll', 'pitch', 'yaw', 4])
def test_sine_other_axes_and_phase(platform, axis):
    j = tr.axis_index(axis)
    traj = _check_derivatives(
        lambda t: tr.sine(t, axis, 0.1, 2.5, platform, phase=0.7, smooth_start_s=0.3), T_SMOOTH)
    late = T_SMOOTH > 0.3
    expected = 0.1 * np.sin(2 * math.pi * 2.5 * T_SMOOTH[late] + 0.7)
    home = np.asarray(platform.geometry.home_pose)
    np.testing.assert_allclose(traj.poses[late, j] - home[j], expected, atol=1e-15)


def test_fade_in_is_smooth(platform):
    fade = 0.5
    fun = lambda t: tr.sine(t, 'x', 0.05, 1.0, platform, smooth_start_s=fade)  # noqa: E731
    _check_derivatives(fun, T_SMOOTH[np.abs(T_SMOOTH - fade) > 1e-3])
    # starts from rest at the centre; before t = 0 it stays there
    pre = fun(np.array([-0.2, -0.1, 0.0]))
    home = np.asarray(platform.geometry.home_pose)
    np.testing.assert_allclose(pre.poses, np.tile(home, (3, 1)), atol=0)
    assert np.all(pre.rates == 0.0) and np.all(pre.accels == 0.0)
    # pose, rate and (T = half a period of a phase-0 sine) acceleration continuous at T
    eps = 1e-7
    edge = fun(np.array([fade - eps, fade + eps]))
    for arr, scale in ((edge.poses, 1.0), (edge.rates, 0.05 * 2 * math.pi),
                       (edge.accels, 0.05 * (2 * math.pi) ** 2)):
        assert abs(arr[1, 0] - arr[0, 0]) < 1e-5 * scale
    # after the fade it is the plain sine
    t = np.linspace(0.6, 2.0, 50)
    a, b = fun(t), tr.sine(t, 'x', 0.05, 1.0, platform)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, atol=1e-15)


def test_fade_window_hand_values():
    w, wd, wdd = tr.fade_in(np.array([-1.0, 0.0, 0.25, 0.5, 1.0, 2.0]), 1.0)
    np.testing.assert_allclose(w, [0.0, 0.0, (1 - math.cos(math.pi / 4)) / 2, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(wd[3], math.pi / 2)
    np.testing.assert_allclose(wdd[1], math.pi ** 2 / 2)
    assert wd[0] == 0.0 and wd[5] == 0.0 and wdd[5] == 0.0


def test_multi_sine_is_the_sum(platform):
    comps = [('x', 0.02, 1.0), ('x', 0.01, 3.0, 0.4), ('pitch', 0.05, 0.5)]
    fun = lambda t: tr.multi_sine(t, comps, platform, smooth_start_s=0.2)  # noqa: E731
    t = T_SMOOTH[np.abs(T_SMOOTH - 0.2) > 1e-3]
    traj = _check_derivatives(fun, t)
    parts = [tr.sine(t, *c[:3], platform, *c[3:], smooth_start_s=0.2) for c in comps]
    home = np.asarray(platform.geometry.home_pose)
    total = home + sum(p.poses - home for p in parts)
    np.testing.assert_allclose(traj.poses, total, atol=1e-15)
    np.testing.assert_allclose(traj.rates, sum(p.rates for p in parts), atol=1e-13)


def test_step_ideal_and_smooth(platform):
    home = np.asarray(platform.geometry.home_pose)
    t = np.linspace(0.0, 1.0, 101)
    ideal = tr.step(t, 'z', 0.01, t0=0.5, centre=platform)
    np.testing.assert_allclose(ideal.poses[:, 2] - home[2], np.where(t >= 0.5, 0.01, 0.0),
                               atol=1e-15)
    assert not np.any(ideal.rates) and not np.any(ideal.accels)
    rise = 0.2
    fun = lambda tt: tr.step(tt, 'z', 0.01, t0=0.5, centre=platform, rise_s=rise)  # noqa: E731
    ts = T_SMOOTH[(np.abs(T_SMOOTH - 0.5) > 1e-3) & (np.abs(T_SMOOTH - 0.7) > 1e-3)]
    smooth = _check_derivatives(fun, ts)
    assert smooth.poses[0, 2] == home[2]
    np.testing.assert_allclose(fun(np.array([0.6])).rates[0, 2], math.pi * 0.01 / (2 * rise))
    np.testing.assert_allclose(smooth.poses[-1, 2] - home[2], 0.01, atol=1e-15)


@pytest.mark.parametrize('method', ['linear', 'logarithmic'])
def test_chirp_derivatives_and_frequency(platform, method):
    f0, f1, dur, amp = 0.5, 8.0, 2.5, 0.01
    fun = lambda t: tr.chirp(t, 'y', amp, f0, f1, platform, duration_s=dur,  # noqa: E731
                             method=method)
    ts = T_SMOOTH[np.abs(T_SMOOTH - dur) > 1e-3]
    traj = _check_derivatives(fun, ts, rtol=2e-6)
    home = np.asarray(platform.geometry.home_pose)
    # s = A sin(theta), s_dot = A cos(theta) 2 pi f(t): (s/A)^2 + (s_dot / (A 2 pi f))^2 = 1
    f = tr.chirp_frequency(ts, f0, f1, dur, method)
    s = (traj.poses[:, 1] - home[1]) / amp
    c = traj.rates[:, 1] / (amp * 2 * math.pi * f)
    np.testing.assert_allclose(s ** 2 + c ** 2, 1.0, atol=1e-9)
    assert tr.chirp_frequency(0.0, f0, f1, dur, method) == pytest.approx(f0)
    assert tr.chirp_frequency(dur, f0, f1, dur, method) == pytest.approx(f1)
    # past the end it continues at f1, continuously
    eps = 1e-7
    after = fun(np.array([dur - eps, dur + eps]))
    step_pose = after.poses[1, 1] - after.poses[0, 1]
    step_rate = after.rates[1, 1] - after.rates[0, 1]
    assert step_pose == pytest.approx(2 * eps * after.rates[0, 1], rel=1e-3)
    assert abs(step_rate) <= 2 * eps * amp * (2 * math.pi * f1) ** 2 * 1.01


def test_centre_forms(platform):
    t = np.array([0.0, 0.1])
    home = np.asarray(platform.geometry.home_pose)
    for centre in (None, platform, platform.geometry, home):
        traj = tr.sine(t, 'x', 0.0, 1.0, centre)
        np.testing.assert_allclose(traj.poses, np.tile(home, (2, 1)))
    custom = np.array([0.1, 0.0, -1.0, 0.0, 0.05, 0.0])
    np.testing.assert_allclose(tr.sine(t, 'x', 0.0, 1.0, custom).poses[0], custom)


def test_sample_times():
    t = tr.sample_times(4.0, 1e-3)
    assert t.shape == (4000,) and t[0] == 0.0 and t[-1] == pytest.approx(3.999)
    with pytest.raises(InputError, match='period_s'):
        tr.sample_times(1.0, 0.0)


@pytest.mark.parametrize('call, match', [
    (lambda: tr.sine([0.0, 0.1], 'w', 0.1, 1.0), "axis 'w'"),
    (lambda: tr.sine([0.0, 0.1], 6, 0.1, 1.0), 'axis 6'),
    (lambda: tr.sine([0.0, 0.1], True, 0.1, 1.0), 'axis True'),
    (lambda: tr.sine([0.0, np.nan], 'x', 0.1, 1.0), r't\[1\]'),
    (lambda: tr.sine([0.0, 0.2, 0.1], 'x', 0.1, 1.0), 'strictly increasing'),
    (lambda: tr.sine([0.0, 0.0], 'x', 0.1, 1.0), 'strictly increasing'),
    (lambda: tr.sine([], 'x', 0.1, 1.0), 'non-empty'),
    (lambda: tr.sine([0.0, 0.1], 'x', np.inf, 1.0), 'amplitude'),
    (lambda: tr.sine([0.0, 0.1], 'x', 0.1, -1.0), 'freq_hz'),
    (lambda: tr.sine([0.0, 0.1], 'x', 0.1, 1.0, smooth_start_s=-1.0), 'smooth_start_s'),
    (lambda: tr.sine([0.0, 0.1], 'x', 0.1, 1.0, centre=[0.0, 1.0]), 'centre'),
    (lambda: tr.sine([0.0, 0.1], 'x', 0.1, 1.0, centre=[np.nan] * 6), 'centre'),
    (lambda: tr.multi_sine([0.0, 0.1], []), 'at least one'),
    (lambda: tr.multi_sine([0.0, 0.1], [('x', 0.1)]), 'component 0'),
    (lambda: tr.step([0.0, 0.1], 'x', 0.1, rise_s=-0.1), 'rise_s'),
    (lambda: tr.chirp([0.0, 0.1], 'x', 0.1, 0.0, 5.0, method='logarithmic'), 'f0, f1 > 0'),
    (lambda: tr.chirp([0.0, 0.1], 'x', 0.1, 1.0, 5.0, method='cubic'), 'cubic'),
])
def test_validation(call, match):
    with pytest.raises(InputError, match=match):
        call()


def test_csv_round_trip_and_exact_quadratic(tmp_path):
    # non-uniform time; a quadratic motion is differentiated exactly by 2nd-order differences
    t = np.cumsum(np.r_[0.0, 0.01 + 0.004 * np.sin(np.arange(60))])
    coef = np.array([0.1, -0.2, 0.05, 0.3, -0.1, 0.2])
    poses = np.array([0.0, 0.0, -1.05, 0.0, 0.0, 0.0]) + np.outer(t, coef) \
        + 0.5 * np.outer(t ** 2, 2 * coef)
    path = tr.to_csv(tmp_path / 'traj.csv', t, poses)
    assert path.read_text().splitlines()[0] == 't,x,y,z,roll,pitch,yaw'
    got = tr.from_csv(path)
    np.testing.assert_allclose(got.t, t, rtol=1e-11)
    np.testing.assert_allclose(got.poses, poses, atol=1e-11)
    np.testing.assert_allclose(got.rates, coef + np.outer(t, 2 * coef), atol=1e-8)
    np.testing.assert_allclose(got.accels, np.tile(2 * coef, (t.size, 1)), atol=1e-5)


def test_csv_sine_close_to_analytic(tmp_path, platform):
    t = np.arange(0.0, 2.0, 1e-3)
    ref = tr.sine(t, 'x', 0.05, 1.0, platform)
    path = tmp_path / 'sine.csv'
    # no header, a comment line and a blank line
    rows = [','.join(f'{v:.12g}' for v in [ti, *p]) for ti, p in zip(t, ref.poses)]
    text = '# recorded\n\n' + '\n'.join(rows)
    path.write_text(text + '\n')
    got = tr.from_csv(path)
    # O(h^2): rate error ~ A w^3 h^2 / 6 = 1.3e-6 m/s inside, larger at the one-sided ends
    np.testing.assert_allclose(got.rates[1:-1], ref.rates[1:-1], atol=5e-6)
    np.testing.assert_allclose(got.accels[2:-2], ref.accels[2:-2], atol=5e-4)


def test_csv_unwraps_yaw(tmp_path):
    t = np.linspace(0.0, 1.0, 101)
    yaw = 3.0 + 0.5 * t   # passes +pi
    wrapped = np.angle(np.exp(1j * yaw))
    poses = np.zeros((101, 6))
    poses[:, 2] = -1.05
    poses[:, 5] = wrapped
    got = tr.from_csv(tr.to_csv(tmp_path / 'yaw.csv', t, poses))
    np.testing.assert_allclose(got.rates[:, 5], 0.5, atol=1e-9)
    np.testing.assert_allclose(got.poses[:, 5], yaw, atol=1e-9)


@pytest.mark.parametrize('body, match', [
    ('t,x,y,z,roll,pitch,yaw\n0,0,0,-1,0,0,0\n0.1,0,0,-1,0,0,0\n0.2,0,nan,-1,0,0,0\n',
     'column y'),
    ('0,0,0,-1,0,0,0\n0.1,0,0,-1,0,0,0\n0.1,0,0,-1,0,0,0\n', 'strictly increasing'),
    ('0,0,0,-1,0,0,0\n0.1,0,0,-1,0,0\n', 'expected 7 columns'),
    ('0,0,0,-1,0,0,0\n0.1,0,a,-1,0,0,0\n0.2,0,0,-1,0,0,0\n', 'non-numeric'),
    ('0,0,0,-1,0,0,0\n0.1,0,0,-1,0,0,0\n', 'at least 3'),
    ('0,0,0,-1,0,0,0\n0.1,inf,0,-1,0,0,0\n0.2,0,0,-1,0,0,0\n', 'column x'),
])
def test_csv_errors(tmp_path, body, match):
    path = tmp_path / 'bad.csv'
    path.write_text(body)
    with pytest.raises(InputError, match=match):
        tr.from_csv(path)
