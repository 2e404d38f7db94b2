# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Shared pytest set-up: markers, DDS isolation, common fixtures.

This module must stay importable without ROS (the `model` tests run in a venv
that has no rclpy), so it imports only the standard library and pytest.
"""
import os
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent

# --- DDS isolation, set before any test module can import rclpy ------------
# Discovery stays on this machine, and each test run gets its own domain so
# parallel runs (and a developer's own nodes) do not see each other.
# Explicit settings in the environment win.
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', str(1 + os.getpid() % 101))  # 1..101
# ament_index_python needs AMENT_PREFIX_PATH; the ROS venv is an ament prefix.
if (Path(sys.prefix) / 'share' / 'ament_index').is_dir():
    os.environ.setdefault('AMENT_PREFIX_PATH', sys.prefix)
os.environ.setdefault('MPLBACKEND', 'Agg')

MARKERS = {
    'model': 'ROS-free model tests (no rclpy import); also run against the '
             'oldest deps (make test-oldest)',
    'ros': 'tests that use real rclpy nodes over DDS (localhost only, '
           'per-run ROS_DOMAIN_ID)',
    'slow': 'tests that take longer than about a minute',
}


def pytest_configure(config):
    declared = {line.split(':', 1)[0].strip() for line in config.getini('markers')}
    for name, doc in MARKERS.items():
        if name not in declared:
            config.addinivalue_line('markers', f'{name}: {doc}')


@pytest.fixture(scope='session')
def repo_root() -> Path:
    """Root of the source checkout (the directory holding package.xml)."""
    return REPO_ROOT
