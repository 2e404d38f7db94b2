# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The XML launch files in launch/, checked without the launch package.

Every node's executable is one of setup.py's, every parameter file exists, every parameter a
launch file sets is declared by that node (its ``PARAMS``, the common parameters, the preset
fields, ``use_sim_time``) and the launch defaults pass the node's own check; every ``$(var X)`` is
an argument of its file, and every included file and argument exists. ``ros2 launch`` itself is
not installed here (no PyPI wheel); ``docs/nodes.md`` says how the files were run with it.
"""

import ast
import importlib
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytest.importorskip('rclpy')

from stewart_platform.ros.params import COMMON_PARAMS  # noqa: E402
from stewart_platform.schema import PRESET_FIELDS  # noqa: E402

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parent.parent
LAUNCH_FILES = sorted((ROOT / 'launch').glob('*.launch.xml'))
SHARE = '$(find-pkg-share stewart_platform)'
VAR = re.compile(r'\$\(var ([A-Za-z_][A-Za-z0-9_]*)\)')


def executables():
    """``{executable: 'module:function'}`` of setup.py's ``EXECUTABLES``."""
    tree = ast.parse((ROOT / 'setup.py').read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and node.targets[0].id == 'EXECUTABLES':
            return ast.literal_eval(node.value)
    raise AssertionError('setup.py has no EXECUTABLES')


def args_of(root):
    """``{name: default or None}`` of a launch file's ``<arg>`` s."""
    return {a.get('name'): a.get('default') for a in root.findall('arg') if a.get('name')}


def substitute(text, args):
    """The text with ``$(find-pkg-share stewart_platform)`` and ``$(var X)`` (defaults) put in."""
    text = VAR.sub(lambda m: args[m.group(1)] or '', text)
    return text.replace(SHARE, str(ROOT))


def node_params(executable):
    """``{name: Param}`` a node declares (its own, the common ones, the preset fields)."""
    module = importlib.import_module(executables()[executable].split(':')[0])
    specs = list(module.PARAMS) + list(getattr(module, 'BRIDGE_PARAMS', ())) + \
        list(COMMON_PARAMS) + list(PRESET_FIELDS)
    return {p.name: p for p in specs}


def test_the_launch_files_exist():
    names = {p.name for p in LAUNCH_FILES}
    assert {'pipeline.launch.xml', 'external_pose.launch.xml', 'bridge.launch.xml'} <= names


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_every_var_is_an_argument(path):
    root = ET.parse(path).getroot()
    args = args_of(root)
    used = set(VAR.findall(path.read_text()))
    assert used <= set(args), f'{path.name}: undeclared {sorted(used - set(args))}'
    for name, default in args.items():
        assert default is not None, f'{path.name}: argument {name} needs a default'


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_nodes_executables_parameter_files_and_parameters(path):
    root = ET.parse(path).getroot()
    args = args_of(root)
    exes = executables()
    nodes = list(root.iter('node'))
    for node in nodes:
        assert node.get('pkg') == 'stewart_platform'
        exe = node.get('exec')
        assert exe in exes, f'{path.name}: no executable {exe}'
        declared = node_params(exe)
        for param in node.iter('param'):
            if param.get('from') is not None:
                file = Path(substitute(param.get('from'), args))
                assert file.is_file(), f'{path.name}: {exe}: no parameter file {file}'
                continue
            name = param.get('name')
            assert name == 'use_sim_time' or name in declared, f'{exe}: no parameter {name}'
            if name in declared:
                spec = declared[name]
                value = substitute(param.get('value'), args)
                typed = {'float': float, 'int': int, 'bool': lambda v: v == 'true',
                         'string': str}.get(spec.kind, str)(value)
                spec.check(typed)              # the launch default is a valid value
    for sp in root.iter('set_parameter'):
        assert sp.get('name') == 'use_sim_time'


@pytest.mark.parametrize('path', LAUNCH_FILES, ids=lambda p: p.name)
def test_includes_exist_with_their_arguments(path):
    root = ET.parse(path).getroot()
    args = args_of(root)
    for inc in root.iter('include'):
        target = Path(substitute(inc.get('file'), args))
        assert target.is_file(), f'{path.name}: no {target}'
        theirs = args_of(ET.parse(target).getroot())
        given = {a.get('name') for a in inc.iter('arg')}
        assert given <= set(theirs), f'{path.name}: {target.name} has no {given - set(theirs)}'


def test_the_pipeline_starts_the_four_nodes_and_the_view():
    root = ET.parse(ROOT / 'launch' / 'pipeline.launch.xml').getroot()
    assert {n.get('exec') for n in root.iter('node')} == {
        'trajectory_node', 'kinematics_node', 'controller_node', 'plant_node', 'viz_node'}
    external = ET.parse(ROOT / 'launch' / 'external_pose.launch.xml').getroot()
    trajectory = [a for a in external.iter('arg') if a.get('name') == 'trajectory']
    assert trajectory and trajectory[0].get('value') == 'false'


def test_a_bad_launch_value_would_be_refused_by_the_node():
    """What the node's own check says to a bad ``mode:=`` (the error ros2 launch prints)."""
    spec = node_params('plant_node')['mode']
    with pytest.raises(ValueError, match='parameter mode'):
        spec.check('fast')


def test_the_launch_arguments_are_checked_by_the_nodes_schema():
    """What ``ros2 launch`` evaluates before it starts a node (launch/pipeline.launch.xml's
    ``arguments_checked``): a bad argument raises the node's one-line error.
    """
    from stewart_platform.app import launch_check
    from stewart_platform.errors import StewartError
    root = ET.parse(ROOT / 'launch' / 'pipeline.launch.xml').getroot()
    text = next(let.get('value') for let in root.iter('let')
                if let.get('name') == 'arguments_checked')
    checked = set(re.findall(r'(\w+)=\'\$\(var \1\)\'', text))
    assert checked == set(args_of(root))            # every argument of the file is checked
    good = {k: substitute(v, args_of(root)) for k, v in args_of(root).items()}
    assert launch_check.check(**good) == 'ok'
    for key, bad in (('mode', 'fast'), ('law', 'pid'), ('amplitude', '7'), ('view', 'maybe'),
                     ('namespace', '9rig'), ('max_samples', '-1'),
                     ('preset', str(ROOT / 'README.md'))):
        with pytest.raises(StewartError) as err:
            launch_check.check(**dict(good, **{key: bad}))
        assert '\n' not in str(err.value) and bad.split('/')[-1] in str(err.value)
    assert launch_check.clock_topic('/rig1/') == '/rig1/clock'
    assert launch_check.clock_topic('') == '/clock'


def test_the_bridge_starts_the_plant_on_the_unit_with_the_controller_and_kinematics():
    root = ET.parse(ROOT / 'launch' / 'bridge.launch.xml').getroot()
    nodes = {n.get('exec'): n for n in root.iter('node')}
    assert set(nodes) == {'trajectory_node', 'kinematics_node', 'controller_node', 'plant_node'}
    assert nodes['trajectory_node'].get('if') == '$(var trajectory)'
    plant = {p.get('name'): p.get('value') for p in nodes['plant_node'].iter('param')}
    assert plant['backend'] == 'bridge' and plant['mode'] == 'realtime'
    assert plant['unit_address'] == '$(var unit_address)'
    assert plant['unit_port'] == '$(var unit_port)'
    assert nodes['plant_node'].get('on_exit') == 'shutdown'
    # hardware runs on the wall clock: no node waits for a /clock nobody publishes
    assert [sp.get('value') for sp in root.iter('set_parameter')] == ['false']
    remap = next(root.iter('set_remap'))
    assert remap.get('from') == '/clock' and 'clock_topic' in remap.get('to')


def test_the_bridge_arguments_are_checked_by_the_nodes_schema():
    from stewart_platform.app import launch_check
    from stewart_platform.errors import StewartError
    root = ET.parse(ROOT / 'launch' / 'bridge.launch.xml').getroot()
    text = next(let.get('value') for let in root.iter('let')
                if let.get('name') == 'arguments_checked')
    checked = set(re.findall(r'(\w+)=\'\$\(var \1\)\'', text))
    assert checked == set(args_of(root))
    good = {k: substitute(v, args_of(root)) for k, v in args_of(root).items()}
    assert launch_check.check(**good) == 'ok'
    for key, bad in (('unit_port', '70000'), ('unit_port', 'x'), ('autostart', 'maybe'),
                     ('law', 'pid'), ('trajectory', 'yes'), ('namespace', '9rig')):
        with pytest.raises(StewartError) as err:
            launch_check.check(**dict(good, **{key: bad}))
        assert '\n' not in str(err.value) and bad in str(err.value)


def test_the_launch_files_check_in_a_child_process():
    """The launch process does not import the node modules (its own exit stays fast): the
    check runs in a child, and a bad argument still raises the node's one line.
    """
    from stewart_platform.app import launch_check
    from stewart_platform.errors import StewartError
    for name in ('pipeline.launch.xml', 'bridge.launch.xml'):
        assert '.check_in_child(' in (ROOT / 'launch' / name).read_text()
    with pytest.raises(StewartError) as err:
        launch_check.check_in_child(mode='fast', unit_port='5600')
    assert str(err.value).startswith('parameter mode') and "'fast'" in str(err.value)
    assert launch_check.check_in_child(unit_port='5600', law='p') == 'ok'
