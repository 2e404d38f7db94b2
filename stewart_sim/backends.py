# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Backends of the plant node: what sits behind ``leg_state`` and ``valve_command`` (ROS-free).

The plant node owns the ROS side (topics, clock, watchdog, lockstep / realtime pacing) and drives
a :class:`Backend` through four calls, once per control period ``T_s``::

    y = backend.read_state()          # (6, 3): length [m], velocity [m/s], P_c [Pa] at t_k
    backend.apply_command(u)          # (6,) in [-1, 1], held over [t_k, t_k + T_s)
    backend.step()                    # advance to t_{k+1} (sim: integrate; hardware: wait / no-op)
    backend.reset()                   # back to the initial state

The controller never sees the backend, so a ``hardware`` backend (valve I/O unit: DAC writes in
``apply_command``, ADC and encoder reads in ``read_state``, its own watchdog; ``step`` must not
block for more than a fraction of ``T_s``, the node's wall-clock timer paces it) slots in by
subclassing :class:`Backend`, registering in :data:`BACKENDS` and listing its constructor
options in :attr:`Backend.OPTIONS` (each read from a plant-node parameter declared in
``stewart_sim.plant_node.PARAMS``); the controller, the kinematics and the topics do not change.
A hardware backend sets :attr:`Backend.simulated` to ``False``: the node then runs it only in
``realtime`` mode and does not emulate a computation delay (the real one happens by itself).

The node emulates the controller's computation delay with
:class:`stewart_sim.closed_loop.DelayLine`, the delay line of
:func:`stewart_sim.closed_loop.run_closed_loop`: the command computed at sample ``k`` is applied
over ``[t_{k+d}, t_{k+d+1})``, with the equilibrium command before the first ``d``.
"""

from abc import ABC, abstractmethod

import numpy as np

from stewart_platform.errors import InputError

#: The valves' safe state: spool command 0 (null, the spool centred).
SAFE_COMMAND = np.zeros(6)


class Backend(ABC):
    """A platform the plant node drives (simulated or real).

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param period_s: control period ``T_s`` [s].
    """

    #: Name used by the ``backend`` parameter.
    name = ''
    #: ``True`` for a simulator (lockstep allowed, delay emulated, ground-truth pose available).
    simulated = True
    #: Constructor options and the plant-node parameter each comes from, option -> parameter.
    OPTIONS = {}

    def __init__(self, platform, period_s):
        self.platform = platform
        self.period_s = float(period_s)

    @abstractmethod
    def reset(self):
        """Return to the initial state; returns the command that holds it, (6,) in [-1, 1]."""

    @abstractmethod
    def read_state(self):
        """Return the ``leg_state`` (6, 3) at the current instant (NaN: a failed sensor)."""

    @abstractmethod
    def apply_command(self, u):
        """Set the valve commands (6,) in [-1, 1] held over the next period."""

    @abstractmethod
    def step(self):
        """Advance one control period with the applied command."""

    def read_pose(self):
        """Ground-truth pose as ``(position (3,) [m], quaternion (x, y, z, w))``, or ``None``."""
        return None

    def close(self):  # noqa: B027 (optional: most backends have nothing to release)
        """Release resources (hardware: put the valves to their safe state and close the I/O)."""


class SimBackend(Backend):
    """The nonlinear simulator :class:`stewart_sim.plant.Plant`, integrated with ZOH commands.

    Starts at the static equilibrium at home (:meth:`Plant.equilibrium`), as the closed-loop
    harness does.

    :param legs: leg dynamics model of the plant (``'exact'``, ``'paper'``, ``'none'``).
    :param payload_mass: extra mass at the platform CoM [kg].
    """

    name = 'sim'
    simulated = True
    OPTIONS = {'legs': 'legs', 'payload_mass': 'payload_mass_kg'}

    def __init__(self, platform, period_s=None, *, legs='exact', payload_mass=0.0):
        from stewart_sim.plant import SL_POS, SL_QUAT, Plant
        period = platform.control.sample_period if period_s is None else period_s
        super().__init__(platform, period)
        self.plant = Plant(platform, legs=legs, payload_mass=payload_mass,
                           control_period_s=self.period_s)
        self._sl_pos, self._sl_quat = SL_POS, SL_QUAT
        self.x0, self.u0 = self.plant.equilibrium()
        self.x = self.x0.copy()
        self._u = self.u0.copy()
        # compile / load the numba kernels now, not on the first sample
        self.plant.step_zoh(self.x0.copy(), self.u0)
        self.plant.leg_state(self.x0)

    def reset(self):
        """Back to the equilibrium at home; returns its command."""
        self.x[:] = self.x0
        self._u[:] = self.u0
        return self.u0.copy()

    def read_state(self):
        """The ``leg_state`` (6, 3) of the current state."""
        return self.plant.leg_state(self.x)

    def apply_command(self, u):
        """Hold the commands (6,) in [-1, 1] over the next period."""
        u = np.asarray(u, dtype=np.float64)
        if u.shape != (6,) or not np.all(np.isfinite(u)):
            raise InputError(f'valve command must be 6 finite values, got {u!r}')
        self._u[:] = np.clip(u, -1.0, 1.0)

    def step(self):
        """Integrate one control period with the held command."""
        self.plant.step_zoh(self.x, self._u)

    def read_pose(self):
        """Ground-truth position (3,) [m] and quaternion (x, y, z, w) of the state."""
        return self.x[self._sl_pos].copy(), self.x[self._sl_quat].copy()


def leg_forces(platform, leg_state, supply_pressure=None):
    """Hydraulic leg forces (6,) [N] of a ``leg_state`` (6, 3): ``A P_c - a P_s`` (three-way
    valve: the rod end at supply; positive extends the leg).

    :param supply_pressure: measured supply [Pa] (default the preset's ``P_s``).
    """
    act = platform.actuator
    p_s = act.supply_pressure if supply_pressure is None else float(supply_pressure)
    return act.bore_area * np.asarray(leg_state)[:, 2] - act.annulus_area * p_s


class BridgeBackend(Backend):
    """The valve I/O unit behind the UDP bridge (:mod:`stewart_sim.bridge.host`).

    Not simulated: realtime only, no emulated delay, no ground-truth pose. The unit's clock
    paces it: :meth:`step` does nothing, :meth:`read_state` is the latest calibrated sample,
    :meth:`apply_command` hands the command to :meth:`BridgeHost.on_command` (sent at once
    when the host is active). The plant node with this backend is a lifecycle node
    (:class:`stewart_sim.plant_node.BridgePlantNode`), which uses :attr:`host` for configure,
    activate, deactivate and the e-stop.

    :param settings: :class:`~stewart_sim.bridge.host.BridgeSettings`.
    :param on_sample, log: passed to the host.
    """

    name = 'bridge'
    simulated = False
    OPTIONS = {}

    def __init__(self, platform, period_s=None, *, settings=None, on_sample=None, log=None):
        from stewart_sim.bridge.host import BridgeHost, BridgeSettings
        super().__init__(platform, platform.control.sample_period if period_s is None
                         else period_s)
        self.host = BridgeHost(platform, settings or BridgeSettings(), on_sample, log)

    def reset(self):
        """The safe command (the unit's state is its own)."""
        return SAFE_COMMAND.copy()

    def read_state(self):
        """The latest calibrated ``leg_state`` (6, 3); NaN before the first sample."""
        y = self.host.y
        return np.full((6, 3), np.nan) if y is None else y.copy()

    def apply_command(self, u):
        """Hand ``u`` (6,) to the host (it goes to the valves only when active)."""
        u = np.asarray(u, dtype=np.float64)
        if u.shape != (6,) or not np.all(np.isfinite(u)) or np.any(np.abs(u) > 1.0):
            raise InputError(f'valve command must be 6 finite values in [-1, 1], got {u!r}')
        self.host.on_command(u)

    def step(self):
        """Nothing: the unit's own clock advances the plant."""

    def close(self):
        """Valves disabled, the link closed."""
        self.host.close()


#: Registered backends, name -> class.
BACKENDS = {'sim': SimBackend, 'bridge': BridgeBackend}


def make_backend(name, platform, period_s=None, **options):
    """Build a backend by name.

    :raises InputError: for an unknown name.
    """
    if name not in BACKENDS:
        raise InputError(f'unknown backend {name!r}; available: {", ".join(sorted(BACKENDS))}')
    return BACKENDS[name](platform, period_s, **options)

