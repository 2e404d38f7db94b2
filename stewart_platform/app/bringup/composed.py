# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The plant and the controller composed into one process on one executor.

The node classes themselves (:class:`stewart_sim.plant_node.PlantNode`,
:class:`stewart_control.controller_node.ControllerNode`), built in one process and spun by one
executor (:func:`stewart_platform.ros.runtime.run_node` with ``companions``): the topics, the
names, the parameters and the diagnostics are those of the two separate processes, so the rest
of the graph (trajectory, kinematics, a recorder) sees no difference. What changes is the loop:
``leg_state`` -> controller -> ``valve_command`` runs in the plant's own thread, between two of
its ticks, with no process to wake up (measured in docs/measurements.md, real time).

Parameters go to one node with the node-name prefix (``-p plant_node:mode:=realtime``,
``-p controller_node:law:=p``); unprefixed ones (the preset file, ``executor``) reach both::

    python -m stewart_platform.app.bringup.composed --ros-args \
        --params-file config/ubc_1997.yaml -p executor:=events \
        -p plant_node:mode:=realtime -p plant_node:tick:=spin

The exit status is the plant's (its ``max_samples``, its errors); a bad parameter of either
node is one line and status 2.
"""

import sys


def main(args=None):
    """Run the plant and the controller in this process until the plant is done."""
    from stewart_control.controller_node import ControllerNode
    from stewart_platform.ros import runtime
    from stewart_sim import plant_node
    return runtime.run_node(plant_node.PlantNode, 'plant_controller', args,
                            until=plant_node.finished, companions=(ControllerNode,))


if __name__ == '__main__':
    sys.exit(main())
