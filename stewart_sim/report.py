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


def finish_bode_axes(axes, f, coherence, band, ylabel, coherence_min, fmax=300.0):
    """Coherence panel, analysis band, grids and labels of a magnitude / phase / coherence
    figure (``axes``: the three panels, shared frequency axis [Hz]).
    """
    sel = f > 0
    axes[2].semilogx(f[sel], coherence[sel], color='0.2', lw=1.0)
    axes[2].axhline(coherence_min, color='r', lw=0.6, ls=':')
    for ax in axes:
        ax.axvspan(*band, color='0.93', zorder=0)
        ax.grid(True, which='both', lw=0.3)
    axes[0].set_ylabel(ylabel)
    axes[1].set_ylabel('phase [deg]')
    axes[2].set_ylabel('coherence')
    axes[2].set_ylim(0.0, 1.05)
    axes[2].set_xlabel('frequency [Hz]')
    axes[2].set_xlim(0.5, fmax)
    axes[0].legend(loc='lower left', fontsize=8)
