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
    try:
        return command(args)
    except (StewartError, ValueError, OSError) as exc:
        print(f'{label}: error: {one_line(exc)}', file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        return 130
