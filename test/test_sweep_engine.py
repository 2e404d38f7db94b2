# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""``stewart sweep`` and its executors, run for real: worker processes killed with SIGKILL, a
sweep process SIGKILLed and resumed, Dask's distributed scheduler on a local cluster (loopback
only), the results table read with pandas, and the command's bad input.
"""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from stewart_sim import sweep

# Not model tests: the oldest-deps venv (make test-oldest) has neither pandas nor psutil.
pd = pytest.importorskip('pandas')
psutil = pytest.importorskip('psutil')

REPO = Path(__file__).resolve().parent.parent
#: Short runs: 1.5 s of x-sine (one period after 0.5 s) and 0.4 s of stability each.
QUICK = {'x_sine_duration_s': 1.5, 'x_sine_settle_s': 0.5, 'stability_duration_s': 0.4}


def _spec(n=8, **extra):
    doc = {'name': 'engine-test', 'probes': ['stability', 'x_sine'], 'options': QUICK,
           'fixed': {'law.kv_per_s': 40.0},
           'grid': {'law.bulk_modulus_ratio': [float(v) for v in np.linspace(0.8, 1.1, n)]}}
    doc.update(extra)
    return doc


def _write(tmp_path, doc, name='spec.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


def _cli(*args):
    env = dict(os.environ, MPLBACKEND='Agg')
    env['PYTHONPATH'] = os.pathsep.join([str(REPO)] + [p for p in [env.get('PYTHONPATH')] if p])
    return [sys.executable, '-m', 'stewart_platform.app.cli', 'sweep', *map(str, args)], env


def _rows(path):
    return max(0, len(Path(path).read_text().splitlines()) - 1) if Path(path).exists() else 0


def _metric_cols(spec):
    return [c for p in spec['probes'] for c in sweep.PROBE_COLUMNS[p]] + \
        list(sweep.RESOLVED_COLUMNS)


def test_killed_sweep_loses_nothing_and_resumes(tmp_path):
    spec_path = _write(tmp_path, _spec(n=10))
    out = tmp_path / 'out'
    cmd, env = _cli(spec_path, '--out', out, '--workers', '2')
    proc = subprocess.Popen(cmd, env=env, cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    table = out / 'results.csv'
    deadline = time.monotonic() + 240
    while _rows(table) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)       # the sweep and its workers, no clean-up
    proc.wait(timeout=30)
    before = table.read_bytes()
    n_before = _rows(table)
    assert 3 <= n_before < 10, f'{n_before} rows when killed'
    res = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    assert f'{n_before} already done' in res.stdout
    after = table.read_bytes()
    assert after.startswith(before)           # the rows written before the kill are untouched
    df = pd.read_csv(table)
    assert sorted(df['run_id']) == list(range(10)) and (df['status'] == 'ok').all()
    # the resumed runs compute what an uninterrupted sweep computes (deterministic)
    ref = sweep.run_point(sweep.validate_spec(_spec(n=10)), sweep.points(
        sweep.validate_spec(_spec(n=10)))[9], 9)
    last = df.set_index('run_id').loc[9]
    for col in ('decay_rate_per_s', 'x_error_amplitude_m', 'static_offset_m'):
        assert last[col] == ref[col]
    assert (out / 'report.md').is_file() and (out / 'sweep_metrics.png').is_file()


def _kill_one_worker_after_first_row(table, parent_pid, killed):
    deadline = time.monotonic() + 240
    while _rows(table) < 1 and time.monotonic() < deadline:
        time.sleep(0.02)
    kids = [p for p in psutil.Process(parent_pid).children()
            if 'spawn_main' in ' '.join(p.cmdline())]   # the workers, not the resource tracker
    if kids:
        kids[0].send_signal(signal.SIGKILL)
        killed.append(kids[0].pid)


def test_local_worker_that_dies_loses_only_its_run(tmp_path):
    spec = sweep.validate_spec(_spec(n=4))
    out = tmp_path / 'local'
    killed = []
    watcher = threading.Thread(target=_kill_one_worker_after_first_row,
                               args=(out / 'results.csv', os.getpid(), killed))
    watcher.start()
    res = sweep.execute(spec, out, workers=2)
    watcher.join()
    assert killed, 'no worker was killed'
    df = pd.read_csv(out / 'results.csv')
    assert res['ok'] == 4 and res['failed'] == 0
    assert sorted(df['run_id']) == list(range(4)) and (df['status'] == 'ok').all()
    assert df['attempts'].max() == 2 and (df['attempts'] == 2).sum() == 1
    retried = df[df['attempts'] == 2]             # done again by another worker
    assert not retried['worker'].str.endswith(f':{killed[0]}').any()


@pytest.fixture(scope='module')
def cluster():
    from distributed import Client, LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host='127.0.0.1',
                      dashboard_address=None) as lc, Client(lc) as client:
        yield lc, client


def test_dask_gives_the_same_table_as_local_cores(tmp_path, cluster):
    lc, client = cluster
    doc = _spec(n=2, random={'n': 2, 'fields': {'sensor.pressure_noise_pa':
                                                {'uniform': [0.0, 2e4]}}})
    spec_path = _write(tmp_path, doc)
    for name, extra in (('dask', ['--scheduler', lc.scheduler_address]),
                        ('local', ['--workers', '2'])):
        cmd, env = _cli(spec_path, '--out', tmp_path / name, *extra)
        res = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True,
                             timeout=900)
        assert res.returncode == 0, res.stderr
    a = sweep.read_results(tmp_path / 'dask' / 'results.csv')
    b = sweep.read_results(tmp_path / 'local' / 'results.csv')
    assert len(a) == 4 and (a['status'] == 'ok').all()
    spec = sweep.validate_spec(doc)
    cols = _metric_cols(spec) + sweep.field_names(spec)
    pd.testing.assert_frame_equal(a[cols], b[cols])          # bit for bit
    dask_pids = set(client.run(os.getpid).values())
    assert {int(w.rsplit(':', 1)[1]) for w in a['worker']} <= dask_pids


def test_dask_worker_that_dies_loses_only_its_run(tmp_path, cluster):
    lc, client = cluster
    spec = sweep.validate_spec(_spec(n=4, name='dask-kill'))
    out = tmp_path / 'dask-kill'
    pids = list(client.run(os.getpid).values())

    def kill():
        deadline = time.monotonic() + 240
        while _rows(out / 'results.csv') < 1 and time.monotonic() < deadline:
            time.sleep(0.02)
        os.kill(pids[0], signal.SIGKILL)

    watcher = threading.Thread(target=kill)
    watcher.start()
    res = sweep.execute(spec, out, scheduler=client)
    watcher.join()
    df = pd.read_csv(out / 'results.csv')
    assert res['ok'] == 4 and sorted(df['run_id']) == list(range(4))
    assert (df['status'] == 'ok').all()
    client.wait_for_workers(2, timeout=60)                  # the nanny restarted it


def test_table_keeps_whole_rows_and_refuses_another_spec(tmp_path):
    spec = sweep.validate_spec(_spec(n=2))
    table, resumed = sweep.prepare_out_dir(tmp_path, spec)
    assert not resumed
    table.append({'run_id': 0, 'status': 'ok', 'attempts': 1})
    with open(tmp_path / 'results.csv', 'a') as fh:
        fh.write('1,ok,,1,0.3')                              # a row cut off by a kill
    table2, resumed = sweep.prepare_out_dir(tmp_path, spec)
    assert resumed and table2.completed() == {0}
    assert (tmp_path / 'results.csv').read_text().endswith('\n')
    with pytest.raises(sweep.SpecError, match='holds a sweep of another spec'):
        sweep.prepare_out_dir(tmp_path, sweep.validate_spec(_spec(n=3)))
    sweep.release(tmp_path)
    held = tmp_path / 'held'
    sweep.prepare_out_dir(held, spec)                       # this process holds its lock
    other = subprocess.run([sys.executable, '-c', 'import sys; from stewart_sim import sweep; '
                            'sweep.prepare_out_dir(sys.argv[1], sweep.validate_spec('
                            '{"grid": {"payload_kg": [0.0]}}))', str(held)],
                           capture_output=True, text=True, timeout=120, cwd=REPO)
    assert other.returncode != 0 and 'in use by another running sweep' in other.stderr
    sweep.release(held)
    stranger = tmp_path / 'other'
    stranger.mkdir()
    (stranger / 'results.csv').write_text('precious\n')
    with pytest.raises(sweep.SpecError, match='not overwriting'):
        sweep.prepare_out_dir(stranger, spec)
    assert (stranger / 'results.csv').read_text() == 'precious\n'


@pytest.mark.parametrize('doc, extra, match', [
    ({'grid': {'fluid.bulk_modulus': [7e8]}}, [], "unknown field 'fluid.bulk_modulus'"),
    ({'grid': {'valve.natural_frequency_hz': [70.0, -3.0]}}, [],
     r'valve.natural_frequency_hz = -3.0 is out of range; allowed \[0.1, 10000\] Hz'),
    ({'grid': {'payload_kg': []}}, [], 'payload_kg: the grid is empty'),
    ({'grid': {'payload_kg': [0.0]}}, ['--scheduler', 'tcp://127.0.0.1:9', '--connect-timeout',
                                       '1'], "cannot reach the Dask scheduler 'tcp://127.0.0"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, doc, extra, match):
    import re
    spec_path = _write(tmp_path, doc)
    cmd, env = _cli(spec_path, '--out', tmp_path / 'out', *extra)
    res = subprocess.run(cmd, env=env, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith('stewart: error: ') and \
        re.search(match, lines[0]), res.stderr
    assert 'Traceback' not in res.stderr and not (tmp_path / 'out' / 'results.csv').exists()
