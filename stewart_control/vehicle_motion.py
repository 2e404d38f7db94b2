# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Vehicle motion for the cueing: a CSV, an IMU (or odometry) in a ROS 1 or ROS 2 bag, the
built-in manoeuvres, and the checks every sample goes through (ROS-free).

A vehicle motion is what the rider would feel in the vehicle, in the rider's head frame (x
forward, y left, z up, REP 103): the specific force ``f = a - g`` [m/s^2] (what an IMU's
accelerometer reads: (0, 0, +9.81) at rest) and the angular velocity ``omega`` [rad/s], at times
``t`` [s] (:class:`VehicleMotion`).

Sources:

* :func:`from_csv`: columns ``t, fx, fy, fz, wx, wy, wz`` (a header line optional);
* :func:`from_bag`: ``sensor_msgs/Imu`` (``linear_acceleration``, ``angular_velocity``) or
  ``nav_msgs/Odometry`` (the body-frame twist differentiated, gravity added through the
  orientation) from a ROS 2 bag (mcap or sqlite3) or a ROS 1 bag, read with ``rosbags``
  (``AnyReader``), as many public vehicle datasets are recorded;
* :func:`maneuver`: ``lane_change``, ``braking``, ``bump``, ``rumble`` and ``demo`` (all four
  with rests between), from closed-form kinematics of a car at speed.

:class:`InputGuard` is the check of each sample (the cueing node's, and the offline runs'):
NaN or infinite values are rejected; components beyond ``max_specific_force_mps2`` (a crash in
the data) or ``max_angular_velocity_radps`` are clipped; each is counted.
"""

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from stewart_platform.errors import InputError
from stewart_platform.rotations import quaternion_to_matrix

GRAVITY = 9.81
#: Built-in manoeuvres.
MANEUVERS = ('lane_change', 'braking', 'bump', 'rumble', 'demo')
#: Message types :func:`from_bag` reads.
BAG_TYPES = ('sensor_msgs/msg/Imu', 'nav_msgs/msg/Odometry')


@dataclass(frozen=True)
class VehicleMotion:
    """Vehicle motion in the rider's head frame.

    :param t: times (N,) [s], increasing.
    :param specific_force: (N, 3) [m/s^2].
    :param angular_velocity: (N, 3) [rad/s].
    :param name: where it came from.
    """

    t: np.ndarray
    specific_force: np.ndarray
    angular_velocity: np.ndarray
    name: str = ''

    def __post_init__(self):
        t = np.asarray(self.t, dtype=np.float64)
        f = np.asarray(self.specific_force, dtype=np.float64)
        w = np.asarray(self.angular_velocity, dtype=np.float64)
        if t.ndim != 1 or t.size < 2 or f.shape != (t.size, 3) or w.shape != (t.size, 3):
            raise InputError(f'vehicle motion {self.name!r}: need times (N,) and (N, 3) specific '
                             f'force and angular velocity, N >= 2; got {t.shape}, {f.shape}, '
                             f'{w.shape}')
        if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
            raise InputError(f'vehicle motion {self.name!r}: times must be finite and increase')

    @property
    def duration_s(self):
        """Length [s]."""
        return float(self.t[-1] - self.t[0])

    def at(self, tau):
        """Linearly interpolated ``(f (3,), omega (3,))`` at time ``tau`` [s] after the start
        (held at the ends).
        """
        t = self.t - self.t[0]
        f = np.array([np.interp(tau, t, self.specific_force[:, j]) for j in range(3)])
        w = np.array([np.interp(tau, t, self.angular_velocity[:, j]) for j in range(3)])
        return f, w


# -- files ---------------------------------------------------------------------------------------

def from_csv(path):
    """A vehicle motion from a CSV file of ``t, fx, fy, fz, wx, wy, wz`` [s, m/s^2, rad/s].

    :raises InputError: naming the file and the first bad line.
    """
    path = Path(path)
    rows = []
    try:
        with open(path, newline='') as fh:
            for n, row in enumerate(csv.reader(fh), start=1):
                if not row or row[0].lstrip().startswith('#'):
                    continue
                try:
                    vals = [float(v) for v in row]
                except ValueError:
                    if n == 1:
                        continue                      # a header
                    raise InputError(f'{path}: line {n} is not 7 numbers: {row!r}') from None
                if len(vals) != 7:
                    raise InputError(f'{path}: line {n} has {len(vals)} values, not 7 (t, fx, '
                                     'fy, fz, wx, wy, wz)')
                rows.append(vals)
    except OSError as exc:
        raise InputError(f'{path}: {exc.strerror or exc}') from None
    if len(rows) < 2:
        raise InputError(f'{path}: needs at least 2 samples of t, fx, fy, fz, wx, wy, wz')
    a = np.array(rows)
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.isfinite(a))[0][0])
        raise InputError(f'{path}: sample {bad + 1} is not finite: {a[bad].tolist()}')
    return VehicleMotion(a[:, 0], a[:, 1:4], a[:, 4:7], name=str(path))


def to_csv(path, motion):
    """Write ``motion`` as :func:`from_csv` reads it; returns the path."""
    path = Path(path)
    with open(path, 'w', newline='') as fh:
        w = csv.writer(fh)
        w.writerow(['t', 'fx', 'fy', 'fz', 'wx', 'wy', 'wz'])
        for k in range(len(motion.t)):
            w.writerow([repr(float(v)) for v in (motion.t[k], *motion.specific_force[k],
                                                 *motion.angular_velocity[k])])
    return path


def _stamp(msg, t_log):
    st = msg.header.stamp
    ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
    return ns if ns > 0 else int(t_log)


def from_bag(path, topic=None):
    """A vehicle motion from the Imu (or Odometry) topic of a ROS 2 or ROS 1 bag.

    :param path: a ROS 2 bag directory (or its .mcap / .db3 file) or a ROS 1 ``.bag``.
    :param topic: the topic; default the only topic of a type in :data:`BAG_TYPES`.
    :returns: :class:`VehicleMotion`; times from the header stamps (the log time where a
        stamp is 0), relative to the first.
    :raises InputError: one line naming the bag and what is wrong (no such topic, several
        candidates, no messages, unreadable).
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    path = Path(path)
    if not path.exists():
        raise InputError(f'{path}: no such bag')
    store = Stores.ROS1_NOETIC if path.suffix == '.bag' else Stores.ROS2_JAZZY
    try:
        with AnyReader([path], default_typestore=get_typestore(store)) as reader:
            conns = [c for c in reader.connections if c.msgtype in BAG_TYPES]
            if topic is not None:
                conns = [c for c in conns if c.topic in (topic, '/' + topic.lstrip('/'))]
            names = sorted({c.topic for c in conns})
            if not names:
                have = sorted({f'{c.topic} ({c.msgtype})' for c in reader.connections})
                raise InputError(f'{path}: no {"topic " + topic if topic else "Imu or Odometry "}'
                                 f'topic to read (it has: {", ".join(have) or "nothing"})')
            if len(names) > 1:
                raise InputError(f'{path}: several vehicle-motion topics ({", ".join(names)}); '
                                 'choose one')
            rows = []
            kind = conns[0].msgtype
            for conn, t_log, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                rows.append((_stamp(msg, t_log), msg))
    except InputError:
        raise
    except Exception as exc:  # rosbags raises its own classes for broken bags
        raise InputError(f'{path}: cannot read the bag: {exc}') from None
    if len(rows) < 2:
        raise InputError(f'{path}: topic {names[0]} has {len(rows)} message(s); need 2 or more')
    rows.sort(key=lambda r: r[0])
    t = np.array([r[0] for r in rows], dtype=np.float64) * 1e-9
    keep = np.concatenate([[True], np.diff(t) > 0])            # drop repeated stamps
    rows = [r for r, k in zip(rows, keep) if k]
    t = t[keep] - t[keep][0]
    if kind == 'sensor_msgs/msg/Imu':
        f = np.array([[m.linear_acceleration.x, m.linear_acceleration.y,
                       m.linear_acceleration.z] for _, m in rows])
        w = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                      for _, m in rows])
    else:
        f, w = _odometry_motion(t, [m for _, m in rows])
    return VehicleMotion(t, f, w, name=f'{path}:{names[0]}')


def _odometry_motion(t, msgs):
    """Specific force and angular velocity in the body frame from Odometry messages: the body
    velocity differentiated, ``a = d v / dt + omega x v``, and gravity ``R^T (0, 0, g)``.
    """
    v = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z]
                  for m in msgs])
    w = np.array([[m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z]
                  for m in msgs])
    q = np.array([[m.pose.pose.orientation.x, m.pose.pose.orientation.y,
                   m.pose.pose.orientation.z, m.pose.pose.orientation.w] for m in msgs])
    norms = np.linalg.norm(q, axis=1)
    q = np.where(norms[:, None] > 0.5, q / np.maximum(norms, 1e-12)[:, None], [0, 0, 0, 1])
    dv = np.gradient(v, t, axis=0)
    a = dv + np.cross(w, v)
    rot = quaternion_to_matrix(q)                      # body -> world
    g_body = np.einsum('nji,j->ni', rot, np.array([0.0, 0.0, GRAVITY]))
    return a + g_body, w


# -- the built-in manoeuvres --------------------------------------------------------------------

def _smoothstep(x):
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def _lane_change(t, speed=20.0, width=3.5, duration=3.0, start=1.0):
    """A single lane change of ``width`` in ``duration`` at ``speed``: one sine period of
    lateral acceleration ``A sin(2 pi tau / T)`` (left, then right), ``A = 2 pi W / T^2``
    (2.4 m/s^2), which moves the car over by exactly ``W``.
    """
    tau = np.clip(t - start, 0.0, duration)
    inside = (t >= start) & (t <= start + duration)
    a_y = np.where(inside, width * (2 * math.pi / duration ** 2) *
                   np.sin(2 * math.pi * tau / duration), 0.0)
    f = np.zeros((t.size, 3))
    f[:, 1] = a_y
    f[:, 2] = GRAVITY
    omega = np.zeros((t.size, 3))
    omega[:, 2] = a_y / speed                                 # yaw rate = a_lat / V
    # the body rolls out of the turn, 4 deg per g (suspension)
    roll = -np.radians(4.0) * a_y / GRAVITY
    omega[:, 0] = np.gradient(roll, t)
    return f, omega


def _braking(t, decel=6.0, onset=0.4, hold=2.0, start=1.0):
    """Braking from speed to rest: deceleration rises over ``onset``, holds, and drops to zero
    as the car stops (the jerk-back), with the body pitching forward 2 deg per g.
    """
    rise = _smoothstep((t - start) / onset)
    fall = 1.0 - _smoothstep((t - start - onset - hold) / (0.5 * onset))
    a_x = -decel * rise * fall
    f = np.zeros((t.size, 3))
    f[:, 0] = a_x
    f[:, 2] = GRAVITY
    omega = np.zeros((t.size, 3))
    pitch = -np.radians(2.0) * a_x / GRAVITY                  # nose down while braking
    omega[:, 1] = np.gradient(pitch, t)
    return f, omega


def _bump(t, speed=10.0, height=0.05, length=0.5, wheelbase=2.7, start=1.0):
    """A road bump of ``height`` over ``length``, front then rear axle: vertical specific
    force from the half-cosine profile, pitch rate from the axles' height difference.
    """
    def profile(x):
        inside = (x >= 0) & (x <= length)
        return np.where(inside, 0.5 * height * (1 - np.cos(2 * math.pi * x / length)), 0.0)

    def accel(x):
        inside = (x >= 0) & (x <= length)
        return np.where(inside, 0.5 * height * (2 * math.pi / length) ** 2 * speed ** 2 *
                        np.cos(2 * math.pi * x / length), 0.0)

    x_front = (t - start) * speed
    x_rear = x_front - wheelbase
    z_front, z_rear = profile(x_front), profile(x_rear)
    a_z = 0.5 * (accel(x_front) + accel(x_rear))
    f = np.zeros((t.size, 3))
    f[:, 2] = GRAVITY + a_z
    omega = np.zeros((t.size, 3))
    pitch = -np.arctan2(z_front - z_rear, wheelbase)          # front up: nose up (negative)
    omega[:, 1] = np.gradient(pitch, t)
    return f, omega


def _rumble(t, rms=0.8, band=(8.0, 20.0), start=1.0, duration=3.0, seed=7):
    """Road rumble: band-limited vertical vibration (a sum of seeded sines in ``band``) with a
    smooth on and off.
    """
    rng = np.random.default_rng(seed)
    freqs = rng.uniform(band[0], band[1], 24)
    phases = rng.uniform(0, 2 * math.pi, 24)
    z = np.sum(np.sin(2 * math.pi * freqs[:, None] * t[None, :] + phases[:, None]), axis=0)
    z *= rms / math.sqrt(12.0)
    env = _smoothstep((t - start) / 0.3) * (1 - _smoothstep((t - start - duration) / 0.3))
    f = np.zeros((t.size, 3))
    f[:, 2] = GRAVITY + env * z
    omega = np.zeros((t.size, 3))
    omega[:, 0] = env * 0.02 * np.sin(2 * math.pi * 11.0 * t)   # a little roll shake
    return f, omega


_MANEUVER_LENGTH = {'lane_change': 6.0, 'braking': 6.0, 'bump': 3.0, 'rumble': 5.0}


def maneuver(name, rate_hz=100.0):
    """A built-in manoeuvre sampled at ``rate_hz``: one of :data:`MANEUVERS`.

    ``demo`` is the four in a row (lane change, braking, bump, rumble; 20 s).

    :raises InputError: for an unknown name or a bad rate.
    """
    if name not in MANEUVERS:
        raise InputError(f'manoeuvre {name!r} is not one of {", ".join(MANEUVERS)}')
    if not (math.isfinite(rate_hz) and 1.0 <= rate_hz <= 1e4):
        raise InputError(f'rate {rate_hz!r} Hz is not in [1, 10000]')
    parts = list(_MANEUVER_LENGTH) if name == 'demo' else [name]
    fs, ws = [], []
    for part in parts:
        t = np.arange(int(round(_MANEUVER_LENGTH[part] * rate_hz))) / rate_hz
        f, w = {'lane_change': _lane_change, 'braking': _braking, 'bump': _bump,
                'rumble': _rumble}[part](t)
        fs.append(f)
        ws.append(w)
    f, w = np.vstack(fs), np.vstack(ws)
    return VehicleMotion(np.arange(len(f)) / rate_hz, f, w, name=name)


# -- the checks of every sample -----------------------------------------------------------------

class InputGuard:
    """Checks of each vehicle-motion sample (see the module docstring).

    :param max_specific_force_mps2: largest |component| of the specific force kept [m/s^2].
    :param max_angular_velocity_radps: largest |component| of the angular velocity [rad/s].
    """

    def __init__(self, max_specific_force_mps2=50.0, max_angular_velocity_radps=10.0):
        self.f_max = float(max_specific_force_mps2)
        self.w_max = float(max_angular_velocity_radps)
        self.counts = {'accepted': 0, 'rejected': 0, 'limited': 0}

    def check(self, f, w):
        """``(f (3,), omega (3,))`` to use, clipped; raises for a sample to reject.

        :raises InputError: a NaN or infinite value.
        """
        f = np.asarray(f, dtype=np.float64).reshape(3)
        w = np.asarray(w, dtype=np.float64).reshape(3)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(w))):
            self.counts['rejected'] += 1
            raise InputError(f'non-finite vehicle motion: specific force {f.tolist()}, angular '
                             f'velocity {w.tolist()}')
        fc = np.clip(f, -self.f_max, self.f_max)
        wc = np.clip(w, -self.w_max, self.w_max)
        if not (np.array_equal(fc, f) and np.array_equal(wc, w)):
            self.counts['limited'] += 1
        self.counts['accepted'] += 1
        return fc, wc


class OdometryToImu:
    """Specific force and angular velocity from a stream of odometry samples (stateful).

    ``a = (v_k - v_{k-1}) / dt + omega x v`` in the body frame (``dt`` from the stamps), plus
    gravity ``R^T (0, 0, g)`` from the orientation. The first sample (and one after a gap of
    more than ``max_gap_s``) gives no acceleration: ``None``.
    """

    def __init__(self, max_gap_s=0.5):
        self.max_gap_s = float(max_gap_s)
        self.prev = None                   # (t [s], v (3,))

    def update(self, t_s, quaternion, velocity, angular_velocity):
        """``(f (3,), omega (3,))`` or ``None`` (no acceleration known yet)."""
        v = np.asarray(velocity, dtype=np.float64)
        w = np.asarray(angular_velocity, dtype=np.float64)
        prev, self.prev = self.prev, (float(t_s), v.copy())
        if prev is None or not 0.0 < t_s - prev[0] <= self.max_gap_s:
            return None
        a = (v - prev[1]) / (t_s - prev[0]) + np.cross(w, v)
        rot = quaternion_to_matrix(np.asarray(quaternion, dtype=np.float64))
        return a + rot.T @ np.array([0.0, 0.0, GRAVITY]), w
