# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The Figure 4 experiment: trajectory, forces at rest, consistency, files written."""

import argparse
import json
import math

import numpy as np
import pytest

from stewart_platform.dynamics import euler_rates_to_twist, static_leg_forces
from stewart_platform.errors import InputError, WorkspaceError
from stewart_platform.kinematics import in_workspace, jacobian, rotation_matrix
from stewart_platform.preset import load_preset
from stewart_sim.experiments import leg_dynamics
from stewart_sim.experiments.registry import EXPERIMENTS

pytestmark = pytest.mark.model

SUMMARY_KEYS = {'experiment', 'paper', 'preset', 'trajectory', 'force_sign', 'legs',
                'static_home_force_n', 'peak_abs_force_n', 'shares', 'claim', 'files'}
SHARE_NAMES = {'leg_dynamics', 'leg_weight', 'leg_inertia', 'paper_vs_exact',
               'leg_dynamics_exact'}
SHARE_KEYS = {'definition', 'per_leg', 'numerator_peak_n', 'max', 'max_leg', 'global',
              'under_10_percent', 'global_under_10_percent'}


@pytest.fixture(scope='module')
def platform():
    return load_preset('ubc_1997')


@pytest.fixture(scope='module')
def traj(platform):
    return leg_dynamics.figure4_trajectory(platform)


@pytest.fixture(scope='module')
def forces(platform, traj):
    return leg_dynamics.leg_forces(platform, traj)


@pytest.fixture(scope='module')
def summary(platform, tmp_path_factory):
    out = tmp_path_factory.mktemp('fig4')
    return out, leg_dynamics.run(platform, out)


def test_registered():
    assert EXPERIMENTS['leg-dynamics'].run is leg_dynamics.run


def test_trajectory_stays_inside_stroke(platform, traj):
    lengths = leg_dynamics.check_trajectory(platform, traj)
    geo = platform.geometry
    assert np.all(in_workspace(geo, traj.poses))
    assert lengths.min() >= geo.l_min and lengths.max() <= geo.l_max
    assert traj.definition['sample_rate_hz'] == 1000.0
    assert np.allclose(np.diff(traj.time_s), 1e-3)


def test_trajectory_is_the_documented_one(platform, traj):
    d = traj.definition
    g = platform.gravity
    home = platform.geometry.home_pose
    k0 = traj.motion_index
    assert np.allclose(traj.poses[:k0], home) and np.all(traj.rates[:k0] == 0.0)
    tau = traj.time_s[k0:] - d['motion_start_s']
    assert np.allclose(traj.accels[k0:, 1], g)
    assert np.allclose(traj.poses[k0:, 1] - home[1], 0.5 * g * tau ** 2)
    amp, freq = math.radians(d['pitch_amplitude_deg']), d['pitch_frequency_hz']
    assert np.allclose(traj.poses[k0:, 4], amp * np.sin(2 * math.pi * freq * tau))
    for axis in (0, 2, 3, 5):
        assert np.allclose(traj.poses[:, axis], home[axis])
    # The analytic derivatives match central differences of the samples while moving.
    dt = 1.0 / d['sample_rate_hz']
    sl = slice(k0 + 1, -1)
    rate_fd = (traj.poses[k0 + 2:] - traj.poses[k0:-2]) / (2 * dt)
    accel_fd = (traj.poses[k0 + 2:] - 2 * traj.poses[k0 + 1:-1] + traj.poses[k0:-2]) / dt ** 2
    assert np.allclose(rate_fd, traj.rates[sl], atol=1e-4)
    assert np.allclose(accel_fd, traj.accels[sl], atol=1e-3)


def test_forces_at_rest_equal_static_forces(platform, traj, forces):
    dyn, static = forces
    assert traj.motion_index > 0
    for model in leg_dynamics.MODELS:
        expected = static_leg_forces(platform, legs=model)
        assert np.allclose(dyn[model][0], expected, rtol=0, atol=1e-9)
        assert np.allclose(dyn[model][traj.motion_index - 1], expected, rtol=0, atol=1e-9)
        assert np.allclose(static[model][0], expected, rtol=0, atol=1e-9)


def test_leg_effect_at_rest_is_the_legs_weight(platform, forces):
    dyn, static = forces
    diff = dyn['paper'][0] - dyn['none'][0]
    leg_weight = (platform.legs.m_u + platform.legs.m_l) * platform.gravity
    assert np.all(diff < 0.0)                 # more tension: the legs hang on the platform
    assert np.all(np.abs(diff) < leg_weight)  # at most one leg's own weight per leg
    assert np.allclose(diff, diff[0], rtol=1e-9)   # the home pose is symmetric
    assert np.allclose(diff, static['paper'][0] - static['none'][0])


def test_platform_only_forces_satisfy_newton_euler(platform, traj, forces):
    dyn, _ = forces
    idx = np.arange(0, traj.time_s.size, 7)
    q = traj.poses[idx]
    nu, nud = euler_rates_to_twist(q, traj.rates[idx], traj.accels[idx])
    body = platform.body
    rot = rotation_matrix(q[:, 3:])
    r_c = rot @ body.p_com
    omega, alpha = nu[:, 3:], nud[:, 3:]
    a_c = nud[:, :3] + np.cross(alpha, r_c) + np.cross(omega, np.cross(omega, r_c))
    force = body.mass * (a_c - platform.b_gravity)
    i_b = rot @ body.p_inertia @ np.swapaxes(rot, 1, 2)
    torque = (np.cross(r_c, force) + np.einsum('nij,nj->ni', i_b, alpha)
              + np.cross(omega, np.einsum('nij,nj->ni', i_b, omega)))
    wrench = np.einsum('nji,nj->ni', jacobian(platform.geometry, q), dyn['none'][idx])
    assert np.allclose(wrench[:, :3], force, rtol=1e-9, atol=1e-7)
    assert np.allclose(wrench[:, 3:], torque, rtol=1e-9, atol=1e-7)


def test_run_writes_plot_json_and_series(summary, forces):
    out, result = summary
    files = result['files']
    assert set(files) == {'data', 'plot', 'series'}
    png = out / files['plot']
    assert png.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and png.stat().st_size > 10_000
    data = json.loads((out / files['data']).read_text())
    assert set(data) == SUMMARY_KEYS
    assert data == result
    assert set(data['shares']) == SHARE_NAMES
    for name, share in data['shares'].items():
        assert set(share) == SHARE_KEYS, name
        assert len(share['per_leg']) == 6
        assert share['max'] == pytest.approx(max(share['per_leg']))
        assert share['under_10_percent'] == (share['max'] < 0.10)
        assert share['global_under_10_percent'] == (share['global'] < 0.10)
    claim = data['claim']
    assert claim['holds'] == data['shares']['leg_dynamics']['under_10_percent']
    assert claim['holds_inertia_only'] == data['shares']['leg_inertia']['under_10_percent']
    traj = data['trajectory']
    assert traj['inside_stroke'] is True
    assert traj['stroke_m'][0] <= traj['leg_length_range_m'][0]
    assert traj['leg_length_range_m'][1] <= traj['stroke_m'][1]
    # The shares are what the forces say.
    dyn, _ = forces
    share = (np.max(np.abs(dyn['paper'] - dyn['none']), axis=0)
             / np.max(np.abs(dyn['paper']), axis=0))
    assert np.allclose(data['shares']['leg_dynamics']['per_leg'], share)
    series = np.loadtxt(out / files['series'], delimiter=',', skiprows=1)
    assert series.shape == (traj['samples'], 1 + 6 + 18)
    assert np.allclose(series[:, 7:13], dyn['none'], rtol=1e-8, atol=1e-6)


def test_report_section_links_the_plot(summary):
    out, result = summary
    text = leg_dynamics.report_section(result, 'sub/')
    assert '](sub/leg_dynamics.png)' in text
    assert 'leg dyn' in leg_dynamics.text_summary(result)


def test_trajectory_leaving_the_stroke_is_rejected(platform, tmp_path):
    traj = leg_dynamics.figure4_trajectory(platform, duration_s=0.5)
    with pytest.raises(WorkspaceError, match='leaves the stroke'):
        leg_dynamics.check_trajectory(platform, traj)
    with pytest.raises(WorkspaceError):
        leg_dynamics.run(platform, tmp_path / 'x', argparse.Namespace(duration_s=0.5))


@pytest.mark.parametrize('option, value', [('duration_s', math.nan), ('duration_s', 0.0),
                                           ('sample_rate_hz', -1.0), ('rest_s', math.inf)])
def test_bad_options_are_rejected(platform, option, value):
    with pytest.raises(InputError, match=option):
        leg_dynamics.figure4_trajectory(platform, **{option: value})
