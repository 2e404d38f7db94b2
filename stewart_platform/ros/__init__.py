# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""ROS glue: message conversion, node parameters, QoS, executors, topic names, the DDS profile."""
