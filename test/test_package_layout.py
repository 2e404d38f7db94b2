# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The ament_python packaging: package.xml, `colcon build` layout, `colcon test`.

Not marked `model`: needs colcon, which only the main venv has.  Imports only
the standard library and pytest.
"""
import ast
import glob
import os
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

PKG = 'stewart_platform'
REPO = Path(__file__).resolve().parent.parent
COLCON = Path(sys.executable).parent / 'colcon'
# Set for the pytest that `colcon test` starts from here, so that it can never
# start colcon again (on top of the `-k "not layout"` deselection).
NESTED_ENV = 'STEWART_PLATFORM_IN_COLCON_TEST'

EXPECTED_EXEC_DEPENDS = {
    'rclpy', 'std_msgs', 'geometry_msgs', 'diagnostic_msgs', 'rosgraph_msgs',
    'builtin_interfaces', 'python3-numpy', 'python3-scipy', 'python3-yaml',
    'python3-matplotlib', 'python3-numba',
}

needs_colcon = pytest.mark.skipif(
    not COLCON.exists(), reason=f'colcon is not installed beside {sys.executable}')
not_nested = pytest.mark.skipif(
    bool(os.environ.get(NESTED_ENV)), reason='inside `colcon test`: no recursion')


def _colcon_env():
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = sys.prefix
    env.pop('PYTEST_ADDOPTS', None)
    env.pop('COLCON_PREFIX_PATH', None)
    return env


def _run(cmd, *, cwd, env, timeout):
    t0 = time.monotonic()
    proc = subprocess.run(cmd, cwd=cwd, env=env, timeout=timeout,
                          stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    return proc, time.monotonic() - t0


@pytest.fixture(scope='module')
def colcon_ws(tmp_path_factory):
    """`colcon build` of the checkout into a temporary workspace."""
    ws = tmp_path_factory.mktemp('colcon_ws')
    cmd = [str(COLCON), '--log-base', str(ws / 'log'), 'build',
           '--base-paths', str(REPO),
           '--build-base', str(ws / 'build'), '--install-base', str(ws / 'install'),
           '--event-handlers', 'console_direct+']
    proc, _ = _run(cmd, cwd=ws, env=_colcon_env(), timeout=120)
    assert proc.returncode == 0, f'colcon build failed:\n{proc.stdout}'
    return ws


def test_package_xml(repo_root):
    root = ET.parse(repo_root / 'package.xml').getroot()
    assert root.tag == 'package'
    assert root.get('format') == '3'
    assert root.findtext('name') == PKG
    assert root.findtext('export/build_type') == 'ament_python'
    assert root.findtext('license') == 'Apache-2.0'
    exec_depends = {e.text.strip() for e in root.findall('exec_depend')}
    assert EXPECTED_EXEC_DEPENDS <= exec_depends, \
        f'missing exec_depend: {sorted(EXPECTED_EXEC_DEPENDS - exec_depends)}'
    assert 'python3-pytest' in {e.text.strip() for e in root.findall('test_depend')}


@needs_colcon
@not_nested
def test_colcon_build_layout(colcon_ws, repo_root):
    prefix = colcon_ws / 'install' / PKG
    tree = ast.parse((repo_root / 'setup.py').read_text())
    exes = next(ast.literal_eval(n.value) for n in tree.body
                if isinstance(n, ast.Assign) and n.targets[0].id == 'EXECUTABLES')
    assert {'stewart', 'kinematics_node', 'controller_node', 'plant_node', 'trajectory_node',
            'viz_node'} <= set(exes)
    for name in exes:
        exe = prefix / 'lib' / PKG / name
        assert exe.is_file(), f'{exe} missing (setup.cfg install_scripts?)'
        assert os.access(exe, os.X_OK), f'{exe} is not executable'
    assert (prefix / 'share' / PKG / 'msg_docs' / 'leg_state.md').is_file()
    assert (prefix / 'share/ament_index/resource_index/packages' / PKG).is_file()
    assert (prefix / 'share' / PKG / 'package.xml').is_file()
    assert (prefix / 'share' / PKG / 'config' / 'ubc_1997.yaml').is_file()
    for name in ('fastdds_profile.xml', 'stewart.rviz', 'foxglove_layout.json'):
        assert (prefix / 'share' / PKG / 'config' / name).is_file(), name
    for launch in (repo_root / 'launch').glob('*.launch.xml'):
        assert (prefix / 'share' / PKG / 'launch' / launch.name).is_file(), launch.name


@needs_colcon
@not_nested
def test_installed_executable_runs(colcon_ws, repo_root):
    prefix = colcon_ws / 'install' / PKG
    site = glob.glob(str(prefix / 'lib' / 'python3*' / 'site-packages'))
    assert len(site) == 1, f'no single site-packages under {prefix}/lib: {site}'
    env = _colcon_env()
    env['PYTHONPATH'] = site[0]
    proc, _ = _run([str(prefix / 'lib' / PKG / 'stewart'), '--help'],
                   cwd=colcon_ws, env=env, timeout=60)
    assert proc.returncode == 0, proc.stdout
    assert 'usage' in proc.stdout.lower(), proc.stdout


@needs_colcon
@not_nested
def test_colcon_test_runs_model_tests(colcon_ws):
    """`colcon test` (colcon-ros -> colcon-core's pytest step) on the package.

    colcon runs `python -m pytest` in the source dir and hands `--pytest-args`
    over in PYTEST_ADDOPTS; a failing test only makes colcon exit non-zero
    with --return-code-on-test-failure.  pytest's 'no tests collected' (5)
    counts as success for colcon.
    """
    env = _colcon_env()
    env[NESTED_ENV] = '1'
    cmd = [str(COLCON), '--log-base', str(colcon_ws / 'log'), 'test',
           '--base-paths', str(REPO), '--packages-select', PKG,
           '--build-base', str(colcon_ws / 'build'),
           '--install-base', str(colcon_ws / 'install'),
           '--return-code-on-test-failure',
           '--event-handlers', 'console_direct+',
           '--pytest-args', 'test/test_preset.py', '-m', 'model', '-k', 'not layout']
    proc, seconds = _run(cmd, cwd=colcon_ws, env=env, timeout=900)
    assert proc.returncode == 0, f'colcon test failed:\n{proc.stdout}'
    junit = colcon_ws / 'build' / PKG / 'pytest.xml'
    names = {case.get('name') for case in ET.parse(junit).getroot().iter('testcase')}
    assert 'pytest.missing_result' not in names, \
        f'colcon kept its placeholder result (pytest did not run?):\n{proc.stdout}'
    print(f'colcon test: {seconds:.1f} s, {len(names)} tests')
