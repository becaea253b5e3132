"""``gripper record FILE.mcap``: the suite's topics to MCAP, as ``ros2 bag record`` writes them.

Each topic is subscribed raw (the CDR bytes as they crossed DDS) and written with its
``ros2msg`` schema, the message definition with its dependencies concatenated in the
``MSG: pkg/Type`` format of rosbag2, so ``ros2 bag`` and Foxglove read the file.

The window of ``--duration`` opens when the recorder is matched with the suite's publishers
of ``sensors``, ``state`` and ``contact`` (at most the command's ``--timeout`` after start-up):
on a loaded machine discovery alone took seconds, and a 3 s window counted from start-up held
0 ``state`` messages. The file holds every message DDS received in the window: the
sensor-data topics are read best effort (as published) but with a deep queue, and after the
window the recorder writes what it has not taken yet (a starved Python recorder falls
seconds behind 3000 messages/s), judged on each message's reception stamp.
"""
from __future__ import annotations

import re
import sys
import time

from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from mcap.writer import CompressionType, Writer
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from gripper_bringup.cli_client import SuiteNotRunning
from gripper_common.stop_signals import StopSignals
from gripper_msgs.msg import (
    ArmatureCommand,
    ContactEstimate,
    GripperState,
    SensorReadings,
    SimGroundTruth,
)

BUILTIN_TYPES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
                 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
SEPARATOR = '=' * 80


def _read_definition(type_name: str) -> str:
    """The .msg text of ``pkg/Type`` (or ``pkg/msg/Type``) from the package's share folder."""
    package, name = type_name.split('/')[0], type_name.split('/')[-1]
    with open(f'{get_package_share_directory(package)}/msg/{name}.msg') as stream:
        return stream.read()


def message_definition(type_name: str) -> str:
    """The rosbag2 ``ros2msg`` text of ``pkg/msg/Type``: its .msg and all it depends on."""
    main = _read_definition(type_name)
    seen: list[str] = []
    pending = [(main, type_name.split('/')[0])]
    while pending:
        text, owner = pending.pop(0)
        for field_type in _field_types(text):
            full = 'std_msgs/Header' if field_type == 'Header' else \
                field_type if '/' in field_type else f'{owner}/{field_type}'
            if full not in seen:
                seen.append(full)
                pending.append((_read_definition(full), full.split('/')[0]))
    return '\n'.join([main] + [f'{SEPARATOR}\nMSG: {name}\n{_read_definition(name)}'
                               for name in seen])


def _field_types(text: str) -> list[str]:
    types = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line or '=' in line:   # blank, or a constant
            continue
        base = re.sub(r'\[.*\]$', '', line.split()[0])
        base = re.sub(r'<=\d+$', '', base)
        if base not in BUILTIN_TYPES:
            types.append(base)
    return types


# Best effort as the sensor-data topics are published, but deep: 2 s of 500 Hz samples wait
# for a starved recorder instead of being shed, as they were at depth 5.
SENSOR_DATA = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
# What a running suite always publishes (driver, controller, estimator): the recording's
# window starts once these are matched.
SUITE_TOPICS = ('sensors', 'state', 'contact')


def topics(namespace: str) -> list[tuple[str, type, QoSProfile]]:
    reliable = QoSProfile(depth=100)
    return [(f'{namespace}/sensors', SensorReadings, SENSOR_DATA),
            (f'{namespace}/joint_states', JointState, SENSOR_DATA),
            (f'{namespace}/cmd/armature_voltage', ArmatureCommand, reliable),
            (f'{namespace}/contact', ContactEstimate, reliable),
            (f'{namespace}/finger1/wrench', WrenchStamped, SENSOR_DATA),
            (f'{namespace}/finger2/wrench', WrenchStamped, SENSOR_DATA),
            (f'{namespace}/state', GripperState, reliable),
            (f'{namespace}/sim/ground_truth', SimGroundTruth, SENSOR_DATA),
            ('/diagnostics', DiagnosticArray, reliable)]


def _type_name(message_type) -> str:
    module = message_type.__module__.split('.')
    return f'{module[0]}/{module[1]}/{message_type.__name__}'


class _TopicWriter:
    """The callback of one recorded topic: writes each message DDS received up to
    ``end_ns`` (None: until stopped), stamped with its reception (log time) and publication
    (publish time), as rosbag2 does. A later message only marks the topic as past the end."""

    def __init__(self, writer: Writer, channel_id: int) -> None:
        self.writer, self.channel_id = writer, channel_id
        self.count = 0
        self.end_ns: int | None = None
        self.past_end = False
        self.written_s = time.monotonic()

    def __call__(self, data: bytes, info) -> None:
        received_ns = info.get('received_timestamp') or time.time_ns()
        if self.end_ns is not None and received_ns > self.end_ns:
            self.past_end = True
            return
        self.writer.add_message(channel_id=self.channel_id, log_time=received_ns,
                                publish_time=info.get('source_timestamp') or received_ns,
                                data=data, sequence=self.count)
        self.count += 1
        self.written_s = time.monotonic()


def _wait_matched(executor, subscriptions: dict, client, stop: StopSignals) -> list[str]:
    """Spin (recording) until the suite's topics are matched, at most the client's timeout or
    a stop; return those still without a publisher. Raises SuiteNotRunning if none is matched
    (and no stop was asked for)."""
    wanted = {f'{client.namespace}/{name}': subscriptions[f'{client.namespace}/{name}']
              for name in SUITE_TOPICS}
    deadline = time.monotonic() + client.timeout_s

    def missing() -> list[str]:
        return [topic for topic, sub in wanted.items() if sub.get_publisher_count() == 0]
    while missing() and time.monotonic() < deadline and not stop.requested:
        executor.spin_once(timeout_sec=0.05)
    left = missing()
    if len(left) == len(wanted) and not stop.requested:
        raise SuiteNotRunning(f'no publisher of {", ".join(left)} after {client.timeout_s:g} s: '
                              f'is the suite running (gripper up) in namespace '
                              f'{client.namespace or "/"}?')
    return left


# After the window: a topic whose queue holds nothing from the window for this long is done.
DRAIN_IDLE_S = 0.5


def _drain(executor, subscriptions: dict, writers: dict) -> None:
    """Write what DDS received within the window and a starved recorder has not taken yet:
    until every matched topic has shown a message from after the end, or nothing from the
    window has been written for DRAIN_IDLE_S."""
    def done() -> bool:
        return all(writers[topic].past_end for topic, sub in subscriptions.items()
                   if sub.get_publisher_count() > 0)
    while not done() and \
            time.monotonic() - max(w.written_s for w in writers.values()) < DRAIN_IDLE_S:
        executor.spin_once(timeout_sec=0.05)


def record(client, path: str, duration_s: float) -> int:
    """Record for ``duration_s`` from when the suite's topics are matched (0: until SIGINT or
    SIGTERM), every message received in that window; print what was written. A signal ends
    the window where it lands: what DDS received before it is written, then the file is
    finished (its summary and index written), so it is readable whatever stopped it."""
    writers: dict[str, _TopicWriter] = {}
    subscriptions = {}
    executor = SingleThreadedExecutor()
    executor.add_node(client.node)
    with StopSignals() as stop, open(path, 'wb') as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library='gripper record')
        for topic, message_type, qos in topics(client.namespace):
            type_name = _type_name(message_type)
            schema = writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name).encode())
            channel = writer.register_channel(topic=topic, message_encoding='cdr',
                                              schema_id=schema)
            writers[topic] = _TopicWriter(writer, channel)
            subscriptions[topic] = client.node.create_subscription(
                message_type, topic, writers[topic], qos, raw=True)
        try:
            unmatched = _wait_matched(executor, subscriptions, client, stop)
            if unmatched and not stop.requested:
                print(f'gripper record: no publisher of {", ".join(unmatched)} after '
                      f'{client.timeout_s:g} s; recording without', file=sys.stderr)
            print(f'recording {len(writers)} topics to {path}; Ctrl-C stops', flush=True)
            # On the clock of the reception stamps (the system clock).
            end_ns = time.time_ns() + int(duration_s * 1e9) if duration_s > 0 else None
            for topic_writer in writers.values():
                topic_writer.end_ns = end_ns
            while not stop.requested and (end_ns is None or time.time_ns() < end_ns):
                executor.spin_once(timeout_sec=0.05)
            if stop.requested:
                end_ns = time.time_ns()
                for topic_writer in writers.values():
                    topic_writer.end_ns = end_ns
            _drain(executor, subscriptions, writers)
        finally:
            writer.finish()
            executor.remove_node(client.node)
            executor.shutdown()
    for topic, topic_writer in writers.items():
        print(f'  {topic}: {topic_writer.count} messages')
    return 0
