# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Rotations (stewart_platform.rotations) against scipy's Rotation, an independent reference."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stewart_platform import rotations as rot
from stewart_platform.ros import topics

pytestmark = pytest.mark.model


@pytest.fixture(scope='module')
def rpy():
    rng = np.random.default_rng(3)
    out = rng.uniform(-3.0, 3.0, (200, 3))
    out[:, 1] = rng.uniform(-1.5, 1.5, 200)        # pitch inside (-pi/2, pi/2)
    return out


def test_matrix_and_quaternion_match_scipy(rpy):
    ref = Rotation.from_euler('xyz', rpy)
    np.testing.assert_allclose(rot.rotation_matrix(rpy), ref.as_matrix(), atol=1e-14)
    q = rot.quaternion_from_rpy(rpy)
    # q and -q are one rotation: compare up to sign
    sign = np.sign(np.sum(q * ref.as_quat(), axis=1))[:, None]
    np.testing.assert_allclose(q, sign * ref.as_quat(), atol=1e-14)
    np.testing.assert_allclose(rot.quaternion_to_matrix(q), ref.as_matrix(), atol=1e-14)


def test_round_trips(rpy):
    np.testing.assert_allclose(rot.matrix_to_rpy(rot.rotation_matrix(rpy)), rpy, atol=1e-12)
    np.testing.assert_allclose(rot.quaternion_to_rpy(rot.quaternion_from_rpy(rpy)), rpy,
                               atol=1e-12)
    poses = np.column_stack([np.linspace(-1, 1, len(rpy))[:, None] * [1, 2, 3], rpy])
    np.testing.assert_allclose(rot.poses_of_pose7(rot.pose7_of_poses(poses)), poses, atol=1e-12)
    # one pose and a stack give the same numbers
    np.testing.assert_array_equal(rot.pose7_of_poses(poses[5]), rot.pose7_of_poses(poses)[5])


def test_quaternion_to_rpy_normalises():
    q = rot.quaternion_from_rpy([0.1, -0.2, 0.3])
    np.testing.assert_allclose(rot.quaternion_to_rpy(3.0 * q), [0.1, -0.2, 0.3], atol=1e-15)


def test_quaternion_algebra():
    a, b = rot.quaternion_from_rpy([0.3, 0.0, 0.0]), rot.quaternion_from_rpy([0.0, 0.0, 0.4])
    ab = rot.quaternion_multiply(b, a)            # first a, then b (fixed axes)
    np.testing.assert_allclose(rot.quaternion_to_rpy(ab), [0.3, 0.0, 0.4], atol=1e-15)
    np.testing.assert_allclose(rot.quaternion_exp(np.array([0.0, 0.0, 0.4])), b, atol=1e-15)
    np.testing.assert_allclose(rot.quaternion_exp(np.zeros(3)), [0.0, 0.0, 0.0, 1.0])


def test_wrap_angle():
    assert rot.wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert rot.wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    np.testing.assert_allclose(rot.wrap_angle(np.array([0.1, 2 * math.pi + 0.1])), [0.1, 0.1])


def test_bad_shapes_are_refused():
    with pytest.raises(ValueError, match=r'shape \(3,\)'):
        rot.quaternion_from_rpy([0.0, 0.0])
    with pytest.raises(ValueError, match=r'pose7'):
        rot.poses_of_pose7(np.zeros((3, 6)))


def test_topic_layouts_literal():
    """The array layouts every node and tool uses (msg_docs/), as literal values."""
    assert topics.LEG_STATE_DIMS == (('leg', 6, 18), ('field', 3, 3))
    assert topics.LEG_VECTOR_DIMS == (('leg', 6, 6),)
    assert topics.FEEDFORWARD_DIMS == (('leg', 6, 12), ('field', 2, 2))
    assert topics.resolve_topic('/clock', '/left') == '/left/clock'
    assert topics.resolve_topic('leg_state', 'left') == '/left/leg_state'
    assert topics.resolve_topic('/tf', 'left') == '/tf'


def test_error_stats_and_amplitude():
    from stewart_sim.metrics import error_stats, half_peak_to_peak
    err = np.array([[1.0, -2.0], [-1.0, 2.0], [np.nan, 5.0], [1.0, -2.0]])
    st = error_stats(err)
    assert st['samples'] == 3 and st['rms'] == [1.0, 2.0] and st['peak'] == [1.0, 2.0]
    np.testing.assert_allclose(st['mean'], [1.0 / 3.0, -2.0 / 3.0])
    assert error_stats(np.full((2, 3), np.nan))['rms'] == [None] * 3
    t = np.linspace(0.0, 1.0, 1001)
    assert half_peak_to_peak(0.3 + 0.05 * np.sin(2 * np.pi * t)) == pytest.approx(0.05)
    assert math.isnan(half_peak_to_peak([]))
