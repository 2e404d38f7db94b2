# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Platform presets: frozen dataclasses and the YAML loader that validates them.

A preset file uses the ROS parameter-file layout (``/**: ros__parameters: ...``, nested groups) so
the same file configures the nodes. :func:`load_preset` accepts a preset name (a file in
``config/``) or a path; every field is checked against
:data:`stewart_platform.schema.PRESET_FIELDS` and the geometry is checked as a whole (six distinct
joints, home inside the stroke, non-singular Jacobian).

Frames: {b} base at the centroid of the ceiling joints, z up; {p} platform at the centroid of its
joints. Arrays of legs are ``(6,)`` or ``(6, 3)``, legs A..F in the order of the preset's joint
table.
"""

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from stewart_platform.conventions import LEG_NAMES
from stewart_platform.errors import ParameterError, PresetError
from stewart_platform.schema import FIELDS_BY_NAME, PRESET_FIELDS

DEFAULT_PRESET = 'ubc_1997'
#: Longest ``preset_name`` [characters].
MAX_NAME_LENGTH = 100
#: Shortest stroke ``l_max - l_min`` of a preset [m].
MIN_STROKE_M = 1e-3
#: Smallest principal moment of inertia of the platform [kg m^2].
MIN_PRINCIPAL_INERTIA = 1e-4


def _frozen_array(values, shape=None):
    arr = np.array(values, dtype=np.float64)
    if shape is not None:
        arr = arr.reshape(shape)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class Geometry:
    """Joint layout and stroke of the six legs.

    :param b_b_i: base joints in {b}, shape (6, 3) [m].
    :param p_p_i: platform joints in {p}, shape (6, 3) [m].
    :param l_min: fully retracted pin-to-pin length [m].
    :param l_max: fully extended pin-to-pin length [m].
    :param home_pose: (x, y, z, roll, pitch, yaw) of {p} in {b}, shape (6,) [m, rad].
    """

    b_b_i: np.ndarray
    p_p_i: np.ndarray
    l_min: float
    l_max: float
    home_pose: np.ndarray

    @property
    def stroke(self):
        """Usable stroke ``l_max - l_min`` [m]."""
        return self.l_max - self.l_min


@dataclass(frozen=True, eq=False)
class RigidBody:
    """The moving platform (and anything rigidly fixed to it).

    :param mass: [kg].
    :param p_inertia: inertia about the CoM, in {p} axes, shape (3, 3) [kg m^2].
    :param p_com: centre of mass in {p}, shape (3,) [m].
    """

    mass: float
    p_inertia: np.ndarray
    p_com: np.ndarray


@dataclass(frozen=True)
class LegBodies:
    """A leg as two slender bodies: the upper cylinder (on the base joint) and the lower rod.

    :param m_u: cylinder mass [kg].
    :param l_u: cylinder CoM distance from the base joint [m].
    :param i_u: cylinder inertia about its CoM, perpendicular to the axis [kg m^2].
    :param m_l: rod mass [kg].
    :param l_l: rod CoM distance from the platform joint [m].
    :param i_l: rod inertia about its CoM, perpendicular to the axis [kg m^2].
    """

    m_u: float
    l_u: float
    i_u: float
    m_l: float
    l_l: float
    i_l: float


@dataclass(frozen=True)
class Actuator:
    """Cylinder, supply, fluid and valve of one leg (the same on all six).

    Derived quantities are properties: bore area ``A``, annulus area ``a``, the length ``L`` at
    which the blind chamber's volume would be zero, and ``omega_e`` in rad/s.
    """

    bore_diameter: float
    rod_diameter: float
    dead_volume: float
    viscous_friction: float
    supply_pressure: float
    tank_pressure: float
    density: float
    bulk_modulus: float
    discharge_coefficient: float
    port_width: float
    spool_max: float
    underlap: float
    valve_frequency_hz: float
    valve_damping: float
    dac_bits: int
    dac_full_scale_v: float
    laminar_pressure: float = 2e5
    pressure_floor: float = 1e4
    coulomb_friction: float = 0.0
    stribeck_velocity: float = 0.01
    stribeck_ratio: float = 1.0
    end_stop_stiffness: float = 5e7
    end_stop_damping: float = 2e4
    leakage_conductance: float = 0.0
    max_spool_velocity: float = 0.0
    max_flow: float = 0.0
    quantise_command: bool = False
    line_volume: float = 0.0
    air_fraction: float = 0.0
    air_exponent: float = 1.4
    atmospheric_pressure: float = 101325.0
    bulk_modulus_slope: float = 0.0
    uncompressed_volume: bool = False
    joint_viscous_friction: float = 0.0
    joint_coulomb_friction: float = 0.0
    joint_friction_rate: float = 0.01
    friction_smoothing_velocity: float = 0.0

    @property
    def bore_area(self):
        """Blind-end piston area A [m^2]."""
        return math.pi / 4.0 * self.bore_diameter ** 2

    @property
    def annulus_area(self):
        """Rod-side annulus area a [m^2]."""
        return self.bore_area - math.pi / 4.0 * self.rod_diameter ** 2

    @property
    def omega_e(self):
        """Valve natural frequency [rad/s]."""
        return 2.0 * math.pi * self.valve_frequency_hz

    def zero_volume_length(self, l_min):
        """Leg length L at which the blind chamber volume would be zero [m]: l_min - V_dead / A."""
        return l_min - self.dead_volume / self.bore_area


@dataclass(frozen=True)
class Supply:
    """The shared hydraulic supply of the six legs (``supply.dynamic``; see docs/preset.md 7).

    A pressure-compensated pump (full flow ``pump_max_flow`` up to ``P_s - compensator_band``,
    none at ``P_s``) and a relief valve at the pump, a laminar line resistance to the valves'
    manifold, whose oil volume (hose, manifold) and gas accumulator (precharge volume and
    pressure, polytropic exponent; none when the volume is 0) are its compliance.
    Pressures are gauge [Pa], volumes [m^3], flows [m^3/s].
    """

    dynamic: bool = False
    pump_max_flow: float = 1e-3
    compensator_band: float = 3e5
    accumulator_volume: float = 0.0
    accumulator_precharge: float = 4.5e6
    accumulator_exponent: float = 1.4
    relief_pressure: float = 7.6e6
    relief_conductance: float = 2e-9
    line_resistance: float = 2e8
    manifold_volume: float = 5e-4


@dataclass(frozen=True, eq=False)
class Sensors:
    """Length and pressure transducers of the six legs (:mod:`stewart_platform.sensors`).

    Per channel ``measured = quantise(gain * true + offset + noise)``; arrays (6,), legs A..F.
    A resolution of 0 bits is no quantisation; a noise of 0 none.
    """

    length_noise: float = 0.0
    length_offset: tuple = (0.0,) * 6
    length_gain: tuple = (1.0,) * 6
    length_bits: int = 0
    length_full_scale: float = 2.0
    pressure_noise: float = 0.0
    pressure_offset: tuple = (0.0,) * 6
    pressure_gain: tuple = (1.0,) * 6
    pressure_bits: int = 0
    pressure_full_scale: float = 2e7
    seed: int = 0

    @property
    def active(self):
        """``True`` when any channel differs from a perfect sensor."""
        return bool(self.length_noise or self.pressure_noise or self.length_bits
                    or self.pressure_bits or any(self.length_offset)
                    or any(self.pressure_offset) or any(g != 1.0 for g in self.length_gain)
                    or any(g != 1.0 for g in self.pressure_gain))


@dataclass(frozen=True)
class ControlDefaults:
    """Digital control defaults of the preset."""

    sample_period: float
    delay_samples: int
    kp_p_only: float
    kp_pressure_feedback: float


@dataclass(frozen=True, eq=False)
class Platform:
    """A complete platform preset.

    :param name: preset name.
    :param geometry: :class:`Geometry`.
    :param body: the platform :class:`RigidBody`.
    :param legs: :class:`LegBodies`.
    :param gravity: magnitude [m/s^2]; the gravity vector is (0, 0, -gravity) in {b}.
    :param actuator: :class:`Actuator`.
    :param control: :class:`ControlDefaults`.
    :param values: the validated flat field values, dotted name -> value.
    :param supply: the shared :class:`Supply` (``supply.dynamic`` false: constant P_s).
    :param sensors: the :class:`Sensors` of the legs (perfect by default).
    """

    name: str
    geometry: Geometry
    body: RigidBody
    legs: LegBodies
    gravity: float
    actuator: Actuator
    control: ControlDefaults
    values: dict
    supply: Supply = Supply()
    sensors: Sensors = Sensors()

    @property
    def b_gravity(self):
        """Gravity vector in {b}, shape (3,) [m/s^2]."""
        return np.array([0.0, 0.0, -self.gravity])

    def replace(self, **overrides):
        """Return a copy with dotted fields overridden, validated like a file.

        :param overrides: dotted names with ``__`` for ``.``, e.g. ``platform__mass_kg=220.0``.
        """
        values = dict(self.values)
        for key, value in overrides.items():
            name = key.replace('__', '.')
            if name not in FIELDS_BY_NAME:
                raise PresetError(f'unknown preset field {name!r}', field=name)
            values[name] = value
        return platform_from_values(values, source=f'{self.name} (overridden)')


def config_dir():
    """Return the directory that holds the preset YAML files.

    Looked up in order: ``$STEWART_CONFIG_DIR``; the source tree (``config/`` beside the package);
    the ament share directory ``share/stewart_platform/config`` of an installed prefix.
    """
    env = os.environ.get('STEWART_CONFIG_DIR')
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    candidates = [here.parent / 'config']
    for parent in here.parents:
        candidates.append(parent / 'share' / 'stewart_platform' / 'config')
    import sys
    candidates.append(Path(sys.prefix) / 'share' / 'stewart_platform' / 'config')
    for cand in candidates:
        if (cand / f'{DEFAULT_PRESET}.yaml').is_file():
            return cand
    raise PresetError('cannot find the preset directory config/ (set STEWART_CONFIG_DIR)')


def available_presets():
    """Names of the presets shipped in :func:`config_dir`."""
    return sorted(p.stem for p in config_dir().glob('*.yaml'))


#: Largest YAML file read (a preset is a few kB; ``metadata.yaml`` of a bag a few tens) [bytes].
MAX_YAML_BYTES = 1 << 20
#: Deepest nesting of mappings and sequences in a YAML file read.
MAX_YAML_DEPTH = 16
#: Most scalars in a YAML file read.
MAX_YAML_SCALARS = 20000

# ROS reads parameter files with libyaml (rcl_yaml_param_parser): an unquoted scalar is a bool,
# an integer or a double whenever it parses as one (6.895e6 included, which YAML 1.1 resolvers
# read as a string), and a quoted scalar is always a string.
_INT_RE = r'^[-+]?[0-9]+$'
_FLOAT_RE = (r'^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?'
             r'|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$')


#: libyaml's parser when PyYAML was built with it (about ten times faster), else PyYAML's own.
_BASE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


class _RosYamlLoader(_BASE_LOADER):
    """SafeLoader with ROS's number rules (see above); no aliases reach it (see
    :func:`load_yaml_file`).
    """


def _ros_resolvers():
    import re
    resolvers = {}
    for first, entries in yaml.SafeLoader.yaml_implicit_resolvers.items():
        kept = [(tag, rx) for tag, rx in entries
                if tag not in ('tag:yaml.org,2002:int', 'tag:yaml.org,2002:float')]
        if kept:
            resolvers[first] = kept
    for tag, rx, firsts in (('tag:yaml.org,2002:int', _INT_RE, '-+0123456789'),
                            ('tag:yaml.org,2002:float', _FLOAT_RE, '-+.0123456789')):
        for first in firsts:
            resolvers.setdefault(first, []).append((tag, re.compile(rx)))
    return resolvers


_RosYamlLoader.yaml_implicit_resolvers = _ros_resolvers()


def _construct_int(loader, node):
    return int(loader.construct_scalar(node), 10)


def _construct_float(loader, node):
    text = loader.construct_scalar(node)
    low = text.lower()
    if low.endswith('.inf'):
        return -math.inf if low.startswith('-') else math.inf
    if low == '.nan':
        return math.nan
    return float(text)


_RosYamlLoader.add_constructor('tag:yaml.org,2002:int', _construct_int)
_RosYamlLoader.add_constructor('tag:yaml.org,2002:float', _construct_float)


def _yaml_failure(label, exc):
    mark = getattr(exc, 'problem_mark', None) or getattr(exc, 'context_mark', None)
    where = f' at line {mark.line + 1}' if mark is not None else ''
    problem = getattr(exc, 'problem', None)
    why = f' ({" ".join(str(problem).split())[:100]})' if problem else ''
    return f'{label}: not valid YAML{where}{why}'


def _check_yaml_events(text, label, max_depth, max_scalars, error):
    """Walk the YAML event stream (no recursion, nothing built): refuse aliases and anchors,
    nesting deeper than ``max_depth``, more than ``max_scalars`` scalars and duplicate keys.
    """
    depth, scalars = 0, 0
    # per open collection: [is_mapping, expecting a key, keys seen]
    stack = []
    try:
        for event in yaml.parse(text, Loader=_BASE_LOADER):
            line = f' (line {event.start_mark.line + 1})'
            if isinstance(event, yaml.AliasEvent) or getattr(event, 'anchor', None):
                raise error(f'{label}: YAML anchors and aliases (&name, *name) are not '
                            f'supported{line}')
            is_key = bool(stack) and stack[-1][0] and stack[-1][1]
            if stack and stack[-1][0] and not isinstance(
                    event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                stack[-1][1] = not stack[-1][1]       # keys and values alternate
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                if is_key:
                    raise error(f'{label}: a mapping or list as a key is not supported{line}')
                depth += 1
                if depth > max_depth:
                    raise error(f'{label}: nested deeper than {max_depth} levels{line}')
                stack.append([isinstance(event, yaml.MappingStartEvent), True, set()])
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
                stack.pop()
            elif isinstance(event, yaml.ScalarEvent):
                scalars += 1
                if scalars > max_scalars:
                    raise error(f'{label}: more than {max_scalars} values')
                if is_key:
                    if event.value in stack[-1][2]:
                        raise error(f'{label}: duplicate key {event.value!r}{line}')
                    stack[-1][2].add(event.value)
    except yaml.YAMLError as exc:
        raise error(_yaml_failure(label, exc)) from None


def load_yaml_file(path, label=None, error=PresetError, max_bytes=MAX_YAML_BYTES,
                   max_depth=MAX_YAML_DEPTH, max_scalars=MAX_YAML_SCALARS):
    """Read one YAML document from a regular file, bounded, with ROS's number rules.

    Bounded so that no file can make it hang or exhaust memory: at most ``max_bytes`` read,
    ``max_depth`` levels, ``max_scalars`` values; no anchors or aliases (ROS parameter files
    refuse them too), no duplicate keys; unquoted numbers as ROS reads them (``6.895e6`` is a
    float), quoted scalars stay strings.

    :param path: the file.
    :param label: name of the file in messages (default the path).
    :param error: exception class raised (one-line message naming the file).
    :returns: the document (``None`` for an empty file).
    :raises error: not a regular file, too large, not UTF-8 text, not valid or not supported
        YAML, more than one document.
    """
    import stat
    path = Path(path)
    label = str(path) if label is None else label
    try:
        st = path.stat()
    except FileNotFoundError:
        raise error(f'{label}: no such file') from None
    except OSError as exc:
        raise error(f'{label}: cannot read it: {exc.strerror or exc}') from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f'{label}: is a directory, not a YAML file')
    if not stat.S_ISREG(st.st_mode):
        raise error(f'{label}: not a regular file (a FIFO, socket or device?)')
    if st.st_size > max_bytes:
        raise error(f'{label}: {st.st_size} bytes, larger than the {max_bytes} bytes a YAML '
                    'file may have here')
    try:
        with open(path, 'rb') as fh:
            raw = fh.read(max_bytes + 1)
    except OSError as exc:
        raise error(f'{label}: cannot read it: {exc.strerror or exc}') from None
    if len(raw) > max_bytes:
        raise error(f'{label}: larger than the {max_bytes} bytes a YAML file may have here')
    try:
        text = raw.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise error(f'{label}: not UTF-8 text (byte {exc.start})') from None
    return load_yaml_text(text, label, error, max_depth, max_scalars)


def load_yaml_text(text, label, error=PresetError, max_depth=MAX_YAML_DEPTH,
                   max_scalars=MAX_YAML_SCALARS):
    """One YAML document of ``text``, bounded and with ROS's number rules, as
    :func:`load_yaml_file` reads a file (the caller bounds the length of ``text``).
    """
    if '\x00' in text:
        raise error(f'{label}: not text (it holds NUL bytes)')
    _check_yaml_events(text, label, max_depth, max_scalars, error)
    try:
        docs = list(yaml.load_all(text, Loader=_RosYamlLoader))
    except yaml.YAMLError as exc:
        raise error(_yaml_failure(label, exc)) from None
    except (ValueError, OverflowError, RecursionError, TypeError) as exc:
        raise error(f'{label}: not valid YAML ({exc})') from None
    if len(docs) > 1:
        raise error(f'{label}: {len(docs)} YAML documents; one expected')
    return docs[0] if docs else None


def ros_value(text):
    """A parameter value given on a command line (``-p name:=VALUE``) as ROS reads it: YAML with
    ROS's number rules (:func:`load_yaml_file`), no anchors or aliases.

    :raises PresetError: the text is not one YAML value.
    """
    if len(text) > 10000:
        raise PresetError(f'value of {len(text)} characters is too long')
    return load_yaml_text(text, f'value {text!r}', PresetError, 2, 1000)


def _flatten(tree, prefix=''):
    flat = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, dict):
            flat.update(_flatten(value, name + '.'))
        else:
            flat[name] = value
    return flat


def _unwrap_ros(doc, source):
    """Return the ``ros__parameters`` mapping of a ROS parameter file (or the document itself)."""
    if not isinstance(doc, dict):
        raise PresetError(f'{source}: a preset must be a YAML mapping, got {type(doc).__name__}')
    for value in doc.values():
        if isinstance(value, dict) and 'ros__parameters' in value:
            params = value['ros__parameters']
            if not isinstance(params, dict):
                raise PresetError(f'{source}: ros__parameters must be a mapping')
            return params
    return doc


def check_field(field, value, source='preset'):
    """Return ``value`` checked and converted by ``field`` (arrays as tuples of floats).

    :raises PresetError: ``'<source>: <name> = <value> <reason>; allowed <range>'``.
    """
    try:
        out = field.check(value)
    except ParameterError as exc:
        raise PresetError(f'{source}: {field.name} = {exc.value!r} {exc.reason}; allowed '
                          f'{exc.allowed}', field=field.name, value=value,
                          allowed=exc.allowed) from None
    return tuple(out) if field.kind == 'float_array' else out


def validate_values(raw, source='preset'):
    """Check a flat mapping of dotted names against the schema.

    :param raw: dotted name -> value.
    :param source: file name or label used in messages.
    :returns: a new dict with every field present (defaults filled), numbers as float/int and
        arrays as tuples of floats.
    :raises PresetError: naming the field, the value and its allowed range.
    """
    unknown = sorted(set(raw) - set(FIELDS_BY_NAME))
    if unknown:
        raise PresetError(f'{source}: unknown field {unknown[0]!r}', field=unknown[0])
    out = {}
    for field in PRESET_FIELDS:
        if field.name not in raw:
            if field.default is None:
                raise PresetError(f'{source}: missing field {field.name} ({field.allowed()})',
                                  field=field.name, allowed=field.allowed())
            out[field.name] = field.default
            continue
        out[field.name] = check_field(field, raw[field.name], source)
    return out


def platform_from_values(raw, source='preset'):
    """Build a validated :class:`Platform` from a flat mapping of dotted names.

    :raises PresetError: on any missing, malformed, non-finite or out-of-range field, or an invalid
        geometry as a whole.
    """
    v = validate_values(raw, source)
    g = 'geometry.'
    b_b_i = _frozen_array(np.column_stack([v[g + 'base_joint_x_m'], v[g + 'base_joint_y_m'],
                                           v[g + 'base_joint_z_m']]))
    p_p_i = _frozen_array(np.column_stack([v[g + 'platform_joint_x_m'],
                                           v[g + 'platform_joint_y_m'],
                                           v[g + 'platform_joint_z_m']]))
    geometry = Geometry(b_b_i, p_p_i, v[g + 'leg_min_length_m'], v[g + 'leg_max_length_m'],
                        _frozen_array(v[g + 'home_pose']))
    ixx, iyy, izz, ixy, ixz, iyz = v['platform.inertia_kgm2']
    inertia = _frozen_array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    body = RigidBody(v['platform.mass_kg'], inertia, _frozen_array(v['platform.com_m']))
    legs = LegBodies(v['leg.cylinder_mass_kg'], v['leg.cylinder_com_m'],
                     v['leg.cylinder_inertia_kgm2'], v['leg.rod_mass_kg'], v['leg.rod_com_m'],
                     v['leg.rod_inertia_kgm2'])
    actuator = Actuator(
        v['actuator.bore_diameter_m'], v['actuator.rod_diameter_m'],
        v['actuator.dead_volume_m3'], v['actuator.viscous_friction_nspm'],
        v['supply.supply_pressure_pa'], v['supply.tank_pressure_pa'],
        v['fluid.density_kgpm3'], v['fluid.bulk_modulus_pa'],
        v['valve.discharge_coefficient'], v['valve.port_width_m'], v['valve.spool_max_m'],
        v['valve.underlap_m'], v['valve.natural_frequency_hz'], v['valve.damping_ratio'],
        v['valve.dac_bits'], v['valve.dac_full_scale_v'], v['fluid.laminar_pressure_pa'],
        v['fluid.pressure_floor_pa'], v['actuator.coulomb_friction_n'],
        v['actuator.stribeck_velocity_mps'], v['actuator.stribeck_ratio'],
        v['actuator.end_stop_stiffness_npm'], v['actuator.end_stop_damping_nspm'],
        v['valve.leakage_conductance_m3pspa'], v['valve.max_spool_velocity_mps'],
        v['valve.max_flow_m3ps'], v['valve.quantise_command'], v['fluid.line_volume_m3'],
        v['fluid.air_fraction'], v['fluid.air_polytropic_exponent'],
        v['fluid.atmospheric_pressure_pa'], v['fluid.bulk_modulus_pressure_coefficient'],
        v['fluid.uncompressed_volume'], v['actuator.joint_viscous_friction_nmsprad'],
        v['actuator.joint_coulomb_friction_nm'], v['actuator.joint_friction_rate_radps'],
        v['actuator.friction_smoothing_velocity_mps'])
    s = 'supply.'
    supply = Supply(v[s + 'dynamic'], v[s + 'pump_max_flow_m3ps'], v[s + 'compensator_band_pa'],
                    v[s + 'accumulator_volume_m3'], v[s + 'accumulator_precharge_pa'],
                    v[s + 'accumulator_polytropic_exponent'], v[s + 'relief_pressure_pa'],
                    v[s + 'relief_conductance_m3pspa'], v[s + 'line_resistance_pa_s_pm3'],
                    v[s + 'manifold_volume_m3'])
    s = 'sensors.'
    sensors = Sensors(v[s + 'length_noise_m'], tuple(v[s + 'length_offset_m']),
                      tuple(v[s + 'length_gain']), v[s + 'length_bits'],
                      v[s + 'length_full_scale_m'], v[s + 'pressure_noise_pa'],
                      tuple(v[s + 'pressure_offset_pa']), tuple(v[s + 'pressure_gain']),
                      v[s + 'pressure_bits'], v[s + 'pressure_full_scale_pa'], v[s + 'seed'])
    control = ControlDefaults(v['control.sample_period_s'], v['control.delay_samples'],
                              v['control.kp_p_only_per_m2'],
                              v['control.kp_pressure_feedback_per_m2'])
    platform = Platform(v['preset_name'], geometry, body, legs, v['platform.gravity_mps2'],
                        actuator, control, v, supply, sensors)
    _check_platform(platform, source)
    return platform


def _check_platform(platform, source):
    """Whole-preset checks that no single field's range can express."""
    geo, act = platform.geometry, platform.actuator
    name = platform.name
    if len(name) > MAX_NAME_LENGTH or not name.isprintable():
        shown = name if len(name) <= 40 else name[:37] + '...'
        raise PresetError(
            f'{source}: preset_name = {shown!r} must be printable text (no control '
            f'characters) of at most {MAX_NAME_LENGTH} characters', field='preset_name',
            value=name, allowed=f'printable text, at most {MAX_NAME_LENGTH} characters')
    if geo.l_max < geo.l_min + MIN_STROKE_M:
        raise PresetError(
            f'{source}: geometry.leg_max_length_m = {geo.l_max!r} must exceed '
            f'geometry.leg_min_length_m = {geo.l_min!r} by at least {MIN_STROKE_M:g} m (the '
            'stroke)', field='geometry.leg_max_length_m',
            value=geo.l_max, allowed=f'[{geo.l_min + MIN_STROKE_M:g}, 50] m')
    for field, value in (('leg.cylinder_com_m', platform.legs.l_u),
                         ('leg.rod_com_m', platform.legs.l_l)):
        if value > geo.l_min:
            raise PresetError(
                f'{source}: {field} = {value!r} m lies beyond the leg: a centre of mass on the '
                f'leg is at most geometry.leg_min_length_m = {geo.l_min!r} m from its joint',
                field=field, value=value, allowed=f'[0, {geo.l_min:g}] m')
    if act.rod_diameter >= act.bore_diameter:
        raise PresetError(
            f'{source}: actuator.rod_diameter_m = {act.rod_diameter!r} must be smaller than '
            f'actuator.bore_diameter_m = {act.bore_diameter!r} (annulus not smaller than bore); '
            f'allowed (0, {act.bore_diameter:g}) m',
            field='actuator.rod_diameter_m', value=act.rod_diameter,
            allowed=f'(0, {act.bore_diameter:g}) m')
    if act.tank_pressure >= act.supply_pressure:
        raise PresetError(
            f'{source}: supply.tank_pressure_pa = {act.tank_pressure!r} must be below '
            f'supply.supply_pressure_pa = {act.supply_pressure!r}',
            field='supply.tank_pressure_pa',
            value=act.tank_pressure, allowed=f'[0, {act.supply_pressure:g}) Pa')
    sup = platform.supply
    if sup.dynamic:
        if sup.relief_pressure <= act.supply_pressure:
            raise PresetError(
                f'{source}: supply.relief_pressure_pa = {sup.relief_pressure!r} must exceed '
                f"supply.supply_pressure_pa = {act.supply_pressure!r} (the compensator's "
                'setting)', field='supply.relief_pressure_pa', value=sup.relief_pressure,
                allowed=f'({act.supply_pressure:g}, 1e+08] Pa')
        if sup.compensator_band >= act.supply_pressure:
            raise PresetError(
                f'{source}: supply.compensator_band_pa = {sup.compensator_band!r} must be below '
                f'supply.supply_pressure_pa = {act.supply_pressure!r}',
                field='supply.compensator_band_pa', value=sup.compensator_band,
                allowed=f'(0, {act.supply_pressure:g}) Pa')
    if act.pressure_floor >= act.supply_pressure:
        raise PresetError(
            f'{source}: fluid.pressure_floor_pa = {act.pressure_floor!r} must be below '
            f'supply.supply_pressure_pa = {act.supply_pressure!r}',
            field='fluid.pressure_floor_pa', value=act.pressure_floor,
            allowed=f'[0, {act.supply_pressure:g}) Pa')
    eig = np.linalg.eigvalsh(platform.body.p_inertia)
    if eig.min() < MIN_PRINCIPAL_INERTIA or eig[0] + eig[1] < eig[2] * (1.0 - 1e-9):
        raise PresetError(
            f'{source}: platform.inertia_kgm2 = {platform.values["platform.inertia_kgm2"]!r} is '
            'not a physical inertia (positive definite with principal moments of at least '
            f'{MIN_PRINCIPAL_INERTIA:g} kg m^2, triangle inequality)',
            field='platform.inertia_kgm2', value=platform.values['platform.inertia_kgm2'])
    for name, joints in (('base', geo.b_b_i), ('platform', geo.p_p_i)):
        dist = np.linalg.norm(joints[:, None, :] - joints[None, :, :], axis=-1)
        dist[np.diag_indices(6)] = np.inf
        if dist.min() < 1e-6:
            i, j = np.unravel_index(np.argmin(dist), dist.shape)
            raise PresetError(
                f'{source}: geometry.{name}_joint_*: joints {LEG_NAMES[i]} and {LEG_NAMES[j]} '
                'coincide (six distinct joints needed)', field=f'geometry.{name}_joint_x_m')
    home = geo.home_pose
    if home[2] >= 0.0:
        raise PresetError(
            f'{source}: geometry.home_pose z = {home[2]!r} must be negative (the platform hangs '
            'below the base)', field='geometry.home_pose', value=tuple(home),
            allowed='z < 0 m')
    # Imported here: kinematics imports this module for the type only.
    from stewart_platform import kinematics
    lengths = kinematics.leg_lengths(geo, home)
    bad = np.flatnonzero((lengths < geo.l_min) | (lengths > geo.l_max))
    if bad.size:
        i = int(bad[0])
        raise PresetError(
            f'{source}: geometry.home_pose puts leg {LEG_NAMES[i]} at {lengths[i]:.4f} m, outside '
            f'the stroke [{geo.l_min:g}, {geo.l_max:g}] m', field='geometry.home_pose',
            value=tuple(home), allowed=f'leg lengths in [{geo.l_min:g}, {geo.l_max:g}] m')
    cond = np.linalg.cond(kinematics.jacobian(geo, home))
    if not np.isfinite(cond) or cond > 1e6:
        raise PresetError(
            f'{source}: the Jacobian at geometry.home_pose is singular (condition number '
            f'{cond:.3g} > 1e6)', field='geometry.home_pose', value=tuple(home))


def load_preset(name_or_path=DEFAULT_PRESET):
    """Load and validate a preset.

    :param name_or_path: a preset name in :func:`config_dir` (e.g. ``'ubc_1997'``) or a path to a
        YAML file.
    :returns: :class:`Platform`.
    :raises PresetError: on a missing file, bad YAML, or any invalid field.
    """
    text = str(name_or_path)
    path = Path(text)
    if not (path.suffix in ('.yaml', '.yml') or os.sep in text or path.is_file()):
        path = config_dir() / f'{text}.yaml'
        if not path.is_file():
            raise PresetError(
                f'unknown preset {text!r}; available: {", ".join(available_presets())}',
                field='preset', value=text)
    if not path.exists() and not path.is_symlink():
        raise PresetError(f'preset file {str(path)!r} does not exist', field='preset', value=text)
    doc = load_yaml_file(path, f'preset file {str(path)!r}')
    params = _unwrap_ros(doc, str(path))
    return platform_from_values(_flatten(params), source=path.name)
