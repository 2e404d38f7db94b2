# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The plant and the controller composed into one process on one executor.

The node classes themselves (:class:`stewart_sim.plant_node.PlantNode`,
:class:`stewart_control.controller_node.ControllerNode`), built in one process and spun by one
executor (:func:`stewart_platform.ros.runtime.run_node` with ``companions``): the topics, the
names, the parameters and the diagnostics are those of the two separate processes, so the rest
of the graph (trajectory, kinematics, a recorder) sees no difference. What changes is the loop:
``leg_state`` -> controller -> ``valve_command`` runs in the plant's own thread with no process
to wake up and no DDS in between (the in-process link, as intra-process communication between
composed C++ nodes: the plant hands each ``leg_state`` message to the controller, which hands
its ``valve_command`` back, through :meth:`PlantNode.link_controller
<stewart_sim.plant_node.PlantNode.link_controller>` and :meth:`ControllerNode.link_plant
<stewart_control.controller_node.ControllerNode.link_plant>`; both topics are still published
for everyone else). Realtime: the command of sample k is computed inside tick k, so it is never
late for tick k + 1. Measured in docs/measurements.md (real time).

Parameters go to one node with the node-name prefix (``-p plant_node:mode:=realtime``,
``-p controller_node:law:=p``); unprefixed ones (the preset file, ``executor``) reach both::

    python -m stewart_platform.app.bringup.composed --ros-args \
        --params-file config/ubc_1997.yaml -p executor:=events \
        -p plant_node:mode:=realtime -p plant_node:tick:=spin

Under a namespace (``-r __ns:=/sim``) a prefixed ``-p`` rule reaches neither node (rcl matches
it against the full name, ``/sim/plant_node``): give a parameter file whose keys are
``/**/plant_node`` and ``/**/controller_node`` instead, as ``stewart run`` does
(:func:`stewart_platform.app.bringup.commands.composed_params_text`).

The exit status is the plant's (its ``max_samples``, its errors); a bad parameter of either
node is one line and status 2.
"""

import sys


def main(args=None):
    """Run the plant and the controller in this process until the plant is done."""
    from stewart_control.controller_node import ControllerNode
    from stewart_platform.ros import runtime
    from stewart_sim import plant_node
    return runtime.run_node(plant_node.make_plant_node, 'plant_controller', args,
                            until=plant_node.finished, companions=(ControllerNode,),
                            setup=link)


def link(nodes):
    """Link the plant and the controller of ``nodes`` (``[plant, controller]``) in-process."""
    plant, controller = nodes
    controller.link_plant(plant.link_controller(controller.take_leg_state),
                          publish=getattr(plant, 'publish_later', None))


if __name__ == '__main__':
    sys.exit(main())
