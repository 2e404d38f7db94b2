# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart bag animate BAG --out FILE.gif``: an animation of the platform from a recorded run.

Two panels per frame: the platform in 3D (the scene of :func:`stewart_sim.scene.scene`: ceiling
joints, platform, legs coloured by stroke use, in {b} at true scale) and the pose's translation
against time with a cursor, because a motion of a few centimetres is small against a 2 m
platform. The pose is ``platform_pose`` (the simulator's ground truth) or, without it, the
forward kinematics of ``leg_state``; the legs are ``leg_state``.

Frames are taken evenly over the run at ``fps`` frames per second of sim time, at most
``max_frames`` (a long run is shown faster than real time, which the title says). ROS-free:
matplotlib and Pillow (matplotlib's own dependency) write the GIF.
"""

import numpy as np

from stewart_platform.app.bag import BagError, bagio
from stewart_platform.app.bag.analyze import latest_at_or_before, read_run
from stewart_platform.conventions import AXES
from stewart_platform.kinematics import forward_kinematics
from stewart_platform.rotations import poses_of_pose7
from stewart_sim.scene import leg_colours, scene

#: Frames per second of the GIF, and the most frames written.
FPS = 15
MAX_FRAMES = 150


def frame_times(t_s, fps=FPS, max_frames=MAX_FRAMES):
    """Indices into the sample times ``t_s`` (K,) [s] of the frames, and the speed-up.

    :returns: ``(indices (F,), speedup)``: frames ``1 / fps`` of sim time apart, or evenly over
        the run when that would exceed ``max_frames`` (then ``speedup > 1``).
    """
    t = np.asarray(t_s, dtype=np.float64)
    if t.size == 0:
        raise BagError('the run has no samples to animate')
    span = float(t[-1] - t[0])
    n = int(min(max_frames, max(1, round(span * fps) + 1)))
    targets = np.linspace(t[0], t[-1], n)
    idx = np.clip(np.searchsorted(t, targets), 0, t.size - 1)
    speedup = max(1.0, span * fps / max(n - 1, 1)) if n > 1 else 1.0
    return idx, speedup


def run_poses(run, platform):
    """Poses (K, 6) [m, rad] at the samples of a run (``read_run``) and where they came from."""
    t_ns = run['t_ns']
    if 'platform_pose' in run:
        stamps, pose7, _ = run['platform_pose']
        order = np.argsort(stamps)
        at = latest_at_or_before(np.asarray(stamps)[order], t_ns)
        poses = poses_of_pose7(np.asarray(pose7)[order][np.clip(at, 0, None)])
        return poses, 'platform_pose'
    geo = platform.geometry
    guess = np.array(geo.home_pose, dtype=np.float64)
    poses = np.empty((len(t_ns), 6))
    for k, y in enumerate(run['leg_state']):
        fk = forward_kinematics(geo, np.ascontiguousarray(y[:, 0]), guess=guess)
        poses[k] = fk.pose if fk.converged else guess
        guess = poses[k]
    return poses, 'forward kinematics of leg_state'


def animate(bag_path, out_path, platform, namespace='', fps=FPS, max_frames=MAX_FRAMES):
    """Write the GIF of the run in ``bag_path`` to ``out_path``; returns a summary dict.

    :raises BagError: the bag cannot be read, has no ``leg_state``, or the file not written.
    """
    from matplotlib.animation import PillowWriter

    from stewart_sim import report
    with bagio.open_bag(bag_path) as bag:
        run = read_run(bag, namespace, topics=('platform_pose',))
    t = (np.asarray(run['t_ns'], dtype=np.float64) - run['t_ns'][0]) * 1e-9
    poses, source = run_poses(run, platform)
    idx, speedup = frame_times(t, fps, max_frames)
    geo = platform.geometry
    fig = report.new_figure((8.0, 4.2))
    ax3 = fig.add_subplot(1, 2, 1, projection='3d')
    ax2 = fig.add_subplot(1, 2, 2)
    home = np.asarray(geo.home_pose)
    for j, colour in zip(range(3), ('tab:red', 'tab:green', 'tab:blue')):
        ax2.plot(t, 1e3 * (poses[:, j] - home[j]), color=colour, lw=1.0,
                 label=f'{AXES[j]} - home')
    ax2.set_xlabel('sim time [s]')
    ax2.set_ylabel('translation from home [mm]')
    ax2.grid(True, alpha=0.3)
    ax2.legend(loc='lower left', fontsize=7, ncol=3, framealpha=0.8)
    cursor = ax2.axvline(t[idx[0]], color='0.2', lw=1.0)
    reach = float(np.max(np.abs(geo.b_b_i[:, :2]))) * 1.1
    lines = {}

    def draw(k):
        sc = scene(platform, poses[k], run['leg_state'][k])
        rgb = leg_colours(sc, platform, 'stroke')
        hexes = {'base': sc.base_joints, 'platform': sc.platform_joints}
        for name, pts in hexes.items():
            loop = np.vstack([pts, pts[:1]])
            if name not in lines:
                lines[name], = ax3.plot(loop[:, 0], loop[:, 1], loop[:, 2],
                                        color='0.5' if name == 'base' else 'tab:blue', lw=2.0)
            else:
                lines[name].set_data_3d(loop[:, 0], loop[:, 1], loop[:, 2])
        for i in range(6):
            for part, start, end, width in (('barrel', sc.base_joints, sc.barrel_end, 5.0),
                                            ('rod', sc.platform_joints, sc.rod_end, 2.5)):
                seg = np.vstack([start[i], end[i]])
                key = (part, i)
                if key not in lines:
                    lines[key], = ax3.plot(seg[:, 0], seg[:, 1], seg[:, 2], lw=width)
                else:
                    lines[key].set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
                lines[key].set_color(rgb[i] * (0.8 if part == 'barrel' else 1.0))
        cursor.set_xdata([t[k], t[k]])
        faster = f', shown {speedup:.0f}x faster' if speedup > 1.05 else ''
        fig.suptitle(f'{platform.name}: t = {t[k]:.2f} s{faster} (legs: green mid-stroke, '
                     'red at a stop)', fontsize=9)

    home_sc = scene(platform, home)
    ring = np.vstack([home_sc.platform_joints, home_sc.platform_joints[:1]])
    ax3.plot(ring[:, 0], ring[:, 1], ring[:, 2], color='tab:blue', lw=1.0, ls='--', alpha=0.5,
             label='platform at home')
    ax3.set_xticks([-1.0, 0.0, 1.0])
    ax3.set_yticks([-1.0, 0.0, 1.0])
    ax3.set_zticks([-1.5, -1.0, -0.5, 0.0])
    ax3.set_xlim(-reach, reach)
    ax3.set_ylim(-reach, reach)
    ax3.set_zlim(home[2] - 0.6, 0.2)
    ax3.set_box_aspect((1.0, 1.0, (0.8 + home[2] * -1.0) / (2 * reach)))
    ax3.set_xlabel('x [m]', fontsize=8)
    ax3.set_ylabel('y [m]', fontsize=8)
    ax3.set_zlabel('z [m]', fontsize=8)
    ax3.view_init(elev=12, azim=-60)
    ax3.tick_params(labelsize=7)
    fig.subplots_adjust(left=0.0, right=0.97, bottom=0.13, top=0.9, wspace=0.42)
    writer = PillowWriter(fps=fps)
    try:
        with writer.saving(fig, str(out_path), dpi=80):
            for k in idx:
                draw(int(k))
                writer.grab_frame()
    except OSError as exc:
        raise BagError(f'cannot write {out_path}: {exc.strerror or exc}') from None
    return {'frames': int(len(idx)), 'speedup': float(speedup), 'pose_source': source,
            'duration_s': float(t[-1]), 'out': str(out_path)}


# -- CLI ---------------------------------------------------------------------------------------
def configure_parser(parser):
    """Add the options of ``stewart bag animate`` to ``parser``."""
    from stewart_platform.app.argtypes import positive_int
    parser.add_argument('bag', metavar='BAG', help='bag directory, or a .mcap / .db3 file')
    parser.add_argument('--out', required=True, metavar='FILE.gif', help='the GIF to write')
    parser.add_argument('--force', action='store_true', help='replace an existing FILE.gif')
    parser.add_argument('--namespace', default='', metavar='NS',
                        help='namespace of the topics (default: the root namespace)')
    parser.add_argument('--fps', type=positive_int, default=FPS, metavar='N',
                        help=f'frames per second of sim time (default {FPS})')
    parser.add_argument('--max-frames', type=positive_int, default=MAX_FRAMES, metavar='N',
                        help=f'most frames (a longer run plays faster; default {MAX_FRAMES})')


def command(args, platform):
    """``stewart bag animate BAG --out FILE.gif``; returns 0.

    :raises BagError: one line (the CLI prints it and exits 2).
    """
    from pathlib import Path
    out = Path(args.out)
    if out.suffix.lower() != '.gif':
        raise BagError(f'--out {args.out}: the animation is a .gif file')
    if out.exists() and not (args.force and out.is_file()):
        raise BagError(f'--out {args.out} exists (use --force to replace a GIF)')
    if args.fps > 60 or args.max_frames > 2000:
        raise BagError(f'--fps {args.fps} / --max-frames {args.max_frames}: at most 60 / 2000')
    summary = animate(args.bag, out, platform, args.namespace or '', args.fps, args.max_frames)
    if getattr(args, 'json', False):
        import json
        print(json.dumps(summary))
    else:
        faster = f' ({summary["speedup"]:.0f}x faster than real time)' \
            if summary['speedup'] > 1.05 else ''
        print(f'{summary["frames"]} frames of {summary["duration_s"]:.2f} s{faster} '
              f'(pose: {summary["pose_source"]}): wrote {out}')
    return 0
