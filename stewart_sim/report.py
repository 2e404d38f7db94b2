# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Small helpers shared by the experiments: output directories, JSON, markdown tables, plots.

Nothing here knows about the platform; the experiments put their numbers in, these helpers only
format and write them. Files are written in place (an existing file of the same name is replaced);
no helper ever deletes anything else in an output directory.
"""

import json
import math
from pathlib import Path

import numpy as np

from stewart_platform.conventions import LEG_NAMES


def ensure_out_dir(path):
    """Create ``path`` (and its parents) if needed and return it as a :class:`Path`.

    :param path: output directory.
    :raises OSError: with a one-line message naming the directory when it cannot be created or is
        not a directory.
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise OSError(f'output path {str(out)!r} exists and is not a directory')
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise OSError(f'cannot create output directory {str(out)!r}: {reason}') from None
    if not out.is_dir():
        raise OSError(f'output path {str(out)!r} is not a directory')
    return out


def json_safe(obj):
    """Return ``obj`` with numpy types turned into Python types and non-finite floats as ``None``.

    :param obj: nested dicts, lists, tuples, numpy arrays and scalars.
    """
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps(obj):
    """One JSON document of ``obj`` (see :func:`json_safe`), indented, strictly valid JSON."""
    return json.dumps(json_safe(obj), indent=2, allow_nan=False)


def write_json(path, obj):
    """Write ``obj`` as JSON to ``path`` and return the path."""
    path = Path(path)
    path.write_text(dumps(obj) + '\n')
    return path


def fmt(value, spec='.4g'):
    """Format a number for a table; ``None`` and non-finite values print as ``-``.

    :param value: number or ``None``.
    :param spec: format spec, e.g. ``'.4f'``.
    """
    if value is None:
        return '-'
    if isinstance(value, str):
        return value
    value = float(value)
    if not math.isfinite(value):
        return '-'
    return format(value, spec)


def markdown_table(headers, rows, align=None):
    """A GitHub-flavoured markdown table.

    :param headers: column titles.
    :param rows: rows of cells (already formatted strings, or anything ``str()`` accepts); a
        ``|`` in a cell is escaped.
    :param align: per column ``'l'``, ``'r'`` or ``'c'``; default: first column left, others
        right.
    """
    ncol = len(headers)
    if align is None:
        align = 'l' + 'r' * (ncol - 1)
    rule = {'l': ':---', 'r': '---:', 'c': ':---:'}
    def cell(value):
        return str(value).replace('|', '\\|')

    lines = ['| ' + ' | '.join(cell(h) for h in headers) + ' |',
             '|' + '|'.join(rule[a] for a in align) + '|']
    for row in rows:
        lines.append('| ' + ' | '.join(cell(c) for c in row) + ' |')
    return '\n'.join(lines)


def new_figure(figsize=(10.0, 8.0)):
    """A matplotlib :class:`~matplotlib.figure.Figure` on the Agg canvas (no display, no pyplot).

    :param figsize: inches (width, height).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path, dpi=120):
    """Save ``fig`` as PNG to ``path`` and return the path."""
    path = Path(path)
    fig.savefig(path, dpi=dpi, format='png')
    return path


def style_leg_axis(ax, leg, ylabel):
    """Title, grid and labels of one panel of a 3 x 2 grid of legs A..F (left column: y label;
    bottom row: time label).
    """
    ax.set_title(f'leg {LEG_NAMES[leg]}', fontsize=10)
    ax.grid(True, alpha=0.3)
    if leg % 2 == 0:
        ax.set_ylabel(ylabel)
    if leg >= 4:
        ax.set_xlabel('time [s]')


PHASES = ('wrapped', 'unwrapped')


def bode_panels(fig, f, measured, coherence, curves, band, ylabel, coherence_min, *,
                phase='wrapped', phase_top_deg=30.0, db=True, scale=1.0, lw=1.4, fmax=300.0):
    """Magnitude, phase and coherence panels of a measured frequency response and model curves.

    Three panels on ``fig`` with a shared log frequency axis: the measurement (grey dots) and the
    curves (lines) in magnitude and phase, then the coherence with the ``coherence_min`` line;
    the analysis ``band`` shaded. Only bins with ``f > 0`` and a finite measurement are drawn.

    :param fig: :class:`~matplotlib.figure.Figure` (see :func:`new_figure`).
    :param f: frequencies (F,) [Hz], increasing.
    :param measured: measured response (F,) complex (e.g. an H1 estimate).
    :param coherence: its coherence (F,) [-].
    :param curves: ``[(label, h (F,) complex, matplotlib style), ...]``.
    :param band: ``(f_lo, f_hi)`` [Hz] of the analysis.
    :param ylabel: magnitude axis label.
    :param coherence_min: the coherence threshold drawn [-].
    :param phase: ``'wrapped'``: every phase wrapped into ``[phase_top_deg - 360,
        phase_top_deg)`` deg, the axis that window; ``'unwrapped'``: unwrapped along ``f``, each
        curve shifted by whole turns onto the measurement's branch at the first bin, the axis the
        span of the curves as drawn, widened to multiples of 60 deg plus 60 deg each side.
    :param phase_top_deg: top of the wrapped phase window [deg].
    :param db: magnitude as ``20 log10(scale |H|)`` [dB] on a linear axis, else ``scale |H|`` on a
        log axis.
    :param scale: magnitude factor (unit conversion, e.g. 1e-6 for Pa -> MPa).
    :param lw: line width of the curves [pt].
    :param fmax: right end of the frequency axis [Hz] (at most ``f[-1]``).
    :returns: the three axes (magnitude, phase, coherence).
    """
    if phase not in PHASES:
        raise ValueError(f'phase must be one of {PHASES}, got {phase!r}')
    axes = fig.subplots(3, 1, sharex=True)
    sel = (f > 0) & np.isfinite(measured)
    fm = f[sel]

    def magnitude(ax, h, *args, **kwargs):
        mag = scale * np.abs(h)
        if db:
            ax.semilogx(fm, 20 * np.log10(mag), *args, **kwargs)
        else:
            ax.loglog(fm, mag, *args, **kwargs)

    def wrapped(h):
        return (np.degrees(np.angle(h)) - phase_top_deg) % 360.0 - (360.0 - phase_top_deg)

    drawn = []                          # the curves' phases as drawn [deg]
    magnitude(axes[0], measured[sel], '.', ms=2, color='0.4', label='measured (H1)')
    if phase == 'wrapped':
        axes[1].semilogx(fm, wrapped(measured[sel]), '.', ms=2, color='0.4')
    else:
        ref = np.unwrap(np.angle(measured[sel]))
        axes[1].semilogx(fm, np.degrees(ref), '.', ms=2, color='0.4')
    for label, h, style in curves:
        hh = h[sel]
        magnitude(axes[0], hh, style, lw=lw, label=label)
        if phase == 'wrapped':
            ph = wrapped(hh)
        else:
            ph = np.unwrap(np.angle(hh))
            # same branch as the measurement at the first bin
            ph = np.degrees(ph + 2.0 * np.pi * np.round((ref[0] - ph[0]) / (2.0 * np.pi)))
        axes[1].semilogx(fm, ph, style, lw=lw)
        drawn.append(ph)
    if phase == 'wrapped':
        axes[1].set_ylim(phase_top_deg - 360.0, phase_top_deg)
        axes[1].set_yticks(np.arange(phase_top_deg - 330.0, phase_top_deg + 1.0, 60.0))
    elif curves:    # the phase axis spans the model curves (noise beyond the band is off it)
        lo = min(ph.min() for ph in drawn)
        hi = max(ph.max() for ph in drawn)
        axes[1].set_ylim(60.0 * math.floor(lo / 60.0) - 60.0, 60.0 * math.ceil(hi / 60.0) + 60.0)
    coh = np.where(sel, coherence, np.nan)[f > 0]
    axes[2].semilogx(f[f > 0], coh, color='0.2', lw=1.0)
    axes[2].axhline(coherence_min, color='r', lw=0.6, ls=':')
    for ax in axes:
        ax.axvspan(*band, color='0.93', zorder=0)
        ax.grid(True, which='both', lw=0.3)
    axes[0].set_ylabel(ylabel)
    axes[1].set_ylabel('phase [deg]')
    axes[2].set_ylabel('coherence')
    axes[2].set_ylim(0.0, 1.05)
    axes[2].set_xlabel('frequency [Hz]')
    axes[2].set_xlim(0.5, min(fmax, float(f[-1])))
    axes[0].legend(loc='lower left', fontsize=8)
    return axes
