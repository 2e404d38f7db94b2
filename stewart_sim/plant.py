# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The coupled nonlinear plant: six electrohydraulic legs driving the 6-DOF platform.

State layout of one platform, ``x`` shape (31,) (:data:`STATE_SIZE`), SI units::

    x[0:3]    d       platform origin in {b} [m]
    x[3:7]    quat    b_R_p as a unit quaternion (x, y, z, w)
    x[7:10]   v       velocity of the platform origin in {b} [m/s]
    x[10:13]  omega   angular velocity in {b} [rad/s]
    x[13:19]  p_c     blind-end pressures of legs A..F [Pa]
    x[19:25]  x_v     spool positions [m]
    x[25:31]  xdot_v  spool velocities [m/s]

With the shared supply on (``supply.dynamic``, :class:`stewart_platform.preset.Supply`) one state
follows (:data:`SUPPLY_STATE_SIZE`, :attr:`Plant.state_size` = 32)::

    x[31]     p_v     manifold pressure (with the accumulator), at every P port and annulus [Pa]

(the pump node, pump, relief valve and line, holds no oil: its pressure is algebraic,
:func:`stewart_platform.hydraulics.pump_node_pressure`).

Input ``u`` shape (6,): normalised spool commands in [-1, 1] (saturated). Optional external
wrench ``w_ext`` shape (6,): force [N] and moment [N m] about the {p} origin, in {b}.

Dynamics ``f(t, x, u, params) -> xdot`` (:func:`rhs`): leg lengths and rates from the pose (eq. 1,
2), the actuators (eq. 15-30, :mod:`stewart_platform.hydraulics`), and the rigid body
``M nu_dot + h = J^T F + w_ext`` (:mod:`stewart_platform.kernels`), the legs' own dynamics
switchable (``legs='exact'``, ``'paper'`` or ``'none'``). The integrator is RK4 with the input held
constant over each control period (zero-order hold) and at least ``substeps`` equal steps inside
it; a period whose state and input make the orifice pole faster (a wide-open valve on a nearly
equalised land) is split further, so every step satisfies ``|lambda h| <= 2.5`` (see
:func:`period_step`). A nominal step larger than the structural fastest mode allows is refused.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from stewart_platform import dynamics, hydraulics, kernels, rotations
from stewart_platform.errors import InputError, StewartError
from stewart_platform.kinematics import as_poses, leg_lengths
from stewart_platform.rotations import poses_of_pose7
from stewart_platform.sensors import LegSensors, quantise_command

STATE_SIZE = 31
SL_POS, SL_QUAT, SL_VEL, SL_OMEGA = slice(0, 3), slice(3, 7), slice(7, 10), slice(10, 13)
SL_P, SL_XV, SL_XVD = slice(13, 19), slice(19, 25), slice(25, 31)
#: States of the shared supply, present only with ``supply.dynamic``.
SUPPLY_STATE_SIZE = 1
SL_SUPPLY = slice(31, 32)

_OPTS = dict(cache=True, nogil=True)
#: Default largest integration step [s]: the accuracy of the tests (halving it moves the legs by
#: less than 1 micrometre over 1 s: measured 0.33 um) at 2 RK4 steps per 1 ms control period.
DEFAULT_STEP_S = 5e-4


def supply_rest_pressures(platform, draw):
    """Pump-node and manifold pressures ``(p_n, p_v)`` [Pa] of the supply at rest with the legs
    drawing ``draw`` [m^3/s] (their null leakage): ``Q_pump(p_n) - Q_relief(p_n) = draw`` (the
    compensator's line, or the relief's when it is open) and ``p_v = p_n - R draw``.

    :raises InputError: when the pump cannot deliver ``draw``.
    """
    sup, act = platform.supply, platform.actuator
    if draw > sup.pump_max_flow:
        raise InputError(f"the legs draw {draw:.4g} m^3/s at rest, more than the pump's "
                         f'supply.pump_max_flow_m3ps = {sup.pump_max_flow:g}')
    if draw >= 0.0:
        p_n = act.supply_pressure - sup.compensator_band * draw / sup.pump_max_flow
    else:                                    # flow back into the supply: the relief takes it
        p_n = sup.relief_pressure - draw / sup.relief_conductance
    return np.array([p_n, p_n - sup.line_resistance * draw])


class StepSizeError(StewartError, ValueError):
    """The integration step is too large for the model's fastest mode."""


@njit(**_OPTS)
def rhs_kernel(x, u, w_ext, b, p, rb, legs_model, hp, xdot, ws):
    """Right-hand side of one platform: writes ``xdot`` (31,) for state ``x`` and input ``u``.

    :param ws: work arrays from :func:`new_workspace` (nothing is allocated here).
    """
    rot, mass, jac, low, bias, length, ldot, force, rhs6, d, nu, acc6, wj, tau = ws
    for k in range(3):
        d[k] = x[k]
    for k in range(6):
        nu[k] = x[7 + k]
    kernels.quat_to_matrix(x, 3, rot)
    kernels.rigid_body_terms(b, p, rb, legs_model, d, rot, nu, mass, bias, jac, length, ldot)
    supply = hp[hydraulics.H_SUP] > 0.0
    p_s = x[31] if supply else hp[hydraulics.H_PS]
    draw = hydraulics.actuator_rates(x, xdot, SL_P.start, SL_XV.start, SL_XVD.start, u, length,
                                     ldot, p_s, hp, force)
    if supply:
        xdot[31] = hydraulics.supply_rate(x[31], draw, hp)
    for i in range(6):
        xdot[19 + i] = x[25 + i]
    # rigid body: M nu_dot = J^T F + w_ext - h
    for j in range(6):
        acc = w_ext[j] - bias[j]
        for i in range(6):
            acc += jac[i, j] * force[i]
        rhs6[j] = acc
    if hp[hydraulics.H_JB] > 0.0 or hp[hydraulics.H_JC] > 0.0:
        hydraulics.joint_friction_wrench(b, p, d, rot, nu, hp, wj, tau)
        for j in range(6):
            rhs6[j] += wj[j]
    if kernels.cholesky_solve(mass, rhs6, acc6, low):
        for j in range(6):
            xdot[7 + j] = acc6[j]
    else:
        for j in range(6):
            xdot[7 + j] = np.nan
    # kinematics: d_dot = v, q_dot = 1/2 (omega, 0) (x) q
    xdot[0], xdot[1], xdot[2] = x[7], x[8], x[9]
    qx, qy, qz, qw = x[3], x[4], x[5], x[6]
    wx, wy, wz = x[10], x[11], x[12]
    xdot[3] = 0.5 * (qw * wx + wy * qz - wz * qy)
    xdot[4] = 0.5 * (qw * wy + wz * qx - wx * qz)
    xdot[5] = 0.5 * (qw * wz + wx * qy - wy * qx)
    xdot[6] = -0.5 * (wx * qx + wy * qy + wz * qz)


@njit(**_OPTS)
def new_workspace():
    """Work arrays of :func:`rhs_kernel`: rot, M, J, Cholesky factor, h, l, l_dot, F, rhs, d,
    nu, nu_dot, the joint-friction wrench and a torque.
    """
    return (np.empty((3, 3)), np.empty((6, 6)), np.empty((6, 6)), np.empty((6, 6)), np.empty(6),
            np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.empty(3), np.empty(6),
            np.empty(6), np.empty(6), np.empty(3))


@njit(**_OPTS)
def rk4_steps(x, u, w_ext, b, p, rb, legs_model, hp, h, n):
    """Advance ``x`` in place by ``n`` RK4 steps of ``h`` with ``u`` and ``w_ext`` held."""
    nx = x.size
    k1 = np.empty(nx)
    k2 = np.empty(nx)
    k3 = np.empty(nx)
    k4 = np.empty(nx)
    xt = np.empty(nx)
    ws = new_workspace()
    for _ in range(n):
        rhs_kernel(x, u, w_ext, b, p, rb, legs_model, hp, k1, ws)
        for j in range(nx):
            xt[j] = x[j] + 0.5 * h * k1[j]
        rhs_kernel(xt, u, w_ext, b, p, rb, legs_model, hp, k2, ws)
        for j in range(nx):
            xt[j] = x[j] + 0.5 * h * k2[j]
        rhs_kernel(xt, u, w_ext, b, p, rb, legs_model, hp, k3, ws)
        for j in range(nx):
            xt[j] = x[j] + h * k3[j]
        rhs_kernel(xt, u, w_ext, b, p, rb, legs_model, hp, k4, ws)
        for j in range(nx):
            x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        # keep the quaternion unit and the pressures above the floor
        qn = math.sqrt(x[3] ** 2 + x[4] ** 2 + x[5] ** 2 + x[6] ** 2)
        for j in range(3, 7):
            x[j] /= qn
        for j in range(13, 19):
            if x[j] < hp[hydraulics.H_PFLOOR]:
                x[j] = hp[hydraulics.H_PFLOOR]
        for j in range(31, nx):
            if x[j] < hp[hydraulics.H_PFLOOR]:
                x[j] = hp[hydraulics.H_PFLOOR]


#: RK4 steps are kept within |lambda h| <= STABILITY (RK4's real-axis limit is 2.785).
STABILITY = 2.5
#: Pressure change allowed for within one control period when bounding the orifice pole [Pa].
PRESSURE_MARGIN = 1e6


@njit(**_OPTS)
def chamber_pole(p_c, x_v, u, hp):
    """Upper bound of one chamber's pressure pole ``beta / V * K_c`` near ``(p_c, x_v, u)`` [1/s].

    ``K_c`` is bounded from above: the opening is the larger of the spool's position ``x_v`` [m]
    and its target ``u X_max`` (``u`` normalised, clipped to [-1, 1]), and each land's pressure
    drop from ``p_c`` [Pa] is reduced by :data:`PRESSURE_MARGIN` (so the bound holds while the
    pressure moves within one control period); the chamber volume is bounded by V_dead.
    """
    xm = hp[hydraulics.H_XMAX]
    xv = max(abs(x_v), abs(min(max(u, -1.0), 1.0)) * xm)
    xv = min(xv, xm)
    d1 = max(hp[hydraulics.H_PS] - p_c - PRESSURE_MARGIN, 0.0)
    d2 = max(p_c - hp[hydraulics.H_PT] - PRESSURE_MARGIN, 0.0)
    opening = hp[hydraulics.H_U] + xv
    kc = hp[hydraulics.H_KOR] * opening * max(hydraulics.orifice_slope(d1, hp[hydraulics.H_PCR]),
                                              hydraulics.orifice_slope(d2, hp[hydraulics.H_PCR]))
    kc += 2.0 * hp[hydraulics.H_CL]
    # chamber volume at the leg's length is not in the state: bound it by V_dead (+ V_line);
    # beta by its value at P_s (the pressure-dependent modulus grows with pressure)
    beta = hp[hydraulics.H_BETA] + hp[hydraulics.H_KBETA] * hp[hydraulics.H_PS]
    return beta / (hp[hydraulics.H_VDEAD] + hp[hydraulics.H_VLINE]) * kc


@njit(**_OPTS)
def orifice_pole(x, u, hp):
    """Largest pressure pole ``beta / V_i * K_c,i`` of the six chambers near state ``x`` [1/s]
    (:func:`chamber_pole` of each leg).
    """
    lam = 0.0
    for i in range(6):
        lam = max(lam, chamber_pole(x[13 + i], x[19 + i], u[i], hp))
    return lam


@njit(**_OPTS)
def substep_count(period, lam, n_min):
    """RK4 steps for one ``period`` [s]: ``max(n_min, ceil(period * lam / STABILITY))`` for the
    fastest mode ``lam`` [1/s] (``|lambda h| <= STABILITY``).
    """
    return max(n_min, int(math.ceil(period * lam / STABILITY - 1e-9)))


@njit(**_OPTS)
def period_step(x, u, w_ext, b, p, rb, legs_model, hp, period, n_min, lam_fixed):
    """Advance ``x`` by one control period with ``u`` held (ZOH), stably.

    The period is split into ``n = max(n_min, ceil(period * lambda / STABILITY))`` RK4 steps, where
    ``lambda = max(lam_fixed, orifice_pole(x, u))`` bounds the fastest mode near ``x``
    (``lam_fixed``: valve, oil spring at V_dead, end stops). Deterministic: ``n`` depends only on
    the state and the input. Returns ``n``.
    """
    lam = max(lam_fixed, orifice_pole(x, u, hp))
    n = substep_count(period, lam, n_min)
    rk4_steps(x, u, w_ext, b, p, rb, legs_model, hp, period / n, n)
    return n


def supply_pole(platform):
    """Fastest pole of the shared supply [1/s] (0 without it): ``beta / V_m`` times the largest
    conductance of the line in series with the compensator (``band / Q_max``) or the relief
    (``1 / K_r``); the accumulator only adds capacitance.

    The valves' own draw on the manifold is bounded by the chamber poles (``V_m > V_dead``).
    """
    sup, act = platform.supply, platform.actuator
    if not sup.dynamic:
        return 0.0
    beta = act.bulk_modulus + act.bulk_modulus_slope * sup.relief_pressure
    g = 1.0 / (sup.line_resistance + min(sup.compensator_band / sup.pump_max_flow,
                                         1.0 / sup.relief_conductance))
    return beta / sup.manifold_volume * g


def structural_pole(actuator, mass, oil_stiffness):
    """Structural bound of the fastest mode of a leg loaded by ``mass`` [kg] [1/s].

    The maximum of the valve (``omega_e``), the oil spring ``oil_stiffness`` [N/m] (the stiffest:
    the column of V_dead at ``l_min``) against the mass, and the end stops' spring and damper
    against it.
    """
    act = actuator
    w_oil = math.sqrt(oil_stiffness / mass)
    stop = math.sqrt((act.end_stop_stiffness + oil_stiffness) / mass) + \
        act.end_stop_damping / mass
    return max(act.omega_e, w_oil, stop)


@njit(**_OPTS)
def simulate_kernel(x0, commands, wrenches, b, p, rb, legs_model, hp, period, n_min, lam_fixed,
                    states_out):
    """Open-loop run: ``commands`` (K, 6) held one period each; states (K + 1, nx)."""
    x = x0.copy()
    states_out[0] = x
    for k in range(commands.shape[0]):
        period_step(x, commands[k], wrenches[k], b, p, rb, legs_model, hp, period, n_min,
                    lam_fixed)
        states_out[k + 1] = x


@njit(**_OPTS)
def outputs_kernel(x, b, p, length_out, ldot_out):
    """Leg lengths and rates (6,) of a state (eq. 1, 2)."""
    rot = np.empty((3, 3))
    kernels.quat_to_matrix(x, 3, rot)
    r = np.empty((6, 3))
    a = np.empty((6, 3))
    jac = np.empty((6, 6))
    d = x[0:3].copy()
    kernels.leg_vectors(b, p, d, rot, r, a, length_out)
    kernels.jacobian_rows(r, a, length_out, jac)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += jac[i, j] * x[7 + j]
        ldot_out[i] = acc


@dataclass(frozen=True, eq=False)
class PlantParams:
    """Packed parameters of one plant, built by :meth:`Plant.params`.

    :param b, p: joints (6, 3); :param rb: rigid-body parameters (kernels.N_PARAMS,);
    :param legs_model: kernels.LEGS_*; :param hp: hydraulic parameters (hydraulics.N_HYD,).
    """

    b: np.ndarray
    p: np.ndarray
    rb: np.ndarray
    legs_model: int
    hp: np.ndarray


def pose_of_state(x):
    """Pose (x, y, z, roll, pitch, yaw) of a state (31,) or states (N, 31), the quaternion
    normalised.
    """
    return poses_of_pose7(np.asarray(x, dtype=np.float64)[..., :7])


def _check_state(x, writable=False, size=STATE_SIZE):
    """Reject anything but a finite float64 state of shape (size,) (C-contiguous if written)."""
    if not isinstance(x, np.ndarray) or x.shape != (size,) or x.dtype != np.float64:
        raise InputError(f'state must be a float64 array of shape ({size},), got '
                         f'{type(x).__name__} {getattr(x, "dtype", "")} {np.shape(x)}')
    if writable and not (x.flags.c_contiguous and x.flags.writeable):
        raise InputError('state must be a writable, C-contiguous array (it is updated in place)')
    if not np.all(np.isfinite(x)):
        raise InputError('state holds non-finite values')


class Plant:
    """One simulated platform: parameters, equilibrium, RHS and integrator.

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param legs: leg dynamics model, ``'exact'`` (default), ``'paper'`` or ``'none'``.
    :param payload_mass: extra mass at the platform CoM [kg] (e.g. an 80 kg rider).
    :param step_s: integration step [s]; default: the control period split into
        :attr:`substeps` steps no larger than :meth:`max_step`.

    The preset's fidelity parts act here: the shared supply (:attr:`state_size` 33), the
    sensors (:meth:`leg_state` is then what the transducers read, :meth:`true_leg_state` the
    plant's own) and the spool command's D/A quantisation (``valve.quantise_command``, in
    :meth:`step_zoh` and :meth:`simulate`).
    """

    def __init__(self, platform, *, legs='exact', payload_mass=0.0, control_period_s=None,
                 step_s=None):
        if legs not in dynamics.LEG_MODELS:
            raise InputError(f'legs must be one of {sorted(dynamics.LEG_MODELS)}, got {legs!r}')
        if not (np.isfinite(payload_mass) and payload_mass >= 0.0):
            raise InputError(f'payload_mass = {payload_mass!r} must be finite and >= 0 [kg]')
        self.platform = platform
        self.legs = legs
        self.payload_mass = float(payload_mass)
        geo = platform.geometry
        self.params = PlantParams(np.ascontiguousarray(geo.b_b_i), np.ascontiguousarray(geo.p_p_i),
                                  dynamics.pack_params(platform, payload_mass),
                                  dynamics.LEG_MODELS[legs],
                                  hydraulics.pack_hydraulics(platform))
        self.state_size = STATE_SIZE + (SUPPLY_STATE_SIZE if platform.supply.dynamic else 0)
        self.sensors = (LegSensors(platform.sensors, 6) if platform.sensors.active else None)
        act = platform.actuator
        self.dac_bits = act.dac_bits if act.quantise_command else 0
        self.control_period = float(control_period_s or platform.control.sample_period)
        if not (np.isfinite(self.control_period) and self.control_period > 0.0):
            raise InputError(f'control_period_s = {control_period_s!r} must be positive [s]')
        self.lam_fixed = self.fastest_mode(worst_case=False)
        h_max = self.max_step()
        if step_s is None:
            self.substeps = max(1, math.ceil(self.control_period / min(DEFAULT_STEP_S, h_max)
                                             - 1e-9))
        else:
            if not (np.isfinite(step_s) and step_s > 0.0):
                raise StepSizeError(f'step_s = {step_s!r} must be positive [s]')
            if step_s > h_max * (1.0 + 1e-9):
                raise StepSizeError(
                    f'step_s = {step_s:g} s is larger than the fastest mode allows: '
                    f'{h_max:g} s for RK4 (fastest mode {self.lam_fixed:.4g} 1/s)')
            self.substeps = max(1, round(self.control_period / step_s))
            if abs(self.substeps * step_s - self.control_period) > 1e-12:
                raise StepSizeError(f'step_s = {step_s:g} s must divide the control period '
                                    f'{self.control_period:g} s')
        self.step = self.control_period / self.substeps

    # -- stiffness guard ---------------------------------------------------------------------
    def fastest_mode(self, worst_case=True):
        """Largest eigenvalue magnitude the plant can show [1/s] (a conservative bound).

        Structural part (``worst_case=False``): the maximum of the valve (omega_e), the oil spring
        at the smallest chamber volume (V_dead) against the smallest modal mass at home, and the
        end stops' spring and damper against that mass. ``worst_case=True`` adds the orifice
        pole ``beta / V_dead * dQ/dP_c`` at full opening and zero pressure drop (the laminar
        slope), which only a wide-open valve on a nearly equalised land reaches: the integrator
        bounds it from the state at every control period and sub-divides the period as needed
        (:func:`period_step`), so it never limits the nominal step.
        """
        act = self.platform.actuator
        hp = self.params.hp
        mass, _, jac = dynamics.mass_matrix_and_bias(
            self.platform, self.platform.geometry.home_pose, np.zeros(6), legs=self.legs,
            params=self.params.rb)
        jinv = np.linalg.inv(jac)
        m_min = float(np.linalg.eigvalsh(jinv.T @ mass @ jinv).min())
        k_oil = hydraulics.oil_stiffness(self.platform, self.platform.geometry.l_min,
                                         p_c=act.supply_pressure)
        lam = max(structural_pole(act, m_min, k_oil), supply_pole(self.platform))
        if worst_case:
            slope = hp[hydraulics.H_KOR] * (act.underlap + act.spool_max) / math.sqrt(
                act.laminar_pressure)
            lam = max(lam, act.bulk_modulus / act.dead_volume * (slope
                                                                 + 2.0 * act.leakage_conductance))
        return lam

    def max_step(self):
        """Largest RK4 step the structural fastest mode allows [s] (``|lambda h| <= 2.5``)."""
        return STABILITY / self.fastest_mode(worst_case=False)

    # -- state helpers ----------------------------------------------------------------------
    def equilibrium(self, pose=None):
        """Static equilibrium at ``pose`` (default home): pressures and spool from eq. 13/14.

        :returns: ``(x0, u0)``: the state (31,) at rest and the spool command (6,) that holds it.
        """
        pose = self.platform.geometry.home_pose if pose is None else pose
        q, _ = as_poses(pose)
        lengths = leg_lengths(self.platform.geometry, q[0])
        geo = self.platform.geometry
        if np.any(lengths < geo.l_min) or np.any(lengths > geo.l_max):
            from stewart_platform.kinematics import check_workspace
            check_workspace(geo, lengths)
        forces = dynamics.static_leg_forces(self.platform, q[0], legs=self.legs,
                                            payload_mass=self.payload_mass)
        act, hp = self.platform.actuator, self.params.hp
        p_s = act.supply_pressure
        supply = None
        for _ in range(1 if not self.platform.supply.dynamic else 60):
            p_c = hydraulics.static_pressures(self.platform, forces, None if supply is None
                                              else supply[1])
            if np.any(p_c <= act.tank_pressure) or np.any(p_c >= p_s):
                raise InputError(f'pose {q[0]!r} needs pressures {p_c!r} outside the supply '
                                 'range')
            x_v = np.array([hydraulics.null_spool_at(pc, p_s, hp) for pc in p_c])
            if self.platform.supply.dynamic:
                draw = sum(hydraulics.supply_land_flow(xv, pc, p_s, hp)
                           for xv, pc in zip(x_v, p_c))
                supply = supply_rest_pressures(self.platform, draw)
                if abs(supply[1] - p_s) <= 1e-9 * act.supply_pressure:
                    break
                p_s = supply[1]
        x0 = np.zeros(self.state_size)
        x0[SL_POS] = q[0, :3]
        x0[SL_QUAT] = rotations.quaternion_from_rpy(q[0, 3:])
        x0[SL_P] = p_c
        x0[SL_XV] = x_v
        if supply is not None:
            x0[31] = supply[1]
        return x0, x_v / act.spool_max

    def rhs(self, t, x, u, w_ext=None):
        """``f(t, x, u) -> xdot``: the plant's right-hand side (time-invariant; ``t`` unused).

        :param x: state (:attr:`state_size`,); :param u: spool commands (6,) in [-1, 1];
            :param w_ext: wrench (6,).
        """
        prm = self.params
        w = np.zeros(6) if w_ext is None else np.asarray(w_ext, dtype=np.float64)
        x = np.ascontiguousarray(x, dtype=np.float64)
        if x.shape != (self.state_size,):
            raise InputError(f'state must have shape ({self.state_size},), got {x.shape}')
        xdot = np.empty(x.size)
        rhs_kernel(x, np.ascontiguousarray(u, dtype=np.float64), w, prm.b, prm.p, prm.rb,
                   prm.legs_model, prm.hp, xdot, new_workspace())
        return xdot

    def step_zoh(self, x, u, w_ext=None):
        """Advance ``x`` (31,) in place by one control period with ``u`` held (ZOH).

        :raises InputError: on a non-finite command (the caller chooses hold or safe spool).
        """
        _check_state(x, writable=True, size=self.state_size)
        u = np.asarray(u, dtype=np.float64)
        if u.shape != (6,) or not np.all(np.isfinite(u)):
            raise InputError(f'spool command must be 6 finite values, got {u!r}')
        if self.dac_bits:
            u = quantise_command(u, self.dac_bits)
        prm = self.params
        w = np.zeros(6) if w_ext is None else np.asarray(w_ext, dtype=np.float64)
        period_step(x, u, w, prm.b, prm.p, prm.rb, prm.legs_model, prm.hp, self.control_period,
                    self.substeps, self.lam_fixed)
        return x

    def simulate(self, x0, commands, wrenches=None):
        """Open-loop simulation with ZOH commands, one row per control period.

        :param x0: initial state (31,).
        :param commands: (K, 6) spool commands in [-1, 1] (saturated by the model).
        :param wrenches: optional (K, 6) external wrenches.
        :returns: states (K + 1, 31) at the control instants.
        """
        _check_state(x0, size=self.state_size)
        u = np.ascontiguousarray(commands, dtype=np.float64)
        if u.ndim != 2 or u.shape[1] != 6 or not np.all(np.isfinite(u)):
            raise InputError('commands must be a finite (K, 6) array')
        if self.dac_bits:
            u = np.ascontiguousarray(quantise_command(np.clip(u, -1.0, 1.0), self.dac_bits))
        w = np.zeros_like(u) if wrenches is None else np.ascontiguousarray(wrenches, float)
        out = np.empty((u.shape[0] + 1, self.state_size))
        prm = self.params
        simulate_kernel(np.ascontiguousarray(x0, dtype=np.float64), u, w, prm.b, prm.p, prm.rb,
                        prm.legs_model, prm.hp, self.control_period, self.substeps,
                        self.lam_fixed, out)
        return out

    n_legs = 6

    def true_leg_state(self, x):
        """The ``leg_state`` layout (6, 3) of a state: length [m], velocity [m/s], P_c [Pa]."""
        length, ldot = self.leg_outputs(x)
        return np.column_stack([length, ldot, x[SL_P]])

    def leg_state(self, x):
        """What the transducers read of :meth:`true_leg_state` (the same without sensor models).

        With ``sensors.*`` set each call is one measurement: it draws new noise.
        """
        y = self.true_leg_state(x)
        return y if self.sensors is None else self.sensors.measure(y)

    def supply_pressure(self, x):
        """Supply pressure at the valves [Pa]: the manifold state, or the constant P_s."""
        return float(x[31]) if self.platform.supply.dynamic else \
            self.platform.actuator.supply_pressure

    def spool(self, x):
        """Spool positions (6,) [m]."""
        return np.array(x[SL_XV])

    def leg_outputs(self, x):
        """Leg lengths and rates of a state, ``(length (6,), ldot (6,))`` [m, m/s]."""
        length, ldot = np.empty(6), np.empty(6)
        outputs_kernel(np.ascontiguousarray(x, dtype=np.float64), self.params.b, self.params.p,
                       length, ldot)
        return length, ldot


@njit(parallel=True, cache=True, nogil=True)
def simulate_batch_kernel(x0s, commands, b, p, rbs, legs_model, hps, period, n_min, lams,
                          states_out):
    """Open-loop runs of many platforms in parallel (numba prange over platforms).

    :param x0s: (P, 31); :param commands: (P, K, 6); :param rbs: (P, N_PARAMS);
    :param hps: (P, N_HYD); :param states_out: (P, K + 1, 31).
    """
    for j in prange(x0s.shape[0]):
        x = x0s[j].copy()
        w = np.zeros(6)
        states_out[j, 0] = x
        for k in range(commands.shape[1]):
            period_step(x, commands[j, k], w, b, p, rbs[j], legs_model, hps[j], period, n_min,
                        lams[j])
            states_out[j, k + 1] = x


class PlantBatch:
    """Many platforms simulated in one call (parameter sweeps, Monte Carlo).

    All plants share the geometry, the leg model and the control period; each has its own
    rigid-body and hydraulic parameters (payload, bulk modulus, valve bandwidth, ...). The common
    integration step is the smallest any member needs.

    :param plants: a sequence of :class:`Plant`.
    """

    def __init__(self, plants):
        plants = list(plants)
        if not plants:
            raise InputError('PlantBatch needs at least one plant')
        first = plants[0]
        for pl in plants[1:]:
            if (pl.params.legs_model != first.params.legs_model
                    or pl.state_size != first.state_size
                    or pl.control_period != first.control_period
                    or not np.array_equal(pl.params.b, first.params.b)
                    or not np.array_equal(pl.params.p, first.params.p)):
                raise InputError('plants of a batch must share geometry, legs model and period')
        self.plants = plants
        self.substeps = max(pl.substeps for pl in plants)
        self.step = first.control_period / self.substeps
        self.lams = np.array([pl.lam_fixed for pl in plants])
        self.rbs = np.ascontiguousarray([pl.params.rb for pl in plants])
        self.hps = np.ascontiguousarray([pl.params.hp for pl in plants])

    def __len__(self):
        return len(self.plants)

    def simulate(self, x0s, commands):
        """Open-loop ZOH simulation of every plant.

        :param x0s: (P, 31) initial states.
        :param commands: (P, K, 6) or (K, 6) (the same for all) spool commands.
        :returns: states (P, K + 1, 31).
        """
        x0s = np.ascontiguousarray(x0s, dtype=np.float64)
        u = np.asarray(commands, dtype=np.float64)
        if u.ndim == 2:
            u = np.broadcast_to(u, (len(self),) + u.shape)
        u = np.ascontiguousarray(u)
        nx = self.plants[0].state_size
        if (x0s.shape != (len(self), nx) or u.ndim != 3 or u.shape[0] != len(self)
                or u.shape[2] != 6):
            raise InputError(f'x0s must be (P, {nx}) and commands (P, K, 6) or (K, 6)')
        if not np.all(np.isfinite(u)):
            raise InputError('commands must be finite')
        out = np.empty((len(self), u.shape[1] + 1, nx))
        first = self.plants[0].params
        simulate_batch_kernel(x0s, u, first.b, first.p, self.rbs, first.legs_model, self.hps,
                              self.plants[0].control_period, self.substeps, self.lams, out)
        return out
