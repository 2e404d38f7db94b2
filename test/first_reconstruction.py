# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The first reconstruction of the UBC platform (the default preset before issue 12).

docs/preset.md sections 2 to 6 derive it and its checks; the tests of those numbers (and of the
model behaviour they show, e.g. the 5 um underlap's doubled flow gain) load it from
``fixtures/presets/ubc_1997_before_issue12.yaml``. The revised default preset (section 7) is
tested in ``test_preset_revision.py``.
"""

from pathlib import Path

from stewart_platform.preset import load_preset

PATH = Path(__file__).parent / 'fixtures' / 'presets' / 'ubc_1997_before_issue12.yaml'


def first_reconstruction():
    """The first reconstruction as a :class:`stewart_platform.preset.Platform`."""
    return load_preset(PATH)
