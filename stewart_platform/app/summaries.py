# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Model summaries of one pose or of the workspace, for the ``stewart`` command and the demo."""

import math

import numpy as np

from stewart_platform.conventions import AXES, LEG_NAMES
from stewart_platform.kinematics import jacobian, leg_lengths, workspace_extents


def condition_number(matrix):
    """2-norm condition number of ``matrix`` (``inf`` when singular)."""
    try:
        return float(np.linalg.cond(matrix))
    except np.linalg.LinAlgError:
        return math.inf


def ik_summary(geometry, pose):
    """Leg lengths, stroke check and cond(J) at one pose.

    :param geometry: :class:`stewart_platform.preset.Geometry`.
    :param pose: (6,) [m, rad].
    :returns: dict with ``lengths_m`` (6,), ``inside`` (6 bools), ``outside`` (list of dicts
        ``leg``, ``length_m``, ``limit`` ('l_min' or 'l_max'), ``excess_m``), ``stroke_m`` and
        ``jacobian_condition`` (2-norm).
    """
    lengths = leg_lengths(geometry, pose)
    inside = [bool(geometry.l_min <= v <= geometry.l_max) for v in lengths]
    outside = []
    for i, ok in enumerate(inside):
        if not ok:
            low = lengths[i] < geometry.l_min
            limit = geometry.l_min if low else geometry.l_max
            outside.append({'leg': LEG_NAMES[i], 'length_m': float(lengths[i]),
                            'limit': 'l_min' if low else 'l_max', 'limit_m': limit,
                            'excess_m': float(abs(lengths[i] - limit))})
    return {'lengths_m': [float(v) for v in lengths], 'inside': inside, 'outside': outside,
            'stroke_m': [geometry.l_min, geometry.l_max],
            'jacobian_condition': condition_number(jacobian(geometry, pose))}


def workspace_summary(geometry, margin=0.0):
    """Single-axis extents from home with the limiting leg and which end of its stroke it hits.

    :param geometry: :class:`stewart_platform.preset.Geometry`.
    :param margin: safety margin inside each end of the stroke [m].
    :returns: list of six dicts (x, y, z, roll, pitch, yaw): ``axis``, ``negative``,
        ``positive`` (offsets from home [m or rad]), ``negative_leg``, ``positive_leg`` (leg name,
        ``None`` when the search bound was reached first), ``negative_end``, ``positive_end``
        (``'l_min'``, ``'l_max'`` or ``'search bound'``).
    """
    bounds, legs = workspace_extents(geometry, margin=margin)
    home = np.asarray(geometry.home_pose, dtype=np.float64)
    lo, hi = geometry.l_min + margin, geometry.l_max - margin
    out = []
    for axis in range(6):
        entry = {'axis': AXES[axis]}
        for side, key in enumerate(('negative', 'positive')):
            leg = int(legs[axis, side])
            entry[key] = float(bounds[axis, side])
            if leg < 0:
                entry[f'{key}_leg'] = None
                entry[f'{key}_end'] = 'search bound'
                continue
            pose = home.copy()
            pose[axis] += bounds[axis, side]
            length = float(leg_lengths(geometry, pose)[leg])
            entry[f'{key}_leg'] = LEG_NAMES[leg]
            entry[f'{key}_end'] = 'l_max' if abs(length - hi) < abs(length - lo) else 'l_min'
        out.append(entry)
    return out
