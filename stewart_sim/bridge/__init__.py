# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""The hardware bridge to a valve I/O unit, and its virtual rig (ROS-free).

* :mod:`~stewart_sim.bridge.protocol`: the binary UDP protocol (packet layouts, CRC-32, sequence
  numbers), documented byte by byte in ``msg_docs/valve_io_protocol.md``;
* :mod:`~stewart_sim.bridge.host`: the host side (the plant node's ``bridge`` backend): link,
  calibration, limits, the engage / park sequences and the safe state;
* :mod:`~stewart_sim.bridge.rig`: the device side as a process of its own (``stewart rig``): the
  nonlinear plant in real time, its watchdog and its sensor models;
* :mod:`~stewart_sim.bridge.faults`: a fault-injection proxy between the two.
"""
