# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The stable range of a leg law's position gain, from the linear analysis (ROS-free).

:func:`stable_kp_max` is the largest ``K_p`` [1/m^2] for which every oil-spring mode of the
platform (:func:`stewart_control.analysis.oil_spring_modes`, the plant's own mass matrix with
its leg model, ``mass_model='exact'``) is stable as a sampled leg loop
(:func:`stewart_control.analysis.kv_max`: the 70 Hz valve, the zero-order hold, the computation
delay) *inside the valve's lap*, where the small-signal flow gain is
:func:`~stewart_control.analysis.lap_gain_ratio` times the outside-lap one (2.04 for the
preset's 5 um underlap): the strictest of the loops the nonlinear plant runs through. The
measured limits of the nonlinear platform (``docs/measurements.md``: P 7.4 1/s, PF 173 1/s as
loop gains) agree with it within a few per cent.

For the default preset: plain P is stable up to about 4 1/m^2 (the sway modes; the preset's
"usable" single-cylinder gain 10.8 1/m^2 is not stable on the whole platform), pressure
feedback (and ``model_based``, the same loop) up to about 93 1/m^2 (the preset's 21.6 has a
gain margin of about 4).

The controller node refuses a gain above the limit at start and at run time
(``stewart_control.controller_node``).
"""

import math

from stewart_control import analysis

#: Laws whose loop the linear analysis covers, and the loop each runs.
ANALYSED = {'p': 'p', 'pressure_feedback': 'pressure_feedback',
            'model_based': 'pressure_feedback'}
#: Fraction of the stable limit used as the default gain when the preset's gain is above it.
DEFAULT_FRACTION = 0.5

_CACHE = {}


def _key(platform, law):
    return (law, repr(sorted((k, repr(v)) for k, v in platform.values.items())))


def stable_kp_max(platform, law):
    """Largest stable ``K_p`` [1/m^2] of ``law`` on ``platform``, or ``None`` for a law the
    analysis does not cover.
    """
    loop = ANALYSED.get(law)
    if loop is None:
        return None
    key = _key(platform, loop)
    if key not in _CACHE:
        lap = analysis.lap_gain_ratio(platform)
        lap = lap if lap > 0.0 and math.isfinite(lap) else 1.0
        masses = sorted({round(m.modal_mass, 9) for m in
                         analysis.oil_spring_modes(platform, mass_model='exact')})
        kv = min(analysis.kv_max(platform, loop, mass, underlap_gain=max(lap, 1.0))
                 for mass in masses)
        _CACHE[key] = analysis.kp_from_kv(platform, kv)
    return _CACHE[key]


def default_kp(platform, law, preset_kp):
    """The preset's gain for ``law``, or :data:`DEFAULT_FRACTION` of the stable limit when the
    preset's gain is above the limit; returns ``(kp, limit)``.
    """
    limit = stable_kp_max(platform, law)
    if limit is not None and preset_kp > limit:
        return DEFAULT_FRACTION * limit, limit
    return float(preset_kp), limit
