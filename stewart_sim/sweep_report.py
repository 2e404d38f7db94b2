# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The plots and the report of a sweep's results table (:mod:`stewart_sim.sweep`).

:func:`write_report` reads ``results.csv`` (the last row of each run) and writes
``report.md``, ``summary.json`` and the figures:

* ``sweep_metrics.png``: every measured metric against every swept field (one panel each; with
  two grid fields, one curve per value of the second; random draws as points), unstable runs
  (``stable`` false) drawn as red crosses;
* ``sweep_map_<metric>.png`` with two grid fields: the metric as a colour map over both, the
  unstable cells hatched.
"""

import math
from pathlib import Path

import numpy as np

from stewart_sim import report
from stewart_sim.sweep import FILES, PROBE_COLUMNS, read_results

REPORT_FILES = {'report': 'report.md', 'summary': 'summary.json',
                'metrics_plot': 'sweep_metrics.png'}
#: Metrics plotted, with their display scale and unit.
METRICS = {
    'decay_rate_per_s': (1.0, '1/s', 'envelope decay rate (< 0: stable)'),
    'kv_limit_per_s': (1.0, '1/s', 'largest stable K_v'),
    'x_error_amplitude_m': (1e3, 'mm', 'x error amplitude (x-sine)'),
    'x_error_rms_m': (1e3, 'mm', 'x error RMS (x-sine)'),
    'static_offset_m': (1e3, 'mm', 'static offset, mean l_d - l (x-sine)'),
    'peak_spool_fraction': (1.0, '-', 'peak spool opening / X_max (x-sine)'),
    'beta_estimate_ratio': (1.0, '-', 'final bulk-modulus estimate / true'),
}


def swept_fields(spec):
    """The fields that vary: the grid's (in order), then the random draws'."""
    names = [n for n, v in spec['grid'].items() if len(v) > 1]
    if spec['random']:
        names += list(spec['random']['fields'])
    return names


def _present(df, spec):
    cols = [c for p in spec['probes'] for c in PROBE_COLUMNS[p]]
    return [c for c in cols if c in METRICS and c in df and df[c].notna().any()]


def _numeric(series):
    import pandas as pd
    return pd.to_numeric(series, errors='coerce')


def _unstable(df):
    if 'stable' not in df:
        return np.zeros(len(df), dtype=bool)
    return df['stable'].astype(str).str.lower().eq('false').to_numpy()


def plot_metrics(df, spec, path):
    """Every metric against every swept field (see the module docstring); returns the path or
    ``None`` when nothing varies.
    """
    fields = [f for f in swept_fields(spec) if _numeric(df[f]).notna().any()]
    metrics = _present(df, spec)
    if not fields or not metrics:
        return None
    ok = df['status'].eq('ok').to_numpy()
    unstable = _unstable(df)
    grid = [f for f in spec['grid'] if len(spec['grid'][f]) > 1]
    nr, nc = len(metrics), len(fields)
    fig = report.new_figure((4.6 * nc + 1.0, 2.9 * nr + 0.8))
    for i, m in enumerate(metrics):
        scale, unit, label = METRICS[m]
        y = _numeric(df[m]).to_numpy() * scale
        for j, f in enumerate(fields):
            ax = fig.add_subplot(nr, nc, i * nc + j + 1)
            x = _numeric(df[f]).to_numpy()
            others = [g for g in grid if g != f]
            if f in grid and len(others) == 1 and spec['random'] is None:
                g = others[0]
                for k, gv in enumerate(spec['grid'][g]):
                    sel = ok & (df[g].astype(str) == str(gv)).to_numpy()
                    if sel.any():
                        order = np.argsort(x[sel])
                        ax.plot(x[sel][order], y[sel][order], 'o-', ms=3, lw=1.0,
                                color=f'C{k % 10}', label=f'{g} = {gv:g}' if isinstance(
                                    gv, float) else f'{g} = {gv}')
                ax.legend(fontsize=6)
            elif f in grid and not others and spec['random'] is None:
                order = np.argsort(x[ok])
                ax.plot(x[ok][order], y[ok][order], 'o-', ms=3, lw=1.0, color='C0')
            else:
                ax.plot(x[ok], y[ok], '.', ms=4, color='C0', alpha=0.7)
            bad = ok & unstable
            if bad.any():
                ax.plot(x[bad], y[bad], 'x', color='tab:red', ms=6, label='unstable')
            if m == 'decay_rate_per_s':
                ax.axhline(0.0, color='k', lw=0.6, ls=':')
            ax.grid(True, alpha=0.3)
            if i == nr - 1:
                ax.set_xlabel(f)
            if j == 0:
                ax.set_ylabel(f'{label}\n[{unit}]', fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle(f'sweep {spec["name"]}: {int(ok.sum())} runs '
                 f'({int((ok & unstable).sum())} unstable, red x)', fontsize=10)
    fig.tight_layout()
    report.save_figure(fig, path)
    return path


def plot_maps(df, spec, out):
    """With two grid fields, one colour map per metric; returns the paths."""
    grid = [f for f in spec['grid'] if len(spec['grid'][f]) > 1]
    if len(grid) != 2 or spec['random'] is not None:
        return []
    fx, fy = grid
    xs, ys = spec['grid'][fx], spec['grid'][fy]
    if not all(isinstance(v, float) for v in xs + ys):
        return []
    from matplotlib.patches import Rectangle
    paths = []
    unstable = _unstable(df)
    for m in _present(df, spec):
        scale, unit, label = METRICS[m]
        z = np.full((len(ys), len(xs)), np.nan)
        hatch = np.zeros_like(z, dtype=bool)
        for r, (_, row) in enumerate(df.iterrows()):
            if row['status'] != 'ok':
                continue
            i = ys.index(float(row[fy]))
            j = xs.index(float(row[fx]))
            z[i, j] = float(row[m]) * scale if row[m] == row[m] else np.nan
            hatch[i, j] = unstable[r]
        fig = report.new_figure((7.5, 5.5))
        ax = fig.add_subplot(1, 1, 1)
        mesh = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(z), shading='flat',
                             cmap='viridis')
        fig.colorbar(mesh, ax=ax, label=f'{label} [{unit}]')
        ex, ey = _edges(xs), _edges(ys)
        for i in range(len(ys)):
            for j in range(len(xs)):
                if math.isfinite(z[i, j]):
                    ax.text(xs[j], ys[i], f'{z[i, j]:.3g}' + ('\nunstable' if hatch[i, j] else ''),
                            ha='center', va='center', fontsize=8, color='w',
                            bbox=dict(facecolor='k', alpha=0.35, lw=0, pad=1.5))
                if hatch[i, j]:
                    ax.add_patch(Rectangle((ex[j], ey[i]), ex[j + 1] - ex[j], ey[i + 1] - ey[i],
                                           fill=False, edgecolor='tab:red', lw=2.5))
        ax.set_xlabel(fx)
        ax.set_ylabel(fy)
        ax.set_title(f'{spec["name"]}: {label} (red frame: unstable)', fontsize=9)
        fig.tight_layout()
        p = Path(out) / f'sweep_map_{m}.png'
        report.save_figure(fig, p)
        paths.append(p)
    return paths


def _edges(values):
    v = np.asarray(values, dtype=np.float64)
    if v.size == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def summarise(df, spec):
    """Counts and, per metric, min / median / max over the ``ok`` runs (JSON-ready)."""
    ok = df['status'].eq('ok')
    out = {'name': spec['name'], 'runs': int(len(df)), 'ok': int(ok.sum()),
           'errors': int(df['status'].eq('error').sum()),
           'failed': int(df['status'].eq('failed').sum()),
           'unstable': int((ok.to_numpy() & _unstable(df)).sum()), 'metrics': {}}
    for m in _present(df, spec):
        v = _numeric(df.loc[ok, m]).dropna()
        if len(v):
            out['metrics'][m] = {'min': float(v.min()), 'median': float(v.median()),
                                 'max': float(v.max())}
    return out


def write_report(out_dir, spec, progress=None):
    """Plots, ``report.md`` and ``summary.json`` of a sweep directory; returns the summary."""
    out = Path(out_dir)
    df = read_results(out / FILES['results'])
    summary = summarise(df, spec)
    figs = []
    p = plot_metrics(df, spec, out / REPORT_FILES['metrics_plot'])
    if p is not None:
        figs.append(p)
    figs += plot_maps(df, spec, out)
    summary['files'] = {'results': FILES['results'], 'report': REPORT_FILES['report'],
                        'figures': [Path(f).name for f in figs]}
    lines = [f'# Sweep {spec["name"]}', '']
    if spec['description']:
        lines += [spec['description'], '']
    lines += [f'{summary["runs"]} runs: {summary["ok"]} ok, {summary["unstable"]} of them '
              f'unstable, {summary["errors"]} errors, {summary["failed"]} failed '
              f'(worker died). Probes: {", ".join(spec["probes"])}. The table: '
              f'[{FILES["results"]}]({FILES["results"]}) (`pandas.read_csv`; the last row of '
              'each run_id counts).', '']
    if spec['fixed']:
        lines += ['Fixed: ' + ', '.join(f'`{k}` = {v}' for k, v in spec['fixed'].items()), '']
    lines += ['Swept: ' + ', '.join(f'`{k}` ({len(v)} values)' for k, v in spec['grid'].items())
              + (f'; {spec["random"]["n"]} random draws of '
                 + ', '.join(f'`{k}` ({d[0]} {d[1]})' for k, d in
                             spec['random']['fields'].items()) if spec['random'] else ''), '']
    if summary['metrics']:
        rows = [[m, METRICS[m][1], report.fmt(v['min'] * METRICS[m][0]),
                 report.fmt(v['median'] * METRICS[m][0]), report.fmt(v['max'] * METRICS[m][0])]
                for m, v in summary['metrics'].items()]
        lines += [report.markdown_table(['metric', 'unit', 'min', 'median', 'max'], rows), '']
    for f in figs:
        lines += [f'![{Path(f).stem}]({Path(f).name})', '']
    bad = df[df['status'] != 'ok']
    if len(bad):
        lines += ['## Runs that did not complete', '']
        lines.append(report.markdown_table(
            ['run', 'status', 'message'],
            [[str(r.run_id), r.status, str(r.message)] for r in bad.itertuples()][:50]))
        lines.append('')
    (out / REPORT_FILES['report']).write_text('\n'.join(lines).rstrip() + '\n')
    report.write_json(out / REPORT_FILES['summary'], summary)
    return report.json_safe(summary)
