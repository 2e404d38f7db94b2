# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Fuzzing the ``stewart`` command, its preset files and its bags (fixed seeds, bounded time).

Three suites of random input, each run through the real command line in one interpreter
(``test/cli_driver.py``: every case with its own timeout; commands that would start ROS
processes stop where they would):

* random command lines, from every subcommand's own options (its argparse actions) and a pool
  of hostile values (1e308, 1e-300, nan, inf, 1e9999, 400 digits, '', unicode digits, ...);
* mutated preset files (a value replaced by a hostile one, a line dropped or doubled, bytes
  flipped, the file cut);
* mutated bags: single bit flips anywhere in an mcap file, bags cut short, corrupt
  ``metadata.yaml``; sqlite3 bags cut and flipped.

Structured random messages on every node's subscriptions: ``test_fuzz_messages.py``.

What every case must do: exit with status 0, 1 or 2 only (never hang, never a traceback,
never an internal error); status 2 with exactly one line ``stewart: error: ...``. A bag is
refused, or reported (incomplete, or with a warning), or gives exactly the result of the
intact bag: never a wrong result with status 0. (sqlite3 has no checksums, so a flipped bit
in its pages can change a value unnoticed: for sqlite3 only the first rules are checked.)
"""

import argparse
import json
import random
import shutil
from pathlib import Path

import numpy as np
import pytest
from test_cli_bounds import run_driver

from stewart_platform.app.bag import synthetic as syn

REPO = Path(__file__).resolve().parent.parent
UBC = REPO / 'config' / 'ubc_1997.yaml'
HOSTILE = ['0', '-0', '1', '-1', '0.5', '2', '1e308', '-1e308', '1e-300', '-1e-300', 'nan',
           'inf', '-inf', '1e9999', '0x10', '', ' ', 'abc', '1,5', '\u0661\u0662', '1e', '-',
           '9' * 400, '1_000', '/', '..', 'a//b', '\x1b[2J', '1e30', '-5']
PRESET_VALUES = ['1e308', '-1e308', '1e-300', '0', 'nan', '.inf', '-.inf', '"140"', 'true',
                 '~', '[1, 2]', '{a: 1}', 'x', '1e9999', "'6.895e6'", '*a', '&a 1', '-1',
                 '[]', '0x10', '1:30']


def _check(case, r):
    """The rules every case must keep (see the module docstring)."""
    assert r['status'] in (0, 1, 2, 'would start'), (case, r['status'], r['stderr'][-2000:])
    assert 'Traceback' not in r['stderr'] and 'internal error' not in r['stderr'], (case, r)
    if r['status'] == 2:
        lines = [ln for ln in r['stderr'].splitlines() if ln.startswith('stewart: error:')]
        others = [ln for ln in r['stderr'].splitlines()
                  if ln and not ln.startswith(('stewart: error:', 'stewart: warning:'))]
        assert len(lines) == 1 and not others, (case, r['stderr'][-2000:])
        assert 'array(' not in lines[0] and 'np.float' not in lines[0], (case, lines[0])


# -- random command lines ----------------------------------------------------------------------

def _options(words):
    """``[(option, nargs, choices), ...]`` and the positionals of ``stewart WORDS``."""
    from stewart_platform.app import cli
    parser = cli.build_parser(list(words))
    for word in words:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[word]
    opts, pos = [], []
    for a in parser._actions:
        if isinstance(a, argparse._HelpAction):
            continue
        if a.option_strings:
            opts.append((a.option_strings[0], a.nargs, a.choices))
        elif not isinstance(a, argparse._SubParsersAction):
            pos.append((a.dest, a.nargs))
    return opts, pos


COMMANDS = [('ik',), ('fk',), ('workspace',), ('experiment', 'leg-dynamics'),
            ('experiment', 'identify'), ('experiment', 'modes'), ('experiment', 'gain-margin'),
            ('experiment', 'bandwidth'), ('experiment', 'x-sine'), ('demo',), ('run',),
            ('bag', 'info'), ('bag', 'record'), ('bag', 'play'), ('bag', 'analyze'),
            ('bag', 'identify'), ('bag', 'reindex')]
#: Commands that run for long with good arguments: each of their cases gets one bad value.
SLOW = {('experiment', n) for n in ('leg-dynamics', 'identify', 'modes', 'gain-margin',
                                    'bandwidth', 'x-sine')} | {('demo',)}
SURELY_BAD = ['nan', 'abc', '1e9999', '-inf', '9' * 400]


def _value(rng, nargs, choices, tmp):
    if choices:
        return [rng.choice(list(choices) + ['nosuchchoice'])]
    if nargs == 0:
        return []
    n = rng.randint(1, 3) if nargs in ('+', '*') else (nargs if isinstance(nargs, int) else 1)
    pool = HOSTILE + [str(tmp / 'x'), str(tmp), 'ubc_1997', str(UBC),
                      str(REPO / 'test' / 'fixtures' / 'rosbag2' / 'talker_mcap')]
    plausible = ['0.01', '0.1', '1', '2', '10', '1e-9', '1.25', '0.3']
    return [rng.choice(plausible if rng.random() < 0.4 else pool) for _ in range(n)]


def cli_cases(seed, count, tmp):
    rng = random.Random(seed)
    cases = []
    for _ in range(count):
        words = rng.choice(COMMANDS)
        opts, pos = _options(words)
        argv = list(words)
        for _, nargs in pos:
            k = rng.randint(0, 7) if nargs == '*' else 1
            plausible = ['1.25', '-1.0501', '0', '0.01', str(tmp / 'out')]
            argv += [rng.choice(plausible if rng.random() < 0.6 else HOSTILE)
                     for _ in range(k)]
        chosen = rng.sample(opts, k=min(len(opts), rng.randint(0, 4)))
        for opt, nargs, choices in chosen:
            argv += [opt] + _value(rng, nargs, choices, tmp)
        if words in SLOW:
            valued = [o for o in opts if o[1] != 0 and not o[2] and o[0] not in
                      ('--preset', '--config', '--out')]
            opt = rng.choice(valued)[0] if valued else '--config'
            argv += [opt, rng.choice(SURELY_BAD)]
            if '--out' not in argv:
                argv += ['--out', str(tmp / 'slow_out')]
        cases.append(argv)
    return cases


def test_random_command_lines(tmp_path):
    cases = cli_cases(seed=20260515, count=220, tmp=tmp_path)
    results = run_driver(cases, tmp_path, timeout=30)
    statuses = {}
    for argv, r in zip(cases, results):
        _check(argv, r)
        statuses[r['status']] = statuses.get(r['status'], 0) + 1
    accepted = sum(n for status, n in statuses.items() if status != 2)
    assert statuses.get(2, 0) > 50 and accepted >= 10, statuses          # both sides covered


# -- mutated presets ---------------------------------------------------------------------------

def preset_variants(seed, count, tmp):
    rng = random.Random(seed)
    text = UBC.read_text()
    lines = text.splitlines()
    valued = [i for i, ln in enumerate(lines) if ':' in ln and not ln.strip().startswith('#')
              and ln.split(':', 1)[1].strip() and not ln.strip().startswith('/**')]
    paths = []
    for k in range(count):
        kind = k % 6
        ls = list(lines)
        if kind == 0:
            i = rng.choice(valued)
            key = ls[i].split(':', 1)[0]
            ls[i] = f'{key}: {rng.choice(PRESET_VALUES)}'
        elif kind == 1:
            del ls[rng.choice(valued)]
        elif kind == 2:
            i = rng.choice(valued)
            ls.insert(i, ls[i])
        out = '\n'.join(ls) + '\n'
        data = out.encode()
        if kind == 3:
            b = bytearray(data)
            for _ in range(rng.randint(1, 4)):
                b[rng.randrange(len(b))] = rng.randrange(256)
            data = bytes(b)
        elif kind == 4:
            data = data[:rng.randrange(len(data))]
        elif kind == 5:
            i = rng.choice(valued)
            key = ls[i].split(':', 1)[0]
            ls[i] = f'{key}: ' + rng.choice(['[' * 50 + ']' * 50, '&x [*x]', '!!python/object '
                                             'x', '1e308 # ' + 'y' * 1000])
            data = ('\n'.join(ls) + '\n').encode()
        path = tmp / f'preset_{k}.yaml'
        path.write_bytes(data)
        paths.append(path)
    return paths


def test_mutated_presets(tmp_path):
    paths = preset_variants(seed=7, count=120, tmp=tmp_path)
    cases = [['ik', '0', '0', '-1.0501', '0', '0', '0', '--config', p] for p in paths]
    cases += [['workspace', '--json', '--config', p] for p in paths[::4]]
    results = run_driver(cases, tmp_path, timeout=30)
    refused = 0
    for argv, r in zip(cases, results):
        _check(argv, r)
        refused += r['status'] == 2
    assert refused > 40, refused


# -- mutated bags ------------------------------------------------------------------------------

def _small_bag(path, storage):
    k = 300
    t = np.arange(k) * 1e-3
    ls = np.zeros((k, 6, 3))
    ls[:, :, 0] = 1.25 + 0.01 * np.sin(2 * np.pi * t)[:, None]
    ls[:, :, 1] = 0.01 * 2 * np.pi * np.cos(2 * np.pi * t)[:, None]
    ls[:, :, 2] = 3e6 + 1e5 * np.sin(2 * np.pi * 3 * t)[:, None]
    u = 0.1 * np.sin(2 * np.pi * 2 * t)[:, None] * np.ones(6)
    diag = [(int(j * 1e8), [{'name': 'plant_node: plant', 'level': 'OK', 'message': 'running',
                              'values': {'timeouts': 0}}]) for j in range(3)]
    syn.write_run_bag(path, 1e-3, ls, u, setpoints=ls[:, :, 0], diagnostics=diag,
                      storage=storage)


_VOLATILE = {'timing_s', 'bag', 'out', 'files', 'path'}


def _stable(obj):
    if isinstance(obj, dict):
        return {k: _stable(v) for k, v in obj.items() if k not in _VOLATILE}
    if isinstance(obj, list):
        return [_stable(v) for v in obj]
    return obj


def bag_variants(seed, storage, tmp, flips, cuts, metas):
    rng = random.Random(seed)
    base = tmp / f'base_{storage}'
    _small_bag(base, storage)
    store = next(p for p in base.iterdir() if p.suffix in ('.mcap', '.db3'))
    data = store.read_bytes()
    variants = []

    def variant(name, content=None, meta=None):
        d = tmp / f'{storage}_{name}'
        shutil.copytree(base, d)
        if content is not None:
            (d / store.name).write_bytes(content)
        if meta is not None:
            (d / 'metadata.yaml').write_bytes(meta)
        variants.append(d)
    for k in range(flips):
        b = bytearray(data)
        pos = rng.randrange(len(b))
        b[pos] ^= 1 << rng.randrange(8)
        variant(f'flip{k}_{pos}', bytes(b))
    for k in range(cuts):
        variant(f'cut{k}', data[:rng.randrange(8, len(data))])
    meta = (base / 'metadata.yaml').read_bytes()
    for k in range(metas):
        b = bytearray(meta)
        how = k % 3
        if how == 0:
            b[rng.randrange(len(b))] = rng.randrange(32, 127)
        elif how == 1:
            b = b.replace(b'message_count: ', b'message_count: 99999999999', 1)
        else:
            b = b[:rng.randrange(len(b))]
        variant(f'meta{k}', meta=bytes(b))
    return base, variants


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_mutated_bags(tmp_path, storage):
    flips = 80 if storage == 'mcap' else 30
    base, variants = bag_variants(3 if storage == 'mcap' else 4, storage, tmp_path, flips,
                                  cuts=10, metas=12)
    def commands(bag, k):
        return [['bag', 'info', bag, '--json'],
                ['bag', 'analyze', bag, '--out', tmp_path / f'an_{k}', '--no-plots', '--json']]
    cases = commands(base, 'base')
    for k, v in enumerate(variants):
        cases += commands(v, k)
    results = run_driver(cases, tmp_path, timeout=30)
    ref_info = json.loads(results[0]['stdout'])
    ref_analysis = _stable(json.loads(results[1]['stdout']))
    assert results[0]['status'] == results[1]['status'] == 0
    tally = {'refused': 0, 'reported': 0, 'same': 0}
    for i in range(2, len(cases), 2):
        info, analysis = results[i], results[i + 1]
        for argv, r in ((cases[i], info), (cases[i + 1], analysis)):
            _check(argv, r)
            assert r['status'] != 1 and r['status'] != 'would start', (argv, r)
        if storage != 'mcap' and '_flip' in str(cases[i][2]):
            continue                                  # no checksums in sqlite3
        if info['status'] == 0:
            d = json.loads(info['stdout'])
            if d['complete'] and not d['warnings']:
                assert {k: v for k, v in d.items() if k != 'path'} == \
                    {k: v for k, v in ref_info.items() if k != 'path'}, cases[i]
                tally['same'] += 1
            else:
                tally['reported'] += 1
        else:
            tally['refused'] += 1
        if analysis['status'] == 0:
            s = json.loads(analysis['stdout'])
            if not s.get('bag_warnings'):
                assert _stable(s) == ref_analysis, cases[i + 1]
    assert tally['refused'] + tally['reported'] > 0, tally
