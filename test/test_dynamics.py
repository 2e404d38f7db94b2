# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Rigid-body dynamics (paper eq. 13, 14 and the exact two-body legs) against independent checks.

The references (``reference_dynamics``) are Newton-Euler and d'Alembert's principle written from
plain-numpy body positions; velocities and accelerations come from finite differences, never from
the library's Jacobians. Energy conservation, leg statics by moments, and the numbers of
``docs/preset.md`` sections 4.1-4.2 complete the picture.
"""

import math

import numpy as np
import pytest
import reference_dynamics as ref
import scipy.linalg
from first_reconstruction import first_reconstruction

from stewart_platform import dynamics as dyn
from stewart_platform import kinematics as kin
from stewart_platform.errors import InputError

pytestmark = pytest.mark.model

#: docs/preset.md 2.1 alternative: CoM 0.25 m below the joint plane; here also off-axis.
OFFSET_COM = (0.05, -0.03, -0.25)


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


@pytest.fixture(scope='module')
def offset_platform(platform):
    # a full inertia tensor too, so no term can hide behind a diagonal
    return platform.replace(platform__com_m=OFFSET_COM,
                            platform__inertia_kgm2=(30.0, 32.0, 35.0, 1.5, -2.0, 0.8))


def _trajectory(platform, scale=1.0):
    """A smooth 6-axis trajectory: distinct frequencies and phases, inside the stroke."""
    amp = scale * np.array([0.08, 0.06, 0.07, 0.15, 0.12, 0.20])
    freq = [0.9, 1.3, 1.7, 1.1, 0.7, 1.5]
    phase = [0.3, 1.9, 4.0, 2.2, 0.8, 5.5]
    return ref.Trajectory(platform.geometry.home_pose, amp, freq, phase)


TIMES = (0.05, 0.31, 0.62, 0.97, 1.43)


def _library_state(traj, t):
    """Pose and its (v, omega), (a, alpha) from the reference (differences of R)."""
    return traj.pose(t), traj.twist(t), traj.twist_dot(t)


# --------------------------------------------------------------------------- statics

def test_static_leg_forces_eq14_at_home(platform):
    """docs/preset.md 4.1: hanging at home every leg carries -272.5 N (tension)."""
    f14 = dyn.static_leg_forces(platform, legs='none')
    np.testing.assert_allclose(f14, -272.5, atol=1.0)
    # Independent: the six vertical components carry the weight, by symmetry equally.
    n = kin.inverse_kinematics(platform.geometry, platform.geometry.home_pose).directions
    per_leg = platform.body.mass * platform.gravity / 6.0 / n[:, 2]     # f n_z = -m g / 6
    np.testing.assert_allclose(f14, per_leg, rtol=1e-12)


@pytest.mark.parametrize('which', ['platform', 'offset_platform'])
@pytest.mark.parametrize('payload', [0.0, 80.0])
def test_heave_mass_is_the_platform_mass_seen_by_a_uniform_leg_motion(request, which, payload):
    """docs/preset.md 4.2's heave mass: with massless legs a uniform leg motion is a pure heave at
    home (``J e_z = -cos alpha 1``), whose kinetic energy is that of the translating platform
    whatever its CoM and inertia, so each leg carries ``1^T M_l 1 / 6 = m / (6 cos^2 alpha)`` of
    the leg-space mass matrix ``M_l = J^-T M J^-1``; the formula adds the sliding rod.
    """
    plat = request.getfixturevalue(which)
    home = plat.geometry.home_pose
    mass, _, jac = dyn.mass_matrix_and_bias(plat, home, np.zeros(6), legs='none',
                                            params=dyn.pack_params(plat, payload))
    jinv = np.linalg.inv(jac)
    one = np.ones(6)
    np.testing.assert_allclose(jac[:, 2], -kin.mean_leg_cosine(plat.geometry), rtol=1e-12)
    expected = one @ (jinv.T @ mass @ jinv) @ one / 6.0 + plat.legs.m_l
    assert dyn.heave_mass(plat, payload) == pytest.approx(expected, rel=1e-12)
    # tilted: cos alpha is the mean of |n_z| of the legs at that pose
    pose = home + np.array([0.0, 0.0, 0.0, 0.1, 0.0, 0.0])
    n_z = kin.inverse_kinematics(plat.geometry, pose).directions[:, 2]
    assert dyn.heave_mass(plat, payload, pose) == pytest.approx(
        (plat.body.mass + payload) / (6.0 * np.mean(np.abs(n_z)) ** 2) + plat.legs.m_l,
        rel=1e-12)


@pytest.mark.parametrize('payload', [0.0, 80.0])
def test_mode_mass_matrix_models(offset_platform, payload):
    """'parameters' (docs/preset.md 4.2): the kinetic energy of a twist is the platform's plus
    ``m_rod l_dot^2 / 2`` per leg, nothing else of the legs (``l_dot = J nu``); the leg models
    are the plant's mass matrix, so 'none' is the platform alone.
    """
    plat = offset_platform
    pose = plat.geometry.home_pose + np.array([0.01, -0.02, 0.03, 0.05, -0.03, 0.1])
    m_par, jac = dyn.mode_mass_matrix(plat, pose, payload_mass=payload)
    m_none, jac_none = dyn.mode_mass_matrix(plat, pose, mass_model='none', payload_mass=payload)
    np.testing.assert_allclose(jac, kin.jacobian(plat.geometry, pose), rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(jac_none, jac)
    rng = np.random.default_rng(3)
    for nu in rng.normal(size=(4, 6)):
        ke_rods = plat.legs.m_l * np.sum((jac @ nu) ** 2)
        assert nu @ m_par @ nu == pytest.approx(nu @ m_none @ nu + ke_rods, rel=1e-12)
    v = np.array([0.3, -0.2, 0.5, 0.0, 0.0, 0.0])                  # pure translation
    assert v @ m_none @ v == pytest.approx((plat.body.mass + payload) * v @ v, rel=1e-12)
    for legs in ('paper', 'exact'):
        m_legs, _ = dyn.mode_mass_matrix(plat, pose, mass_model=legs, payload_mass=payload)
        m_ref, _, _ = dyn.mass_matrix_and_bias(plat, pose, np.zeros(6), legs=legs,
                                               params=dyn.pack_params(plat, payload))
        np.testing.assert_array_equal(m_legs, m_ref)
    with pytest.raises(InputError, match='mass model'):
        dyn.mode_mass_matrix(plat, mass_model='heavy')


def test_static_operating_point_of_parameters_md(platform):
    """docs/preset.md 4.1: null pressure, flow gains, leakage and no-load flows follow from the
    static leg force and the preset's actuator values.
    """
    act = platform.actuator
    f = dyn.static_leg_forces(platform, legs='none')[0]
    A, a, ps, rho = act.bore_area, act.annulus_area, act.supply_pressure, act.density
    pc0 = (a * ps + f) / A                                   # A P_c0 - a P_s = f
    assert pc0 == pytest.approx(3.591e6, rel=1e-3)
    assert pc0 / ps == pytest.approx(0.521, abs=1e-3)
    assert (ps - pc0) == pytest.approx(3.30e6, rel=2e-3)
    kq = act.discharge_coefficient * act.port_width * math.sqrt(2 * (ps - pc0) / rho)
    assert kq == pytest.approx(1.853, rel=1e-3)
    # K_v = K_p K_q: 20 1/s (P only, usable) and 40 1/s (pressure feedback)
    assert platform.control.kp_p_only * kq == pytest.approx(20.0, rel=5e-3)
    assert platform.control.kp_pressure_feedback * kq == pytest.approx(40.0, rel=5e-3)
    cdw = act.discharge_coefficient * act.port_width
    leak = cdw * act.underlap * math.sqrt(2 * (ps - pc0) / rho) * 6e4          # L/min
    assert leak == pytest.approx(0.56, abs=0.01)
    q_out = cdw * (act.spool_max + act.underlap) * math.sqrt(2 * (ps - pc0) / rho)
    q_in = cdw * (act.spool_max + act.underlap) * math.sqrt(2 * pc0 / rho)
    assert q_out * 6e4 == pytest.approx(56.1, abs=0.1)
    assert q_in * 6e4 == pytest.approx(58.5, abs=0.1)
    assert q_out / A == pytest.approx(0.82, abs=0.005)
    assert q_in / A == pytest.approx(0.86, abs=0.005)


def _leg_weight_load_on_platform(platform, pose):
    """Force (6, 3) each leg's own weight puts on its platform joint, by statics of the leg.

    Leg i hangs between a base joint and a platform joint; its weights are m_u g at l_u and
    m_l g at l - l_l from the base joint. Moments about the base joint fix the joint force
    perpendicular to the leg: P_perp F = (l_u W_u + (l - l_l) W_l)_perp / l. Along the leg only
    the actuator couples rod and cylinder, so the rod's axial weight component W_l . n goes to the
    platform joint (the cylinder's goes to the base).
    """
    legs, geo = platform.legs, platform.geometry
    d, rot = ref.pose_to_dr(pose)
    pts = ref.Points(np.asarray(geo.b_b_i), np.asarray(geo.p_p_i), d, rot)
    g = np.array([0.0, 0.0, -platform.gravity])
    w_u, w_l = legs.m_u * g, legs.m_l * g
    out = np.empty((6, 3))
    for i in range(6):
        n, ln = pts.n[i], pts.length[i]
        moment_arm_sum = legs.l_u * w_u + (ln - legs.l_l) * w_l
        perp = (moment_arm_sum - n * (n @ moment_arm_sum)) / ln
        out[i] = perp + n * (n @ w_l)
    return out, pts.r


@pytest.mark.parametrize('offset', [np.zeros(6), np.array([0.1, -0.05, 0.08, 0.1, -0.15, 0.3])])
def test_eq13_adds_the_leg_weight_share_carried_by_the_platform_joints(platform, offset):
    """At rest, J^T (f13 - f14) is the wrench that lifts the legs' weight share off the platform
    joints: -sum_i [E_i; r_i x E_i], E_i from moments about each base joint.
    """
    pose = np.asarray(platform.geometry.home_pose) + offset
    f14 = dyn.static_leg_forces(platform, pose, legs='none')
    f13 = dyn.static_leg_forces(platform, pose, legs='paper')
    jac = kin.jacobian(platform.geometry, pose)
    extra = jac.T @ (f13 - f14)
    load, r = _leg_weight_load_on_platform(platform, pose)
    want = -np.concatenate([load.sum(axis=0), np.cross(r, load).sum(axis=0)])
    np.testing.assert_allclose(extra, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
    share = extra[2]
    total = 6 * (platform.legs.m_u + platform.legs.m_l) * platform.gravity
    assert 0.0 < share < total
    assert total == pytest.approx(6 * 15 * 9.81)
    if not offset.any():
        assert np.all(f13 < f14)                       # more tension
    # at rest the exact legs hold the same forces (all neglected terms are inertial)
    np.testing.assert_allclose(dyn.static_leg_forces(platform, pose, legs='exact'), f13,
                               rtol=1e-12, atol=1e-9)


# ------------------------------------------------------------------------ eq. 14 vs Newton-Euler

@pytest.mark.parametrize('which', ['default', 'offset'])
def test_eq14_matches_newton_euler(platform, offset_platform, which):
    """F = J^-T [m (a_c - g); I_b alpha + omega x I_b omega + r_c x F] with a_c, omega, alpha
    all from differences of positions and rotation matrices.
    """
    plat = platform if which == 'default' else offset_platform
    bod = ref.Bodies(plat)
    traj = _trajectory(plat)
    for t in TIMES:
        pose, nu, nud = _library_state(traj, t)
        assert kin.in_workspace(plat.geometry, pose)
        d, rot = traj.dr(t)
        want = np.linalg.solve(bod.jacobian(d, rot).T, ref.platform_wrench(bod, traj, t))
        got = dyn.inverse_dynamics(plat, pose, nu, nud, legs='none')
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6 * np.abs(want).max())


# --------------------------------------------------------------------------- exact legs

@pytest.fixture(scope='module')
def exact_cases(platform, offset_platform):
    """Reference generalized forces and leg motion at a few trajectory samples (computed once)."""
    cases = []
    for plat in (platform, offset_platform):
        bod = ref.Bodies(plat)
        traj = _trajectory(plat)
        for t in TIMES[:3]:
            q_ref, lm = ref.generalized_force_exact(bod, traj, t)
            cases.append((plat, bod, traj, t, q_ref, lm))
    return cases


def test_exact_legs_match_dalembert_reference(exact_cases):
    """'exact' = d'Alembert with the platform and, per leg, a slender cylinder (CoM b_i + l_u n_i)
    and rod (CoM at platform joint - l_l n_i), inertia i_u, i_l perpendicular to the axis and none
    about it, all turning with omega_i = n x n_dot. f = J^-T Q.
    """
    for plat, _bod, traj, t, q_ref, lm in exact_cases:
        pose, nu, nud = _library_state(traj, t)
        want = np.linalg.solve(lm.jac.T, q_ref)
        got = dyn.inverse_dynamics(plat, pose, nu, nud, legs='exact')
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-6 * np.abs(want).max())
        # the legs matter at this level of accuracy: exact differs from eq. 14 clearly
        f14 = dyn.inverse_dynamics(plat, pose, nu, nud, legs='none')
        assert np.abs(got - f14).max() > 1e3 * 1e-6 * np.abs(want).max()


def test_paper_differs_from_exact_by_the_rod_axial_terms(exact_cases):
    """Eq. 13 ('paper') writes each leg's inertia as (I_u + I_l(l)) alpha_i about the base joint
    and its gravity through h_il, h_iu. With the rod CoM at s = l - l_l along n from the base
    joint, d'Alembert for the rod gives, per leg,

        m_l h_l^T (a_l - g) = m_l J_i^T (l_ddot - s |omega_i|^2) + 2 m_l s l_dot t_i^T omega_i
                              + m_l s^2 t_i^T alpha_i - m_l h_l^T g,

    (using h_l = n J_i + s N_i, N_i^T x = t_i^T (n x x), n . n_ddot = -|omega_i|^2). Eq. 13 keeps
    only the last two terms: it neglects the rod's axial inertia, centripetal and Coriolis terms,
    so f_exact - f_paper = J^-T sum_i m_l [J_i^T (l_ddot_i - s_i |omega_i|^2)
    + 2 s_i l_dot_i t_i^T omega_i]. The cylinder (fixed distance l_u) loses nothing. Checked
    with leg motion from differences of positions; what remains is at difference accuracy.
    """
    for plat, bod, traj, t, q_ref, lm in exact_cases:
        pose, nu, nud = _library_state(traj, t)
        f_exact = dyn.inverse_dynamics(plat, pose, nu, nud, legs='exact')
        f_paper = dyn.inverse_dynamics(plat, pose, nu, nud, legs='paper')
        neglected = np.linalg.solve(lm.jac.T, ref.paper_minus_exact_terms(bod, lm))
        assert np.abs(neglected).max() > 0.5          # newtons: the test has something to see
        np.testing.assert_allclose(f_exact - f_paper, neglected, rtol=0,
                                   atol=1e-6 * np.abs(neglected).max())
        # and eq. 13 plus the neglected terms is the full d'Alembert reference
        want = np.linalg.solve(lm.jac.T, q_ref)
        np.testing.assert_allclose(f_paper + neglected, want, rtol=0,
                                   atol=1e-6 * np.abs(want).max())


# --------------------------------------------------------------------------- energy, power

def test_energy_matches_plain_body_sums(platform, offset_platform):
    for plat in (platform, offset_platform):
        bod = ref.Bodies(plat)
        traj = _trajectory(plat)
        for t in TIMES[:3]:
            pose, nu, _ = _library_state(traj, t)
            d, rot = traj.dr(t)
            pts = bod.points(d, rot)
            v_c = ref.d1(lambda s: bod.points(*traj.dr(s)).com, t)
            omega = traj.omega(t)
            i_b = rot @ bod.i_p @ rot.T
            kin_p = 0.5 * bod.m * v_c @ v_c + 0.5 * omega @ i_b @ omega
            pot_p = -bod.m * bod.g_vec @ pts.com
            ke, pe = dyn.energy(plat, pose, nu, legs='none')
            assert ke == pytest.approx(kin_p, rel=1e-8)
            assert pe == pytest.approx(pot_p, rel=1e-10)
            v_u = ref.d1(lambda s: bod.points(*traj.dr(s)).cyl, t)
            v_l = ref.d1(lambda s: bod.points(*traj.dr(s)).rod, t)
            w_i = np.cross(pts.n, ref.d1(lambda s: bod.points(*traj.dr(s)).n, t))
            kin_legs = (0.5 * bod.m_u * np.sum(v_u ** 2) + 0.5 * bod.m_l * np.sum(v_l ** 2)
                        + 0.5 * (bod.i_u + bod.i_l) * np.sum(w_i ** 2))
            pot_legs = -bod.m_u * bod.g_vec @ pts.cyl.sum(0) - bod.m_l * bod.g_vec @ pts.rod.sum(0)
            ke, pe = dyn.energy(plat, pose, nu, legs='exact')
            assert ke == pytest.approx(kin_p + kin_legs, rel=1e-8)
            assert pe == pytest.approx(pot_p + pot_legs, rel=1e-10)


def _power_residuals(plat, legs, energy_legs):
    """Max |sum(f l_dot) - dE/dt| along the trajectory, and the power scale."""
    traj = _trajectory(plat)
    geo = plat.geometry

    def twist(s):
        return dyn.euler_rates_to_twist(traj.pose(s), traj.rate(s), traj.accel(s))

    def total_energy(s):
        ke, pe = dyn.energy(plat, traj.pose(s), twist(s)[0], legs=energy_legs)
        return ke + pe

    worst, scale = 0.0, 0.0
    for t in np.linspace(0.0, 2.0, 9):
        nu, nud = twist(t)
        f = dyn.inverse_dynamics(plat, traj.pose(t), nu, nud, legs=legs)
        l_dot = ref.d1(lambda s: kin.leg_lengths(geo, traj.pose(s)), t)
        power = f @ l_dot
        worst = max(worst, abs(power - ref.d1(total_energy, t)))
        scale = max(scale, np.abs(f * l_dot).max())
    return worst, scale


@pytest.mark.parametrize('which', ['default', 'offset'])
def test_power_balance(platform, offset_platform, which):
    """sum(f l_dot) = dE/dt for eq. 14 (massless legs) and for the exact legs; eq. 13 violates it
    by the power of the terms it neglects, orders of magnitude above the exact model's residual.
    """
    plat = platform if which == 'default' else offset_platform
    res_none, scale = _power_residuals(plat, 'none', 'none')
    res_exact, scale_exact = _power_residuals(plat, 'exact', 'exact')
    res_paper, _ = _power_residuals(plat, 'paper', 'exact')
    assert scale > 10.0 and scale_exact > 10.0              # watts: a real motion
    assert res_none < 1e-7 * scale
    assert res_exact < 1e-7 * scale_exact
    assert res_paper > 1e-3 * scale_exact
    assert res_exact < 1e-4 * res_paper


# --------------------------------------------------------------------------- M, h

def test_mass_matrix_properties(platform, offset_platform):
    rng = np.random.default_rng(11)
    for plat in (platform, offset_platform):
        geo = plat.geometry
        poses = geo.home_pose + rng.uniform(-0.15, 0.15, size=(6, 6))
        poses = poses[kin.in_workspace(geo, poses)]
        assert len(poses) >= 3
        bod = ref.Bodies(plat)
        for pose in poses:
            d, rot = ref.pose_to_dr(pose)
            masses = {}
            for legs in ('none', 'paper', 'exact'):
                m, h, j = dyn.mass_matrix_and_bias(plat, pose, np.zeros(6), legs=legs)
                np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
                assert np.linalg.eigvalsh(m).min() > 0.0
                np.testing.assert_allclose(j, kin.jacobian(geo, pose), rtol=0, atol=1e-14)
                masses[legs] = m
            # the rod's axial mass: M_exact - M_paper = sum_i m_l J_i^T J_i
            jac = bod.jacobian(d, rot)
            axial = plat.legs.m_l * jac.T @ jac
            np.testing.assert_allclose(masses['exact'] - masses['paper'], axial, rtol=0,
                                       atol=1e-8 * np.abs(axial).max())
            # 0.5 nu^T M nu is the kinetic energy written from the bodies
            for _ in range(3):
                nu = rng.normal(size=6) * [0.3, 0.3, 0.3, 0.5, 0.5, 0.5]
                ke_none, _ = dyn.energy(plat, pose, nu, legs='none')
                ke_exact, _ = dyn.energy(plat, pose, nu, legs='exact')
                assert 0.5 * nu @ masses['none'] @ nu == pytest.approx(ke_none, rel=1e-12)
                assert 0.5 * nu @ masses['exact'] @ nu == pytest.approx(ke_exact, rel=1e-10)


def test_mass_matrix_and_bias_reproduce_inverse_dynamics(offset_platform):
    """M nu_dot + h = J^T f with f from inverse_dynamics, for every leg model."""
    plat = offset_platform
    traj = _trajectory(plat)
    for t in TIMES[:3]:
        pose, nu, nud = _library_state(traj, t)
        for legs in ('none', 'paper', 'exact'):
            m, h, j = dyn.mass_matrix_and_bias(plat, pose, nu, legs=legs)
            f = dyn.inverse_dynamics(plat, pose, nu, nud, legs=legs)
            np.testing.assert_allclose(m @ nud + h, j.T @ f, rtol=1e-10, atol=1e-8)
            # h is velocity dependent: at rest it is gravity only
            _, h0, _ = dyn.mass_matrix_and_bias(plat, pose, np.zeros(6), legs=legs)
            np.testing.assert_allclose(h0, j.T @ dyn.static_leg_forces(plat, pose, legs=legs),
                                       rtol=1e-10, atol=1e-8)


def test_oil_spring_modes_of_parameters_md(platform):
    """docs/preset.md 4.2: K = k_h J^T J against M_platform + m_rod J^T J at home."""
    act, geo = platform.actuator, platform.geometry
    v0 = act.bore_area * (1.25 - act.zero_volume_length(geo.l_min))
    k_h = act.bulk_modulus * act.bore_area ** 2 / v0
    assert k_h == pytest.approx(2.32e6, rel=2e-3)
    for com, want in (((0.0, 0.0, 0.0), [17.7, 17.7, 27.5, 34.3, 34.3, 39.3]),
                      ((0.0, 0.0, -0.25), [18.9, 18.9, 27.5, 32.1, 32.1, 39.3])):
        plat = platform.replace(platform__com_m=com)
        m, _, j = dyn.mass_matrix_and_bias(plat, geo.home_pose, np.zeros(6), legs='none')
        lam = scipy.linalg.eigh(k_h * j.T @ j, m + plat.legs.m_l * j.T @ j, eigvals_only=True)
        np.testing.assert_allclose(np.sqrt(lam) / (2 * np.pi), want, atol=0.06)


# --------------------------------------------------------------------------- batching, Euler rates

def test_batch_equals_single_calls(offset_platform):
    plat = offset_platform
    traj = _trajectory(plat)
    ts = np.linspace(0.0, 1.5, 7)
    poses = np.array([traj.pose(t) for t in ts])
    nu, nud = dyn.euler_rates_to_twist(poses, np.array([traj.rate(t) for t in ts]),
                                       np.array([traj.accel(t) for t in ts]))
    assert nu.shape == nud.shape == (7, 6)
    for legs in ('none', 'paper', 'exact'):
        batch = dyn.inverse_dynamics(plat, poses, nu, nud, legs=legs)
        assert batch.shape == (7, 6)
        for k in range(7):
            single = dyn.inverse_dynamics(plat, poses[k], nu[k], nud[k], legs=legs)
            assert single.shape == (6,)
            np.testing.assert_allclose(batch[k], single, rtol=1e-14, atol=1e-10)
    ke, pe = dyn.energy(plat, poses, nu)
    assert ke.shape == pe.shape == (7,)
    for k in range(7):
        ke1, pe1 = dyn.energy(plat, poses[k], nu[k])
        assert isinstance(ke1, float)
        assert ke1 == pytest.approx(ke[k], rel=1e-14) and pe1 == pytest.approx(pe[k], rel=1e-14)


def test_payload_mass_is_a_point_mass_at_the_com(offset_platform):
    plat = offset_platform
    traj = _trajectory(plat)
    pose, nu, nud = _library_state(traj, 0.4)
    heavier = plat.replace(platform__mass_kg=plat.body.mass + 80.0)
    for legs in ('none', 'exact'):
        np.testing.assert_allclose(
            dyn.inverse_dynamics(plat, pose, nu, nud, legs=legs, payload_mass=80.0),
            dyn.inverse_dynamics(heavier, pose, nu, nud, legs=legs), rtol=1e-12, atol=1e-9)


def test_euler_rates_to_twist_matches_differences_of_r(platform):
    traj = _trajectory(platform, scale=2.0)            # large angles: the map is nonlinear
    for t in np.linspace(0.0, 2.0, 11):
        nu, nud = dyn.euler_rates_to_twist(traj.pose(t), traj.rate(t), traj.accel(t))
        np.testing.assert_allclose(nu[:3], traj.rate(t)[:3], rtol=0, atol=0)
        np.testing.assert_allclose(nud[:3], traj.accel(t)[:3], rtol=0, atol=0)
        np.testing.assert_allclose(nu[3:], traj.omega(t), rtol=0, atol=1e-8)

        def omega_lib(s):
            return dyn.euler_rates_to_twist(traj.pose(s), traj.rate(s), traj.accel(s))[0][3:]
        want = ref.d1(omega_lib, t)
        np.testing.assert_allclose(nud[3:], want, rtol=0, atol=1e-8 * max(1.0, np.abs(want).max()))


# --------------------------------------------------------------------------- bad input

def test_bad_input_raises_input_error(platform):
    home = np.asarray(platform.geometry.home_pose, dtype=float)
    z = np.zeros(6)
    with pytest.raises(InputError, match='rows'):
        dyn.inverse_dynamics(platform, np.stack([home, home, home]), np.zeros((2, 6)),
                             np.zeros((3, 6)))
    with pytest.raises(InputError, match='twist_dots'):
        dyn.inverse_dynamics(platform, np.stack([home, home]), np.zeros((2, 6)), z[:5])
    with pytest.raises(InputError, match='non-finite'):
        dyn.inverse_dynamics(platform, home, [0, 0, np.nan, 0, 0, 0], z)
    with pytest.raises(InputError, match='non-finite'):
        dyn.inverse_dynamics(platform, home, z, [0, 0, 0, np.inf, 0, 0])
    with pytest.raises(InputError, match='non-finite'):
        dyn.inverse_dynamics(platform, home + [np.nan, 0, 0, 0, 0, 0], z, z)
    with pytest.raises(InputError, match='legs must be one of'):
        dyn.inverse_dynamics(platform, home, z, z, legs='rigid')
    with pytest.raises(InputError, match='legs must be one of'):
        dyn.mass_matrix_and_bias(platform, home, z, legs='Exact')
    with pytest.raises(InputError, match='legs must be one of'):
        dyn.static_leg_forces(platform, legs=None)
    with pytest.raises(InputError, match='non-finite'):
        dyn.mass_matrix_and_bias(platform, home, [np.nan] * 6)
    with pytest.raises(InputError, match='same shape'):
        dyn.euler_rates_to_twist(np.stack([home, home]), z, z)
    with pytest.raises(InputError, match='shape'):
        dyn.euler_rates_to_twist(home, z[:4], z)
    with pytest.raises(InputError, match='rows'):
        dyn.energy(platform, np.stack([home, home]), np.zeros((3, 6)))
    with pytest.raises(InputError, match='legs must be one of'):
        dyn.energy(platform, home, z, legs='bogus')
    assert issubclass(InputError, ValueError)


def test_mass_matrix_and_bias_rejects_batches(platform):
    home = np.asarray(platform.geometry.home_pose, dtype=float)
    with pytest.raises(InputError):
        dyn.mass_matrix_and_bias(platform, np.stack([home, home + 0.1]), np.zeros((2, 6)))
    with pytest.raises(InputError):
        dyn.mass_matrix_and_bias(platform, home, np.zeros((3, 6)))
