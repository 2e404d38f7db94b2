# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Linearisation of the coupled plant and its modes: consistency, stability, closed forms."""

import json
import math

import numpy as np
import pytest
from first_reconstruction import first_reconstruction
from scipy import signal
from scipy.spatial.transform import Rotation

from stewart_platform import hydraulics
from stewart_platform.errors import InputError
from stewart_platform.kinematics import leg_lengths
from stewart_platform.rotations import quaternion_multiply
from stewart_sim import linearize as lin
from stewart_sim.experiments import modes as modes_exp
from stewart_sim.plant import Plant

pytestmark = pytest.mark.model

#: docs/preset.md section 4.2: the six oil-spring modes of the hand method [Hz].
PARAMETERS_MD_HZ = (17.7, 17.7, 27.5, 34.3, 34.3, 39.3)


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


@pytest.fixture(scope='module')
def plant(platform):
    return Plant(platform, legs='exact')


@pytest.fixture(scope='module')
def operating_point(plant):
    return plant.equilibrium()


@pytest.fixture(scope='module')
def ss(plant, operating_point):
    x0, u0 = operating_point
    return lin.linearize(plant, x0, u0)


@pytest.fixture(scope='module')
def plant_modes(plant, ss):
    return lin.modes(ss, lin.pose_weights(plant))


def test_shapes_and_state_map(ss, operating_point):
    x0, _ = operating_point
    assert ss.A.shape == (30, 30) and ss.B.shape == (30, 6)
    assert ss.C.shape == (6, 30) and np.all(ss.D == 0.0)
    assert len(lin.TANGENT_STATE_NAMES) == 30
    assert np.allclose(lin.retract(x0, np.zeros(30)), x0)
    dx = np.zeros(30)
    dx[3:6] = [1e-3, -2e-3, 0.5e-3]
    x = lin.retract(x0, dx)
    rel = Rotation.from_quat(x[3:7]) * Rotation.from_quat(x0[3:7]).inv()
    assert np.allclose(rel.as_rotvec(), dx[3:6], atol=1e-12)


def test_tangent_rate_of_a_rotating_state(platform):
    # delta theta_dot = J_l^-1 omega: compare with a finite difference of the rotation vector
    x0 = np.zeros(31)
    x0[3:7] = [0.0, 0.0, 0.0, 1.0]
    dtheta = np.array([0.3, -0.2, 0.4])
    x = lin.retract(x0, np.concatenate([np.zeros(3), dtheta, np.zeros(24)]))
    omega = np.array([0.7, -0.4, 1.1])
    qdot = 0.5 * quaternion_multiply(np.concatenate([omega, [0.0]]), x[3:7])
    xdot = np.zeros(31)
    xdot[3:7] = qdot
    rate = lin.tangent_rate(x, xdot, dtheta)[3:6]
    h = 1e-6
    rot = Rotation.from_rotvec(h * omega) * Rotation.from_quat(x[3:7])
    fd = ((rot * Rotation.from_quat(x0[3:7]).inv()).as_rotvec() - dtheta) / h
    assert np.allclose(rate, fd, atol=1e-5)


def test_a_matrix_matches_a_second_step_size(plant, operating_point, ss):
    x0, u0 = operating_point
    ss2 = lin.linearize(plant, x0, u0, eps=1e-5)
    for m1, m2 in ((ss.A, ss2.A), (ss.B, ss2.B), (ss.C, ss2.C)):
        col = np.maximum(np.abs(m1).max(axis=0), 1e-300)
        assert np.max(np.abs(m1 - m2) / col) < 1e-6


def test_equilibrium_is_stable_and_modes_are_classified(platform, ss, plant_modes):
    eig = np.linalg.eigvals(ss.A)
    assert np.all(eig.real < 0.0), eig.real.max()
    kinds = [m.kind for m in plant_modes]
    assert kinds.count('oil-spring') == 6
    assert kinds.count('valve') == 6
    assert kinds.count('leg-drift') == 6
    valve = [m for m in plant_modes if m.kind == 'valve']
    act = platform.actuator
    for m in valve:     # the spool is driven by the command only: its modes are eq. 30's
        assert m.frequency_hz == pytest.approx(act.valve_frequency_hz, rel=1e-6)
        assert m.damping == pytest.approx(act.valve_damping, rel=1e-6)
    drift = [m for m in plant_modes if m.kind == 'leg-drift']
    assert max(m.frequency_hz for m in drift) < 0.01


def test_oil_spring_motions(plant_modes):
    oil = [m for m in plant_modes if m.kind == 'oil-spring']
    assert {oil[0].motion, oil[1].motion} == {'x', 'y'}
    assert oil[2].motion == 'yaw'
    assert {oil[3].motion, oil[4].motion} == {'roll', 'pitch'}
    assert oil[5].motion == 'z' and oil[5].motion_shares['z'] > 0.99
    assert oil[0].frequency_hz == pytest.approx(oil[1].frequency_hz, rel=1e-6)
    assert oil[3].frequency_hz == pytest.approx(oil[4].frequency_hz, rel=1e-6)


def test_parameters_md_method_reproduces_its_table(platform):
    hand = lin.oil_spring_modes(platform, 'parameters')
    for mode, ref in zip(hand, PARAMETERS_MD_HZ):
        assert mode.frequency_hz == pytest.approx(ref, rel=0.01)
    # heave closed form: omega = sqrt(k_h / (m_p / (6 cos^2 alpha) + m_rod))
    mass = lin.heave_modal_mass(platform, 'exact')['parameters']
    l_home = float(np.mean(leg_lengths(platform.geometry, platform.geometry.home_pose)))
    k_h = hydraulics.oil_stiffness(platform, l_home)
    assert hand[5].frequency_hz == pytest.approx(math.sqrt(k_h / mass) / (2 * math.pi),
                                                 rel=1e-9)
    # and xi = B / (2 A) sqrt(V_0 / (beta M)), the paper's formula
    act = platform.actuator
    xi = (act.viscous_friction / (2 * act.bore_area)
          * math.sqrt(hydraulics.oil_volume(platform, l_home) / (act.bulk_modulus * mass)))
    assert hand[5].damping == pytest.approx(xi, rel=1e-9)


def test_full_plant_heave_mode(platform, plant, operating_point, plant_modes):
    heave = [m for m in plant_modes if m.kind == 'oil-spring'][5]
    assert heave.frequency_hz == pytest.approx(39.3, rel=0.05)
    # closed form of the linearised leg with the valve's leakage K_c, at the heave modal mass:
    # l / X_v = (K_q / A) / (s (a2 s^2 + a1 s + a0))
    x0, _ = operating_point
    act = platform.actuator
    mass = lin.heave_modal_mass(platform, 'exact')['modal']
    k_c = hydraulics.operating_point(platform, float(np.mean(x0[13:19]))).k_c
    l_home = float(np.mean(plant.leg_outputs(x0)[0]))
    area, beta, b = act.bore_area, act.bulk_modulus, act.viscous_friction
    vol = hydraulics.oil_volume(platform, l_home)
    a2 = vol * mass / (beta * area ** 2)
    a1 = b * vol / (beta * area ** 2) + k_c * mass / area ** 2
    a0 = 1.0 + k_c * b / area ** 2
    assert heave.frequency_hz == pytest.approx(math.sqrt(a0 / a2) / (2 * math.pi), rel=2e-3)
    assert heave.damping == pytest.approx(a1 / (2 * math.sqrt(a0 * a2)), rel=5e-3)


def test_linear_model_matches_nonlinear_step(plant, operating_point, ss):
    x0, u0 = operating_point
    period = plant.control_period
    steps = 50                                  # 50 ms
    du = np.zeros(6)
    du[0] = 2e-3                                # 1 um of spool on leg A, inside the underlap
    states = plant.simulate(x0, np.tile(u0 + du, (steps, 1)))
    l0, _ = plant.leg_outputs(x0)
    dl_nl = np.array([plant.leg_outputs(x)[0] - l0 for x in states])
    t = np.arange(steps + 1) * period
    _, dl_lin, _ = signal.lsim(ss, np.tile(du, (steps + 1, 1)), t)
    scale = np.abs(dl_nl).max()
    assert scale > 1e-5                         # the step moved the legs (tens of um)
    assert np.abs(dl_nl[:, 0]).max() == scale   # leg A moves most
    assert np.max(np.abs(dl_lin - dl_nl)) < 0.01 * scale


def test_bad_input(platform, plant, operating_point):
    x0, u0 = operating_point
    bad = x0.copy()
    bad[13] = np.nan
    with pytest.raises(InputError, match='x0'):
        lin.linearize(plant, bad, u0)
    with pytest.raises(InputError, match='u0'):
        lin.linearize(plant, x0, u0[:5])
    with pytest.raises(InputError, match='eps'):
        lin.linearize(plant, x0, u0, eps=0.0)
    with pytest.raises(InputError, match='mass'):
        lin.oil_spring_modes(platform, 'heavy')


def test_modes_experiment(platform, tmp_path):
    summary = modes_exp.run(platform, tmp_path)
    data = json.loads((tmp_path / 'modes.json').read_text())
    assert data['experiment'] == 'modes'
    assert (tmp_path / 'modes.md').read_text().count('\n|') > 12
    rows = summary['oil_spring_table']
    assert len(rows) == 6
    for row in rows:
        # the legs' rotation adds inertia: every mode is lower with the exact mass matrix
        assert row['exact_mass_stiffness_hz'] < row['parameters_method_hz']
        # K_c stiffens and damps slightly; the valve does not shift the oil-spring modes
        assert 0.0 < row['coupling_effect_pct'] < 1.0
        assert row['full_plant_exact_damping'] > row['exact_mass_stiffness_damping']
        assert abs(row['parameters_vs_reference_pct']) < 1.0
    assert len(summary['full_plant']['exact']) == 18
