# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The closed-loop harness: a digital leg controller against the nonlinear plant.

The controller samples ``leg_state`` at ``t_k = k T_s``, computes its command, and the command
reaches the valves ``delay`` samples later (default: the preset's one sample of computation
delay), held over each period (zero-order hold) — exactly as the controller node runs against the
plant node in lockstep. The experiments, the tests and the ROS nodes' reference results use this.
The delay is a :class:`DelayLine`, the plant node's too.
"""

from collections import deque
from dataclasses import dataclass

import numpy as np

from stewart_platform.errors import InputError


@dataclass(frozen=True)
class ClosedLoopResult:
    """One closed-loop run, K samples.

    :param t: sample times (K,) [s].
    :param setpoint: leg-length setpoints (K, n) [m].
    :param leg_state: measured (K, n, 3): length [m], velocity [m/s], pressure [Pa] at ``t``.
    :param command: commands computed at ``t`` (K, n), normalised spool.
    :param applied: commands applied over ``[t, t + T_s)`` (K, n).
    :param spool: spool positions at ``t`` (K, n) [m].
    :param fault: the law's fault flags (K, n).
    :param states: plant states at ``t`` (K, nx), or ``None``.
    """

    t: np.ndarray
    setpoint: np.ndarray
    leg_state: np.ndarray
    command: np.ndarray
    applied: np.ndarray
    spool: np.ndarray
    fault: np.ndarray
    states: object

    @property
    def length(self):
        """Measured leg lengths (K, n) [m]."""
        return self.leg_state[:, :, 0]

    @property
    def error(self):
        """Tracking error ``l_d - l`` (K, n) [m]."""
        return self.setpoint - self.length


class DelayLine:
    """A FIFO of ``delay`` commands: ``push(u_k)`` returns the command to apply now.

    With ``delay = d`` the first ``d`` pushes return ``u0``, then each returns the command pushed
    ``d`` calls before: the command computed at sample ``k`` is applied over
    ``[t_{k+d}, t_{k+d+1})``. :func:`run_closed_loop` and the plant node both delay with it.

    :param delay: computation delay in samples (an integer >= 0).
    :param u0: command (n,) applied before the first computed one arrives (normalised spool).
    """

    def __init__(self, delay, u0):
        if isinstance(delay, bool) or int(delay) != delay or delay < 0:
            raise InputError(f'delay = {delay!r} must be an integer number of samples >= 0')
        self.delay = int(delay)
        self._queue = deque()
        self.fill(u0)

    def fill(self, u):
        """Replace every queued command with ``u`` (n,) (e.g. the safe state after a timeout)."""
        u = np.array(u, dtype=np.float64)
        self._queue = deque(u.copy() for _ in range(self.delay))

    def push(self, u):
        """Queue ``u`` (n,) and return the command (n,) to apply over the current period."""
        u = np.array(u, dtype=np.float64)
        if not self.delay:
            return u
        self._queue.append(u)
        return self._queue.popleft()


def run_closed_loop(plant, law, setpoints, *, x0=None, u0=None, feedforward=None, delay=None,
                    record_states=False):
    """Run ``law`` on ``plant`` along ``setpoints``.

    :param plant: :class:`stewart_sim.plant.Plant` or
        :class:`stewart_sim.single_leg.SingleLegPlant`.
    :param law: a :mod:`stewart_control.laws` law with ``n_legs`` equal to the plant's.
    :param setpoints: (K, n) leg-length setpoints, one per sample [m].
    :param x0: initial state (default: the plant's equilibrium at home / mid-stroke).
    :param u0: the command applied before the first computed one arrives (default: the spool
        command of that equilibrium).
    :param feedforward: (K, n, 2) feed-forward for ``model_based`` (P_c,ff [Pa], l_dot_d [m/s]).
    :param delay: computation delay in samples (default: the preset's ``control.delay_samples``).
    :param record_states: keep the full plant state at every sample.
    :returns: :class:`ClosedLoopResult`.
    """
    sp = np.asarray(setpoints, dtype=np.float64)
    n = plant.n_legs
    if sp.ndim != 2 or sp.shape[1] != n:
        raise InputError(f'setpoints must be (K, {n}), got {sp.shape}')
    if law.n_legs != n:
        raise InputError(f'the law has {law.n_legs} legs, the plant {n}')
    ff = None if feedforward is None else np.asarray(feedforward, dtype=np.float64)
    if ff is not None and ff.shape != (sp.shape[0], n, 2):
        raise InputError(f'feedforward must be ({sp.shape[0]}, {n}, 2), got {ff.shape}')
    if x0 is None or u0 is None:
        x_eq, u_eq = plant.equilibrium()
        x0 = x_eq if x0 is None else x0
        u0 = u_eq if u0 is None else u0
    x = np.array(x0, dtype=np.float64)
    u0 = np.array(u0, dtype=np.float64).reshape(-1)
    if u0.shape != (n,) or not np.all(np.isfinite(u0)):
        raise InputError(f'u0 must be {n} finite commands, got {u0!r}')
    delay = plant.platform.control.delay_samples if delay is None else delay
    if isinstance(delay, bool) or not isinstance(delay, (int, np.integer)) or delay < 0:
        raise InputError(f'delay = {delay!r} must be an integer number of samples >= 0')
    delay = int(delay)
    k_total = sp.shape[0]
    ys = np.empty((k_total, n, 3))
    cmd = np.empty((k_total, n))
    applied = np.empty((k_total, n))
    spool = np.empty((k_total, n))
    fault = np.zeros((k_total, n), dtype=bool)
    states = np.empty((k_total, x.size)) if record_states else None
    pending = DelayLine(delay, u0)
    law.reset()
    for k in range(k_total):
        y = plant.leg_state(x)
        ys[k] = y
        spool[k] = plant.spool(x)
        if states is not None:
            states[k] = x
        u = law.update(sp[k], y, None if ff is None else ff[k])
        cmd[k] = u
        fault[k] = law.fault
        u_apply = pending.push(u)
        applied[k] = u_apply
        plant.step_zoh(x, u_apply)
    t = np.arange(k_total) * plant.control_period
    return ClosedLoopResult(t, sp, ys, cmd, applied, spool, fault, states)
