# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Kinematics (paper eq. 1-6, Newton forward kinematics) against independent references.

References are plain numpy / scipy positions (``reference_dynamics``), finite differences, and the
independent numbers of ``docs/preset.md`` section 3.
"""

import math

import numpy as np
import pytest
import reference_dynamics as ref
from scipy.spatial.transform import Rotation

from stewart_platform import kinematics as kin
from stewart_platform.errors import InputError, WorkspaceError
from stewart_platform.preset import Geometry, load_preset

pytestmark = pytest.mark.model


@pytest.fixture(scope='module')
def platform():
    return load_preset('ubc_1997')


@pytest.fixture(scope='module')
def geo(platform):
    return platform.geometry


def _random_poses(geo, rng, n, half_m=0.25, half_rad=0.25):
    """Uniform samples in a box around home, kept only inside the stroke."""
    box = np.array([half_m] * 3 + [half_rad] * 3)
    raw = geo.home_pose + rng.uniform(-1.0, 1.0, size=(n, 6)) * box
    return raw[kin.in_workspace(geo, raw)]


def _pose_error(a, b):
    """Max translation error [m] and max angle error modulo 2 pi [rad]."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    dang = np.angle(np.exp(1j * (a[:, 3:] - b[:, 3:])))
    return np.max(np.abs(a[:, :3] - b[:, :3])), np.max(np.abs(dang))


def _rotation_error(a, b):
    """Max geodesic angle between the rotations of two pose arrays [rad] (Euler-chart free)."""
    ra = Rotation.from_euler('xyz', np.atleast_2d(a)[:, 3:])
    rb = Rotation.from_euler('xyz', np.atleast_2d(b)[:, 3:])
    return np.max((ra * rb.inv()).magnitude())


# --------------------------------------------------------------------------- IK, conventions

def test_ik_matches_plain_numpy_and_scipy_convention(geo):
    rng = np.random.default_rng(1)
    poses = _random_poses(geo, rng, 200)
    ik = kin.inverse_kinematics(geo, poses)
    for k, pose in enumerate(poses):
        pts = ref.Points(np.asarray(geo.b_b_i), np.asarray(geo.p_p_i), *ref.pose_to_dr(pose))
        np.testing.assert_allclose(ik.lengths[k], pts.length, rtol=0, atol=1e-13)
        np.testing.assert_allclose(ik.vectors[k], pts.a, rtol=0, atol=1e-13)
        np.testing.assert_allclose(ik.directions[k], pts.n, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(kin.leg_lengths(geo, poses), ik.lengths)
    # single pose -> (6,), batch -> (N, 6)
    assert kin.leg_lengths(geo, poses[0]).shape == (6,)
    assert kin.inverse_kinematics(geo, poses[0]).vectors.shape == (6, 3)
    rot = kin.rotation_matrix(poses[:, 3:])
    np.testing.assert_allclose(rot, Rotation.from_euler('xyz', poses[:, 3:]).as_matrix(),
                               atol=1e-15)
    np.testing.assert_allclose(kin.matrix_to_rpy(rot), poses[:, 3:], atol=1e-13)


# --------------------------------------------------------------------------- Jacobian, eq. 3

def test_jacobian_matches_central_differences_of_ik(geo):
    """l(q + eps nu): translation d + eps v, rotation exp([eps omega]) R (base-frame omega)."""
    rng = np.random.default_rng(2)
    poses = _random_poses(geo, rng, 40)
    eps = 1e-6
    jac = kin.jacobian(geo, poses)
    assert jac.shape == (len(poses), 6, 6)
    for k, pose in enumerate(poses):
        d, rot = ref.pose_to_dr(pose)
        fd = np.empty((6, 6))
        for j in range(6):
            e = np.zeros(6)
            e[j] = 1.0
            lp = kin.leg_lengths(geo, ref.dr_to_pose(*ref.displace(d, rot, e, eps)))
            lm = kin.leg_lengths(geo, ref.dr_to_pose(*ref.displace(d, rot, e, -eps)))
            fd[:, j] = (lp - lm) / (2 * eps)
        np.testing.assert_allclose(jac[k], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
        # l_dot = J nu for a random twist, as a directional derivative
        nu = rng.normal(size=6)
        lp = kin.leg_lengths(geo, ref.dr_to_pose(*ref.displace(d, rot, nu, eps)))
        lm = kin.leg_lengths(geo, ref.dr_to_pose(*ref.displace(d, rot, nu, -eps)))
        np.testing.assert_allclose(jac[k] @ nu, (lp - lm) / (2 * eps), rtol=1e-6,
                                   atol=1e-6 * np.abs(lp - lm).max() / eps)


# --------------------------------------------------------------------------- eq. 4-6

def test_leg_velocity_jacobians_match_differences_of_positions(platform):
    """Eq. 4 (t: omega_i = n x n_dot), eq. 6 (h_u: d/dt of b_i + l_u n_i), eq. 5 (h_l: d/dt of
    the platform joint - l_l n_i), all against differences of plain-numpy positions.
    """
    geo, legs = platform.geometry, platform.legs
    b, p = np.asarray(geo.b_b_i), np.asarray(geo.p_p_i)
    rng = np.random.default_rng(3)
    poses = _random_poses(geo, rng, 30)
    lvj = kin.leg_velocity_jacobians(geo, legs, poses)
    assert lvj.t.shape == lvj.h_u.shape == lvj.h_l.shape == (len(poses), 6, 3, 6)

    def pts(dd, rr):
        return ref.Points(b, p, dd, rr, legs.l_u, legs.l_l)

    for k, pose in enumerate(poses):
        d, rot = ref.pose_to_dr(pose)
        t_fd = ref.leg_angular_jacobian(b, p, d, rot)
        hu_fd = ref.twist_jacobian(lambda dd, rr: pts(dd, rr).cyl, d, rot)
        hl_fd = ref.twist_jacobian(lambda dd, rr: pts(dd, rr).rod, d, rot)
        for got, want in ((lvj.t[k], t_fd), (lvj.h_u[k], hu_fd), (lvj.h_l[k], hl_fd)):
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-7 * np.abs(want).max())
        # leg angular velocity has no spin about the leg: n^T t_i = 0
        n = pts(d, rot).n
        np.testing.assert_allclose(np.einsum('ik,ikj->ij', n, lvj.t[k]), 0.0, atol=1e-12)
    single = kin.leg_velocity_jacobians(geo, legs, poses[0])
    np.testing.assert_allclose(single.h_l, lvj.h_l[0], rtol=0, atol=0)


# --------------------------------------------------------------------------- docs/preset.md 3.3

def test_home_numbers_of_parameters_md(geo):
    """docs/preset.md 3.3: home legs 1.250 m, 32.9 deg from vertical, cond(J) 2.97."""
    lengths = kin.leg_lengths(geo, geo.home_pose)
    np.testing.assert_allclose(lengths, 1.250, atol=1e-3)
    n = kin.inverse_kinematics(geo, geo.home_pose).directions
    angle = np.degrees(np.arccos(-n[:, 2]))
    np.testing.assert_allclose(angle, 32.9, atol=0.1)
    assert np.linalg.cond(kin.jacobian(geo, geo.home_pose)) == pytest.approx(2.97, abs=0.01)
    # section 3.2: unit vectors at home, base -> platform
    table = np.array([[-0.505, +0.198, -0.840], [+0.424, -0.338, -0.840],
                      [+0.081, -0.536, -0.840], [+0.081, +0.536, -0.840],
                      [+0.424, +0.338, -0.840], [-0.505, -0.198, -0.840]])
    np.testing.assert_allclose(n, table, atol=6e-4)


# pose offset from home along one axis, leg-length range [m] of docs/preset.md section 3.3
POSE_TABLE = [
    ('x +0.30', 0, 0.30, 1.129, 1.404),
    ('y +0.30', 1, 0.30, 1.118, 1.433),
    ('y -0.30', 1, -0.30, 1.118, 1.433),
    ('z +0.25', 2, 0.25, 1.049, 1.049),
    ('z -0.25', 2, -0.25, 1.466, 1.466),
    ('roll 20', 3, math.radians(20), 1.118, 1.411),
    ('roll -20', 3, -math.radians(20), 1.118, 1.411),
    ('pitch 20', 4, math.radians(20), 1.102, 1.363),
    ('yaw 30', 5, math.radians(30), 1.150, 1.424),
    ('yaw -30', 5, -math.radians(30), 1.150, 1.424),
]


@pytest.mark.parametrize('label,axis,offset,lo,hi', POSE_TABLE, ids=[r[0] for r in POSE_TABLE])
def test_pose_table_of_parameters_md(geo, label, axis, offset, lo, hi):
    pose = np.array(geo.home_pose, dtype=float)
    pose[axis] += offset
    lengths = kin.leg_lengths(geo, pose)
    assert lengths.min() == pytest.approx(lo, abs=2e-3)
    assert lengths.max() == pytest.approx(hi, abs=2e-3)
    assert kin.in_workspace(geo, pose)
    kin.check_workspace(geo, lengths)          # does not raise


@pytest.mark.parametrize('axis,offset', [(0, -0.30), (4, -math.radians(20))])
def test_pose_table_opposite_signs_stay_in_stroke(geo, axis, offset):
    """The table writes 'x +/-0.30'; its range is that of +0.30, but -0.30 must be reachable."""
    pose = np.array(geo.home_pose, dtype=float)
    pose[axis] += offset
    assert kin.in_workspace(geo, pose)


def test_workspace_extents_are_tight_and_cover_the_table(geo):
    bounds, legs = kin.workspace_extents(geo)
    assert bounds.shape == (6, 2) and legs.shape == (6, 2)
    home = np.asarray(geo.home_pose, dtype=float)
    for axis in range(6):
        for side, sign in enumerate((-1.0, 1.0)):
            bound = bounds[axis, side]
            assert np.sign(bound) == sign
            pose = home.copy()
            pose[axis] += bound
            assert kin.in_workspace(geo, pose), (axis, side)
            beyond = home.copy()
            beyond[axis] += bound + sign * 1e-3
            assert not kin.in_workspace(geo, beyond), (axis, side)
            # the reported leg is the one that leaves the stroke just beyond the bound
            ln = kin.leg_lengths(geo, beyond)
            out = (ln < geo.l_min) | (ln > geo.l_max)
            assert out[legs[axis, side]]
    # docs/preset.md 3: the stroke covers +/-0.30 m and +/-20 deg (the table's poses)
    for axis, need in ((0, 0.30), (1, 0.30), (2, 0.25), (3, math.radians(20)),
                       (4, math.radians(20)), (5, math.radians(30))):
        assert bounds[axis, 0] <= -need and bounds[axis, 1] >= need, axis
    # a margin shrinks every extent
    inner, _ = kin.workspace_extents(geo, margin=0.01)
    assert np.all(np.abs(inner) < np.abs(bounds))


def test_workspace_extents_when_home_is_outside_the_margin(geo):
    """Home legs are 1.250 m; a 0.31 m margin leaves the empty range [1.26, 1.24]: nothing is
    reachable, so no axis may report any extent (raising a ValueError would also do).
    """
    assert not kin.in_workspace(geo, geo.home_pose, margin=0.31)
    try:
        bounds, _ = kin.workspace_extents(geo, margin=0.31)
    except ValueError:
        return
    np.testing.assert_array_equal(bounds, 0.0)


# --------------------------------------------------------------------------- forward kinematics

def test_fk_round_trip_10000_random_poses_seeded_from_home(geo):
    """FK(IK(q)) = q for >= 10,000 poses in a +/-0.25 m, +/-0.25 rad box, every one seeded from
    home (one call per sample, so no warm start).
    """
    rng = np.random.default_rng(4)
    poses = _random_poses(geo, rng, 16000)
    assert len(poses) >= 10000
    poses = poses[:10000]
    lengths = kin.leg_lengths(geo, poses)
    home = np.asarray(geo.home_pose, dtype=float)
    got = np.empty_like(poses)
    converged = np.empty(len(poses), dtype=bool)
    for k in range(len(poses)):
        res = kin.forward_kinematics(geo, lengths[k], guess=home)
        got[k] = res.pose
        converged[k] = res.converged
    assert converged.all()
    dx, dang = _pose_error(got, poses)
    assert dx < 1e-9
    assert dang < 1e-9
    assert _rotation_error(got, poses) < 1e-9


def _aggressive_trajectory(geo, seconds=3.0, rate_hz=1000.0):
    t = np.arange(0.0, seconds, 1.0 / rate_hz)
    amp = np.array([0.15, 0.15, 0.15] + [math.radians(15)] * 3)
    phase = np.array([0.0, 1.1, 2.3, 0.5, 3.7, 5.1])
    return geo.home_pose + amp * np.sin(2 * np.pi * 2.0 * t[:, None] + phase)


def test_fk_tracks_aggressive_1khz_trajectory_warm_started(geo):
    """0.15 m / 15 deg, 2 Hz on all six axes, 1 kHz, 3 s; batch call = warm start from the
    previous sample. Always converged, <= 3 Newton iterations, pose error < 1e-9.
    """
    poses = _aggressive_trajectory(geo)
    lengths = kin.leg_lengths(geo, poses)
    res = kin.forward_kinematics(geo, lengths, guess=poses[0])
    assert res.pose.shape == poses.shape
    assert np.all(res.converged)
    assert np.all(res.status == 0)
    assert res.iterations.max() <= 3
    assert np.all(res.residual <= 1e-11)
    dx, dang = _pose_error(res.pose, poses)
    assert dx < 1e-9 and dang < 1e-9


def test_fk_from_perturbed_seeds_converges_to_the_true_pose(geo):
    """Seeds 0.1 m and 15 deg away (random directions): >= 99 % find the true pose, and no
    converged result is a wrong pose.
    """
    rng = np.random.default_rng(5)
    poses = _random_poses(geo, rng, 2500, half_m=0.2, half_rad=0.2)[:1200]
    assert len(poses) >= 1000
    lengths = kin.leg_lengths(geo, poses)
    right = 0
    for k, pose in enumerate(poses):
        dirs = rng.normal(size=(2, 3))
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        d, rot = ref.pose_to_dr(pose)
        seed_rot = Rotation.from_rotvec(math.radians(15) * dirs[1]).as_matrix() @ rot
        seed = ref.dr_to_pose(d + 0.1 * dirs[0], seed_rot)
        res = kin.forward_kinematics(geo, lengths[k], guess=seed)
        assert np.all(np.isfinite(res.pose))
        if res.converged:
            assert res.status == 0
            dx, dang = _pose_error(res.pose, pose)
            assert dx < 1e-6 and dang < 1e-6, (k, res)
            right += 1
        else:
            assert res.status != 0
    assert right >= 0.99 * len(poses)


def _mirror(pose):
    """The mirror image through the base plane z = 0 (platform above the base): M R M with
    M = diag(1, 1, -1) is Rz(yaw) Ry(-pitch) Rx(-roll); legs keep their lengths because every
    joint lies in its frame's z = 0 plane.
    """
    x, y, z, roll, pitch, yaw = pose
    return np.array([x, y, -z, -roll, -pitch, yaw])


def test_mirrored_assembly_is_never_returned(geo):
    rng = np.random.default_rng(6)
    poses = _random_poses(geo, rng, 60)
    assert np.allclose(geo.b_b_i[:, 2], 0.0) and np.allclose(geo.p_p_i[:, 2], 0.0)
    for pose in poses:
        lengths = kin.leg_lengths(geo, pose)
        mirror = _mirror(pose)
        np.testing.assert_allclose(kin.leg_lengths(geo, mirror), lengths, atol=1e-12)
        # restarts allowed: either the true hanging pose, or not converged
        res = kin.forward_kinematics(geo, lengths, guess=mirror)
        if res.converged:
            dx, dang = _pose_error(res.pose, pose)
            assert dx < 1e-9 and dang < 1e-9
            assert res.pose[2] < 0.0
        # no restarts: the seed is already an exact solution, but the wrong assembly -> status 3
        res = kin.forward_kinematics(geo, lengths, guess=mirror, restarts=False)
        assert not res.converged
        assert res.status == 3
        assert np.all(np.isfinite(res.pose))
    # in a batch, a mirrored first seed must not poison the warm start of later samples
    lengths = kin.leg_lengths(geo, poses[:5])
    res = kin.forward_kinematics(geo, lengths, guess=_mirror(poses[0]))
    assert np.all(res.pose[res.converged, 2] < 0.0)


def test_near_singular_jacobian_is_reported_not_raised(geo):
    """Yaw 90 deg at home height is the classical singularity of the crossed 6-6 layout: seeded
    there with restarts off, FK must stop with status 2 (no exception, no NaN).
    """
    singular = np.array(geo.home_pose, dtype=float)
    singular[5] = math.pi / 2
    j = kin.jacobian(geo, singular)
    assert np.linalg.cond(j) > 1e12          # verify the premise before relying on it
    target = kin.leg_lengths(geo, singular) + np.array([1e-3, -1e-3, 2e-3, 0.0, -1e-3, 1e-3])
    res = kin.forward_kinematics(geo, target, guess=singular, restarts=False)
    assert res.status == 2
    assert res.converged is False
    assert np.all(np.isfinite(res.pose))
    assert res.condition > 1e8
    # the same with a tiny cond_max: every attempt (restarts too) stops on the condition check
    pose = np.array(geo.home_pose, dtype=float) + 0.05
    res = kin.forward_kinematics(geo, kin.leg_lengths(geo, pose), cond_max=1.5)
    assert res.status == 2 and not res.converged
    assert np.all(np.isfinite(res.pose)) and np.isfinite(res.residual)
    # batch: a singular sample is flagged per sample
    res = kin.forward_kinematics(geo, np.stack([kin.leg_lengths(geo, pose)] * 3), cond_max=1.5)
    assert np.all(res.status == 2) and not np.any(res.converged)


def test_singular_architecture_fk_reports_status_2(geo):
    """Platform joints = 0.55 x base joints: every leg is radial at a pure-z pose, so yaw does not
    change any length (zero Jacobian column). Built as a raw Geometry (a preset is rejected).
    """
    b = np.array(geo.b_b_i, dtype=float)
    p = 0.55 * b
    home = np.array([0.0, 0.0, -1.1662, 0.0, 0.0, 0.0])
    for arr in (b, p, home):
        arr.flags.writeable = False          # as a preset's arrays (same compiled signature)
    radial = Geometry(b, p, geo.l_min, geo.l_max, home)
    assert np.linalg.cond(kin.jacobian(radial, home)) > 1e12
    target = kin.leg_lengths(radial, home) + np.linspace(-2e-3, 2e-3, 6)
    res = kin.forward_kinematics(radial, target, restarts=False)
    assert res.status == 2 and res.converged is False
    assert np.all(np.isfinite(res.pose))


def test_fk_result_contract(geo):
    pose = np.array(geo.home_pose, dtype=float) + [0.02, -0.03, 0.04, 0.05, -0.02, 0.1]
    lengths = kin.leg_lengths(geo, pose)
    res = kin.forward_kinematics(geo, lengths)
    assert res.converged is True and res.status == 0
    assert isinstance(res.iterations, int) and res.iterations >= 1
    assert res.residual <= 1e-11
    assert res.condition == pytest.approx(np.linalg.cond(kin.jacobian(geo, res.pose), 1),
                                          rel=1e-6)
    # iteration cap 0 from a wrong seed: not converged, status 1
    res = kin.forward_kinematics(geo, lengths, max_iter=0, restarts=False)
    assert res.status == 1 and not res.converged
    # a looser tolerance is honoured
    res = kin.forward_kinematics(geo, lengths, tol=1e-3, restarts=False)
    assert res.converged and res.residual <= 1e-3
    # unreachable lengths (longer than base-to-platform can span): not converged, finite pose
    res = kin.forward_kinematics(geo, np.full(6, 10.0))
    assert not res.converged and np.all(np.isfinite(res.pose))


# --------------------------------------------------------------------------- bad input

@pytest.mark.parametrize('bad,needle', [
    ([0.0, 0.0, np.nan, 0.0, 0.0, 0.0], 'non-finite'),
    ([0.0, 0.0, -1.0, np.inf, 0.0, 0.0], 'non-finite'),
    ([0.0, 0.0, -1.0, 0.0, 0.0], 'shape'),
    (np.zeros((2, 7)), 'shape'),
    (np.zeros((2, 3, 6)), 'shape'),
    ('home', 'numeric'),
])
def test_bad_poses_raise_input_error(geo, bad, needle):
    for fun in (kin.leg_lengths, kin.inverse_kinematics, kin.jacobian, kin.in_workspace):
        with pytest.raises(InputError, match=needle):
            fun(geo, bad)
    lengths = kin.leg_lengths(geo, geo.home_pose)
    with pytest.raises(InputError, match=needle):
        kin.forward_kinematics(geo, lengths, guess=bad)


def test_bad_leg_lengths_raise_input_error(geo):
    good = kin.leg_lengths(geo, geo.home_pose)
    for k, value in ((1, np.nan), (2, np.inf), (3, 0.0), (4, -1.25)):
        bad = good.copy()
        bad[k] = value
        with pytest.raises(InputError, match=f'leg length {kin.LEG_NAMES[k]}') as info:
            kin.forward_kinematics(geo, bad)
        assert 'finite positive' in str(info.value)
        assert isinstance(info.value, ValueError)
    with pytest.raises(InputError, match='shape'):
        kin.forward_kinematics(geo, good[:5])
    with pytest.raises(InputError, match='numeric'):
        kin.forward_kinematics(geo, ['a'] * 6)
    with pytest.raises(InputError):
        kin.forward_kinematics(geo, good, tol=0.0)
    with pytest.raises(InputError):
        kin.forward_kinematics(geo, good, cond_max=1.0)


def test_unreachable_pose_raises_workspace_error_naming_the_leg(geo):
    pose = np.array(geo.home_pose, dtype=float)
    pose[2] += 0.40                         # 0.40 m up: every leg shorter than l_min
    lengths = kin.leg_lengths(geo, pose)
    assert np.all(lengths < geo.l_min)
    with pytest.raises(WorkspaceError) as info:
        kin.check_workspace(geo, lengths)
    err = info.value
    assert err.leg == 0 and err.length == pytest.approx(lengths[0])
    assert err.limits == (geo.l_min, geo.l_max)
    assert 'leg A' in str(err) and f'{lengths[0]:.6g}' in str(err)
    assert isinstance(err, ValueError)
    # one leg too long: leg D named
    pose = np.array(geo.home_pose, dtype=float)
    pose[0] = 0.8
    lengths = kin.leg_lengths(geo, pose)
    first = int(np.flatnonzero((lengths < geo.l_min) | (lengths > geo.l_max))[0])
    with pytest.raises(WorkspaceError, match=f'leg {kin.LEG_NAMES[first]} ') as info:
        kin.check_workspace(geo, lengths)
    assert info.value.leg == first
    assert f'{lengths[first]:.6g}' in str(info.value)
    # batch: the sample index is reported, margin narrows the stroke
    batch = np.stack([kin.leg_lengths(geo, geo.home_pose), lengths])
    with pytest.raises(WorkspaceError, match='sample 1') as info:
        kin.check_workspace(geo, batch)
    assert info.value.index == 1
    with pytest.raises(WorkspaceError):
        kin.check_workspace(geo, np.full(6, geo.l_max - 0.005), margin=0.01)
    kin.check_workspace(geo, np.full(6, geo.l_max - 0.005))
    with pytest.raises(WorkspaceError):
        kin.check_workspace(geo, np.full(6, np.nan))
