# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Motion cueing, ROS-free: vehicle motion in, platform poses out (docs/cueing.md).

:class:`CueingEngine` turns a vehicle motion (the specific force ``f`` [m/s^2] and angular
velocity ``omega`` [rad/s] the rider would feel, head frame x forward, y left, z up) into
platform poses at a fixed rate, in stages:

1. **input check** (:class:`stewart_control.vehicle_motion.InputGuard`): non-finite samples
   rejected, absurd values (a crash in the data) clipped, both counted; no sample for
   ``input_timeout_s``: the vehicle counts as at rest (``f = (0, 0, g)``, ``omega = 0``), so
   the washout brings the platform back to neutral; none for ``park_after_s``: the engine parks.
2. **scaling and soft limiting** per axis: ``scale_*`` times the cue (the specific force less
   gravity, the angular velocity), then ``L tanh(x / L)`` with the limits ``limit_*``.
3. **washout**: ``algorithm = 'classical'`` (:class:`ClassicalWashout`, Reid and Nahon) or
   ``'mpc'`` (:class:`MpcWashout`, a model-predictive variant that minimises the perceived
   specific-force error through the otolith model, within the workspace and the tilt-rate
   threshold).
4. **the pose**: the washout moves the rider's head point (``head_offset_m`` in {p}); the
   platform pose follows from it and the attitude.
5. **engage and park**: the cue's excursion from home is faded in over ``fade_in_s`` when the
   motion is enabled and out over ``fade_out_s`` when it is disabled or the input is gone
   (smoothstep), then the engine holds home (state ``parked``).
6. **workspace** (:class:`WorkspaceLimiter`): along the line from home, the pose is softly
   limited to the stroke less ``workspace_margin_m``, through the project's inverse kinematics:
   the output never leaves it, whatever the input.
7. **rates**: the pose's translation and rotation are limited to ``max_velocity_mps``,
   ``max_acceleration_mps2``, ``max_angular_velocity_radps``, ``max_angular_acceleration_radps2``
   (:class:`stewart_control.setpoint.RateLimiter`); a step that would leave the stroke is not
   taken (the previous pose is held, counted).

Parameters: :data:`CUEING_PARAMS` (name, unit, range: :class:`stewart_platform.schema.Param`),
the file ``config/cueing/default.yaml`` (``/**: ros__parameters:``, also the cueing node's
parameter file), :func:`load_params`.
"""

import math
from pathlib import Path

import numpy as np
from scipy import signal

from stewart_control.setpoint import RateLimiter
from stewart_control.vehicle_motion import GRAVITY, InputGuard
from stewart_control.vestibular import otolith_tf
from stewart_platform.errors import InputError, ParameterError
from stewart_platform.kinematics import leg_lengths
from stewart_platform.rotations import matrix_to_rpy, rotation_matrix
from stewart_platform.schema import Param

ALGORITHMS = ('classical', 'mpc')
STATES = ('parked', 'engaging', 'active', 'parking')


def _p(name, default, unit, low, high, description, kind='float', **kw):
    return Param(name, kind, default, unit, low, high, description=description, **kw)


#: The cueing parameters (one YAML, config/cueing/default.yaml; the cueing node declares them).
CUEING_PARAMS = (
    Param('algorithm', 'string', 'classical', choices=ALGORITHMS,
          description="washout: 'classical' (Reid and Nahon) or 'mpc' (model-predictive)"),
    _p('rate_hz', 100.0, 'Hz', 10.0, 1000.0, 'rate of the cueing filters and of pose_command'),
    _p('scale_x', 0.5, '-', 0.0, 2.0, 'scale of the longitudinal cue (specific force)'),
    _p('scale_y', 0.5, '-', 0.0, 2.0, 'scale of the lateral cue'),
    _p('scale_z', 0.4, '-', 0.0, 2.0, 'scale of the vertical cue'),
    _p('scale_roll', 0.4, '-', 0.0, 2.0, 'scale of the roll rate cue'),
    _p('scale_pitch', 0.4, '-', 0.0, 2.0, 'scale of the pitch rate cue'),
    _p('scale_yaw', 0.4, '-', 0.0, 2.0, 'scale of the yaw rate cue'),
    _p('limit_force_mps2', 4.0, 'm/s^2', 0.1, 50.0,
       'soft limit of each scaled specific-force cue (L tanh(x / L))'),
    _p('limit_rate_radps', 0.6, 'rad/s', 0.01, 10.0,
       'soft limit of each scaled angular-velocity cue'),
    _p('hp_translation_hz', 0.4, 'Hz', 0.01, 10.0,
       'natural frequency of the second-order translational high-pass'),
    _p('hp_translation_zeta', 1.0, '-', 0.3, 3.0, 'its damping ratio'),
    _p('hp_translation_first_order_hz', 0.1, 'Hz', 0.0, 10.0,
       'corner of the extra first-order translational high-pass (0: none)'),
    _p('hp_rotation_hz', 0.3, 'Hz', 0.01, 10.0,
       'natural frequency of the second-order rotational high-pass'),
    _p('hp_rotation_zeta', 1.0, '-', 0.3, 3.0, 'its damping ratio'),
    _p('tilt_lp_hz', 0.4, 'Hz', 0.01, 10.0,
       'natural frequency of the tilt-coordination low-pass'),
    _p('tilt_lp_zeta', 1.0, '-', 0.3, 3.0, 'its damping ratio'),
    _p('tilt_rate_limit_dps', 2.0, 'deg/s', 0.1, 30.0,
       'tilt-coordination rate limit (below the rotation threshold, 2.6-3.6 deg/s)'),
    _p('tilt_max_deg', 12.0, 'deg', 0.0, 30.0, 'largest tilt-coordination angle'),
    _p('head_offset_m', [0.0, 0.0, 0.8], 'm', -2.0, 2.0,
       "the rider's head in the platform frame {p} (the point the cues are for)",
       kind='float_array', length=3),
    _p('workspace_margin_m', 0.02, 'm', 0.0, 0.2,
       'margin inside each end of the leg stroke the poses keep'),
    _p('workspace_soft_start', 0.8, '-', 0.1, 1.0,
       'fraction of the way to the stroke limit (less the margin) where the soft limit begins'),
    _p('max_velocity_mps', 0.8, 'm/s', 0.01, 10.0, 'largest translational pose velocity'),
    _p('max_acceleration_mps2', 10.0, 'm/s^2', 0.1, 100.0,
       'largest translational pose acceleration'),
    _p('max_angular_velocity_radps', 0.6, 'rad/s', 0.01, 10.0, 'largest angular pose velocity'),
    _p('max_angular_acceleration_radps2', 8.0, 'rad/s^2', 0.1, 100.0,
       'largest angular pose acceleration'),
    _p('fade_in_s', 2.0, 's', 0.0, 60.0, 'fade-in of the cues from home when motion is enabled'),
    _p('fade_out_s', 2.0, 's', 0.0, 60.0, 'fade-out to home when motion is disabled'),
    _p('input_timeout_s', 0.2, 's', 0.0, 60.0, 'no vehicle motion this long: at rest',
       low_open=True),
    _p('park_after_s', 2.0, 's', 0.0, 3600.0, 'no vehicle motion this long: park',
       low_open=True),
    _p('max_specific_force_mps2', 50.0, 'm/s^2', 1.0, 1000.0,
       'vehicle specific-force components beyond this are clipped (a crash in the data)'),
    _p('max_angular_velocity_in_radps', 10.0, 'rad/s', 0.1, 100.0,
       'vehicle angular-velocity components beyond this are clipped'),
    # the mpc variant
    _p('mpc_horizon_s', 1.5, 's', 0.2, 10.0, 'mpc: prediction horizon'),
    _p('mpc_steps', 30, '-', 5, 200, 'mpc: steps of the horizon', kind='int'),
    _p('mpc_weight_position', 1.0, '1/m^2', 0.0, 1e6, 'mpc: weight of the displacement'),
    _p('mpc_weight_velocity', 0.2, 's^2/m^2', 0.0, 1e6, 'mpc: weight of the velocity'),
    _p('mpc_weight_tilt', 1.0, '1/rad^2', 0.0, 1e6, 'mpc: weight of the tilt angle'),
    _p('mpc_weight_input', 0.01, 's^4/m^2', 0.0, 1e6, 'mpc: weight of the acceleration'),
    _p('mpc_iterations', 60, '-', 5, 1000, 'mpc: ADMM iterations per step', kind='int'),
)
DEFAULTS = {p.name: p.default for p in CUEING_PARAMS}
_SPECS = {p.name: p for p in CUEING_PARAMS}


def check_params(values, source='cueing parameters'):
    """Validated parameters: the defaults updated with ``values`` (each checked against its
    :class:`~stewart_platform.schema.Param`).

    :raises ParameterError: naming the parameter, the value and the allowed range.
    """
    out = dict(DEFAULTS)
    for name, value in values.items():
        spec = _SPECS.get(name)
        if spec is None:
            raise ParameterError(f'{source}: unknown cueing parameter {name!r}', name=name)
        out[name] = spec.check(value)
    if out['park_after_s'] < out['input_timeout_s']:
        raise ParameterError(f'{source}: park_after_s {out["park_after_s"]:g} s is below '
                             f'input_timeout_s {out["input_timeout_s"]:g} s', name='park_after_s')
    return out


def load_params(path=None):
    """Parameters from a YAML file (``/**: ros__parameters:`` or a flat mapping), default
    ``config/cueing/default.yaml``.

    :raises ParameterError: a bad file or value (one line).
    """
    import yaml

    from stewart_platform.preset import config_dir
    path = Path(config_dir() / 'cueing' / 'default.yaml' if path is None else path)
    try:
        text = path.read_text()
        data = yaml.safe_load(text) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f'{path}: cannot read the cueing parameters: '
                             f'{getattr(exc, "strerror", None) or exc}') from None
    if isinstance(data, dict) and len(data) == 1 and isinstance(next(iter(data.values())), dict):
        inner = next(iter(data.values()))
        data = inner.get('ros__parameters', inner)
    if not isinstance(data, dict):
        raise ParameterError(f'{path}: not a mapping of cueing parameters')
    data = {k: v for k, v in data.items() if k in _SPECS}
    return check_params(data, source=str(path))


# -- filters ------------------------------------------------------------------------------------

class _Filter:
    """A SISO transfer function discretised (zero-order hold), stepped on 3 axes at once."""

    def __init__(self, num, den, dt):
        a, b, c, d, _ = signal.cont2discrete(signal.tf2ss(num, den), dt, method='zoh')
        self.a, self.b, self.c, self.d = a, b[:, 0], c[0], float(d[0, 0])
        self.x = np.zeros((a.shape[0], 3))

    def reset(self):
        self.x[:] = 0.0

    def step(self, u):
        """Output (3,) for input (3,)."""
        y = self.c @ self.x + self.d * u
        self.x = self.a @ self.x + np.outer(self.b, u)
        return y


def _hp2(f_hz, zeta):
    w = 2.0 * math.pi * f_hz
    return w, np.array([1.0, 2.0 * zeta * w, w * w])


def soft_limit(x, limit):
    """``L tanh(x / L)``: slope 1 at 0, never beyond ``L``."""
    return limit * np.tanh(np.asarray(x, dtype=np.float64) / limit)


def body_rates_to_euler_rates(rpy, omega):
    """Euler-angle rates (roll, pitch, yaw) of a body-frame angular velocity (3,)
    (``R = Rz Ry Rx``; singular at pitch +/-90 deg, clipped).
    """
    phi, theta = rpy[0], float(np.clip(rpy[1], -1.4, 1.4))
    sp, cp, tt, ct = math.sin(phi), math.cos(phi), math.tan(theta), math.cos(theta)
    t = np.array([[1.0, sp * tt, cp * tt], [0.0, cp, -sp], [0.0, sp / ct, cp / ct]])
    return t @ omega


class ClassicalWashout:
    """Classical washout (Reid and Nahon 1985, Nahon and Reid 1990), one step per sample.

    * translational channel: the scaled specific force, taken to the inertial frame with the
      simulator's attitude, plus gravity (``a = R f + (0, 0, -g)``), through a third-order
      high-pass (second-order at ``hp_translation_hz``, ``zeta``, times first-order at
      ``hp_translation_first_order_hz``) and integrated twice: the head point's displacement;
    * tilt coordination: the scaled longitudinal and lateral specific force through a
      second-order low-pass (``tilt_lp_hz``), tilted so that gravity gives it (pitch
      ``-asin(f_x / g)``, roll ``asin(f_y / g)``), at most ``tilt_max_deg``, with its rate
      limited to ``tilt_rate_limit_dps`` (below the rotation threshold: the tilt is not felt
      as a rotation);
    * rotational channel: the scaled angular velocity through a second-order high-pass
      (``hp_rotation_hz``), integrated to the Euler angles.

    :param prm: parameters (:func:`check_params`).
    """

    def __init__(self, prm):
        self.prm = prm
        self.dt = 1.0 / prm['rate_hz']
        w, den = _hp2(prm['hp_translation_hz'], prm['hp_translation_zeta'])
        wb = 2.0 * math.pi * prm['hp_translation_first_order_hz']
        if wb > 0.0:
            # a -> position: s^3 / ((s^2 + 2 z w s + w^2)(s + wb)) / s^2
            self.trans = _Filter([1.0, 0.0], np.polymul(den, [1.0, wb]), self.dt)
        else:
            self.trans = _Filter([1.0], den, self.dt)
        w, den = _hp2(prm['tilt_lp_hz'], prm['tilt_lp_zeta'])
        self.tilt_lp = _Filter([w * w], den, self.dt)
        w, den = _hp2(prm['hp_rotation_hz'], prm['hp_rotation_zeta'])
        self.rot = _Filter([1.0, 0.0], den, self.dt)            # omega -> HP rate, as s / (.)
        self.reset()

    def reset(self):
        """Back to neutral: filters at rest, no tilt."""
        for f in (self.trans, self.tilt_lp, self.rot):
            f.reset()
        self.tilt = np.zeros(2)                 # roll, pitch of the tilt coordination [rad]
        self.angles = np.zeros(3)               # roll, pitch, yaw of the rotational channel
        self.attitude = np.zeros(3)
        self.tilt_limited = 0

    def step(self, f_cue, w_cue):
        """One sample: ``f_cue`` the scaled specific force (3,) (at rest (0, 0, g)), ``w_cue``
        the scaled angular velocity (3,). Returns ``(displacement (3,) [m], rpy (3,) [rad])``
        of the head point from neutral.
        """
        prm, dt = self.prm, self.dt
        # tilt coordination
        f_lp = self.tilt_lp.step(np.array([f_cue[0], f_cue[1], 0.0]))
        tmax = math.radians(prm['tilt_max_deg'])
        want = np.array([math.asin(float(np.clip(f_lp[1] / GRAVITY, -1.0, 1.0))),
                         -math.asin(float(np.clip(f_lp[0] / GRAVITY, -1.0, 1.0)))])
        want = np.clip(want, -tmax, tmax)
        rate = math.radians(prm['tilt_rate_limit_dps']) * dt
        step = np.clip(want - self.tilt, -rate, rate)
        if np.any(step != want - self.tilt):
            self.tilt_limited += 1
        self.tilt = self.tilt + step
        # rotational channel: high-passed body rates integrated to Euler angles
        w_hp = self.rot.step(w_cue)
        self.angles = self.angles + dt * body_rates_to_euler_rates(self.angles, w_hp)
        self.attitude = self.angles + np.array([self.tilt[0], self.tilt[1], 0.0])
        # translational channel, in the inertial frame
        a = rotation_matrix(self.attitude) @ f_cue + np.array([0.0, 0.0, -GRAVITY])
        d = self.trans.step(a)
        return d, self.attitude.copy()


# -- the mpc variant ----------------------------------------------------------------------------

def _admm_qp(g, a, lo, hi, x0, z0, y0, kkt_inv, rho, iters, sigma=1e-6):
    """ADMM for ``min 1/2 x'Hx + g'x`` s.t. ``lo <= A x <= hi`` (OSQP's splitting with a
    fixed ``rho``; ``kkt_inv`` is ``(H + sigma I + rho A'A)^-1``, computed once); warm started;
    returns ``(x, z, y)``.
    """
    x, z, y = x0, z0, y0
    at = a.T
    mg = kkt_inv @ g
    mat = kkt_inv @ at
    for _ in range(iters):
        x = sigma * (kkt_inv @ x) - mg + mat @ (rho * z - y)
        ax = a @ x
        z = np.clip(ax + y / rho, lo, hi)
        y = y + rho * (ax - z)
    return x, z, y


class _MpcAxis:
    """One horizontal axis of :class:`MpcWashout`: displacement and tilt against the perceived
    specific force (see there).
    """

    def __init__(self, prm, dt, p_max, v_max, a_max, tilt_max, tilt_rate):
        self.dt = dt
        n = int(prm['mpc_steps'])
        h = prm['mpc_horizon_s'] / n
        self.n = n
        # the otolith model, discretised at the horizon step, on the specific-force error
        num, den = otolith_tf()
        ao, bo, co, do, _ = signal.cont2discrete(signal.tf2ss(num, den), h, method='zoh')
        self.oto_a, self.oto_b, self.oto_c, self.oto_d = ao, bo[:, 0], co[0], float(do[0, 0])
        ad, bd, _, _, _ = signal.cont2discrete(signal.tf2ss(num, den), dt, method='zoh')
        self.oto_a_dt, self.oto_b_dt = ad, bd[:, 0]
        # prediction: state s = [p, v, tilt, oto (2)], inputs u = [a, tilt_rate] per step
        nz = 3 + ao.shape[0]
        am = np.eye(nz)
        am[0, 1] = h
        am[3:, 3:] = ao
        am[3:, 2] = bo[:, 0] * GRAVITY            # the tilt's gravity part enters the error
        bm = np.zeros((nz, 2))
        bm[0, 0] = 0.5 * h * h
        bm[1, 0] = h
        bm[2, 1] = h
        bm[3:, 0] = bo[:, 0]
        em = np.zeros(nz)
        em[3:] = -bo[:, 0]                        # minus the vehicle's force
        # the error output e = C_o z + D_o (a + g tilt - f_ref)
        cz = np.zeros(nz)
        cz[3:] = co[0]
        cz[2] = do[0, 0] * GRAVITY
        # stack the predictions: s_k = F_k s0 + G_k U + H_k f_ref
        nu = 2 * n
        fs, gs, hs = [np.eye(nz)], [np.zeros((nz, nu))], [np.zeros(nz)]
        for k in range(n):
            g_next = am @ gs[-1]
            g_next[:, 2 * k:2 * k + 2] += bm
            fs.append(am @ fs[-1])
            gs.append(g_next)
            hs.append(am @ hs[-1] + em)
        self.F, self.G, self.Hf = np.array(fs[1:]), np.array(gs[1:]), np.array(hs[1:])
        # error rows: e_k = cz s_k + D_o a_k - D_o f_ref (evaluated at the step's start state)
        e_u = np.zeros((n, nu))
        e_s = np.zeros((n, nz))
        e_f = np.zeros(n)
        for k in range(n):
            prev_g = gs[k]
            e_u[k] = cz @ prev_g
            e_u[k, 2 * k] += do[0, 0]
            e_s[k] = cz @ fs[k]
            e_f[k] = cz @ hs[k] - do[0, 0]
        self.e_u, self.e_s, self.e_f = e_u, e_s, e_f
        wp, wv, wt = prm['mpc_weight_position'], prm['mpc_weight_velocity'], prm['mpc_weight_tilt']
        wa = prm['mpc_weight_input']
        # cost 1/2 U'HU + g'U
        sel_p, sel_v, sel_t = self.G[:, 0, :], self.G[:, 1, :], self.G[:, 2, :]
        w_u = np.zeros(nu)
        w_u[0::2] = wa
        w_u[1::2] = wa * 0.1
        self.H = (e_u.T @ e_u + wp * sel_p.T @ sel_p + wv * sel_v.T @ sel_v
                  + wt * sel_t.T @ sel_t + np.diag(w_u))
        self.H = 0.5 * (self.H + self.H.T)
        self.weights = (wp, wv, wt)
        # constraints: inputs, then p, v, tilt over the horizon
        self.A = np.vstack([np.eye(nu), sel_p, sel_v, sel_t])
        lo_u = np.empty(nu)
        hi_u = np.empty(nu)
        lo_u[0::2], hi_u[0::2] = -a_max, a_max
        lo_u[1::2], hi_u[1::2] = -tilt_rate, tilt_rate
        self.lo0 = np.concatenate([lo_u, np.full(n, -p_max), np.full(n, -v_max),
                                   np.full(n, -tilt_max)])
        self.hi0 = -self.lo0
        self.rho = 0.1
        self.kkt_inv = np.linalg.inv(self.H + 1e-6 * np.eye(nu) + self.rho * self.A.T @ self.A)
        self.kkt_at = self.kkt_inv @ self.A.T
        self.iters = int(prm['mpc_iterations'])
        self.tilt_rate, self.a_max = tilt_rate, a_max
        # re-plan once per horizon step (its first input covers that long), hold in between
        self.every = max(1, int(round(h / dt)))
        self.reset()

    def reset(self):
        nu = 2 * self.n
        self.s = np.zeros(3 + self.oto_a.shape[0])      # p, v, tilt, otolith states
        self.U = np.zeros(nu)
        self.z = np.zeros(self.A.shape[0])
        self.y = np.zeros(self.A.shape[0])
        self.count = 0
        self.u_now = (0.0, 0.0)
        self.solves = 0

    def step(self, f_ref):
        """One cueing step with the plan's first input (re-planned every horizon step);
        returns ``(p, tilt)``.
        """
        if self.count % self.every == 0:
            self._plan(f_ref)
        self.count += 1
        a, tr = self.u_now
        s0 = self.s
        dt = self.dt
        p, v, tilt = s0[0], s0[1], s0[2]
        p, v, tilt = p + v * dt + 0.5 * a * dt * dt, v + a * dt, tilt + tr * dt
        # the otolith state follows the error over the cueing step (its model at dt)
        oto = self.oto_a_dt @ s0[3:] + self.oto_b_dt * (a + GRAVITY * s0[2] - f_ref)
        self.s = np.concatenate([[p, v, tilt], oto])
        return p, tilt

    def _plan(self, f_ref):
        """Solve the programme from the current state; keep its first input."""
        self.solves += 1
        s0 = self.s
        wp, wv, wt = self.weights
        base_p = self.F[:, 0, :] @ s0 + self.Hf[:, 0] * f_ref
        base_v = self.F[:, 1, :] @ s0 + self.Hf[:, 1] * f_ref
        base_t = self.F[:, 2, :] @ s0 + self.Hf[:, 2] * f_ref
        base_e = self.e_s @ s0 + self.e_f * f_ref
        g = (self.e_u.T @ base_e + wp * self.G[:, 0, :].T @ base_p
             + wv * self.G[:, 1, :].T @ base_v + wt * self.G[:, 2, :].T @ base_t)
        nu = 2 * self.n
        off = np.concatenate([np.zeros(nu), base_p, base_v, base_t])
        # warm start: shift the previous solution by one step
        u0 = np.concatenate([self.U[2:], self.U[-2:]])
        z0 = self.A @ u0
        u, z, y = _admm_qp(g, self.A, self.lo0 - off, self.hi0 - off, u0, z0, self.y,
                           self.kkt_inv, self.rho, self.iters)
        self.U, self.z, self.y = u, z, y
        self.u_now = (float(np.clip(u[0], -self.a_max, self.a_max)),
                      float(np.clip(u[1], -self.tilt_rate, self.tilt_rate)))


class MpcWashout:
    """A model-predictive washout: the longitudinal and lateral axes solved as a small
    quadratic programme each sample, the others as in :class:`ClassicalWashout`.

    Per horizontal axis the state is the head point's displacement ``p``, velocity ``v`` and
    the tilt ``tau`` that makes gravity push along the axis; the inputs are the acceleration
    ``a`` and the tilt rate. The rider feels ``f = a + g tau`` through the otolith model
    (:mod:`stewart_control.vestibular`); over ``mpc_horizon_s`` (``mpc_steps`` steps, the
    vehicle's specific force held constant) the programme minimises the perceived error
    squared plus ``mpc_weight_position p^2 + mpc_weight_velocity v^2 + mpc_weight_tilt tau^2``
    and a small input weight, subject to ``|p|`` within the axis's share of the workspace
    (its single-axis extent less the margin, times ``workspace_soft_start``), ``|v|``, ``|a|``
    and ``|tau|`` within the pose limits and ``tilt_max_deg``, and the tilt rate within
    ``tilt_rate_limit_dps`` (the rotation threshold). Where the classical filters wash out
    early to stay safe for any input, the programme keeps a sustained cue as long as the
    workspace allows and then washes it out below the thresholds. Solved by ADMM (warm
    started, ``mpc_iterations``) once per horizon step, whose first input is applied until
    the next solve.

    :param prm: parameters; :param geometry: the platform's geometry (workspace extents).
    """

    def __init__(self, prm, geometry):
        from stewart_platform.kinematics import workspace_extents
        self.classical = ClassicalWashout(prm)
        self.dt = self.classical.dt
        ext, _ = workspace_extents(geometry, margin=prm['workspace_margin_m'])
        share = prm['workspace_soft_start']
        tmax = math.radians(prm['tilt_max_deg'])
        rate = math.radians(prm['tilt_rate_limit_dps'])
        self.axes = []
        for axis in (0, 1):
            p_max = share * float(min(-ext[axis, 0], ext[axis, 1]))
            self.axes.append(_MpcAxis(prm, self.dt, p_max, prm['max_velocity_mps'],
                                      prm['max_acceleration_mps2'], tmax, rate))
        self.reset()

    def reset(self):
        """Back to neutral."""
        self.classical.reset()
        for ax in self.axes:
            ax.reset()

    def step(self, f_cue, w_cue):
        """As :meth:`ClassicalWashout.step`."""
        d, att = self.classical.step(f_cue, w_cue)
        px, tx = self.axes[0].step(float(f_cue[0]))
        py, ty = self.axes[1].step(float(f_cue[1]))
        # the tilts: +f_x comes from pitching nose up (-pitch), +f_y from rolling (+roll)
        rot_only = self.classical.angles
        att = np.array([rot_only[0] + ty, rot_only[1] - tx, rot_only[2]])
        return np.array([px, py, d[2]]), att


# -- the pose, the workspace --------------------------------------------------------------------

def head_to_platform(home, head_offset, displacement, rpy):
    """Platform pose (6,) that puts the head point ``head_offset`` ({p}, m) at its home place
    plus ``displacement`` (3,) ({b}, m) with the attitude ``rpy`` (3,) from home.
    """
    home = np.asarray(home, dtype=np.float64)
    h = np.asarray(head_offset, dtype=np.float64)
    r_home = rotation_matrix(home[3:])
    r = rotation_matrix(np.asarray(rpy, dtype=np.float64)) @ r_home
    head = home[:3] + r_home @ h + displacement
    out = np.empty(6)
    out[:3] = head - r @ h
    out[3:] = matrix_to_rpy(r)
    return out


def head_motion(t, poses, head_offset):
    """What the rider's head undergoes on a pose trajectory: ``(f (K, 3), omega (K, 3))``.

    The head point ``p_h = d + R h`` (``h = head_offset`` in {p}) is differentiated twice
    (``numpy.gradient``, second order inside), ``f = R^T (a_h + (0, 0, g))`` in the head frame
    (the platform's axes), and the body angular velocity from ``R_k^T R_{k+1}`` (the
    skew-symmetric part over the step, centred).

    :param t: uniform times (K,) [s]; :param poses: (K, 6) [m, rad].
    """
    t = np.asarray(t, dtype=np.float64)
    q = np.asarray(poses, dtype=np.float64)
    if q.shape != (t.size, 6) or t.size < 3:
        raise InputError(f'head_motion: need (K, 6) poses for K >= 3 times, got {q.shape}')
    dt = float(t[1] - t[0])
    rot = rotation_matrix(q[:, 3:])
    head = q[:, :3] + np.einsum('nij,j->ni', rot, np.asarray(head_offset, dtype=np.float64))
    acc = np.gradient(np.gradient(head, dt, axis=0), dt, axis=0)
    f = np.einsum('nji,nj->ni', rot, acc + np.array([0.0, 0.0, GRAVITY]))
    rel = np.einsum('nji,njk->nik', rot[:-1], rot[1:])            # R_k^T R_{k+1}
    w_mid = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0],
                      rel[:, 1, 0] - rel[:, 0, 1]], axis=1) / (2.0 * dt)
    w = np.empty_like(f)
    w[1:-1] = 0.5 * (w_mid[:-1] + w_mid[1:])
    w[0], w[-1] = w_mid[0], w_mid[-1]
    return f, w


class WorkspaceLimiter:
    """Soft limit of a pose along the line from home, inside the stroke less a margin.

    For an excursion ``e = pose - home`` the usage ``r`` is the inverse of the largest ``s``
    with ``home + s e`` inside ``[l_min + margin, l_max - margin]`` on every leg (bisection on
    the project's IK). Up to ``r0`` the pose passes unchanged; beyond, ``r`` is mapped to
    ``r0 + (1 - r0) tanh((r - r0) / (1 - r0))`` < 1, so the output is always strictly inside.

    :param geometry: platform geometry; :param margin: [m]; :param r0: ``workspace_soft_start``.
    """

    def __init__(self, geometry, margin, r0):
        self.geo = geometry
        self.lo, self.hi = geometry.l_min + margin, geometry.l_max - margin
        self.home = np.array(geometry.home_pose, dtype=np.float64)
        mid = leg_lengths(geometry, self.home)
        self._half = np.minimum(mid - self.lo, self.hi - mid)
        self._mid = mid
        self.r0 = float(r0)
        self.limited = 0
        self.last_usage = 0.0

    def _inside(self, s, e):
        lengths = leg_lengths(self.geo, self.home + np.outer(np.atleast_1d(s), e))
        return np.all((lengths >= self.lo) & (lengths <= self.hi), axis=-1)

    def usage(self, pose):
        """The usage ``r`` of ``pose`` (0 at home, 1 on the limit)."""
        e = np.asarray(pose, dtype=np.float64) - self.home
        if not np.any(e):
            return 0.0
        lengths = leg_lengths(self.geo, self.home + e)
        rough = float(np.max(np.abs(lengths - self._mid) / self._half))
        if rough < 0.5 * self.r0:
            return rough                           # far inside: a leg-space estimate is enough
        grid = np.linspace(0.0, 4.0, 65)[1:]
        ok = self._inside(grid, e)
        if np.all(ok):
            return 0.25 * rough
        first = int(np.argmin(ok))
        lo = 0.0 if first == 0 else grid[first - 1]
        hi = grid[first]
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            if self._inside(mid, e)[0]:
                lo = mid
            else:
                hi = mid
        return 1.0 / max(lo, 1e-12)

    def limit(self, pose):
        """The pose, softly limited; ``last_usage`` is its usage before the limit."""
        pose = np.asarray(pose, dtype=np.float64)
        r = self.usage(pose)
        self.last_usage = r
        r0 = self.r0
        if r <= r0:
            return pose
        self.limited += 1
        g = r0 + (1.0 - r0) * math.tanh((r - r0) / (1.0 - r0)) if r0 < 1.0 else 1.0
        g = min(g, 1.0 - 1e-6)
        return self.home + (pose - self.home) * (g / r)

    def inside(self, pose):
        """Whether every leg of ``pose`` is inside the stroke less the margin."""
        return bool(self._inside(1.0, np.asarray(pose, dtype=np.float64) - self.home)[0])


# -- the engine ---------------------------------------------------------------------------------

def _smooth(x):
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


class CueingEngine:
    """Vehicle motion to platform poses, with engage and park (see the module docstring).

    Call :meth:`sample` with each vehicle-motion sample as it comes and :meth:`step` once per
    cueing period (``1 / rate_hz``) with the time ``t`` [s] of the node's clock; :meth:`enable`
    switches the motion on or off.

    :param platform: the preset (:class:`~stewart_platform.preset.Platform`).
    :param prm: parameters (:func:`check_params`).
    """

    def __init__(self, platform, prm=None):
        self.prm = prm = check_params({} if prm is None else prm)
        geo = platform.geometry
        self.home = np.array(geo.home_pose, dtype=np.float64)
        self.dt = 1.0 / prm['rate_hz']
        self.washout = ClassicalWashout(prm) if prm['algorithm'] == 'classical' else \
            MpcWashout(prm, geo)
        self.workspace = WorkspaceLimiter(geo, prm['workspace_margin_m'],
                                          prm['workspace_soft_start'])
        self.guard = InputGuard(prm['max_specific_force_mps2'],
                                prm['max_angular_velocity_in_radps'])
        self.scale_f = np.array([prm['scale_x'], prm['scale_y'], prm['scale_z']])
        self.scale_w = np.array([prm['scale_roll'], prm['scale_pitch'], prm['scale_yaw']])
        self.lim_trans = RateLimiter()
        self.lim_rot = RateLimiter()
        self.state = 'parked'
        self.enabled = False
        self.weight = 0.0
        self._fade_t0 = None
        self._fade_from = 0.0
        self.last_input_t = None
        self.input = (np.array([0.0, 0.0, GRAVITY]), np.zeros(3))
        self.pose = self.home.copy()
        self.cue = self.home.copy()
        self.counts = {'steps': 0, 'held (stroke)': 0, 'input timeouts': 0, 'auto parks': 0}
        self.input_stale = True

    # -- inputs ---------------------------------------------------------------------------------
    def sample(self, t, specific_force, angular_velocity):
        """A vehicle-motion sample at ``t`` [s]; raises :class:`InputError` for one to reject
        (counted in ``guard.counts``).
        """
        self.input = self.guard.check(specific_force, angular_velocity)
        self.last_input_t = float(t)

    def enable(self, on, t):
        """Motion on (fade in from home) or off (fade out to home) at ``t`` [s]."""
        on = bool(on)
        if on == self.enabled:
            return
        self.enabled = on
        if on and self.state in ('parked', 'parking'):
            self._start_fade('engaging', t)
        elif not on and self.state in ('engaging', 'active'):
            self._start_fade('parking', t)

    def _start_fade(self, state, t):
        self.state = state
        self._fade_t0 = t
        self._fade_from = self.weight

    # -- the step -------------------------------------------------------------------------------
    def step(self, t):
        """The platform pose (6,) at ``t`` [s] (one cueing period after the previous step)."""
        prm = self.prm
        self.counts['steps'] += 1
        f, w = self.input
        age = math.inf if self.last_input_t is None else t - self.last_input_t
        stale = age > prm['input_timeout_s']
        if stale and not self.input_stale:
            self.counts['input timeouts'] += 1
        self.input_stale = stale
        if stale:
            f, w = np.array([0.0, 0.0, GRAVITY]), np.zeros(3)
        if age > prm['park_after_s'] and self.state in ('engaging', 'active'):
            self.counts['auto parks'] += 1
            self._start_fade('parking', t)
        elif not stale and self.enabled and self.state == 'parked':
            self._start_fade('engaging', t)
        self._fade(t)
        if self.state == 'parked':
            self.washout.reset()
            cue = self.home.copy()
        else:
            cue_f = soft_limit(self.scale_f * (f - np.array([0.0, 0.0, GRAVITY])),
                               prm['limit_force_mps2']) + np.array([0.0, 0.0, GRAVITY])
            cue_w = soft_limit(self.scale_w * w, prm['limit_rate_radps'])
            d, rpy = self.washout.step(cue_f, cue_w)
            cue = head_to_platform(self.home, prm['head_offset_m'], d, rpy)
        self.cue = cue
        target = self.workspace.limit(self.home + self.weight * (cue - self.home))
        out = np.empty(6)
        out[:3] = self.lim_trans(target[:3], self.dt, prm['max_velocity_mps'],
                                 prm['max_acceleration_mps2'], -np.inf, np.inf)
        out[3:] = self.lim_rot(target[3:], self.dt, prm['max_angular_velocity_radps'],
                               prm['max_angular_acceleration_radps2'], -np.inf, np.inf)
        if not self.workspace.inside(out):
            # the limited step would leave the stroke (the workspace is not convex): hold
            self.counts['held (stroke)'] += 1
            out = self.pose.copy()
            self.lim_trans.reset()
            self.lim_rot.reset()
            self.lim_trans(out[:3], self.dt, 0.0, 0.0, -np.inf, np.inf)
            self.lim_rot(out[3:], self.dt, 0.0, 0.0, -np.inf, np.inf)
        self.pose = out
        return out

    def _fade(self, t):
        prm = self.prm
        if self.state == 'engaging':
            span = prm['fade_in_s']
            x = 1.0 if span <= 0.0 else (t - self._fade_t0) / span
            self.weight = self._fade_from + (1.0 - self._fade_from) * _smooth(x)
            if x >= 1.0:
                self.state, self.weight = 'active', 1.0
        elif self.state == 'parking':
            span = prm['fade_out_s']
            x = 1.0 if span <= 0.0 else (t - self._fade_t0) / span
            self.weight = self._fade_from * (1.0 - _smooth(x))
            if x >= 1.0:
                self.state, self.weight = 'parked', 0.0


def run(platform, motion, prm=None, enable_at=0.0, disable_at=None):
    """Run a :class:`CueingEngine` along a vehicle motion (offline).

    :param motion: :class:`stewart_control.vehicle_motion.VehicleMotion`.
    :param enable_at: time [s] (from the motion's start) the motion is enabled.
    :param disable_at: time it is disabled (default never); the run goes on for
        ``fade_out_s`` more after it.
    :returns: dict ``t`` (K,) [s], ``poses`` (K, 6), ``usage`` (K,) (workspace usage before
        the soft limit), ``states`` (K,) of the engine, ``input`` (K, 6) (the checked vehicle
        motion fed at each step: f, omega), ``engine``.
    """
    eng = CueingEngine(platform, prm)
    dt = eng.dt
    end = motion.duration_s
    if disable_at is not None:
        end = max(end, disable_at + eng.prm['fade_out_s'] + 0.5)
    n = int(round(end / dt)) + 1
    t = np.arange(n) * dt
    poses = np.empty((n, 6))
    usage = np.empty(n)
    states = []
    fed = np.empty((n, 6))
    for k in range(n):
        if k * dt >= enable_at and not eng.enabled and (disable_at is None or
                                                        k * dt < disable_at):
            eng.enable(True, t[k])
        if disable_at is not None and t[k] >= disable_at and eng.enabled:
            eng.enable(False, t[k])
        if t[k] <= motion.duration_s:
            f, w = motion.at(t[k])
            try:
                eng.sample(t[k], f, w)
            except InputError:
                pass
        poses[k] = eng.step(t[k])
        usage[k] = eng.workspace.last_usage
        states.append(eng.state)
        fed[k, :3], fed[k, 3:] = eng.input
    return {'t': t, 'poses': poses, 'usage': usage, 'states': states, 'input': fed,
            'engine': eng}
