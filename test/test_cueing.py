# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Motion cueing, ROS-free: the vestibular model, the vehicle-motion inputs (CSV, ROS 1 and
ROS 2 bags, the manoeuvres), the washout filters, the workspace limit and the engine.

Expected values come from closed forms (the filters' final values, the manoeuvres' kinematics),
independent computations (rosbags' own writer for the bags, finite differences) and the
project's IK for the workspace.
"""

import math

import numpy as np
import pytest

from stewart_control import cueing, vehicle_motion, vestibular
from stewart_platform.errors import InputError, ParameterError
from stewart_platform.kinematics import leg_lengths
from stewart_platform.preset import config_dir, load_preset
from stewart_platform.rotations import rotation_matrix

pytestmark = pytest.mark.model

PLATFORM = load_preset()
GEO = PLATFORM.geometry
HOME = np.array(GEO.home_pose)
G = 9.81


# == vestibular =============================================================================

def test_otolith_and_canal_gains():
    """The otolith's DC gain K = 0.4 and its peak of about 0.9 (Young and Meiry); the canal's
    unit gain in its pass band and its high-pass.
    """
    from scipy import signal
    num, den = vestibular.otolith_tf()
    _, h = signal.freqs(num, den, worN=2 * math.pi * np.array([0.0, 0.07, 10.0]))
    assert abs(abs(h[0]) - 0.4) < 1e-12
    assert 0.85 < abs(h[1]) < 0.95 and abs(h[2]) < 0.05          # the peak; filtered
    num, den = vestibular.canal_tf()
    _, h = signal.freqs(num, den, worN=[1e-4, 2 * math.pi * 1.0])
    assert abs(h[0]) < 1e-3 and abs(abs(h[1]) - 1.0) < 0.01


def test_perceived_rest_and_a_sustained_rotation_fades():
    t = np.arange(0.0, 120.0, 0.01)
    f = np.tile([0.0, 0.0, G], (len(t), 1))
    w = np.zeros((len(t), 3))
    w[t > 1.0, 2] = 0.3
    p = vestibular.perceived(t, f, w)
    assert np.allclose(p.specific_force, f)                      # at rest: (0, 0, g)
    i_early, i_late = int(1.5 / 0.01), int(119.0 / 0.01)
    assert p.angular_velocity[i_early, 2] > 0.25                   # felt at first
    assert abs(p.angular_velocity[i_late, 2]) < 0.01               # fades (adaptation)
    with pytest.raises(InputError):
        vestibular.perceived(t[::-1], f, w)


def test_compare_finds_false_and_missed_cues():
    t = np.arange(0.0, 10.0, 0.01)
    rest = np.tile([0.0, 0.0, G], (len(t), 1))
    veh = rest.copy()
    veh[(t > 2) & (t < 4), 0] = 1.0                                # a cue the vehicle gives
    sim = rest.copy()
    sim[(t > 6) & (t < 8), 1] = 1.0                                # a cue only the simulator
    zero = np.zeros((len(t), 3))
    c = vestibular.compare(vestibular.perceived(t, veh, zero),
                           vestibular.perceived(t, sim, zero))
    sf = c['specific_force']
    assert sf['missed_cue_fraction'][0] > 0.1 and sf['false_cue_fraction'][0] == 0.0
    assert sf['false_cue_fraction'][1] > 0.1 and sf['missed_cue_fraction'][1] == 0.0
    assert sf['rms'][2] < 1e-12


# == vehicle motion ==========================================================================

def test_lane_change_moves_the_car_over_by_its_width():
    m = vehicle_motion.maneuver('lane_change', 500.0)
    a_y = m.specific_force[:, 1]
    dt = 1.0 / 500.0
    v = np.cumsum(a_y) * dt
    y = np.cumsum(v) * dt
    assert abs(y[-1] - 3.5) < 0.02 and abs(v[-1]) < 1e-3           # over by 3.5 m, straight
    assert np.allclose(m.specific_force[:, 2], G)
    assert np.allclose(m.angular_velocity[:, 2], a_y / 20.0)        # yaw rate = a / V


def test_braking_and_bump_and_rumble():
    b = vehicle_motion.maneuver('braking', 200.0)
    assert b.specific_force[:, 0].min() == pytest.approx(-6.0)
    dv = np.sum(b.specific_force[:, 0]) / 200.0
    assert -16.0 < dv < -12.0                                      # ~14 m/s braked away
    bump = vehicle_motion.maneuver('bump', 1000.0)
    dz = bump.specific_force[:, 2] - G
    assert abs(np.sum(dz) / 1000.0) < 1e-3                         # up and down again
    assert dz.max() > 5.0
    r = vehicle_motion.maneuver('rumble', 1000.0)
    z = r.specific_force[:, 2] - G
    spec = np.abs(np.fft.rfft(z)) ** 2
    freqs = np.fft.rfftfreq(len(z), 1e-3)
    assert np.sum(spec[(freqs > 7) & (freqs < 21)]) > 0.95 * np.sum(spec)
    demo = vehicle_motion.maneuver('demo', 100.0)
    assert demo.duration_s == pytest.approx(20.0 - 0.01)
    with pytest.raises(InputError):
        vehicle_motion.maneuver('drift')


def test_csv_round_trip_and_bad_files(tmp_path):
    m = vehicle_motion.maneuver('bump', 100.0)
    path = vehicle_motion.to_csv(tmp_path / 'bump.csv', m)
    back = vehicle_motion.from_csv(path)
    assert np.array_equal(back.t, m.t) and np.array_equal(back.specific_force,
                                                          m.specific_force)
    bad = tmp_path / 'bad.csv'
    bad.write_text('t,fx,fy,fz,wx,wy,wz\n0,0,0,9.81,0,0,0\n0.01,0,0,nan,0,0,0\n')
    with pytest.raises(InputError, match='not finite'):
        vehicle_motion.from_csv(bad)
    bad.write_text('0,0,0,9.81,0,0\n')
    with pytest.raises(InputError, match='6 values'):
        vehicle_motion.from_csv(bad)
    with pytest.raises(InputError, match='No such file'):
        vehicle_motion.from_csv(tmp_path / 'none.csv')


def _imu_bag(path, motion, ros1, topic='/imu/data', frame='base_link'):
    """Write ``motion`` as sensor_msgs/Imu with rosbags' own writers (ROS 1 or ROS 2)."""
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_JAZZY)
    imu_t = ts.types['sensor_msgs/msg/Imu']
    hdr_t = ts.types['std_msgs/msg/Header']
    time_t = ts.types['builtin_interfaces/msg/Time']
    vec_t = ts.types['geometry_msgs/msg/Vector3']
    quat_t = ts.types['geometry_msgs/msg/Quaternion']
    t0 = 1_600_000_000_000_000_000
    if ros1:
        from rosbags.rosbag1 import Writer
        writer = Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer
        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    with writer as w:
        if ros1:
            conn = w.add_connection(topic, 'sensor_msgs/msg/Imu', typestore=ts)
        else:
            conn = w.add_connection(topic, 'sensor_msgs/msg/Imu', typestore=ts)
        for k in range(len(motion.t)):
            ns = t0 + int(round(motion.t[k] * 1e9))
            extra = {'seq': k} if ros1 else {}
            msg = imu_t(header=hdr_t(stamp=time_t(sec=ns // 10 ** 9, nanosec=ns % 10 ** 9),
                                     frame_id=frame, **extra),
                        orientation=quat_t(x=0.0, y=0.0, z=0.0, w=1.0),
                        orientation_covariance=np.full(9, -1.0),
                        angular_velocity=vec_t(*motion.angular_velocity[k]),
                        angular_velocity_covariance=np.zeros(9),
                        linear_acceleration=vec_t(*motion.specific_force[k]),
                        linear_acceleration_covariance=np.zeros(9))
            data = ts.serialize_ros1(msg, 'sensor_msgs/msg/Imu') if ros1 else \
                ts.serialize_cdr(msg, 'sensor_msgs/msg/Imu')
            w.write(conn, ns, data)
    return path


@pytest.mark.parametrize('ros1', [True, False])
def test_an_imu_bag_is_read_ros1_and_ros2(tmp_path, ros1):
    m = vehicle_motion.maneuver('lane_change', 100.0)
    path = _imu_bag(tmp_path / ('drive.bag' if ros1 else 'drive'), m, ros1)
    back = vehicle_motion.from_bag(path)
    assert np.allclose(back.t, m.t, atol=1e-9)
    assert np.array_equal(back.specific_force, m.specific_force)
    assert np.array_equal(back.angular_velocity, m.angular_velocity)
    with pytest.raises(InputError, match='no topic /none'):
        vehicle_motion.from_bag(path, topic='/none')
    with pytest.raises(InputError, match='no such bag'):
        vehicle_motion.from_bag(tmp_path / 'missing.bag')


def test_odometry_gives_the_same_specific_force_as_an_imu():
    """A car turning at constant speed on a circle: the odometry-derived specific force is
    the centripetal acceleration plus gravity.
    """
    conv = vehicle_motion.OdometryToImu()
    speed, rate = 10.0, 0.2                       # m/s, rad/s: a_c = v w = 2 m/s^2 (left)
    out = None
    for k in range(5):
        t = 0.01 * k
        yaw = rate * t
        q = np.array([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])
        out = conv.update(t, q, [speed, 0.0, 0.0], [0.0, 0.0, rate])
    f, w = out
    assert np.allclose(f, [0.0, speed * rate, G], atol=1e-9) and np.allclose(w, [0, 0, rate])


def test_the_input_guard_rejects_nonfinite_and_clips_absurd_values():
    g = vehicle_motion.InputGuard(max_specific_force_mps2=50.0, max_angular_velocity_radps=10.0)
    with pytest.raises(InputError):
        g.check([math.nan, 0, 9.81], [0, 0, 0])
    f, w = g.check([400.0, -1e9, 9.81], [0.0, 0.0, 1e6])             # a crash in the data
    assert np.array_equal(f, [50.0, -50.0, 9.81]) and np.array_equal(w, [0, 0, 10.0])
    assert g.counts == {'accepted': 1, 'rejected': 1, 'limited': 1}


# == parameters ==============================================================================

def test_the_parameter_file_holds_the_defaults_and_bad_values_are_named():
    assert cueing.load_params(config_dir() / 'cueing' / 'default.yaml') == cueing.DEFAULTS
    with pytest.raises(ParameterError, match='tilt_rate_limit_dps'):
        cueing.check_params({'tilt_rate_limit_dps': 100.0})
    with pytest.raises(ParameterError, match='unknown'):
        cueing.check_params({'tilt_rate': 1.0})
    with pytest.raises(ParameterError, match='park_after_s'):
        cueing.check_params({'park_after_s': 0.1, 'input_timeout_s': 1.0})


# == washout =================================================================================

def _steps(washout, f, w, n):
    out = [washout.step(np.asarray(f, float), np.asarray(w, float)) for _ in range(n)]
    return np.array([d for d, _ in out]), np.array([a for _, a in out])


def test_classical_washout_of_a_sustained_acceleration():
    """A step of 2 m/s^2 forward: the head moves forward and returns (washout), the tilt
    settles at asin(2 / g) nose up at no more than the rate limit, and the specific force the
    rider is given settles at the cue.
    """
    prm = cueing.check_params({})
    wo = cueing.ClassicalWashout(prm)
    d, att = _steps(wo, [2.0, 0.0, G], [0, 0, 0], 3000)              # 30 s at 100 Hz
    assert d[:300, 0].max() > 0.005 and abs(d[-1, 0]) < 0.01 * d[:, 0].max()
    assert att[-1, 1] == pytest.approx(-math.asin(2.0 / G), abs=1e-4)
    rate = np.max(np.abs(np.diff(att[:, 1]))) * 100.0
    assert rate <= math.radians(prm['tilt_rate_limit_dps']) * (1 + 1e-9)
    # specific force in the head frame at the end: R^T (a - g) with a ~ 0 -> the cue
    r = rotation_matrix(att[-1])
    f_head = r.T @ np.array([0.0, 0.0, G])
    assert f_head[0] == pytest.approx(2.0, abs=0.01)


def test_classical_washout_of_a_rotation_returns_to_level():
    wo = cueing.ClassicalWashout(cueing.check_params({}))
    _, att = _steps(wo, [0, 0, G], [0.2, 0.0, 0.0], 100)             # 1 s of roll rate
    assert att[-1, 0] > 0.02                                          # washed out while on
    _, att = _steps(wo, [0, 0, G], [0.0, 0.0, 0.0], 3000)
    assert abs(att[-1, 0]) < 1e-3


# == the workspace, the engine ==============================================================

def _stroke_ok(poses, margin):
    lengths = leg_lengths(GEO, poses)
    return np.all(lengths >= GEO.l_min + margin - 1e-9) and \
        np.all(lengths <= GEO.l_max - margin + 1e-9)


def test_the_workspace_limiter_keeps_any_pose_inside():
    lim = cueing.WorkspaceLimiter(GEO, 0.02, 0.8)
    rng = np.random.default_rng(3)
    for _ in range(200):
        e = rng.normal(size=6) * np.array([1.0, 1.0, 1.0, 1.0, 1.0, 1.0]) * rng.choice(
            [0.01, 0.3, 3.0, 100.0])
        out = lim.limit(HOME + e)
        assert _stroke_ok(out, 0.02)
        # along the same line from home
        d = out - HOME
        assert np.allclose(np.cross(d[:3], e[:3]), 0.0, atol=1e-9 * max(1.0, np.abs(e).max()))
    small = HOME + np.array([0.01, 0, 0, 0, 0, 0])
    assert np.array_equal(lim.limit(small), small)                   # inside: unchanged


@pytest.mark.parametrize('algorithm', ['classical', 'mpc'])
def test_the_engine_never_leaves_the_stroke_whatever_the_input(algorithm):
    """Random and absurd vehicle motion (crashes, NaN, sign flips): every pose inside the
    stroke less the margin, its rates within the limits.
    """
    prm = cueing.check_params({'algorithm': algorithm, 'fade_in_s': 0.2})
    eng = cueing.CueingEngine(PLATFORM, prm)
    rng = np.random.default_rng(11)
    eng.enable(True, 0.0)
    poses = []
    for k in range(600):
        t = k * 0.01
        kind = rng.integers(0, 6)
        f = rng.normal(size=3) * 10.0 ** rng.integers(-1, 4) + [0, 0, G]
        w = rng.normal(size=3) * 10.0 ** rng.integers(-2, 2)
        if kind == 0:
            f[rng.integers(0, 3)] = math.nan
        try:
            eng.sample(t, f, w)
        except InputError:
            pass
        poses.append(eng.step(t))
    p = np.array(poses)
    assert _stroke_ok(p, prm['workspace_margin_m'])
    v = np.diff(p, axis=0) / 0.01
    assert np.max(np.linalg.norm(v[:, :3], axis=1)) <= prm['max_velocity_mps'] * (1 + 1e-6)
    assert np.max(np.linalg.norm(v[:, 3:], axis=1)) <= \
        prm['max_angular_velocity_radps'] * (1 + 1e-6)
    assert eng.guard.counts['rejected'] > 0 and eng.guard.counts['limited'] > 0


def test_engage_fades_in_from_home_and_park_returns_home():
    prm = cueing.check_params({'fade_in_s': 1.0, 'fade_out_s': 1.0})
    m = vehicle_motion.maneuver('braking', 100.0)
    res = cueing.run(PLATFORM, m, prm, enable_at=0.5, disable_at=3.0)
    t, p, states = res['t'], res['poses'], res['states']
    assert np.array_equal(p[t < 0.5], np.tile(HOME, (np.count_nonzero(t < 0.5), 1)))
    assert states[int(1.2 / 0.01)] == 'engaging' and states[int(2.0 / 0.01)] == 'active'
    assert states[-1] == 'parked' and np.allclose(p[-1], HOME, atol=1e-9)
    v = np.diff(p, axis=0) / 0.01
    a = np.diff(v, axis=0) / 0.01
    assert np.max(np.abs(a[:, :3])) <= prm['max_acceleration_mps2'] * (1 + 1e-6)


def test_when_the_input_stops_the_engine_rests_then_parks():
    prm = cueing.check_params({'input_timeout_s': 0.2, 'park_after_s': 1.0, 'fade_in_s': 0.1,
                               'fade_out_s': 0.5})
    eng = cueing.CueingEngine(PLATFORM, prm)
    eng.enable(True, 0.0)
    for k in range(100):                                          # 1 s of braking
        eng.sample(k * 0.01, [-5.0, 0, G], [0, 0, 0])
        eng.step(k * 0.01)
    assert eng.state == 'active'
    for k in range(100, 400):                                     # the input is gone
        eng.step(k * 0.01)
    assert eng.counts['input timeouts'] == 1 and eng.counts['auto parks'] == 1
    assert eng.state == 'parked' and np.array_equal(eng.pose, HOME)
    eng.sample(4.0, [0, 0, G], [0, 0, 0])                         # it comes back: engage
    eng.step(4.0)
    assert eng.state == 'engaging'


def test_mpc_gives_a_smaller_perceived_error_than_classical_on_the_same_inputs():
    """The optimisation-based variant, compared on the built-in manoeuvres (poses as
    commanded, perceived at the head): a smaller perceived specific-force error.
    """
    m = vehicle_motion.maneuver('demo', 100.0)
    errs = {}
    for alg in ('classical', 'mpc'):
        res = cueing.run(PLATFORM, m, {'algorithm': alg, 'fade_in_s': 0.0})
        assert _stroke_ok(res['poses'], 0.02)
        f, w = cueing.head_motion(res['t'], res['poses'], [0.0, 0.0, 0.8])
        n = len(m.t)
        c = vestibular.compare(vestibular.perceived(m.t, m.specific_force, m.angular_velocity),
                               vestibular.perceived(res['t'][:n], f[:n], w[:n]))
        errs[alg] = c['specific_force']['rms'][:2]
    assert np.all(errs['mpc'] < errs['classical'])
