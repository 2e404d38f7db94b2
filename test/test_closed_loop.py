# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The closed-loop harness: command delay and hold, convergence, static offsets, input checks."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from first_reconstruction import first_reconstruction

from stewart_control.feedforward import pressure_feedforward
from stewart_control.laws import make_law
from stewart_platform.errors import InputError
from stewart_platform.kinematics import leg_lengths
from stewart_sim.closed_loop import run_closed_loop
from stewart_sim.plant import Plant, pose_of_state
from stewart_sim.single_leg import SingleLegPlant

pytestmark = pytest.mark.model

# Hand values of the default preset (docs/preset.md section 2)
AREA = math.pi / 4 * 0.0381 ** 2
ANNULUS = AREA - math.pi / 4 * 0.0254 ** 2
P_S = 6.895e6
BETA = 0.7e9
L_ZERO = 0.95 - 5.0e-5 / AREA
UNDERLAP = 5e-6
RHO = 870.0
K_OR = 0.61 * 0.03485 * math.sqrt(2.0 / RHO)     # C_d w sqrt(2 / rho)
P_CR = 2e5                                       # laminar regularisation of the orifice


def _sqrt_reg(dp):
    return dp / (dp * dp + P_CR * P_CR) ** 0.25


def null_spool(p_c):
    """Spool at zero flow inside the lap: U (sqrt(P_c) - sqrt(P_s - P_c)) / (sum) [m]."""
    s1, s2 = _sqrt_reg(P_S - p_c), _sqrt_reg(p_c)
    return UNDERLAP * (s2 - s1) / (s1 + s2)


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


@pytest.fixture(scope='module')
def leg(platform):
    return SingleLegPlant(platform)


@pytest.fixture(scope='module')
def p_c0():
    # the single leg carries the platform's static share: f = -m g l_home / (6 h0) = -272.5 N
    force = -140.0 * 9.81 * 1.25 / (6 * 1.0501)
    return (force + ANNULUS * P_S) / AREA


# -- the harness's timing contract, on a recording stub -----------------------------------------

class _StubPlant:
    """Two 'legs' whose state is the sum of the commands received; records each command."""

    n_legs = 2
    control_period = 1e-3

    def __init__(self, delay=1):
        self.platform = SimpleNamespace(control=SimpleNamespace(delay_samples=delay))
        self.received = []

    def equilibrium(self):
        return np.zeros(2), np.array([0.25, -0.5])

    def leg_state(self, x):
        return np.column_stack([x, np.zeros(2), np.full(2, 1e6)])

    def spool(self, x):
        return x.copy()

    def step_zoh(self, x, u):
        self.received.append(np.array(u, dtype=float))
        x += u
        return x


class _CountingLaw:
    """Returns (k, -k) / 1000 at its k-th update: each command is traceable to its sample."""

    n_legs = 2

    def __init__(self):
        self.k = 0
        self.fault = np.zeros(2, dtype=bool)

    def reset(self):
        self.k = 0

    def update(self, setpoint, measured, feedforward=None):
        self.k += 1
        return np.array([self.k, -self.k], dtype=float) / 1000.0


@pytest.mark.parametrize('delay', [0, 1, 2, 3])
def test_command_delay_and_hold(delay):
    plant = _StubPlant()
    law = _CountingLaw()
    res = run_closed_loop(plant, law, np.zeros((10, 2)), delay=delay)
    k = np.arange(10)
    np.testing.assert_array_equal(res.command[:, 0], (k + 1) / 1000.0)
    u0 = plant.equilibrium()[1]
    for i in range(10):
        expected = u0 if i < delay else res.command[i - delay]
        np.testing.assert_array_equal(res.applied[i], expected)
        np.testing.assert_array_equal(plant.received[i], expected)   # what the plant got
    # the state at sample k is the sum of what was applied before it
    np.testing.assert_allclose(res.length[1:], np.cumsum(res.applied, axis=0)[:-1])
    np.testing.assert_allclose(res.t, k * 1e-3)


def test_default_delay_comes_from_the_preset():
    for delay in (0, 2):
        plant = _StubPlant(delay=delay)
        res = run_closed_loop(plant, _CountingLaw(), np.zeros((5, 2)), u0=np.array([7.0, 8.0]))
        np.testing.assert_array_equal(res.applied[:delay], np.tile([7.0, 8.0], (delay, 1)))
        np.testing.assert_array_equal(res.applied[delay:], res.command[:5 - delay])


def test_bad_arguments(platform, leg):
    stub = _StubPlant()
    law = _CountingLaw()
    for setpoints in (np.zeros(10), np.zeros((10, 3)), np.zeros((2, 10, 2))):
        with pytest.raises(InputError, match='setpoints'):
            run_closed_loop(stub, law, setpoints)
    with pytest.raises(InputError, match='legs'):
        run_closed_loop(leg, make_law('p', platform), np.full((5, 1), 1.25))
    with pytest.raises(InputError, match='feedforward'):
        run_closed_loop(stub, law, np.zeros((5, 2)), feedforward=np.zeros((5, 2)))
    with pytest.raises(InputError, match='feedforward'):
        run_closed_loop(stub, law, np.zeros((5, 2)), feedforward=np.zeros((4, 2, 2)))
    for delay in (-1, 1.5, True):
        with pytest.raises(InputError, match='delay'):
            run_closed_loop(stub, law, np.zeros((5, 2)), delay=delay)
    for u0 in (np.zeros(3), np.array([np.nan, 0.0])):
        with pytest.raises(InputError, match='u0'):
            run_closed_loop(stub, law, np.zeros((5, 2)), u0=u0)


# -- the single cylinder ------------------------------------------------------------------------

def test_single_leg_equilibrium(leg, p_c0):
    s0, u0 = leg.equilibrium()
    assert s0[0] == 1.25 and s0[1] == 0.0
    assert s0[2] == pytest.approx(p_c0, rel=2e-4)          # 3.591 MPa
    assert s0[3] == pytest.approx(null_spool(p_c0), rel=1e-3)
    assert u0[0] == pytest.approx(s0[3] / 0.5e-3)


@pytest.mark.parametrize('delay', [0, 1, 2])
def test_single_leg_p_converges(platform, leg, p_c0, delay):
    """Plain P at rest: X_v = K_p A e must equal the null spool, so e = x_null / (K_p A)."""
    law = make_law('p', platform, n_legs=1)
    l_d = 1.26
    res = run_closed_loop(leg, law, np.full((800, 1), l_d), delay=delay)
    expected = null_spool(p_c0) / (law.kp * AREA)          # +8.5 um
    assert expected == pytest.approx(8.5e-6, abs=0.1e-6)
    assert res.error[-1, 0] == pytest.approx(expected, abs=0.2e-6)
    assert abs(res.leg_state[-1, 0, 1]) < 1e-6             # at rest
    assert res.leg_state[-1, 0, 2] == pytest.approx(p_c0, rel=2e-4)
    assert not res.fault.any()


def test_single_leg_pressure_feedback_offset(platform, leg, p_c0):
    """Eq. 39 at rest: l - l_d = -(l_d - L) P_c0 / beta - x_null / (K_p A), about -1.82 mm."""
    law = make_law('pressure_feedback', platform, n_legs=1)
    l_d = 1.26
    res = run_closed_loop(leg, law, np.full((800, 1), l_d))
    expected = -(l_d - L_ZERO) * p_c0 / BETA - null_spool(p_c0) / (law.kp * AREA)
    assert expected == pytest.approx(-1.82e-3, abs=0.01e-3)
    assert -res.error[-1, 0] == pytest.approx(expected, abs=2e-6)
    # the model-based form, fed the static pressure, removes the offset
    mb = make_law('model_based', platform, n_legs=1, kq=1.853)
    ff = np.tile([[p_c0, 0.0]], (800, 1, 1))
    res_mb = run_closed_loop(leg, mb, np.full((800, 1), l_d), feedforward=ff)
    assert res_mb.error[-1, 0] == pytest.approx(null_spool(p_c0) / (mb.kp * AREA), abs=1e-6)


def test_single_leg_p_ramp_following_error(platform, leg, p_c0):
    """A ramp at v: Q = A v needs X_v = A v / (K_or sqrt(P_s - P_c)) - U outside the lap.

    P: e = X_v / (K_p A) = 2.13 mm at 0.05 m/s; the underlap's -U / (K_p A) = -0.41 mm is in it.
    """
    law = make_law('p', platform, n_legs=1)
    v = 0.05
    t = np.arange(600) * 1e-3
    res = run_closed_loop(leg, law, (1.25 + v * t)[:, None])
    p_c = p_c0 + 2000.0 * v / AREA                          # friction B v on top of the load
    x_v = AREA * v / (K_OR * _sqrt_reg(P_S - p_c)) - UNDERLAP
    expected = x_v / (law.kp * AREA)
    assert expected == pytest.approx(2.13e-3, abs=0.01e-3)
    assert res.leg_state[-1, 0, 1] == pytest.approx(v, rel=1e-4)
    assert res.leg_state[-1, 0, 2] == pytest.approx(p_c, rel=1e-3)
    assert res.error[-1, 0] == pytest.approx(expected, abs=0.5e-6)


# -- the platform -------------------------------------------------------------------------------

@pytest.mark.parametrize('name', ['p', 'model_based'])
def test_platform_holds_home(platform, name):
    plant = Plant(platform, legs='exact')
    home = np.asarray(platform.geometry.home_pose)
    l_home = leg_lengths(platform.geometry, home)
    x0, _ = plant.equilibrium()
    k = 300
    kw = dict(kq=1.853) if name == 'model_based' else {}
    law = make_law(name, platform, **kw)
    ff = None
    if name == 'model_based':
        static = pressure_feedforward(platform, home, np.zeros(6), np.zeros(6), legs='exact')
        ff = np.tile(static, (k, 1, 1))
        np.testing.assert_allclose(static[:, 0], x0[13:19], rtol=1e-12)
    res = run_closed_loop(plant, law, np.tile(l_home, (k, 1)), feedforward=ff,
                          record_states=True)
    # every leg settles where its spool is at null: e = x_null(P_c0) / (K_p A), a few um
    expected = np.array([null_spool(p) for p in x0[13:19]]) / (law.kp * AREA)
    assert np.all(np.abs(expected) < 10e-6)
    np.testing.assert_allclose(res.error[-1], expected, atol=0.1e-6)
    assert np.max(np.abs(res.length - l_home)) < 10e-6
    pose = pose_of_state(res.states)
    assert np.max(np.abs(pose[:, :3] - home[:3])) < 10e-6
    assert np.max(np.abs(pose[:, 3:] - home[3:])) < 1e-9     # symmetric: no rotation
    np.testing.assert_allclose(res.leg_state[-1, :, 2], x0[13:19], rtol=1e-5)
    assert not res.fault.any()
