# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The paper's single-cylinder setting: one nonlinear leg carrying a lumped mass.

"The control study presented here addresses only the single cylinder control" (paper, section 4):
one actuator (eq. 15-30, the same kernels as the platform's legs) driving a mass ``M`` (for the
platform's heave, the heave-equivalent mass per leg, docs/preset.md section 4.2) against a
constant load ``f_load`` (the leg's static force, tension negative)::

    M l_ddot = F_leg(P_c, l, l_dot) - f_load - f_ext

State ``s`` (5,): length [m], velocity [m/s], blind-end pressure [Pa], spool [m], spool rate [m/s].
The interface (``equilibrium``, ``step_zoh``, ``leg_state``, ``control_period``) matches
:class:`stewart_sim.plant.Plant` with one leg, so the closed-loop harness drives either. The
preset's fidelity parts of one leg act here as in the platform (valve leakage, slew and flow
limits, line volume, bulk modulus, seal friction, sensors, command quantisation); the shared
supply and the joint friction need the platform: the single leg keeps a constant ``P_s``.
"""

import math

import numpy as np
from numba import njit

from stewart_platform import hydraulics
from stewart_platform.errors import InputError
from stewart_platform.sensors import LegSensors, quantise_command
from stewart_sim.plant import DEFAULT_STEP_S, chamber_pole, structural_pole, substep_count

_OPTS = dict(cache=True, nogil=True)


@njit(**_OPTS)
def single_leg_rhs(s, u, mass, f_load, hp, sdot):
    """Right-hand side of the single-leg model, writes ``sdot`` (5,)."""
    length, ldot, p_c, x_v, xd_v = s[0], s[1], s[2], s[3], s[4]
    q = hydraulics.valve_flow(x_v, p_c, hp)
    sdot[0] = ldot
    sdot[1] = (hydraulics.leg_force(p_c, length, ldot, hp) - f_load) / mass
    sdot[2] = hydraulics.pressure_rate(p_c, q, length, ldot, hp)
    sdot[3] = xd_v
    sdot[4] = hydraulics.spool_acceleration(u, x_v, xd_v, hp)


@njit(**_OPTS)
def single_leg_period(s, u, mass, f_load, hp, period, n_min, lam_fixed):
    """One control period of RK4 with ``u`` held; sub-divided like the platform's plant
    (:func:`stewart_sim.plant.chamber_pole`, :func:`stewart_sim.plant.substep_count`).
    """
    lam = max(lam_fixed, chamber_pole(s[2], s[3], u, hp))
    n = substep_count(period, lam, n_min)
    h = period / n
    k1, k2, k3, k4, st = np.empty(5), np.empty(5), np.empty(5), np.empty(5), np.empty(5)
    for _ in range(n):
        single_leg_rhs(s, u, mass, f_load, hp, k1)
        for j in range(5):
            st[j] = s[j] + 0.5 * h * k1[j]
        single_leg_rhs(st, u, mass, f_load, hp, k2)
        for j in range(5):
            st[j] = s[j] + 0.5 * h * k2[j]
        single_leg_rhs(st, u, mass, f_load, hp, k3)
        for j in range(5):
            st[j] = s[j] + h * k3[j]
        single_leg_rhs(st, u, mass, f_load, hp, k4)
        for j in range(5):
            s[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        if s[2] < hp[hydraulics.H_PFLOOR]:
            s[2] = hp[hydraulics.H_PFLOOR]
    return n


class SingleLegPlant:
    """One nonlinear leg with a lumped mass (the paper's single-cylinder study).

    :param platform: preset (actuator and stroke).
    :param mass: moving mass M [kg]; default the heave-equivalent mass of the preset,
        ``m_p / (6 cos^2 alpha) + m_rod`` (:func:`stewart_platform.dynamics.heave_mass`).
    :param f_load: static leg force [N] (tension negative); default the eq. 14 force of the
        platform hanging at home.
    :param control_period_s: controller period, default the preset's.
    """

    n_legs = 1

    def __init__(self, platform, mass=None, f_load=None, control_period_s=None):
        from stewart_platform.dynamics import heave_mass, static_leg_forces
        self.platform = platform
        if mass is None:
            mass = heave_mass(platform)
        if not (np.isfinite(mass) and mass > 0.0):
            raise InputError(f'mass = {mass!r} must be finite and positive [kg]')
        self.mass = float(mass)
        if f_load is None:
            f_load = float(np.mean(static_leg_forces(platform, legs='none')))
        self.f_load = float(f_load)
        self.hp = hydraulics.pack_hydraulics(platform)
        self.control_period = float(control_period_s or platform.control.sample_period)
        k_oil = hydraulics.oil_stiffness(platform, platform.geometry.l_min,      # V_dead
                                         p_c=platform.actuator.supply_pressure)
        self.lam_fixed = structural_pole(platform.actuator, self.mass, k_oil)
        self.substeps = max(1, math.ceil(self.control_period / DEFAULT_STEP_S - 1e-9))
        self.sensors = LegSensors(platform.sensors, 1) if platform.sensors.active else None
        act = platform.actuator
        self.dac_bits = act.dac_bits if act.quantise_command else 0

    def equilibrium(self, length=None):
        """Rest at ``length`` (default mid-stroke): ``(s0 (5,), u0 (1,))``."""
        geo, act = self.platform.geometry, self.platform.actuator
        length = 0.5 * (geo.l_min + geo.l_max) if length is None else float(length)
        p_c = float(hydraulics.static_pressures(self.platform, self.f_load))
        x_v = hydraulics.null_spool(p_c, self.hp)
        return np.array([length, 0.0, p_c, x_v, 0.0]), np.array([x_v / act.spool_max])

    def step_zoh(self, s, u):
        """Advance ``s`` in place by one control period with the command ``u`` (1,) held."""
        u0 = float(np.asarray(u, dtype=np.float64).reshape(-1)[0])
        if not math.isfinite(u0):
            raise InputError(f'spool command must be finite, got {u!r}')
        if self.dac_bits:
            u0 = quantise_command(min(max(u0, -1.0), 1.0), self.dac_bits)
        single_leg_period(s, u0, self.mass, self.f_load, self.hp, self.control_period,
                          self.substeps, self.lam_fixed)
        return s

    def true_leg_state(self, s):
        """The ``leg_state`` layout (1, 3): length, velocity, pressure."""
        return np.array([[s[0], s[1], s[2]]])

    def leg_state(self, s):
        """What the transducers (leg A's channels of ``sensors.*``) read of
        :meth:`true_leg_state`; each call draws new noise.
        """
        y = self.true_leg_state(s)
        return y if self.sensors is None else self.sensors.measure(y)

    def spool(self, s):
        """Spool position (1,) [m]."""
        return np.array([s[3]])
