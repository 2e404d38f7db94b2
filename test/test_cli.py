# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The ``stewart`` command-line tool, run as a subprocess like a user would."""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
HOME = ['0', '0', '-1.0501', '0', '0', '0']


def _command(args):
    env = dict(os.environ, MPLBACKEND='Agg')
    env['PYTHONPATH'] = os.pathsep.join([str(REPO)] + [p for p in [env.get('PYTHONPATH')] if p])
    return [sys.executable, '-m', 'stewart_platform.app.cli', *map(str, args)], env


def stewart(*args):
    """Run ``python -m stewart_platform.app.cli ARGS``; return the CompletedProcess."""
    cmd, env = _command(args)
    return subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=REPO, timeout=300)


def stewart_many(arg_lists):
    """Run several ``stewart`` commands at once; return ``(returncode, stdout, stderr)`` each."""
    procs = []
    for args in arg_lists:
        cmd, env = _command(args)
        procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                      text=True, env=env, cwd=REPO))
    results = []
    for proc in procs:
        out, err = proc.communicate(timeout=300)
        results.append((proc.returncode, out, err))
    return results


def stewart_json(*args, expect=0):
    proc = stewart(*args, '--json')
    assert proc.returncode == expect, proc.stderr
    return json.loads(proc.stdout)


def test_ik_at_home():
    proc = stewart('ik', *HOME)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count('1.2500') == 6
    assert 'cond(J) = 2.97' in proc.stdout
    data = stewart_json('ik', *HOME)
    assert data['lengths_m'] == pytest.approx([1.250] * 6, abs=5e-4)
    assert data['jacobian_condition'] == pytest.approx(2.97, abs=5e-3)
    assert data['all_inside'] and data['inside'] == [True] * 6 and data['outside'] == []


def test_fk_of_home_lengths_returns_home():
    lengths = stewart_json('ik', *HOME)['lengths_m']
    data = stewart_json('fk', *[repr(v) for v in lengths])
    assert data['converged'] is True and data['status'] == 0
    assert data['pose'] == pytest.approx([0, 0, -1.0501, 0, 0, 0], abs=1e-9)
    assert data['residual_m'] < 1e-9
    proc = stewart('fk', *[repr(v) for v in lengths])
    assert proc.returncode == 0 and 'converged' in proc.stdout


def test_degrees_round_trip():
    pose = ['0.05', '-0.03', '-1.0', '5', '-3.5', '12']
    ik = stewart_json('ik', '--degrees', *pose)
    assert ik['angle_unit'] == 'deg' and ik['pose'] == pytest.approx([float(v) for v in pose])
    fk = stewart_json('fk', '--degrees', *[repr(v) for v in ik['lengths_m']])
    assert fk['converged'] is True
    assert fk['pose'] == pytest.approx([float(v) for v in pose], abs=1e-7)
    rad = stewart_json('ik', *pose[:3], *[repr(float(v) * 3.141592653589793 / 180) for v in
                                          pose[3:]])
    assert rad['lengths_m'] == pytest.approx(ik['lengths_m'], abs=1e-12)


def test_negative_numbers_with_exponents_are_values():
    data = stewart_json('ik', '-1e-3', '0', '-1.0501', '-2.5E-2', '0', '0')
    assert data['pose'][0] == -1e-3 and data['pose'][3] == -2.5e-2


def test_workspace_covers_the_parameter_table():
    data = stewart_json('workspace')
    axes = {row['axis']: row for row in data['axes']}
    assert list(axes) == ['x', 'y', 'z', 'roll', 'pitch', 'yaw']
    assert axes['x']['negative'] <= -0.30 and axes['x']['positive'] >= 0.30
    assert axes['y']['negative'] <= -0.30 and axes['y']['positive'] >= 0.30
    for row in data['axes']:
        assert row['negative_leg'] in 'ABCDEF' and row['positive_leg'] in 'ABCDEF'
    deg = stewart_json('workspace', '--degrees')
    assert deg['axes'][3]['positive'] == pytest.approx(axes['roll']['positive'] * 57.29577951)
    proc = stewart('workspace', '--margin', '0.05')
    assert proc.returncode == 0
    assert re.search(r'^x\s+m\s+-0\.\d+\s+[A-F] \(l_(min|max)\)', proc.stdout, re.M), proc.stdout


def test_unreachable_pose_exits_1_naming_the_leg():
    # +0.55 m along x: legs B and E run past l_max (the +x extent is 0.529 m, leg B).
    proc = stewart('ik', '0.55', '0', '-1.0501', '0', '0', '0')
    assert proc.returncode == 1
    assert 'leg B' in proc.stderr and 'Traceback' not in proc.stderr
    assert 'OUTSIDE' in proc.stdout
    data = stewart_json('ik', '0.55', '0', '-1.0501', '0', '0', '0', expect=1)
    assert [o['leg'] for o in data['outside']] == ['B', 'E']
    assert all(o['limit'] == 'l_max' for o in data['outside'])


def test_fk_not_converged_exits_1():
    proc = stewart('fk', '1.25', '1.25', '1.25', '1.25', '1.25', '3.0')
    assert proc.returncode == 1
    assert 'did not converge' in proc.stderr and 'Traceback' not in proc.stderr


@pytest.fixture(scope='module')
def bad_config(tmp_path_factory):
    doc = yaml.safe_load((REPO / 'config' / 'ubc_1997.yaml').read_text())
    doc['/**']['ros__parameters']['valve']['underlap_m'] = 0.5
    path = tmp_path_factory.mktemp('cfg') / 'bad_underlap.yaml'
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope='module')
def a_file(tmp_path_factory):
    path = tmp_path_factory.mktemp('file') / 'not_a_dir'
    path.write_text('x')
    return path


BAD_INPUTS = {
    'nan': (['ik', '0', '0', 'nan', '0', '0', '0'], 'Z = nan'),
    'minus inf': (['ik', '0', '0', '-inf', '0', '0', '0'], 'Z = -inf'),
    'inf length': (['fk', '1.25', '1.25', '1.25', '1.25', '1.25', 'inf'], 'L6 = inf'),
    'abc': (['ik', '0', 'abc', '-1', '0', '0', '0'], "'abc'"),
    'five numbers': (['ik', '0', '0', '-1.0501', '0', '0'], 'got 5'),
    'seven lengths': (['fk'] + ['1.25'] * 7, 'got 7'),
    'guess': (['fk'] + ['1.25'] * 6 + ['--guess', '0', '0', 'x', '0', '0', '0'], "'x'"),
    'margin': (['workspace', '--margin', 'nan'], 'nan'),
    'missing config': (['ik', *HOME, '--config', '/nonexistent/dir/preset.yaml'],
                       '/nonexistent/dir/preset.yaml'),
    'bad field': (['ik', *HOME, '--config', '{bad_config}'], 'valve.underlap_m'),
    'unknown preset': (['ik', *HOME, '--preset', 'unknown_name'], 'unknown_name'),
    'both presets': (['ik', *HOME, '--preset', 'ubc_1997', '--config', 'x.yaml'], '--config'),
    'out is a file': (['demo', '--out', '{a_file}'], 'not_a_dir'),
    'experiment option': (['experiment', 'leg-dynamics', '--out', '{a_file}/x',
                           '--duration-s', 'abc'], "'abc'"),
    'trajectory leaves stroke': (['experiment', 'leg-dynamics', '--out', '{tmp}',
                                  '--duration-s', '0.5'], 'leg'),
    'spin tick in lockstep': (['run', '--tick', 'spin', '--duration', '1'], '--tick spin'),
    'priority out of range': (['run', '--realtime-priority', '100'], '100'),
    'priority not a number': (['run', '--realtime-priority', 'high'], "'high'"),
    'cpu not here': (['run', '--realtime-cpus', '4096'], 'CPU 4096'),
    'cpu list malformed': (['run', '--realtime-cpus', '1-'], "'1-'"),
    'cpu latency negative': (['run', '--cpu-latency-us', '-1'], '-1'),
    'rig cpu not here': (['rig', '--cpus', '4096'], 'CPU 4096'),
    'rig cpu latency': (['rig', '--cpu-latency-us', 'low'], "'low'"),
}


@pytest.fixture(scope='module')
def bad_results(bad_config, a_file, tmp_path_factory):
    """All the bad-input commands, run concurrently (each is a fresh interpreter)."""
    tmp = tmp_path_factory.mktemp('out')
    arg_lists = [[a.format(bad_config=bad_config, a_file=a_file, tmp=tmp) for a in args]
                 for args, _ in BAD_INPUTS.values()]
    return dict(zip(BAD_INPUTS, stewart_many(arg_lists)))


@pytest.mark.parametrize('case', list(BAD_INPUTS))
def test_bad_input_exits_2_with_one_line(case, bad_results):
    returncode, stdout, stderr = bad_results[case]
    assert returncode == 2, (stdout, stderr)
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith('stewart: error: ')
    assert BAD_INPUTS[case][1] in lines[0]
    assert 'Traceback' not in stderr


def test_help_documents_exit_status():
    proc = stewart('ik', '--help')
    assert proc.returncode == 0
    assert 'exit status' in proc.stdout.lower() and '--degrees' in proc.stdout


def test_experiment_leg_dynamics(tmp_path):
    out = tmp_path / 'fig4'
    data = stewart_json('experiment', 'leg-dynamics', '--out', out)
    assert data['experiment'] == 'leg-dynamics'
    for name in data['files'].values():
        assert (out / name).is_file()
    assert set(data['shares']['leg_dynamics']) >= {'per_leg', 'max', 'under_10_percent'}


@pytest.mark.ros
@pytest.mark.slow
def test_demo_writes_report_and_summary(tmp_path):
    out = tmp_path / 'demo'
    out.mkdir()
    (out / 'keep.txt').write_text('not ours')
    proc = stewart('demo', '--out', out)
    assert proc.returncode == 0, proc.stderr
    report = out / 'report.md'
    assert proc.stdout.rstrip().splitlines()[-1] == f'report: {report}'
    text = report.read_text()
    images = re.findall(r'!\[[^\]]*\]\(([^)]+)\)', text)
    assert images and all(not Path(p).is_absolute() for p in images)
    for rel in images:
        png = out / rel
        assert png.is_file() and png.read_bytes()[:6] in (b'\x89PNG\r\n', b'GIF89a')
    for heading in ('Home pose', 'Leg lengths at home', 'Workspace', 'Figure 4'):
        assert heading in text
    assert 'cond(J) = 2.970' in text
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['home']['jacobian_condition'] == pytest.approx(2.97, abs=5e-3)
    assert summary['experiments']['leg-dynamics']['experiment'] == 'leg-dynamics'
    assert len(summary['workspace']) == 6
    assert (out / 'keep.txt').read_text() == 'not ours'
    # the main job: the ROS pipeline, recorded as a bag and analysed from it
    assert 'The ROS 2 pipeline, recorded and analysed' in text
    pipe = summary['pipeline']
    assert pipe['offline']['bit_identical'] and pipe['offline']['samples'] == 5000
    assert pipe['analysis']['samples'] == 5000
    # issue 14: sample times from the joint_states stamps, none missed (was 'clock')
    assert pipe['analysis']['time_source'] == 'joint_states'
    assert pipe['analysis']['samples_missed'] == 0
    x_rms = pipe['analysis']['cartesian']['vs_pose_command']['rms'][0]
    assert 1e-3 < x_rms < 0.01                # the x-sine tracks within a few mm, not exactly
    assert (out / 'pipeline' / 'analysis' / 'report.md').is_file()
    info = stewart('bag', 'info', out / 'pipeline' / 'run_bag', '--json')
    counts = {t['name']: t['count'] for t in json.loads(info.stdout)['topics']}
    assert counts['/leg_state'] == counts['/valve_command'] == counts['/clock'] == 5000
    assert counts['/joint_states'] == 5000

    # the main job: every experiment, and the paper's claims with a figure each
    assert "The paper's claims, measured" in text
    ids = {row['id'] for row in summary['claims']}
    assert {'leg-dynamics', 'identify', 'modes', 'x-sine', 'bandwidth-heave', 'p-unstable'} <= ids
    for row in summary['claims']:
        assert (out / row['figure']).is_file(), row
        # a verdict wherever the paper (or the analysis) states a claim; none where it does not
        assert (row['holds'] is None) == row['paper'].startswith('not studied'), row
        # a failing claim says why in one sentence (issue 12)
        assert (row['holds'] is False) == bool(row['why']), row
    # the paper's claims that the model reproduces whatever the preset's reconstruction (the
    # x-sine's 8 mm done-when left this set with the revised valve null of issue 12)
    holds = {row['id'] for row in summary['claims'] if row['holds']}
    assert {'identify', 'modes', 'p-unstable', 'sway-peak', 'bandwidth-single-leg'} <= holds
    links = re.findall(r'\]\(([^)]+\.(?:png|md))\)', text)
    assert links and all((out / rel).is_file() for rel in links)
