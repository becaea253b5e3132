"""Session-wide test setup: an isolated DDS domain, a ROS client per module, process fixtures.

Every test session claims its own ROS_DOMAIN_ID and keeps DDS on loopback UDP. Processes
started through the ``launch`` fixture are stopped after the test (SIGINT, then SIGKILL) and
their logs are attached to the report of a failing test.
"""
from __future__ import annotations

import pathlib

import pytest

from support.domain import isolate_session
from support.processes import Launcher, stop_leftovers

DOMAIN_ID = isolate_session()


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line('markers', 'system: starts the suite\'s executables as processes')


def pytest_report_header(config: pytest.Config) -> str:
    return f'ROS_DOMAIN_ID={DOMAIN_ID}, UDPv4 on loopback only (gripper_common/transport.py)'


def pytest_sessionfinish(session: pytest.Session) -> None:
    """No process outlives the session, whatever a fixture (or a re-run) left behind."""
    leftovers = stop_leftovers()
    if leftovers:
        print(f'\nstopped processes left running by their fixtures: {", ".join(leftovers)}')


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call):
    outcome = yield
    report = outcome.get_result()
    if report.failed:
        processes = [process for node in item.listchain()
                     for process in getattr(node, 'gripper_processes', [])]
        for process in processes:
            report.sections.append((f'log of {process.name} ({process.argv[0]})', process.log()))
        from support.ros_client import RosClient
        for client in RosClient.live:
            report.sections.append(('test-side ROS state', client.describe()))


@pytest.fixture(scope='module')
def ros():
    """The tests' rclpy node (its own context), spun in a background thread. One per test
    module: a client that broke (support/ros_client.py says how it knows) cannot fail the
    modules after it."""
    from support.ros_client import RosClient
    client = RosClient()
    yield client
    client.close()


@pytest.fixture(autouse=True)
def _drop_test_subscriptions(request: pytest.FixtureRequest):
    """Subscriptions and publishers a test adds to the module's client node are removed after
    it (module-scoped fixtures are set up before, so theirs stay), so the client does not keep
    serving 500 Hz topics of earlier tests."""
    if 'ros' not in request.fixturenames and \
            request.node.get_closest_marker('system') is None:
        yield
        return
    ros = request.getfixturevalue('ros')
    before = set(ros.node.subscriptions) | set(ros.node.publishers)
    yield
    for subscription in set(ros.node.subscriptions) - before:
        ros.drop(subscription)
    for publisher in set(ros.node.publishers) - before:
        ros.node.destroy_publisher(publisher)


@pytest.fixture(autouse=True)
def safety_monitor(request: pytest.FixtureRequest):
    """Every system test runs under the safety invariants (support/safety_monitor.py) on the
    root namespace; a test that brings up another namespace adds it with ``.watch(ns)``."""
    if request.node.get_closest_marker('system') is None:
        yield None
        return
    from support.safety_monitor import SafetyMonitor
    monitor = SafetyMonitor(request.getfixturevalue('ros'))
    monitor.watch('')
    yield monitor
    monitor.check()


@pytest.fixture
def launch(request: pytest.FixtureRequest, tmp_path: pathlib.Path):
    """Start an installed executable: ``launch('driver', '--ros-args', ...)`` -> ManagedProcess."""
    launcher = Launcher(tmp_path)
    request.node.gripper_processes = launcher.processes
    yield launcher
    launcher.stop_all()


@pytest.fixture(scope='class')
def class_launch(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """``launch`` for the processes a test class shares: a suite its tests only ask things
    of (refusals that must change nothing, which each test checks), stopped after the class."""
    launcher = Launcher(tmp_path_factory.mktemp(request.node.name))
    request.node.gripper_processes = launcher.processes
    yield launcher
    launcher.stop_all()
