# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Every injected fault between the bridge and the unit, with real processes and real sockets.

One virtual rig (``stewart rig --faults-from-stdin``) and one plant node (``backend:=bridge``,
engaged and holding home on its own law, the valves enabled) serve every case: a fault is
written to the rig's stdin (its start counts from there), the test watches the node's
diagnostics and the rig's own event lines (``t = ... s: disabled``: when the valves went to null
at the unit), and a case that ends in the safe state is recovered with deactivate + activate
before the next. The table of these outcomes is in docs/measurements.md.

Timeouts are those of a loaded shared machine (see test_bridge_lifecycle.py): sensor 0.1 s,
unit watchdog 0.3 s; the outcomes are asserted against them.
"""

import re
import time

import pytest

pytest.importorskip('rclpy')

import bridge_rig  # noqa: E402

pytestmark = [pytest.mark.ros]

SENSOR_TIMEOUT_S = 0.1
WATCHDOG_S = 0.3
STUCK_S = 0.5
#: Slack of the safe-state time at the unit beyond the timeout that gives it: a sensor period,
#: the host's 2 ms poll, the command's trip, and the load of a shared machine.
SLACK_S = 0.1


@pytest.fixture(scope='module')
def session():
    rig, port = bridge_rig.rig('--watchdog', str(WATCHDOG_S))
    ns = bridge_rig.namespace('faults')
    plant = bridge_rig.plant(ns, port, 'engage_speed_mps:=0.2', 'realtime_priority:=75',
                             f'sensor_timeout_s:={SENSOR_TIMEOUT_S}', 'command_timeout_s:=0.2',
                             f'stuck_timeout_s:={STUCK_S}', 'settle_timeout_s:=10.0')
    m = bridge_rig.Manager(ns, data=False)
    try:
        assert m.transition('configure')[0]
        assert m.transition('activate')[0]
        yield rig, plant, m
    finally:
        m.close()
        plant.stop()
        rig.stop()


def _state(m):
    return m.last_diag()[2].get('bridge state') if m.diags else None


def _holding(m):
    """Back to holding home (after a case that ended in the safe state)."""
    if m.lifecycle_state() == 'active' and m.wait_diag(
            lambda lv, msg, v: v.get('bridge state') == 'holding' and lv == bridge_rig.OK, 1.0):
        return
    if m.lifecycle_state() == 'active':
        assert m.transition('deactivate')[0]
    assert m.transition('activate')[0], m.last_diag()
    assert m.wait_diag(lambda lv, msg, v: v.get('bridge state') == 'holding', 10.0)


def _count(m, key):
    return int(float(m.last_diag()[2].get(key, 0)))


def _inject(rig, spec):
    """Inject ``spec``; returns the rig's time of the injection [s since its fault epoch]."""
    t0 = time.monotonic()
    rig.send(spec)
    _, match = rig.wait_line(r't = ([0-9.]+) s: injected', after=t0 - 0.01, timeout=10.0)
    return float(match.group(1)), t0


def _disabled_at(rig, after):
    """The rig's time [s] of its first 'disabled' event after monotonic ``after``."""
    _, match = rig.wait_line(r't = ([0-9.]+) s: disabled', after=after, timeout=10.0)
    return float(match.group(1))


# (spec, outcome): outcome 'runs' (no safe state) with counter checks, or 'safe' with the text
# the diagnostics give and the timeout that bounds the safe state at the unit (from the fault's
# start)
RUNS = [
    ('loss=0.01+2', {'sensor packets lost': 1, 'unit: commands lost': 1}),
    ('loss=0.1+2', {'sensor packets lost': 50, 'unit: commands lost': 50}),
    ('burst=30/up', {'sensor packets lost': 30}),
    ('reorder=0.05+1/up', {'sensor packets dropped (old)': 5}),
    ('duplicate=0.05+1/up', {'sensor packets dropped (duplicate)': 5}),
    ('corrupt=0.05+1', {'sensor packets dropped (crc)': 5, 'unit: commands rejected': 5}),
    ('delay=0.03+0.3/up', {}),
    ('loss=0.1+1/down', {'unit: commands lost': 20, 'unit: held ticks': 20}),
]
SAFE = [
    ('burst=300/up', 'no valid sensor packet', SENSOR_TIMEOUT_S),
    ('delay=0.3+0.5/up', 'no valid sensor packet', SENSOR_TIMEOUT_S),
    ('silence+0.5', 'no valid sensor packet', SENSOR_TIMEOUT_S),
    ('stuck+0.5', 'no valid sensor packet', SENSOR_TIMEOUT_S),
    ('nan=l-A+0.5', 'sensor fault: length A', 0.0),
    ('range=p-B+0.5', 'sensor fault: pressure B', 0.0),
    ('frozen=l-C+1.5', 'length C', STUCK_S),
    ('supply=0.3+0.5', 'supply pressure', 0.05),
    ('burst=600/down', 'watchdog', WATCHDOG_S),
]


@pytest.mark.parametrize('spec, counters', RUNS, ids=[s for s, _ in RUNS])
def test_a_fault_the_bridge_rides_through(session, spec, counters):
    rig, plant, m = session
    _holding(m)
    before = {k: _count(m, k) for k in counters}
    safe_before = _count(m, 'safe states')
    t_inj, t0 = _inject(rig, spec)
    duration = float(re.search(r'\+([0-9.]+)', spec).group(1)) if '+' in spec else 0.3
    warned = m.wait_diag(lambda lv, msg, v: lv == bridge_rig.WARN and 'lost' in msg,
                         duration) if spec.startswith('loss=0.1+2') else None
    m.spin(max(0.0, duration - (time.monotonic() - t0)) + 0.3)
    assert m.wait_diag(lambda lv, msg, v: True, 2.0)
    assert _state(m) == 'holding', m.last_diag()
    assert _count(m, 'safe states') == safe_before
    for key, at_least in counters.items():
        assert _count(m, key) - before[key] >= at_least, (key, m.last_diag()[2])
    if warned is not None:
        assert warned, 'no WARN on diagnostics with 10 % of the sensor packets lost'
    # past events are history: the level comes back to OK
    assert m.wait_diag(lambda lv, msg, v: lv == bridge_rig.OK, 5.0), m.last_diag()


@pytest.mark.parametrize('spec, text, timeout', SAFE, ids=[s for s, _, _ in SAFE])
def test_a_fault_that_gives_the_safe_state(session, spec, text, timeout):
    rig, plant, m = session
    _holding(m)
    t_inj, t0 = _inject(rig, spec)
    assert m.wait_diag(lambda lv, msg, v: lv == bridge_rig.ERROR and text in msg, 10.0), \
        m.last_diag()
    assert m.last_diag()[2]['bridge state'] == 'safe'
    # how fast: the valves at null at the unit, counted from the injection
    t_off = _disabled_at(rig, t0)
    assert 0.0 <= t_off - t_inj <= timeout + SLACK_S, (t_off - t_inj, rig.text()[-500:])
    # latched: the fault ends, the safe state stays until deactivate + activate
    m.spin(1.6)
    assert m.last_diag()[2]['bridge state'] == 'safe'
