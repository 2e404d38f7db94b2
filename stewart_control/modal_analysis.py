# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Linear analysis of the modal pressure-feedback law (:class:`stewart_control.laws.
ModalPressureFeedbackLaw`) on the platform.

Six identical leg loops on the leg-space mass matrix ``M_l = J^-T M J^-1`` decouple into its
eigenvectors ``phi_j`` (:func:`stewart_control.laws.leg_space_modes`), each a single-leg loop of
modal mass ``m_j`` (:func:`stewart_control.analysis.cartesian_response`). The modal law puts the
pressure gain ``g_j`` on mode ``j`` alone, so mode ``j`` is the sampled single-leg loop of
:func:`stewart_control.analysis.discrete_loop` with ``pressure_gain = g_j`` (exact within the
linear model: the law's projection commutes with the modal decomposition)::

    q / q_d = e^T J^-1 (sum_j phi_j H_j(m_j, g_j) phi_j^T) J e
"""

import numpy as np

from stewart_control import analysis
from stewart_control.laws import MODAL_GAINS


def modal_gain_vector(names, modal_gains=None):
    """``g_j`` (6,) for the mode ``names`` from a dict by mode name (default
    :data:`stewart_control.laws.MODAL_GAINS`).
    """
    gains = dict(MODAL_GAINS, **(modal_gains or {}))
    return np.array([float(gains[n]) for n in names])


def modal_response(platform, kv, freqs, axis, modal_gains=None, payload_mass=0.0, **kwargs):
    """Pose response along ``axis`` (0..5) to a pose command along it, complex (per frequency).

    :param kv: loop gain [1/s]; :param freqs: [Hz].
    :param modal_gains: ``g_j`` by mode name (see :func:`modal_gain_vector`).
    :param kwargs: see :func:`stewart_control.analysis.discrete_loop` (``underlap_gain``, ...).
    """
    names = [m.name for m in analysis.oil_spring_modes(platform, payload_mass, 'exact')]
    # eigh orders by modal mass (ascending), the modes by frequency (descending mass)
    g = modal_gain_vector(names[::-1], modal_gains)
    return analysis.modal_sum(platform, axis, freqs, lambda j, m_j: analysis.closed_loop_response(
        platform, 'pressure_feedback', kv, freqs, m_j, pressure_gain=float(g[j]), **kwargs),
        payload_mass)


def modal_bandwidth(platform, kv, axis, modal_gains=None, payload_mass=0.0, f_min=0.5,
                    f_max=60.0, n=1500, **kwargs):
    """-3 dB and peak of :func:`modal_response` (dict of
    :func:`stewart_control.analysis.bandwidth_of`, relative to the command).
    """
    f = np.geomspace(f_min, f_max, n)
    h = modal_response(platform, kv, f, axis, modal_gains, payload_mass, **kwargs)
    return analysis.bandwidth_of(f, np.abs(h), 1.0)
