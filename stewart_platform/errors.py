# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Exception classes of the model library.

Each subclasses the builtin that a caller would naturally catch, and carries the offending value so
a command-line tool can print one line that names it.
"""


class StewartError(Exception):
    """Base class of every error this package raises on purpose."""


class PresetError(StewartError, ValueError):
    """A preset file or field is missing, malformed, non-finite or out of range.

    :param field: dotted name of the field, e.g. ``'valve.underlap_m'``.
    :param value: the offending value (or ``None`` when missing).
    :param allowed: a human-readable allowed range, e.g. ``'[0, 1e-3] m'``.
    """

    def __init__(self, message, field=None, value=None, allowed=None):
        super().__init__(message)
        self.field = field
        self.value = value
        self.allowed = allowed


class ParameterError(StewartError, ValueError):
    """A parameter (a node's, or a preset field) has a bad type or value.

    :param name: the parameter's name, e.g. ``'platform.mass_kg'``.
    :param value: the offending value.
    :param allowed: the allowed range as text.
    :param reason: what is wrong, e.g. ``'is out of range'``.
    """

    def __init__(self, message, name=None, value=None, allowed=None, reason=None):
        super().__init__(message)
        self.name = name
        self.value = value
        self.allowed = allowed
        self.reason = reason


class WorkspaceError(StewartError, ValueError):
    """A pose puts a leg outside its stroke.

    :param leg: index 0..5 of the first offending leg (legs A..F).
    :param length: its length [m].
    :param limits: ``(l_min, l_max)`` [m].
    """

    def __init__(self, message, leg=None, length=None, limits=None, index=None):
        super().__init__(message)
        self.leg = leg
        self.length = length
        self.limits = limits
        self.index = index


class InputError(StewartError, ValueError):
    """An array argument has the wrong shape or holds non-finite values."""


class SingularityError(StewartError, ArithmeticError):
    """The Jacobian is (numerically) singular at the requested configuration."""

    def __init__(self, message, condition=None):
        super().__init__(message)
        self.condition = condition
