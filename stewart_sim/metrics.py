# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Tracking statistics, written once for the bring-up's figures and the bag analysis."""

import numpy as np


def error_stats(err):
    """RMS, peak (largest ``|e|``) and mean per column of ``err`` (N, m); rows with a
    non-finite value are ignored.

    :returns: ``{'samples': int, 'rms': [m floats], 'peak': [...], 'mean': [...]}`` (``None``
        per column when no row is finite), in the unit of ``err``.
    """
    err = np.asarray(err, dtype=np.float64)
    ok = np.all(np.isfinite(err), axis=1)
    e = err[ok]
    if e.shape[0] == 0:
        m = err.shape[1]
        return {'samples': 0, 'rms': [None] * m, 'peak': [None] * m, 'mean': [None] * m}
    return {'samples': int(e.shape[0]), 'rms': np.sqrt(np.mean(e * e, axis=0)).tolist(),
            'peak': np.max(np.abs(e), axis=0).tolist(), 'mean': np.mean(e, axis=0).tolist()}


def half_peak_to_peak(x):
    """Amplitude of a signal (K,) as half its peak-to-peak range (``nan`` when empty)."""
    x = np.asarray(x, dtype=np.float64)
    return float(0.5 * (x.max() - x.min())) if x.size else float('nan')
