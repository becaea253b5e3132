"""A test-side rclpy node spun in a background thread, with bounded waits on the ROS graph."""
from __future__ import annotations

import threading
import time
from collections import deque
from typing import Any

import rclpy
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data

from .processes import wait_until


class Collector:
    """Keeps the messages received on one subscription (bounded)."""

    def __init__(self, maxlen: int) -> None:
        self.messages: deque = deque(maxlen=maxlen)
        self.stamps: deque = deque(maxlen=maxlen)
        self._lock = threading.Lock()
        self.count = 0

    def __call__(self, message: Any) -> None:
        with self._lock:
            self.messages.append(message)
            self.stamps.append(time.monotonic())
            self.count += 1

    def latest(self) -> Any | None:
        with self._lock:
            return self.messages[-1] if self.messages else None

    def snapshot(self) -> list:
        with self._lock:
            return list(self.messages)

    def clear(self) -> None:
        with self._lock:
            self.messages.clear()
            self.stamps.clear()

    def wait_for(self, predicate=lambda message: True, timeout_s: float = 10.0,
                 what: str = 'a message') -> Any:
        def found():
            with self._lock:
                for message in reversed(self.messages):
                    if predicate(message):
                        return message
            return None
        return wait_until(found, timeout_s, what)


class RosClient:
    """The tests' own node: graph queries, subscriptions, service and action calls."""

    def __init__(self, name: str = 'gripper_test_client') -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    # graph -------------------------------------------------------------------------------
    def node_names(self) -> set[str]:
        return {(ns.rstrip('/') + '/' + name) for name, ns in
                self.node.get_node_names_and_namespaces()}

    def wait_ready(self, process=None, *, nodes=(), topics=(), services=(),
                   timeout_s: float = 30.0) -> None:
        """Wait until the nodes, topics and services are on the graph; fail at once if the
        process that should provide them has exited (its log is in the error)."""
        def ready():
            if process is not None and not process.alive():
                raise RuntimeError(f'{process.name} exited with {process.process.returncode}:\n'
                                   + process.log()[-3000:])
            return (set(nodes) <= self.node_names()
                    and set(topics) <= set(dict(self.node.get_topic_names_and_types()))
                    and set(services) <= set(dict(self.node.get_service_names_and_types())))
        wait_until(ready, timeout_s, f'nodes {list(nodes)}, topics {list(topics)}, '
                   f'services {list(services)}')

    def wait_for_node(self, full_name: str, timeout_s: float = 20.0, process=None) -> None:
        self.wait_ready(process, nodes=[full_name], timeout_s=timeout_s)

    def wait_for_topic(self, topic: str, timeout_s: float = 20.0, process=None) -> None:
        self.wait_ready(process, topics=[topic], timeout_s=timeout_s)

    def wait_for_service(self, service: str, timeout_s: float = 20.0, process=None) -> None:
        self.wait_ready(process, services=[service], timeout_s=timeout_s)

    # topics ------------------------------------------------------------------------------
    def subscribe(self, message_type, topic: str, qos: QoSProfile | int | None = None,
                  maxlen: int = 20000) -> Collector:
        collector = Collector(maxlen)
        self.node.create_subscription(message_type, topic, collector,
                                      qos if qos is not None else qos_profile_sensor_data)
        return collector

    def publisher(self, message_type, topic: str, qos: QoSProfile | int = 10):
        return self.node.create_publisher(message_type, topic, qos)

    # services and actions ----------------------------------------------------------------
    def call(self, service_type, name: str, request, timeout_s: float = 10.0):
        client = self.node.create_client(service_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise TimeoutError(f'service {name} not available after {timeout_s} s')
            future = client.call_async(request)
            wait_until(future.done, timeout_s, f'the reply of {name}')
            return future.result()
        finally:
            self.node.destroy_client(client)

    def action_client(self, action_type, name: str, timeout_s: float = 10.0) -> ActionClient:
        client = ActionClient(self.node, action_type, name)
        if not client.wait_for_server(timeout_sec=timeout_s):
            raise TimeoutError(f'action server {name} not available after {timeout_s} s')
        return client

    @staticmethod
    def wait_future(future, timeout_s: float, what: str):
        wait_until(future.done, timeout_s, what)
        return future.result()
