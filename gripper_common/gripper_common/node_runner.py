"""The one ``main()`` shape of every node in the suite (STYLE: ros2/examples).

``run_node(factory)`` initialises rclpy on the suite's DDS transport
(:mod:`gripper_common.transport`) without rclpy's signal handlers, builds the node, spins it
until SIGINT or SIGTERM (:class:`~gripper_common.stop_signals.StopSignals`: the signal is a
request, looked at between callbacks) and tears it down in order on a live context: the
executor (its threads joined), then the node (the driver zeroes the motor and closes the port),
then the context. A :class:`ParameterError` at start-up is logged with the parameter and the
bound; the half-built node is destroyed, which takes the process's DDS participant off the
graph, and the process ends at once with exit code 2 (``os._exit``): the constructor raised, so
nothing was opened or commanded, and the interpreter's teardown of its half-built DDS
entities once kept a refused driver alive past 20 s on a loaded machine (a fresh-clone run;
not reproduced in 55 tries). A participant that vanishes unannounced stays on the others'
graph until its DDS lease ends, 20 s later, and a service it half-announced keeps a client of
the next node of that name waiting (rmw_fastrtps counts request readers and reply writers).
Measured with a listening process: refused drivers that stayed on its graph for 20 s, 3 of
10 with a bare exit, 1 of 16 with the node destroyed first (one born a few tenths of a second
before may not know its peers yet). A stop by signal ends it with 0.

``run_nodes`` runs several nodes so, on one context and one executor: the suite's
driver, estimator and controller as one process (``ros2 run gripper_bringup composed``).

The executor is rclpy's C++ ``EventsExecutor`` (rclpy.experimental) unless the environment
variable ``GRIPPER_EXECUTOR`` says ``single`` (rclpy's Python SingleThreadedExecutor).
Measured with ``bench/bench_soak.py --baseline`` (README, Load and soak: per sample): the
Python executor rebuilds its wait set for every callback, which cost about half of the
controller's CPU at 500 Hz. A value other than those two ends the process at once with exit
code 2, before rclpy starts.
"""
from __future__ import annotations

import os
import sys
from collections.abc import Callable, Sequence

import rclpy
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    SingleThreadedExecutor,
)
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from gripper_common.parameters import ParameterError
from gripper_common.stop_signals import SPIN_PERIOD_S, StopSignals
from gripper_common.transport import use_suite_transport


def _node_raising(error: BaseException) -> Node | None:
    """The node whose constructor raised ``error`` (the ``self`` of a frame it passed
    through), or None: the factory raised, so nothing else holds it."""
    frame = error.__traceback__
    while frame is not None:
        candidate = frame.tb_frame.f_locals.get('self')
        if isinstance(candidate, Node):
            return candidate
        frame = frame.tb_next
    return None


EXECUTORS: dict[str, Callable[[], Executor]] = {
    'events': EventsExecutor,
    'single': SingleThreadedExecutor,
}
EXECUTOR_VARIABLE = 'GRIPPER_EXECUTOR'


def executor_factory() -> Callable[[], Executor]:
    """The executor ``GRIPPER_EXECUTOR`` names (default ``events``); ValueError otherwise."""
    name = os.environ.get(EXECUTOR_VARIABLE, 'events')
    if name not in EXECUTORS:
        raise ValueError(f'{EXECUTOR_VARIABLE}={name!r}: expected one of {sorted(EXECUTORS)}')
    return EXECUTORS[name]


def run_node(factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run one node in this process; return the process exit code."""
    return run_nodes([factory], args)


def run_nodes(factories: Sequence[Callable[[], Node]], args: list[str] | None = None) -> int:
    """Run the nodes ``factories`` build, in that order, on one context and one executor
    (composition: one process, one DDS participant, the nodes' names and topics unchanged);
    return the process exit code. Torn down in reverse order of building."""
    try:
        make_executor = executor_factory()
    except ValueError as error:
        sys.stderr.write(f'[FATAL] {error}\n')
        return 2
    use_suite_transport()
    with StopSignals() as stop:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        nodes: list[Node] = []
        executor: Executor | None = None
        try:
            for factory in factories:
                nodes.append(factory())
            executor = make_executor()
            for node in nodes:
                executor.add_node(node)
            while not stop.requested:
                executor.spin_once(timeout_sec=SPIN_PERIOD_S)
        except ParameterError as error:
            sys.stderr.write(f'[FATAL] {error}\n')
            sys.stderr.flush()
            sys.stdout.flush()
            half_built = _node_raising(error)
            for node in reversed(nodes):
                node.destroy_node()
            if half_built is not None:
                # rclpy's own teardown (the subclass's needs what its constructor never set);
                # the last node of the context: the participant leaves the graph
                Node.destroy_node(half_built)
            os._exit(2)
        except ExternalShutdownException:
            pass    # rclpy.shutdown() from elsewhere in the process: a stop too
        finally:
            if executor is not None:
                executor.shutdown()
            for node in reversed(nodes):
                node.destroy_node()
            rclpy.try_shutdown()
    return 0
