"""The tests' own ROS client says at once, and why, when it can no longer receive.

A session-wide client whose spin thread had died passed every graph check (names are on the
graph without spinning) and then timed out on every message in every later test. Each case
here breaks a real client (rclpy, in this process) one way and asks that the next wait fails
at once with :class:`RosClientBroken` naming the cause, and that a merely quiet publisher is
not taken for a broken client.
"""
from __future__ import annotations

import threading
import time

import pytest
import rclpy
from rclpy.node import Node
from std_msgs.msg import Float64

import support.ros_client as ros_client
from support.ros_client import RosClient, RosClientBroken


@pytest.fixture
def client():
    client = RosClient('ros_client_under_test')
    yield client
    client.close()


def _quick(wait, limit_s: float = 3.0):
    """Run ``wait``; it must raise RosClientBroken within ``limit_s``. Return the message."""
    start = time.monotonic()
    with pytest.raises(RosClientBroken) as raised:
        wait()
    assert time.monotonic() - start < limit_s, 'the broken client was noticed late'
    return str(raised.value)


def test_a_dead_spin_thread_fails_the_next_wait_with_its_traceback(client):
    publisher = client.publisher(Float64, '/ros_client_test/boom')
    client.node.create_subscription(Float64, '/ros_client_test/boom',
                                    lambda message: 1 / 0, 10)
    collector = client.subscribe(Float64, '/ros_client_test/other')
    deadline = time.monotonic() + 5.0
    while client._thread.is_alive() and time.monotonic() < deadline:
        publisher.publish(Float64(data=1.0))
        time.sleep(0.05)
    message = _quick(lambda: collector.wait_for(timeout_s=20.0))
    assert 'spin thread died' in message and 'ZeroDivisionError' in message


def test_a_shut_down_context_fails_the_next_wait(client):
    collector = client.subscribe(Float64, '/ros_client_test/any')
    rclpy.try_shutdown(context=client.context)
    message = _quick(lambda: collector.wait_for(timeout_s=20.0))
    assert 'context' in message


def test_a_callback_that_never_returns_is_named(client, monkeypatch):
    monkeypatch.setattr(ros_client, 'STALL_LIMIT_S', 0.5)
    release = threading.Event()
    publisher = client.publisher(Float64, '/ros_client_test/stuck')
    client.node.create_subscription(Float64, '/ros_client_test/stuck',
                                    lambda message: release.wait(10.0), 10)
    collector = client.subscribe(Float64, '/ros_client_test/other')
    time.sleep(0.3)
    publisher.publish(Float64(data=1.0))
    try:
        message = _quick(lambda: collector.wait_for(timeout_s=20.0))
    finally:
        release.set()
    assert 'inside one callback' in message and 'release.wait' in message


def _silent_publisher(name: str, spin: bool):
    """A node in its own context publishing nothing on ``name``; spun or not."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node('silent_publisher', context=context)
    node.create_publisher(Float64, name, 10)
    executor = None
    if spin:
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        threading.Thread(target=executor.spin, daemon=True).start()

    def close():
        if executor is not None:
            executor.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    return close


def test_a_publisher_whose_node_does_not_answer_means_nothing_is_received(client, monkeypatch):
    monkeypatch.setattr(ros_client, 'QUIET_LIMIT_S', 1.0)
    monkeypatch.setattr(ros_client, 'PROBE_TIMEOUT_S', 1.0)
    close = _silent_publisher('/ros_client_test/dead', spin=False)
    try:
        collector = client.subscribe(Float64, '/ros_client_test/dead')
        message = _quick(lambda: collector.wait_for(timeout_s=30.0), limit_s=8.0)
    finally:
        close()
    assert 'receives nothing over DDS' in message


def test_a_quiet_publisher_is_only_a_timeout(client, monkeypatch):
    monkeypatch.setattr(ros_client, 'QUIET_LIMIT_S', 1.0)
    monkeypatch.setattr(ros_client, 'PROBE_TIMEOUT_S', 2.0)
    close = _silent_publisher('/ros_client_test/quiet', spin=True)
    try:
        collector = client.subscribe(Float64, '/ros_client_test/quiet')
        with pytest.raises(TimeoutError) as raised:
            collector.wait_for(timeout_s=4.0, what='a message that never comes')
    finally:
        close()
    assert not isinstance(raised.value, RosClientBroken)
    assert '/ros_client_test/quiet: 0 messages' in str(raised.value)
    client.check()     # and the client is still healthy


def test_subscriptions_destroyed_while_spinning_do_not_kill_the_client(client):
    """The wedge of issue 12: rclpy's executor adds a subscription's QoS event handlers to its
    wait set unguarded, so a subscription destroyed by the test thread meanwhile raised
    InvalidHandle in the spin thread and killed it (seen: 'cannot use Destroyable because
    destruction was requested' in event_handler.add_to_wait_set). Subscriptions on busy
    topics made and destroyed for 15 s (about 0.25 such races a second here): the client
    rides over each and still receives."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node('race_publisher', context=context)
    publishers = [node.create_publisher(Float64, f'/ros_client_test/race{i}', 10)
                  for i in range(4)]
    stop = threading.Event()

    def publish():
        while not stop.is_set():
            for publisher in publishers:
                publisher.publish(Float64(data=1.0))
            time.sleep(0.0005)
    thread = threading.Thread(target=publish, daemon=True)
    thread.start()
    try:
        kept = [client.subscribe(Float64, f'/ros_client_test/race{i % 4}') for i in range(20)]
        end = time.monotonic() + 15.0
        while time.monotonic() < end:
            made = [client.subscribe(Float64, f'/ros_client_test/race{i % 4}')
                    for i in range(10)]
            time.sleep(0.01)
            for collector in made:
                client.drop(collector.subscription)
            client.check()
        before = kept[0].count
        kept[0].wait_for(lambda message: kept[0].count > before + 10, 5.0, 'more messages')
    finally:
        stop.set()
        thread.join(timeout=2.0)
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    print(f'destroy races ridden over: {client.destroy_races}')


EXIT_SCRIPT = '''
import sys, time
sys.path.insert(0, {tests!r})
from std_msgs.msg import Float64
from support.ros_client import RosClient
client = RosClient('exit_check')
publisher = client.publisher(Float64, '/exit_check')
received = client.subscribe(Float64, '/exit_check', 10)
deadline = time.monotonic() + 20.0
while received.count < 5 and time.monotonic() < deadline:
    publisher.publish(Float64(data=1.0))
    time.sleep(0.01)
{close}
print('received', received.count, flush=True)
'''


@pytest.mark.parametrize('close,aborts', [('client.close()', False), ('', True)],
                         ids=['closed', 'left-spinning'])
def test_a_process_exits_cleanly_only_after_its_client_is_closed(tmp_path, close, aborts):
    """A thread still spinning an rclpy executor when the interpreter exits aborts the
    process in rclpy's C++ teardown (`terminate called without an active exception`: the end
    of bench_soak.py); a closed client leaves nothing spinning."""
    import pathlib
    import subprocess
    import sys
    tests = str(pathlib.Path(__file__).resolve().parents[1])
    script = tmp_path / 'client_exit.py'
    script.write_text(EXIT_SCRIPT.format(tests=tests, close=close))
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                            timeout=120)
    assert 'received' in result.stdout, result.stderr
    if aborts:
        assert result.returncode != 0 and 'terminate called' in result.stderr, result
    else:
        assert result.returncode == 0 and 'terminate called' not in result.stderr, result
