# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Simulation: the nonlinear plant, the closed-loop harness, backends, linearisation, system
identification, the experiments that reproduce the paper, and the plant node.
"""
