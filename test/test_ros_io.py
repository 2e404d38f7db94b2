# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Message conversion (stewart_platform.ros.messages): layouts, checks, poses, stamps,
diagnostics.
"""

import math

import numpy as np
import pytest

pytest.importorskip('rclpy')

from geometry_msgs.msg import PoseStamped  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402
from std_msgs.msg import Float64MultiArray, MultiArrayDimension  # noqa: E402

from stewart_platform.kinematics import rotation_matrix  # noqa: E402
from stewart_platform.ros import messages as ros_io  # noqa: E402

pytestmark = pytest.mark.ros

HOME = np.array([0.0, 0.0, -1.0501, 0.0, 0.0, 0.0])


def _dims(msg):
    return [(d.label, d.size, d.stride) for d in msg.layout.dim]


@pytest.mark.parametrize('dims, shape', [
    (ros_io.LEG_VECTOR_DIMS, (6,)),
    (ros_io.LEG_STATE_DIMS, (6, 3)),
    (ros_io.FEEDFORWARD_DIMS, (6, 2)),
])
def test_array_round_trip_is_exact_and_labelled(dims, shape):
    rng = np.random.default_rng(1)
    values = rng.normal(size=shape) * 1e6
    msg = ros_io.to_array_msg(values, dims)
    assert _dims(msg) == list(dims)
    assert msg.layout.data_offset == 0
    back = ros_io.from_array_msg(msg, dims)
    assert back.shape == shape
    assert np.array_equal(back, values)       # bit for bit: doubles on the wire


def test_leg_state_layout_is_row_major_length_velocity_pressure():
    y = np.column_stack([np.full(6, 1.25), np.arange(6) * 0.1, np.full(6, 3.5e6)])
    msg = ros_io.leg_state_msg(y)
    data = list(msg.data)
    assert data[0:3] == [1.25, 0.0, 3.5e6]
    assert data[3:6] == [1.25, 0.1, 3.5e6]
    assert _dims(msg) == [('leg', 6, 18), ('field', 3, 3)]


def test_message_reuse_keeps_layout():
    msg = ros_io.leg_vector_msg(np.zeros(6))
    again = ros_io.leg_vector_msg(np.ones(6), msg)
    assert again is msg and list(msg.data) == [1.0] * 6 and _dims(msg) == [('leg', 6, 6)]


def test_empty_layout_with_the_right_length_is_accepted():
    msg = Float64MultiArray(data=[1.0] * 6)
    assert np.array_equal(ros_io.read_leg_vector(msg), np.ones(6))
    with pytest.raises(ros_io.MessageError):
        ros_io.from_array_msg(msg, ros_io.LEG_VECTOR_DIMS, allow_empty_layout=False)


@pytest.mark.parametrize('n', [0, 5, 7, 18])
def test_wrong_length_is_rejected(n):
    msg = Float64MultiArray(data=[0.0] * n)
    with pytest.raises(ros_io.MessageError) as err:
        ros_io.read_leg_vector(msg)
    assert err.value.reason == 'length'


@pytest.mark.parametrize('dims', [
    [('legs', 6, 6)],
    [('leg', 6, 3)],
    [('leg', 3, 6), ('field', 2, 2)],
    [('field', 3, 3), ('leg', 6, 18)],
])
def test_wrong_layout_is_rejected(dims):
    msg = ros_io.leg_state_msg(np.zeros((6, 3)))
    msg.layout.dim = [MultiArrayDimension(label=a, size=b, stride=c) for a, b, c in dims]
    with pytest.raises(ros_io.MessageError) as err:
        ros_io.read_leg_state(msg)
    assert err.value.reason == 'layout'


def test_data_offset_is_rejected():
    msg = ros_io.leg_vector_msg(np.zeros(6))
    msg.layout.data_offset = 1
    with pytest.raises(ros_io.MessageError, match='data_offset'):
        ros_io.read_leg_vector(msg)


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_non_finite_data_is_rejected_unless_allowed(bad):
    y = np.ones((6, 3))
    y[4, 2] = bad
    msg = ros_io.leg_state_msg(y)
    with pytest.raises(ros_io.MessageError) as err:
        ros_io.read_leg_state(msg)
    assert err.value.reason == 'nonfinite' and '(4, 2)' in str(err.value)
    kept = ros_io.read_leg_state(msg, allow_nonfinite=True)
    assert np.array_equal(np.isfinite(kept), np.isfinite(y))


def test_to_array_msg_refuses_a_size_mismatch():
    with pytest.raises(ros_io.MessageError):
        ros_io.to_array_msg(np.zeros(5), ros_io.LEG_VECTOR_DIMS)


# -- stamps ---------------------------------------------------------------------------------

@pytest.mark.parametrize('ns', [0, 1, 999_999_999, 1_000_000_000, 1_797_000_000_123_456_789])
def test_stamp_round_trip(ns):
    assert ros_io.stamp_to_ns(ros_io.ns_to_stamp(ns)) == ns


def test_negative_stamp_is_refused():
    with pytest.raises(ros_io.MessageError):
        ros_io.ns_to_stamp(-1)


# -- poses ----------------------------------------------------------------------------------

def _poses(n=50, seed=2):
    rng = np.random.default_rng(seed)
    poses = np.tile(HOME, (n, 1))
    poses[:, :3] += rng.uniform(-0.1, 0.1, (n, 3))
    poses[:, 3:] += rng.uniform(-0.4, 0.4, (n, 3))
    return poses


def test_quaternion_matches_scipy_and_the_model_rotation():
    for pose in _poses():
        pos, quat = ros_io.pose_to_quaternion(pose)
        assert np.array_equal(pos, pose[:3])
        assert np.allclose(Rotation.from_quat(quat).as_matrix(), rotation_matrix(pose[3:]),
                           atol=1e-14)
        assert abs(np.linalg.norm(quat) - 1.0) < 1e-15


def test_pose_message_round_trip():
    for k, pose in enumerate(_poses()):
        msg = ros_io.pose_msg(pose, 1000 + k)
        assert msg.header.frame_id == ros_io.BASE_FRAME
        back, stamp = ros_io.read_pose(msg)
        assert stamp == 1000 + k
        assert np.allclose(back, pose, atol=1e-12)
        # roundtrip_pose is what a subscriber decodes, bit for bit
        assert np.array_equal(back, ros_io.roundtrip_pose(pose))


def test_wrong_frame_is_rejected():
    msg = ros_io.pose_msg(HOME, 5, frame_id='world')
    with pytest.raises(ros_io.MessageError) as err:
        ros_io.read_pose(msg)
    assert err.value.reason == 'frame'
    assert ros_io.read_pose(msg, frame_id='world')[1] == 5
    msg.header.frame_id = ''
    with pytest.raises(ros_io.MessageError):
        ros_io.read_pose(msg)


@pytest.mark.parametrize('field', ['x', 'y', 'z', 'qx', 'qw'])
@pytest.mark.parametrize('bad', [math.nan, math.inf])
def test_non_finite_pose_is_rejected(field, bad):
    msg = ros_io.pose_msg(HOME, 5)
    if field.startswith('q'):
        setattr(msg.pose.orientation, field[1], bad)
    else:
        setattr(msg.pose.position, field, bad)
    with pytest.raises(ros_io.MessageError) as err:
        ros_io.read_pose(msg)
    assert err.value.reason == 'nonfinite'


def test_slightly_off_quaternion_is_normalised():
    pose = _poses(1)[0]
    msg = ros_io.pose_msg(pose, 5)
    o = msg.pose.orientation
    scale = 1.0 + 9e-4
    o.x, o.y, o.z, o.w = o.x * scale, o.y * scale, o.z * scale, o.w * scale
    back, _ = ros_io.read_pose(msg)
    assert np.allclose(back, pose, atol=1e-12)


@pytest.mark.parametrize('scale', [1.0 + 1.1e-3, 1.0 - 1.1e-3, 2.0, 0.0])
def test_far_from_unit_quaternion_is_rejected(scale):
    msg = ros_io.pose_msg(HOME, 5)
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = o.x * scale, o.y * scale, o.z * scale, o.w * scale
    with pytest.raises(ros_io.MessageError) as err:
        ros_io.read_pose(msg)
    assert err.value.reason == 'quaternion'


def test_pose_msg_from_quaternion_keeps_the_quaternion():
    msg = ros_io.pose_msg_from_quaternion([0.1, 0.2, -1.0], [0.0, 0.0, 0.0, 1.0], 7, 'b', None)
    assert isinstance(msg, PoseStamped)
    assert (msg.pose.orientation.w, msg.header.frame_id) == (1.0, 'b')


# -- diagnostics ----------------------------------------------------------------------------

def test_diagnostic_builders():
    st = ros_io.diagnostic_status('node: part', ros_io.WARN, 'text',
                                  {'count': 3, 'x': 0.1234567891, 'v': np.array([1.0, 2.5])},
                                  hardware_id='sim')
    kv = {v.key: v.value for v in st.values}
    assert kv == {'count': '3', 'x': '0.123457', 'v': '[1, 2.5]'}
    assert st.level == ros_io.WARN and st.hardware_id == 'sim'
    arr = ros_io.diagnostic_array([st], 1_500_000_000)
    assert (arr.header.stamp.sec, arr.header.stamp.nanosec) == (1, 500_000_000)
    assert arr.status[0].name == 'node: part'


class _Logger:
    def __init__(self):
        self.lines = []

    def warning(self, text):
        self.lines.append(text)


def test_reject_log_counts_every_rejection_and_throttles_logging():
    log = _Logger()
    rl = ros_io.RejectLog(log, period_s=60.0)
    for _ in range(100):
        rl.reject('pose_command', ros_io.MessageError('bad frame', 'frame'))
    rl.reject('pose_command', ros_io.MessageError('nan', 'nonfinite'))
    assert rl.total == 101
    assert rl.counts[('pose_command', 'frame')] == 100
    assert len(log.lines) == 2                 # one per reason in the period
    values = rl.values()
    assert values['rejected pose_command frame'] == 100
    assert 'nan' in values['last rejection']
