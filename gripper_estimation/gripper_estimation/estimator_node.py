"""Node contact_estimator (executable ``estimator``): skeleton, filled in by the estimator issue."""
from __future__ import annotations

import sys

from rclpy.node import Node

from gripper_driver.description import ParameterSpec
from gripper_driver.node_runner import run_node
from gripper_driver.parameters import DeclaredParameters

NODE_PARAMETERS = [
    ParameterSpec('backend', 'sim', 'sensor/motor backend: sim (built-in simulator) or serial'),
    ParameterSpec('rate_hz', 500.0, 'sensor sampling and publish rate, Hz', 10.0, 2000.0),
]


class EstimatorNode(Node):
    def __init__(self) -> None:
        super().__init__('contact_estimator')
        self.parameters = DeclaredParameters(self, NODE_PARAMETERS)


def main(args: list[str] | None = None) -> None:
    sys.exit(run_node(EstimatorNode, args))
