# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Every numeric option of ``stewart`` is bounded, every name checked (issue 15, items 13-15).

The command lines of the issue that hung, crashed with a traceback or accepted nonsense:
each is now one line ``stewart: error: ...`` naming the value, exit status 2, within seconds.
They run in one interpreter (``test/cli_driver.py``, each case with a timeout); the commands
that start ROS processes are stopped before they would (only their checks run). A closed
standard output (``stewart ... | head``) is a real process.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
HOME = ['0', '0', '-1.0501', '0', '0', '0']
L = ['1.25'] * 6
FIXTURE = str(REPO / 'test' / 'fixtures' / 'rosbag2' / 'talker_mcap')


def run_driver(cases, tmp_path, timeout=60):
    """Run ``[argv, ...]`` through ``test/cli_driver.py``: the list of results."""
    spec = tmp_path / 'cases.json'
    spec.write_text(json.dumps([{'argv': [str(a) for a in argv], 'timeout': timeout}
                                for argv in cases]))
    env = dict(os.environ, MPLBACKEND='Agg', PYTHONPATH=str(REPO))
    proc = subprocess.run([sys.executable, str(REPO / 'test' / 'cli_driver.py'), str(spec)],
                          capture_output=True, text=True, env=env, cwd=REPO,
                          timeout=timeout * len(cases) + 120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


def _cases(tmp):
    out = str(tmp / 'o')
    return {
        # hangs (issue item 13) and tracebacks (item 14)
        'fk max-iter 1e9 tol 1e-300': (['fk', *L[:5], '1.3', '--max-iter', '1000000000',
                                        '--tol', '1e-300'], '--max-iter'),
        'fk max-iter 1e30': (['fk', *L, '--max-iter', '1' + '0' * 30], '--max-iter'),
        'play rate 1e-300': (['bag', 'play', FIXTURE, '--rate', '1e-300'], '--rate'),
        'play rate 1e308': (['bag', 'play', FIXTURE, '--rate', '1e308'], '--rate'),
        'play delay 1e308': (['bag', 'play', FIXTURE, '--delay', '1e308'], '--delay'),
        'play start offset 1e308': (['bag', 'play', FIXTURE, '--start-offset', '1e308'],
                                    '--start-offset'),
        'play namespace': (['bag', 'play', FIXTURE, '--namespace', '1rig'], '1rig'),
        'record namespace': (['bag', 'record', out, '--namespace', 'rig one'], 'rig one'),
        'record duration 1e308': (['bag', 'record', out, '--duration', '1e308'], '--duration'),
        'run duration 1e308': (['run', '--duration', '1e308'], '--duration'),
        'run namespace': (['run', '--namespace', '/a//b'], '/a//b'),
        'run frequency 1e308': (['run', '--frequency', '1e308'], '--frequency'),
        'run trajectory rate 1e-300': (['run', '--trajectory-rate', '1e-300'],
                                       '--trajectory-rate'),
        'x-sine kp 1e308': (['experiment', 'x-sine', '--out', out, '--kp-pf', '1e308'],
                            'kp_pf'),
        'leg-dynamics duration 1e308': (['experiment', 'leg-dynamics', '--out', out,
                                         '--duration-s', '1e308'], 'duration_s'),
        'bandwidth settle 1e308': (['experiment', 'bandwidth', '--out', out, '--settle-s',
                                    '1e308'], 'settle_s'),
        'identify duration 1e308': (['experiment', 'identify', '--out', out, '--duration-s',
                                     '1e308'], 'duration_s'),
        'modes payload 1e308': (['experiment', 'modes', '--out', out, '--payload-mass-kg',
                                 '1e308'], 'payload_mass_kg'),
        'bag identify nperseg': (['bag', 'identify', FIXTURE, '--out', out, '--nperseg',
                                  '1e30'], '--nperseg'),
        # accepted nonsense (item 15)
        'fk tol 1e308': (['fk', *L, '--tol', '1e308'], '--tol'),
        'ik position 1e308': (['ik', '0', '0', '-1e308', '0', '0', '0'], 'Z = -1e308'),
        'ik angle': (['ik', '0', '0', '-1.05', '0', '0', '800', '--degrees'], 'YAW = 800'),
        'workspace margin': (['workspace', '--margin', '0.4'], '--margin'),
        'bag info config garbage': (['bag', 'info', FIXTURE, '--config', 'garbage'],
                                    'garbage'),
        'run unknown param': (['run', '--param', 'controller_node:nosuchparam:=1'],
                              'nosuchparam'),
        'run param value': (['run', '--param', 'controller_node:kp_per_m2:=1e9'],
                            'kp_per_m2'),
    }


@pytest.fixture(scope='module')
def results(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('bounds')
    cases = _cases(tmp)
    got = run_driver([argv for argv, _ in cases.values()], tmp)
    return {name: (expect, r) for (name, (_, expect)), r in zip(cases.items(), got)}


@pytest.mark.parametrize('case', list(_cases(Path('/tmp'))))
def test_bad_option_is_one_line_error(results, case):
    expect, r = results[case]
    assert r['status'] == 2, r
    lines = r['stderr'].splitlines()
    assert len(lines) == 1 and lines[0].startswith('stewart: error: '), r
    assert expect in lines[0], lines[0]
    assert 'array(' not in lines[0] and 'np.float' not in lines[0]
    assert r['seconds'] < 30.0, r['seconds']


def test_valid_param_and_namespace_get_as_far_as_starting(tmp_path):
    """The checks refuse only what is wrong: a declared parameter with a good value and a
    good namespace reach the bring-up.
    """
    got = run_driver([['run', '--param', 'controller_node:kp_per_m2:=15.0',
                       '--param', 'plant_node:use_sim_time:=false', '--namespace', '/rig_1'],
                      ['bag', 'play', FIXTURE, '--rate', '0.5', '--namespace', 'rig2/a']],
                     tmp_path)
    assert [r['status'] for r in got] == ['would start', 'would start'], got


def test_run_outputs_and_rates_in_the_users_terms(tmp_path):
    """``--log-dir`` never replaces a file stewart did not write; ``--sync`` with a preset whose
    period would put the trajectory node above its rate limit is refused naming --sync-every.
    """
    logs = tmp_path / 'logs'
    logs.mkdir()
    (logs / 'plant_node.log').write_text('my notes')
    fast = tmp_path / 'fast.yaml'
    text = (REPO / 'config' / 'ubc_1997.yaml').read_text()
    fast.write_text(text.replace('sample_period_s: 0.001', 'sample_period_s: 0.000002'))
    got = run_driver([['run', '--log-dir', logs], ['run', '--sync', '--config', fast],
                      ['run', '--log-dir', tmp_path / 'fresh']], tmp_path)
    assert got[0]['status'] == 2 and 'plant_node.log' in got[0]['stderr'], got[0]
    assert (logs / 'plant_node.log').read_text() == 'my notes'
    assert got[1]['status'] == 2 and '--sync-every' in got[1]['stderr'], got[1]
    assert got[2]['status'] == 'would start', got[2]


def test_closed_stdout_is_not_an_error():
    """``stewart ... | head`` whose reader is gone: exit 0, nothing on stderr."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    proc = subprocess.Popen([sys.executable, '-m', 'stewart_platform.app.cli', 'workspace',
                             '--json'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=env, cwd=REPO)
    proc.stdout.close()                    # the reader has gone before anything is written
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 0, err
    assert err == '', err


def test_describe_error_names_the_file():
    from stewart_platform.app.argtypes import describe_error
    assert describe_error(OSError(5, 'Input/output error', '/dev/sdz1')) == \
        '/dev/sdz1: Input/output error'
    assert describe_error(OSError(5, 'Input/output error')) == 'Input/output error'
    assert '[Errno' not in describe_error(FileNotFoundError(2, 'No such file or directory',
                                                            'x.yaml'))
