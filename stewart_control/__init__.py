# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Control: the leg control laws, feed-forward, linear analysis, trajectories, the setpoint logic
and the kinematics, controller and trajectory nodes.
"""
