# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Small helpers shared by the experiments: output directories, JSON, markdown tables, plots.

Nothing here knows about the platform; the experiments put their numbers in, these helpers only
format and write them. Output directories (:func:`prepare_out_dir`, used by every tool) carry a
manifest of the files the tool wrote (:data:`MANIFEST`): only those are ever replaced, nothing
else in an output directory is touched.
"""

import json
import math
from pathlib import Path

import numpy as np

from stewart_platform.conventions import LEG_NAMES

#: The manifest a tool writes into each output directory it creates or writes into: the names
#: of the files it wrote there. Only those files are ever replaced (with ``--force`` where a tool
#: has it), and a bag directory is removed only if it holds nothing else.
MANIFEST = '.stewart-output.json'


class OutputError(OSError):
    """An output path that may not be written; the message is one line naming it."""


def read_manifest(directory):
    """The manifest of ``directory`` (a dict), or ``None`` when it has none or it is not ours."""
    path = Path(directory) / MANIFEST
    try:
        if not path.is_file() or path.stat().st_size > 1 << 20:
            return None
        doc = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get('tool') != 'stewart' or \
            not isinstance(doc.get('files'), list) or \
            not all(isinstance(f, str) for f in doc['files']):
        return None
    return doc


def write_manifest(directory, doc):
    """Write the manifest ``doc`` (``{'tool': 'stewart', 'kind', 'files': [...], ...}``) of
    ``directory`` atomically.
    """
    path = Path(directory) / MANIFEST
    tmp = path.with_name(MANIFEST + '.tmp')
    tmp.write_text(json.dumps(doc, indent=1) + '\n')
    tmp.replace(path)


def owned_files(directory):
    """Names of the files the tool wrote into ``directory`` (from its manifest; empty if none)."""
    doc = read_manifest(directory)
    return set(doc['files']) if doc else set()


def check_out_path(path, error=OutputError, what='--out'):
    """Refuse output paths that can only be mistakes: empty, or the filesystem root.

    :returns: ``path`` as a :class:`Path`.
    """
    text = str(path)
    if not text.strip():
        raise error(f'{what} is empty: give a directory')
    out = Path(text)
    try:
        resolved = out.resolve()
    except (OSError, RuntimeError):
        raise error(f'{what} {text!r}: cannot resolve the path (a symbolic-link loop?)') \
            from None
    if resolved == Path(resolved.anchor):
        raise error(f'{what} {text!r} is the filesystem root: give a directory of its own')
    return out


def prepare_out_dir(path, force=False, *, files=(), kind='report', empty_or_force=False,
                    error=OutputError, what='--out', create=True, protect=()):
    """The one way every tool (experiments, demo, ``bag analyze``, ``bag identify``) gets its
    output directory; returns it as a :class:`Path`.

    The rules (``docs/cli.md``): ``path`` must not be empty or the filesystem root, nor an
    existing non-directory. A directory that does not exist is created, with the manifest
    :data:`MANIFEST`. In an existing directory the tool writes only files it may write: a file
    of the same name that it did not write itself (not in the manifest) is never replaced, and
    with ``empty_or_force`` (the bag tools) a directory that holds anything at all needs
    ``force``. Nothing but the tool's own files is ever replaced or deleted.

    :param files: names the tool will write (checked now, before any work); every write goes
        through :func:`claim` as well.
    :param kind: what the directory holds (``'report'``), recorded in the manifest.
    :param empty_or_force: a non-empty directory needs ``force``.
    :param error: exception class raised (a one-line message naming the path).
    :param create: create the directory (``False``: only check, before a long computation).
    :param protect: paths that must not be the output (e.g. the input bag).
    :raises error: the path may not be written.
    """
    out = check_out_path(path, error, what)
    for other in protect:
        try:
            if out.exists() and out.resolve() == Path(other).resolve():
                raise error(f'{what} {path} is the bag itself')
        except OSError:
            pass
    if out.is_symlink() and not out.exists():
        raise error(f'{what} {path} is a dangling symbolic link')
    if out.exists() and not out.is_dir():
        raise error(f'{what} {path} exists and is not a directory')
    ours = owned_files(out) if out.is_dir() else set()
    if out.is_dir():
        try:
            entries = [e.name for e in out.iterdir() if e.name != MANIFEST]
        except OSError as exc:
            raise error(f'{what} {path}: cannot list it: {exc.strerror or exc}') from None
        if entries and empty_or_force and not force:
            raise error(f'{what} {path} exists and is not empty (use --force to write over the '
                        'files stewart wrote there)')
        sums = (read_manifest(out) or {}).get('sha256') or {}
        for name in files:
            target = out / name
            if not (target.exists() or target.is_symlink()):
                continue
            if name not in ours:
                raise error(f'{what} {path}: {name} exists and was not written by stewart (no '
                            f'entry in {MANIFEST}); it is never replaced: move it or choose '
                            'another directory')
            if target.is_symlink() or target.is_dir() or \
                    (name in sums and _digest(target) != sums[name]):
                raise error(f'{what} {path}: {name} was changed since stewart wrote it; it is '
                            'never replaced: move it or choose another directory')
    if not create:
        return out
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise error(f'cannot create {what} {path}: {exc.strerror or exc}') from None
    if not out.is_dir():
        raise error(f'{what} {path} is not a directory')
    doc = read_manifest(out)
    if doc is None:
        doc = {'tool': 'stewart', 'kind': kind, 'files': []}
        try:
            write_manifest(out, doc)
        except OSError as exc:
            raise error(f'cannot write into {what} {path}: {exc.strerror or exc}') from None
    return out


def ensure_out_dir(path):
    """:func:`prepare_out_dir` with the defaults (create, write only the tool's own files)."""
    return prepare_out_dir(path)


def _digest(path):
    import hashlib
    h = hashlib.sha256()
    with open(path, 'rb') as fh:
        for block in iter(lambda: fh.read(1 << 20), b''):
            h.update(block)
    return h.hexdigest()


def claim(path, error=OutputError):
    """Record ``path`` in its directory's manifest before it is written; refuse a file of that
    name that the tool did not write, one that was changed since it wrote it (its SHA-256 is
    in the manifest), or a directory there. Returns ``path`` as a :class:`Path`.
    """
    path = Path(path)
    directory = path.parent
    doc = read_manifest(directory) or {'tool': 'stewart', 'kind': 'report', 'files': []}
    name = path.name
    if path.is_dir() and not path.is_symlink():
        raise error(f'{path} is a directory; a file of that name cannot be written')
    if name not in doc['files']:
        if path.exists() or path.is_symlink():
            raise error(f'{path} exists and was not written by stewart (no entry in '
                        f'{MANIFEST}); it is never replaced')
        doc['files'].append(name)
        write_manifest(directory, doc)
    elif path.exists() or path.is_symlink():
        known = (doc.get('sha256') or {}).get(name)
        if path.is_symlink() or (known is not None and _digest(path) != known):
            raise error(f'{path} was changed since stewart wrote it; it is never replaced: '
                        'move it or choose another directory')
    return path


def _written(path):
    """Record the SHA-256 of a file just written (see :func:`claim`)."""
    path = Path(path)
    doc = read_manifest(path.parent)
    if doc is None:
        return
    doc.setdefault('sha256', {})[path.name] = _digest(path)
    write_manifest(path.parent, doc)


def write_text(path, text):
    """Write ``text`` to ``path`` (claimed: see :func:`claim`) and return the path."""
    path = claim(path)
    path.write_text(text)
    _written(path)
    return path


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
    """Write ``obj`` as JSON to ``path`` (claimed: see :func:`claim`) and return the path."""
    return write_text(path, dumps(obj) + '\n')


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
    """Save ``fig`` as PNG to ``path`` (claimed: see :func:`claim`) and return the path."""
    path = claim(path)
    fig.savefig(path, dpi=dpi, format='png')
    _written(path)
    return path


#: A series of more samples is drawn as its envelope (:func:`envelope`).
PLOT_POINTS = 6000
#: Blocks of an envelope.
ENVELOPE_BLOCKS = 300


def envelope(t, y, blocks=ENVELOPE_BLOCKS):
    """``(t_mid, lo, hi, k)``: the minimum and maximum of ``y`` over ``blocks`` blocks of ``k``
    consecutive samples each, at the blocks' middle times. All-NaN blocks stay NaN (gaps).

    :param t: times (N,).
    :param y: values (N,).
    """
    t, y = np.asarray(t, dtype=np.float64), np.asarray(y, dtype=np.float64)
    k = max(1, int(math.ceil(y.shape[0] / blocks)))
    m = y.shape[0] // k * k
    yb = y[:m].reshape(-1, k)
    ok = np.isfinite(yb)
    lo = np.where(ok, yb, np.inf).min(axis=1)
    hi = np.where(ok, yb, -np.inf).max(axis=1)
    none = ~ok.any(axis=1)
    lo[none] = hi[none] = np.nan
    return t[:m].reshape(-1, k).mean(axis=1), lo, hi, k


def plot_series(ax, t, y, color, label=None, lw=1.0, ls='-', max_points=PLOT_POINTS):
    """Draw one series: a line when it has at most ``max_points`` samples; else its envelope
    (:func:`envelope`: the block minimum and maximum as two lines of its colour, lightly filled
    between), so that a 10-minute run is a legible band and not 600 periods drawn on top of
    each other. Returns the block size (1: drawn as it is).
    """
    t, y = np.asarray(t), np.asarray(y)
    if y.shape[0] <= max_points:
        ax.plot(t, y, color=color, lw=lw, ls=ls, label=label)
        return 1
    tm, lo, hi, k = envelope(t, y)
    ax.fill_between(tm, lo, hi, color=color, alpha=0.15, lw=0.0)
    ax.plot(tm, hi, color=color, lw=lw, ls=ls, label=label)
    ax.plot(tm, lo, color=color, lw=lw, ls=ls)
    return k


def mark_if_zero(ax, values, floor, unit):
    """A panel whose values are all within ``floor`` of zero (e.g. 1e-13 of rounding) shows
    them on a ``+/- floor`` axis with a note, instead of blowing the noise up as data.

    :returns: whether it did.
    """
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        ax.text(0.5, 0.5, 'no data', transform=ax.transAxes, ha='center', va='center',
                fontsize=8, color='0.3')
        return True
    if np.max(np.abs(v)) >= floor:
        return False
    ax.set_ylim(-floor, floor)
    ax.text(0.5, 0.85, f'|values| < {floor:g} {unit}: zero to rounding '
            f'(max {np.max(np.abs(v)):.1g})', transform=ax.transAxes, ha='center',
            va='center', fontsize=7.5, color='0.25',
            bbox=dict(boxstyle='round', fc='white', ec='0.7', lw=0.5))
    return True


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
