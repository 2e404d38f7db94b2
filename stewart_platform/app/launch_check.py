# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Launch arguments checked by the nodes' own parameter schema, when ``ros2 launch`` starts.

The launch files in ``launch/`` pass each argument that becomes a node parameter through
:func:`value` in an ``$(eval ...)`` substitution. A bad value raises the node's own
:class:`~stewart_platform.errors.ParameterError` (one line naming the parameter, the value and
the allowed range) while the launch file is read, so ``ros2 launch`` prints that line and exits
with status 1 before any node starts, instead of starting the rest of the system around a node
that refuses its parameter.
"""

import importlib

from stewart_platform.errors import ParameterError
from stewart_platform.preset import load_preset
from stewart_platform.ros.topics import resolve_topic


def value(module, name, text):
    """The launch argument ``text`` for parameter ``name`` of the node in ``module``, checked.

    :param module: the node's module, e.g. ``'stewart_sim.plant_node'`` (its ``PARAMS``, and
        the plant's ``BRIDGE_PARAMS``).
    :param name: the parameter.
    :param text: the argument as launch substitutes it (always text).
    :returns: ``text`` unchanged (launch converts it, as it does every parameter value).
    :raises ParameterError: the value is not one the node accepts.
    """
    mod = importlib.import_module(module)
    specs = tuple(mod.PARAMS) + tuple(getattr(mod, 'BRIDGE_PARAMS', ()))
    spec = next((p for p in specs if p.name == name), None)
    if spec is None:
        raise ParameterError(f'{module} has no parameter {name}', name=name)
    convert = {'float': float, 'int': int, 'bool': lambda t: {'true': True, 'false': False}[t],
               'string': str}.get(spec.kind, str)
    try:
        typed = convert(text.strip().lower() if spec.kind == 'bool' else text)
    except (KeyError, ValueError):
        raise ParameterError(f'parameter {name} = {text!r} is not a {spec.kind}; allowed '
                             f'{spec.allowed()}', name=name, value=text,
                             allowed=spec.allowed()) from None
    spec.check(typed)
    return text


def preset(path):
    """The preset file ``path``, loaded and checked (a :class:`~stewart_platform.errors.
    PresetError` names the bad field); returns ``path``.
    """
    load_preset(path)
    return path


def namespace(text):
    """A namespace argument (``''`` or a valid ROS namespace); returns it without slashes."""
    ns = text.strip('/')
    if ns:
        full = resolve_topic('x', ns)
        parts = full.strip('/').split('/')[:-1]
        if any(not p or not (p[0].isalpha() or p[0] == '_') or
               not all(c.isalnum() or c == '_' for c in p) for p in parts):
            raise ParameterError(f'namespace {text!r} is not a valid ROS namespace (letters, '
                                 'digits and _, not starting with a digit)', name='namespace',
                                 value=text)
    return ns


#: Launch arguments that become node parameters: argument -> (node module, parameter).
ARGUMENTS = {
    'mode': ('stewart_sim.plant_node', 'mode'),
    'max_samples': ('stewart_sim.plant_node', 'max_samples'),
    'unit_address': ('stewart_sim.plant_node', 'unit_address'),
    'unit_port': ('stewart_sim.plant_node', 'unit_port'),
    'autostart': ('stewart_sim.plant_node', 'autostart'),
    'law': ('stewart_control.controller_node', 'law'),
    'amplitude': ('stewart_control.trajectory_node', 'amplitude'),
    'frequency_hz': ('stewart_control.trajectory_node', 'frequency_hz'),
}
#: Launch arguments that are switches.
SWITCHES = ('view', 'trajectory')


def check(**arguments):
    """Check every launch argument given (``preset``, ``namespace``, the :data:`ARGUMENTS`,
    the :data:`SWITCHES`); returns ``'ok'``.

    :raises ParameterError / PresetError: the first bad argument, in one line.
    :raises KeyError: an argument this module does not know (a launch file out of date).
    """
    for key, text in arguments.items():
        if key == 'preset':
            preset(text)
        elif key == 'namespace':
            namespace(text)
        elif key in SWITCHES:
            if text.strip().lower() not in ('true', 'false'):
                raise ParameterError(f'launch argument {key} = {text!r} is not true or false',
                                     name=key, value=text)
        else:
            module, name = ARGUMENTS[key]
            value(module, name, text)
    return 'ok'


def clock_topic(text):
    """The ``/clock`` of a platform in namespace ``text`` (``/clock`` without one)."""
    from stewart_platform.ros.topics import clock_topic as clock
    return clock(namespace(text))


def check_in_child(**arguments):
    """:func:`check` in a child process (what the launch files call); returns ``'ok'``.

    ``ros2 launch`` evaluates the check in its own process: :func:`check` imports the node
    modules (numba, scipy, rclpy) there, and the interpreter's finalisation of them made launch's
    own exit after Ctrl-C take seconds under load. The child pays that instead, at start.

    :raises ParameterError: the child's one line (the first bad argument).
    """
    import subprocess
    import sys
    cmd = [sys.executable, '-m', 'stewart_platform.app.launch_check',
           *(f'{key}={text}' for key, text in arguments.items())]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        lines = [line for line in done.stderr.splitlines() if line.strip()]
        raise ParameterError(lines[-1] if lines else f'launch check failed ({done.returncode})')
    return 'ok'


def main(argv=None):
    """``python -m stewart_platform.app.launch_check KEY=VALUE ...``: :func:`check`; one line
    on stderr and status 1 for a bad argument.
    """
    import sys

    from stewart_platform.errors import StewartError
    pairs = [a.partition('=') for a in (sys.argv[1:] if argv is None else argv)]
    try:
        check(**{key: text for key, _, text in pairs})
    except (StewartError, KeyError) as exc:
        print(exc if not isinstance(exc, KeyError) else f'unknown launch argument {exc}',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    import sys as _sys
    _sys.exit(main())
