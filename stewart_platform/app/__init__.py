# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The application: the ``stewart`` command, the demo report, ``stewart run`` and the bag tools."""
