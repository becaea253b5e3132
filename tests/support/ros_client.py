"""A test-side rclpy node spun in a background thread, with bounded waits that know when the
client itself is broken.

Every wait (:meth:`Collector.wait_for`, :meth:`RosClient.wait_ready`, service and action calls)
checks the client's health on each poll and raises :class:`RosClientBroken` at once, naming
the cause, when

- the spin thread died (its traceback is in the error) or the context was shut down;
- the spin thread has not come back from a callback for ``STALL_LIMIT_S`` (its stack is in
  the error);
- a subscription waited on has matched publishers but nothing arrived on any subscription for
  ``QUIET_LIMIT_S``, and a service round trip to one of those publishers' nodes gets no reply
  either: this process receives nothing over DDS.

A broken client stays broken (every later wait fails at once); the ``ros`` fixture gives each
test module a client of its own, so one broken client cannot fail the modules after it.

The wedge this guards against was a race in rclpy's executor: it adds each subscription's QoS
event handlers to its wait set without guarding against their destruction, so a subscription
the test thread destroyed meanwhile (after every test, the conftest drops the test's own)
raised InvalidHandle in the spin thread and killed it, silently. Graph queries still answered,
so every later setup found its nodes "ready" and then waited for messages nobody took. The
spin loop now rides over that one exception right after a destroy of ours (``_spin``).
:meth:`RosClient.describe` reports what each subscription received and when, for the report
of a failing test.
"""
from __future__ import annotations

import contextlib
import math
import sys
import threading
import time
import traceback
from collections import deque
from typing import Any

import rclpy
from rcl_interfaces.srv import ListParameters
from rclpy.action import ActionClient
from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data

from .processes import wait_until

DESTROY_RACE_S = 1.0      # an InvalidHandle this soon after a destroy of ours is that race
STALL_LIMIT_S = 10.0      # a test callback takes microseconds; 10 s is a blocked spin thread
QUIET_LIMIT_S = 8.0       # nothing at all from matched publishers for this long: probe DDS
PROBE_TIMEOUT_S = 5.0


class RosClientBroken(RuntimeError):
    """The test process's own ROS client stopped working; the message says why."""


class Collector:
    """Keeps the messages received on one subscription (bounded), with its reception record."""

    def __init__(self, maxlen: int, topic: str = '', client: RosClient | None = None) -> None:
        self.messages: deque = deque(maxlen=maxlen)
        self.stamps: deque = deque(maxlen=maxlen)
        self.topic = topic
        self._client = client
        self._lock = threading.Lock()
        self.count = 0
        self.created_s = time.monotonic()
        self.last_s: float | None = None

    def __call__(self, message: Any) -> None:
        now = time.monotonic()
        with self._lock:
            self.messages.append(message)
            self.stamps.append(now)
            self.count += 1
            self.last_s = now
        if self._client is not None:
            self._client.last_message_s = now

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
        health = None if self._client is None else (lambda: self._client.check(waiting_on=self))
        try:
            return wait_until(found, timeout_s, what, health=health)
        except TimeoutError as error:
            raise TimeoutError(f'{error}; {self.record()}') from None

    def record(self) -> str:
        """What this subscription received: count and age of the last message."""
        now = time.monotonic()
        last = 'never' if self.last_s is None else f'{now - self.last_s:.2f} s ago'
        publishers = ''
        if self._client is not None and self.topic:
            publishers = f', {self._client.publisher_count(self.topic)} publishers now'
        return f'{self.topic or "subscription"}: {self.count} messages, last {last}{publishers}'


class RosClient:
    """The tests' own node: graph queries, subscriptions, service and action calls."""

    live: list[RosClient] = []     # for the report of a failing test

    def __init__(self, name: str = 'gripper_test_client') -> None:
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.collectors: list[Collector] = []
        self.started_s = time.monotonic()
        self.last_message_s = self.started_s
        self.spins = 0
        self.destroy_races = 0
        self._destroyed_s = -math.inf
        self._last_spin_s = self.started_s
        self._broken: str | None = None
        self._closing = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f'{name}-spin', daemon=True)
        self._thread.start()
        RosClient.live.append(self)

    def _spin(self) -> None:
        try:
            while not self._closing.is_set() and self.context.ok():
                try:
                    self.executor.spin_once(timeout_sec=0.1)
                except InvalidHandle:
                    # rclpy's executor adds a subscription's QoS event handlers to its wait
                    # set unguarded (executors.py, add_to_wait_set): a subscription destroyed
                    # by the test thread meanwhile raises here, and killed the spin thread of
                    # the old session-wide client - every later test then waited for
                    # messages nobody took. Right after a destroy of ours it is that race:
                    # the next spin_once builds a new wait set without the entity.
                    if time.monotonic() - self._destroyed_s > DESTROY_RACE_S:
                        raise
                    self.destroy_races += 1
                self.spins += 1
                self._last_spin_s = time.monotonic()
        except ExternalShutdownException:
            if not self._closing.is_set():
                self._broken = 'its context was shut down while the tests still used it'
        except BaseException:    # noqa: BLE001 - recorded and raised by the next wait
            self._broken = 'its spin thread died:\n' + traceback.format_exc()

    def close(self) -> None:
        """Stop the spin thread, then the executor, the node and the context. A process
        that exits while a thread still spins an rclpy executor aborts in rclpy's C++
        teardown (`terminate called without an active exception`, seen at the end of
        bench_soak.py), so a spin thread that does not come back is an error with its stack,
        not something to tear the node down under."""
        self._closing.set()
        self.executor.wake()
        self._thread.join(timeout=STALL_LIMIT_S)
        if self._thread.is_alive():
            frame = sys._current_frames().get(self._thread.ident)
            stack = ''.join(traceback.format_stack(frame)) if frame is not None else '?'
            raise RuntimeError(f'the spin thread of {self.node.get_name()} did not stop within '
                               f'{STALL_LIMIT_S:g} s of close():\n{stack}')
        self.executor.shutdown(timeout_sec=2.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        if self in RosClient.live:
            RosClient.live.remove(self)

    # health ------------------------------------------------------------------------------
    def check(self, waiting_on: Collector | None = None) -> None:
        """Raise :class:`RosClientBroken` if this client cannot receive (module docstring)."""
        if self._broken is None:
            self._broken = self._diagnose(waiting_on)
        if self._broken is not None:
            raise RosClientBroken(f'the test process\'s ROS client is broken: {self._broken}\n'
                                  + self.describe())

    def _diagnose(self, waiting_on: Collector | None) -> str | None:
        now = time.monotonic()
        if not self._thread.is_alive():
            return 'its spin thread is no longer running'
        if not self.context.ok():
            return 'its context was shut down'
        stalled_s = now - self._last_spin_s
        if stalled_s > STALL_LIMIT_S:
            frame = sys._current_frames().get(self._thread.ident)
            stack = ''.join(traceback.format_stack(frame)) if frame is not None else '?'
            return (f'its spin thread has been inside one callback for {stalled_s:.1f} s:\n'
                    + stack)
        if waiting_on is not None and waiting_on.topic and \
                now - max(self.last_message_s, waiting_on.created_s) > QUIET_LIMIT_S:
            return self._probe_reception(waiting_on.topic)
        return None

    def _probe_reception(self, topic: str) -> str | None:
        """Nothing arrived on any subscription for QUIET_LIMIT_S: if the topic has publishers,
        ask one of their nodes for its parameters. A reply proves this process still receives
        (the publisher is just quiet); no reply means it receives nothing."""
        infos = self.node.get_publishers_info_by_topic(topic)
        if not infos:
            return None
        info = infos[0]
        node_name = (info.node_namespace.rstrip('/') + '/' + info.node_name)
        self.last_message_s = time.monotonic()     # probe once per quiet period
        client = self.node.create_client(ListParameters, f'{node_name}/list_parameters')
        try:
            if not client.wait_for_service(timeout_sec=PROBE_TIMEOUT_S):
                return None     # the node is going away; not this client's fault
            future = client.call_async(ListParameters.Request())
            deadline = time.monotonic() + PROBE_TIMEOUT_S
            while not future.done() and time.monotonic() < deadline and self._thread.is_alive():
                time.sleep(0.02)
            if future.done():
                return None
            return (f'nothing received on any subscription for more than {QUIET_LIMIT_S:g} s '
                    f'though {topic} has {len(infos)} publishers, and {node_name} did not answer '
                    f'list_parameters within {PROBE_TIMEOUT_S:g} s: this process receives '
                    'nothing over DDS')
        finally:
            self.node.destroy_client(client)

    def describe(self) -> str:
        """The client's own state: spin thread, context, and every subscription's record."""
        now = time.monotonic()
        lines = [f'test-side ROS client {self.node.get_name()}: spin thread '
                 f'{"alive" if self._thread.is_alive() else "DEAD"}, {self.spins} spins, last '
                 f'{now - self._last_spin_s:.2f} s ago, {self.destroy_races} destroy races '
                 f'ridden over; context '
                 f'{"ok" if self.context.ok() else "SHUT DOWN"}; up {now - self.started_s:.0f} s']
        lines += ['  ' + collector.record() for collector in self.collectors]
        return '\n'.join(lines)

    def publisher_count(self, topic: str) -> int:
        try:
            return self.node.count_publishers(topic)
        except Exception:    # noqa: BLE001 - a report must not fail on a closed node
            return -1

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
                   f'services {list(services)}', health=self.check)

    def wait_for_node(self, full_name: str, timeout_s: float = 20.0, process=None) -> None:
        self.wait_ready(process, nodes=[full_name], timeout_s=timeout_s)

    def wait_for_topic(self, topic: str, timeout_s: float = 20.0, process=None) -> None:
        self.wait_ready(process, topics=[topic], timeout_s=timeout_s)

    def wait_for_service(self, service: str, timeout_s: float = 20.0, process=None) -> None:
        self.wait_ready(process, services=[service], timeout_s=timeout_s)

    # topics ------------------------------------------------------------------------------
    def subscribe(self, message_type, topic: str, qos: QoSProfile | int | None = None,
                  maxlen: int = 20000) -> Collector:
        self.check()
        collector = Collector(maxlen, self.node.resolve_topic_name(topic), self)
        subscription = self.node.create_subscription(
            message_type, topic, collector, qos if qos is not None else qos_profile_sensor_data)
        collector.subscription = subscription
        self.collectors.append(collector)
        return collector

    @contextlib.contextmanager
    def scoped(self):
        """Subscriptions made in the block are dropped when it ends: a fixture shared by a
        class keeps them for its tests, not for the rest of the module."""
        before = {id(collector) for collector in self.collectors}
        try:
            yield
        finally:
            for collector in [c for c in self.collectors if id(c) not in before]:
                self.drop(collector.subscription)

    def drop(self, subscription) -> None:
        """Destroy a subscription and forget its collector (the spin thread rides over the
        executor's race with the destruction, see ``_spin``)."""
        self.collectors = [c for c in self.collectors
                           if getattr(c, 'subscription', None) is not subscription]
        self._destroyed_s = time.monotonic()
        self.node.destroy_subscription(subscription)
        self._destroyed_s = time.monotonic()

    def publisher(self, message_type, topic: str, qos: QoSProfile | int = 10):
        return self.node.create_publisher(message_type, topic, qos)

    # services and actions ----------------------------------------------------------------
    def call(self, service_type, name: str, request, timeout_s: float = 10.0):
        self.check()
        client = self.node.create_client(service_type, name)
        try:
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise TimeoutError(f'service {name} not available after {timeout_s} s')
            future = client.call_async(request)
            wait_until(future.done, timeout_s, f'the reply of {name}', health=self.check)
            return future.result()
        finally:
            self.node.destroy_client(client)

    def action_client(self, action_type, name: str, timeout_s: float = 10.0) -> ActionClient:
        self.check()
        client = ActionClient(self.node, action_type, name)
        if not client.wait_for_server(timeout_sec=timeout_s):
            raise TimeoutError(f'action server {name} not available after {timeout_s} s')
        return client

    def wait_future(self, future, timeout_s: float, what: str):
        wait_until(future.done, timeout_s, what, health=self.check)
        return future.result()

    def on_spin_thread(self, function, *args, timeout_s: float = 10.0, **kwargs):
        """Run ``function(*args, **kwargs)`` inside the spin thread and return what it returned.

        rclpy's ActionClient is not thread-safe: send_goal_async registers its future with
        the client only after sending the request (action/client.py), so a reply taken by the
        spin thread in between completes the future before it is registered, and the
        done-callback's ``remove_future`` raises ValueError in the test thread. Called from
        the executor's own thread, request and reply cannot interleave."""
        task = self.executor.create_task(function, *args, **kwargs)
        return self.wait_future(task, timeout_s, f'{function.__qualname__} on the spin thread')

    def send_goal(self, client: ActionClient, goal, timeout_s: float = 10.0,
                  what: str = 'the goal response', feedback_callback=None):
        """Send an action goal and return its handle once the server answered."""
        future = self.on_spin_thread(client.send_goal_async, goal,
                                     feedback_callback=feedback_callback)
        return self.wait_future(future, timeout_s, what)

    def goal_result(self, handle, timeout_s: float = 10.0, what: str = 'the result'):
        """The result response (``.status``, ``.result``) of an accepted goal."""
        return self.wait_future(self.on_spin_thread(handle.get_result_async), timeout_s, what)

    def cancel_goal(self, handle, timeout_s: float = 10.0, what: str = 'the cancel reply'):
        """Request a goal's cancellation and return the server's CancelGoal response."""
        return self.wait_future(self.on_spin_thread(handle.cancel_goal_async), timeout_s, what)
