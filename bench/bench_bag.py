#!/usr/bin/env python3
# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Benchmark of the bag tools on a long synthetic run (ROS-free: the ``rosbags`` library only).

    python bench/bench_bag.py                  # a 10-minute 1 kHz run (about 2 minutes)
    python bench/bench_bag.py --quick          # 20 s of run (a few seconds)
    python bench/bench_bag.py --json out.json  # also write every figure as JSON

Prints one JSON object per line (figure, value, unit, target, baseline, ratio):

* ``write``: writing the bag (:func:`stewart_platform.app.bag.synthetic.write_run_bag`, mcap) of a
  closed-loop x-sine run (:func:`stewart_sim.closed_loop.run_closed_loop`, pressure feedback;
  topics leg_state, /clock, valve_command, leg_length_setpoint, pose_command and platform_pose
  at 1 kHz, diagnostics at 2 Hz).
* ``read_rate``: messages per second through ``Bag.read`` (mcap: the chunk and message indexes,
  only the wanted records touched; the path ``analyze`` and ``identify`` use) and the vectorised
  decoders (``float64_arrays``, ``pose_arrays``, ``clock_ns``), every per-sample topic; target
  >= 200,000 msg/s. Baseline: rosbags' per-message ``deserialize_cdr`` of the same topics, on a
  sample of the messages (the rate of decoding one message object at a time); ratio = rate /
  baseline rate.
* ``read_rate_one_pass``: the same messages read in one pass of rosbags' own storage reader
  (``Bag.messages``), then decoded: what the index reader saves.
* ``analyze``: wall time of :func:`stewart_platform.app.bag.analyze.analyze` (report, plots,
  summary) on the bag; target <= 20 s for 10 minutes at 1 kHz. Ratio = wall time / the bag's
  duration.

Always exits 0 when the benchmark ran: a missed target is reported, not an error.
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
try:
    import stewart_platform  # noqa: F401  (installed, e.g. the make venv)
except ImportError:  # a bare checkout: use the source tree
    sys.path.insert(0, str(HERE.parent))

import numpy as np  # noqa: E402

from stewart_platform.app.bag import analyze as an  # noqa: E402
from stewart_platform.app.bag import bagio  # noqa: E402
from stewart_platform.app.bag import synthetic as syn  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402

READ_MIN_MSG_PER_S = 200_000.0
ANALYZE_MAX_S = 20.0
BASELINE_SAMPLE = 50_000


def _line(out, figure, value, unit, target=None, baseline=None, ratio=None, **extra):
    row = {'figure': figure, 'value': value, 'unit': unit, 'target': target,
           'baseline': baseline, 'ratio': ratio}
    if target is not None:
        op, limit = target
        row['target'] = f'{op} {limit:g}'
        row['met'] = bool(value >= limit if op == '>=' else value <= limit)
    row.update(extra)
    out.append(row)
    print(json.dumps(row), flush=True)


def closed_loop_run(platform, seconds):
    """A closed-loop x-sine (0.05 m, 0.5 Hz) of ``seconds``: the result and the poses."""
    from stewart_control.laws import make_law
    from stewart_platform.kinematics import leg_lengths
    from stewart_sim.closed_loop import run_closed_loop
    from stewart_sim.plant import Plant
    plant = Plant(platform)
    k = int(round(seconds / platform.control.sample_period))
    t = np.arange(k) * platform.control.sample_period
    poses = np.tile(platform.geometry.home_pose, (k, 1))
    poses[:, 0] += 0.05 * np.sin(2.0 * np.pi * 0.5 * t)
    res = run_closed_loop(plant, make_law('pressure_feedback', platform),
                          leg_lengths(platform.geometry, poses), record_states=True)
    return res, poses


def diagnostics_stream(seconds):
    out = []
    for j in range(int(seconds * 2)):
        level = 'WARN' if j % 50 == 25 else 'OK'
        out.append((j * 500_000_000, [
            {'name': 'plant_node: plant', 'level': level,
             'message': 'late command' if level == 'WARN' else 'running',
             'values': {'timeouts': 0, 'late commands': j // 50}},
            {'name': 'controller_node: controller', 'level': 'OK', 'message': 'tracking',
             'values': {'sync timeouts': 0, 'holds': 0}}]))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='20 s of run instead of 10 minutes')
    ap.add_argument('--seconds', type=float, default=None, help='run length [s]')
    ap.add_argument('--json', metavar='FILE', help='also write every figure as JSON to FILE')
    ap.add_argument('--keep', metavar='DIR', help='keep the bag and the report in DIR')
    args = ap.parse_args(argv)
    seconds = args.seconds or (20.0 if args.quick else 600.0)
    platform = load_preset('ubc_1997')
    out = []
    tmp = tempfile.TemporaryDirectory(prefix='bench_bag_')
    root = Path(args.keep) if args.keep else Path(tmp.name)
    root.mkdir(parents=True, exist_ok=True)
    bag_path, report_path = root / 'run_bag', root / 'analysis'

    t0 = time.perf_counter()
    res, poses = closed_loop_run(platform, seconds)
    _line(out, 'simulate', time.perf_counter() - t0, 's', samples=int(res.t.size),
          run_s=seconds)
    t0 = time.perf_counter()
    counts = syn.closed_loop_bag(bag_path, platform, res, poses6=poses, force=True,
                                 diagnostics=diagnostics_stream(seconds))
    dt = time.perf_counter() - t0
    total = int(sum(counts.values()))
    _line(out, 'write', dt, 's', messages=total, rate_msg_per_s=total / dt,
          bytes=int(sum(f.stat().st_size for f in bag_path.iterdir())))

    per_sample = {'/leg_state': ('array', (6, 3)), '/valve_command': ('array', (6,)),
                  '/leg_length_setpoint': ('array', (6,)), '/clock': ('clock', None),
                  '/pose_command': ('pose', None), '/platform_pose': ('pose', None)}

    def decode_fast(kind, shape, datas, topic):
        if kind == 'array':
            return bagio.float64_arrays(datas, shape, topic)[0]
        if kind == 'clock':
            return bagio.clock_ns(datas)
        return bagio.pose_arrays(datas, topic)[1]

    # read rate: Bag.raw + decoders, topic by topic
    n_read = 0
    samples = {}
    t0 = time.perf_counter()
    with bagio.open_bag(bag_path) as bag:
        raw = bag.read(list(per_sample))
        for topic, (kind, shape) in per_sample.items():
            datas = raw[topic][1]
            decode_fast(kind, shape, datas, topic)
            n_read += len(datas)
            samples[topic] = datas[:BASELINE_SAMPLE]
    dt_raw = time.perf_counter() - t0
    del raw
    # baseline: rosbags' deserialize_cdr, one message at a time
    ts = bagio.typestore()
    n_base = 0
    t0 = time.perf_counter()
    for topic, datas in samples.items():
        msgtype = bag.topics[topic].msgtype
        for d in datas:
            ts.deserialize_cdr(d, msgtype)
        n_base += len(datas)
    base_rate = n_base / (time.perf_counter() - t0)
    rate = n_read / dt_raw
    _line(out, 'read_rate', rate, 'msg/s', ('>=', READ_MIN_MSG_PER_S),
          baseline=base_rate, ratio=rate / base_rate, messages=n_read, seconds=dt_raw,
          baseline_what='rosbags deserialize_cdr per message (decode only, no storage read)')

    # one pass over the storage, then the decoders
    t0 = time.perf_counter()
    with bagio.open_bag(bag_path) as bag:
        by_topic = {t: [] for t in per_sample}
        for topic, _, _, data in bag.messages(list(per_sample)):
            by_topic[topic].append(data)
        for topic, (kind, shape) in per_sample.items():
            decode_fast(kind, shape, by_topic[topic], topic)
    dt_pass = time.perf_counter() - t0
    rate_pass = n_read / dt_pass
    _line(out, 'read_rate_one_pass', rate_pass, 'msg/s', ('>=', READ_MIN_MSG_PER_S),
          baseline=base_rate, ratio=rate_pass / base_rate, messages=n_read, seconds=dt_pass)

    t0 = time.perf_counter()
    summary = an.analyze(bag_path, report_path, platform, force=True)
    dt = time.perf_counter() - t0
    _line(out, 'analyze', dt, 's', ('<=', ANALYZE_MAX_S),
          baseline=summary['duration_s'], ratio=dt / max(summary['duration_s'], 1e-9),
          baseline_what='the bag duration [s]', phases_s=summary['timing_s'],
          samples=summary['samples'],
          leg_rms_mm=1e3 * summary['legs']['vs_setpoint']['rms_all'])
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    tmp.cleanup()
    return 0


if __name__ == '__main__':
    sys.exit(main())
