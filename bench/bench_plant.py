# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmarks of the nonlinear plant (hydraulics + 6-DOF rigid body): speed against real time.

Cases, each with a baseline measured in the same run:

* one platform, the compiled integrator (``Plant.simulate``, RK4 at the default step, ZOH at 1 kHz)
  against a Python-loop RK4 over the same compiled right-hand side (``Plant.rhs``);
* a batch of platforms (Monte Carlo over bulk modulus, payload and valve bandwidth) in one
  ``PlantBatch.simulate`` call (numba ``prange`` over the platforms) against the same platforms
  simulated one after the other with ``Plant.simulate``.

The commands are the equilibrium spool plus low-pass noise (a few % of X_max), so the valves, the
pressures and the platform all move.
"""

import numpy as np
from timing import compare

from stewart_sim.plant import STATE_SIZE, Plant, PlantBatch


def _commands(plant, n, rng, rms=0.03):
    x0, u0 = plant.equilibrium()
    noise = rng.standard_normal((n, 6)) * rms
    # one-pole low pass at ~20 Hz (1 kHz samples), so the legs move smoothly
    for k in range(1, n):
        noise[k] = 0.88 * noise[k - 1] + 0.12 * noise[k]
    return x0, u0 + noise


def python_rk4(plant, x0, commands):
    """Baseline: the same RK4 and ZOH, the loop in Python over ``plant.rhs``."""
    x = x0.copy()
    h = plant.step
    for u in commands:
        for _ in range(plant.substeps):
            k1 = plant.rhs(0.0, x, u)
            k2 = plant.rhs(0.0, x + 0.5 * h * k1, u)
            k3 = plant.rhs(0.0, x + 0.5 * h * k2, u)
            k4 = plant.rhs(0.0, x + h * k3, u)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
            x[3:7] /= np.linalg.norm(x[3:7])
    return x


def bench_single(platform, seconds, baseline_seconds, repeat, seed=5):
    rng = np.random.default_rng(seed)
    plant = Plant(platform)
    n = int(round(seconds / plant.control_period))
    nb = int(round(baseline_seconds / plant.control_period))
    x0, cmds = _commands(plant, n, rng)
    out = {}
    res = compare({'compiled': (lambda: plant.simulate(x0, cmds), n),
                   'python_rk4': (lambda: python_rk4(plant, x0, cmds[:nb]), nb)}, repeat)
    per = plant.control_period
    for name, tm in res.items():
        out[name] = {'realtime_factor_best': per / tm.best_per_item,
                     'realtime_factor_median': per / tm.median_per_item,
                     'us_per_period_best': tm.best_per_item * 1e6,
                     'us_per_period_median': tm.median_per_item * 1e6,
                     'timing': tm.as_dict(1e6, 'us')}
    out['compiled']['speedup_vs_python_rk4_best'] = (res['python_rk4'].best_per_item
                                                     / res['compiled'].best_per_item)
    # agreement of the baseline with the compiled integrator (same arithmetic)
    xa = plant.simulate(x0, cmds[:nb])[-1]
    xb = python_rk4(plant, x0, cmds[:nb])
    return {'cases': out, 'sim_seconds': seconds, 'baseline_sim_seconds': baseline_seconds,
            'substeps': plant.substeps, 'step_s': plant.step,
            'baseline_max_abs_diff_length_m': float(np.max(np.abs(
                plant.leg_outputs(xa)[0] - plant.leg_outputs(xb)[0])))}


def bench_batch(platform, n_plants, seconds, repeat, seed=6):
    rng = np.random.default_rng(seed)
    plants = []
    for _ in range(n_plants):
        variant = platform.replace(fluid__bulk_modulus_pa=float(rng.uniform(0.5e9, 1.0e9)),
                                   valve__natural_frequency_hz=float(rng.uniform(50.0, 90.0)))
        plants.append(Plant(variant, payload_mass=float(rng.uniform(0.0, 100.0))))
    batch = PlantBatch(plants)
    n = int(round(seconds / batch.plants[0].control_period))
    x0s = np.empty((n_plants, STATE_SIZE))
    cmds = np.empty((n_plants, n, 6))
    for j, plant in enumerate(plants):
        x0s[j], cmds[j] = _commands(plant, n, rng)
    # the sequential baseline at the batch's step, so both do the same arithmetic
    singles = [Plant(pl.platform, payload_mass=pl.payload_mass, step_s=batch.step)
               for pl in plants]

    def sequential():
        for j, plant in enumerate(singles):
            plant.simulate(x0s[j], cmds[j])

    res = compare({'batch': (lambda: batch.simulate(x0s, cmds), n_plants * n),
                   'sequential': (sequential, n_plants * n)}, repeat)
    per = plants[0].control_period
    out = {}
    for name, tm in res.items():
        out[name] = {'platform_s_per_s_best': per / tm.best_per_item,
                     'platform_s_per_s_median': per / tm.median_per_item,
                     'timing': tm.as_dict(1e6, 'us')}
    out['batch']['speedup_vs_sequential_best'] = (res['sequential'].best_per_item
                                                  / res['batch'].best_per_item)
    return {'cases': out, 'n_plants': n_plants, 'sim_seconds': seconds,
            'substeps': batch.substeps, 'step_s': batch.step}
