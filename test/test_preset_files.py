# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Hostile and nonsensical preset files: bounded reading (no hang, no traceback) and the
whole-preset checks that no single field's range can express.

The files that made the loader hang or crash (alias bombs, self-referencing aliases, deep
nesting, huge files) are given to the real ``stewart`` command, with a timeout: one line
``stewart: error: ...``, exit status 2. The rest is checked in process.
"""

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from stewart_platform.errors import PresetError
from stewart_platform.preset import MAX_YAML_BYTES, load_preset, load_yaml_file
from stewart_platform.schema import FIELDS_BY_NAME, PRESET_FIELDS

REPO = Path(__file__).resolve().parent.parent
HOME = ['0', '0', '-1.0501', '0', '0', '0']
UBC = REPO / 'config' / 'ubc_1997.yaml'


def _text():
    return UBC.read_text()


def _subst(old, new):
    text = _text()
    assert text.count(old) == 1, old
    return text.replace(old, new)


def _stewart_all(arg_lists, timeout=60):
    """Run ``stewart ARGS`` for each list at once: ``[(status, stdout, stderr), ...]``; a run
    that exceeds ``timeout`` seconds is killed and reported with status ``'hang'``.
    """
    env = dict(os.environ, MPLBACKEND='Agg', PYTHONPATH=str(REPO))
    procs = [subprocess.Popen([sys.executable, '-m', 'stewart_platform.app.cli', *map(str, a)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                              cwd=REPO) for a in arg_lists]
    out = []
    for proc in procs:
        try:
            o, e = proc.communicate(timeout=timeout)
            out.append((proc.returncode, o, e))
        except subprocess.TimeoutExpired:
            proc.kill()
            o, e = proc.communicate()
            out.append(('hang', o, e))
    return out


@pytest.fixture(scope='module')
def hostile(tmp_path_factory):
    """The files of issue 15 items 13-15 and the ``stewart ik --config FILE`` run of each."""
    d = tmp_path_factory.mktemp('hostile')
    files = {}
    bomb = ['a: &a ["x","x","x","x","x","x","x","x","x"]']
    for i in range(1, 10):
        prev = chr(ord('a') + i - 1)
        cur = chr(ord('a') + i)
        bomb.append(f'{cur}: &{cur} [' + ','.join([f'*{prev}'] * 9) + ']')
    files['alias bomb'] = ('\n'.join(bomb) + '\n', 'alias')
    files['self alias'] = ('&a [*a]\n', 'alias')
    files['deep nesting'] = ('[' * 100000 + ']' * 100000 + '\n', 'nest')
    files['wide list'] = ('/**:\n  ros__parameters:\n    x: [' + '1,' * 30000 + '1]\n',
                          'more than')
    files['mass as a string'] = (_subst('mass_kg: 140.0', 'mass_kg: "140"'),
                                 "platform.mass_kg = '140' is not a number")
    files['control characters'] = (_subst('preset_name: ubc_1997',
                                          'preset_name: "ubc\\x1b[2J\\x07"'), 'preset_name')
    paths = {}
    for name, (text, _) in files.items():
        paths[name] = d / (name.replace(' ', '_') + '.yaml')
        paths[name].write_text(text)
    big = d / 'big.yaml'                      # sparse: 64 GiB that take no disk space
    with open(big, 'wb') as fh:
        fh.truncate(64 << 30)
    paths['huge sparse file'] = big
    files['huge sparse file'] = (None, 'larger than')
    fifo = d / 'fifo.yaml'
    os.mkfifo(fifo)
    paths['fifo'] = fifo
    files['fifo'] = (None, 'not a regular file')
    a_dir = d / 'dir.yaml'
    a_dir.mkdir()
    paths['directory'] = a_dir
    files['directory'] = (None, 'is a directory')
    runs = _stewart_all([['ik', *HOME, '--config', paths[n]] for n in files])
    return {n: (files[n][1], r) for n, r in zip(files, runs)}


CASES = ['alias bomb', 'self alias', 'deep nesting', 'wide list', 'mass as a string',
         'control characters', 'huge sparse file', 'fifo', 'directory']


@pytest.mark.parametrize('case', CASES)
def test_hostile_preset_file_is_one_line_error(hostile, case):
    expect, (status, out, err) = hostile[case]
    assert status == 2, (status, out, err[-2000:])
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith('stewart: error: '), err[-2000:]
    assert expect in lines[0]
    assert 'Traceback' not in err


# -- in process: the loader --------------------------------------------------------------------


@pytest.mark.model
def test_numbers_as_ros_reads_them(tmp_path):
    path = tmp_path / 'n.yaml'
    path.write_text('a: 6.895e6\nb: 1e5\nc: 140\nd: -.5\ne: .inf\nf: "7"\ng: 0x10\nh: 1_000\n'
                    'i: true\nj: 1:30\n')
    doc = load_yaml_file(path)
    assert doc['a'] == 6.895e6 and isinstance(doc['a'], float)
    assert doc['b'] == 1e5 and isinstance(doc['b'], float)
    assert doc['c'] == 140 and isinstance(doc['c'], int)
    assert doc['d'] == -0.5 and doc['e'] == math.inf
    # quoted, hex, underscores and sexagesimal are strings, as ROS reads them
    assert doc['f'] == '7' and doc['g'] == '0x10' and doc['h'] == '1_000' and doc['j'] == '1:30'
    assert doc['i'] is True


@pytest.mark.model
def test_duplicate_keys_and_several_documents_are_refused(tmp_path):
    path = tmp_path / 'dup.yaml'
    path.write_text(_subst('mass_kg: 140.0', 'mass_kg: 140.0\n      mass_kg: 1400.0'))
    with pytest.raises(PresetError, match="duplicate key 'mass_kg'"):
        load_preset(path)
    path.write_text(_text() + '---\n' + _text())
    with pytest.raises(PresetError, match='2 YAML documents'):
        load_preset(path)


@pytest.mark.model
def test_size_bound_is_checked_before_reading(tmp_path):
    path = tmp_path / 'long.yaml'
    path.write_text('# ' + 'x' * MAX_YAML_BYTES + '\n' + _text())
    with pytest.raises(PresetError, match='larger than'):
        load_preset(path)


def _with_value(tmp_path, old, new):
    path = tmp_path / 'p.yaml'
    path.write_text(_subst(old, new))
    return path


@pytest.mark.model
@pytest.mark.parametrize('old,new,field,expect', [
    ('pressure_floor_pa: 1.0e+4', 'pressure_floor_pa: 8.0e+5', 'fluid.pressure_floor_pa',
     None),                                                    # allowed alone (below 1e6) ...
    ('cylinder_com_m: 0.30', 'cylinder_com_m: 40.0', 'leg.cylinder_com_m', 'beyond the leg'),
    ('rod_com_m: 0.35', 'rod_com_m: 1.2', 'leg.rod_com_m', 'beyond the leg'),
    ('leg_max_length_m: 1.55', 'leg_max_length_m: 0.9500000001', 'geometry.leg_max_length_m',
     'by at least'),
])
def test_cross_field_nonsense_is_refused(tmp_path, old, new, field, expect):
    path = _with_value(tmp_path, old, new)
    if expect is None:
        load_preset(path)
        # ... but not above the supply pressure
        path.write_text(_subst(old, new).replace('supply_pressure_pa: 6.895e+6',
                                                 'supply_pressure_pa: 5.0e+5'))
        with pytest.raises(PresetError, match='must be below') as info:
            load_preset(path)
        assert info.value.field == field
        return
    with pytest.raises(PresetError, match=expect) as info:
        load_preset(path)
    assert info.value.field == field


TINY = ['geometry.leg_min_length_m', 'platform.mass_kg', 'actuator.bore_diameter_m',
        'actuator.dead_volume_m3', 'supply.supply_pressure_pa', 'fluid.density_kgpm3',
        'fluid.bulk_modulus_pa', 'valve.port_width_m', 'valve.spool_max_m',
        'valve.natural_frequency_hz', 'control.sample_period_s']


@pytest.mark.model
@pytest.mark.parametrize('name', TINY)
def test_tiny_positive_values_are_out_of_range(name):
    """Periods, masses, strokes, pressures of 1e-300 are positive but not physical."""
    field = FIELDS_BY_NAME[name]
    assert field.low > 0.0 and not field.low_open
    base = load_preset('ubc_1997')
    with pytest.raises(PresetError, match='out of range') as info:
        base.replace(**{name.replace('.', '__'): 1e-300})
    assert info.value.field == name and f'{field.low:g}' in str(info.value)


@pytest.mark.model
def test_every_positive_field_has_a_positive_closed_lower_bound():
    """No field is left open at 0: a lower bound of 0 means 0 itself is allowed and sensible."""
    for field in PRESET_FIELDS:
        if field.kind in ('float', 'float_array'):
            assert not (field.low_open and field.low == 0.0), field.name


@pytest.mark.model
def test_control_characters_in_the_name(tmp_path):
    for name in ('"a\\nb"', '"bell\\x07"', '"' + 'x' * 101 + '"'):
        path = _with_value(tmp_path, 'preset_name: ubc_1997', f'preset_name: {name}')
        with pytest.raises(PresetError) as info:
            load_preset(path)
        assert info.value.field == 'preset_name'
        assert '\x07' not in str(info.value) and '\n' not in str(info.value)
    path = _with_value(tmp_path, 'preset_name: ubc_1997', 'preset_name: "Rig 2 (ÜBC)"')
    assert load_preset(path).name == 'Rig 2 (ÜBC)'


def test_yaml_module_unchanged():
    """The loader does not change PyYAML's own SafeLoader (other code uses it)."""
    assert yaml.safe_load('x: 6.895e6')['x'] == '6.895e6'
