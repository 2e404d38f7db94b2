# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The lint of the ROS packages' habits (ament: 99 columns, single quotes, pep257 docstrings,
import order, pyflakes), with ruff and the project's ruff.toml, over the whole tree.
"""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.model

ROOT = Path(__file__).resolve().parent.parent
RUFF = Path(sys.executable).parent / 'ruff'


def test_ruff_finds_nothing():
    ruff = str(RUFF) if RUFF.exists() else shutil.which('ruff')
    if ruff is None:
        pytest.skip('ruff is not installed beside this python (requirements.txt pins it)')
    proc = subprocess.run([ruff, 'check', '--no-cache', '--output-format', 'concise', '.'],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_every_source_file_carries_the_licence_header():
    missing = []
    for pkg in ('stewart_platform', 'stewart_control', 'stewart_sim', 'test', 'bench'):
        for path in sorted((ROOT / pkg).rglob('*.py')):
            head = [ln for ln in path.read_text().splitlines()[:3] if not ln.startswith('#!')][:2]
            if head != ['# Copyright 2026 The stewart_platform authors',
                        '# SPDX-License-Identifier: Apache-2.0']:
                missing.append(str(path.relative_to(ROOT)))
    assert not missing, missing
