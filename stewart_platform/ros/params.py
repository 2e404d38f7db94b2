# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The one schema of node parameters and the helpers that declare and validate them.

A :class:`NodeParam` names a parameter, its type, default, unit, allowed range (or choices), and
whether it is read-only. :meth:`NodeParam.descriptor` builds the ``rcl_interfaces``
``ParameterDescriptor`` (with ``FloatingPointRange`` / ``IntegerRange``), and
:class:`NodeParameters` declares a node's parameters and validates run-time changes.

Every node also declares the preset fields of :data:`stewart_platform.schema.PRESET_FIELDS` as
read-only parameters under their dotted names (``geometry.leg_min_length_m``, ...), with the
default preset's values as defaults, and builds its :class:`~stewart_platform.preset.Platform`
from them (:func:`declare_platform`). So a preset file loads with
``--ros-args --params-file config/ubc_1997.yaml`` (``/**: ros__parameters:`` with nested groups,
which ROS flattens to dotted names).

Rules (see ``docs/ros2_on_pypi.md``):

* float parameters are declared with float defaults; an INTEGER given for a float parameter
  (``-p rate_hz:=20``, ``mass_kg: 150`` in a file, ``ros2 param set ... 20``) is accepted and
  converted, at start-up and at run time;
* a bad value at start-up raises :class:`ParameterError` naming the parameter, the value and the
  allowed range; the nodes' ``main()`` prints it as one line and exits with status 2;
* a bad value at run time is refused by the on-set-parameters callback with the same text.

Integer-to-float conversion at start-up reads the node's parameter overrides before declaring
(``Node._parameter_overrides``, the dict every rclpy since Foxy keeps), because rclpy would
otherwise reject the INTEGER before any callback runs.
"""

import math
from dataclasses import dataclass

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.parameter import Parameter

from stewart_platform.errors import PresetError, StewartError
from stewart_platform.schema import PRESET_FIELDS

_INF = math.inf
KINDS = ('float', 'int', 'bool', 'string', 'float_array')
_TYPES = {'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
          'bool': ParameterType.PARAMETER_BOOL, 'string': ParameterType.PARAMETER_STRING,
          'float_array': ParameterType.PARAMETER_DOUBLE_ARRAY}
_FLOAT_MAX = 1.7976931348623157e308


class ParameterError(StewartError, ValueError):
    """A node parameter has a bad type or value.

    :param name: the parameter's name, e.g. ``'platform.mass_kg'``.
    :param value: the offending value.
    :param allowed: the allowed range as text.
    """

    def __init__(self, message, name=None, value=None, allowed=None):
        super().__init__(message)
        self.name = name
        self.value = value
        self.allowed = allowed


@dataclass(frozen=True)
class NodeParam:
    """One node parameter.

    :param name: parameter name (dotted for grouped names).
    :param kind: one of :data:`KINDS`.
    :param default: default value; ``None``: the node supplies it when declaring (a default that
        depends on the preset, e.g. the law's gain).
    :param unit: SI unit, ``'-'`` when dimensionless.
    :param low: smallest allowed value (element-wise for arrays).
    :param high: largest allowed value.
    :param low_open: ``True`` when ``low`` itself is excluded.
    :param read_only: cannot change after start-up.
    :param description: one line for ``ros2 param describe``.
    :param choices: allowed values of a string parameter (empty: any non-empty string).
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
                             allowed=self.allowed())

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
        """Return ``value`` converted to this parameter's type, or raise :class:`ParameterError`.

        Integers are accepted for float parameters (and integral floats for int parameters).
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

    def descriptor(self):
        """Build the ``ParameterDescriptor`` (type, range, read-only, description with unit)."""
        unit = '' if self.unit in ('', '-') else f' [{self.unit}]'
        desc = ParameterDescriptor(
            name=self.name, type=_TYPES[self.kind], read_only=self.read_only,
            description=f'{self.description}{unit}', additional_constraints=self.allowed())
        if self.kind == 'float' and (math.isfinite(self.low) or math.isfinite(self.high)):
            desc.floating_point_range = [FloatingPointRange(
                from_value=max(self.low, -_FLOAT_MAX), to_value=min(self.high, _FLOAT_MAX),
                step=0.0)]
        elif self.kind == 'int' and (math.isfinite(self.low) or math.isfinite(self.high)):
            lo = int(self.low) if math.isfinite(self.low) else -2 ** 63
            hi = int(self.high) if math.isfinite(self.high) else 2 ** 63 - 1
            desc.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        return desc

    def coerce_parameter(self, param):
        """Return ``param`` with an INTEGER (array) made a DOUBLE (array) for a float parameter."""
        if self.kind == 'float' and param.type_ == Parameter.Type.INTEGER:
            return Parameter(param.name, Parameter.Type.DOUBLE, float(param.value))
        if self.kind == 'float_array' and param.type_ == Parameter.Type.INTEGER_ARRAY:
            return Parameter(param.name, Parameter.Type.DOUBLE_ARRAY,
                             [float(v) for v in param.value])
        return param


# -- the common and the preset parameters ---------------------------------------------------

#: Parameters every node declares besides the preset.
COMMON_PARAMS = (
    NodeParam('diagnostics_period_s', 'float', 0.5, 's', 0.1, 1.0, read_only=True,
              description='period of the diagnostics publication on a steady (wall) timer '
                          '(1-10 Hz)'),
    NodeParam('frame_id', 'string', 'stewart_base', read_only=True,
              description='frame of the base {b}: required on incoming poses, set on outgoing'),
    NodeParam('executor', 'string', 'single', read_only=True, choices=('single', 'events'),
              description="executor main() spins with: 'single' (SingleThreadedExecutor) or "
                          "'events' (rclpy.experimental.EventsExecutor, spun with timeouts)"),
)

_KIND_OF_FIELD = {'float': 'float', 'int': 'int', 'float_array': 'float_array',
                  'string': 'string'}


def preset_params(platform=None):
    """Return the preset fields as read-only :class:`NodeParam` s, defaults from ``platform``.

    :param platform: :class:`~stewart_platform.preset.Platform` whose values are the defaults
        (default: the default preset ``ubc_1997``).
    """
    if platform is None:
        from stewart_platform.preset import load_preset
        platform = load_preset()
    out = []
    for f in PRESET_FIELDS:
        default = platform.values[f.name]
        if f.kind == 'float_array':
            default = [float(v) for v in default]
        elif f.kind == 'float':
            default = float(default)
        out.append(NodeParam(f.name, _KIND_OF_FIELD[f.kind], default, f.unit, f.low, f.high,
                             f.low_open, True, f'preset: {f.description}', (), f.length))
    return tuple(out)


# -- declaring ------------------------------------------------------------------------------

def declare(node, specs, defaults=None):
    """Declare ``specs`` on ``node``; returns ``{name: validated value}``.

    Values come from the node's overrides (``--ros-args -p``, ``--params-file``,
    ``parameter_overrides=``) or the defaults; each is converted and checked before rclpy sees
    it, so a bad one raises :class:`ParameterError` with the parameter's name and range.

    :param specs: iterable of :class:`NodeParam`.
    :param defaults: ``{name: value}`` for specs whose ``default`` is ``None``.
    :raises ParameterError: on the first bad value.
    """
    defaults = defaults or {}
    overrides = getattr(node, '_parameter_overrides', {}) or {}
    values = {}
    for spec in specs:
        default = spec.default if spec.default is not None else defaults.get(spec.name)
        if default is None:
            raise ParameterError(f'parameter {spec.name} has no default', name=spec.name)
        raw = overrides[spec.name].value if spec.name in overrides else default
        value = spec.check(raw)
        try:
            node.declare_parameter(spec.name, value, spec.descriptor(), ignore_override=True)
        except Exception as exc:  # rclpy's own descriptor check (should not trigger)
            raise ParameterError(f'parameter {spec.name} = {value!r}: {exc}; allowed '
                                 f'{spec.allowed()}', name=spec.name, value=value,
                                 allowed=spec.allowed()) from None
        values[spec.name] = value
    return values


def platform_of_parameters(values, source='ROS parameters'):
    """Build the Platform from declared preset values, as a :class:`ParameterError` on failure."""
    from stewart_platform.preset import platform_from_values
    names = {f.name for f in PRESET_FIELDS}
    raw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items() if k in names}
    try:
        return platform_from_values(raw, source=source)
    except PresetError as exc:
        raise ParameterError(f'parameter {exc.field}: {exc}', name=exc.field, value=exc.value,
                             allowed=exc.allowed) from None


class NodeParameters:
    """A node's parameters: declares them and validates every run-time change.

    Declares :data:`COMMON_PARAMS`, the preset fields (read-only) and the node's own ``specs``;
    builds :attr:`platform`. Run-time changes go through a pre-set callback (INTEGER to DOUBLE
    for float parameters) and an on-set callback that checks type and range and then calls
    ``on_change({name: value})``, which may raise ``ValueError`` to refuse the change.

    :param node: the rclpy node.
    :param specs: the node's own :class:`NodeParam` s.
    :param defaults: ``{name: default}`` for specs whose ``default`` is ``None``, or a callable
        ``(platform, values so far, name) -> {name: default} or None`` (evaluated just before
        each spec is declared, so a default may depend on the preset or an earlier parameter).
    :param on_change: callable applied to accepted run-time changes (may raise ``ValueError``).
    :raises ParameterError: on any bad start-up value.
    """

    def __init__(self, node, specs=(), defaults=None, on_change=None):
        self._node = node
        preset = preset_params()
        self.values = declare(node, COMMON_PARAMS)
        self.values.update(declare(node, preset))
        self.platform = platform_of_parameters(self.values)
        specs = tuple(specs)
        if callable(defaults):
            node_defaults = {}
            # declare one at a time so a default may depend on an earlier parameter
            for spec in specs:
                node_defaults.update(defaults(self.platform, self.values, spec.name) or {})
                self.values.update(declare(node, (spec,), node_defaults))
        else:
            self.values.update(declare(node, specs, defaults))
        self.specs = {s.name: s for s in COMMON_PARAMS + preset + specs}
        self.on_change = on_change
        node.add_pre_set_parameters_callback(self._coerce)
        node.add_on_set_parameters_callback(self._validate)

    def __getitem__(self, name):
        return self.values[name]

    def _coerce(self, params):
        out = []
        for p in params:
            spec = self.specs.get(p.name)
            out.append(spec.coerce_parameter(p) if spec is not None else p)
        return out

    def _validate(self, params):
        changed = {}
        try:
            for p in params:
                spec = self.specs.get(p.name)
                if spec is None:
                    continue
                if spec.read_only:
                    raise ParameterError(f'parameter {p.name} is read-only', name=p.name)
                changed[p.name] = spec.check(p.value)
            if changed and self.on_change is not None:
                self.on_change(dict(changed))
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.values.update(changed)
        return SetParametersResult(successful=True)
