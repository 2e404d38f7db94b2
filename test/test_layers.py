# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The layer rule, read from the sources (ast): arrows point down, no cycles, ROS only at the top.

Layers, bottom to top (``docs/architecture.md``):

========  ================================================  ========================
layer     modules                                           may import (project)
========  ================================================  ========================
model     ``stewart_platform.<module>`` (top level)         model
ros       ``stewart_platform.ros.*``                        model, ros
control   ``stewart_control.*`` except ``*_node``           model, control
sim       ``stewart_sim.*`` except ``*_node``               model, control, sim
nodes     ``stewart_control.*_node``, ``stewart_sim.*_node`` model, ros, control, sim
app       ``stewart_platform.app.*``                        everything
========  ================================================  ========================

ROS packages (rclpy and the message packages) may be imported only by ``ros``, ``nodes`` and
``app``. Every import counts, also those inside functions. The test parses files only: it imports
nothing of the project, so it runs in the model venv too.
"""

import ast
from pathlib import Path

import pytest

pytestmark = pytest.mark.model

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ('stewart_platform', 'stewart_control', 'stewart_sim')
ROS_PACKAGES = frozenset({
    'rclpy', 'rcl_interfaces', 'std_msgs', 'std_srvs', 'geometry_msgs', 'diagnostic_msgs',
    'rosgraph_msgs', 'builtin_interfaces', 'sensor_msgs', 'visualization_msgs', 'nav_msgs',
    'lifecycle_msgs', 'rosidl_runtime_py', 'ament_index_python', 'rpyutils', 'launch',
    'launch_ros'})
ALLOWED = {
    'model': {'model'},
    'ros': {'model', 'ros'},
    'control': {'model', 'control'},
    'sim': {'model', 'control', 'sim'},
    'nodes': {'model', 'ros', 'control', 'sim'},
    'app': {'model', 'ros', 'control', 'sim', 'nodes', 'app'},
}
MAY_IMPORT_ROS = {'ros', 'nodes', 'app'}


def module_files():
    """``{dotted module name: path}`` of every module of the three packages."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob('*.py')):
            parts = list(path.relative_to(ROOT).with_suffix('').parts)
            if parts[-1] == '__init__':
                parts = parts[:-1]
            out['.'.join(parts)] = path
    return out


def layer_of(module):
    """The layer of a project module (see the module docstring)."""
    parts = module.split('.')
    if parts[0] == 'stewart_platform':
        if len(parts) > 1 and parts[1] == 'app':
            return 'app'
        if len(parts) > 1 and parts[1] == 'ros':
            return 'ros'
        return 'model'
    if parts[-1].endswith('_node'):
        return 'nodes'
    return {'stewart_control': 'control', 'stewart_sim': 'sim'}[parts[0]]


def imports_of(path, module, modules):
    """Project modules and top-level external packages that ``path`` imports: two sets."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == '__init__.py'
    project, external = set(), set()

    def add(name):
        top = name.split('.')[0]
        if top in PACKAGES:
            # the longest prefix that is a module of ours
            parts = name.split('.')
            while parts and '.'.join(parts) not in modules:
                parts.pop()
            if parts:
                project.add('.'.join(parts))
        else:
            external.add(top)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split('.')
                if not is_package:
                    base = base[:-1]
                base = base[:len(base) - (node.level - 1)]
                name = '.'.join(base + ([node.module] if node.module else []))
            else:
                name = node.module
            add(name)
            for alias in node.names:         # 'from pkg import submodule'
                if f'{name}.{alias.name}' in modules:
                    add(f'{name}.{alias.name}')
    project.discard(module)
    return project, external


@pytest.fixture(scope='module')
def graph():
    modules = module_files()
    return modules, {m: imports_of(p, m, modules) for m, p in modules.items()}


def test_every_module_has_a_layer(graph):
    modules, _ = graph
    assert len(modules) > 40
    layers = {layer_of(m) for m in modules}
    assert layers == set(ALLOWED)


def test_imports_point_down(graph):
    _, deps = graph
    bad = []
    for module, (project, _) in sorted(deps.items()):
        own = layer_of(module)
        for target in sorted(project):
            if target.split('.')[0] in PACKAGES and target in PACKAGES:
                continue                     # a bare package __init__ holds nothing
            if layer_of(target) not in ALLOWED[own]:
                bad.append(f'{module} ({own}) imports {target} ({layer_of(target)})')
    assert not bad, '\n'.join(bad)


def test_ros_only_in_ros_nodes_and_app(graph):
    _, deps = graph
    bad = [f'{m} ({layer_of(m)}) imports {sorted(ext & ROS_PACKAGES)}'
           for m, (_, ext) in sorted(deps.items())
           if ext & ROS_PACKAGES and layer_of(m) not in MAY_IMPORT_ROS]
    assert not bad, '\n'.join(bad)


def test_no_import_cycles(graph):
    """Tarjan's strongly connected components of the module graph: all of size one."""
    _, deps = graph
    edges = {m: sorted(p for p in project if p in deps) for m, (project, _) in deps.items()}
    index, low, on_stack, stack, cycles = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    assert not cycles, f'import cycles: {cycles}'


def test_the_rule_catches_a_violation(tmp_path):
    """The checker itself: an upward import and a ROS import in the model are both seen."""
    pkg = tmp_path / 'stewart_platform'
    pkg.mkdir()
    bad = pkg / 'kinematics.py'
    bad.write_text('import rclpy\n\n\ndef f():\n    from stewart_sim.plant import Plant\n')
    modules = {'stewart_platform.kinematics': bad, 'stewart_sim.plant': bad}
    project, external = imports_of(bad, 'stewart_platform.kinematics', modules)
    assert project == {'stewart_sim.plant'} and 'rclpy' in external
    assert layer_of('stewart_sim.plant') not in ALLOWED['model']


def _marks(tree):
    """The marker names of a test module's ``pytestmark``."""
    names = set()
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == 'pytestmark' for t in node.targets):
            for sub in ast.walk(node.value):
                if isinstance(sub, ast.Attribute) and isinstance(sub.value, ast.Attribute) \
                        and sub.value.attr == 'mark':
                    names.add(sub.attr)
    return names


def test_model_tests_import_no_ros(graph):
    """A test under the ``model`` marker runs in the venv without ROS: no ROS import at all."""
    modules, _ = graph
    ros_glue = {m for m in modules if layer_of(m) in ('ros', 'nodes')} - \
        {'stewart_platform.ros', 'stewart_platform.ros.topics', 'stewart_platform.ros.dds'}
    bad = []
    for path in sorted((ROOT / 'test').glob('test_*.py')):
        tree = ast.parse(path.read_text())
        if 'model' not in _marks(tree):
            continue
        project, external = imports_of(path, path.stem, modules)
        hits = sorted((external & ROS_PACKAGES) | (project & ros_glue))
        if hits:
            bad.append(f'{path.name}: {hits}')
    assert not bad, '\n'.join(bad)
