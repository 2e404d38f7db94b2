# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The node-parameter schema: checks, descriptors, preset loading, start-up and run-time errors."""

import os
import subprocess
import sys

import numpy as np
import pytest
import yaml

pytest.importorskip('rclpy')

from rcl_interfaces.msg import ParameterType  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from ros_rig import Rig  # noqa: E402

from stewart_platform.errors import ParameterError  # noqa: E402
from stewart_platform.preset import load_preset  # noqa: E402
from stewart_platform.ros.params import COMMON_PARAMS, NodeParameters, descriptor, preset_params  # noqa: E402
from stewart_platform.schema import (
    PRESET_FIELDS,  # noqa: E402
    Param,  # noqa: E402
)

pytestmark = pytest.mark.ros


# -- Param alone ------------------------------------------------------------------------

def test_descriptor_carries_type_range_read_only_and_unit():
    d = descriptor(Param('kp', 'float', 1.0, '1/m^2', 0.0, 1e6, description='gain'))
    assert d.type == ParameterType.PARAMETER_DOUBLE and not d.read_only
    assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == \
        (0.0, 1e6)
    assert '[1/m^2]' in d.description and d.additional_constraints == '[0, 1e+06] 1/m^2'
    d = descriptor(Param('n', 'int', 1, '-', 0, 100, read_only=True))
    assert d.type == ParameterType.PARAMETER_INTEGER and d.read_only
    assert (d.integer_range[0].from_value, d.integer_range[0].to_value) == (0, 100)
    d = descriptor(Param('x', 'float', 1.0))
    assert not d.floating_point_range       # unbounded: no range


def test_preset_params_cover_the_schema_with_the_default_preset():
    specs = {p.name: p for p in preset_params()}
    assert set(specs) == {f.name for f in PRESET_FIELDS}
    values = load_preset().values
    for name, spec in specs.items():
        assert spec.read_only
        want = values[name]
        got = spec.default
        assert (list(want) if isinstance(want, tuple) else want) == got
        if spec.kind == 'float':
            assert isinstance(got, float)       # float defaults, see docs/ros2_on_pypi.md


# -- declared on a node ---------------------------------------------------------------------

MY_PARAMS = (Param('gain', 'float', 2.0, '-', 0.0, 10.0),
             Param('fixed', 'float', 1.0, 's', 0.0, 5.0, read_only=True),
             Param('late', 'float', None, '-', 0.0, 1e9),
             Param('period', 'float', 0.5, 's', 0.0, 1.0, low_open=True))


class _Params(Node):
    def __init__(self, **kwargs):
        super().__init__('params_probe', **kwargs)
        self.changes = []
        self.params = NodeParameters(
            self, MY_PARAMS,
            lambda platform, values, name: {'late': platform.body.mass} if name == 'late'
            else None,
            self._on_change)

    def _on_change(self, changed):
        if changed.get('gain') == 7.0:
            raise ValueError('gain 7 is unlucky')
        self.changes.append(changed)


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def test_defaults_and_preset_platform(rig):
    node = rig.make(_Params)
    try:
        prm = node.params
        assert prm['gain'] == 2.0 and prm['late'] == 140.0      # default from the preset
        assert prm['diagnostics_period_s'] == 0.5 and prm['frame_id'] == 'stewart_base'
        assert prm.platform.values == load_preset().values
        assert list(node.get_parameter('geometry.home_pose').value) == \
            [0.0, 0.0, -1.0501, 0.0, 0.0, 0.0]
        d = node.describe_parameter('platform.mass_kg')
        assert d.read_only and d.floating_point_range[0].to_value == 1e5
    finally:
        node.destroy_node()


def test_params_file_loads_the_preset_with_integers_for_floats(rig, repo_root, tmp_path):
    doc = yaml.safe_load((repo_root / 'config' / 'ubc_1997.yaml').read_text())
    params = doc['/**']['ros__parameters']
    params['platform']['mass_kg'] = 150                     # an INTEGER for a float field
    params['platform']['com_m'] = [0, 0, 0]                 # an INTEGER array for floats
    params['preset_name'] = 'heavier'
    path = tmp_path / 'heavier.yaml'
    path.write_text(yaml.safe_dump(doc))
    node = _Params(context=rig.context, namespace=rig.ns,
                   cli_args=['--ros-args', '--params-file', str(path), '-p', 'gain:=3'])
    try:
        platform = node.params.platform
        assert platform.name == 'heavier' and platform.body.mass == 150.0
        assert np.array_equal(platform.body.p_com, np.zeros(3))
        assert node.params['gain'] == 3.0
        assert node.get_parameter('platform.mass_kg').type_ == Parameter.Type.DOUBLE
    finally:
        node.destroy_node()


def test_the_shipped_preset_file_gives_the_default_platform(rig, repo_root):
    node = _Params(context=rig.context, namespace=rig.ns,
                   cli_args=['--ros-args', '--params-file',
                             str(repo_root / 'config' / 'ubc_1997.yaml')])
    try:
        assert node.params.platform.values == load_preset().values
    finally:
        node.destroy_node()


@pytest.mark.parametrize('name, value, text', [
    ('platform.mass_kg', 2e6, 'parameter platform.mass_kg = 2000000.0 is out of range; '
                              'allowed [0.1, 100000] kg'),
    ('valve.dac_bits', 40, 'parameter valve.dac_bits = 40 is out of range; allowed [1, 32] bit'),
    ('geometry.home_pose', [0.0, 0.0, -1.05], 'parameter geometry.home_pose'),
    ('actuator.rod_diameter_m', 0.05, 'parameter actuator.rod_diameter_m'),   # whole preset
    ('gain', -1.0, 'parameter gain = -1.0 is out of range; allowed [0, 10]'),
    ('gain', 'high', 'parameter gain'),
    ('diagnostics_period_s', 5.0, 'allowed [0.1, 1] s'),
])
def test_bad_start_value_raises_naming_the_parameter(rig, name, value, text):
    with pytest.raises(ParameterError) as err:
        rig.make(_Params, **{name: value})
    assert text in str(err.value)
    assert err.value.name == name


def test_run_time_changes_are_validated(rig):
    node = rig.make(_Params)
    try:
        ok = node.set_parameters([Parameter('gain', value=4)])[0]          # INTEGER accepted
        assert ok.successful and node.params['gain'] == 4.0
        assert node.get_parameter('gain').value == 4.0
        assert node.changes == [{'gain': 4.0}]
        bad = node.set_parameters([Parameter('gain', value=11.0)])[0]
        assert not bad.successful and 'gain' in bad.reason and '10' in bad.reason
        assert node.params['gain'] == 4.0
        bad = node.set_parameters([Parameter('gain', value='x')])[0]
        assert not bad.successful and node.params['gain'] == 4.0
        openlow = node.set_parameters([Parameter('period', value=0.0)])[0]   # our callback
        assert not openlow.successful
        assert openlow.reason == 'parameter period = 0.0 is out of range; allowed (0, 1] s'
        veto = node.set_parameters([Parameter('gain', value=7.0)])[0]
        assert not veto.successful and 'unlucky' in veto.reason
        ro = node.set_parameters([Parameter('fixed', value=2.0)])[0]
        assert not ro.successful
        ro = node.set_parameters([Parameter('platform.mass_kg', value=100.0)])[0]
        assert not ro.successful and node.params.platform.body.mass == 140.0
    finally:
        node.destroy_node()


def test_common_params_are_declared_by_every_node_type():
    from stewart_control.controller_node import PARAMS as C
    from stewart_control.kinematics_node import PARAMS as K
    from stewart_control.trajectory_node import PARAMS as T
    from stewart_sim.plant_node import PARAMS as P
    common = {p.name for p in COMMON_PARAMS}
    preset = {f.name for f in PRESET_FIELDS}
    for specs in (C, T, K, P):
        names = [p.name for p in specs]
        assert len(names) == len(set(names))
        assert not (set(names) & (common | preset))
        for p in specs:
            if p.kind == 'float' and p.default is not None:
                assert isinstance(p.default, float), p.name


# -- a real process -------------------------------------------------------------------------

def _run_node(module, *ros_args, timeout=60):
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return subprocess.run([sys.executable, '-m', module, '--ros-args', *ros_args],
                          env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                          timeout=timeout)


def test_process_with_a_bad_parameter_exits_non_zero_with_one_line():
    proc = _run_node('stewart_sim.plant_node', '-p', 'platform.mass_kg:=2e6')
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert lines == ['plant_node: error: parameter platform.mass_kg = 2000000.0 is out of '
                     'range; allowed [0.1, 100000] kg'], proc.stderr


def test_process_with_a_bad_choice_exits_non_zero_with_one_line():
    proc = _run_node('stewart_control.controller_node', '-p', 'law:=pid')
    assert proc.returncode == 2, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('controller_node: error: parameter law')
    assert 'one of p, pressure_feedback, model_based' in lines[0]


@pytest.mark.parametrize('text', ['4096', 'one', '0-'])
def test_a_bridge_cpu_list_it_cannot_use_names_the_parameter(rig, text):
    from stewart_platform.errors import ParameterError
    from stewart_sim.plant_node import BridgePlantNode
    with pytest.raises(ParameterError) as err:
        rig.make(BridgePlantNode, backend='bridge', unit_port=5600, realtime_cpus=text)
    assert err.value.name == 'realtime_cpus' and repr(text) in str(err.value), str(err.value)


def test_the_bridge_node_refuses_run_time_changes_it_would_not_apply(rig):
    """The bridge copies its settings at start-up: ``command_timeout_s`` (run-time settable on
    the sim plant) is read-only there, so ``ros2 param set`` says no instead of doing nothing.
    No socket is opened before configure.
    """
    from stewart_sim.plant_node import BridgePlantNode
    node = rig.make(BridgePlantNode, backend='bridge', unit_port=5600)
    try:
        assert node.describe_parameter('command_timeout_s').read_only
        res = node.set_parameters([Parameter('command_timeout_s', value=1.0)])[0]
        assert not res.successful
        assert node.host is None and node.settings.command_timeout_s == 0.05
        assert node.settings.realtime_cpus == ()        # empty: the process's CPUs
    finally:
        node.destroy_node()
    cpu = max(os.sched_getaffinity(0))      # -p realtime_cpus:=1 is an integer on the line
    node = rig.make(BridgePlantNode, backend='bridge', unit_port=5600, realtime_cpus=cpu)
    try:
        assert node.settings.realtime_cpus == (cpu,)
        assert node.get_parameter('realtime_cpus').value == str(cpu)
    finally:
        node.destroy_node()
