# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Real processes for the bridge tests: a virtual rig (``stewart rig``), a plant node with the
``bridge`` backend, and an rclpy manager in the test process (lifecycle client, e-stop client,
recorders of ``leg_state``, ``joint_states`` and ``diagnostics``).

Everything is on loopback: the rig binds 127.0.0.1 (port 0: a free one, read from its first
line), DDS discovery is LOCALHOST with the test run's ``ROS_DOMAIN_ID`` (conftest.py), and every
manager has a namespace of its own. The rig and the plant node run under ``SCHED_FIFO`` where the
OS permits it (this machine, as root): a loaded 2-core machine stalls ordinary processes for tens
of milliseconds, longer than the bridge's 20 ms sensor timeout.
"""

import itertools
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

#: diagnostic_msgs levels as the Manager keeps them (ints).
OK, WARN, ERROR = 0, 1, 2
#: SCHED_FIFO priorities of the rig and of the plant node's threads.
RIG_PRIORITY = 80
PLANT_PRIORITY = 60
_COUNT = itertools.count()


def _reader(stream, out, lock):
    for line in iter(stream.readline, ''):
        with lock:
            out.append((time.monotonic(), line.rstrip('\n')))
    stream.close()


def _die_with_parent():
    """In the child: SIGTERM when the test process dies (no orphaned 1 kHz processes)."""
    import ctypes
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass
    os.setsid()


class Proc:
    """A child process whose output lines are collected with their arrival times."""

    def __init__(self, cmd, env=None, stdin=False):
        self.cmd = cmd
        self.proc = subprocess.Popen(
            cmd, stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
            preexec_fn=_die_with_parent)
        self.lines = []
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=_reader, args=(self.proc.stdout, self.lines,
                                                              self._lock), daemon=True)
        self._thread.start()

    def text(self):
        """Everything printed so far."""
        with self._lock:
            return '\n'.join(line for _, line in self.lines)

    def wait_line(self, pattern, timeout=60.0, after=0.0):
        """The first line matching ``pattern`` that arrived after ``after`` (monotonic), as
        ``(arrival, match)``; raises AssertionError on timeout or an early exit.
        """
        rx = re.compile(pattern)
        end = time.monotonic() + timeout
        while True:
            with self._lock:
                for t, line in self.lines:
                    if t >= after:
                        m = rx.search(line)
                        if m:
                            return t, m
            if time.monotonic() > end:
                raise AssertionError(f'no line /{pattern}/ within {timeout} s; output:\n'
                                     f'{self.text()[-3000:]}')
            if self.proc.poll() is not None:
                time.sleep(0.2)
                with self._lock:
                    if not any(rx.search(line) for t, line in self.lines if t >= after):
                        raise AssertionError(f'exited ({self.proc.returncode}) before '
                                             f'/{pattern}/; output:\n{self.text()[-3000:]}')
            time.sleep(0.01)

    def send(self, line):
        """Write one line to the child's stdin."""
        self.proc.stdin.write(line + '\n')
        self.proc.stdin.flush()

    def stop(self, timeout=10.0):
        """SIGINT to the process group, SIGKILL after ``timeout``; returns the exit status."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self._thread.join(timeout=5.0)
        return self.proc.returncode


def rig(*args, priority=RIG_PRIORITY):
    """Start ``stewart rig --port 0 --faults-from-stdin ARGS``; returns ``(Proc, port)``."""
    cmd = [sys.executable, '-m', 'stewart_platform.app.cli', 'rig', '--bind', '127.0.0.1',
           '--port', '0', '--faults-from-stdin', '--realtime-priority', str(priority),
           *args]
    p = Proc(cmd, stdin=True)
    _, m = p.wait_line(r'listening on 127\.0\.0\.1:(\d+)')
    return p, int(m.group(1))


def node_env(priority=PLANT_PRIORITY):
    """The environment of a node process: loopback DDS, the run's domain, SCHED_FIFO."""
    env = dict(os.environ)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env['PYTHONUNBUFFERED'] = '1'
    if priority:
        env['STEWART_RT_PRIORITY'] = str(priority)
    from stewart_platform.ros.dds import use_fastdds_profile
    use_fastdds_profile(env)
    return env


def plant(namespace, port, *params, priority=PLANT_PRIORITY):
    """Start the plant node with ``backend:=bridge`` to ``port`` in ``namespace``."""
    cmd = [sys.executable, '-m', 'stewart_sim.plant_node', '--ros-args', '-r',
           f'__ns:={namespace}', '-p', 'backend:=bridge', '-p', f'unit_port:={port}',
           '-p', 'diagnostics_period_s:=0.1', '-p', 'executor:=events']
    for p in params:
        cmd += ['-p', p]
    return Proc(cmd, env=node_env(priority))


def namespace(prefix='bridge'):
    """A namespace of its own for one manager."""
    return f'/{prefix}{os.getpid()}_{next(_COUNT)}'


class Manager:
    """The test's rclpy side: lifecycle and e-stop clients, recorders, publishers."""

    def __init__(self, ns, node='plant_node', data=True):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from lifecycle_msgs.srv import ChangeState, GetState
        from rclpy.experimental import EventsExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger

        from stewart_platform.ros import messages as ros_io
        from stewart_platform.ros import qos
        self.rclpy, self.ros_io = rclpy, ros_io
        self.ns = ns
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context)
        self.node = rclpy.create_node('manager', namespace=ns, context=self.context)
        # the EventsExecutor keeps up with two 1 kHz topics and the service calls
        self.exe = EventsExecutor(context=self.context)
        self.exe.add_node(self.node)
        self.change = self.node.create_client(ChangeState, f'{ns}/{node}/change_state')
        self.get = self.node.create_client(GetState, f'{ns}/{node}/get_state')
        self.estop_client = self.node.create_client(Trigger, f'{ns}/{node}/estop')
        self._raw_states, self._raw_joints, self.diags = [], [], []
        self._types_msg = (Float64MultiArray, JointState)
        # the 1 kHz data on a context and a thread of their own: a manager that lags behind
        # them (a niced test process on a loaded machine) must not delay the service calls
        self.data_context = rclpy.Context()
        rclpy.init(args=[], context=self.data_context)
        self.data_node = rclpy.create_node('manager_data', namespace=ns,
                                           context=self.data_context)
        if data:
            self.data_node.create_subscription(Float64MultiArray, 'leg_state', self._on_state,
                                               qos.DEEP_READER, raw=True)
            self.data_node.create_subscription(JointState, 'joint_states',
                                               self._raw_joints.append, qos.DEEP_READER,
                                               raw=True)
        self.data_exe = EventsExecutor(context=self.data_context)
        self.data_exe.add_node(self.data_node)
        self._data_run = True
        self._data_thread = threading.Thread(target=self._spin_data, daemon=True)
        self._data_thread.start()
        self.node.create_subscription(DiagnosticArray, 'diagnostics', self._on_diag,
                                      qos.DIAGNOSTICS)
        self.pub_command = None          # created on first use: a second publisher there is
        self._qos = qos                  # what the plant refuses (a test may want either)
        self.pub_setpoint = self.node.create_publisher(Float64MultiArray,
                                                       'leg_length_setpoint', qos.LOOP)
        self._types = (ChangeState, GetState, Trigger)

    def _spin_data(self):
        while self._data_run:
            self.data_exe.spin_once(timeout_sec=0.05)

    def _on_state(self, data):
        self._raw_states.append((time.monotonic(), data))

    @property
    def n_states(self):
        """Number of leg_state messages received so far."""
        return len(self._raw_states)

    def states(self, n=None, since=None):
        """The last ``n`` (or those that arrived after monotonic ``since``) leg_states as
        ``[(arrival, leg_state (6, 3))]`` (decoded now; the rest stay bytes).
        """
        from rclpy.serialization import deserialize_message
        raw = list(self._raw_states)
        if since is not None:
            raw = [(t, d) for t, d in raw if t >= since]
        if n is not None:
            raw = raw[-n:]
        return [(t, self.ros_io.read_leg_state(deserialize_message(d, self._types_msg[0]),
                                               allow_nonfinite=True)) for t, d in raw]

    def lengths_after(self, stamp_ns=None, n=20, timeout=10.0):
        """Mean leg lengths (6,) of ``n`` joint_states stamped after ``stamp_ns`` (default:
        now, system time): the data of a moment, whatever the lag of this process.
        """
        t = time.time_ns() if stamp_ns is None else stamp_ns
        got = []

        def enough():
            got[:] = [y[:, 0] for s, y, _ in self.joints(4 * n) if s >= t]
            return len(got) >= n

        assert self.spin_until(enough, timeout), f'no {n} joint_states after {t} ns'
        return np.mean(got[:n], axis=0)

    def joints(self, n=100):
        """``[(stamp_ns, leg_state, effort)]`` of the last ``n`` joint_states."""
        from rclpy.serialization import deserialize_message
        return [self.ros_io.read_joint_state(deserialize_message(d, self._types_msg[1]))
                for d in list(self._raw_joints)[-n:]]

    def _on_diag(self, msg):
        stamp = self.ros_io.stamp_to_ns(msg.header.stamp)
        for st in msg.status:
            if st.name.endswith(': plant'):
                level = int.from_bytes(st.level, 'little') if isinstance(st.level, bytes) \
                    else int(st.level)
                self.diags.append((stamp, level, st.message,
                                   {kv.key: kv.value for kv in st.values}))

    def lengths(self, timeout=10.0):
        """The leg lengths (6,) [m] of the plant's first diagnostics stamped after now (system
        time): the state of a moment from the 10 Hz diagnostics, whatever the lag of this
        process behind the 1 kHz topics.
        """
        t = time.time_ns()
        ok = self.spin_until(lambda: self.diags and self.diags[-1][0] > t and
                             'leg lengths [m]' in self.diags[-1][3], timeout)
        assert ok, f'no diagnostics with leg lengths within {timeout} s'
        text = self.diags[-1][3]['leg lengths [m]']
        return np.array([float(v) for v in text.strip('[]').split(',')])

    def spin(self, seconds):
        """Spin for ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.exe.spin_once(timeout_sec=0.01)

    def spin_until(self, cond, timeout):
        """Spin until ``cond()``; returns whether it came."""
        end = time.monotonic() + timeout
        while not cond():
            if time.monotonic() > end:
                return False
            self.exe.spin_once(timeout_sec=0.01)
        return True

    def call(self, client, request, timeout=60.0):
        """Call a service; returns the response (AssertionError on timeout)."""
        assert client.wait_for_service(timeout_sec=60.0), f'{client.srv_name} not available'
        future = client.call_async(request)
        end = time.monotonic() + timeout
        while not future.done():
            assert time.monotonic() < end, f'{client.srv_name}: no response in {timeout} s'
            self.exe.spin_once(timeout_sec=0.01)
        return future.result()

    def transition(self, label, timeout=60.0):
        """A lifecycle transition by label (``'configure'``, ...): ``(success, seconds)``."""
        change_state = self._types[0]
        req = change_state.Request()
        req.transition.label = label
        t0 = time.monotonic()
        res = self.call(self.change, req, timeout)
        return res.success, time.monotonic() - t0

    def lifecycle_state(self):
        """The node's lifecycle state label."""
        return self.call(self.get, self._types[1].Request()).current_state.label

    def estop(self):
        """Call ``~/estop``; returns the response."""
        return self.call(self.estop_client, self._types[2].Request())

    def last_diag(self):
        """``(level, message, values)`` of the latest plant diagnostics, or ``None``."""
        return self.diags[-1][1:] if self.diags else None

    def wait_diag(self, pred, timeout):
        """Spin until the latest diagnostics satisfy ``pred(level, message, values)``."""
        return self.spin_until(lambda: self.diags and pred(*self.diags[-1][1:]), timeout)

    def command(self, u):
        """Publish one valve_command (the publisher is created on the first call)."""
        if self.pub_command is None:
            from std_msgs.msg import Float64MultiArray
            self.pub_command = self.node.create_publisher(Float64MultiArray, 'valve_command',
                                                          self._qos.LOOP)
        self.pub_command.publish(self.ros_io.leg_vector_msg(u))

    def setpoint(self, lengths):
        """Publish one leg_length_setpoint."""
        self.pub_setpoint.publish(self.ros_io.leg_vector_msg(lengths))

    def close(self):
        """Destroy the nodes and shut the contexts down."""
        self._data_run = False
        self._data_thread.join(timeout=2.0)
        self.data_exe.remove_node(self.data_node)
        self.data_node.destroy_node()
        self.data_exe.shutdown(timeout_sec=1.0)
        self.rclpy.try_shutdown(context=self.data_context)
        self.exe.remove_node(self.node)
        self.node.destroy_node()
        self.exe.shutdown(timeout_sec=1.0)
        self.rclpy.try_shutdown(context=self.context)


def controller(namespace, *params, priority=PLANT_PRIORITY):
    """Start the controller node (wall clock, EventsExecutor) in ``namespace``, without its own
    fade-in (``engage_time_s`` 0): with the bridge the host engages (its ramp to home and the
    handover), as ``launch/bridge.launch.xml`` sets it.
    """
    cmd = [sys.executable, '-m', 'stewart_control.controller_node', '--ros-args', '-r',
           f'__ns:={namespace}', '-p', 'executor:=events', '-p', 'engage_time_s:=0.0']
    for p in params:
        cmd += ['-p', p]
    return Proc(cmd, env=node_env(priority))


def composed(namespace, port, params_dir, plant_params=(), controller_params=(),
             kinematics=False, priority=PLANT_PRIORITY, valve_process=False):
    """Start the composed process (the bridge plant and the controller, linked in-process:
    :mod:`stewart_platform.app.bringup.composed`; ``kinematics``: the kinematics node too) in
    ``namespace``; each node's parameters go to a parameter file in ``params_dir`` under its
    ``/**/`` key, as ``stewart run`` writes it. ``valve_process``: the valve loop in a process
    of its own (``--valve-process``).
    """
    from stewart_platform.app.bringup.commands import params_file_text
    nodes = {'plant_node': ['backend: bridge', f'unit_port: {port}',
                            'diagnostics_period_s: 0.1', *plant_params],
             'controller_node': ['engage_time_s: 0.0', *controller_params]}
    path = Path(params_dir) / 'composed.yaml'
    path.write_text(params_file_text({node: [p.split(': ', 1) for p in params]
                                      for node, params in nodes.items()}))
    cmd = [sys.executable, '-m', 'stewart_platform.app.bringup.composed',
           *(['--kinematics'] if kinematics else []),
           *(['--valve-process'] if valve_process else []), '--ros-args', '-r',
           f'__ns:={namespace}', '-p', 'executor:=events', '--params-file', str(path)]
    return Proc(cmd, env=node_env(priority))
