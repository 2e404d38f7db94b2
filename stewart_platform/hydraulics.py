# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The electrohydraulic actuator of one leg (paper eq. 15-30) and its linearisation (eq. 31-36).

Each leg: a three-way servovalve (underlap U, port width w) on an asymmetric cylinder whose annulus
(area a) is tied to the supply P_s, the blind end (area A, pressure P_c) fed by the valve. The
compiled kernels below act on all six legs at once and are the only implementation of these
equations; the plant's right-hand side calls them.

Model choices beyond the paper (all parameters of the preset):

* Orifice flow (eq. 16-17) with the laminar regularisation that Simscape and Modelica use,
  ``q = C_d w x sqrt(2/rho) dp / (dp^2 + p_cr^2)^(1/4)``: turbulent ``sqrt(dp)`` for
  ``|dp| >> p_cr``, linear through zero so the square root's infinite slope never reaches the
  integrator, and reverse flow when ``dp < 0``.
* Chamber volume ``V = A (l - l_min) + V_dead`` (never zero); ``P_c_dot = beta / V (Q - A l_dot)``
  (eq. 18-20 with constant beta); the blind-end pressure stays at or above ``pressure_floor``
  (cavitation: the rate is cut to zero when it would go lower).
* Spool (eq. 30) driven by the normalised command ``u`` in [-1, 1] (``X_c = u X_max``); the opening
  is saturated at ``+/- X_max``.
* Leg force ``F = A P_c - a P_s - B l_dot - F_coulomb(l_dot) + F_stop(l, l_dot)``; the end stops
  are a stiff spring-damper acting only in contact and damping only while closing.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from stewart_platform.dynamics import static_leg_forces
from stewart_platform.errors import InputError

_OPTS = dict(cache=True, nogil=True)

# Layout of the packed hydraulic parameter vector.
(H_A, H_AN, H_VDEAD, H_LMIN, H_LMAX, H_B, H_PS, H_PT, H_BETA, H_KOR, H_PCR, H_XMAX, H_U,
 H_WE, H_XIE, H_PFLOOR, H_FC, H_VS, H_RS, H_KSTOP, H_CSTOP) = range(21)
# The fidelity parts (issue 12); each is off at 0 and then leaves the arithmetic as it was.
(H_CL, H_VSLEW, H_QMAX, H_VLINE, H_AIR, H_NAIR, H_PATM, H_KBETA, H_VU, H_JB, H_JC, H_JW,
 H_SUP, H_QP, H_DPC, H_VACC, H_PPRE, H_NACC, H_PREL, H_KREL, H_RLINE, H_VMAN, H_VT) = range(21, 44)
N_HYD = 44


def pack_hydraulics(platform):
    """Packed hydraulic parameters of a preset for the kernels, shape (N_HYD,)."""
    act, geo = platform.actuator, platform.geometry
    out = np.empty(N_HYD)
    out[H_A] = act.bore_area
    out[H_AN] = act.annulus_area
    out[H_VDEAD] = act.dead_volume
    out[H_LMIN] = geo.l_min
    out[H_LMAX] = geo.l_max
    out[H_B] = act.viscous_friction
    out[H_PS] = act.supply_pressure
    out[H_PT] = act.tank_pressure
    out[H_BETA] = act.bulk_modulus
    out[H_KOR] = act.discharge_coefficient * act.port_width * math.sqrt(2.0 / act.density)
    out[H_PCR] = act.laminar_pressure
    out[H_XMAX] = act.spool_max
    out[H_U] = act.underlap
    out[H_WE] = act.omega_e
    out[H_XIE] = act.valve_damping
    out[H_PFLOOR] = act.pressure_floor
    out[H_FC] = act.coulomb_friction
    out[H_VS] = act.stribeck_velocity
    out[H_RS] = act.stribeck_ratio
    out[H_KSTOP] = act.end_stop_stiffness
    out[H_CSTOP] = act.end_stop_damping
    out[H_CL] = act.leakage_conductance
    out[H_VSLEW] = act.max_spool_velocity
    out[H_QMAX] = act.max_flow
    out[H_VLINE] = act.line_volume
    out[H_AIR] = act.air_fraction
    out[H_NAIR] = act.air_exponent
    out[H_PATM] = act.atmospheric_pressure
    out[H_KBETA] = act.bulk_modulus_slope
    out[H_VU] = 1.0 if act.uncompressed_volume else 0.0
    out[H_JB] = act.joint_viscous_friction
    out[H_JC] = act.joint_coulomb_friction
    out[H_JW] = act.joint_friction_rate
    sup = platform.supply
    out[H_SUP] = 1.0 if sup.dynamic else 0.0
    out[H_QP] = sup.pump_max_flow
    out[H_DPC] = sup.compensator_band
    out[H_VACC] = sup.accumulator_volume
    out[H_PPRE] = sup.accumulator_precharge
    out[H_NACC] = sup.accumulator_exponent
    out[H_PREL] = sup.relief_pressure
    out[H_KREL] = sup.relief_conductance
    out[H_RLINE] = sup.line_resistance
    out[H_VMAN] = sup.manifold_volume
    out[H_VT] = act.friction_smoothing_velocity
    return out


@njit(**_OPTS)
def orifice(dp, p_cr):
    """Regularised ``sign(dp) sqrt(|dp|)``: ``dp / (dp^2 + p_cr^2)^(1/4)`` [Pa^0.5]."""
    return dp / math.sqrt(math.sqrt(dp * dp + p_cr * p_cr))


@njit(**_OPTS)
def orifice_slope(dp, p_cr):
    """Derivative of :func:`orifice` with respect to ``dp``."""
    s = dp * dp + p_cr * p_cr
    return (0.5 * dp * dp + p_cr * p_cr) / (s * math.sqrt(math.sqrt(s)))


@njit(**_OPTS)
def valve_flow_at(x_v, p_c, p_s, hp):
    """Eq. 15-17 and 27-29: flow into the blind end of one leg [m^3/s] at supply ``p_s`` [Pa].

    The two lands meter through ``U + x`` and ``U - x`` (the underlap); with
    ``valve.leakage_conductance_m3pspa`` each land also leaks laminarly across its radial
    clearance, ``C_l dp``; with ``valve.max_flow_m3ps`` the flow saturates at ``+/- Q_max``.

    :param x_v: spool position [m] (saturated here at +/- X_max).
    :param p_c: blind-end pressure [Pa].
    :param p_s: supply pressure at the valve's P port [Pa].
    :param hp: packed hydraulic parameters.
    """
    xm = hp[H_XMAX]
    x = min(max(x_v, -xm), xm)
    u = hp[H_U]
    q = 0.0
    if u + x > 0.0:
        q += (u + x) * orifice(p_s - p_c, hp[H_PCR])
    if u - x > 0.0:
        q -= (u - x) * orifice(p_c - hp[H_PT], hp[H_PCR])
    q = hp[H_KOR] * q
    if hp[H_CL] > 0.0:
        q += hp[H_CL] * ((p_s - p_c) - (p_c - hp[H_PT]))
    if hp[H_QMAX] > 0.0:
        q = min(max(q, -hp[H_QMAX]), hp[H_QMAX])
    return q


@njit(**_OPTS)
def valve_flow(x_v, p_c, hp):
    """:func:`valve_flow_at` at the preset's constant supply pressure ``P_s`` [m^3/s]."""
    return valve_flow_at(x_v, p_c, hp[H_PS], hp)


@njit(**_OPTS)
def supply_land_flow(x_v, p_c, p_s, hp):
    """Flow drawn from the supply port by one valve (P land and its leakage) [m^3/s].

    The land flows of :func:`valve_flow_at` taken apart (scaled together when the net flow
    saturates); the shared supply (:func:`supply_rate`) adds up the six.
    """
    xm = hp[H_XMAX]
    x = min(max(x_v, -xm), xm)
    u = hp[H_U]
    q1 = hp[H_CL] * (p_s - p_c)
    q2 = hp[H_CL] * (p_c - hp[H_PT])
    if u + x > 0.0:
        q1 += hp[H_KOR] * (u + x) * orifice(p_s - p_c, hp[H_PCR])
    if u - x > 0.0:
        q2 += hp[H_KOR] * (u - x) * orifice(p_c - hp[H_PT], hp[H_PCR])
    net = q1 - q2
    if hp[H_QMAX] > 0.0 and abs(net) > hp[H_QMAX]:
        q1 *= hp[H_QMAX] / abs(net)
    return q1


@njit(**_OPTS)
def bulk_modulus(p, hp):
    """Effective bulk modulus at gauge pressure ``p`` [Pa] (``fluid.*``); ``beta`` when off.

    Oil ``beta_oil = beta + k p`` (``bulk_modulus_pressure_coefficient`` k); entrained air of
    volume fraction ``alpha`` at atmospheric pressure ``p_a``, compressed polytropically
    (exponent n): ``V_air / V_oil = r = alpha / (1 - alpha) (p_a / (p + p_a))^(1/n)``, so
    ``beta_eff = -V dp/dV = (1 + r) / (1 / beta_oil + r / (n (p + p_a)))``.
    """
    beta = hp[H_BETA]
    if hp[H_KBETA] > 0.0:
        beta += hp[H_KBETA] * max(p, 0.0)
    if hp[H_AIR] > 0.0:
        p_abs = max(p + hp[H_PATM], 0.01 * hp[H_PATM])
        r = hp[H_AIR] / (1.0 - hp[H_AIR]) * (hp[H_PATM] / p_abs) ** (1.0 / hp[H_NAIR])
        beta = (1.0 + r) / (1.0 / beta + r / (hp[H_NAIR] * p_abs))
    return beta


@njit(**_OPTS)
def chamber_volume(length, hp):
    """Blind-chamber volume ``A (l - l_min) + V_dead + V_line`` [m^3], kept above 10 % of
    V_dead (``V_line``: the line between valve and cylinder, ``fluid.line_volume_m3``).
    """
    return max(hp[H_A] * (length - hp[H_LMIN]) + hp[H_VDEAD] + hp[H_VLINE], 0.1 * hp[H_VDEAD])


@njit(**_OPTS)
def pressure_rate(p_c, flow, length, ldot, hp):
    """Eq. 18-20: ``P_c_dot = beta / V (Q - A l_dot)`` with the cavitation floor [Pa/s].

    ``beta`` is :func:`bulk_modulus` at ``p_c``; with ``fluid.uncompressed_volume`` the divisor is
    the paper's ``V_u = V / (1 - P_c / beta)`` (eq. 24), i.e. ``(beta - P_c) / V``.
    """
    beta = bulk_modulus(p_c, hp)
    if hp[H_VU] > 0.0:
        beta = beta - p_c
    rate = beta / chamber_volume(length, hp) * (flow - hp[H_A] * ldot)
    if p_c <= hp[H_PFLOOR] and rate < 0.0:
        return 0.0
    return rate


@njit(**_OPTS)
def friction_force(ldot, hp):
    """Viscous plus optional smoothed Coulomb/Stribeck friction, opposing ``l_dot`` [N].

    ``B v + F_c tanh(v / v_t) (1 + (r - 1) exp(-(v / v_s)^2))``: breakaway ``r F_c`` decaying to
    ``F_c`` over the Stribeck velocity ``v_s``, the step smoothed over ``v_t``
    (``actuator.friction_smoothing_velocity_mps``; 0: ``v_t = v_s``).
    """
    f = hp[H_B] * ldot
    if hp[H_FC] > 0.0:
        vs = hp[H_VS]
        vt = hp[H_VT] if hp[H_VT] > 0.0 else vs
        f += hp[H_FC] * math.tanh(ldot / vt) * (1.0 + (hp[H_RS] - 1.0)
                                                 * math.exp(-(ldot / vs) ** 2))
    return f


@njit(**_OPTS)
def end_stop_force(length, ldot, hp):
    """End stops: spring-damper in contact only, damping only while closing [N] (+ extends)."""
    if length < hp[H_LMIN]:
        return hp[H_KSTOP] * (hp[H_LMIN] - length) + hp[H_CSTOP] * max(-ldot, 0.0)
    if length > hp[H_LMAX]:
        return -hp[H_KSTOP] * (length - hp[H_LMAX]) - hp[H_CSTOP] * max(ldot, 0.0)
    return 0.0


@njit(**_OPTS)
def leg_force_at(p_c, p_s, length, ldot, hp):
    """Eq. 21: ``A P_c - a P_s - friction + end stop`` [N] (+ extends), annulus at ``p_s``."""
    return (hp[H_A] * p_c - hp[H_AN] * p_s - friction_force(ldot, hp)
            + end_stop_force(length, ldot, hp))


@njit(**_OPTS)
def leg_force(p_c, length, ldot, hp):
    """:func:`leg_force_at` with the annulus at the constant ``P_s`` [N]."""
    return leg_force_at(p_c, hp[H_PS], length, ldot, hp)


@njit(**_OPTS)
def spool_acceleration(command, x_v, xd_v, hp):
    """Eq. 30: ``X_v_ddot = w_e^2 (u X_max - X_v) - 2 xi_e w_e X_v_dot`` [m/s^2].

    With ``valve.max_spool_velocity_mps`` (v_max > 0) the position error is clipped to
    ``+/- 2 xi_e v_max / w_e`` (pilot-stage flow saturation): a large step then slews at exactly
    ``v_max`` and small signals see eq. 30 unchanged.

    :param command: normalised spool command ``u`` (clipped here to [-1, 1]).
    :param x_v: spool position [m]; :param xd_v: spool velocity [m/s].
    """
    we = hp[H_WE]
    u = min(max(command, -1.0), 1.0)
    err = u * hp[H_XMAX] - x_v
    if hp[H_VSLEW] > 0.0:
        emax = 2.0 * hp[H_XIE] * hp[H_VSLEW] / we
        err = min(max(err, -emax), emax)
    return we * we * err - 2.0 * hp[H_XIE] * we * xd_v


@njit(**_OPTS)
def actuator_rates(x, xdot, i_p, i_xv, i_xvd, command, length, ldot, p_s, hp, force_out):
    """All six legs: leg forces, pressure rates and spool accelerations (eq. 15-30).

    Reads a state vector at offsets (no slicing, no allocation): pressures ``x[i_p + i]`` [Pa],
    spool positions ``x[i_xv + i]`` [m] and velocities ``x[i_xvd + i]`` [m/s], i = 0..5.

    :param xdot: written at ``i_p + i`` with dP_c/dt [Pa/s] and at ``i_xvd + i`` with the spool
        accelerations [m/s^2] (the spool position rate is the caller's: it is ``x[i_xvd + i]``).
    :param command: normalised spool commands in [-1, 1], (6,) (clipped here).
    :param length, ldot: leg lengths [m] and rates [m/s], (6,).
    :param p_s: supply pressure at the valves and annuli [Pa].
    :param force_out: written with the leg forces (6,) [N].
    :returns: the flow the six legs draw from the supply [m^3/s] (P lands minus the annuli's
        ``a l_dot``) when the supply is dynamic (``H_SUP``), else 0.
    """
    draw = 0.0
    for i in range(6):
        p_c, x_v = x[i_p + i], x[i_xv + i]
        q = valve_flow_at(x_v, p_c, p_s, hp)
        xdot[i_p + i] = pressure_rate(p_c, q, length[i], ldot[i], hp)
        force_out[i] = leg_force_at(p_c, p_s, length[i], ldot[i], hp)
        xdot[i_xvd + i] = spool_acceleration(command[i], x_v, x[i_xvd + i], hp)
        if hp[H_SUP] > 0.0:
            draw += supply_land_flow(x_v, p_c, p_s, hp) - hp[H_AN] * ldot[i]
    return draw


@njit(**_OPTS)
def pump_flow(p, hp):
    """Pressure-compensated pump [m^3/s]: ``Q_max`` up to ``P_s - band``, linear to 0 at P_s."""
    if p <= hp[H_PS] - hp[H_DPC]:
        return hp[H_QP]
    if p >= hp[H_PS]:
        return 0.0
    return hp[H_QP] * (hp[H_PS] - p) / hp[H_DPC]


@njit(**_OPTS)
def relief_flow(p, hp):
    """Relief valve [m^3/s]: ``K_r (p - p_crack)`` above cracking, else 0."""
    return hp[H_KREL] * max(p - hp[H_PREL], 0.0)


@njit(**_OPTS)
def accumulator_capacitance(p, hp):
    """Gas accumulator ``dV_oil / dp = V_gas / (n p_abs)`` at gauge ``p`` [m^3/Pa].

    ``V_gas = V_0 (p_0 / p_abs)^(1/n)`` (polytropic from the precharge ``p_0``, absolute); below
    the precharge the accumulator holds no oil and adds nothing.
    """
    if hp[H_VACC] <= 0.0:
        return 0.0
    p_abs = p + hp[H_PATM]
    p0 = hp[H_PPRE] + hp[H_PATM]
    if p_abs <= p0:
        return 0.0
    n = hp[H_NACC]
    return hp[H_VACC] * (p0 / p_abs) ** (1.0 / n) / (n * p_abs)


@njit(**_OPTS)
def pump_node_pressure(p_v, hp):
    """Pressure at the pump [Pa] for the manifold at ``p_v`` [Pa] (the pump node holds no oil).

    The root of ``Q_pump(p) - Q_relief(p) = (p - p_v) / R``, decreasing and piecewise linear in
    ``p`` with breaks at ``P_s - band``, ``P_s`` and the relief's cracking pressure (above
    ``P_s``, checked by the preset): full pump flow, the compensator's line, no flow, the relief.
    """
    ps, band, qp = hp[H_PS], hp[H_DPC], hp[H_QP]
    r, pc, kr = hp[H_RLINE], hp[H_PREL], hp[H_KREL]
    if qp - (ps - band - p_v) / r <= 0.0:
        return p_v + r * qp
    if -(ps - p_v) / r <= 0.0:
        return (qp * ps / band + p_v / r) / (qp / band + 1.0 / r)
    if -(pc - p_v) / r <= 0.0:
        return p_v
    return (kr * pc + p_v / r) / (kr + 1.0 / r)


@njit(**_OPTS)
def supply_rate(p_v, draw, hp):
    """The shared supply's state: the manifold pressure ``p_v`` at the valves [Pa/s].

    ``(C_acc(p_v) + V_m / beta) p_v_dot = (p_n - p_v) / R - draw``: the accumulator sits on the
    manifold beside the valves; the pump node ``p_n`` is :func:`pump_node_pressure`.

    :param draw: flow the legs take from the manifold [m^3/s] (:func:`actuator_rates`).
    """
    q_line = (pump_node_pressure(p_v, hp) - p_v) / hp[H_RLINE]
    cap = accumulator_capacitance(p_v, hp) + hp[H_VMAN] / bulk_modulus(p_v, hp)
    rate = (q_line - draw) / cap
    if p_v <= hp[H_PFLOOR] and rate < 0.0:
        return 0.0
    return rate


@njit(**_OPTS)
def joint_torque(w0, w1, w2, hp, out):
    """Friction torque of one joint on its relative rotation rate ``w`` [rad/s], into ``out``
    (3,) [N m]: ``-(c w + T_c w / sqrt(|w|^2 + w_s^2))`` (viscous plus smoothed Coulomb).
    """
    c = hp[H_JB] + hp[H_JC] / math.sqrt(w0 * w0 + w1 * w1 + w2 * w2 + hp[H_JW] * hp[H_JW])
    out[0], out[1], out[2] = -c * w0, -c * w1, -c * w2


@njit(**_OPTS)
def joint_friction_wrench(b, p, d, rot, nu, hp, out, tau):
    """Generalised force (6,) [N, N m] of the leg joints' friction on the platform twist ``nu``.

    Leg i swings at ``omega_i = n_i x n_i_dot`` (eq. 4); the base joint turns at ``omega_i``, the
    platform joint at ``P_i (omega_i - omega)`` (``P_i = I - n n^T``: a leg spins freely about its
    axis). Their torques on the leg, ``tau_b + tau_p`` (:func:`joint_torque`), act on the platform
    through eq. 4 as the joint force ``phi = (tau x n) / l`` (``G_i^T phi = T_i^T tau``), and
    ``tau_p``'s reaction ``-tau_p`` acts on the platform directly; the power is
    ``omega_i . tau_b + P_i (omega_i - omega) . tau_p <= 0``.

    :param out: written (6,); :param tau: scratch (3,).
    """
    for k in range(6):
        out[k] = 0.0
    w0, w1, w2 = nu[3], nu[4], nu[5]
    for i in range(6):
        r0 = rot[0, 0] * p[i, 0] + rot[0, 1] * p[i, 1] + rot[0, 2] * p[i, 2]
        r1 = rot[1, 0] * p[i, 0] + rot[1, 1] * p[i, 1] + rot[1, 2] * p[i, 2]
        r2 = rot[2, 0] * p[i, 0] + rot[2, 1] * p[i, 1] + rot[2, 2] * p[i, 2]
        a0, a1, a2 = r0 + d[0] - b[i, 0], r1 + d[1] - b[i, 1], r2 + d[2] - b[i, 2]
        ln = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        il = 1.0 / ln
        n0, n1, n2 = a0 * il, a1 * il, a2 * il
        ad0 = nu[0] + w1 * r2 - w2 * r1
        ad1 = nu[1] + w2 * r0 - w0 * r2
        ad2 = nu[2] + w0 * r1 - w1 * r0
        ld = n0 * ad0 + n1 * ad1 + n2 * ad2
        nd0, nd1, nd2 = (ad0 - n0 * ld) * il, (ad1 - n1 * ld) * il, (ad2 - n2 * ld) * il
        o0, o1, o2 = n1 * nd2 - n2 * nd1, n2 * nd0 - n0 * nd2, n0 * nd1 - n1 * nd0
        joint_torque(o0, o1, o2, hp, tau)
        tb0, tb1, tb2 = tau[0], tau[1], tau[2]
        e0, e1, e2 = o0 - w0, o1 - w1, o2 - w2
        ax = e0 * n0 + e1 * n1 + e2 * n2
        joint_torque(e0 - ax * n0, e1 - ax * n1, e2 - ax * n2, hp, tau)
        t0, t1, t2 = tb0 + tau[0], tb1 + tau[1], tb2 + tau[2]
        ph0 = (t1 * n2 - t2 * n1) * il
        ph1 = (t2 * n0 - t0 * n2) * il
        ph2 = (t0 * n1 - t1 * n0) * il
        out[0] += ph0
        out[1] += ph1
        out[2] += ph2
        out[3] += r1 * ph2 - r2 * ph1 - tau[0]
        out[4] += r2 * ph0 - r0 * ph2 - tau[1]
        out[5] += r0 * ph1 - r1 * ph0 - tau[2]


@njit(**_OPTS)
def null_spool_at(p_c, p_s, hp):
    """Spool position [m] that gives zero flow at pressure ``p_c`` and supply ``p_s``.

    Inside the lap (``U > 0``) in closed form: ``U (s2 - s1) / (s1 + s2)`` without leakage,
    ``(U (s2 - s1) - C_l (p_s - 2 p_c + p_t) / k) / (s1 + s2)`` with it; otherwise (zero lap
    with leakage, or a root outside the lap) by bisection of :func:`valve_flow_at`.
    """
    s1 = orifice(p_s - p_c, hp[H_PCR])
    s2 = orifice(p_c - hp[H_PT], hp[H_PCR])
    u = hp[H_U]
    if hp[H_CL] <= 0.0:
        if u > 0.0:
            return u * (s2 - s1) / (s1 + s2)
        return 0.0
    leak = hp[H_CL] * ((p_s - p_c) - (p_c - hp[H_PT])) / hp[H_KOR]
    x = (u * (s2 - s1) - leak) / (s1 + s2)
    if u > 0.0 and abs(x) <= u:
        return x
    lo, hi = -hp[H_XMAX], hp[H_XMAX]
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if valve_flow_at(mid, p_c, p_s, hp) > 0.0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


@njit(**_OPTS)
def null_spool(p_c, hp):
    """Spool position [m] that gives zero flow at pressure ``p_c`` (inside the lap if U > 0)."""
    return null_spool_at(p_c, hp[H_PS], hp)


def static_pressures(platform, leg_forces, supply_pressure=None):
    """Blind-end pressures that balance static leg forces: ``P_c = (f + a P_s) / A`` [Pa].

    :param leg_forces: leg forces [N] (positive extends), any shape (e.g. (6,)); the result has
        its shape.
    :param supply_pressure: the annuli's pressure [Pa], default the preset's ``P_s``.
    """
    act = platform.actuator
    p_s = act.supply_pressure if supply_pressure is None else supply_pressure
    f = np.asarray(leg_forces, dtype=np.float64)
    return (f + act.annulus_area * p_s) / act.bore_area


def holding_pressures(platform, pose=None, *, legs, payload_mass=0.0):
    """Blind-end pressures (6,) [Pa] that hold the platform still at ``pose`` (default home).

    Eq. 14 (``legs='none'``) or eq. 13 (``'paper'``, ``'exact'``) static leg forces
    (:func:`stewart_platform.dynamics.static_leg_forces`) through :func:`static_pressures`.

    :param pose: (6,) [m, rad]; :param payload_mass: extra mass at the platform CoM [kg].
    """
    return static_pressures(platform, static_leg_forces(platform, pose, legs=legs,
                                                        payload_mass=payload_mass))


def home_pressure(platform, *, legs, payload_mass=0.0):
    """Static blind-end pressure at home [Pa]: the mean over the legs of :func:`holding_pressures`.

    (3.591 MPa for the default preset with ``legs='none'``, eq. 14.)
    """
    return float(np.mean(holding_pressures(platform, legs=legs, payload_mass=payload_mass)))


def oil_volume(platform, length=None):
    """Blind-end oil volume ``V_0 = A (l - l_min) + V_dead`` [m^3] of a leg of ``length`` [m]
    (default mid-stroke); the plant's :func:`chamber_volume` without its floor.
    """
    act, geo = platform.actuator, platform.geometry
    length = 0.5 * (geo.l_min + geo.l_max) if length is None else float(length)
    return act.bore_area * (length - geo.l_min) + act.dead_volume + act.line_volume


def effective_bulk_modulus(platform, p_c=None):
    """The modulus ``beta`` of the linear models at blind-end pressure ``p_c`` [Pa] (default the
    home pressure, eq. 14) [Pa]: the preset's ``beta`` when the fluid parts are off, else
    :func:`bulk_modulus` (pressure and entrained air), less ``p_c`` with
    ``fluid.uncompressed_volume`` (``beta / V_u = (beta - P_c) / V``, eq. 24).
    """
    act = platform.actuator
    if not (act.air_fraction > 0.0 or act.bulk_modulus_slope > 0.0 or act.uncompressed_volume):
        return act.bulk_modulus
    if p_c is None:
        p_c = home_pressure(platform, legs='none')
    beta = float(bulk_modulus(float(p_c), pack_hydraulics(platform)))
    return beta - float(p_c) if act.uncompressed_volume else beta


def oil_stiffness(platform, length=None, p_c=None):
    """Single-leg oil stiffness ``k_h = beta A^2 / V_0`` [N/m] at ``length`` [m] (default
    mid-stroke); ``V_0`` is :func:`oil_volume`, ``beta`` :func:`effective_bulk_modulus` at
    ``p_c`` [Pa] (default home).
    """
    act = platform.actuator
    return (effective_bulk_modulus(platform, p_c) * act.bore_area ** 2
            / oil_volume(platform, length))


@dataclass(frozen=True)
class OperatingPoint:
    """Linearisation coefficients of one leg at a pressure and spool position.

    :param p_c: blind-end pressure [Pa]; :param x_v: spool position [m].
    :param k_q: flow gain dQ/dX_v [m^2/s]; :param k_c: flow-pressure coefficient -dQ/dP_c
        [m^3/(s Pa)]; :param k_q_outside_lap: flow gain just outside the lap [m^2/s].
    """

    p_c: float
    x_v: float
    k_q: float
    k_c: float
    k_q_outside_lap: float


def operating_point(platform, p_c, x_v=None):
    """Flow gain and flow-pressure coefficient of the valve at ``(p_c, x_v)`` (null by default)."""
    hp = pack_hydraulics(platform)
    if x_v is None:
        x_v = null_spool(p_c, hp)
    s1 = orifice(hp[H_PS] - p_c, hp[H_PCR])
    s2 = orifice(p_c - hp[H_PT], hp[H_PCR])
    d1 = orifice_slope(hp[H_PS] - p_c, hp[H_PCR])
    d2 = orifice_slope(p_c - hp[H_PT], hp[H_PCR])
    u = hp[H_U]
    open1, open2 = max(u + x_v, 0.0), max(u - x_v, 0.0)
    k_q = hp[H_KOR] * ((s1 if u + x_v > 0 else 0.0) + (s2 if u - x_v > 0 else 0.0))
    k_c = hp[H_KOR] * (open1 * d1 + open2 * d2) + 2.0 * hp[H_CL]
    return OperatingPoint(float(p_c), float(x_v), float(k_q), float(k_c), float(hp[H_KOR] * s1))


@dataclass(frozen=True)
class NullCharacteristics:
    """A valve's null as a datasheet gives it, at blind-end pressure ``p_c`` [Pa].

    :param x_v: null spool [m]; :param leakage: supply-to-tank flow through the spool at the null
        [m^3/s] (the P land's flow, equal to the T land's); :param k_q: small-signal flow gain
        dQ/dX_v [m^2/s]; :param k_c: flow-pressure coefficient -dQ/dP_c [m^3/(s Pa)];
        :param pressure_gain: blocked-port pressure gain ``K_q / K_c`` [Pa/m];
        :param pressure_gain_pct: the same in % of P_s per 1 % of X_max.
    """

    p_c: float
    x_v: float
    leakage: float
    k_q: float
    k_c: float
    pressure_gain: float
    pressure_gain_pct: float


def null_characteristics(platform, p_c=None):
    """:class:`NullCharacteristics` of the preset's valve at ``p_c`` (default the home pressure,
    eq. 14): lap (underlap U) and laminar leakage (``C_l``) together.
    """
    act = platform.actuator
    p_c = home_pressure(platform, legs='none') if p_c is None else float(p_c)
    hp = pack_hydraulics(platform)
    op = operating_point(platform, p_c)
    leak = supply_land_flow(op.x_v, p_c, act.supply_pressure, hp)
    gain = op.k_q / op.k_c if op.k_c > 0.0 else math.inf
    return NullCharacteristics(p_c, op.x_v, float(leak), op.k_q, op.k_c, gain,
                               gain * 0.01 * act.spool_max / act.supply_pressure * 100.0)


def null_region_for(platform, leakage, pressure_gain_pct, p_c=None):
    """Underlap U [m] and leakage conductance C_l [m^3/(s Pa)] that give a datasheet's null
    leakage ``leakage`` [m^3/s] and pressure gain ``pressure_gain_pct`` (% of P_s per 1 % of
    X_max) at ``p_c`` (default home): the root in U of the pressure gain, with C_l at each U the
    root of the null leakage (the lap's orifice flow plus ``C_l (P_s - P_c)``).

    :raises InputError: when no U >= 0 gives both (the pressure gain is then too low for the
        leakage, or the leakage too low for it).
    """
    from scipy.optimize import brentq
    act = platform.actuator
    p_c = home_pressure(platform, legs='none') if p_c is None else float(p_c)

    def with_leak(u, c_l):
        return platform.replace(valve__underlap_m=u, valve__leakage_conductance_m3pspa=c_l)

    def variant(u):
        c_max = leakage / (act.supply_pressure - p_c)
        if null_characteristics(with_leak(u, 0.0), p_c).leakage >= leakage:
            return with_leak(u, 0.0)
        c_l = brentq(lambda c: null_characteristics(with_leak(u, c), p_c).leakage - leakage,
                     0.0, c_max, xtol=1e-20, rtol=1e-12)
        return with_leak(u, c_l)

    def miss(u):
        return null_characteristics(variant(u), p_c).pressure_gain_pct - pressure_gain_pct

    u_max = brentq(lambda u: null_characteristics(platform.replace(
        valve__underlap_m=u, valve__leakage_conductance_m3pspa=0.0), p_c).leakage - leakage,
        1e-9, act.spool_max)
    lo, hi = 1e-9, u_max * (1.0 - 1e-9)
    if miss(lo) * miss(hi) > 0.0:
        raise InputError(f'no underlap in [0, {u_max:.3g}] m gives {pressure_gain_pct:g} % of '
                         f'P_s per 1 % with a null leakage of {leakage:.3g} m^3/s')
    u = brentq(miss, lo, hi, xtol=1e-13)
    v = variant(u)
    return u, v.actuator.leakage_conductance


@dataclass(frozen=True)
class LegLinearModel:
    """The paper's linear single-cylinder model (eq. 31) at an operating point.

    :param mass: load mass M [kg]; :param volume: oil volume V_0 [m^3]; :param k_q, k_c: valve
        coefficients; :param omega_h, xi_h: hydraulic natural frequency [rad/s] and damping;
        :param omega_e, xi_e: valve; :param area: A [m^2]; :param spool_max: X_max [m].
    """

    mass: float
    volume: float
    area: float
    beta: float
    friction: float
    k_q: float
    k_c: float
    omega_h: float
    xi_h: float
    omega_e: float
    xi_e: float
    spool_max: float

    def state_space(self, include_kc=True):
        """5th-order state space, states (l, l_dot, P_c, X_v, X_v_dot), inputs (u, f).

        ``u`` is the normalised spool command (X_c = u X_max), ``f`` an external force on the leg
        [N] (opposing extension); outputs (l, X_v, P_c) about the operating point.
        """
        from scipy import signal
        cap = self.volume / self.beta
        kc = self.k_c if include_kc else 0.0
        we, xe = self.omega_e, self.xi_e
        a = np.array([
            [0.0, 1.0, 0.0, 0.0, 0.0],
            [0.0, -self.friction / self.mass, self.area / self.mass, 0.0, 0.0],
            [0.0, -self.area / cap, -kc / cap, self.k_q / cap, 0.0],
            [0.0, 0.0, 0.0, 0.0, 1.0],
            [0.0, 0.0, 0.0, -we * we, -2.0 * xe * we]])
        b = np.array([[0.0, 0.0], [0.0, -1.0 / self.mass], [0.0, 0.0],
                      [0.0, 0.0], [we * we * self.spool_max, 0.0]])
        c = np.array([[1.0, 0, 0, 0, 0], [0, 0, 0, 1.0, 0], [0, 0, 1.0, 0, 0]])
        return signal.StateSpace(a, b, c, np.zeros((3, 2)))

    def leaky_cylinder(self, k_c=None, k_q=None):
        """``(G, omega, xi)`` of ``l / X_v`` with the valve's flow-pressure coefficient ``K_c``.

        The spool-to-length part of :meth:`state_space` (``include_kc=True``) as a closed form::

            l / X_v = (K_q / A) / (s (a_2 s^2 + a_1 s + a_0)),    a_2 = V_0 M / (beta A^2),
            a_1 = B V_0 / (beta A^2) + K_c M / A^2,                a_0 = 1 + K_c B / A^2

        i.e. ``G / (s (s^2 / omega^2 + 2 xi s / omega + 1))``; ``K_c = 0`` gives eq. 31
        (``omega_h``, ``xi_h``).

        :param k_c: flow-pressure coefficient [m^3/(s Pa)], default the model's.
        :param k_q: flow gain [m^2/s], default the model's.
        :returns: ``(G [1/s], omega [rad/s], xi [-])``, floats.
        """
        k_c = self.k_c if k_c is None else float(k_c)
        k_q = self.k_q if k_q is None else float(k_q)
        a2 = self.area ** 2
        c2 = self.volume * self.mass / (self.beta * a2)
        c1 = self.friction * self.volume / (self.beta * a2) + k_c * self.mass / a2
        c0 = 1.0 + k_c * self.friction / a2
        return k_q / self.area / c0, math.sqrt(c0 / c2), c1 / (2.0 * math.sqrt(c0 * c2))

    def spool_tf(self):
        """Eq. 30: X_v / u = X_max / (s^2 / w_e^2 + 2 xi_e s / w_e + 1)."""
        from scipy import signal
        we, xe = self.omega_e, self.xi_e
        return signal.TransferFunction([self.spool_max], [1.0 / we ** 2, 2.0 * xe / we, 1.0])

    def length_per_spool_tf(self):
        """Eq. 31 without the valve: L / X_v = (K_q / A) / (s (s^2/w_h^2 + 2 xi_h s / w_h + 1))."""
        from scipy import signal
        wh, xh = self.omega_h, self.xi_h
        return signal.TransferFunction([self.k_q / self.area],
                                       [1.0 / wh ** 2, 2.0 * xh / wh, 1.0, 0.0])

    def length_tf(self):
        """Eq. 31, command to length: L / u (fifth order)."""
        from scipy import signal
        sp, lp = self.spool_tf(), self.length_per_spool_tf()
        return signal.TransferFunction(np.polymul(sp.num, lp.num), np.polymul(sp.den, lp.den))

    def compliance_tf(self):
        """Eq. 31's force term: L / F = -(V_0 / (A^2 beta)) / (s^2/w_h^2 + 2 xi_h s/w_h + 1)."""
        from scipy import signal
        wh, xh = self.omega_h, self.xi_h
        return signal.TransferFunction([-self.volume / (self.area ** 2 * self.beta)],
                                       [1.0 / wh ** 2, 2.0 * xh / wh, 1.0])

    def volume_tf(self, p_s_annulus=0.0):
        """Eq. 36: ``(l - L) / V_u = K_v / (s^2/w_n^2 + 2 xi s/w_n + 1)``,
        ``K_v = (1 - P_s a / (A beta)) / A``.

        :param p_s_annulus: ``P_s a`` [N]; 0 gives the ``beta >> P_c`` limit.
        """
        from scipy import signal
        wh, xh = self.omega_h, self.xi_h
        k_v = (1.0 - p_s_annulus / (self.area * self.beta)) / self.area
        return signal.TransferFunction([k_v], [1.0 / wh ** 2, 2.0 * xh / wh, 1.0])


def leg_linear_model(platform, mass, length=None, p_c=None, x_v=None, outside_lap=False):
    """Eq. 31 for one leg carrying ``mass`` at ``length`` (default mid-stroke), pressure ``p_c``.

    :param mass: load mass M on the leg [kg] (e.g. the heave-equivalent mass).
    :param length: leg length [m] (default mid-stroke); the oil volume is
        ``A (l - l_min) + V_dead`` (:func:`oil_volume`).
    :param p_c: blind-end pressure [Pa]; default: the mean static pressure of the platform
        hanging at home (eq. 14, ``P_c0 = (f + a P_s) / A``, :func:`home_pressure`).
    :param x_v: spool position [m], default the null spool at ``p_c``.
    :param outside_lap: use the flow gain just outside the lap (large-signal K_q).
    :returns: :class:`LegLinearModel` with ``omega_h = A sqrt(beta / (V_0 M))`` and
        ``xi_h = B / (2 A) sqrt(V_0 / (beta M))``.
    """
    act = platform.actuator
    if not (np.isfinite(mass) and mass > 0.0):
        raise InputError(f'mass = {mass!r} must be finite and positive [kg]')
    area = act.bore_area
    if p_c is None:
        p_c = home_pressure(platform, legs='none')
    op = operating_point(platform, p_c, x_v)
    volume = oil_volume(platform, length)
    beta = effective_bulk_modulus(platform, p_c)
    omega_h = area * math.sqrt(beta / (volume * mass))
    xi_h = act.viscous_friction / (2.0 * area) * math.sqrt(volume / (beta * mass))
    k_q = op.k_q_outside_lap if outside_lap else op.k_q
    return LegLinearModel(float(mass), float(volume), float(area), float(beta),
                          float(act.viscous_friction), float(k_q), float(op.k_c), omega_h, xi_h,
                          act.omega_e, act.valve_damping, act.spool_max)
