# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Compile the numba kernels once, before node processes start (``stewart warmup``).

Every kernel is compiled with ``cache=True``: the machine code lands in the package's
``__pycache__`` and later processes load it in a fraction of a second. A fresh clone or install
has no cache, and four node processes that each compile the same kernels at once on a 2-core
machine took minutes (a first ``make demo`` failed: no ``leg_state`` within 30 s). ``stewart run``
and the demo therefore call :func:`warm_up` in their own process first; after an install, run
``stewart warmup`` once before ``ros2 launch`` (docs/nodes.md).

:func:`warm_up` calls what the nodes call at start-up: the simulator backend (the plant's
integrator and leg state), inverse and forward kinematics, the Jacobian, the inverse dynamics of
the feed-forward, and every control law.
"""

import time

import numpy as np


def warm_up(platform):
    """Compile (or load) every kernel the nodes use; returns the wall time it took [s].

    :param platform: the preset (:class:`~stewart_platform.preset.Platform`).
    """
    from stewart_control.laws import LAW_NAMES, make_law
    from stewart_platform.dynamics import euler_rates_to_twist, inverse_dynamics, pack_params
    from stewart_platform.kinematics import forward_kinematics, jacobian, leg_lengths
    from stewart_sim.backends import SimBackend
    start = time.monotonic()
    geo = platform.geometry
    home = np.array(geo.home_pose, dtype=np.float64)
    backend = SimBackend(platform)               # the plant's kernels (as the plant node)
    y = backend.read_state()
    lengths = leg_lengths(geo, home)
    forward_kinematics(geo, lengths, guess=home.copy())
    jacobian(geo, home)
    twist, twist_dot = euler_rates_to_twist(home, np.zeros(6), np.zeros(6))
    for legs in ('exact', 'paper', 'none'):
        inverse_dynamics(platform, home, twist, twist_dot, legs=legs,
                         params=pack_params(platform, 0.0))
    for name in LAW_NAMES:
        make_law(name, platform).update(lengths, y, np.column_stack([y[:, 2], np.zeros(6)]))
    return time.monotonic() - start
