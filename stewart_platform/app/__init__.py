# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
