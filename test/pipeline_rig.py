# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Helpers of the tests that start the four-process pipeline (``stewart run``'s machinery).

Each run gets a namespace of its own (a prefix, the test process's pid and a counter), so runs
of one test process (and one ``ROS_DOMAIN_ID``, set by conftest.py) never see each other.
"""

import itertools
import os
import time

from stewart_platform.app import bringup
from stewart_platform.preset import config_dir

_RUN = itertools.count()


def run_config(prefix, **kwargs):
    """A :class:`~stewart_platform.app.bringup.RunConfig` of the default preset: the 1 Hz x-sine
    (0.05 m), the EventsExecutor, lockstep, a namespace ``<prefix><pid>_<n>``; ``kwargs``
    override any field.
    """
    options = dict(preset_file=str(config_dir() / 'ubc_1997.yaml'), mode='lockstep',
                   namespace=f'{prefix}{os.getpid()}_{next(_RUN)}', executor='events', axis='x',
                   amplitude=0.05, frequency_hz=1.0)
    options.update(kwargs)
    return bringup.RunConfig(**options)


def spin_until(b, condition, timeout):
    """Spin the monitor of bring-up ``b`` until ``condition()`` or ``timeout`` [s]; returns
    whether it came true.
    """
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            return False
        b.monitor.executor.spin_once(timeout_sec=0.01)
    return True
