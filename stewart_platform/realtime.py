# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Real-time levers of a process, ROS-free: scheduling, memory locking, garbage collection, ticks.

Measured on the project's 2-core machine under load (``docs/measurements.md``, real time): a bare
Python 1 kHz loop with ``time.sleep`` missed hundreds of deadlines in 5 s; with ``SCHED_FIFO``
(:func:`set_realtime`) and a sleep-then-spin wait (:class:`Ticker`) it missed none. Each lever
degrades to a clear message where the OS refuses it (no root, no ``CAP_SYS_NICE``, a container):
the caller logs it and runs on.

* :func:`set_realtime`: ``SCHED_FIFO`` at a priority, for this thread, a list of threads, or
  every thread of a process (``/proc/<pid>/task``); threads created later inherit it.
* :func:`lock_memory`: ``mlockall(MCL_CURRENT | MCL_FUTURE)`` (no page faults in the loop).
* :func:`set_affinity`: the CPUs a thread or a process may run on (``sched_setaffinity``): the
  loop on a CPU of its own, the rest of the graph on the others.
* :func:`hold_cpu_latency`: a PM QoS request on ``/dev/cpu_dma_latency`` for as long as the
  process lives (as ``cyclictest`` does): at 0 us an idle CPU polls instead of halting, so a
  sleeping loop wakes without the exit from the idle state (in a virtual machine, a return
  from the hypervisor). System-wide; the kernel drops the request when the process ends.
* :func:`freeze_heap`: collect once, then ``gc.freeze()``: the objects of the imports (numba,
  scipy, rclpy: hundreds of thousands) leave the collector's generations, so neither the loop's
  collections nor the interpreter's exit walk them again (measured: exit teardown 1.0 s -> 0.2 s).
* :class:`Ticker`: a periodic deadline with a sleep-then-spin wait and missed-deadline counts.
"""

import ctypes
import ctypes.util
import gc
import os
import sys
import time

#: Environment variable a node process reads for its ``SCHED_FIFO`` priority (1..99; unset: off).
PRIORITY_ENV = 'STEWART_RT_PRIORITY'
#: Environment variable: ``1`` locks the process's memory (``mlockall``) at start.
MLOCK_ENV = 'STEWART_RT_MLOCK'
#: Environment variable: the CPUs of the process (a list such as ``1`` or ``0,2-3``; unset: all).
CPUS_ENV = 'STEWART_RT_CPUS'
#: Environment variable: a CPU wake-up latency [us] to hold (``0``: idle CPUs poll; unset: none).
CPU_LATENCY_ENV = 'STEWART_RT_CPU_LATENCY_US'
_MCL_CURRENT, _MCL_FUTURE = 1, 2
#: The PM QoS device: an int32 written to it is a request that lasts while the file is open.
CPU_LATENCY_DEVICE = '/dev/cpu_dma_latency'
#: Largest latency request [us] (the kernel's own default means none).
CPU_LATENCY_MAX_US = 2_000_000_000
_latency_fds = []       # the open requests of this process (closed only when it ends)


def _check_priority(priority):
    lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
    if isinstance(priority, bool) or not isinstance(priority, int) or not lo <= priority <= hi:
        raise ValueError(f'real-time priority {priority!r} is not an integer in [{lo}, {hi}]')


def thread_ids(pid=0):
    """Thread ids of process ``pid`` (0: this process) from ``/proc``; ``[pid]`` if unreadable."""
    pid = pid or os.getpid()
    try:
        return sorted(int(t) for t in os.listdir(f'/proc/{pid}/task'))
    except OSError:
        return [pid]


def set_realtime(priority, pid=0, all_threads=False):
    """Run ``pid`` (0: the calling thread) under ``SCHED_FIFO`` at ``priority``.

    :param all_threads: every thread of process ``pid`` (0: this process), not one.
    :returns: ``(ok, message)``; ``ok`` is ``False`` with the OS's reason where it refuses.
    :raises ValueError: for a priority outside the OS's range.
    """
    _check_priority(priority)
    targets = thread_ids(pid) if all_threads else [pid]
    param = os.sched_param(priority)
    try:
        for tid in targets:
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            except ProcessLookupError:      # a thread that ended meanwhile
                continue
    except (PermissionError, OSError) as exc:
        return False, (f'SCHED_FIFO priority {priority} refused ({exc.strerror or exc}); '
                       'running with the default scheduler (needs root or CAP_SYS_NICE)')
    what = f'{len(targets)} thread(s)' if all_threads else 'the calling thread'
    return True, f'SCHED_FIFO priority {priority} for {what}'


def scheduler_of(tid=0):
    """``(policy name, priority)`` of thread ``tid`` (0: the calling thread)."""
    policy = os.sched_getscheduler(tid)
    names = {os.SCHED_OTHER: 'SCHED_OTHER', os.SCHED_FIFO: 'SCHED_FIFO', os.SCHED_RR: 'SCHED_RR'}
    return names.get(policy, str(policy)), os.sched_getparam(tid).sched_priority


def lock_memory():
    """``mlockall(MCL_CURRENT | MCL_FUTURE)``; returns ``(ok, message)``."""
    name = ctypes.util.find_library('c')
    try:
        libc = ctypes.CDLL(name or 'libc.so.6', use_errno=True)
        rc = libc.mlockall(_MCL_CURRENT | _MCL_FUTURE)
    except (OSError, AttributeError) as exc:
        return False, f'mlockall unavailable ({exc}); memory not locked'
    if rc != 0:
        err = ctypes.get_errno()
        return False, (f'mlockall refused ({os.strerror(err)}); memory not locked (needs root '
                       'or CAP_IPC_LOCK and a large enough RLIMIT_MEMLOCK)')
    return True, 'memory locked (mlockall current and future)'


def freeze_heap():
    """Collect once, then move every object alive to the permanent generation (``gc.freeze``).

    Call it once the imports and the start-up are done. Returns the number of objects frozen.
    """
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


def cpu_text(cpus):
    """A CPU list as text, ``'0,1'`` (the form :func:`parse_cpus` and :data:`CPUS_ENV` take)."""
    return ','.join(str(c) for c in sorted(cpus))


def parse_cpus(text):
    """The CPU set of a list such as ``'1'``, ``'0,2'`` or ``'0-1'``.

    :returns: a sorted tuple of CPU numbers, each one this process may use
        (``os.sched_getaffinity(0)`` at the call).
    :raises ValueError: naming the text and the CPUs allowed, for a malformed list, an empty
        one or a CPU outside the allowed set.
    """
    allowed = sorted(os.sched_getaffinity(0))
    where = f'(allowed here: {cpu_text(allowed)})'
    cpus = set()
    try:
        for part in str(text).split(','):
            lo, dash, hi = part.strip().partition('-')
            first, last = int(lo), int(hi if dash else lo)
            if first > last:
                raise ValueError
            cpus.update(range(first, last + 1))
    except ValueError:
        raise ValueError(f'CPU list {text!r} is not a list such as 1 or 0,2-3 {where}') \
            from None
    outside = sorted(cpus.difference(allowed))
    if outside:
        raise ValueError(f'CPU list {text!r} names CPU {outside[0]}, not one this process may '
                         f'use {where}')
    return tuple(sorted(cpus))


def set_affinity(cpus, pid=0, all_threads=False):
    """Let ``pid`` (0: the calling thread) run on ``cpus`` only (``sched_setaffinity``).

    :param cpus: CPU numbers (e.g. from :func:`parse_cpus`).
    :param all_threads: every thread of process ``pid`` (0: this process), not one; threads
        created later inherit the set.
    :returns: ``(ok, message)``; ``ok`` is ``False`` with the OS's reason where it refuses.
    """
    cpus = tuple(sorted({int(c) for c in cpus}))
    targets = thread_ids(pid) if all_threads else [pid]
    try:
        for tid in targets:
            try:
                os.sched_setaffinity(tid, cpus)
            except ProcessLookupError:      # a thread that ended meanwhile
                continue
    except OSError as exc:
        return False, (f'CPU affinity {cpu_text(cpus)} refused '
                       f'({exc.strerror or exc}); running on every CPU')
    what = f'{len(targets)} thread(s)' if all_threads else 'the calling thread'
    return True, f'CPU {cpu_text(cpus)} only, for {what}'


def hold_cpu_latency(max_us=0, device=CPU_LATENCY_DEVICE):
    """Ask the kernel to keep every CPU's wake-up latency at most ``max_us`` [us] while this
    process lives (a PM QoS request: the int32 written to ``device``, held while it stays open;
    at 0, idle CPUs poll instead of entering an idle state).

    :returns: ``(ok, message)``; ``ok`` is ``False`` with the OS's reason where it refuses
        (the device is root's).
    :raises ValueError: for a latency outside [0, :data:`CPU_LATENCY_MAX_US`].
    """
    if isinstance(max_us, bool) or not isinstance(max_us, int) or \
            not 0 <= max_us <= CPU_LATENCY_MAX_US:
        raise ValueError(f'CPU latency {max_us!r} us is not an integer in '
                         f'[0, {CPU_LATENCY_MAX_US}]')
    try:
        fd = os.open(device, os.O_WRONLY | os.O_CLOEXEC)
    except OSError as exc:
        return False, (f'CPU latency request refused ({device}: {exc.strerror or exc}); idle '
                       'CPUs keep their idle states (needs root)')
    try:
        os.write(fd, int(max_us).to_bytes(4, sys.byteorder, signed=True))
    except OSError as exc:
        os.close(fd)
        return False, f'CPU latency request refused ({device}: {exc.strerror or exc})'
    _latency_fds.append(fd)
    return True, f'CPU wake-up latency held at {max_us} us ({device}) while this process runs'


def current_cpu_latency(device=CPU_LATENCY_DEVICE):
    """The latency [us] the kernel holds now for every request together (``device`` read), or
    ``None`` where it cannot be read.
    """
    try:
        with open(device, 'rb') as f:
            return int.from_bytes(f.read(4), sys.byteorder, signed=True)
    except OSError:
        return None


def _env_int(env, key, check, what):
    text = env.get(key, '').strip()
    if not text:
        return None
    try:
        value = int(text)
        check(value)
    except ValueError:
        raise ValueError(f'{key}={text!r} is not {what}') from None
    return value


def _check_latency(value):
    if not 0 <= value <= CPU_LATENCY_MAX_US:
        raise ValueError(value)


def check_environment(env=None):
    """The levers of :data:`PRIORITY_ENV`, :data:`CPUS_ENV` and :data:`CPU_LATENCY_ENV`,
    checked (nothing is applied).

    :returns: ``{'priority': int or None, 'cpus': tuple or None, 'cpu_latency_us': int or
        None}``.
    :raises ValueError: naming the variable and its value, for a malformed one.
    """
    env = os.environ if env is None else env
    out = {'priority': _env_int(env, PRIORITY_ENV, _check_priority, 'an integer in [1, 99]'),
           'cpus': None,
           'cpu_latency_us': _env_int(env, CPU_LATENCY_ENV, _check_latency,
                                      f'an integer in [0, {CPU_LATENCY_MAX_US}]')}
    text = env.get(CPUS_ENV, '').strip()
    if text:
        try:
            out['cpus'] = parse_cpus(text)
        except ValueError as exc:
            raise ValueError(f'{CPUS_ENV}: {exc}') from None
    return out


def apply_from_environment(env=None, log=None):
    """The levers :data:`PRIORITY_ENV`, :data:`CPUS_ENV`, :data:`CPU_LATENCY_ENV` and
    :data:`MLOCK_ENV` ask for, for this process.

    The priority and the CPUs apply to every thread of the process that exists
    (``/proc/self/task``), and threads created later inherit them. ``log(text)`` gets one line
    per lever applied or refused.

    :returns: ``{'priority': int or None, 'realtime': bool, 'cpus': tuple or None, 'affinity':
        bool, 'cpu_latency': bool, 'mlock': bool}``.
    :raises ValueError: for a malformed value (the caller reports it as a bad parameter).
    """
    env = os.environ if env is None else env
    levers = check_environment(env)
    out = {'priority': levers['priority'], 'realtime': False, 'cpus': levers['cpus'],
           'affinity': False, 'cpu_latency': False, 'mlock': False}
    steps = []
    if levers['priority'] is not None:
        steps.append(('realtime', lambda: set_realtime(levers['priority'], all_threads=True)))
    if levers['cpus'] is not None:
        steps.append(('affinity', lambda: set_affinity(levers['cpus'], all_threads=True)))
    if levers['cpu_latency_us'] is not None:
        steps.append(('cpu_latency', lambda: hold_cpu_latency(levers['cpu_latency_us'])))
    for key, step in steps:
        ok, msg = step()
        out[key] = ok
        if log is not None:
            log(msg)
    if env.get(MLOCK_ENV, '').strip() in ('1', 'true', 'yes'):
        ok, msg = lock_memory()
        out['mlock'] = ok
        if log is not None:
            log(msg)
    return out


class Ticker:
    """Periodic deadlines ``t0 + n T`` with a sleep-then-spin wait.

    :meth:`wait` sleeps (``sleep(seconds)``, default :func:`time.sleep`; a node passes its
    executor's ``spin_once`` so callbacks run while it waits) until ``spin_s`` before the next
    deadline, then polls (``poll()``, e.g. ``spin_once(timeout_sec=0)``, or a busy loop) until
    the deadline. A tick later than ``1.5 T`` after the previous one is a missed deadline; a
    tick more than ``T`` behind its deadline drops the missed deadlines (no burst of catch-up
    ticks) and counts them as skipped.

    :param period_s: ``T`` [s].
    :param spin_s: length of the spin before each deadline [s] (0: sleep only).
    :param clock: monotonic clock [s].
    """

    def __init__(self, period_s, spin_s=2e-4, clock=time.monotonic):
        if not period_s > 0.0:
            raise ValueError(f'period {period_s!r} s must be positive')
        self.period_s = float(period_s)
        self.spin_s = max(0.0, min(float(spin_s), self.period_s))
        self.clock = clock
        self.deadline = None
        self.last_tick = None
        self.ticks = 0
        self.missed = 0
        self.skipped = 0

    def start(self, now=None):
        """Set the first deadline one period from ``now``."""
        now = self.clock() if now is None else now
        self.deadline = now + self.period_s
        self.last_tick = None

    def remaining(self, now=None):
        """Seconds to the next deadline (negative: late)."""
        now = self.clock() if now is None else now
        return self.deadline - now

    def wait(self, sleep=time.sleep, poll=None):
        """Wait for the next deadline; returns the tick's time [s] (``clock()`` at the tick)."""
        if self.deadline is None:
            self.start()
        clock = self.clock
        while True:
            rest = self.deadline - clock()
            if rest <= 0.0:
                break
            if rest > self.spin_s:
                sleep(rest - self.spin_s)
            elif poll is not None:
                poll()
        return self.tick(clock())

    def tick(self, now):
        """Book a tick at ``now`` and move the deadline on; returns ``now``."""
        if self.last_tick is not None and now - self.last_tick > 1.5 * self.period_s:
            self.missed += 1
        self.last_tick = now
        self.ticks += 1
        self.deadline += self.period_s
        if now - self.deadline > self.period_s:
            behind = int((now - self.deadline) / self.period_s)
            self.skipped += behind
            self.deadline += behind * self.period_s
        return now
