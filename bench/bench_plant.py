# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmarks of the nonlinear plant (hydraulics + 6-DOF rigid body): speed against real time.

Cases, each with a baseline measured in the same run:

* one platform, the compiled integrator (``Plant.simulate``, RK4 at the default step, ZOH at 1 kHz)
  against a Python-loop RK4 over the same compiled right-hand side (``Plant.rhs``);
* a batch of platforms (Monte Carlo over bulk modulus, payload and valve bandwidth) in one
  ``PlantBatch.simulate`` call (numba ``prange`` over the platforms) against the same platforms
  simulated one after the other with ``Plant.simulate``.

* one platform with every fidelity part of the preset on (:data:`ALL_PARTS`: valve leakage, slew
  and flow limits, command D/A, line volume, air and pressure-dependent oil, V_u, seal and joint
  friction, the shared supply with accumulator, sensors) against the default plant in the same
  run, both with ``Plant.simulate`` and with the node's per-period path
  (``step_zoh`` + ``leg_state``, what the plant node calls each period).

The commands are the equilibrium spool plus low-pass noise (a few % of X_max), so the valves, the
pressures and the platform all move. ``python bench/bench_plant.py [--seconds S]`` prints the
default beside everything on.
"""

import argparse
import sys
import time

import numpy as np
from timing import compare

from stewart_sim.plant import STATE_SIZE, Plant, PlantBatch

#: Every fidelity part on (typical values; docs/preset.md section 7).
ALL_PARTS = dict(
    valve__leakage_conductance_m3pspa=2e-12, valve__max_spool_velocity_mps=0.2,
    valve__max_flow_m3ps=8e-4, valve__quantise_command=True, fluid__line_volume_m3=5e-5,
    fluid__air_fraction=0.005, fluid__bulk_modulus_pressure_coefficient=8.0,
    fluid__uncompressed_volume=True, actuator__coulomb_friction_n=100.0,
    actuator__stribeck_ratio=1.5, actuator__friction_smoothing_velocity_mps=1e-3,
    actuator__joint_viscous_friction_nmsprad=0.5, actuator__joint_coulomb_friction_nm=2.0,
    supply__dynamic=True, supply__pump_max_flow_m3ps=6e-4, supply__accumulator_volume_m3=1e-3,
    sensors__length_noise_m=5e-6, sensors__pressure_noise_pa=2e4, sensors__length_bits=16,
    sensors__pressure_bits=12)


def all_parts(platform):
    """``platform`` with every fidelity part on (:data:`ALL_PARTS`)."""
    return platform.replace(**ALL_PARTS)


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


def node_loop(plant, x0, commands):
    """The plant node's work per period: ``step_zoh`` then ``leg_state``."""
    x = x0.copy()
    for u in commands:
        plant.step_zoh(x, u)
        plant.leg_state(x)
    return x


def bench_all_parts(platform, seconds, node_seconds, repeat, seed=7):
    """Default plant beside every part on: ``simulate`` and the node's per-period path."""
    rng = np.random.default_rng(seed)
    plants = {'default': Plant(platform), 'all_parts': Plant(all_parts(platform))}
    n = int(round(seconds / plants['default'].control_period))
    nn = int(round(node_seconds / plants['default'].control_period))
    inputs = {k: _commands(pl, n, rng) for k, pl in plants.items()}
    jobs = {}
    for k, pl in plants.items():
        x0, cmds = inputs[k]
        jobs[f'{k}_simulate'] = ((lambda pl=pl, x0=x0, c=cmds: pl.simulate(x0, c)), n)
        jobs[f'{k}_node_loop'] = ((lambda pl=pl, x0=x0, c=cmds[:nn]: node_loop(pl, x0, c)), nn)
    res = compare(jobs, repeat)
    per = plants['default'].control_period
    out = {name: {'realtime_factor_best': per / tm.best_per_item,
                  'realtime_factor_median': per / tm.median_per_item,
                  'us_per_period_best': tm.best_per_item * 1e6,
                  'timing': tm.as_dict(1e6, 'us')} for name, tm in res.items()}
    for path in ('simulate', 'node_loop'):
        out[f'all_parts_{path}']['slowdown_vs_default_best'] = (
            res[f'all_parts_{path}'].best_per_item / res[f'default_{path}'].best_per_item)
    return {'cases': out, 'sim_seconds': seconds, 'node_sim_seconds': node_seconds,
            'substeps': {k: pl.substeps for k, pl in plants.items()},
            'state_size': {k: pl.state_size for k, pl in plants.items()},
            'parts': {k.replace('__', '.'): v for k, v in ALL_PARTS.items()}}


def main(argv=None):
    """Print the plant's speed with the default preset and with every part on."""
    from stewart_platform.preset import load_preset
    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument('--seconds', type=float, default=5.0, help='simulated seconds (simulate)')
    ap.add_argument('--node-seconds', type=float, default=1.0,
                    help='simulated seconds of the step_zoh + leg_state loop')
    ap.add_argument('--repeat', type=int, default=5)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    r = bench_all_parts(load_preset(), args.seconds, args.node_seconds, max(1, args.repeat))
    print(f'plant, one platform: default against every fidelity part on '
          f'({args.seconds:g} s simulated; node loop {args.node_seconds:g} s; best of '
          f'{args.repeat}); RK4 steps per 1 ms period: {r["substeps"]}')
    for name, c in r['cases'].items():
        extra = (f'  ({c["slowdown_vs_default_best"]:.2f} x the default\'s time)'
                 if 'slowdown_vs_default_best' in c else '')
        print(f'  {name:22s} x {c["realtime_factor_best"]:8.1f} real time best, '
              f'{c["realtime_factor_median"]:8.1f} median, {c["us_per_period_best"]:7.2f} '
              f'us/period{extra}')
    print(f'total {time.perf_counter() - t0:.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
