# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Smoke test of the benchmark runner: it runs and writes its JSON. No timing is asserted."""

import json
import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.model


def test_bench_quick_runs_and_writes_json(repo_root, tmp_path):
    out = tmp_path / 'bench.json'
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(filter(None, [str(repo_root), env.get('PYTHONPATH')]))
    proc = subprocess.run([sys.executable, str(repo_root / 'bench' / 'run.py'), '--quick',
                           '--json', str(out)], cwd=repo_root, env=env, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert 'Targets' in proc.stdout
    data = json.loads(out.read_text())
    assert {'meta', 'ik', 'fk', 'id', 'targets'} <= set(data)
    assert data['meta']['quick'] is True
    assert {'batched', 'vectorised', 'loop'} <= set(data['ik']['cases'])
    assert {'per_call', 'batch', 'least_squares'} <= set(data['fk']['cases'])
    assert {'legs=none', 'legs=paper', 'legs=exact', 'numpy_loop'} <= set(data['id']['cases'])
    for case in data['fk']['cases'].values():
        assert {'us_per_solve_best', 'us_per_solve_median', 'speedup_vs_least_squares_best'} \
            <= set(case)
    assert len(data['targets']) == 7
    assert {'compiled', 'python_rk4'} <= set(data['plant']['cases'])
    assert {'batch', 'sequential'} <= set(data['batch']['cases'])
    # the Python-loop baseline does the same arithmetic as the compiled integrator
    assert data['plant']['baseline_max_abs_diff_length_m'] < 1e-9
    for target in data['targets']:
        assert {'name', 'target', 'op', 'best', 'median', 'met'} <= set(target)
        # the verdict is the comparison of the numbers it prints (no timing is judged here)
        better = target['best'] >= target['target'] if target['op'] == '>=' else \
            target['best'] <= target['target']
        assert target['met'] is better and target['best'] > 0
    # the baselines compute what the library computes (correctness, not speed)
    assert data['ik']['max_abs_diff_loop_m'] < 1e-12
    assert data['id']['baseline_max_rel_diff_vs_legs_none'] < 1e-9
    assert data['fk']['cases']['batch']['n_not_converged'] == 0
    # the cueing engine ran along the manoeuvre and stayed inside the stroke
    cue = data['cueing']['cases']
    assert {'classical', 'mpc', 'ik_one_pose', 'plant_period'} <= set(cue)
    assert cue['classical']['inside_stroke'] and cue['mpc']['inside_stroke']
    assert data['cueing']['baseline_ik_max_abs_diff_m'] < 1e-12
