# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The one parameter schema (stewart_platform.schema.Param): the check every node parameter and
every preset field gets, without ROS.
"""

import math

import pytest

from stewart_platform.errors import ParameterError
from stewart_platform.schema import PRESET_FIELDS, Param

pytestmark = pytest.mark.model


def test_float_accepts_integers_and_checks_the_range():
    p = Param('rate_hz', 'float', 100.0, 'Hz', 0.0, 1e3, low_open=True)
    assert p.check(20) == 20.0 and isinstance(p.check(20), float)
    assert p.check(1e3) == 1e3
    for bad in (0.0, -1.0, 1e3 + 1e-9, math.nan, math.inf):
        with pytest.raises(ParameterError) as err:
            p.check(bad)
        assert err.value.name == 'rate_hz' and err.value.allowed == '(0, 1000] Hz'
        assert 'rate_hz' in str(err.value) and '(0, 1000] Hz' in str(err.value)
    for bad in (True, 'fast', [1.0]):
        with pytest.raises(ParameterError, match='not a number'):
            p.check(bad)


def test_int_bool_string_and_array_checks():
    i = Param('n', 'int', 3, '-', 1, 10)
    assert i.check(4.0) == 4 and isinstance(i.check(4.0), int)
    with pytest.raises(ParameterError, match='not an integer'):
        i.check(4.5)
    b = Param('flag', 'bool', False)
    assert b.check(True) is True
    with pytest.raises(ParameterError):
        b.check(1)
    s = Param('law', 'string', 'p', choices=('p', 'q'))
    assert s.check('q') == 'q'
    with pytest.raises(ParameterError, match='one of p, q'):
        s.check('r')
    with pytest.raises(ParameterError, match='empty'):
        Param('name', 'string', 'x').check('')
    assert Param('path', 'string', '', allow_empty=True).check('') == ''
    a = Param('pose', 'float_array', [0.0] * 6, 'm', -1.0, 1.0, length=6)
    assert a.check([0, 1, 0, 0, 0, 0]) == [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    with pytest.raises(ParameterError, match='has 5 values'):
        a.check([0.0] * 5)
    with pytest.raises(ParameterError, match='out of range'):
        a.check([0.0] * 5 + [2.0])


def test_preset_fields_are_read_only_and_named_once():
    names = [f.name for f in PRESET_FIELDS]
    assert len(names) == len(set(names))
    assert all(f.read_only for f in PRESET_FIELDS)
    mass = dict(zip(names, PRESET_FIELDS))['platform.mass_kg']
    assert mass.allowed() == '[0.1, 100000] kg'
    with pytest.raises(ParameterError, match='out of range'):
        mass.check(2e6)
