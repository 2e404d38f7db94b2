# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The platform as a scene to draw, ROS-free: joints, plates and legs in {b}, with colours.

One function, :func:`scene`, turns a pose (and optionally a ``leg_state``) into the geometry that
the views draw: the RViz / Foxglove markers of :mod:`stewart_sim.viz_node` and the animation of a
recorded run (:mod:`stewart_platform.app.bag.animate`). Everything is in the base frame {b}
(z up; the platform hangs below the ceiling joints).

A leg is drawn as two coaxial cylinders: the barrel from the base joint, of the retracted leg
length ``l_min`` (the cylinder body, which does not slide), and the rod from the platform joint,
of the stroke ``l_max - l_min`` (the moving part); at mid-stroke they overlap by half the
stroke. Legs are coloured by stroke use (green at mid-stroke, through yellow, to red at either
end stop) or by blind-end pressure against the supply (blue at tank, red at supply).
"""

from dataclasses import dataclass

import numpy as np

from stewart_platform.kinematics import inverse_kinematics

#: Colour modes of :func:`leg_colours`.
COLOUR_MODES = ('stroke', 'pressure')


@dataclass(frozen=True)
class Scene:
    """The platform at one instant, in {b}.

    :param base_joints: ceiling joints ``b_i`` (6, 3) [m].
    :param platform_joints: platform joints ``p_i`` in {b} (6, 3) [m].
    :param lengths: leg lengths (6,) [m] (measured when a ``leg_state`` is given, else the IK
        of the pose).
    :param directions: unit leg axes, base to platform joint (6, 3).
    :param barrel_end: far end of each barrel (6, 3) [m] (the barrel starts at the base joint).
    :param rod_end: far end of each rod (6, 3) [m] (the rod starts at the platform joint).
    :param stroke_use: ``(l - l_min) / (l_max - l_min)`` per leg (6,) [-] (0 and 1: the stops).
    :param pressure: blind-end pressures (6,) [Pa], or NaN without a ``leg_state``.
    :param centre: origin of {p} in {b} (3,) [m].
    """

    base_joints: np.ndarray
    platform_joints: np.ndarray
    lengths: np.ndarray
    directions: np.ndarray
    barrel_end: np.ndarray
    rod_end: np.ndarray
    stroke_use: np.ndarray
    pressure: np.ndarray
    centre: np.ndarray


def scene(platform, pose, leg_state=None):
    """The scene of ``platform`` at ``pose`` (6,) [m, rad], with the legs of ``leg_state``.

    The joints and the leg axes come from the pose (inverse kinematics); the leg lengths, stroke
    use and pressures from ``leg_state`` (6, 3) when given (what the sensors say; non-finite
    values fall back to the IK length and NaN pressure).

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param pose: (6,) [m, rad].
    :param leg_state: optional (6, 3): length [m], velocity [m/s], pressure [Pa].
    :returns: :class:`Scene`.
    """
    geo = platform.geometry
    ik = inverse_kinematics(geo, pose)
    dirs = ik.directions
    base = np.array(geo.b_b_i, dtype=np.float64)
    plat = base + ik.vectors
    lengths = ik.lengths.copy()
    pressure = np.full(6, np.nan)
    if leg_state is not None:
        y = np.asarray(leg_state, dtype=np.float64).reshape(6, 3)
        ok = np.isfinite(y[:, 0])
        lengths[ok] = y[ok, 0]
        pressure = np.where(np.isfinite(y[:, 2]), y[:, 2], np.nan)
    stroke = geo.l_max - geo.l_min
    use = np.clip((lengths - geo.l_min) / stroke, 0.0, 1.0)
    barrel_end = base + dirs * geo.l_min
    rod_end = plat - dirs * stroke
    return Scene(base, plat, lengths, dirs, barrel_end, rod_end, use, pressure,
                 np.asarray(pose, dtype=np.float64)[:3].copy())


def _ramp(x, stops):
    """Piecewise-linear colour map: ``x`` (N,) in [0, 1] -> RGB (N, 3) through ``stops``."""
    stops = np.asarray(stops, dtype=np.float64)
    pos = np.linspace(0.0, 1.0, len(stops))
    x = np.clip(np.nan_to_num(np.asarray(x, dtype=np.float64), nan=0.5), 0.0, 1.0)
    return np.stack([np.interp(x, pos, stops[:, c]) for c in range(3)], axis=-1)


def leg_colours(sc, platform, mode='stroke'):
    """RGB colours (6, 3) in [0, 1] of the legs of scene ``sc``.

    :param mode: ``'stroke'``: by distance from mid-stroke (green in the middle, yellow, red at
        a stop); ``'pressure'``: by ``(P - P_t) / (P_s - P_t)`` (blue at tank, white halfway,
        red at supply; grey without a measurement).
    :raises ValueError: for an unknown mode.
    """
    if mode == 'stroke':
        return _ramp(np.abs(2.0 * sc.stroke_use - 1.0),
                     [(0.1, 0.75, 0.2), (0.95, 0.85, 0.1), (0.9, 0.1, 0.1)])
    if mode == 'pressure':
        act = platform.actuator
        frac = (sc.pressure - act.tank_pressure) / (act.supply_pressure - act.tank_pressure)
        rgb = _ramp(frac, [(0.15, 0.3, 0.95), (0.95, 0.95, 0.95), (0.9, 0.1, 0.1)])
        rgb[~np.isfinite(sc.pressure)] = 0.5
        return rgb
    raise ValueError(f'colour mode {mode!r} is not one of {", ".join(COLOUR_MODES)}')
