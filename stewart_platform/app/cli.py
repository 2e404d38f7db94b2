# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The ``stewart`` command-line tool: kinematics at a prompt, the paper's experiments, the demo.

Subcommands::

    stewart ik X Y Z ROLL PITCH YAW          leg lengths, stroke check, cond(J)
    stewart fk L1 L2 L3 L4 L5 L6 [--guess X Y Z ROLL PITCH YAW] [--tol T] [--max-iter N]
    stewart workspace [--margin M]           single-axis extents from home
    stewart warmup                           compile the numba kernels once (before launch)
    stewart experiment NAME --out DIR        e.g. leg-dynamics (Figure 4); 'all' runs every one
    stewart demo --out DIR [--no-pipeline]   the main job: pipeline, bag, analysis,
                                             experiments; report.md + summary.json
    stewart run [--mode lockstep|realtime] [--duration S] [--namespace NS] [--executor E]
                [--record BAG] [--replay BAG]
                                             the four ROS nodes as processes, x-sine, figures
    stewart bag info BAG                     topics, types, counts, QoS of a rosbag2 bag
    stewart bag record OUT [--topics ...] [--storage mcap|sqlite3]
    stewart bag play BAG [--rate R] [--loop] [--start-offset S] [--topics ...] [--remap A:=B]
    stewart bag analyze BAG --out DIR        tracking, pressures, spool, events: report.md
    stewart bag identify BAG --out DIR       valve and cylinder fitted from a noise record
    stewart bag animate BAG --out FILE.gif   the platform moving, from a recorded run
    stewart sweep SPEC.yaml --out DIR [--workers N] [--scheduler tcp://HOST:PORT]
                                             parameter sweep: results.csv, report.md, figures
    stewart bag reindex BAG                  make a bag whose recorder was killed whole again
    stewart cueing report BAG --out DIR      what the rider felt (vestibular model) in a run
    stewart rig [--bind ADDR] [--port N] [--fault SPEC]
                                             the virtual valve I/O unit (or a fault proxy)

Options of every subcommand: ``--preset NAME`` (default ``ubc_1997``) or ``--config FILE``,
``--json`` (one JSON object on stdout), ``--degrees`` (angles in and out in degrees instead of
radians). Poses are absolute in the base frame {b}; legs are A..F.

Exit status: 0 success; 1 a valid question with a negative answer (``ik``: a leg outside the
stroke; ``fk``: no convergence); 2 bad input (a bad number, a number out of its bounds, a wrong
count, a bad preset, an output that may not be written): one line ``stewart: error: ...`` on
stderr, no traceback; 3 an internal error (a bug), one line too. A closed standard output
(``stewart ... | head``) ends a command quietly with status 0.
"""

import argparse
import math
import sys
from pathlib import Path

from stewart_platform.app.argtypes import (
    EXIT_USAGE,  # noqa: F401 (re-exported)
    OneLineParser,
    bounded_float,
    bounded_int,
    cpu_list,
    namespace,
    one_line,
    run_guarded,
)
from stewart_platform.conventions import AXES, LEG_NAMES
from stewart_platform.realtime import CPU_LATENCY_MAX_US

POSE_NAMES = ('X', 'Y', 'Z', 'ROLL', 'PITCH', 'YAW')
LENGTH_NAMES = ('L1', 'L2', 'L3', 'L4', 'L5', 'L6')

#: Exit status of a valid question with a negative answer (leg outside stroke, FK not converged).
EXIT_NEGATIVE = 1
#: Allowed ``fk --tol`` [m] and ``fk --max-iter``.
FK_TOL_RANGE = (1e-15, 1e-3)
FK_MAX_ITER_RANGE = (1, 1000)
#: Longest ``--duration`` of ``stewart run`` [s] (about 11.6 days).
MAX_DURATION_S = 1e6


class CommandError(ValueError):
    """Bad command-line input; the message names the offending argument and value."""


class _Parser(OneLineParser):
    """The parser of ``stewart`` and its subcommands: errors ``stewart: error: ... (see: ...)``."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, label='stewart', hint=True, **kwargs)


#: Largest |x|, |y|, |z| of a pose and largest leg length on the command line [m].
MAX_POSITION_M = 100.0
#: Largest |roll|, |pitch|, |yaw| on the command line [rad] (two turns).
MAX_ANGLE_RAD = 4.0 * math.pi


def _number(name, text, low=-math.inf, high=math.inf, unit='', low_open=False):
    """Parse one number of the command line; reject non-numbers, non-finite values and values
    outside ``[low, high]`` (``(low, high]`` with ``low_open``).
    """
    try:
        value = float(text)
    except ValueError:
        raise CommandError(f'{name} = {text!r} is not a number') from None
    if not math.isfinite(value):
        raise CommandError(f'{name} = {text} is not finite')
    if value < low or value > high or (low_open and value == low):
        raise CommandError(f'{name} = {text} is out of range; allowed '
                           f'{"(" if low_open else "["}{low:g}, {high:g}] {unit}'.rstrip())
    return value


def _numbers(names, texts, what):
    if len(texts) != len(names):
        got = ' '.join(texts) if texts else 'nothing'
        raise CommandError(f'{what} needs {len(names)} numbers {" ".join(names)}, got '
                           f'{len(texts)}: {got}')
    return [_number(n, t) for n, t in zip(names, texts)]


def _pose_numbers(texts, what, degrees, prefix=''):
    """Six pose numbers, each bounded: positions within 100 m, angles within two turns."""
    values = _numbers(POSE_NAMES, texts, what)
    limit = math.degrees(MAX_ANGLE_RAD) if degrees else MAX_ANGLE_RAD
    unit = 'deg' if degrees else 'rad'
    for i, (name, text) in enumerate(zip(POSE_NAMES, texts)):
        if i < 3:
            _number(prefix + name, text, -MAX_POSITION_M, MAX_POSITION_M, 'm')
        else:
            _number(prefix + name, text, -limit, limit, unit)
    return values


def _length_numbers(texts):
    values = _numbers(LENGTH_NAMES, texts, 'fk')
    for name, text in zip(LENGTH_NAMES, texts):
        _number(name, text, 0.0, MAX_POSITION_M, 'm', low_open=True)
    return values


# --- conversions and formatting --------------------------------------------------------------

def _pose_in(values, degrees):
    """Command-line pose (angles in the chosen unit) -> pose [m, rad]."""
    pose = list(values)
    if degrees:
        pose[3:] = [math.radians(a) for a in pose[3:]]
    return pose


def _pose_out(pose, degrees):
    """Pose [m, rad] -> list in the output unit."""
    out = [float(v) for v in pose]
    if degrees:
        out[3:] = [math.degrees(a) for a in out[3:]]
    return out


def _angle_unit(degrees):
    return 'deg' if degrees else 'rad'


def _axis_unit(axis, degrees):
    return 'm' if axis < 3 else _angle_unit(degrees)


def _print_json(obj):
    from stewart_sim.report import dumps
    print(dumps(obj))


def text_table(headers, rows, align=None):
    """Aligned plain-text table.

    :param headers: column titles.
    :param rows: rows of strings.
    :param align: per column ``'l'`` or ``'r'``; default first left, others right.
    :returns: the lines, joined with newlines.
    """
    cells = [list(map(str, headers))] + [list(map(str, r)) for r in rows]
    align = align or 'l' + 'r' * (len(headers) - 1)
    widths = [max(len(r[c]) for r in cells) for c in range(len(headers))]
    lines = []
    for row in cells:
        parts = [cell.ljust(w) if a == 'l' else cell.rjust(w)
                 for cell, w, a in zip(row, widths, align)]
        lines.append('  '.join(parts).rstrip())
    return '\n'.join(lines)


def _fixed(value, digits):
    text = f'{value:.{digits}f}'
    return text[1:] if text.lstrip('-0.') == '' and text.startswith('-') else text


def _pose_table(pose, degrees):
    headers = [f'{a} [{_axis_unit(i, degrees)}]' for i, a in enumerate(AXES)]
    cells = [_fixed(v, 4 if (i >= 3 and degrees) else 6)
             for i, v in enumerate(_pose_out(pose, degrees))]
    return text_table(headers, [cells], align='r' * 6)


# --- subcommands -----------------------------------------------------------------------------

def _load_platform(args):
    from stewart_platform.preset import load_preset
    if args.config is not None:
        path = Path(args.config)
        if not args.config or not (path.exists() or path.is_symlink()):
            raise CommandError(f'--config {args.config!r}: no such file')
        return load_preset(path)
    return load_preset(args.preset)


def cmd_ik(args):
    """``stewart ik``."""
    from stewart_platform.app.summaries import ik_summary
    values = _pose_numbers(args.pose, 'ik', args.degrees)
    platform = _load_platform(args)
    pose = _pose_in(values, args.degrees)
    res = ik_summary(platform.geometry, pose)
    geo = platform.geometry
    if args.json:
        _print_json({'command': 'ik', 'preset': platform.name,
                     'angle_unit': _angle_unit(args.degrees),
                     'pose': _pose_out(pose, args.degrees), 'legs': list(LEG_NAMES),
                     'lengths_m': res['lengths_m'], 'inside': res['inside'],
                     'all_inside': not res['outside'], 'outside': res['outside'],
                     'stroke_m': res['stroke_m'], 'jacobian_condition': res['jacobian_condition'],
                     'condition_norm': '2-norm'})
    else:
        print(f'preset {platform.name}: inverse kinematics (eq. 1)')
        print(_pose_table(pose, args.degrees))
        print()
        rows = []
        for i, length in enumerate(res['lengths_m']):
            if res['inside'][i]:
                state = 'inside'
            else:
                low = length < geo.l_min
                state = (f'OUTSIDE: {abs(length - (geo.l_min if low else geo.l_max)):.4f} m '
                         f'{"below l_min" if low else "above l_max"}')
            rows.append([LEG_NAMES[i], f'{length:.6f}', state])
        print(text_table(['leg', 'length [m]', f'stroke [{geo.l_min:g}, {geo.l_max:g}] m'],
                         rows, align='lrl'))
        print()
        print(f'cond(J) = {res["jacobian_condition"]:.4g} (2-norm)')
    if res['outside']:
        bad = ', '.join(f'{o["leg"]} = {o["length_m"]:.4f} m' for o in res['outside'])
        print(f'stewart: pose outside the workspace: leg {bad} outside the stroke '
              f'[{geo.l_min:g}, {geo.l_max:g}] m', file=sys.stderr)
        return EXIT_NEGATIVE
    return 0


def cmd_fk(args):
    """``stewart fk``."""
    lengths = _length_numbers(args.lengths)
    guess = None
    if args.guess is not None:
        guess = _pose_in(_pose_numbers(args.guess, '--guess', args.degrees, '--guess '),
                         args.degrees)
    platform = _load_platform(args)
    from stewart_platform.kinematics import forward_kinematics
    kwargs = {}
    if args.tol is not None:
        kwargs['tol'] = args.tol
    if args.max_iter is not None:
        kwargs['max_iter'] = args.max_iter
    res = forward_kinematics(platform.geometry, lengths, guess, **kwargs)
    status_text = res.STATUS_TEXT.get(res.status, str(res.status))
    if args.json:
        _print_json({'command': 'fk', 'preset': platform.name,
                     'angle_unit': _angle_unit(args.degrees), 'lengths_m': lengths,
                     'pose': _pose_out(res.pose, args.degrees), 'converged': res.converged,
                     'status': res.status, 'status_text': status_text,
                     'iterations': res.iterations, 'residual_m': res.residual,
                     'condition': res.condition, 'condition_norm': '1-norm'})
    else:
        print(f'preset {platform.name}: forward kinematics (Newton)')
        print(_pose_table(res.pose, args.degrees))
        print()
        rows = [['converged', f'{"yes" if res.converged else "no"} ({status_text})'],
                ['iterations', str(res.iterations)],
                ['residual', f'{res.residual:.3g} m (max |l(pose) - L|)'],
                ['cond(J)', f'{res.condition:.4g} (1-norm, at the pose)']]
        print(text_table(['', ''], rows, align='ll').split('\n', 1)[1])
    if not res.converged:
        print(f'stewart: forward kinematics did not converge: {status_text} (residual '
              f'{res.residual:.3g} m)', file=sys.stderr)
        return EXIT_NEGATIVE
    return 0


def cmd_workspace(args):
    """``stewart workspace``."""
    from stewart_platform.app.summaries import workspace_summary
    platform = _load_platform(args)
    geo = platform.geometry
    from stewart_platform.errors import WorkspaceError
    if args.margin >= 0.5 * geo.stroke:
        raise CommandError(f'--margin {args.margin:g} m leaves no stroke: it must be below half '
                           f'the stroke, {0.5 * geo.stroke:g} m')
    try:
        rows = workspace_summary(geo, margin=args.margin)
    except WorkspaceError as exc:
        raise CommandError(f'--margin {args.margin:g} m: {one_line(exc)} (home must be inside '
                           'the stroke less the margin)') from None
    scale = [1.0] * 3 + [180.0 / math.pi if args.degrees else 1.0] * 3
    if args.json:
        out = []
        for i, row in enumerate(rows):
            row = dict(row, unit=_axis_unit(i, args.degrees))
            row['negative'] *= scale[i]
            row['positive'] *= scale[i]
            out.append(row)
        _print_json({'command': 'workspace', 'preset': platform.name,
                     'angle_unit': _angle_unit(args.degrees), 'margin_m': args.margin,
                     'stroke_m': [geo.l_min, geo.l_max],
                     'home_pose': _pose_out(geo.home_pose, args.degrees), 'axes': out})
        return 0
    print(f'preset {platform.name}: single-axis extents from home that keep every leg in '
          f'[{geo.l_min + args.margin:g}, {geo.l_max - args.margin:g}] m '
          f'(margin {args.margin:g} m)')
    print('home:')
    print(_pose_table(geo.home_pose, args.degrees))
    print()

    def leg(row, key):
        name = row[f'{key}_leg']
        return f'{name} ({row[f"{key}_end"]})' if name else row[f'{key}_end']

    table = [[row['axis'], _axis_unit(i, args.degrees), f'{row["negative"] * scale[i]:+.4f}',
              leg(row, 'negative'), f'{row["positive"] * scale[i]:+.4f}', leg(row, 'positive')]
             for i, row in enumerate(rows)]
    print(text_table(['axis', 'unit', 'negative', 'limited by', 'positive', 'limited by'], table,
                     align='llrlrl'))
    return 0


def cmd_experiment(args):
    """``stewart experiment NAME``."""
    from stewart_platform.app.demo import FILES, run_all
    from stewart_sim.experiments.registry import EXPERIMENTS
    from stewart_sim.report import prepare_out_dir
    platform = _load_platform(args)
    prepare_out_dir(args.out, files=FILES.values() if args.experiment == 'all' else (),
                    create=False)
    if args.experiment == 'all':
        summaries = run_all(platform, args.out, args)
        if args.json:
            _print_json({'command': 'experiment', 'experiment': 'all', 'out': args.out,
                         'summaries': summaries})
        else:
            for name in summaries:
                print(f'{name}: {Path(args.out) / EXPERIMENTS[name].dir_name}')
            print(f'summary: {Path(args.out) / "summary.json"}')
        return 0
    experiment = EXPERIMENTS[args.experiment]
    summary = experiment.run(platform, args.out, args)
    if args.json:
        _print_json(dict(summary, out=args.out))
        return 0
    if experiment.text_summary is not None:
        print(experiment.text_summary(summary))
        print()
    for path in summary.get('files', {}).values():
        print(f'wrote {Path(args.out) / path}')
    return 0


def cmd_demo(args):
    """``stewart demo``."""
    from stewart_platform.app.demo import FILES, run_demo
    from stewart_sim.report import prepare_out_dir
    platform = _load_platform(args)
    prepare_out_dir(args.out, files=FILES.values(), create=False)    # before the long run
    source = f'file {args.config}' if args.config is not None else 'shipped preset'
    pipeline = None
    if not args.no_pipeline:
        from stewart_platform.app.pipeline_demo import SUBDIR, report_section, run_pipeline
        if not args.json:
            print('the ROS pipeline: four node processes and the recorder, lockstep x-sine ...',
                  flush=True)
        run = run_pipeline(platform, Path(args.out) / SUBDIR, preset_file=args.config)
        pipeline = (run, report_section(run, f'{SUBDIR}/'))
        if not args.json:
            print('\n'.join(run['text']), flush=True)
            print('the experiments of the paper ...', flush=True)
    summary = run_demo(platform, args.out, source=source, pipeline=pipeline)
    report_path = Path(args.out) / summary['files']['report']
    if args.json:
        _print_json(dict(summary, out=args.out, report=str(report_path)))
        return 0
    home = summary['home']
    fig4 = summary['experiments']['leg-dynamics']
    print(f'preset {platform.name} ({source}): wrote {args.out}')
    print(f'home leg length {min(home["lengths_m"]):.4f} .. {max(home["lengths_m"]):.4f} m, '
          f'cond(J) = {home["jacobian_condition"]:.4g}')
    sh = fig4['shares']
    print(f'Figure 4: leg dynamics share max {100 * sh["leg_dynamics"]["max"]:.1f} % (leg '
          f'{sh["leg_dynamics"]["max_leg"]}), inertial part only '
          f'{100 * sh["leg_inertia"]["max"]:.1f} % (leg {sh["leg_inertia"]["max_leg"]})')
    print(f'summary: {Path(args.out) / summary["files"]["summary"]}')
    print(f'report: {report_path}')
    return 0


def _node_param(text):
    """Argparse type of ``--param NODE:NAME:=VALUE``."""
    from stewart_platform.app.bringup import NODE_NAMES
    node, sep, rest = text.partition(':')
    name, sep2, value = rest.partition(':=')
    if not sep or not sep2 or node not in NODE_NAMES or not name:
        raise argparse.ArgumentTypeError(f'{text!r} is not NODE:NAME:=VALUE with NODE one of '
                                         f'{", ".join(NODE_NAMES)}')
    return node, name, value


def node_parameters(node):
    """``{name: Param}`` of what ``node`` (one of the bring-up's nodes) declares: its module's
    ``PARAMS``, the common parameters, the preset fields and rclpy's ``use_sim_time``; read
    from the modules without starting ROS.
    """
    import importlib

    from stewart_platform.app.bringup.commands import NODES
    from stewart_platform.ros.params import COMMON_PARAMS
    from stewart_platform.schema import PRESET_FIELDS, Param
    module = importlib.import_module(dict(NODES)[node])
    own = tuple(getattr(module, 'PARAMS', ()))
    out = {p.name: p for p in COMMON_PARAMS + PRESET_FIELDS}
    out['use_sim_time'] = Param('use_sim_time', 'bool', False)
    out.update({p.name: p for p in own})
    return out, [p.name for p in own]


def check_node_params(items):
    """Check ``[(node, name, value text), ...]`` of ``--param`` against what each node declares
    (name and value, as the node will check them).

    :raises CommandError: naming the parameter and what is wrong.
    """
    from stewart_platform.errors import ParameterError, PresetError
    from stewart_platform.preset import ros_value
    cache = {}
    for node, name, text in items:
        if node not in cache:
            cache[node] = node_parameters(node)
        params, own = cache[node]
        where = f'--param {node}:{name}:={text}'
        if name not in params:
            raise CommandError(f'{where}: {node} declares no parameter {name!r} (its own: '
                               f'{", ".join(own)}; and the preset fields, diagnostics_period_s, '
                               'frame_id, executor, use_sim_time)')
        try:
            params[name].check(ros_value(text))
        except (ParameterError, PresetError) as exc:
            raise CommandError(f'{where}: {one_line(exc)}') from None


def cmd_run(args):
    """``stewart run``."""
    from stewart_platform.app import bringup
    from stewart_platform.preset import config_dir
    check_node_params(args.param or ())
    platform = _load_platform(args)
    preset_file = Path(args.config) if args.config is not None else \
        config_dir() / f'{args.preset}.yaml'
    extra = {}
    for node, name, value in args.param or ():
        extra.setdefault(node, []).append((name, value))
    cfg = bringup.RunConfig(
        preset_file=str(preset_file), mode=args.mode, duration_s=args.duration,
        namespace=args.namespace, executor=args.executor, axis='x', amplitude=args.amplitude,
        frequency_hz=args.frequency, sync=args.sync or args.sync_every is not None,
        sync_every=args.sync_every or 1, trajectory_rate_hz=args.trajectory_rate,
        extra_params=extra, log_dir=args.log_dir, record=args.record,
        record_storage=args.storage or 'mcap', record_force=args.force, replay=args.replay,
        compose=args.compose, realtime_priority=args.realtime_priority, tick=args.tick,
        realtime_cpus=args.realtime_cpus or (), cpu_latency_us=args.cpu_latency_us,
        keep_s=args.keep)
    if args.tick != 'timer' and args.mode != 'realtime':
        raise CommandError(f'--tick {args.tick} goes with --mode realtime')
    if args.record is None and (args.storage is not None or args.force):
        raise CommandError('--storage and --force go with --record BAG')
    if args.record is not None:
        from stewart_platform.app.bag.bagio import prepare_output
        prepare_output(args.record, args.force, create=False)    # before anything starts
    if args.log_dir is not None:
        # the node logs are files this tool writes: the rules of every output directory
        from stewart_platform.app.bringup.commands import NODE_NAMES, RECORDER
        from stewart_sim.report import claim, prepare_out_dir
        names = [f'{n}.log' for n in NODE_NAMES + (RECORDER,)]
        logs = prepare_out_dir(args.log_dir, files=names, kind='logs', what='--log-dir')
        for name in names:
            claim(logs / name)
    if cfg.sync:
        # the trajectory node runs at the plant rate / N: refuse here, in the user's terms,
        # what the node would refuse as its own rate_hz
        from stewart_control.trajectory_node import PARAMS as TRAJECTORY_PARAMS
        rate = 1.0 / (platform.control.sample_period * cfg.sync_every)
        limit = next(p for p in TRAJECTORY_PARAMS if p.name == 'rate_hz').high
        if rate > limit:
            raise CommandError(f'--sync with the control period of {platform.name} '
                               f'({platform.control.sample_period:g} s) puts the trajectory at '
                               f'{rate:g} Hz, above the {limit:g} Hz it can run: give '
                               f'--sync-every {math.ceil(rate / limit)} or more')
    if not args.json:
        until = f'{args.duration:g} s of sim time' if args.duration > 0 else 'Ctrl-C'
        print(f'stewart run: preset {platform.name}, mode {args.mode}, executor '
              f'{args.executor}, x-sine {args.amplitude:g} m at {args.frequency:g} Hz, until '
              f'{until}', flush=True)
    def started(_):
        if not args.json:
            print('stewart run: running (Ctrl-C to stop)', flush=True)

    # the monitor of this process too (before its first participant): the larger Fast DDS
    # buffers of the node processes
    import os
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    from stewart_platform.ros.dds import use_fastdds_profile
    use_fastdds_profile(os.environ)
    try:
        result = bringup.run(cfg, platform, on_started=started)
    except bringup.NodeFailedError as exc:
        print(f'stewart: error: {one_line(exc)}', file=sys.stderr)
        return bringup.EXIT_NODE_FAILED
    fig = result.figures()
    if args.json:
        _print_json(fig)
    else:
        print('\n'.join(bringup.format_figures(fig, args.mode)))
    return 0


def cmd_warmup(args):
    """``stewart warmup``."""
    from stewart_platform.app.warmup import warm_up
    platform = _load_platform(args)
    seconds = warm_up(platform)
    if args.json:
        _print_json({'command': 'warmup', 'preset': platform.name, 'wall_s': seconds})
    else:
        print(f'stewart warmup: the kernels are compiled ({seconds:.1f} s)')
    return 0


def cmd_bag_info(args):
    """``stewart bag info BAG``."""
    from stewart_platform.app.bag import bagio
    _load_platform(args)            # a bad --config / --preset is refused, as everywhere
    with bagio.open_bag(args.bag) as bag:
        d = bagio.info(bag)
    if args.json:
        _print_json(d)
    else:
        print('\n'.join(bagio.format_info(d)))
    if not d['complete']:
        print(f'stewart: warning: bag {args.bag} is incomplete ({d["problems"][0]}); what is '
              f'there is shown; `stewart bag reindex {args.bag}` makes it whole for the other '
              'tools', file=sys.stderr)
    for w in d['warnings']:
        print(f'stewart: warning: {w}', file=sys.stderr)
    return 0


def _bag_module(name):
    """The module of ``stewart bag NAME`` (imported only when that subcommand runs)."""
    import importlib
    return importlib.import_module(f'.bag.{BAG_MODULES[name]}', __package__)


def cmd_bag(args):
    """``stewart bag record|play|analyze|identify``: delegated to the module's command()."""
    module = _bag_module(args.bag_command)
    if args.bag_command in BAG_WITH_PRESET:
        return module.command(args, _load_platform(args))
    return module.command(args)


#: ``stewart bag`` subcommands run by a module of :mod:`stewart_platform.app.bag` (its
#: ``configure_parser(parser)`` and ``command(args[, platform])``), and their help.
BAG_MODULES = {'record': 'record', 'play': 'play', 'analyze': 'analyze', 'identify': 'identify',
               'animate': 'animate', 'reindex': 'reindex'}
BAG_HELP = {
    'record': "record the project's topics into a rosbag2 bag (mcap or sqlite3) until Ctrl-C",
    'play': "republish a bag's topics with their original timing (and /clock)",
    'analyze': 'tracking, pressures, spool usage and events of a bag: report.md, PNGs, '
               'summary.json',
    'identify': 'identify the hydraulics (valve and cylinder) from valve_command and '
                'leg_state in a bag',
    'animate': 'an animation (GIF) of the platform from leg_state and platform_pose in a bag',
    'reindex': 'make a bag whose recorder never closed it (killed, disk full) whole: the end of '
               'its storage file, metadata.yaml from the storage (only bags stewart wrote)'}
BAG_WITH_PRESET = ('analyze', 'identify', 'animate')


def _add_bag_parser(sub, common, argv=None):
    """Add ``stewart bag``; only the subcommand ``argv`` selects imports its module (the
    recorder and the player import rclpy, which the other subcommands must not pay for).
    """
    bag = sub.add_parser('bag', help='rosbag2 bags: record, play, info, analyze, identify, '
                         'animate, reindex',
                         description="rosbag2 bags of the platform's topics, compatible with "
                                     '"ros2 bag" (written and read with the rosbags library).')
    bag_sub = bag.add_subparsers(dest='bag_command', metavar='BAG_COMMAND', required=True,
                                 parser_class=_Parser)
    info = bag_sub.add_parser('info', parents=[common], help='topics, types, counts, QoS and '
                              'duration of a bag (also bags written by ros2 bag)')
    info.add_argument('bag', metavar='BAG', help='bag directory, or a .mcap / .db3 file')
    info.set_defaults(handler=cmd_bag_info)
    for name, text in BAG_HELP.items():
        p = bag_sub.add_parser(name, parents=[common] if name in BAG_WITH_PRESET else [],
                               help=text, description=text)
        p.set_defaults(handler=cmd_bag)
        if _selects(argv, 'bag', name):
            _bag_module(name).configure_parser(p)


def cmd_sweep(args):
    """``stewart sweep SPEC.yaml`` (:mod:`stewart_platform.app.sweep`)."""
    from stewart_platform.app import sweep
    return sweep.command(args, _load_platform(args))


def _add_sweep_parser(sub, common):
    from stewart_platform.app import sweep
    text = ('parameter sweep of the closed loop: grid or random draws, local cores or a Dask '
            'scheduler; results.csv, report.md, figures (docs/sweeps.md)')
    p = sub.add_parser('sweep', parents=[common], help=text, description=text, epilog=_EPILOG)
    sweep.configure_parser(p)
    p.set_defaults(handler=cmd_sweep)


def _selects(argv, *words):
    """Whether the positional words of ``argv`` start with ``words``."""
    positional = [a for a in (sys.argv[1:] if argv is None else argv) if not a.startswith('-')]
    return positional[:len(words)] == list(words)


# --- parser ----------------------------------------------------------------------------------

def _common_options():
    from stewart_platform.preset import DEFAULT_PRESET
    common = _Parser(add_help=False)
    group = common.add_argument_group('common options')
    which = group.add_mutually_exclusive_group()
    which.add_argument('--preset', default=DEFAULT_PRESET, metavar='NAME',
                       help=f'preset name in config/ (default {DEFAULT_PRESET})')
    which.add_argument('--config', default=None, metavar='FILE',
                       help='preset YAML file (instead of --preset)')
    group.add_argument('--json', action='store_true',
                       help='print one JSON object on stdout instead of text')
    group.add_argument('--degrees', action='store_true',
                       help='angles in and out in degrees (default radians)')
    return common


_EPILOG = ('exit status: 0 success, 1 negative answer (leg outside the stroke, FK not '
           'converged), 2 bad input (one line "stewart: error: ..." on stderr)')
_DESCRIPTION = ('Hydraulic Stewart platform (Li and Salcudean 1997): kinematics, workspace, the '
                "paper's experiments and the demo report. Every subcommand takes --preset NAME "
                'or --config FILE, --json (one JSON object on stdout) and --degrees (angles in '
                'and out in degrees; default radians). Poses are (x, y, z, roll, pitch, yaw) of '
                'the platform in the base frame {b}, absolute; legs are A..F.')


def build_parser(argv=None):
    """The argparse parser of ``stewart`` (ik, fk, workspace, experiment, demo, run, bag).

    :param argv: the command line it will parse (default ``sys.argv[1:]``): selects which
        ``stewart bag`` subcommand gets its full options.
    """
    from stewart_platform.kinematics import FK_MAX_ITER, FK_TOL
    from stewart_sim.experiments.registry import EXPERIMENTS
    common = _common_options()
    parser = _Parser(prog='stewart', description=_DESCRIPTION, epilog=_EPILOG)
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', required=True,
                                parser_class=_Parser)

    ik = sub.add_parser(
        'ik', parents=[common], help='inverse kinematics: leg lengths of a pose',
        usage='%(prog)s [options] X Y Z ROLL PITCH YAW',
        description='Leg lengths of a pose (eq. 1), whether each is inside the stroke '
                    '[l_min, l_max], and the Jacobian condition number (2-norm). Exit status 1 '
                    'if any leg is outside the stroke (the table is printed anyway).',
        epilog=_EPILOG)
    ik.add_argument('pose', nargs='*', metavar='X Y Z ROLL PITCH YAW',
                    help='pose of {p} in {b} [m, and rad or deg with --degrees]; negative '
                         'numbers work as they are (e.g. 0 0 -1.0501 0 0 0)')
    ik.set_defaults(handler=cmd_ik)

    fk = sub.add_parser(
        'fk', parents=[common], help='forward kinematics: pose of six leg lengths',
        usage='%(prog)s [options] L1 L2 L3 L4 L5 L6',
        description='Newton forward kinematics: the pose whose leg lengths are L1..L6 (legs '
                    'A..F). Exit status 1 if it did not converge (the best attempt is printed).',
        epilog=_EPILOG)
    fk.add_argument('lengths', nargs='*', metavar='L1 L2 L3 L4 L5 L6',
                    help='leg lengths of legs A..F [m]')
    fk.add_argument('--guess', nargs=6, metavar=POSE_NAMES,
                    help='starting pose (default home) [m, and rad or deg with --degrees]')
    fk.add_argument('--tol', type=bounded_float(*FK_TOL_RANGE, 'm'), default=None, metavar='M',
                    help=f'tolerance on max |l(pose) - L| [m] (default {FK_TOL:g}, allowed '
                         f'[{FK_TOL_RANGE[0]:g}, {FK_TOL_RANGE[1]:g}])')
    fk.add_argument('--max-iter', type=bounded_int(*FK_MAX_ITER_RANGE), default=None,
                    metavar='N', help=f'Newton iteration cap per attempt (default {FK_MAX_ITER}, '
                                      f'allowed {FK_MAX_ITER_RANGE[0]}..{FK_MAX_ITER_RANGE[1]})')
    fk.set_defaults(handler=cmd_fk)

    ws = sub.add_parser(
        'workspace', parents=[common], help='single-axis workspace extents from home',
        description='For each axis alone, the offsets from home (both directions) that keep '
                    'every leg inside [l_min + margin, l_max - margin], with the leg that ends '
                    'the range.', epilog=_EPILOG)
    ws.add_argument('--margin', type=bounded_float(0.0, 10.0, 'm'), default=0.0, metavar='M',
                    help='margin inside each end of the stroke [m] (default 0; below half the '
                         'stroke)')
    ws.set_defaults(handler=cmd_workspace)

    wu = sub.add_parser('warmup', parents=[common],
                        help='compile the numba kernels once (after an install, before '
                             'ros2 launch)',
                        description='Compile every numba kernel the nodes use into the '
                                    "package's cache, so node processes start in a second.")
    wu.set_defaults(handler=cmd_warmup)

    ex = sub.add_parser('experiment', help='run an experiment of the paper',
                        description='Run an experiment that reproduces the paper; it writes its '
                                    'files into --out DIR.', epilog=_EPILOG)
    ex_sub = ex.add_subparsers(dest='experiment', metavar='NAME', required=True,
                               parser_class=_Parser)
    for name, experiment in EXPERIMENTS.items():
        p = ex_sub.add_parser(name, parents=[common], help=experiment.help,
                              description=experiment.help, epilog=_EPILOG)
        p.add_argument('--out', required=True, metavar='DIR', help='output directory')
        if experiment.add_arguments is not None:
            experiment.add_arguments(p)
        p.set_defaults(handler=cmd_experiment)
    p = ex_sub.add_parser('all', parents=[common], help='every experiment, each in DIR/<name>/',
                          epilog=_EPILOG)
    p.add_argument('--out', required=True, metavar='DIR', help='output directory')
    p.set_defaults(handler=cmd_experiment)

    demo = sub.add_parser(
        'demo', parents=[common], help='write the demo report (report.md, summary.json)',
        description='The main job. Run the ROS pipeline (the four nodes as processes, lockstep, '
                    'the x-sine) with the recorder into DIR/pipeline/run_bag, analyse the bag '
                    'into DIR/pipeline/analysis, then every experiment, and write DIR/report.md '
                    "(the paper's claims measured, the pipeline run, home pose, leg lengths, "
                    'cond(J), workspace, each experiment with its plots) and DIR/summary.json. '
                    'Existing files of the same names are replaced; nothing else in DIR is '
                    'touched.', epilog=_EPILOG)
    demo.add_argument('--out', required=True, metavar='DIR', help='output directory')
    demo.add_argument('--no-pipeline', action='store_true',
                      help='only the model and the experiments: no ROS pipeline run, no bag')
    demo.set_defaults(handler=cmd_demo)

    run = sub.add_parser(
        'run', parents=[common], help='start the four ROS nodes as processes and track an x-sine',
        description='Start trajectory_node, kinematics_node, controller_node and plant_node as '
                    'separate processes (ROS_AUTOMATIC_DISCOVERY_RANGE defaults to LOCALHOST; '
                    'set ROS_DOMAIN_ID yourself), drive an x-sine about home, and print the '
                    'tracking figures (per-leg RMS and peak error of leg_state against the '
                    'desired lengths, x error amplitude of platform_pose) when the plant has run '
                    '--duration seconds of sim time or on Ctrl-C (SIGINT or SIGTERM), after '
                    'stopping every node. Exit status 1 with one line if a node fails.',
        epilog=_EPILOG)
    run.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep',
                     help='plant mode (default lockstep: deterministic, as fast as it goes)')
    run.add_argument('--duration', type=bounded_float(0.0, MAX_DURATION_S, 's'), default=0.0,
                     metavar='S', help='sim seconds to run (default 0: until Ctrl-C; at most '
                                       f'{MAX_DURATION_S:g})')
    run.add_argument('--namespace', default='', type=namespace, metavar='NS',
                     help='namespace of every node; /clock is remapped to NS/clock')
    run.add_argument('--executor', choices=('single', 'events'), default='events',
                     help='executor of every node (default events: the EventsExecutor)')
    run.add_argument('--amplitude', type=bounded_float(-0.5, 0.5, 'm'), default=0.05,
                     metavar='M', help='x-sine amplitude [m] (default 0.05)')
    run.add_argument('--frequency', type=bounded_float(1e-3, 100.0, 'Hz'),
                     default=1.0, metavar='HZ', help='x-sine frequency [Hz] (default 1)')
    run.add_argument('--sync', action='store_true',
                     help='trajectory at the plant rate and sync_setpoints (bit-exact lockstep '
                          'against the offline harness; slower)')
    run.add_argument('--sync-every', type=bounded_int(1, 1000), default=None, metavar='N',
                     help='--sync with the trajectory at the plant rate / N (e.g. 10: poses at '
                          '100 Hz, the controller waits on every 10th sample; deterministic '
                          'and faster)')
    run.add_argument('--trajectory-rate', type=bounded_float(0.1, 1e4, 'Hz'),
                     default=100.0, metavar='HZ',
                     help='pose_command rate without --sync [Hz] (default 100)')
    run.add_argument('--compose', action='store_true',
                     help='the plant and the controller in one process, linked in-process (in '
                          'realtime every command is computed in the tick it answers)')
    run.add_argument('--tick', choices=('timer', 'spin'), default='timer',
                     help="the realtime plant's tick: an rclpy timer, or sleep-then-spin in its "
                          'spin loop (default timer)')
    run.add_argument('--realtime-priority', type=bounded_int(0, 99), default=0, metavar='P',
                     help='SCHED_FIFO priority P for the plant and the controller, P - 10 for '
                          'the other nodes (default 0: off; needs root or CAP_SYS_NICE, else '
                          'each node says so and runs on)')
    run.add_argument('--keep', type=bounded_float(0.001, 1e5, 's'), default=600.0, metavar='S',
                     help='without --duration: the figures at the end cover the newest S seconds '
                          'of samples, and no more is kept (default 600: about 0.6 GB at 1 kHz)')
    run.add_argument('--realtime-cpus', type=cpu_list, default=None, metavar='LIST',
                     help='the plant and the controller on these CPUs, every other node on the '
                          'CPUs left, e.g. 1 (default: every process on every CPU)')
    run.add_argument('--cpu-latency-us', type=bounded_int(0, CPU_LATENCY_MAX_US, 'us'),
                     default=None, metavar='US',
                     help="hold the CPUs' wake-up latency at most US microseconds while the "
                          'plant runs (/dev/cpu_dma_latency; 0: idle CPUs poll instead of '
                          'halting; needs root, else the plant says so and runs on)')
    run.add_argument('--param', action='append', type=_node_param, metavar='NODE:NAME:=VALUE',
                     help='extra parameter of one node (repeatable), e.g. '
                          'controller_node:kp_per_m2:=40.0')
    run.add_argument('--log-dir', default=None, metavar='DIR',
                     help="keep each node's output in DIR/<node>.log (default: discarded)")
    run.add_argument('--record', default=None, metavar='BAG',
                     help='record every topic of the run into the rosbag2 bag BAG (no sample '
                          'missed: the plant waits for the recorder)')
    run.add_argument('--storage', choices=('mcap', 'sqlite3'), default=None,
                     help='storage of the --record bag (default mcap)')
    run.add_argument('--force', action='store_true', help='replace an existing --record bag')
    run.add_argument('--replay', default=None, metavar='BAG',
                     help="replay the pose_command of BAG in lockstep with the plant's /clock "
                          'instead of the trajectory node (bit-exact with a --sync recording)')
    run.set_defaults(handler=cmd_run)
    _add_bag_parser(sub, common, argv)
    _add_sweep_parser(sub, common)
    # -- stewart cueing ... (issue 10; the subcommands live in app/cueing_report.py) ----------
    from stewart_platform.app import cueing_report
    cueing_report.add_parsers(sub, common, _Parser, _EPILOG, _print_json, _load_platform)
    from stewart_platform.app import rig as rig_command  # stewart rig (its own module)
    rig_command.add_parser(sub, common, _EPILOG)
    return parser


def main(argv=None):
    """Entry point of the ``stewart`` console script.

    :param argv: arguments without the program name (default ``sys.argv[1:]``).
    :returns: exit status (0, 1 or 2, see the module docstring).
    """
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    return run_guarded('stewart', args.handler, args)


if __name__ == '__main__':
    sys.exit(main())
