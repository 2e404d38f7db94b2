# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
r"""The plant and the controller (and the kinematics node) composed into one process.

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

The plant is the one ``plant_node`` builds: with ``backend:=bridge`` the lifecycle bridge node
(:class:`stewart_sim.plant_node.BridgePlantNode`), whose receive thread hands each sensor sample
to the controller and sends the command it answers to the unit at once; the topics of the
linked nodes are then published from the bridge's publisher thread, never from its valve loop.

``--kinematics`` (before ``--ros-args``) composes the kinematics node too
(:class:`stewart_control.kinematics_node.KinematicsNode`): each sample goes to the controller
(its command out at once), then to the kinematics node (its setpoint tick, its FK estimate),
whose setpoint goes straight to the controller for the next sample (and to a bridge for the
handover), all in the plant's thread; the DDS
``leg_state`` and ``leg_length_setpoint`` subscriptions of the three are dropped. Its poses,
timers and diagnostics run on the executor, serialised with the linked calls by a lock per node
(:func:`stewart_platform.ros.runtime.serialized`).

``--valve-process`` (before ``--ros-args``; with ``plant_node:backend:=bridge``) runs the valve
loop in a process of its own (:mod:`stewart_sim.bridge.valve_process`): the bridge host and the
controller's law (:class:`stewart_control.controller_core.ControllerCore`, built from the
controller node's parameters) answer each sensor packet in a child process that shares no
interpreter lock with the ROS nodes; the controller node checks the setpoints and hands them
on through shared memory, and publishes the loop's ``valve_command``; the bridge node keeps its
lifecycle, topics and diagnostics. Not with ``sync_setpoints`` or the ``model_based`` law.

Parameters go to one node with the node-name prefix (``-p plant_node:mode:=realtime``,
``-p controller_node:law:=p``); unprefixed ones (the preset file, ``executor``) reach both::

    python -m stewart_platform.app.bringup.composed --ros-args \
        --params-file config/ubc_1997.yaml -p executor:=events \
        -p plant_node:mode:=realtime -p plant_node:tick:=spin

Under a namespace (``-r __ns:=/sim``) a prefixed ``-p`` rule reaches neither node (rcl matches
it against the full name, ``/sim/plant_node``): give a parameter file whose keys are
``/**/plant_node``, ``/**/controller_node`` (and ``/**/kinematics_node``) instead, as ``stewart
run`` does
(:func:`stewart_platform.app.bringup.commands.composed_params_text`).

The exit status is the plant's (its ``max_samples``, its errors); a bad parameter of either
node is one line and status 2.
"""

import sys


def main(args=None):
    """Run the plant and the controller (``--kinematics``: and the kinematics node) in this
    process until the plant is done.
    """
    from stewart_control.controller_node import ControllerNode
    from stewart_platform.ros import runtime
    from stewart_sim import plant_node
    argv = list(sys.argv if args is None else args)
    ros = argv.index('--ros-args') if '--ros-args' in argv else len(argv)
    with_kinematics = '--kinematics' in argv[:ros]
    valve_process = '--valve-process' in argv[:ros]
    if valve_process:
        argv.remove('--valve-process')
    companions = (ControllerNode,)
    if with_kinematics:
        from stewart_control.kinematics_node import KinematicsNode
        argv.remove('--kinematics')
        companions += (KinematicsNode,)
    return runtime.run_node(plant_node.make_plant_node, 'plant_controller', argv,
                            until=plant_node.finished, companions=companions,
                            setup=link_valve_process if valve_process else link,
                            exit_process=args is None)


def link(nodes):
    """Link the nodes of ``nodes`` (``[plant, controller]`` or ``[plant, controller,
    kinematics]``) in-process: each sample goes from the plant to the controller, whose command
    goes back to the plant at once, then to the kinematics node, whose setpoint (for the next
    sample: one period more of lag, against the playout's tens of milliseconds) goes to the
    controller and to a bridge for the handover.
    """
    plant, controller = nodes[:2]
    publish = getattr(plant, 'publish_later', None)
    controller.link_plant(plant.link_controller(controller.take_leg_state), publish=publish)
    if len(nodes) > 2:
        kinematics = nodes[2]
        take_state = kinematics.link_plant(publish=publish)
        if take_state is not None:          # after the controller: the command goes first
            plant.link_state(take_state)
        kinematics.link_setpoints(controller.link_kinematics())
        if hasattr(plant, 'link_kinematics'):
            kinematics.link_setpoints(plant.link_kinematics())



def link_valve_process(nodes):
    """Link ``nodes`` (``[bridge plant, controller]`` or with the kinematics node) for the
    valve loop in a process of its own: the controller's law runs there, the kinematics node's
    setpoints go to the controller (checked, then to the loop), the loop's samples to the
    kinematics node (its FK estimate).

    :raises ParameterError: the plant is not the bridge, or the controller's parameters do not
        fit the loop (one line, status 2).
    """
    from stewart_platform.errors import ParameterError
    plant, controller = nodes[:2]
    if not hasattr(plant, 'link_valve_process'):
        raise ParameterError('--valve-process needs the bridge backend '
                             '(-p plant_node:backend:=bridge)', name='backend')
    controller.link_valve_process(plant)
    if len(nodes) > 2:
        kinematics = nodes[2]
        take_state = kinematics.link_plant(publish=plant.publish_later)
        if take_state is not None:
            plant.link_state(take_state)
        kinematics.link_setpoints(controller.link_kinematics())


if __name__ == '__main__':
    sys.exit(main())
