# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The demo report (``stewart demo --out DIR``, ``make demo``).

Writes into ``DIR``:

* ``report.md``: the paper's claims against the measured numbers (a table with links to the
  figures), the ROS pipeline run recorded as a bag and analysed from it (when given), the
  preset's home pose, home leg lengths and cond(J), the static leg forces, the
  single-axis workspace extents, and every registered experiment's section with its plots;
* ``summary.json``: the same numbers (keys ``preset``, ``source``, ``home``,
  ``static_home_force_n``, ``workspace``, ``claims``, ``experiments``, ``files``), SI units,
  angles in rad;
* one directory per experiment with its own files (``leg_dynamics/``, ``identify/``, ...).

``stewart experiment all --out DIR`` writes the same report.

Files of the same names that an earlier run wrote are replaced (the manifest
:data:`stewart_sim.report.MANIFEST` lists them); a file of such a name that stewart did not write
is never replaced (the run is refused before it starts), and nothing else in ``DIR`` is touched.
"""

import math
from pathlib import Path

import numpy as np

from stewart_platform.app.summaries import ik_summary, workspace_summary
from stewart_platform.conventions import LEG_NAMES
from stewart_platform.dynamics import static_leg_forces
from stewart_sim import report
from stewart_sim.experiments.claims import claims_table
from stewart_sim.experiments.claims import markdown as claims_markdown
from stewart_sim.experiments.registry import EXPERIMENTS

FILES = {'report': 'report.md', 'summary': 'summary.json'}
#: Experiments included in the demo report, in order (None: every registered experiment).
DEMO_EXPERIMENTS = None


def _angle(rad):
    return f'{rad:.4f} rad ({math.degrees(rad):.2f} deg)'


def _home_section(platform, home):
    geo = platform.geometry
    pose = geo.home_pose
    lines = ['## Home pose', '',
             'Pose of the platform frame {p} in the base frame {b} (z up; the platform hangs '
             'below the base):', '']
    lines.append(report.markdown_table(
        ['x [m]', 'y [m]', 'z [m]', 'roll', 'pitch', 'yaw'],
        [[f'{pose[0]:.4f}', f'{pose[1]:.4f}', f'{pose[2]:.4f}', _angle(pose[3]),
          _angle(pose[4]), _angle(pose[5])]], align='rrrrrr'))
    lines += ['', '## Leg lengths at home', '']
    rows = [[leg, f'{home["lengths_m"][i]:.4f}', 'yes' if home['inside'][i] else 'NO']
            for i, leg in enumerate(LEG_NAMES)]
    lines.append(report.markdown_table(['leg', 'length [m]', 'inside the stroke'], rows,
                                       align='lrc'))
    lines += ['', f'Stroke [{geo.l_min:g}, {geo.l_max:g}] m; condition number of the Jacobian '
              f'(eq. 3) at home, 2-norm: **cond(J) = {home["jacobian_condition"]:.3f}**.', '']
    return lines


def _static_section(static):
    lines = ['## Static leg forces at home', '',
             'Forces along each leg holding the platform still [N] (positive extends the leg, '
             'tension is negative):', '']
    rows = [[leg, f'{static["none"][i]:.1f}', f'{static["paper"][i]:.1f}',
             f'{static["exact"][i]:.1f}'] for i, leg in enumerate(LEG_NAMES)]
    lines.append(report.markdown_table(
        ['leg', 'platform only (eq. 14)', 'with legs (eq. 13)', 'exact legs'], rows))
    return lines + ['']


def _extent_cell(axis, value):
    if axis < 3:
        return f'{value:+.4f} m'
    return f'{value:+.4f} rad ({math.degrees(value):+.1f} deg)'


def _limit_cell(row, key):
    name = row[f'{key}_leg']
    return f'{name} ({row[f"{key}_end"]})' if name else row[f'{key}_end']


def _workspace_section(geo, workspace):
    lines = ['## Workspace', '',
             'Offsets from home along one axis at a time (all other axes at home) that keep every '
             f'leg inside the stroke [{geo.l_min:g}, {geo.l_max:g}] m, and the leg (and the end '
             'of its stroke) that ends each range:', '']
    rows = [[row['axis'], _extent_cell(i, row['negative']), _limit_cell(row, 'negative'),
             _extent_cell(i, row['positive']), _limit_cell(row, 'positive')]
            for i, row in enumerate(workspace)]
    lines.append(report.markdown_table(
        ['axis', 'negative', 'limited by', 'positive', 'limited by'], rows, align='lrlrl'))
    return lines + ['']


def run_demo(platform, out_dir, args=None, *, source=None, pipeline=None):
    """Write the demo report and return its summary (as written to ``summary.json``).

    :param platform: :class:`stewart_platform.preset.Platform`.
    :param out_dir: output directory (created if needed).
    :param args: argparse namespace passed on to the experiments, or ``None`` (defaults).
    :param source: where the preset came from, for the report (e.g. ``'file my.yaml'``); default
        ``'shipped preset'``.
    :param pipeline: ``(summary, section lines)`` of the ROS pipeline run (made by
        :mod:`stewart_platform.app.pipeline_demo`, which needs rclpy), or ``None``: the report then
        holds the model only.
    :raises OSError: if the directory cannot be created or written.
    """
    out = report.prepare_out_dir(out_dir, files=FILES.values())
    geo = platform.geometry
    home = ik_summary(geo, geo.home_pose)
    static = {m: static_leg_forces(platform, legs=m) for m in ('none', 'paper', 'exact')}
    workspace = workspace_summary(geo)
    experiments = {}
    sections = []
    names = list(EXPERIMENTS) if DEMO_EXPERIMENTS is None else list(DEMO_EXPERIMENTS)
    for name in names:
        experiment = EXPERIMENTS[name]
        summary = experiment.run(platform, out / experiment.dir_name, args)
        experiments[name] = summary
        if experiment.report_section is not None:
            sections.append(experiment.report_section(summary, f'{experiment.dir_name}/'))
    source = source or 'shipped preset'
    lines = [f'# Hydraulic Stewart platform: demo report ({platform.name})', '',
             f'Preset **{platform.name}** ({source}); model of Li and Salcudean (1997). Units SI; '
             'poses are absolute in the base frame {b}; legs A..F. Generated by '
             '`stewart demo`.', '']
    claims = claims_table(experiments)
    lines += ["## The paper's claims, measured", '',
              'Each row is a number the experiments below measured, with its figure. "holds" '
              "compares it with the paper's claim (or the linear analysis of the project's "
              'docs/preset.md) as the experiment states; "-" marks a measurement beyond the '
              'paper.',
              '', claims_markdown(claims), '']
    if pipeline is not None:
        lines += pipeline[1]
    lines += _home_section(platform, home)
    lines += _static_section(static)
    lines += _workspace_section(geo, workspace)
    lines += sections
    summary = {
        'preset': platform.name,
        'source': source,
        'home': {'pose': np.asarray(geo.home_pose), 'lengths_m': home['lengths_m'],
                 'inside': home['inside'], 'stroke_m': home['stroke_m'],
                 'jacobian_condition': home['jacobian_condition'], 'condition_norm': '2-norm'},
        'static_home_force_n': static,
        'workspace': workspace,
        'claims': claims,
        'experiments': experiments,
        'pipeline': None if pipeline is None else pipeline[0],
        'files': dict(FILES, **{name: EXPERIMENTS[name].dir_name + '/' for name in names}),
    }
    report.write_text(Path(out) / FILES['report'], '\n'.join(lines).rstrip() + '\n')
    report.write_json(Path(out) / FILES['summary'], summary)
    return report.json_safe(summary)


def run_all(platform, out_dir, args=None):
    """Run every experiment with its defaults, each in ``out_dir/<name>/``.

    Writes ``out_dir/report.md`` (the paper's claims measured, then every experiment's section)
    and ``out_dir/summary.json``; returns the summaries as a dict name -> summary.
    """
    return run_demo(platform, out_dir, None)['experiments']
