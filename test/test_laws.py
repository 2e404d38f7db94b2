# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Leg control laws and the pressure feed-forward against hand calculations."""

import math

import numpy as np
import pytest

from stewart_control import feedforward as ffm
from stewart_control import trajectories as tr
from stewart_control.laws import (
    LAW_NAMES,
    ModelBasedLaw,
    PressureFeedbackLaw,
    ProportionalLaw,
    make_law,
)
from stewart_platform import hydraulics
from stewart_platform.errors import InputError
from stewart_platform.kinematics import leg_lengths
from stewart_platform.preset import load_preset

pytestmark = pytest.mark.model

# Hand values of the default preset (docs/preset.md section 2)
BORE = 0.0381
ROD = 0.0254
AREA = math.pi / 4 * BORE ** 2                      # 1.1401e-3 m^2
ANNULUS = AREA - math.pi / 4 * ROD ** 2            # 6.334e-4 m^2
X_MAX = 0.5e-3
BETA = 0.7e9
P_S = 6.895e6
L_MIN = 0.95
V_DEAD = 5.0e-5
L_ZERO = L_MIN - V_DEAD / AREA                     # 0.9061 m
B_VISC = 2000.0
M_P = 140.0
G = 9.81
H0 = 1.0501
L_HOME = 1.25


@pytest.fixture(scope='module')
def platform():
    return load_preset('ubc_1997')


def _measured(lengths, velocity=0.0, pressure=3.591e6):
    lengths = np.atleast_1d(np.asarray(lengths, dtype=float))
    n = lengths.size
    return np.column_stack([lengths, np.full(n, velocity, dtype=float),
                            np.broadcast_to(pressure, (n,)).astype(float)])


def test_hand_constants(platform):
    act = platform.actuator
    assert act.bore_area == pytest.approx(AREA, rel=1e-12)
    assert AREA == pytest.approx(1.1401e-3, rel=1e-4)
    assert L_ZERO == pytest.approx(0.9061, abs=1e-4)
    assert act.zero_volume_length(platform.geometry.l_min) == pytest.approx(L_ZERO, rel=1e-12)


def test_proportional_hand_calculation(platform):
    law = ProportionalLaw(platform, 10.8)
    errors = np.array([1e-3, -2e-3, 0.0, 5e-4, -1e-4, 3e-3])
    l_d = np.full(6, L_HOME)
    u = law.update(l_d, _measured(l_d - errors))
    # X_v = K_p A e; u = X_v / X_max: 1 mm -> 10.8 * 1.1401e-3 * 1e-3 / 5e-4 = 0.024626
    np.testing.assert_allclose(u, 10.8 * AREA * errors / X_MAX, rtol=1e-12)
    assert u[0] == pytest.approx(0.024626, rel=1e-4)
    assert not law.fault.any()
    # the pressure and velocity do not enter plain P
    np.testing.assert_array_equal(law.update(l_d, _measured(l_d - errors, 0.3, 5e6)), u)


def test_pressure_feedback_eq39(platform):
    kp = 21.6
    law = PressureFeedbackLaw(platform, kp)
    l_d = np.array([1.20, 1.25, 1.30, 1.10, 1.40, 1.25])
    length = l_d - np.array([1e-3, 0.0, -2e-3, 4e-3, 0.0, 0.5e-3])
    p_c = np.array([3.0e6, 3.591e6, 4.0e6, 2.0e6, 0.0, 6.0e6])
    u = law.update(l_d, np.column_stack([length, np.zeros(6), p_c]))
    x_v = kp * AREA * (l_d - length) - kp * AREA * (l_d - L_ZERO) * p_c / BETA
    np.testing.assert_allclose(u, x_v / X_MAX, rtol=1e-10, atol=1e-15)
    # the pressure term is negative feedback: more pressure, less spool
    u_lo = law.update(l_d, np.column_stack([length, np.zeros(6), p_c * 0.5]))
    assert np.all(u_lo[p_c > 0] > u[p_c > 0])


def test_pressure_feedback_static_offset(platform):
    """X_v = 0 at P_c = P_c0 needs l = l_d - (l_d - L) P_c0 / beta: about -1.8 mm at home."""
    p_c0 = (ANNULUS * P_S - M_P * G / (6 * H0 / L_HOME)) / AREA   # 3.591 MPa
    assert p_c0 == pytest.approx(3.591e6, rel=2e-4)
    offset = -(L_HOME - L_ZERO) * p_c0 / BETA
    assert offset == pytest.approx(-1.8e-3, abs=0.05e-3)
    law = PressureFeedbackLaw(platform, 21.6, n_legs=1)
    u = law.update([L_HOME], _measured(L_HOME + offset, pressure=p_c0))
    assert abs(u[0]) < 1e-12
    # a micrometre either side gives a spool command of the expected sign
    assert law.update([L_HOME], _measured(L_HOME + offset - 1e-6, pressure=p_c0))[0] > 0
    assert law.update([L_HOME], _measured(L_HOME + offset + 1e-6, pressure=p_c0))[0] < 0


def test_model_based_reduces_to_p(platform):
    kp = 21.6
    mb = ModelBasedLaw(platform, kp, kq=1.85, kff=0.0)
    p = ProportionalLaw(platform, kp)
    l_d = np.linspace(1.1, 1.4, 6)
    errors = np.array([2e-3, -1e-3, 0.0, 1e-4, -3e-3, 5e-4])
    p_c = np.linspace(2e6, 5e6, 6)
    meas = np.column_stack([l_d - errors, np.full(6, 0.1), p_c])
    ff = np.column_stack([p_c, np.full(6, 0.1)])
    np.testing.assert_allclose(mb.update(l_d, meas, ff), p.update(l_d, meas), rtol=1e-12)
    # with P_c,ff = P_c0 instead, the static offset term is that of eq. 39 about P_c0
    ff0 = np.column_stack([np.full(6, 3.591e6), np.zeros(6)])
    x_v = kp * AREA * errors - kp * AREA * (l_d - L_ZERO) * (p_c - 3.591e6) / BETA
    np.testing.assert_allclose(mb.update(l_d, meas, ff0), x_v / X_MAX, rtol=1e-10)


def test_model_based_velocity_feedforward(platform):
    kq, kff = 1.853, 0.7
    mb = ModelBasedLaw(platform, 21.6, kq=kq, kff=kff)
    mb0 = ModelBasedLaw(platform, 21.6, kq=kq, kff=0.0)
    l_d = np.full(6, L_HOME)
    meas = _measured(l_d, pressure=3.591e6)
    ldot = np.array([0.159, -0.159, 0.05, 0.0, -0.02, 0.1])
    ff = np.column_stack([np.full(6, 3.591e6), ldot])
    du = mb.update(l_d, meas, ff) - mb0.update(l_d, meas, ff)
    # X_v,ff = k_ff A l_dot_d / K_q: 0.159 m/s -> 0.7 * 1.1401e-3 * 0.159 / 1.853 = 68.5 um
    np.testing.assert_allclose(du, kff * AREA * ldot / kq / X_MAX, rtol=1e-12)
    assert du[0] * X_MAX == pytest.approx(68.5e-6, rel=1e-3)


def test_saturation(platform):
    law = ProportionalLaw(platform, 40.0)
    l_d = np.full(6, L_HOME)
    errors = np.array([0.1, -0.1, 0.02, -0.02, 1e-4, 0.0])
    u = law.update(l_d, _measured(l_d - errors))
    raw = 40.0 * AREA * errors / X_MAX
    np.testing.assert_allclose(u, np.clip(raw, -1.0, 1.0), rtol=1e-12)
    assert u[0] == 1.0 and u[1] == -1.0 and abs(u[4]) < 1.0


@pytest.mark.parametrize('name', LAW_NAMES)
def test_single_leg_and_make_law(platform, name):
    kw = dict(kq=1.85) if name == 'model_based' else {}
    law = make_law(name, platform, n_legs=1, **kw)
    expected_kp = platform.control.kp_p_only if name == 'p' else \
        platform.control.kp_pressure_feedback
    assert law.kp == expected_kp and law.n_legs == 1 and law.fault.shape == (1,)
    ff = np.array([[3.591e6, 0.0]]) if name == 'model_based' else None
    u = law.update(np.array([L_HOME]), _measured(L_HOME - 3e-3, pressure=3.591e6), ff)
    assert u.shape == (1,) and np.isfinite(u[0]) and u[0] > 0.0
    # the same leg in a 6-leg law gives the same command
    law6 = make_law(name, platform, **kw)
    ff6 = None if ff is None else np.tile(ff, (6, 1))
    u6 = law6.update(np.full(6, L_HOME), _measured(np.full(6, L_HOME - 3e-3), pressure=3.591e6),
                     ff6)
    np.testing.assert_allclose(u6, u[0], rtol=1e-14)


def test_make_law_unknown(platform):
    with pytest.raises(InputError, match='unknown control law'):
        make_law('pid', platform)
    assert make_law('p', platform, kp=3.0).kp == 3.0


WHERE = ('setpoint', 'length', 'pressure', 'velocity')
BAD_INPUTS = [(name, where) for name in LAW_NAMES for where in WHERE] \
    + [('model_based', 'feedforward')]


@pytest.mark.parametrize('name, where', BAD_INPUTS)
@pytest.mark.parametrize('bad', [np.nan, np.inf])
def test_non_finite_input_gives_safe_output(platform, name, where, bad):
    law = make_law(name, platform, **(dict(kq=1.85, kff=1.0) if name == 'model_based' else {}))
    l_d = np.full(6, L_HOME)
    meas = _measured(l_d - 1e-3, 0.05, 3.5e6)
    ff = np.column_stack([np.full(6, 3.591e6), np.full(6, 0.05)])
    use_ff = ff if name == 'model_based' else None
    clean = law.update(l_d, meas, use_ff).copy()
    leg = 2
    l_bad, m_bad, f_bad = l_d.copy(), meas.copy(), ff.copy()
    if where == 'setpoint':
        l_bad[leg] = bad
    elif where == 'feedforward':
        f_bad[leg, 1] = bad
    else:
        m_bad[leg, {'length': 0, 'velocity': 1, 'pressure': 2}[where]] = bad
    u = law.update(l_bad, m_bad, f_bad if name == 'model_based' else None)
    assert u[leg] == 0.0
    assert law.fault[leg] and law.fault.sum() == 1
    others = np.arange(6) != leg
    np.testing.assert_array_equal(u[others], clean[others])
    # a clean update clears the fault
    np.testing.assert_array_equal(law.update(l_d, meas, use_ff), clean)
    assert not law.fault.any()


def test_reset_clears_fault(platform):
    law = ProportionalLaw(platform, 10.8)
    l_d = np.full(6, L_HOME)
    l_d[0] = np.nan
    law.update(l_d, _measured(np.full(6, L_HOME)))
    assert law.fault[0]
    law.reset()
    assert not law.fault.any() and not law.last_command.any()


@pytest.mark.parametrize('bad', [-1.0, np.nan, np.inf, 'fast', None])
def test_bad_gains_in_constructor(platform, bad):
    with pytest.raises(InputError, match='kp'):
        ProportionalLaw(platform, bad)
    with pytest.raises(InputError, match='kff'):
        ModelBasedLaw(platform, 21.6, kq=1.85, kff=bad)
    with pytest.raises(InputError, match='kq'):
        ModelBasedLaw(platform, 21.6, kq=bad)


def test_set_gains(platform):
    law = ModelBasedLaw(platform, 21.6, kq=1.85, kff=0.0)
    law.set_gains(kp=30.0, kff=1.0)
    assert (law.kp, law.kff, law.kq) == (30.0, 1.0, 1.85)
    law.set_gains(kp=0.0)          # zero is allowed (the leg stops being driven)
    assert law.kp == 0.0
    for bad in (dict(kp=5.0, kff=-1.0), dict(kq=np.nan, kp=5.0), dict(kp=5.0, kff=np.inf)):
        with pytest.raises(InputError, match='kff|kq'):
            law.set_gains(**bad)
        assert (law.kp, law.kff, law.kq) == (0.0, 1.0, 1.85)   # nothing applied
    p = ProportionalLaw(platform, 10.8)
    for name in ('kff', 'area', 'spool_max', 'fault'):
        with pytest.raises(InputError, match=name):
            p.set_gains(kp=5.0, **{name: 1.0})
        assert p.kp == 10.8


def test_wrong_shapes(platform):
    law = ProportionalLaw(platform, 10.8)
    with pytest.raises(InputError):
        law.update(np.full(5, L_HOME), _measured(np.full(6, L_HOME)))
    with pytest.raises(InputError):
        law.update(np.full(6, L_HOME), np.zeros((6, 2)))
    with pytest.raises(InputError):
        law.update(np.full(6, L_HOME), np.zeros((3, 6)))
    mb = ModelBasedLaw(platform, 21.6, kq=1.85)
    meas = _measured(np.full(6, L_HOME))
    with pytest.raises(InputError, match='feed-forward'):
        mb.update(np.full(6, L_HOME), meas)
    with pytest.raises(InputError, match='feedforward'):
        mb.update(np.full(6, L_HOME), meas, np.zeros((6, 3)))
    one = ProportionalLaw(platform, 10.8, n_legs=1)
    with pytest.raises(InputError):
        one.update(np.full(6, L_HOME), meas)


# -- feed-forward -----------------------------------------------------------------------------

def _p_static(force):
    return (force + ANNULUS * P_S) / AREA


def test_feedforward_static_home(platform):
    home = np.asarray(platform.geometry.home_pose)
    ff = ffm.pressure_feedforward(platform, home, np.zeros(6), np.zeros(6), legs='none')
    assert ff.shape == (6, 2)
    # by symmetry every leg carries m g / 6 along n_z = -h0 / l_home: f = -272.5 N
    force = -M_P * G / (6 * H0 / L_HOME)
    assert force == pytest.approx(-272.5, abs=0.1)
    np.testing.assert_allclose(ff[:, 0], _p_static(force), rtol=1e-4)
    np.testing.assert_allclose(ff[:, 0], 3.591e6, rtol=2e-4)
    assert not ff[:, 1].any()
    # the same as the model's static pressures
    from stewart_platform.dynamics import static_leg_forces
    np.testing.assert_allclose(
        ff[:, 0], hydraulics.static_pressures(platform, static_leg_forces(platform, legs='none')),
        rtol=1e-12)


def test_feedforward_vertical_motion(platform):
    """Pure heave at home: f = m (g + z_ddot) / (6 n_z), l_dot = n_z z_dot, friction B l_dot."""
    home = np.asarray(platform.geometry.home_pose)
    n_z = -H0 / L_HOME
    cases = [(-0.1, 0.0), (0.1, 0.0), (0.0, 2.0), (0.05, -3.0)]
    poses = np.tile(home, (len(cases), 1))
    rates = np.zeros((len(cases), 6))
    accels = np.zeros((len(cases), 6))
    rates[:, 2] = [c[0] for c in cases]
    accels[:, 2] = [c[1] for c in cases]
    ff = ffm.pressure_feedforward(platform, poses, rates, accels, legs='none')
    assert ff.shape == (4, 6, 2)
    for k, (zd, zdd) in enumerate(cases):
        force = M_P * (G + zdd) / (6 * n_z)
        ldot = n_z * zd
        np.testing.assert_allclose(ff[k, :, 1], ldot, rtol=1e-4, atol=1e-15)
        np.testing.assert_allclose(ff[k, :, 0], _p_static(force) + B_VISC * ldot / AREA,
                                   rtol=1e-4)
    # moving down extends the legs, which must also push their friction: more pressure
    assert np.all(ff[0, :, 1] > 0) and np.all(ff[0, :, 0] > ff[1, :, 0])


def test_feedforward_leg_velocity_matches_lengths(platform):
    t = np.linspace(0.3, 1.7, 57)
    traj = tr.multi_sine(t, [('x', 0.05, 1.0), ('pitch', 0.1, 0.7), ('yaw', 0.2, 1.3)],
                         platform)
    ff = ffm.pressure_feedforward(platform, *traj, legs='exact')
    h = 1e-6
    lo = leg_lengths(platform.geometry, tr.multi_sine(
        t - h, [('x', 0.05, 1.0), ('pitch', 0.1, 0.7), ('yaw', 0.2, 1.3)], platform).poses)
    hi = leg_lengths(platform.geometry, tr.multi_sine(
        t + h, [('x', 0.05, 1.0), ('pitch', 0.1, 0.7), ('yaw', 0.2, 1.3)], platform).poses)
    np.testing.assert_allclose(ff[:, :, 1], (hi - lo) / (2 * h), atol=1e-8)
    l_d, ff2 = ffm.leg_references(platform, *traj, legs='exact')
    np.testing.assert_array_equal(ff2, ff)
    np.testing.assert_allclose(l_d, leg_lengths(platform.geometry, traj.poses))


def test_feedforward_leg_models_and_coulomb(platform):
    home = np.asarray(platform.geometry.home_pose)
    zero = np.zeros(6)
    p = {m: ffm.pressure_feedforward(platform, home, zero, zero, legs=m)[:, 0]
         for m in ('none', 'paper', 'exact')}
    # the legs' weight changes the static pressure by a few percent at most
    for m in ('paper', 'exact'):
        assert np.all(np.abs(p[m] - p['none']) < 0.05 * p['none'])
        assert np.any(p[m] != p['none'])
    coul = platform.replace(actuator__coulomb_friction_n=80.0)
    rates = np.zeros(6)
    rates[2] = -0.1
    base = ffm.pressure_feedforward(platform, home, rates, zero, legs='none')
    with_c = ffm.pressure_feedforward(coul, home, rates, zero, legs='none')
    hp = hydraulics.pack_hydraulics(coul)
    extra = np.array([hydraulics.friction_force(v, hp) for v in base[:, 1]]) \
        - B_VISC * base[:, 1]
    assert np.all(extra > 0)
    np.testing.assert_allclose(with_c[:, 0] - base[:, 0], extra / AREA, rtol=1e-9)


def test_feedforward_bad_input(platform):
    home = np.asarray(platform.geometry.home_pose)
    with pytest.raises(InputError):
        ffm.pressure_feedforward(platform, home, np.zeros(5), np.zeros(6))
    with pytest.raises(InputError):
        ffm.pressure_feedforward(platform, np.tile(home, (2, 1)), np.zeros((3, 6)),
                                 np.zeros((2, 6)))
    with pytest.raises(InputError):
        ffm.pressure_feedforward(platform, home, np.full(6, np.nan), np.zeros(6))
    with pytest.raises(InputError, match='legs'):
        ffm.pressure_feedforward(platform, home, np.zeros(6), np.zeros(6), legs='heavy')
