# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Motion cueing end to end: vehicle motion in, platform motion out, what the rider feels.

The built-in manoeuvres (:func:`stewart_control.vehicle_motion.maneuver`, default ``demo``: a
lane change, braking, a road bump and rumble, 20 s) go through the cueing engine
(:class:`stewart_control.cueing.CueingEngine`, classical and MPC washout, 100 Hz), the
kinematics node's playout at the control rate (:class:`stewart_control.setpoint.PosePlayout`,
cubic; the inverse kinematics; the rate limiter: what ``kinematics_node`` computes), and the
closed loop of the pressure-feedback law on the nonlinear plant
(:func:`stewart_sim.closed_loop.run_closed_loop`). The platform's poses (the plant's state, as
``platform_pose`` publishes them) are compared with the vehicle through the vestibular model
(:mod:`stewart_sim.perception`): perceived specific-force and angular-velocity errors, false
cues above threshold, workspace use.

Files: ``perceived.png``, ``workspace.png``, ``summary.json``.
"""

import math

import numpy as np

from stewart_control import cueing as cue
from stewart_control import vehicle_motion
from stewart_control.laws import make_law
from stewart_control.setpoint import PosePlayout, RateLimiter
from stewart_platform.kinematics import leg_lengths
from stewart_sim import perception, report
from stewart_sim.closed_loop import run_closed_loop
from stewart_sim.plant import Plant, pose_of_state

NAME = 'cueing'
HELP = ('motion cueing end to end: the built-in manoeuvres through classical and MPC washout, '
        'the kinematics playout and the closed loop; perceived motion against the vehicle')
FILES = {'perceived': 'perceived.png', 'workspace': 'workspace.png',
         'summary': 'summary.json'}
ALGORITHMS = cue.ALGORITHMS


def add_arguments(parser):
    """``--maneuver``, ``--algorithms``."""
    parser.add_argument('--maneuver', choices=vehicle_motion.MANEUVERS, default='demo',
                        help='the vehicle motion (default demo: all four, 20 s)')
    parser.add_argument('--algorithms', nargs='+', choices=ALGORITHMS, default=list(ALGORITHMS),
                        help='washout algorithms to compare (default both)')


def kinematics_setpoints(platform, t_poses, poses, v_max=1.0, a_max=50.0):
    """The leg setpoints (K, 6) [m] at the control rate of a pose stream, as the kinematics
    node computes them: the cubic playout, the IK clipped to the stroke, the rate limiter.

    :returns: ``(t (K,) [s], setpoints (K, 6))``.
    """
    geo = platform.geometry
    period = platform.control.sample_period
    period_ns = int(round(period * 1e9))
    pl = PosePlayout('cubic', period)
    lim = RateLimiter()
    knots = [int(round(t * 1e9)) for t in t_poses]
    k_total = int(math.floor(knots[-1] / period_ns)) + 1
    out = np.empty((k_total, 6))
    j = 0
    for k in range(k_total):
        t_ns = k * period_ns
        while j < len(knots) and knots[j] <= t_ns:
            pl.add(knots[j], poses[j])
            j += 1
        pose, _, _ = pl.evaluate(t_ns)
        target = np.clip(leg_lengths(geo, pose), geo.l_min, geo.l_max)
        out[k] = lim(target, period, v_max, a_max, geo.l_min, geo.l_max)
    return np.arange(k_total) * period, out


def simulate(platform, motion, algorithm):
    """One algorithm end to end; returns ``(cueing run, t, platform poses, evaluation)``."""
    res = cue.run(platform, motion, {'algorithm': algorithm}, enable_at=0.0)
    t, setpoints = kinematics_setpoints(platform, res['t'], res['poses'])
    cl = run_closed_loop(Plant(platform), make_law('pressure_feedback', platform), setpoints,
                         record_states=True)
    poses = pose_of_state(cl.states)
    fed = res['input']
    ev = perception.evaluate(res['t'], fed[:, :3], fed[:, 3:], t, poses, platform.geometry,
                             res['engine'].prm['head_offset_m'],
                             margin=res['engine'].prm['workspace_margin_m'])
    return res, t, poses, ev


def run(platform, out_dir, args=None):
    """Run the comparison; writes :data:`FILES` into ``out_dir``; returns the summary."""
    out = report.ensure_out_dir(out_dir)
    name = getattr(args, 'maneuver', None) or 'demo'
    algorithms = getattr(args, 'algorithms', None) or list(ALGORITHMS)
    motion = vehicle_motion.maneuver(name, 100.0)
    evals, runs = {}, {}
    for alg in algorithms:
        res, _, _, ev = simulate(platform, motion, alg)
        evals[alg] = ev
        eng = res['engine']
        runs[alg] = dict(perception.summary(ev), cueing_workspace_limited=eng.workspace.limited,
                         cueing_held_steps=eng.counts['held (stroke)'],
                         pose_range=np.ptp(res['poses'], axis=0))
    perception.plot_perceived(evals, out / FILES['perceived'],
                              title=f'{name}: perceived motion, vehicle against platform')
    perception.plot_workspace(evals, platform.geometry, out / FILES['workspace'])
    summary = {'maneuver': name, 'duration_s': motion.duration_s, 'runs': runs,
               'files': dict(FILES)}
    report.write_json(out / FILES['summary'], summary)
    return report.json_safe(summary)


def text_summary(summary):
    """Terminal lines."""
    lines = [f'cueing, {summary["maneuver"]} ({summary["duration_s"]:.1f} s):']
    for alg, s in summary['runs'].items():
        f = s['specific_force_rms_mps2']
        lines.append(f'  {alg}: perceived f error RMS x {f[0]:.3f}, y {f[1]:.3f}, z {f[2]:.3f} '
                     f'm/s^2; largest leg usage {s["workspace_usage_max"]:.2f}; inside the '
                     f'stroke: {s["inside_stroke"]}')
    return '\n'.join(lines)


def report_section(summary, prefix):
    """The demo report's section."""
    rows = []
    for alg, s in summary['runs'].items():
        s = dict(s)
        s['angular_velocity_rms_radps'] = np.asarray(s['angular_velocity_rms_radps'])
        rows += perception.markdown_rows(alg, s)
    lines = ['## Motion cueing: what the rider feels', '',
             f'The built-in manoeuvre `{summary["maneuver"]}` ({summary["duration_s"]:.0f} s: '
             'a lane change, braking, a road bump and rumble) through the cueing engine '
             '(100 Hz; classical washout after Reid and Nahon, and the model-predictive '
             "variant), the kinematics node's playout at 1 kHz and the closed loop on the "
             "nonlinear plant; the platform's motion at the rider's head against the vehicle's "
             'through the vestibular model (otoliths, semicircular canals; '
             '`stewart_control.vestibular`). `stewart experiment cueing --out DIR`; from a bag '
             'of a pipeline run: `stewart cueing report BAG --out DIR`. See docs/cueing.md.', '',
             report.markdown_table(perception.MARKDOWN_HEADER, rows, align='lrrrrrr'), '',
             f'![perceived]({prefix}{summary["files"]["perceived"]})', '',
             f'![workspace]({prefix}{summary["files"]["workspace"]})', '']
    return '\n'.join(lines)
