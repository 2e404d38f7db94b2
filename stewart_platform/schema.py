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
    :param integer_text: a ``string`` parameter takes an integer as its decimal text (the
        command line's ``-p name:=1`` gives an integer).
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
    integer_text: bool = False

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
            if self.integer_text and isinstance(value, int) and not isinstance(value, bool):
                value = str(value)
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
    _f('geometry.leg_min_length_m', 'm', 0.01, 50.0,
       description='pin-to-pin leg length fully retracted'),
    _f('geometry.leg_max_length_m', 'm', 0.01, 50.0,
       description='pin-to-pin leg length fully extended'),
    _a('geometry.home_pose', 'm, rad', 6, -20.0, 20.0,
       description='home pose (x, y, z, roll, pitch, yaw) of {p} in {b}; z < 0: the platform '
                   'hangs'),
    # platform rigid body
    _f('platform.mass_kg', 'kg', 0.1, 1e5, description='mass of the moving platform m_p'),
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
    _f('actuator.bore_diameter_m', 'm', 1e-3, 2.0, description='cylinder bore D'),
    _f('actuator.rod_diameter_m', 'm', 1e-3, 2.0,
       description='piston rod diameter d (must be smaller than the bore)'),
    _f('actuator.dead_volume_m3', 'm^3', 1e-9, 1.0,
       description='blind-end volume at full retraction (ports, manifold)'),
    _f('actuator.viscous_friction_nspm', 'N s/m', 0.0, 1e7,
       description='viscous friction B (seal friction)'),
    _f('actuator.coulomb_friction_n', 'N', 0.0, 1e6, default=0.0,
       description='Coulomb (dry) friction force; 0 disables the Stribeck/Coulomb term'),
    _f('actuator.stribeck_velocity_mps', 'm/s', 1e-5, 10.0, default=0.01,
       description='velocity scale of the smoothed Coulomb/Stribeck friction'),
    _f('actuator.stribeck_ratio', '-', 1.0, 10.0, default=1.0,
       description='breakaway over Coulomb force (1: plain smoothed Coulomb friction)'),
    _f('actuator.end_stop_stiffness_npm', 'N/m', 1e3, 1e10, default=5e7,
       description='stiffness of the cylinder end stops (acts only in contact)'),
    _f('actuator.end_stop_damping_nspm', 'N s/m', 0.0, 1e8, default=2e4,
       description='damping of the end stops (acts only in contact, only while closing)'),
    # supply and fluid
    _f('supply.supply_pressure_pa', 'Pa', 1e5, 1e8, description='supply pressure P_s'),
    _f('supply.tank_pressure_pa', 'Pa', 0.0, 1e7, description='tank pressure P_t'),
    _f('fluid.density_kgpm3', 'kg/m^3', 100.0, 1e4, description='oil density rho'),
    _f('fluid.bulk_modulus_pa', 'Pa', 1e7, 1e11, description='effective bulk modulus beta'),
    _f('fluid.laminar_pressure_pa', 'Pa', 100.0, 1e7, default=2e5,
       description='p_cr of the laminar regularisation q ~ dp / (dp^2 + p_cr^2)^(1/4)'),
    _f('fluid.pressure_floor_pa', 'Pa', 0.0, 1e6, default=1e4,
       description='lowest blind-end pressure (cavitation floor, near tank pressure)'),
    # valve
    _f('valve.discharge_coefficient', '-', 0.01, 1.0, description='orifice C_d'),
    _f('valve.port_width_m', 'm', 1e-5, 1.0, description='port width (area gradient) w'),
    _f('valve.spool_max_m', 'm', 1e-6, 0.1, description='spool stroke X_max'),
    _f('valve.underlap_m', 'm', 0.0, 0.01, description='underlap U (0: critically lapped)'),
    _f('valve.natural_frequency_hz', 'Hz', 0.1, 1e4,
       description='valve natural frequency omega_e / 2 pi (eq. 30)'),
    _f('valve.damping_ratio', '-', 0.01, 10.0, description='valve damping ratio xi_e'),
    _i('valve.dac_bits', 'bit', 1, 32, description='D/A converter resolution'),
    _f('valve.dac_full_scale_v', 'V', 0.01, 1000.0,
       description='D/A full scale: +/- this voltage is +/- X_max of spool'),
    # digital control
    _f('control.sample_period_s', 's', 1e-6, 1.0, description='controller sample period T_s'),
    _i('control.delay_samples', 'samples', 0, 100, description='computation delay'),
    _f('control.kp_p_only_per_m2', '1/m^2', 0.0, 1e6,
       description='usable K_p of plain P control (X_v = K_p A (l_d - l))'),
    _f('control.kp_pressure_feedback_per_m2', '1/m^2', 0.0, 1e6,
       description='K_p of the pressure-feedback law (eq. 39)'),
    # -- fidelity parts (issue 12); every default switches its part off and keeps the plant as
    # it was, bit for bit. docs/preset.md section 7 derives the values of config/ubc_1997.yaml.
    _f('valve.leakage_conductance_m3pspa', 'm^3/(s Pa)', 0.0, 1e-9, default=0.0,
       description='laminar leakage across the radial clearance of each land, q = C_l dp '
                   '(0: none)'),
    _f('valve.max_spool_velocity_mps', 'm/s', 0.0, 100.0, default=0.0,
       description='spool slew-rate limit (pilot-stage flow saturation); 0: none'),
    _f('valve.max_flow_m3ps', 'm^3/s', 0.0, 1.0, default=0.0,
       description='flow saturation of the main stage, |Q| <= Q_max; 0: none'),
    Param('valve.quantise_command', 'bool', False, '-', read_only=True,
          description='quantise the spool command to valve.dac_bits over +/- full scale'),
    _f('fluid.line_volume_m3', 'm^3', 0.0, 1.0, default=0.0,
       description='oil volume of the line between the valve and the blind end (0: valve on '
                   'the cylinder)'),
    _f('fluid.air_fraction', '-', 0.0, 0.5, default=0.0,
       description='entrained (undissolved) air volume fraction at atmospheric pressure; with it '
                   'fluid.bulk_modulus_pa is the pure oil modulus'),
    _f('fluid.air_polytropic_exponent', '-', 1.0, 1.4, default=1.4,
       description='polytropic exponent of the entrained air (1 isothermal, 1.4 adiabatic)'),
    _f('fluid.atmospheric_pressure_pa', 'Pa', 1e3, 1e6, default=101325.0,
       description='absolute pressure of gauge zero (the air law uses absolute pressure)'),
    _f('fluid.bulk_modulus_pressure_coefficient', '-', 0.0, 20.0, default=0.0,
       description='d beta / dP of the oil: beta_oil(P) = beta + k P (0: constant)'),
    Param('fluid.uncompressed_volume', 'bool', False, '-', read_only=True,
          description='eq. 20/24: divide by V_u = V / (1 - P_c / beta), as the paper writes, '
                      'instead of the chamber volume V'),
    _f('actuator.joint_viscous_friction_nmsprad', 'N m s/rad', 0.0, 1e5, default=0.0,
       description='viscous friction of each leg joint (base and platform), on the joint '
                   'rotation rate'),
    _f('actuator.joint_coulomb_friction_nm', 'N m', 0.0, 1e5, default=0.0,
       description='smoothed Coulomb friction torque of each leg joint; 0: none'),
    _f('actuator.joint_friction_rate_radps', 'rad/s', 1e-6, 10.0, default=0.01,
       description='rotation-rate scale of the smoothed joint Coulomb friction'),
    Param('supply.dynamic', 'bool', False, '-', read_only=True,
          description='shared supply with pump, accumulator, relief valve and line resistance '
                      '(false: constant P_s at every valve)'),
    _f('supply.pump_max_flow_m3ps', 'm^3/s', 1e-15, 1.0, default=1e-3,
       description='pressure-compensated pump: full flow up to P_s - band, none at P_s'),
    _f('supply.compensator_band_pa', 'Pa', 100.0, 1e7, default=3e5,
       description='pressure band over which the compensator cuts the pump flow to zero'),
    _f('supply.accumulator_volume_m3', 'm^3', 0.0, 1.0, default=0.0,
       description='accumulator gas volume at precharge (0: no accumulator)'),
    _f('supply.accumulator_precharge_pa', 'Pa', 1e3, 1e8, default=4.5e6,
       description='accumulator gas precharge pressure (gauge)'),
    _f('supply.accumulator_polytropic_exponent', '-', 1.0, 1.4, default=1.4,
       description='polytropic exponent of the accumulator gas (1 isothermal, 1.4 adiabatic)'),
    _f('supply.relief_pressure_pa', 'Pa', 1e4, 1e8, default=7.6e6,
       description='relief valve cracking pressure (gauge)'),
    _f('supply.relief_conductance_m3pspa', 'm^3/(s Pa)', 1e-15, 1e-6, default=2e-9,
       description='relief valve flow per Pa above cracking'),
    _f('supply.line_resistance_pa_s_pm3', 'Pa s/m^3', 1.0, 1e12, default=2e8,
       description='laminar resistance of the pressure line from the pump to the valves'),
    _f('supply.manifold_volume_m3', 'm^3', 1e-7, 1.0, default=5e-4,
       description='oil volume of the hose and manifold at the valves (with the annuli)'),
    _f('sensors.length_noise_m', 'm', 0.0, 1.0, default=0.0,
       description='standard deviation of the white length-measurement noise'),
    _a('sensors.length_offset_m', 'm', 6, -1.0, 1.0, default=(0.0,) * 6,
       description='length-measurement offset per leg A..F'),
    _a('sensors.length_gain', '-', 6, 0.5, 2.0, default=(1.0,) * 6,
       description='length-measurement gain per leg A..F'),
    _i('sensors.length_bits', 'bit', 0, 32, default=0,
       description='A/D resolution of the length transducer (0: not quantised)'),
    _f('sensors.length_full_scale_m', 'm', 1e-3, 50.0, default=2.0,
       description='length transducer range [0, full scale]'),
    _f('sensors.pressure_noise_pa', 'Pa', 0.0, 1e7, default=0.0,
       description='standard deviation of the white pressure-measurement noise'),
    _a('sensors.pressure_offset_pa', 'Pa', 6, -1e7, 1e7, default=(0.0,) * 6,
       description='pressure-measurement offset per leg A..F'),
    _a('sensors.pressure_gain', '-', 6, 0.5, 2.0, default=(1.0,) * 6,
       description='pressure-measurement gain per leg A..F'),
    _i('sensors.pressure_bits', 'bit', 0, 32, default=0,
       description='A/D resolution of the pressure transducer (0: not quantised)'),
    _f('sensors.pressure_full_scale_pa', 'Pa', 1e3, 1e9, default=2e7,
       description='pressure transducer range [0, full scale]'),
    _i('sensors.seed', '-', 0, 2 ** 31 - 1, default=0,
       description='seed of the measurement-noise generator'),
    _f('actuator.friction_smoothing_velocity_mps', 'm/s', 0.0, 10.0, default=0.0,
       description='velocity of the tanh that smooths the Coulomb step (0: '
                   'actuator.stribeck_velocity_mps, which then also sets the Stribeck decay)'),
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
