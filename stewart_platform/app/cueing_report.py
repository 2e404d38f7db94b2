# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart cueing report BAG --out DIR``: what the rider felt on the platform, from a bag.

The bag of a pipeline run with the cueing node (``stewart bag record`` beside it) holds the
vehicle motion each cueing step used (``cueing_input``, sensor_msgs/Imu: specific force and
angular velocity in the head frame) and the platform's motion (``platform_pose``, the plant's
ground truth at the control rate), both stamped on the pipeline's clock.
:func:`stewart_sim.perception.evaluate` compares the two through the vestibular model; the
report gives per-axis perceived errors, false and missed cues above threshold, the workspace
use, and two plots.

Files, in ``DIR``: ``report.md``, ``perceived.png``, ``workspace.png``, ``summary.json``
(existing files of these names are replaced; nothing else is touched).
"""

from pathlib import Path

import numpy as np

from stewart_platform.app.bag import BagError
from stewart_platform.errors import InputError
from stewart_sim import perception, report

FILES = {'report': 'report.md', 'perceived': 'perceived.png', 'workspace': 'workspace.png',
         'summary': 'summary.json'}
INPUT_TOPIC = 'cueing_input'
POSE_TOPIC = 'platform_pose'


def read_bag(path, namespace=''):
    """``(vehicle t (N,) [s], f (N, 3), omega (N, 3), platform t (K,) [s], poses (K, 6))``
    from a bag, times from the messages' stamps.

    :raises BagError: a missing topic or an unreadable bag (one line).
    """
    from stewart_platform.app.bag import bagio
    from stewart_platform.rotations import poses_of_pose7
    with bagio.open_bag(path) as bag:
        in_topic = bag.resolve(INPUT_TOPIC, namespace)
        pose_topic = bag.resolve(POSE_TOPIC, namespace)
        _, msgs = bag.decode(in_topic)
        _, datas = bag.raw(pose_topic)
    if len(msgs) < 3 or len(datas) < 3:
        raise BagError(f'bag {path}: {len(msgs)} {INPUT_TOPIC} and {len(datas)} {POSE_TOPIC} '
                       'message(s); need 3 or more of each')
    vt = np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in msgs],
                  dtype=np.int64)
    f = np.array([[m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z]
                  for m in msgs])
    w = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                  for m in msgs])
    stamps, pose7, _ = bagio.pose_arrays(datas, POSE_TOPIC)
    order_v, order_p = np.argsort(vt, kind='stable'), np.argsort(stamps, kind='stable')
    vt, f, w = vt[order_v], f[order_v], w[order_v]
    stamps, pose7 = stamps[order_p], pose7[order_p]
    keep_v = np.concatenate([[True], np.diff(vt) > 0])
    keep_p = np.concatenate([[True], np.diff(stamps) > 0])
    return (vt[keep_v] * 1e-9, f[keep_v], w[keep_v], stamps[keep_p] * 1e-9,
            poses_of_pose7(pose7[keep_p]))


def make_report(bag_path, out_dir, platform, head_offset=None, namespace='', margin=0.02,
                plots=True):
    """Write the report of the bag at ``bag_path`` into ``out_dir``; returns the summary.

    :param head_offset: the head point in {p} [m] (default the cueing parameters' default).
    :raises BagError / InputError: one line.
    """
    from stewart_control.cueing import DEFAULTS
    head = DEFAULTS['head_offset_m'] if head_offset is None else list(head_offset)
    vt, f, w, pt, poses = read_bag(bag_path, namespace)
    period = float(np.median(np.diff(pt)))
    grid = pt[0] + np.arange(int(round((pt[-1] - pt[0]) / period)) + 1) * period
    uniform = np.column_stack([np.interp(grid, pt, poses[:, j]) for j in range(6)])
    ev = perception.evaluate(vt, f, w, grid, uniform, platform.geometry, head, margin=margin)
    out = report.ensure_out_dir(out_dir)
    files = {'report': FILES['report'], 'summary': FILES['summary']}
    if plots:
        perception.plot_perceived({'platform': ev}, out / FILES['perceived'],
                                  title=f'{Path(bag_path).name}: perceived motion')
        perception.plot_workspace({'platform': ev}, platform.geometry, out / FILES['workspace'])
        files.update(perceived=FILES['perceived'], workspace=FILES['workspace'])
    summary = dict(perception.summary(ev), bag=str(bag_path), head_offset_m=head,
                   platform_samples=int(len(pt)), input_samples=int(len(vt)),
                   control_period_s=period, files=files)
    lines = [f'# What the rider felt: {Path(bag_path).name}', '',
             f'Vehicle motion from `{INPUT_TOPIC}` ({len(vt)} samples), platform motion from '
             f'`{POSE_TOPIC}` ({len(pt)} samples, {summary["duration_s"]:.2f} s compared), the '
             f'head {head} m in the platform frame; vestibular model of '
             '`stewart_control.vestibular` (otoliths, semicircular canals; thresholds 0.17 / '
             '0.17 / 0.28 m/s^2 and 3.0 / 3.6 / 2.6 deg/s). See docs/cueing.md.', '',
             report.markdown_table(perception.MARKDOWN_HEADER,
                                   perception.markdown_rows('platform', summary),
                                   align='lrrrrrr'), '',
             f'Every leg inside the stroke: {"yes" if summary["inside_stroke"] else "NO"} '
             f'(closest {1e3 * summary["min_stroke_distance_m"]:.1f} mm to an end).', '']
    if plots:
        lines += [f'![perceived]({FILES["perceived"]})', '', f'![workspace]({FILES["workspace"]})',
                  '']
    (out / FILES['report']).write_text('\n'.join(lines))
    report.write_json(out / FILES['summary'], summary)
    return report.json_safe(summary)


def text_summary(s):
    """Terminal lines."""
    f = s['specific_force_rms_mps2']
    w = np.degrees(s['angular_velocity_rms_radps'])
    return '\n'.join([
        f'bag {s["bag"]}: {s["duration_s"]:.2f} s compared',
        f'perceived specific-force error RMS x {f[0]:.3f}, y {f[1]:.3f}, z {f[2]:.3f} m/s^2; '
        f'angular velocity roll {w[0]:.2f}, pitch {w[1]:.2f}, yaw {w[2]:.2f} deg/s',
        f'largest leg usage {s["workspace_usage_max"]:.2f}; inside the stroke: '
        f'{"yes" if s["inside_stroke"] else "NO"}'])


def add_parsers(sub, common, parser_class, epilog, json_printer, load_platform):
    """Add ``stewart cueing`` (``report``) to the ``stewart`` subparsers ``sub``.

    :param json_printer: prints one JSON object (``--json``).
    :param load_platform: ``load_platform(args)``, the preset of ``--preset`` / ``--config``.
    """
    cue = sub.add_parser('cueing', help='motion cueing: what the rider felt, from a bag',
                         description='Motion cueing tools (docs/cueing.md). The cueing node is '
                                     '`python -m stewart_control.cueing_node`; '
                                     '`stewart experiment cueing` runs it offline.',
                         epilog=epilog)
    cue_sub = cue.add_subparsers(dest='cueing_command', metavar='CUEING_COMMAND', required=True,
                                 parser_class=parser_class)
    rep = cue_sub.add_parser('report', parents=[common],
                             help='perceived motion of a recorded run against its vehicle motion',
                             description="Compare the vehicle motion a recorded run's cueing "
                                         'node used (cueing_input, sensor_msgs/Imu) with the '
                                         "platform's motion (platform_pose) through the "
                                         'vestibular model: perceived specific-force and '
                                         'angular-velocity errors, false and missed cues, '
                                         'workspace use; writes report.md, perceived.png, '
                                         'workspace.png and summary.json into DIR.',
                             epilog=epilog)
    rep.add_argument('bag', metavar='BAG', help='bag directory, or a .mcap / .db3 file')
    rep.add_argument('--out', required=True, metavar='DIR', help='output directory')
    rep.add_argument('--namespace', default='', metavar='NS',
                     help="the run's namespace (default none)")
    rep.add_argument('--head-offset', nargs=3, type=float, default=None,
                     metavar=('X', 'Y', 'Z'), help='the head point in {p} [m] (default the '
                                                   "cueing parameters' 0 0 0.8)")
    rep.add_argument('--no-plots', dest='plots', action='store_false',
                     help='numbers only')

    def handler(args):
        if args.head_offset is not None and not all(np.isfinite(args.head_offset)):
            raise InputError(f'--head-offset {args.head_offset} must be finite')
        s = make_report(args.bag, args.out, load_platform(args), args.head_offset,
                        args.namespace, plots=args.plots)
        if args.json:
            json_printer(s)
        else:
            print(text_summary(s))
            print(f'report: {Path(args.out) / FILES["report"]}')
        return 0

    rep.set_defaults(handler=handler)
