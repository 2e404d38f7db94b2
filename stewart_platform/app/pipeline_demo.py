# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The ROS part of the main job: the pipeline run, recorded as a bag, analysed from the bag.

:func:`run_pipeline` starts the four nodes as separate processes (:mod:`.bringup`, lockstep,
the default preset, the paper's 1 Hz, 0.05 m x-sine) with the recorder (``stewart bag record``)
beside them, then analyses the bag it wrote (:func:`stewart_platform.app.bag.analyze.analyze`).
Everything the report says about the run is read back from the bag, so the demo is also an
end-to-end check of recording and analysis.

Files, under ``DIR``: ``run_bag/`` (the rosbag2 bag, mcap), ``analysis/`` (``report.md``, PNGs,
``summary.json`` of :func:`~stewart_platform.app.bag.analyze.analyze`), ``nodes/`` (each node's
log).
"""

import math

from stewart_platform.preset import config_dir

#: Sim time of the demo run [s]: five periods of the 1 Hz sine.
DURATION_S = 5.0
#: The demo's subdirectory for the pipeline (``stewart demo --out DIR``: ``DIR/pipeline``).
SUBDIR = 'pipeline'
BAG_DIR = 'run_bag'
ANALYSIS_DIR = 'analysis'
LOG_DIR = 'nodes'
ANIMATION = 'platform.gif'


def run_pipeline(platform, out_dir, preset_file=None, duration_s=DURATION_S):
    """Run, record and analyse the pipeline; returns a summary dict (SI units).

    :param platform: the preset (:class:`~stewart_platform.preset.Platform`).
    :param out_dir: directory for ``run_bag/``, ``analysis/`` and ``nodes/`` (replaced).
    :param preset_file: the preset YAML the nodes load (default: the shipped file of
        ``platform.name``).
    :param duration_s: sim time [s].
    :raises stewart_platform.app.bringup.NodeFailedError: a node failed to start or died.
    """
    from stewart_platform.app import bringup
    from stewart_platform.app.bag.analyze import analyze
    from stewart_sim.report import prepare_out_dir
    out = prepare_out_dir(out_dir)
    if preset_file is None:
        preset_file = config_dir() / f'{platform.name}.yaml'
    bag = out / BAG_DIR
    cfg = bringup.RunConfig(preset_file=str(preset_file), mode='lockstep',
                            duration_s=duration_s, log_dir=str(out / LOG_DIR),
                            record=str(bag), record_force=True, sync=True)
    result = bringup.run(cfg, platform)
    figures = result.figures()
    analysis = analyze(bag, out / ANALYSIS_DIR, platform, force=True)
    analysis.pop('out', None)
    from stewart_platform.app.bag.animate import animate
    movie = animate(bag, out / ANIMATION, platform, fps=10)
    run = {'run': figures, 'analysis': analysis, 'bag': f'{BAG_DIR}/',
           'analysis_report': f'{ANALYSIS_DIR}/report.md', 'duration_s': duration_s,
           'offline': compare_offline(cfg, platform, bag),
           'animation': {'file': ANIMATION, 'frames': movie['frames']}}
    run['text'] = _text(run)
    return run


def compare_offline(cfg, platform, bag_path):
    """The bag's ``leg_state`` against :func:`stewart_sim.closed_loop.run_closed_loop` of the
    same setpoints (``cfg.sync``: lockstep makes them the same computation).

    :returns: dict: ``samples`` compared, ``max_abs_length_diff_m``, ``bit_identical``.
    """
    import numpy as np

    from stewart_control.laws import make_law
    from stewart_platform.app import bringup
    from stewart_platform.app.bag import bagio
    from stewart_sim.closed_loop import run_closed_loop
    from stewart_sim.plant import Plant
    with bagio.open_bag(bag_path) as bag:
        _, datas = bag.raw(bag.resolve('leg_state', cfg.namespace))
    recorded, _ = bagio.float64_arrays(datas, (6, 3), 'leg_state')
    setpoints = bringup.reference_setpoints(cfg, platform, len(recorded))
    ref = run_closed_loop(Plant(platform), make_law('pressure_feedback', platform), setpoints)
    return {'samples': int(len(recorded)),
            'max_abs_length_diff_m': float(np.max(np.abs(recorded[:, :, 0] - ref.length))),
            'bit_identical': bool(np.array_equal(recorded, ref.leg_state))}


def _mm(v):
    return f'{1e3 * v:.3f}' if v is not None and math.isfinite(v) else '-'


def _text(run):
    fig, a = run['run'], run['analysis']
    from stewart_platform.app.bringup import format_figures
    lines = format_figures(fig, 'lockstep')      # stewart run's own text
    off = run['offline']
    lines.append(f'the recorded leg_state against the offline closed loop: max |l - l_offline| = '
                 f'{off["max_abs_length_diff_m"]:.3g} m over {off["samples"]} samples'
                 f'{" (bit for bit)" if off["bit_identical"] else ""}')
    x = a['cartesian'].get('vs_pose_command', {})
    if x.get('samples'):
        lines.append(f'from the bag ({a["samples"]} leg_state samples): FK x error RMS '
                     f'{_mm(x["rms"][0])} mm, peak {_mm(x["peak"][0])} mm')
    return lines


def report_section(run, prefix):
    """Markdown lines of the demo report's pipeline section.

    :param run: :func:`run_pipeline`'s result.
    :param prefix: the pipeline directory relative to the report (e.g. ``'pipeline/'``).
    """
    from stewart_platform.conventions import AXES, LEG_NAMES
    fig, a = run['run'], run['analysis']
    counts = a['counts']
    lines = ['## The ROS 2 pipeline, recorded and analysed', '',
             f'The four nodes (`trajectory_node`, `kinematics_node`, `controller_node`, '
             f'`plant_node`) ran as separate processes over DDS on loopback, in lockstep with '
             f'`--sync`, with '
             f'the paper\'s 1 Hz, 0.05 m sine along x for {run["duration_s"]:g} s of sim time, '
             f'and `stewart bag record` beside them wrote the rosbag2 bag '
             f'[`{prefix}{run["bag"]}`]({prefix}{run["bag"]}) (mcap). Everything below except '
             f'the first line was read back from the bag by `stewart bag analyze` '
             f'([its report]({prefix}{run["analysis_report"]})).', '',
             f'- Run: {fig["samples"]} samples in {fig["wall_s"]:.2f} s of wall time, '
             f'{1e3 * fig["wall_per_sample_s"]:.3f} ms per sample (real-time factor '
             f'{fig["realtime_factor"]:.2f}); largest valve command |u| = '
             f'{fig["command_abs_max"]:.3f}.',
             '- Recorded messages: ' + ', '.join(f'`{k}` {v}' for k, v in counts.items()) + '.',
             f'- The recorded `leg_state` against the offline closed loop '
             f'(`stewart_sim.closed_loop.run_closed_loop`, the same setpoints): max |l - '
             f'l_offline| = {run["offline"]["max_abs_length_diff_m"]:.3g} m over '
             f'{run["offline"]["samples"]} samples'
             f'{", bit for bit" if run["offline"]["bit_identical"] else ""} (`--sync`: '
             'trajectory at the plant rate, the controller waits for each setpoint).',
             f'- From the bag: {a["coverage_line"]}.', '']
    rows = _rms_peak_rows(a['legs'], (('vs_setpoint', 'setpoint received - measured'),
                                      ('vs_pose_command_ik', 'IK(pose_command) - measured')))
    if rows:
        lines += ['Leg tracking [mm]:', '', _table(['', ''] + list(LEG_NAMES), rows), '']
    rows = _rms_peak_rows(a['cartesian'], (
        ('vs_pose_command', 'FK(measured lengths) - pose_command'),
        ('vs_platform_pose', 'FK(measured lengths) - platform_pose (truth)')))
    if rows:
        lines += ['Cartesian tracking (forward kinematics of the recorded leg lengths) [mm, '
                  'mrad]:', '', _table(['', ''] + list(AXES), rows), '']
    p = a['pressures']
    lines.append(f'Blind-end pressures {min(p["min_pa"]) * 1e-6:.3f} .. '
                 f'{max(p["max_pa"]) * 1e-6:.3f} MPa (tank {p["tank_pa"] * 1e-6:.3g}, supply '
                 f'{p["supply_pa"] * 1e-6:.3g} MPa).')
    if 'spool' in a:
        sp = a['spool']
        lines.append(f'Spool commands: max |u| {max(sp["max_abs"]):.3f}, saturated in '
                     f'{100.0 * sp["saturated_fraction_any_leg"]:.3g} % of the samples.')
    if 'diagnostics' in a:
        d = a['diagnostics']
        lines.append(f'Diagnostics: {d["messages"]} messages, {d["events_total"]} WARN/ERROR '
                     'events.')
    lines += ['', f'The platform as it moved (`stewart bag animate`, {run["animation"]["frames"]} '
              'frames of the recorded `platform_pose` and `leg_state`; legs coloured by stroke '
              'use):', '', f'![the platform moving]({prefix}{run["animation"]["file"]})', '']
    for key in ('legs_plot', 'cartesian_plot', 'pressure_plot', 'spool_plot'):
        name = a.get('files', {}).get(key)
        if name:
            lines += [f'![{key}]({prefix}{ANALYSIS_DIR}/{name})', '']
    return lines


def _rms_peak_rows(stats, comparisons):
    """Table rows (an RMS and a peak row [mm, mrad] per comparison) of analysis ``stats`` for
    ``comparisons`` = ``((key, label), ...)``; comparisons without samples are left out.
    """
    rows = []
    for key, what in comparisons:
        v = stats.get(key)
        if v and v.get('samples'):
            rows.append([what, 'RMS'] + [_mm(r) for r in v['rms']])
            rows.append(['', 'peak'] + [_mm(r) for r in v['peak']])
    return rows


def _table(header, rows):
    from stewart_sim.report import markdown_table
    return markdown_table(header, rows, align='ll' + 'r' * (len(header) - 2))
