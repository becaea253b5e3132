"""The one ``main()`` shape of every node in the suite (STYLE: ros2/examples).

``run_node(factory)`` initialises rclpy on the suite's DDS transport
(:mod:`gripper_common.transport`), builds the node, spins it until SIGINT or shutdown, and
tears it down. A :class:`ParameterError` at start-up is logged with the parameter and the
bound and ends the process with exit code 2; SIGINT or SIGTERM ends it with 0, also when the
signal lands while a callback is using the context.
"""
from __future__ import annotations

import sys
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

from gripper_common.parameters import ParameterError
from gripper_common.transport import use_suite_transport


def run_node(factory: Callable[[], Node], args: list[str] | None = None,
             threads: int = 1) -> int:
    """Run one node in this process; return the process exit code."""
    use_suite_transport()
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        if threads > 1:
            executor = MultiThreadedExecutor(num_threads=threads)
            executor.add_node(node)
            executor.spin()
        else:
            rclpy.spin(node)
    except ParameterError as error:
        sys.stderr.write(f'[FATAL] {error}\n')
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT or SIGTERM shut the context down under a callback in flight (its publish or
        # take then fails on the invalid context): the stop was asked for, so it is clean.
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
