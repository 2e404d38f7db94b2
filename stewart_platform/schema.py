# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The one parameter schema: name, type, default, unit, allowed range, description, check.

:class:`Param` describes a parameter and checks a value against it. The platform preset is the
tuple :data:`PRESET_FIELDS`: preset files (``config/*.yaml``) are checked with it
(:func:`stewart_platform.preset.validate_values`), and the ROS nodes declare the same fields,
and their own parameters, from :class:`Param` s (:mod:`stewart_platform.ros.params` builds the
``ParameterDescriptor`` s), so a range is written down exactly once.

A field's ``name`` is its dotted path below ``ros__parameters`` in a preset file, e.g.
``valve.underlap_m``. Array fields have a fixed ``length``; ranges apply element-wise.
"""

import math
from dataclasses import dataclass

from stewart_platform.errors import ParameterError

_INF = math.inf
#: Kinds of parameter.
KINDS = ('float', 'int', 'bool', 'string', 'float_array')


@dataclass(frozen=True)
class Param:
    """One parameter: of a preset (a field of ``config/*.yaml``) or of a node.

    :param name: dotted name, e.g. ``'supply.supply_pressure_pa'`` or ``'rate_hz'``.
    :param kind: one of :data:`KINDS`.
    :param default: value used when none is given; ``None``: required (a preset field), or
        supplied by the node when it declares it (a default that depends on the preset).
    :param unit: SI unit, ``'-'`` when dimensionless.
    :param low: smallest allowed value (element-wise for arrays).
    :param high: largest allowed value.
    :param low_open: ``True`` when ``low`` itself is excluded.
    :param read_only: a node parameter that cannot change after start-up (every preset field).
    :param description: one line for users and for ``ros2 param describe``.
    :param choices: allowed values of a string parameter (empty: any string).
    :param length: required length of a ``float_array`` (0: any non-empty length).
    :param allow_empty: a ``string`` parameter may be empty.
    """

    name: str
    kind: str
    default: object = None
    unit: str = '-'
    low: float = -_INF
    high: float = _INF
    low_open: bool = False
    read_only: bool = False
    description: str = ''
    choices: tuple = ()
    length: int = 0
    allow_empty: bool = False

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f'parameter {self.name}: kind {self.kind!r} not in {KINDS}')

    def allowed(self):
        """Return the allowed values as text, e.g. ``'(0, 100000] kg'`` or ``'one of p, ...'``."""
        if self.kind == 'bool':
            return 'true or false'
        if self.kind == 'string':
            if self.choices:
                return 'one of ' + ', '.join(self.choices)
            return 'a string' if self.allow_empty else 'a non-empty string'
        lo = '(' if self.low_open else '['
        text = f'{lo}{self.low:g}, {self.high:g}]'
        if self.unit and self.unit != '-':
            text += f' {self.unit}'
        if self.kind == 'float_array':
            count = f'{self.length} values' if self.length else 'values'
            text = f'{count}, each in {text}'
        return text

    def _fail(self, value, why):
        raise ParameterError(f'parameter {self.name} = {value!r} {why}; allowed '
                             f'{self.allowed()}', name=self.name, value=value,
                             allowed=self.allowed(), reason=why)

    def _number(self, value, shown):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self._fail(shown, 'is not a number')
        if self.kind == 'int':
            if not float(value).is_integer():
                self._fail(shown, 'is not an integer')
            value = int(value)
        else:
            value = float(value)
        below = value <= self.low if self.low_open else value < self.low
        if not math.isfinite(value) or below or value > self.high:
            self._fail(shown, 'is out of range')
        return value

    def check(self, value):
        """Return ``value`` converted to this parameter's type, or raise ``ParameterError``.

        Integers are accepted for float parameters (and integral floats for int parameters);
        arrays come back as lists of floats.

        :raises stewart_platform.errors.ParameterError: naming the parameter, the value and
            the allowed range.
        """
        if self.kind == 'bool':
            if not isinstance(value, bool):
                self._fail(value, 'is not a bool')
            return value
        if self.kind == 'string':
            if not isinstance(value, str):
                self._fail(value, 'is not a string')
            if self.choices and value not in self.choices:
                self._fail(value, 'is not allowed')
            if not value and not self.allow_empty:
                self._fail(value, 'is empty')
            return value
        if self.kind == 'float_array':
            if isinstance(value, (str, bytes)) or not hasattr(value, '__len__'):
                self._fail(value, 'is not a list of numbers')
            items = list(value)
            if (self.length and len(items) != self.length) or not items:
                self._fail(items, f'has {len(items)} values')
            return [float(self._number(v, items)) for v in items]
        return self._number(value, value)


def _f(name, unit, low=-_INF, high=_INF, low_open=False, default=None, description=''):
    return Param(name, 'float', default, unit, low, high, low_open, True, description)


def _a(name, unit, length, low=-_INF, high=_INF, low_open=False, default=None, description=''):
    return Param(name, 'float_array', default, unit, low, high, low_open, True, description,
                 length=length)


def _i(name, unit, low, high, default=None, description=''):
    return Param(name, 'int', default, unit, low, high, False, True, description)


#: Every field of a platform preset, in the order of ``config/ubc_1997.yaml``.
PRESET_FIELDS = (
    Param('preset_name', 'string', read_only=True, description='name of the preset'),
    # geometry
    _a('geometry.base_joint_x_m', 'm', 6, -20.0, 20.0,
       description='x of the base (ceiling) joints b_i in {b}, legs A..F'),
    _a('geometry.base_joint_y_m', 'm', 6, -20.0, 20.0, description='y of b_i in {b}'),
    _a('geometry.base_joint_z_m', 'm', 6, -20.0, 20.0, description='z of b_i in {b}'),
    _a('geometry.platform_joint_x_m', 'm', 6, -20.0, 20.0,
       description='x of the platform joints p_i in {p}, legs A..F'),
    _a('geometry.platform_joint_y_m', 'm', 6, -20.0, 20.0, description='y of p_i in {p}'),
    _a('geometry.platform_joint_z_m', 'm', 6, -20.0, 20.0, description='z of p_i in {p}'),
    _f('geometry.leg_min_length_m', 'm', 0.0, 50.0, True,
       description='pin-to-pin leg length fully retracted'),
    _f('geometry.leg_max_length_m', 'm', 0.0, 50.0, True,
       description='pin-to-pin leg length fully extended'),
    _a('geometry.home_pose', 'm, rad', 6, -20.0, 20.0,
       description='home pose (x, y, z, roll, pitch, yaw) of {p} in {b}; z < 0: the platform '
                   'hangs'),
    # platform rigid body
    _f('platform.mass_kg', 'kg', 0.0, 1e5, True, description='mass of the moving platform m_p'),
    _a('platform.inertia_kgm2', 'kg m^2', 6, -1e5, 1e5,
       description='inertia about the CoM in {p}: Ixx, Iyy, Izz, Ixy, Ixz, Iyz'),
    _a('platform.com_m', 'm', 3, -20.0, 20.0, description='centre of mass of the platform in {p}'),
    _f('platform.gravity_mps2', 'm/s^2', 0.0, 100.0,
       description='gravity magnitude; gravity acts along -z of {b}'),
    # legs
    _f('leg.cylinder_mass_kg', 'kg', 0.0, 1e4, description='upper cylinder (barrel) mass m_u'),
    _f('leg.cylinder_com_m', 'm', 0.0, 50.0,
       description='distance l_u of the cylinder CoM from the base joint'),
    _f('leg.cylinder_inertia_kgm2', 'kg m^2', 0.0, 1e4,
       description='cylinder inertia about its own CoM, perpendicular to the leg axis'),
    _f('leg.rod_mass_kg', 'kg', 0.0, 1e4, description='lower rod + piston + eye mass m_l'),
    _f('leg.rod_com_m', 'm', 0.0, 50.0,
       description='distance l_l of the rod CoM from the platform joint'),
    _f('leg.rod_inertia_kgm2', 'kg m^2', 0.0, 1e4,
       description='rod inertia about its own CoM, perpendicular to the leg axis'),
    # actuator
    _f('actuator.bore_diameter_m', 'm', 0.0, 2.0, True, description='cylinder bore D'),
    _f('actuator.rod_diameter_m', 'm', 0.0, 2.0, True,
       description='piston rod diameter d (must be smaller than the bore)'),
    _f('actuator.dead_volume_m3', 'm^3', 0.0, 1.0, True,
       description='blind-end volume at full retraction (ports, manifold)'),
    _f('actuator.viscous_friction_nspm', 'N s/m', 0.0, 1e7,
       description='viscous friction B (seal friction)'),
    _f('actuator.coulomb_friction_n', 'N', 0.0, 1e6, default=0.0,
       description='Coulomb (dry) friction force; 0 disables the Stribeck/Coulomb term'),
    _f('actuator.stribeck_velocity_mps', 'm/s', 0.0, 10.0, True, default=0.01,
       description='velocity scale of the smoothed Coulomb/Stribeck friction'),
    _f('actuator.stribeck_ratio', '-', 1.0, 10.0, default=1.0,
       description='breakaway over Coulomb force (1: plain smoothed Coulomb friction)'),
    _f('actuator.end_stop_stiffness_npm', 'N/m', 0.0, 1e10, True, default=5e7,
       description='stiffness of the cylinder end stops (acts only in contact)'),
    _f('actuator.end_stop_damping_nspm', 'N s/m', 0.0, 1e8, default=2e4,
       description='damping of the end stops (acts only in contact, only while closing)'),
    # supply and fluid
    _f('supply.supply_pressure_pa', 'Pa', 0.0, 1e8, True, description='supply pressure P_s'),
    _f('supply.tank_pressure_pa', 'Pa', 0.0, 1e7, description='tank pressure P_t'),
    _f('fluid.density_kgpm3', 'kg/m^3', 0.0, 1e4, True, description='oil density rho'),
    _f('fluid.bulk_modulus_pa', 'Pa', 0.0, 1e11, True, description='effective bulk modulus beta'),
    _f('fluid.laminar_pressure_pa', 'Pa', 0.0, 1e7, True, default=2e5,
       description='p_cr of the laminar regularisation q ~ dp / (dp^2 + p_cr^2)^(1/4)'),
    _f('fluid.pressure_floor_pa', 'Pa', 0.0, 1e6, default=1e4,
       description='lowest blind-end pressure (cavitation floor, near tank pressure)'),
    # valve
    _f('valve.discharge_coefficient', '-', 0.0, 1.0, True, description='orifice C_d'),
    _f('valve.port_width_m', 'm', 0.0, 1.0, True, description='port width (area gradient) w'),
    _f('valve.spool_max_m', 'm', 0.0, 0.1, True, description='spool stroke X_max'),
    _f('valve.underlap_m', 'm', 0.0, 0.01, description='underlap U (0: critically lapped)'),
    _f('valve.natural_frequency_hz', 'Hz', 0.0, 1e4, True,
       description='valve natural frequency omega_e / 2 pi (eq. 30)'),
    _f('valve.damping_ratio', '-', 0.0, 10.0, True, description='valve damping ratio xi_e'),
    _i('valve.dac_bits', 'bit', 1, 32, description='D/A converter resolution'),
    _f('valve.dac_full_scale_v', 'V', 0.0, 1000.0, True,
       description='D/A full scale: +/- this voltage is +/- X_max of spool'),
    # digital control
    _f('control.sample_period_s', 's', 0.0, 1.0, True, description='controller sample period T_s'),
    _i('control.delay_samples', 'samples', 0, 100, description='computation delay'),
    _f('control.kp_p_only_per_m2', '1/m^2', 0.0, 1e6,
       description='usable K_p of plain P control (X_v = K_p A (l_d - l))'),
    _f('control.kp_pressure_feedback_per_m2', '1/m^2', 0.0, 1e6,
       description='K_p of the pressure-feedback law (eq. 39)'),
    # --- sensor calibration of a real rig (issue 9, the hardware bridge): the bridge reads
    # calibrated = gain * raw + offset per channel; the defaults (0, 1) leave the readings as
    # they are. A separate block at the end, so that other additions merge mechanically.
    _a('calibration.length_offset_m', 'm', 6, -0.1, 0.1, default=(0.0,) * 6,
       description='leg length sensors A..F: offset added after the gain (bridge backend)'),
    _a('calibration.length_gain', '-', 6, 0.5, 2.0, default=(1.0,) * 6,
       description='leg length sensors A..F: gain (bridge backend)'),
    _a('calibration.pressure_offset_pa', 'Pa', 6, -1e7, 1e7, default=(0.0,) * 6,
       description='blind-end pressure sensors A..F: offset added after the gain (bridge '
                   'backend)'),
    _a('calibration.pressure_gain', '-', 6, 0.5, 2.0, default=(1.0,) * 6,
       description='blind-end pressure sensors A..F: gain (bridge backend)'),
    _f('calibration.supply_offset_pa', 'Pa', -1e7, 1e7, default=0.0,
       description='supply pressure sensor: offset added after the gain (bridge backend)'),
    _f('calibration.supply_gain', '-', 0.5, 2.0, default=1.0,
       description='supply pressure sensor: gain (bridge backend)'),
)

FIELDS_BY_NAME = {f.name: f for f in PRESET_FIELDS}
