# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The coupled nonlinear plant (6 electrohydraulic legs + 6-DOF rigid body) against physics.

Checks: static equilibrium pressures (eq. 13/14 with ``P_c = (f + a P_s) / A``); conservation of
kinetic + gravity + oil-compression + annulus energy with the valves shut and no friction; the
fixed-step RK4 integrator against a halved step and against scipy's Radau in a closed P loop; the
small-signal response against the paper's linear leg model (eq. 31) at the modal mass of heave;
the step-size guard, input validation, and batch simulation against single plants.
"""

import math

import numpy as np
import pytest
from first_reconstruction import first_reconstruction
from scipy.integrate import solve_ivp

from stewart_platform import dynamics as dyn
from stewart_platform import hydraulics as hyd
from stewart_platform.errors import InputError, WorkspaceError
from stewart_sim.plant import Plant, PlantBatch, StepSizeError, pose_of_state

pytestmark = pytest.mark.model

#: docs/preset.md 4.1: blind-end pressure hanging at home (platform only) [Pa].
P_C0 = 3.591e6
#: docs/preset.md 4.2: heave oil-spring mode [Hz].
F_HEAVE = 39.3


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


@pytest.fixture(scope='module')
def plant(platform):
    return Plant(platform, legs='exact')


def _lengths(plant, states):
    return np.array([plant.leg_outputs(x)[0] for x in np.atleast_2d(states)])


def _rhs_scales(platform):
    """Natural scale of each derivative (31,): g for accelerations, full-flow pressure rate, ..."""
    act = platform.actuator
    v0 = act.bore_area * (0.5 * (platform.geometry.l_min + platform.geometry.l_max)
                          - platform.geometry.l_min) + act.dead_volume
    q_full = act.discharge_coefficient * act.port_width * act.spool_max * math.sqrt(
        2.0 * act.supply_pressure / act.density)
    return np.concatenate([
        [1.0] * 3,                                   # d_dot [m/s]: a rate of 1 m/s
        [1.0] * 4,                                   # quaternion rate [1/s]
        [platform.gravity] * 3,                      # v_dot [m/s^2]
        [platform.gravity] * 3,                      # omega_dot [rad/s^2], g per metre
        [act.bulk_modulus / v0 * q_full] * 6,        # P_c_dot [Pa/s] at full flow
        [act.omega_e * act.spool_max] * 6,           # x_v_dot [m/s]
        [act.omega_e ** 2 * act.spool_max] * 6,      # x_v_ddot [m/s^2]
    ])


# --------------------------------------------------------------------------- equilibrium

def test_equilibrium_pressures_at_home(platform):
    """Hanging at home: P_c = 3.591 MPa (+/- 0.5 %) without legs (docs/preset.md 4.1).

    With the exact legs the pressure is ``(a P_s + f) / A``, f = static_leg_forces(legs='exact'):
    lower than without legs (the legs' weight adds tension), by less than the legs' full weight;
    the spool sits at the null of that pressure, and the command holds it there.
    """
    act = platform.actuator
    x_none, _ = Plant(platform, legs='none').equilibrium()
    np.testing.assert_allclose(x_none[13:19], P_C0, rtol=0.005)
    exact = Plant(platform, legs='exact')
    x0, u0 = exact.equilibrium()
    f = dyn.static_leg_forces(platform, legs='exact')
    expected = (act.annulus_area * act.supply_pressure + f) / act.bore_area
    np.testing.assert_allclose(x0[13:19], expected, rtol=1e-12)
    extra_tension = (x_none[13:19] - x0[13:19]) * act.bore_area
    assert np.all(extra_tension > 0.0)
    assert np.all(extra_tension < (platform.legs.m_u + platform.legs.m_l) * platform.gravity)
    hp = hyd.pack_hydraulics(platform)
    for i in range(6):
        assert abs(hyd.valve_flow(x0[19 + i], x0[13 + i], hp)) < 1e-15
    np.testing.assert_allclose(u0 * act.spool_max, x0[19:25], rtol=1e-15)
    # at rest: zero twist and spool velocity, home pose
    np.testing.assert_array_equal(x0[7:13], 0.0)
    np.testing.assert_array_equal(x0[25:31], 0.0)
    np.testing.assert_allclose(pose_of_state(x0), platform.geometry.home_pose, atol=1e-15)


@pytest.mark.parametrize('legs', ['none', 'paper', 'exact'])
@pytest.mark.parametrize('offset', [(0, 0, 0, 0, 0, 0), (0.1, 0, 0, 0, 0, 0.1),
                                    (-0.05, 0.08, 0.1, 0.1, -0.05, 0.0)])
def test_equilibrium_is_at_rest(platform, legs, offset):
    """``rhs(equilibrium, u0) ~ 0`` (each derivative < 1e-9 of its scale) at home and off home."""
    plant = Plant(platform, legs=legs)
    pose = platform.geometry.home_pose + np.array(offset, dtype=float)
    x0, u0 = plant.equilibrium(pose)
    np.testing.assert_allclose(pose_of_state(x0), pose, atol=1e-12)
    xdot = plant.rhs(0.0, x0, u0)
    rel = np.abs(xdot) / _rhs_scales(platform)
    assert rel.max() < 1e-9, f'largest residual at index {rel.argmax()}: {xdot[rel.argmax()]!r}'
    # not trivially zero: a 10 kPa pressure offset on one leg accelerates the platform
    x1 = x0.copy()
    x1[13] += 1e4
    assert np.abs(plant.rhs(0.0, x1, u0)[7:13]).max() > 1e-3


def test_equilibrium_holds_for_one_second(platform, plant):
    """Started at the equilibrium with u0 held for 1 s, every leg stays within 1 micrometre."""
    for pose in (None, platform.geometry.home_pose + np.array([0.1, 0, 0, 0, 0, 0.1])):
        x0, u0 = plant.equilibrium(pose)
        states = plant.simulate(x0, np.tile(u0, (1000, 1)))
        lengths = _lengths(plant, states)
        assert np.abs(lengths - lengths[0]).max() < 1e-6
        assert np.all(np.isfinite(states))


# --------------------------------------------------------------------------- energy

def test_energy_conserved_with_valves_shut(platform):
    """Valves shut, no friction: kinetic + potential + oil + annulus energy is constant.

    Zero flow exactly: a critically lapped valve (U = 0) with the spool at 0 and commanded to 0
    keeps both lands closed. Friction off (viscous B = 0, Coulomb 0). Started at the equilibrium
    with a twist and perturbed pressures, the platform rings on its six oil springs for 1 s.

    Energy: kinetic and gravity potential of platform and legs from ``dynamics.energy`` (exact
    legs, written from body velocities, not from the plant's mass matrix); per chamber with
    constant beta and ``V = A (l - l_min) + V_dead``: ``E_oil = -V (p + beta)`` (so
    ``dE/dt = -p dV/dt``); per annulus held at P_s: ``+a P_s l``. The drift is measured relative
    to the peak kinetic energy (the energy exchanged with the oil springs; the kinetic energy
    swings by most of it), not to the huge constant ``beta V``. At an eighth of the control
    period per RK4 step (RK4's energy error ~ h^5) it stays below 1e-6.
    """
    pl = platform.replace(valve__underlap_m=0.0, actuator__viscous_friction_nspm=0.0,
                          actuator__coulomb_friction_n=0.0)
    act, geo = pl.actuator, pl.geometry
    plant = Plant(pl, legs='exact', step_s=platform.control.sample_period / 8)
    x0, u0 = plant.equilibrium()
    np.testing.assert_array_equal(u0, 0.0)
    x0[7:13] = [0.04, -0.03, 0.1, 0.1, -0.08, 0.12]
    x0[13:19] += 2e5 * np.array([1.0, -2.0, 3.0, 0.5, -1.0, 2.0])
    states = plant.simulate(x0, np.zeros((1000, 6)))
    np.testing.assert_array_equal(states[:, 19:31], 0.0)       # valves stayed shut
    lengths = _lengths(plant, states)
    # preconditions: end stops out of contact, pressures inside (floor, P_s)
    assert lengths.min() > geo.l_min and lengths.max() < geo.l_max
    p = states[:, 13:19]
    assert p.min() > 10 * act.pressure_floor and p.max() < act.supply_pressure
    kinetic, potential = dyn.energy(pl, pose_of_state(states), states[:, 7:13], legs='exact')
    # oil and annulus energy relative to the start, written so the constant beta V cancels exactly
    vol = act.bore_area * (lengths - geo.l_min) + act.dead_volume
    d_len = lengths - lengths[0]
    oil = -(vol * p - vol[0] * p[0]) - act.bulk_modulus * act.bore_area * d_len
    annulus = act.annulus_area * act.supply_pressure * d_len
    total = kinetic + (potential - potential[0]) + oil.sum(axis=1) + annulus.sum(axis=1)
    scale = kinetic.max()
    assert kinetic.min() < 0.5 * scale                         # energy really is exchanged
    assert np.abs(oil.sum(axis=1)).max() > 0.1 * scale
    drift = np.abs(total - total[0]).max() / scale
    assert drift < 1e-6


# --------------------------------------------------------------------------- accuracy

def _p_loop(plant, x0, u0, advance, n):
    """Digital P loop ``u_k = u0 + K_p A (l_d,k - l_{k-1}) / X_max`` (one-sample delay).

    ``l_d``: each leg's equilibrium length plus a 1 mm sine (1-4 Hz, own phase) and a 0.5 mm step
    at 0.3 s, so every mode of the platform is excited. Returns the leg lengths (n + 1, 6).
    """
    pl = plant.platform
    gain = pl.control.kp_p_only * pl.actuator.bore_area / pl.actuator.spool_max
    l0, _ = plant.leg_outputs(x0)
    freqs = np.array([1.0, 1.5, 2.0, 2.5, 3.0, 4.0])
    phases = 1.1 * np.arange(6)
    x = x0.copy()
    l_prev = l0.copy()
    out = [l0]
    for k in range(n):
        t = k * plant.control_period
        l_d = l0 + 1e-3 * np.sin(2 * np.pi * freqs * t + phases) + 0.5e-3 * (t >= 0.3)
        u = u0 + gain * (l_d - l_prev)
        l_prev = plant.leg_outputs(x)[0]
        x = advance(x, u)
        out.append(plant.leg_outputs(x)[0])
    return np.array(out)


def test_halving_the_step_changes_legs_below_a_micrometre(platform, plant):
    """1 s closed P loop: the default step and half of it agree within 1 micrometre on every leg.

    The loop moves the legs by millimetres (so the check is not trivially satisfied).
    """
    half = Plant(platform, legs='exact', step_s=plant.step / 2)
    assert half.substeps == 2 * plant.substeps
    x0, u0 = plant.equilibrium()
    l_a = _p_loop(plant, x0, u0, lambda x, u: plant.step_zoh(x.copy(), u), 1000)
    l_b = _p_loop(half, x0, u0, lambda x, u: half.step_zoh(x.copy(), u), 1000)
    assert np.abs(l_a - l_a[0]).max() > 1e-3
    assert np.abs(l_a - l_b).max() < 1e-6


def test_rk4_agrees_with_radau(platform, plant):
    """1 s closed P loop: the plant's RK4 agrees with scipy Radau (rtol 1e-9) within 1 micrometre.

    Radau integrates ``plant.rhs`` over each control period separately with the ZOH input.
    """
    x0, u0 = plant.equilibrium()
    atol = np.array([1e-12] * 7 + [1e-10] * 6 + [1e-3] * 6 + [1e-13] * 6 + [1e-10] * 6)
    period = plant.control_period

    def radau(x, u):
        sol = solve_ivp(lambda t, y: plant.rhs(t, y, u), (0.0, period), x, method='Radau',
                        rtol=1e-9, atol=atol)
        assert sol.success
        return sol.y[:, -1]

    l_rk4 = _p_loop(plant, x0, u0, lambda x, u: plant.step_zoh(x.copy(), u), 1000)
    l_ref = _p_loop(plant, x0, u0, radau, 1000)
    assert np.abs(l_ref - l_ref[0]).max() > 1e-3
    assert np.abs(l_rk4 - l_ref).max() < 1e-6


# --------------------------------------------------------------------------- step guard

def test_step_guard(platform, plant):
    """A step above max_step, one that does not divide the period, or <= 0: StepSizeError."""
    assert issubclass(StepSizeError, ValueError)
    assert plant.step <= plant.max_step()
    assert plant.substeps * plant.step == pytest.approx(plant.control_period, rel=1e-12)
    too_big = 2.0 * plant.max_step()
    with pytest.raises(StepSizeError, match=f'{too_big:g}'):
        Plant(platform, step_s=too_big)
    bad = 0.3 * plant.control_period
    assert bad < plant.max_step()
    with pytest.raises(StepSizeError, match=f'{bad:g}'):
        Plant(platform, step_s=bad)
    for step in (0.0, -1e-4, math.nan):
        with pytest.raises(StepSizeError):
            Plant(platform, step_s=step)
    ok = Plant(platform, step_s=plant.control_period / 3)
    assert ok.substeps == 3 and ok.step == pytest.approx(plant.control_period / 3)


def test_stability_bounds_of_the_sub_stepping(platform, plant):
    """The per-period sub-stepping of both integrators: outside the lap (where the open land's
    ``K_c`` is the large one) the chamber pole bounds ``beta / V K_c`` of the linearised valve,
    the plant's bound is the largest of its legs',
    the step count keeps ``|lambda h| <= STABILITY`` with as few steps as that allows, and the
    structural bound holds the valve and the oil spring of V_dead against the mass.
    """
    from stewart_sim import plant as plant_mod
    from stewart_sim.single_leg import SingleLegPlant
    act, hp = platform.actuator, plant.params.hp
    rng = np.random.default_rng(5)
    x0, _ = plant.equilibrium()
    for _ in range(50):
        p_c = rng.uniform(act.tank_pressure + 1.5e6, act.supply_pressure - 1.5e6)
        x_v = rng.choice([-1.0, 1.0]) * rng.uniform(act.underlap, act.spool_max)
        u = rng.uniform(-1.5, 1.5)
        k_c = hyd.operating_point(platform, p_c, x_v).k_c
        bound = plant_mod.chamber_pole(p_c, x_v, u, hp)
        assert bound >= act.bulk_modulus / act.dead_volume * k_c * (1.0 - 1e-12)
        assert bound == plant_mod.chamber_pole(p_c, -x_v, -u, hp)        # symmetric in opening
    x = x0.copy()
    x[19:25] = rng.uniform(-1.0, 1.0, 6) * act.spool_max
    u = rng.uniform(-1.0, 1.0, 6)
    assert plant_mod.orifice_pole(x, u, hp) == max(
        plant_mod.chamber_pole(x[13 + i], x[19 + i], u[i], hp) for i in range(6))
    for lam in (10.0, 1e4, 2.6e4, 1e6):
        n = plant_mod.substep_count(1e-3, lam, 2)
        assert n >= 2 and lam * 1e-3 / n <= plant_mod.STABILITY * (1.0 + 1e-9)
        assert n == 2 or lam * 1e-3 / (n - 1) > plant_mod.STABILITY
    k_oil = act.bulk_modulus * act.bore_area ** 2 / act.dead_volume
    for mass in (1.0, 38.1, 1e4):
        lam = plant_mod.structural_pole(act, mass, k_oil)
        assert lam >= act.omega_e and lam >= math.sqrt(k_oil / mass)
        assert lam == max(act.omega_e, math.sqrt((k_oil + act.end_stop_stiffness) / mass)
                          + act.end_stop_damping / mass)
    assert SingleLegPlant(platform, mass=38.1).lam_fixed == plant_mod.structural_pole(act, 38.1,
                                                                                      k_oil)


def test_spool_acceleration_is_eq_30(platform):
    """``X_v_ddot = w_e^2 (u X_max - X_v) - 2 xi_e w_e X_v_dot`` with ``u`` clipped to [-1, 1]."""
    act = platform.actuator
    hp = hyd.pack_hydraulics(platform)
    we, xe, xm = act.omega_e, act.valve_damping, act.spool_max
    for u, x_v, xd in ((0.3, 1e-4, -0.02), (-2.0, 0.0, 0.0), (5.0, -xm, 0.1)):
        expected = we ** 2 * (min(max(u, -1.0), 1.0) * xm - x_v) - 2.0 * xe * we * xd
        assert hyd.spool_acceleration(u, x_v, xd, hp) == pytest.approx(expected, rel=1e-12)


# --------------------------------------------------------------------------- linear model

def _heave_mass(platform, legs):
    """Modal mass of heave per leg: ``1^T J^-T M J^-1 1 / 6`` (all legs moving together)."""
    mass, _, jac = dyn.mass_matrix_and_bias(platform, platform.geometry.home_pose, np.zeros(6),
                                            legs=legs)
    jinv = np.linalg.inv(jac)
    m_leg = jinv.T @ mass @ jinv
    one = np.ones(6)
    # by the 3-fold symmetry the uniform leg motion is a mode of the leg-space mass matrix
    np.testing.assert_allclose(m_leg @ one, (one @ m_leg @ one / 6) * one, rtol=1e-9)
    return one @ m_leg @ one / 6


def _fit_sine(t, y, omega):
    """Least-squares ``c0 + c1 t + a cos + b sin``; returns the phasor ``b + j a`` (sine = 1)."""
    basis = np.column_stack([np.ones_like(t), t - t.mean(), np.cos(omega * t),
                             np.sin(omega * t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return coef[3] + 1j * coef[2]


def _zoh(omega, period):
    """Zero-order hold of samples every ``period``: ``(1 - e^{-jwT}) / (jwT)`` (DC gain 1)."""
    return (1.0 - np.exp(-1j * omega * period)) / (1j * omega * period)


def _ss_response(ss, omega):
    n = ss.A.shape[0]
    return ss.C[0] @ np.linalg.solve(1j * omega * np.eye(n) - ss.A, ss.B[:, 0])


def test_small_signal_response_matches_linear_model(platform, plant):
    """Command -> leg length, all six valves alike (pure heave): nonlinear plant = eq. 31.

    Sines of 0.6 % of X_max (3 um of spool, inside the +/-5 um lap, so K_q is the inside-lap
    gain of ``operating_point``) around u0, one plant per frequency in a batch. Amplitude and
    phase are fitted over whole periods after 0.3 s (with an offset and a drift term: the leg is
    an integrator). The linear model is ``leg_linear_model`` at the plant's equilibrium pressure
    and length, with the mass M the heave modal mass per leg of the exact leg model,
    ``1^T J^-T M(q) J^-1 1 / 6`` (platform, plus each rod along its axis and both leg bodies'
    rotation: more than docs/preset.md's 38.1 kg, which omits the rotation), its 5th-order state
    space with K_c, times the ZOH of the 1 ms command ``(1 - e^{-jwT}) / (jwT)``.

    Agreement: 1 dB and 10 degrees from 0.5 to 30 Hz. The heave mode measured on the nonlinear
    plant (where ``jw L / (X_v ZOH)`` crosses -90 degrees) is within 5 % of 39.3 Hz and within
    1 % of the linear model's omega_h.
    """
    x0, u0 = plant.equilibrium()
    l0, _ = plant.leg_outputs(x0)
    m_eq = _heave_mass(platform, 'exact')
    assert m_eq > 38.1 * 1.01
    model = hyd.leg_linear_model(platform, m_eq, length=l0[0], p_c=x0[13], x_v=x0[19])
    assert model.k_q == pytest.approx(hyd.operating_point(platform, x0[13]).k_q)
    ss = model.state_space(include_kc=True)
    period = plant.control_period
    amp = 0.006
    freqs = np.array([0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 36.0, 38.0, 40.0, 42.0])
    t_settle, t_win = 0.3, 2.0
    n = int(round((t_settle + t_win) / period))
    k = np.arange(n)
    cmds = u0 + amp * np.sin(2 * np.pi * freqs[:, None, None] * k[None, :, None] * period)
    cmds = np.broadcast_to(cmds, (len(freqs), n, 6))
    states = PlantBatch([plant] * len(freqs)).simulate(np.tile(x0, (len(freqs), 1)), cmds)
    assert np.abs(states[:, :, 19:25] - x0[19:25]).max() < platform.actuator.underlap
    t = np.arange(n + 1) * period
    g_nl, g_lin, hydraulic_phase = [], [], []
    for i, f in enumerate(freqs):
        omega = 2 * np.pi * f
        lengths = _lengths(plant, states[i])
        # pure heave: all legs alike
        assert np.abs(lengths - lengths[:, :1]).max() < 1e-9
        whole = math.floor(t_win * f) / f
        sel = (t >= t_settle) & (t <= t_settle + whole + 1e-9)
        g = _fit_sine(t[sel], lengths[sel, 0], omega) / amp
        zoh = _zoh(omega, period)
        g_nl.append(g)
        g_lin.append(_ss_response(ss, omega) * zoh)
        spool = np.polyval(model.spool_tf().num, 1j * omega) / np.polyval(
            model.spool_tf().den, 1j * omega)
        hydraulic_phase.append(np.degrees(np.angle(1j * omega * g / (spool * zoh))))
    ratio = np.array(g_nl) / np.array(g_lin)
    band = freqs <= 30.0
    assert np.abs(20 * np.log10(np.abs(ratio[band]))).max() < 1.0
    assert np.abs(np.degrees(np.angle(ratio[band]))).max() < 10.0
    # discriminating: with the large-signal (outside-lap) K_q the model is ~6 dB low
    outside = hyd.leg_linear_model(platform, m_eq, length=l0[0], p_c=x0[13], x_v=x0[19],
                                   outside_lap=True).state_space(include_kc=True)
    w0 = 2 * np.pi * freqs[0]
    assert 20 * np.log10(abs(g_nl[0] / (_ss_response(outside, w0) * _zoh(w0, period)))) > 5.0
    # heave natural frequency: the -90 degree crossing of the hydraulic second-order factor
    ph = np.array(hydraulic_phase)
    j = int(np.flatnonzero((ph[:-1] > -90.0) & (ph[1:] <= -90.0))[0])
    f_heave = freqs[j] + (-90.0 - ph[j]) * (freqs[j + 1] - freqs[j]) / (ph[j + 1] - ph[j])
    assert f_heave == pytest.approx(F_HEAVE, rel=0.05)
    assert 2 * np.pi * f_heave == pytest.approx(model.omega_h, rel=0.01)


# --------------------------------------------------------------------------- bad input

def test_non_finite_commands_rejected(plant):
    """NaN / inf commands: InputError from step_zoh and simulate, the state left untouched."""
    x0, u0 = plant.equilibrium()
    for bad in (math.nan, math.inf, -math.inf):
        u = u0.copy()
        u[2] = bad
        x = x0.copy()
        with pytest.raises(InputError):
            plant.step_zoh(x, u)
        np.testing.assert_array_equal(x, x0)
        cmds = np.tile(u0, (5, 1))
        cmds[3] = u
        with pytest.raises(InputError):
            plant.simulate(x0, cmds)
    with pytest.raises(InputError):
        plant.step_zoh(x0.copy(), u0[:5])
    with pytest.raises(InputError):
        plant.simulate(x0, u0)                       # (6,) is not (K, 6)


def test_wrong_state_shape_rejected(plant):
    """A state that is not (31,) is an InputError, and nothing outside it is written.

    The (30,) state is a view into a larger buffer, so an unchecked kernel writes into the
    buffer's element 30 (inside the allocation: the test itself stays memory-safe).
    """
    x0, u0 = plant.equilibrium()
    buf = np.full(40, 12345.0)
    buf[:30] = x0[:30]
    with pytest.raises(InputError):
        plant.step_zoh(buf[:30], u0)
    np.testing.assert_array_equal(buf[30:], 12345.0)
    with pytest.raises(InputError):
        plant.simulate(x0[:30], np.tile(u0, (3, 1)))


def test_commands_beyond_one_saturate(plant):
    """Commands beyond +/-1 act like +/-1 (step_zoh and simulate); +/-1 really moves the legs."""
    x0, _ = plant.equilibrium()
    signs = np.array([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    full = np.tile(signs, (20, 1))
    over = np.tile(signs * np.array([1.5, 3.0, 1.0001, 10.0, 2.0, 1e6]), (20, 1))
    s_full = plant.simulate(x0, full)
    np.testing.assert_array_equal(plant.simulate(x0, over), s_full)
    x_a, x_b = x0.copy(), x0.copy()
    for k in range(5):
        plant.step_zoh(x_a, full[k])
        plant.step_zoh(x_b, over[k])
    np.testing.assert_array_equal(x_a, x_b)
    np.testing.assert_array_equal(x_a, s_full[5])
    dl = _lengths(plant, s_full[-1]) - _lengths(plant, x0)[0]
    assert np.all(np.abs(dl) > 1e-3)
    assert np.all(np.sign(dl) == signs)


def test_bad_plant_arguments(platform, plant):
    """Equilibrium outside the stroke: WorkspaceError; unknown legs model, bad payload: InputError.

    Both ends of the stroke are tried (platform too low: legs too long; too high: too short).
    """
    home = platform.geometry.home_pose
    for dz in (-0.45, +0.45):                         # legs too long / too short
        with pytest.raises(WorkspaceError):
            plant.equilibrium(home + np.array([0, 0, dz, 0, 0, 0]))
    for legs in ('rigid', None, 'EXACT'):
        with pytest.raises(InputError):
            Plant(platform, legs=legs)
    for mass in (-1.0, math.nan, math.inf):
        with pytest.raises(InputError):
            Plant(platform, payload_mass=mass)


# --------------------------------------------------------------------------- batch

def test_batch_equals_single_plants(platform):
    """PlantBatch of 3 different plants = each plant alone at the batch's step (to 1e-12).

    The members differ in bulk modulus, payload and end-stop stiffness (the stiff stop needs a
    smaller step, so the batch's substeps are the largest member's), with per-plant and with
    shared commands.
    """
    variants = [
        (platform, 0.0),
        (platform.replace(fluid__bulk_modulus_pa=1e9), 80.0),
        (platform.replace(fluid__bulk_modulus_pa=1.2e9, actuator__end_stop_stiffness_npm=1e9),
         20.0),
    ]
    plants = [Plant(pl, legs='exact', payload_mass=m) for pl, m in variants]
    batch = PlantBatch(plants)
    assert len(batch) == 3
    assert batch.substeps == max(p.substeps for p in plants)
    assert len({p.substeps for p in plants}) > 1
    eq = [p.equilibrium() for p in plants]
    x0s = np.array([x for x, _ in eq])
    n = 150
    k = np.arange(n) * plants[0].control_period
    pattern = 0.05 * np.sin(2 * np.pi * 7.0 * k[:, None] + np.arange(6)[None, :])
    per_plant = np.array([u0 + (1 + j) * pattern for j, (_, u0) in enumerate(eq)])
    shared = eq[0][1] + pattern
    for cmds in (per_plant, shared):
        states = batch.simulate(x0s, cmds)
        assert states.shape == (3, n + 1, 31)
        for j, (pl, m) in enumerate(variants):
            single = Plant(pl, legs='exact', payload_mass=m, step_s=batch.step)
            c = cmds[j] if cmds.ndim == 3 else cmds
            ref = single.simulate(x0s[j], c)
            np.testing.assert_allclose(states[j], ref, rtol=1e-12, atol=1e-15)
        # the members really differ
        assert np.abs(states[1, -1, 13:19] - states[0, -1, 13:19]).max() > 1e3
