# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The default preset against docs/preset.md sections 2-3, and the validation contract.

Every failure of a preset is a :class:`PresetError` (a ``ValueError``) whose message names the
field, the offending value and the allowed range.
"""

import dataclasses
import math

import numpy as np
import pytest
import yaml
from first_reconstruction import first_reconstruction

from stewart_platform import kinematics as kin
from stewart_platform.errors import PresetError
from stewart_platform.preset import Platform, available_presets, load_preset, platform_from_values
from stewart_platform.schema import FIELDS_BY_NAME, PRESET_FIELDS

pytestmark = pytest.mark.model

PSI = 6894.757293168       # Pa
GPM = 3.785411784          # L/min per US gallon per minute


@pytest.fixture(scope='module')
def platform():
    # the first reconstruction: the numbers of docs/preset.md sections 2-6 (issue 12 revised
    # the default preset, section 7; test_preset_revision.py)
    return first_reconstruction()


@pytest.fixture(scope='module')
def values(platform):
    return dict(platform.values)


def _nested(flat):
    """Dotted names -> nested mapping with YAML-friendly lists."""
    tree = {}
    for name, value in flat.items():
        node = tree
        *groups, leaf = name.split('.')
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = list(value) if isinstance(value, tuple) else value
    return tree


def _write(tmp_path, flat, wrapped=True, name='preset.yaml'):
    tree = _nested(flat)
    doc = {'/**': {'ros__parameters': tree}} if wrapped else tree
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


# --------------------------------------------------------------------------- the default preset

def test_default_preset_loads_and_is_listed(platform):
    assert isinstance(platform, Platform)
    assert platform.name == 'ubc_1997'
    assert 'ubc_1997' in available_presets()
    assert set(platform.values) == set(FIELDS_BY_NAME)
    assert load_preset().name == 'ubc_1997'


def test_masses_and_inertias_of_parameters_md_2_1(platform):
    body, legs = platform.body, platform.legs
    assert body.mass == 140.0
    assert legs.m_u + legs.m_l == pytest.approx(15.0)
    assert (legs.m_u, legs.l_u) == (10.0, 0.30)
    assert (legs.m_l, legs.l_l) == (5.0, 0.35)
    np.testing.assert_array_equal(body.p_inertia, np.diag([30.0, 30.0, 35.0]))
    gyration = np.sqrt(np.diag(body.p_inertia) / body.mass)
    assert np.all((gyration > 0.46 - 5e-3) & (gyration < 0.50 + 5e-3))
    np.testing.assert_array_equal(body.p_com, [0.0, 0.0, 0.0])
    assert platform.gravity == 9.81
    np.testing.assert_array_equal(platform.b_gravity, [0.0, 0.0, -9.81])


def test_actuator_of_parameters_md_2_2(platform):
    act, geo = platform.actuator, platform.geometry
    assert (act.bore_diameter, act.rod_diameter) == (0.0381, 0.0254)
    assert act.bore_diameter == pytest.approx(1.5 * 0.0254)
    assert act.bore_area == pytest.approx(1.1401e-3, abs=1e-7)
    assert act.bore_area == pytest.approx(math.pi / 4 * act.bore_diameter ** 2, rel=1e-14)
    assert act.annulus_area == pytest.approx(6.334e-4, abs=1e-7)
    assert act.annulus_area / act.bore_area == pytest.approx(0.556, abs=5e-4)
    assert geo.stroke == pytest.approx(0.60)
    assert (geo.l_min, geo.l_max) == (0.95, 1.55)
    assert act.dead_volume == 5.0e-5
    big_l = act.zero_volume_length(geo.l_min)
    assert big_l == pytest.approx(0.9061, abs=1e-4)
    assert big_l == pytest.approx(geo.l_min - act.dead_volume / act.bore_area, rel=1e-14)
    l_home = kin.leg_lengths(geo, geo.home_pose)
    v0 = act.bore_area * (l_home - big_l)
    np.testing.assert_allclose(v0, 3.920e-4, atol=1e-7)
    np.testing.assert_allclose(v0 / act.bore_area, 0.344, atol=1e-3)     # oil column
    assert act.viscous_friction == 2000.0
    pull, push = act.annulus_area * act.supply_pressure, \
        (act.bore_area - act.annulus_area) * act.supply_pressure
    assert pull == pytest.approx(4.37e3, abs=10)
    assert push == pytest.approx(3.49e3, abs=10)
    # 400 N at 0.2 m/s, about 10 % of the 4.4 kN force capacity
    assert act.viscous_friction * 0.2 == pytest.approx(400.0)
    assert 0.08 < 400.0 / pull < 0.12


def test_supply_and_fluid_of_parameters_md_2_3(platform):
    act = platform.actuator
    assert act.supply_pressure == pytest.approx(1000 * PSI, rel=2e-4)
    assert act.tank_pressure == 0.0
    assert act.density == 870.0
    assert act.bulk_modulus == 0.7e9
    assert act.discharge_coefficient == 0.61


def test_valve_and_gains_of_parameters_md_2_4(platform):
    act, ctl, geo = platform.actuator, platform.control, platform.geometry
    assert act.spool_max == 5.0e-4
    assert act.port_width == pytest.approx(0.03485)
    # rated flow: 15 gpm at 1000 psi valve drop, i.e. P_s / 2 per land
    rated = (act.discharge_coefficient * act.port_width * act.spool_max
             * math.sqrt(2 * (act.supply_pressure / 2) / act.density)) * 6e4      # L/min
    assert rated == pytest.approx(56.8, rel=0.01)
    assert rated == pytest.approx(15 * GPM, rel=0.01)
    assert rated / 6e4 / act.bore_area == pytest.approx(0.82, abs=0.015)      # leg speed m/s
    assert act.underlap == 5.0e-6
    assert act.underlap / act.spool_max == pytest.approx(0.01)
    assert act.omega_e == pytest.approx(440.0, abs=0.5)
    assert act.omega_e == pytest.approx(2 * math.pi * 70.0)
    assert act.valve_damping == 0.7
    assert ctl.sample_period == 1.0e-3 and ctl.delay_samples == 1
    assert act.dac_bits == 12 and isinstance(act.dac_bits, int)
    assert act.dac_full_scale_v == 10.0
    assert act.spool_max / act.dac_full_scale_v == pytest.approx(5e-5)            # m/V
    assert 2 * act.spool_max / 2 ** act.dac_bits == pytest.approx(0.24e-6, abs=5e-9)
    assert (ctl.kp_p_only, ctl.kp_pressure_feedback) == (10.8, 21.6)
    volts_per_m = act.bore_area * act.dac_full_scale_v / act.spool_max
    assert ctl.kp_p_only * volts_per_m == pytest.approx(246.0, abs=1.0)
    assert ctl.kp_pressure_feedback * volts_per_m == pytest.approx(492.0, abs=1.0)
    v0_over_a = 1.25 - act.zero_volume_length(geo.l_min)
    pf_gain = ctl.kp_pressure_feedback * volts_per_m * v0_over_a / act.bulk_modulus * 1e6
    assert pf_gain == pytest.approx(0.242, abs=1e-3)                                # V/MPa


# section 3.2 joint table: angle [deg], b_i, angle, p_i
JOINT_TABLE = [
    (10, (+0.9848, +0.1736), 50, (+0.3535, +0.4213)),
    (110, (-0.3420, +0.9397), 70, (+0.1881, +0.5168)),
    (130, (-0.6428, +0.7660), 170, (-0.5416, +0.0955)),
    (230, (-0.6428, -0.7660), 190, (-0.5416, -0.0955)),
    (250, (-0.3420, -0.9397), 290, (+0.1881, -0.5168)),
    (350, (+0.9848, -0.1736), 310, (+0.3535, -0.4213)),
]


def test_geometry_of_parameters_md_3(platform):
    geo = platform.geometry
    b, p = np.asarray(geo.b_b_i), np.asarray(geo.p_p_i)
    assert b.shape == p.shape == (6, 3)
    np.testing.assert_allclose(np.linalg.norm(b, axis=1), 1.00, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 0.55, atol=1e-9)
    np.testing.assert_array_equal(b[:, 2], 0.0)
    np.testing.assert_array_equal(p[:, 2], 0.0)
    for i, (ab, xy_b, ap, xy_p) in enumerate(JOINT_TABLE):
        np.testing.assert_allclose(b[i, :2], xy_b, atol=1e-4)
        np.testing.assert_allclose(p[i, :2], xy_p, atol=1e-4)
        assert math.degrees(math.atan2(b[i, 1], b[i, 0])) % 360 == pytest.approx(ab, abs=1e-6)
        assert math.degrees(math.atan2(p[i, 1], p[i, 0])) % 360 == pytest.approx(ap, abs=1e-6)
    # frames: {b} and {p} origins at the centroids of their joints
    np.testing.assert_allclose(b.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_allclose(p.mean(axis=0), 0.0, atol=1e-12)
    np.testing.assert_array_equal(geo.home_pose, [0.0, 0.0, -1.0501, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(kin.leg_lengths(geo, geo.home_pose), 1.250, atol=1e-3)


def test_preset_arrays_are_read_only(platform):
    with pytest.raises(ValueError):
        platform.geometry.b_b_i[0, 0] = 2.0
    with pytest.raises(ValueError):
        platform.body.p_inertia[0, 0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        platform.gravity = 1.0


def test_round_trip_through_yaml_with_and_without_ros_wrapper(tmp_path, values):
    for wrapped in (True, False):
        path = _write(tmp_path, values, wrapped=wrapped, name=f'w{wrapped}.yaml')
        plat = load_preset(path)
        assert plat.values == values
        np.testing.assert_array_equal(plat.geometry.b_b_i, load_preset().geometry.b_b_i)
    # as a str path too
    assert load_preset(str(path)).name == 'ubc_1997'


def test_defaults_fill_omitted_optional_fields(values):
    optional = [f for f in PRESET_FIELDS if f.default is not None]
    raw = {k: v for k, v in values.items() if FIELDS_BY_NAME[k].default is None}
    plat = platform_from_values(raw)
    for f in optional:
        assert plat.values[f.name] == f.default


# --------------------------------------------------------------------------- field validation

# (field, element index or None, an out-of-range value)
FIELD_CASES = [
    ('supply.supply_pressure_pa', None, 2.0e8),
    ('supply.supply_pressure_pa', None, 0.0),          # open lower bound
    ('platform.mass_kg', None, -5.0),
    ('platform.com_m', 2, 25.0),
    ('geometry.home_pose', 4, -21.0),
    ('valve.dac_bits', None, 33),
    ('valve.dac_bits', None, 0),
]


def _check_error(err, name, value=None, check_value=True):
    assert isinstance(err, ValueError)
    assert err.field == name
    text = str(err)
    assert name in text
    assert err.allowed is not None and err.allowed in text
    field = FIELDS_BY_NAME[name]
    assert f'{field.low:g}' in err.allowed and f'{field.high:g}' in err.allowed
    if check_value:
        assert repr(value) in text


def _with(values, name, index, value):
    out = dict(values)
    if index is None:
        out[name] = value
    else:
        arr = list(out[name])
        arr[index] = value
        out[name] = arr
    return out


@pytest.mark.parametrize('name,index,value', FIELD_CASES)
def test_out_of_range_value_names_field_value_and_range(tmp_path, values, name, index, value):
    with pytest.raises(PresetError) as info:
        platform_from_values(_with(values, name, index, value))
    _check_error(info.value, name, value)
    assert 'out of range' in str(info.value)
    for wrapped in (True, False):
        with pytest.raises(PresetError) as info:
            load_preset(_write(tmp_path, _with(values, name, index, value), wrapped))
        _check_error(info.value, name, value)


@pytest.mark.parametrize('name,index', [('fluid.bulk_modulus_pa', None),
                                        ('platform.inertia_kgm2', 1),
                                        ('valve.dac_bits', None)])
def test_non_finite_values_are_rejected(tmp_path, values, name, index):
    for bad in (float('nan'), float('inf'), -float('inf')):
        with pytest.raises(PresetError) as info:
            platform_from_values(_with(values, name, index, bad))
        _check_error(info.value, name, check_value=False)
        assert repr(bad) in str(info.value)            # 'nan', 'inf', '-inf'
    path = _write(tmp_path, _with(values, name, index, float('nan')))
    assert '.nan' in path.read_text()
    with pytest.raises(PresetError) as info:
        load_preset(path)
    _check_error(info.value, name, check_value=False)
    assert 'nan' in str(info.value)


@pytest.mark.parametrize('name,index', [('supply.supply_pressure_pa', None),
                                        ('geometry.base_joint_y_m', 3),
                                        ('valve.dac_bits', None)])
def test_strings_and_booleans_are_not_numbers(tmp_path, values, name, index):
    for bad in ('high', True, None):
        with pytest.raises(PresetError) as info:
            platform_from_values(_with(values, name, index, bad))
        _check_error(info.value, name, bad)
        assert 'not a number' in str(info.value)
    with pytest.raises(PresetError) as info:
        load_preset(_write(tmp_path, _with(values, name, index, 'high'), wrapped=False))
    _check_error(info.value, name, 'high')


def test_numbers_are_read_as_ros_reads_them_and_strings_are_refused(tmp_path, values):
    """YAML 1.1 reads 6.895e6 (no exponent sign) as a string; ROS (libyaml in
    rcl_yaml_param_parser) reads an unquoted 6.895e6 as a double and a quoted "6.895e6" as a
    string. The loader reads the file as ROS does; a string for a number field is refused.
    """
    path = _write(tmp_path, values)
    text = path.read_text()
    assert 'supply_pressure_pa: 6895000.0' in text
    path.write_text(text.replace('supply_pressure_pa: 6895000.0', 'supply_pressure_pa: 6.895e6'))
    assert load_preset(path).actuator.supply_pressure == 6.895e6
    for quoted in ('"6.895e6"', "'6.895e6'"):
        path.write_text(text.replace('supply_pressure_pa: 6895000.0',
                                     f'supply_pressure_pa: {quoted}'))
        with pytest.raises(PresetError, match='not a number') as info:
            load_preset(path)
        assert info.value.field == 'supply.supply_pressure_pa'
    with pytest.raises(PresetError, match='not a number'):
        platform_from_values(_with(values, 'supply.supply_pressure_pa', None, '6.895e6'))


def test_int_field_rejects_fractions(values):
    with pytest.raises(PresetError) as info:
        platform_from_values(_with(values, 'valve.dac_bits', None, 12.5))
    _check_error(info.value, 'valve.dac_bits', 12.5)
    assert 'integer' in str(info.value)
    assert platform_from_values(_with(values, 'valve.dac_bits', None, 16.0)).actuator.dac_bits \
        == 16


@pytest.mark.parametrize('name', ['supply.supply_pressure_pa', 'geometry.platform_joint_x_m',
                                  'valve.dac_bits', 'leg.rod_mass_kg'])
def test_missing_required_field(tmp_path, values, name):
    assert FIELDS_BY_NAME[name].default is None
    raw = {k: v for k, v in values.items() if k != name}
    with pytest.raises(PresetError) as info:
        platform_from_values(raw)
    _check_error(info.value, name, check_value=False)
    assert 'missing' in str(info.value) and info.value.value is None
    for wrapped in (True, False):
        with pytest.raises(PresetError, match='missing') as info:
            load_preset(_write(tmp_path, raw, wrapped))
        assert info.value.field == name


@pytest.mark.parametrize('bad', [[0.0] * 5, [0.0] * 7, 0.0, 'zeros'])
def test_array_of_wrong_length_or_type(values, bad):
    with pytest.raises(PresetError) as info:
        platform_from_values(_with(values, 'geometry.base_joint_z_m', None, bad))
    _check_error(info.value, 'geometry.base_joint_z_m', bad)
    assert '6 values' in str(info.value)


def test_string_field(values):
    for bad in ('', 5, None):
        with pytest.raises(PresetError) as info:
            platform_from_values(_with(values, 'preset_name', None, bad))
        assert info.value.field == 'preset_name' and 'preset_name' in str(info.value)


def test_unknown_field(tmp_path, values):
    raw = dict(values, **{'platform.colour': 'red'})
    with pytest.raises(PresetError, match='unknown field') as info:
        platform_from_values(raw)
    assert info.value.field == 'platform.colour' and 'platform.colour' in str(info.value)
    with pytest.raises(PresetError) as info:
        load_preset(_write(tmp_path, raw))
    assert info.value.field == 'platform.colour'


# --------------------------------------------------------------------------- whole-preset checks

def test_rod_not_smaller_than_bore(values):
    for rod in (0.0381, 0.05):
        with pytest.raises(PresetError) as info:
            platform_from_values(_with(values, 'actuator.rod_diameter_m', None, rod))
        assert info.value.field == 'actuator.rod_diameter_m'
        assert repr(rod) in str(info.value) and 'bore' in str(info.value)
        assert info.value.allowed in str(info.value) or '0.0381' in info.value.allowed


def test_tank_not_below_supply(values):
    bad = _with(values, 'supply.tank_pressure_pa', None, 7.0e6)
    with pytest.raises(PresetError) as info:
        platform_from_values(bad)
    assert info.value.field == 'supply.tank_pressure_pa'
    assert '7000000.0' in str(info.value) and 'supply.supply_pressure_pa' in str(info.value)


@pytest.mark.parametrize('l_max', [0.95, 0.9])
def test_l_max_must_exceed_l_min(values, l_max):
    with pytest.raises(PresetError) as info:
        platform_from_values(_with(values, 'geometry.leg_max_length_m', None, l_max))
    assert info.value.field == 'geometry.leg_max_length_m'
    assert repr(l_max) in str(info.value) and 'leg_min_length_m' in str(info.value)


@pytest.mark.parametrize('which', ['base', 'platform'])
def test_two_coinciding_joints(values, which):
    raw = dict(values)
    for axis in 'xyz':
        name = f'geometry.{which}_joint_{axis}_m'
        arr = list(raw[name])
        arr[4] = arr[1]                       # joint E onto joint B
        raw[name] = arr
    with pytest.raises(PresetError, match='coincide') as info:
        platform_from_values(raw)
    assert info.value.field.startswith(f'geometry.{which}_joint')
    assert 'B' in str(info.value) and 'E' in str(info.value)


def test_home_pose_outside_the_stroke(values):
    home = [0.0, 0.0, -1.45, 0.0, 0.0, 0.0]         # legs about 1.62 m > l_max
    with pytest.raises(PresetError, match='outside the stroke') as info:
        platform_from_values(_with(values, 'geometry.home_pose', None, home))
    assert info.value.field == 'geometry.home_pose'
    assert 'leg A' in str(info.value)
    home = [0.0, 0.0, -1.0501, 0.0, 0.0, 0.9]        # yaw 52 deg: legs A, C, E too long
    with pytest.raises(PresetError, match='outside the stroke') as info:
        platform_from_values(_with(values, 'geometry.home_pose', None, home))
    assert 'leg A' in str(info.value)


def test_home_pose_above_the_base(values):
    """The mirrored pose has the same leg lengths; only the hanging one is valid."""
    home = [0.0, 0.0, 1.0501, 0.0, 0.0, 0.0]
    with pytest.raises(PresetError, match='negative') as info:
        platform_from_values(_with(values, 'geometry.home_pose', None, home))
    assert info.value.field == 'geometry.home_pose'
    assert '1.0501' in str(info.value) and info.value.allowed == 'z < 0 m'


def _own_jacobian(b, p, pose):
    """Eq. 3 from plain numpy, to confirm a geometry is singular before relying on it."""
    from scipy.spatial.transform import Rotation
    r = Rotation.from_euler('xyz', pose[3:]).as_matrix() @ np.asarray(p).T
    a = r.T + pose[:3] - b
    n = a / np.linalg.norm(a, axis=1, keepdims=True)
    return np.hstack([n, np.cross(r.T, n)])


def test_singular_at_home_radial_layout(values):
    """Platform joints = 0.55 x base joints: at a pure-z home every leg lies in a plane through
    the z axis, so yaw changes no length (zero Jacobian column): architecturally singular.
    """
    raw = dict(values)
    for axis in 'xy':
        raw[f'geometry.platform_joint_{axis}_m'] = [0.55 * v for v in
                                                   values[f'geometry.base_joint_{axis}_m']]
    raw['geometry.home_pose'] = [0.0, 0.0, -1.1662, 0.0, 0.0, 0.0]
    b = np.column_stack([raw[f'geometry.base_joint_{a}_m'] for a in 'xyz'])
    p = np.column_stack([raw[f'geometry.platform_joint_{a}_m'] for a in 'xyz'])
    jac = _own_jacobian(b, p, np.array(raw['geometry.home_pose']))
    assert np.linalg.cond(jac) > 1e12
    lengths = np.linalg.norm(0.55 * b - b + [0, 0, -1.1662], axis=1)
    assert np.all((lengths > 0.95) & (lengths < 1.55))   # it passes the stroke check
    with pytest.raises(PresetError, match='singular') as info:
        platform_from_values(raw)
    assert info.value.field == 'geometry.home_pose'


def test_singular_at_home_classical_yaw_90(values):
    """The crossed 6-6 layout turned by yaw 90 deg is singular; a longer stroke lets it pass the
    stroke check so that only the Jacobian check can reject it.
    """
    raw = dict(values)
    raw['geometry.leg_max_length_m'] = 1.9
    raw['geometry.home_pose'] = [0.0, 0.0, -1.0501, 0.0, 0.0, math.pi / 2]
    b = np.column_stack([raw[f'geometry.base_joint_{a}_m'] for a in 'xyz'])
    p = np.column_stack([raw[f'geometry.platform_joint_{a}_m'] for a in 'xyz'])
    assert np.linalg.cond(_own_jacobian(b, p, np.array(raw['geometry.home_pose']))) > 1e12
    with pytest.raises(PresetError, match='singular'):
        platform_from_values(raw)
    # just the longer stroke is fine
    platform_from_values(dict(raw, **{'geometry.home_pose': values['geometry.home_pose']}))


def test_unphysical_inertia(values):
    for inertia in ((30.0, 30.0, 70.0, 0.0, 0.0, 0.0),      # triangle inequality violated
                    (30.0, 30.0, 35.0, 40.0, 0.0, 0.0)):    # not positive definite
        with pytest.raises(PresetError) as info:
            platform_from_values(_with(values, 'platform.inertia_kgm2', None, inertia))
        assert info.value.field == 'platform.inertia_kgm2'


# --------------------------------------------------------------------------- files and names

def test_bad_yaml_syntax(tmp_path):
    path = tmp_path / 'broken.yaml'
    path.write_text('/**:\n  ros__parameters:\n    platform: {mass_kg: [1, 2\n')
    with pytest.raises(PresetError, match='not valid YAML'):
        load_preset(path)


def test_yaml_that_is_not_a_mapping(tmp_path):
    path = tmp_path / 'list.yaml'
    path.write_text('- 1\n- 2\n')
    with pytest.raises(PresetError, match='mapping'):
        load_preset(path)


def test_missing_file(tmp_path):
    with pytest.raises(PresetError, match='does not exist') as info:
        load_preset(tmp_path / 'nope.yaml')
    assert isinstance(info.value, ValueError)


def test_unknown_preset_name():
    with pytest.raises(PresetError, match='unknown preset') as info:
        load_preset('no_such_platform')
    assert 'no_such_platform' in str(info.value) and 'ubc_1997' in str(info.value)


# --------------------------------------------------------------------------- Platform.replace

def test_replace_returns_a_new_validated_platform(platform):
    heavier = platform.replace(platform__mass_kg=220.0, platform__com_m=(0.0, 0.0, -0.25))
    assert heavier is not platform
    assert heavier.body.mass == 220.0 and platform.body.mass == 140.0
    np.testing.assert_array_equal(heavier.body.p_com, [0.0, 0.0, -0.25])
    assert heavier.values['platform.mass_kg'] == 220.0
    assert platform.values['platform.mass_kg'] == 140.0
    np.testing.assert_array_equal(heavier.geometry.b_b_i, platform.geometry.b_b_i)
    smaller = platform.replace(actuator__bore_diameter_m=0.05)
    assert smaller.actuator.bore_area == pytest.approx(math.pi / 4 * 0.05 ** 2)


def test_replace_validates(platform):
    with pytest.raises(PresetError) as info:
        platform.replace(platform__mass_kg=-1.0)
    _check_error(info.value, 'platform.mass_kg', -1.0)
    with pytest.raises(PresetError) as info:
        platform.replace(platform__mass_kg=float('nan'))
    assert info.value.field == 'platform.mass_kg'
    with pytest.raises(PresetError, match='bore'):
        platform.replace(actuator__rod_diameter_m=0.04)
    with pytest.raises(PresetError, match='unknown') as info:
        platform.replace(platform__colour='red')
    assert info.value.field == 'platform.colour'
    assert platform.body.mass == 140.0
