# Copyright 2026 The stewart_platform authors
# SPDX-License-Identifier: Apache-2.0
"""Bring-up: the four nodes as separate processes, a monitor, and the tracking figures.

:func:`run` starts ``trajectory_node``, ``kinematics_node`` and ``controller_node`` (each
``python -m <module>`` in a session of its own), waits until the graph shows them connected,
then starts ``plant_node`` (``max_samples`` from the duration, so it stops by itself) and records
``leg_state``, ``joint_states`` (the sample times), ``platform_pose``, ``valve_command`` and
``diagnostics`` with a :class:`Monitor` node of its own. At the end (the plant done, a stop
request, or a node that died) every process gets SIGINT to its process group, then SIGTERM
and SIGKILL after timeouts.

Every node runs with ``use_sim_time`` (the plant's ``/clock``, in both modes); with a namespace
``/clock`` is remapped to ``<ns>/clock`` on every node, the monitor included. Two set-ups:

* default: the trajectory at ``trajectory_rate_hz`` (100 Hz) without ``sync_setpoints``: a
  lockstep sample needs only the plant -> controller -> plant round trip;
* ``sync=True``: the trajectory at the plant rate / ``sync_every`` and ``sync_setpoints`` (the
  controller waits for the new setpoint on every ``sync_every``-th sample); in lockstep the leg
  states then equal :func:`stewart_sim.closed_loop.run_closed_loop` bit for bit
  (:func:`reference_setpoints`). ``sync_every=10`` (poses at 100 Hz) is deterministic at about
  the speed of the default (0.98 against 0.90 ms per sample, measured).

Bags (:mod:`stewart_platform.app.bag`):

* ``record=BAG``: the recorder (``python -m stewart_platform.app.bag.record BAG --use-sim-time
  --wait-for ...``) starts first. It subscribes the run's ``/clock`` only once its readers hear
  every publisher of the run (:func:`expected_publishers`), and the plant's start gate counts
  that subscription (and its leg_state one), so sample 0 is recorded. After the plant is done
  and the other nodes are stopped, it gets SIGINT: it writes what its readers still hold, closes
  the bag and prints one line of counts (:attr:`RunResult.record_summary`); its exit status is
  ``exit_codes['bag_record']``.
* ``replay=BAG``: ``python -m stewart_platform.app.bag.play BAG --topics pose_command
  --follow-clock`` takes the trajectory node's place: it publishes the recorded poses on each
  ``/clock`` by header stamp, exactly as the trajectory node does, so with ``sync`` the leg
  states of a replayed ``sync`` recording equal the recorded ones bit for bit. The figures
  still compare against the sine of ``cfg``.

The tracking error is ``l_d(t_k) - l(t_k)`` with ``l_d`` the inverse kinematics of the desired
pose at the sample time (the trajectory node's :class:`~stewart_control.setpoint.PoseSource`
with the same parameters), ``l`` the measured lengths of ``leg_state``, ``t_k`` the stamp of
each sample's ``joint_states``; the figures say how many samples the monitor missed
(:mod:`stewart_platform.app.bringup.figures`).
"""

from stewart_platform.app.bringup.commands import (  # noqa: F401 (the package's API)
    EXIT_NODE_FAILED,
    NODE_NAMES,
    NODES,
    RECORDER,
    RECORDER_DRAIN_S,
    SYNC_COMMAND_TIMEOUT_S,
    SYNC_TIMEOUT_S,
    NodeFailedError,
    RunConfig,
    expected_publishers,
    max_samples,
    node_command,
    player_command,
    recorded_topics,
    recorder_command,
    ros_args,
)
from stewart_platform.app.bringup.figures import (  # noqa: F401
    RunResult,
    desired_lengths,
    format_figures,
    pose_source,
    reference_setpoints,
)
from stewart_platform.app.bringup.monitor import Monitor  # noqa: F401
from stewart_platform.app.bringup.supervisor import Bringup, run, stop_process  # noqa: F401
