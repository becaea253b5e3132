"""``composed``: the driver, the estimator and the controller as nodes of one process.

ROS 2 composition for machines with few cores: one interpreter, one executor
(:func:`gripper_common.node_runner.run_nodes`), one DDS participant, and Fast DDS delivers
between the three nodes inside the process instead of over UDP. Names, topics, services,
parameters and the lifecycle are those of the three separate executables; every node reads
the process's ``--ros-args``, a parameter given with ``-p`` goes to each node that declares it
(only ``frame_id`` is declared by two, the driver and the controller, with one meaning), and a
params file addresses a node by its name (``/**/gripper_driver:``). What it gives up: a crash
of one node ends all three, and the nodes share one core's worth of interpreter (the GIL).

    ros2 run gripper_bringup composed --ros-args -r __ns:=/gripper -p backend:=sim
"""
from __future__ import annotations

import sys

from gripper_common.node_runner import run_nodes
from gripper_control.controller_node import ControllerNode
from gripper_driver.driver_node import DriverNode
from gripper_estimation.estimator_node import EstimatorNode

# Built in this order (the driver first, as the separate processes start) and torn down in
# reverse, so the driver zeroes the motor last, after the controller has stopped commanding.
NODES = (DriverNode, EstimatorNode, ControllerNode)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_nodes(NODES, args))


if __name__ == '__main__':
    main()
