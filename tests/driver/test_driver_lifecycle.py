"""The driver's lifecycle is symmetric (STYLE 11): what configure creates, cleanup destroys.

In-process and without an executor: the transitions are triggered directly and the node's own
publishers, subscriptions and timers are compared. The backend is a stand-in that records what
the node asks of it; no other process is started.
"""
from __future__ import annotations

import pytest
import rclpy
from rclpy.lifecycle import TransitionCallbackReturn

from gripper_driver import driver_node
from gripper_driver.backend import Backend, LinkState

SUCCESS = TransitionCallbackReturn.SUCCESS


class RecordingBackend(Backend):
    HAS_GROUND_TRUTH = True      # so that configure creates every publisher it can
    instances: list[RecordingBackend] = []

    def __init__(self, description, rate_hz, parameters) -> None:
        super().__init__(description, rate_hz, parameters)
        self.calls: list[str] = []
        self.voltages_v: list[float] = []
        RecordingBackend.instances.append(self)

    def open(self) -> None:
        self.calls.append('open')

    def close(self) -> None:
        self.calls.append('close')

    def poll(self, now_s: float) -> list:
        return []

    def apply_voltage(self, voltage_v: float, lease_s: float | None = None) -> None:
        self.voltages_v.append(voltage_v)

    def link_state(self) -> LinkState:
        return LinkState(connected=True)


def _entities(node) -> dict[str, list]:
    return {'publishers': sorted(p.topic_name for p in node.publishers),
            'subscriptions': sorted(s.topic_name for s in node.subscriptions),
            'timers': len(list(node.timers))}


@pytest.fixture
def node(monkeypatch):
    monkeypatch.setattr(driver_node, 'load_backend_class', lambda name: RecordingBackend)
    RecordingBackend.instances.clear()
    rclpy.init(args=['--ros-args', '-p', 'autostart:=false'])
    node = driver_node.DriverNode()
    yield node
    node.destroy_node()
    rclpy.try_shutdown()


def test_cleanup_destroys_what_configure_created(node):
    unconfigured = _entities(node)
    assert node.trigger_configure() == SUCCESS
    configured = _entities(node)
    assert set(configured['publishers']) - set(unconfigured['publishers']) == \
        {'/sensors', '/sim/ground_truth'}
    assert set(configured['subscriptions']) - set(unconfigured['subscriptions']) == \
        {'/cmd/armature_voltage'}
    assert node.trigger_cleanup() == SUCCESS
    assert _entities(node) == unconfigured
    assert RecordingBackend.instances[0].calls == ['close']
    assert node.backend is None


def test_a_second_configure_doubles_nothing(node):
    assert node.trigger_configure() == SUCCESS
    configured = _entities(node)
    assert node.trigger_activate() == SUCCESS
    assert node.trigger_deactivate() == SUCCESS
    assert node.trigger_cleanup() == SUCCESS
    assert node.trigger_configure() == SUCCESS
    assert _entities(node) == configured
    first, second = RecordingBackend.instances
    assert first.calls == ['open', 'close'] and second.calls == []


@pytest.mark.parametrize('active', [False, True])
def test_shutdown_cleans_up_a_configured_node(node, active):
    unconfigured = _entities(node)
    assert node.trigger_configure() == SUCCESS
    if active:
        assert node.trigger_activate() == SUCCESS
        assert _entities(node)['timers'] == unconfigured['timers'] + 1   # the loop
    assert node.trigger_shutdown() == SUCCESS
    assert _entities(node) == unconfigured
    backend = RecordingBackend.instances[0]
    assert backend.calls[-1] == 'close' and backend.voltages_v[-1] == 0.0


def test_shutdown_of_an_unconfigured_node(node):
    unconfigured = _entities(node)
    assert node.trigger_shutdown() == SUCCESS
    assert _entities(node) == unconfigured and not RecordingBackend.instances
