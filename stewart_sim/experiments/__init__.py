# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Experiments that reproduce the paper; :mod:`stewart_sim.experiments.registry` lists them."""
