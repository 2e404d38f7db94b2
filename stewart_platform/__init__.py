# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The model of the hydraulic Stewart platform (top-level modules, ROS-free), the ROS glue
(:mod:`stewart_platform.ros`) and the application (:mod:`stewart_platform.app`).
"""
