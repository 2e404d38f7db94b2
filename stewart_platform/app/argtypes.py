# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Command-line pieces shared by ``stewart`` and the standalone bag tools (ROS-free).

Argparse types that reject non-numbers and non-finite values with a message naming the text,
a parser whose errors are one line, and :func:`standalone_main`, the entry point of a tool run
as ``python -m <module>`` (one line ``<prog>: error: ...`` and status 2 on bad input, no
traceback).
"""

import argparse
import math
import re
import sys

from stewart_platform.errors import StewartError

#: Exit status of bad input.
EXIT_USAGE = 2


def finite_float(text):
    """Argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text} is not finite')
    return value


def positive_float(text):
    """Argparse type: a finite float > 0."""
    value = finite_float(text)
    if value <= 0.0:
        raise argparse.ArgumentTypeError(f'{text} must be > 0')
    return value


def nonnegative_float(text):
    """Argparse type: a finite float >= 0."""
    value = finite_float(text)
    if value < 0.0:
        raise argparse.ArgumentTypeError(f'{text} must be >= 0')
    return value


def nonnegative_int(text):
    """Argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if value < 0:
        raise argparse.ArgumentTypeError(f'{text} must be >= 0')
    return value


def positive_int(text):
    """Argparse type: an integer >= 1."""
    value = nonnegative_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f'{text} must be >= 1')
    return value


def _interval(low, high, low_open, unit):
    text = f'{"(" if low_open else "["}{low:g}, {high:g}]'
    return f'{text} {unit}' if unit else text


def bounded_float(low, high, unit='', low_open=False):
    """Argparse type: a finite float in ``[low, high]`` (``(low, high]`` with ``low_open``).

    Every numeric option is bounded: a value beyond what the tool can do in finite time and
    memory (a duration of 1e308 s, a rate of 1e-300) is refused with the allowed range.
    """
    allowed = _interval(low, high, low_open, unit)

    def parse(text):
        value = finite_float(text)
        if value < low or (low_open and value == low) or value > high:
            raise argparse.ArgumentTypeError(f'{text} is out of range; allowed {allowed}')
        return value
    parse.__name__ = 'number'
    parse.allowed = allowed
    return parse


def bounded_int(low, high, unit=''):
    """Argparse type: an integer in ``[low, high]`` (decimal digits only)."""
    allowed = _interval(low, high, False, unit)

    def parse(text):
        stripped = text.strip()
        if not re.fullmatch(r'[-+]?[0-9]+', stripped):
            raise argparse.ArgumentTypeError(f'{text!r} is not an integer')
        if len(stripped) > 30:
            raise argparse.ArgumentTypeError(f'{stripped[:12]}... ({len(stripped)} digits) is '
                                             f'out of range; allowed {allowed}')
        value = int(stripped)
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f'{text} is out of range; allowed {allowed}')
        return value
    parse.__name__ = 'integer'
    parse.allowed = allowed
    return parse


#: Longest namespace accepted [characters] (rmw allows topic names of 255 characters in all).
MAX_NAMESPACE_LENGTH = 128
_NS_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')


def cpu_list(text):
    """Argparse type: a CPU list such as ``1`` or ``0,2-3``, each CPU one this process may use
    (:func:`stewart_platform.realtime.parse_cpus`); a sorted tuple.
    """
    from stewart_platform.realtime import parse_cpus
    try:
        return parse_cpus(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


cpu_list.__name__ = 'CPU list'


def check_namespace(text):
    """A ROS namespace (``''``, ``'rig1'``, ``'/rig1'``, ``'/a/b'``) as ``'/a/b'`` or ``''``.

    The rules of rmw's namespace validation: tokens of letters, digits and underscores, not
    starting with a digit, separated by single slashes, no trailing slash (one is tolerated).

    :raises ValueError: naming the namespace and what is wrong.
    """
    ns = text.strip()
    if ns != text:
        raise ValueError(f'namespace {text!r} has leading or trailing white space')
    if ns in ('', '/'):
        return ''
    if len(ns) > MAX_NAMESPACE_LENGTH:
        raise ValueError(f'namespace of {len(ns)} characters is longer than '
                         f'{MAX_NAMESPACE_LENGTH}')
    body = ns[1:] if ns.startswith('/') else ns
    if body.endswith('/'):
        body = body[:-1]
    for token in body.split('/'):
        if not token:
            raise ValueError(f'namespace {text!r} has an empty token (repeated slashes)')
        if not _NS_TOKEN.fullmatch(token):
            why = 'starts with a digit' if token[0].isdigit() else \
                'has characters other than letters, digits and _'
            raise ValueError(f'namespace {text!r}: token {token!r} {why}')
    return '/' + body


def namespace(text):
    """Argparse type: a ROS namespace (see :func:`check_namespace`); returns the text as given
    (``''`` for the root).
    """
    try:
        check_namespace(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return '' if text in ('', '/') else text


def describe_error(exc):
    """One line for an error: an ``OSError`` names its file (no bare ``[Errno 5]``)."""
    if isinstance(exc, OSError) and exc.strerror:
        names = [n for n in (exc.filename, exc.filename2) if n is not None]
        if names:
            return f'{" -> ".join(str(n) for n in names)}: {exc.strerror}'
        return exc.strerror
    if isinstance(exc, MemoryError):
        return 'out of memory'
    if isinstance(exc, RecursionError):
        return 'input nested too deeply'
    return one_line(exc)


def silence_broken_pipe():
    """Standard output was closed by its reader (``stewart ... | head``): point it at
    ``/dev/null`` so that the interpreter's last flush cannot fail either.
    """
    import os
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def run_guarded(label, command, args):
    """Run ``command(args)`` as every entry point does: the exit status, one line
    ``<label>: error: ...`` and status 2 on bad input, no traceback.

    A closed standard output (a reader such as ``head`` that has what it wants) ends the
    command quietly with status 0. An exception that is not bad input is a bug: one line
    ``<label>: internal error: ...`` and :data:`EXIT_INTERNAL` (``STEWART_TRACEBACK=1`` shows
    the traceback).
    """
    import os
    try:
        status = command(args)
        sys.stdout.flush()
        return status
    except BrokenPipeError:
        silence_broken_pipe()
        return 0
    except (StewartError, ValueError, OSError, MemoryError, RecursionError) as exc:
        if isinstance(exc, OSError) and exc.errno == 32:
            silence_broken_pipe()
            return 0
        print(f'{label}: error: {describe_error(exc)}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
    except Exception as exc:    # noqa: BLE001 -- a bug: one line, no traceback by default
        if os.environ.get('STEWART_TRACEBACK'):
            raise
        print(f'{label}: internal error (a bug, please report it; STEWART_TRACEBACK=1 shows '
              f'where): {type(exc).__name__}: {one_line(exc, 300)}', file=sys.stderr)
        return EXIT_INTERNAL


#: Exit status of an internal error (a bug; not bad input).
EXIT_INTERNAL = 3


def one_line(exc, limit=None):
    """An exception (or text) as one line (cut to ``limit`` characters with '...')."""
    text = ' '.join(str(exc).split()) or type(exc).__name__
    if limit is not None and len(text) > limit:
        text = text[:limit - 3] + '...'
    return text


class OneLineParser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line ``<label>: error: <message>``, status 2, and
    that takes negative numbers (``-1e-3``, ``-inf``) as values.

    :param label: the tool's name in error lines (default ``prog``).
    :param hint: add ``(see: <prog> --help)`` to an error line.
    """

    # argparse alone takes only '-12' and '-1.5' for numbers, '-1e-3' would be an unknown option.
    _NUMBER = re.compile(r'^-(\d+\.?\d*([eE][-+]?\d+)?|\.\d+([eE][-+]?\d+)?|inf|infinity|nan)$',
                         re.IGNORECASE)

    def __init__(self, *args, label=None, hint=False, **kwargs):
        super().__init__(*args, **kwargs)
        self.label = label or self.prog
        self.hint = hint
        self._negative_number_matcher = self._NUMBER

    def error(self, message):
        """Print one line and exit with status 2."""
        hint = f' (see: {self.prog} --help)' if self.hint else ''
        self.exit(EXIT_USAGE, f'{self.label}: error: {message}{hint}\n')


def standalone_main(label, prog, description, configure_parser, command, argv=None):
    """Run ``command(args)`` of a tool started as ``python -m <module>``.

    :param label: name in error lines, e.g. ``'stewart bag record'``.
    :param configure_parser: adds the tool's arguments to a parser.
    :returns: the exit status (``command``'s, 2 on bad input, 130 on Ctrl-C).
    """
    parser = OneLineParser(prog=prog, description=description, label=label)
    args = configure_parser(parser).parse_args(argv)
    return run_guarded(label, command, args)
