# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Run many ``stewart`` command lines in one interpreter, each with a timeout (a test helper).

``python test/cli_driver.py CASES.json`` reads a JSON list of ``{"argv": [...], "timeout": S}``
and prints one JSON list of results ``{"status", "stdout", "stderr", "seconds"}``: ``status``
is the exit status that ``stewart ARGV`` returns (``"hang"`` when it ran out of its time,
``"traceback"`` when an exception escaped ``main``, ``"would start"`` when it got as far as
starting ROS processes: ``stewart run``, ``bag record`` and ``bag play`` are stopped there, so
that only their argument checks run).

One interpreter for all cases: the imports are paid once, so hundreds of cases take seconds.
"""

import contextlib
import io
import json
import signal
import sys
import time
import traceback
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


class _Timeout(BaseException):
    """Raised by the alarm: the case ran out of its time."""


class _WouldStart(BaseException):
    """Raised instead of starting ROS processes."""


def _stop_before_ros():
    """Replace what starts nodes, the recorder and the player by a _WouldStart."""
    from stewart_platform.app import bringup
    from stewart_platform.app.bag import play, record

    def would_start(*args, **kwargs):
        raise _WouldStart()
    bringup.run = would_start
    record.record = would_start
    play.play = would_start


def run_case(argv, timeout):
    """``(status, stdout, stderr, seconds)`` of ``stewart argv``."""
    from stewart_platform.app import cli
    out, err = io.StringIO(), io.StringIO()

    def alarm(signum, frame):
        raise _Timeout()
    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    t0 = time.monotonic()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                status = cli.main(list(argv))
            except SystemExit as exc:
                status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None
                                                                      else 1)
    except _Timeout:
        status = 'hang'
    except _WouldStart:
        status = 'would start'
    except BaseException:      # noqa: BLE001 -- reported to the test
        status = 'traceback'
        err.write(traceback.format_exc())
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    return status, out.getvalue(), err.getvalue(), time.monotonic() - t0


def main():
    cases = json.loads(Path(sys.argv[1]).read_text())
    _stop_before_ros()
    results = []
    for case in cases:
        status, out, err, secs = run_case(case['argv'], case.get('timeout', 60))
        results.append({'status': status, 'stdout': out[-20000:], 'stderr': err[-20000:],
                        'seconds': secs})
    sys.__stdout__.write(json.dumps(results))
    return 0


if __name__ == '__main__':
    sys.exit(main())
