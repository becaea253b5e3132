"""``gripper record FILE.mcap``: the suite's topics to MCAP, as ``ros2 bag record`` writes them.

Each topic is subscribed raw (the CDR bytes as they crossed DDS) and written with its
``ros2msg`` schema, the message definition with its dependencies concatenated in the
``MSG: pkg/Type`` format of rosbag2, so ``ros2 bag`` and Foxglove read the file.
"""
from __future__ import annotations

import re
import time

import rclpy
from ament_index_python.packages import get_package_share_directory
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from mcap.writer import CompressionType, Writer
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState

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


def topics(namespace: str) -> list[tuple[str, type, QoSProfile]]:
    reliable = QoSProfile(depth=100)
    return [(f'{namespace}/sensors', SensorReadings, qos_profile_sensor_data),
            (f'{namespace}/joint_states', JointState, qos_profile_sensor_data),
            (f'{namespace}/cmd/armature_voltage', ArmatureCommand, reliable),
            (f'{namespace}/contact', ContactEstimate, reliable),
            (f'{namespace}/finger1/wrench', WrenchStamped, qos_profile_sensor_data),
            (f'{namespace}/finger2/wrench', WrenchStamped, qos_profile_sensor_data),
            (f'{namespace}/state', GripperState, reliable),
            (f'{namespace}/sim/ground_truth', SimGroundTruth, qos_profile_sensor_data),
            ('/diagnostics', DiagnosticArray, reliable)]


def _type_name(message_type) -> str:
    module = message_type.__module__.split('.')
    return f'{module[0]}/{module[1]}/{message_type.__name__}'


def record(client, path: str, duration_s: float) -> int:
    """Record until ``duration_s`` (0: until Ctrl-C); print what was written."""
    counts: dict[str, int] = {}
    with open(path, 'wb') as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library='gripper record')
        for topic, message_type, qos in topics(client.namespace):
            type_name = _type_name(message_type)
            schema = writer.register_schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name).encode())
            channel = writer.register_channel(topic=topic, message_encoding='cdr',
                                              schema_id=schema)
            counts[topic] = 0

            def on_raw(data: bytes, channel=channel, topic=topic) -> None:
                now = time.time_ns()
                writer.add_message(channel_id=channel, log_time=now, publish_time=now,
                                   data=data, sequence=counts[topic])
                counts[topic] += 1

            client.node.create_subscription(message_type, topic, on_raw, qos, raw=True)
        print(f'recording {len(counts)} topics to {path}; Ctrl-C stops')
        end = time.monotonic() + duration_s if duration_s > 0 else None
        try:
            while end is None or time.monotonic() < end:
                rclpy.spin_once(client.node, timeout_sec=0.05)
        except KeyboardInterrupt:
            pass
        finally:
            writer.finish()
    for topic, count in counts.items():
        print(f'  {topic}: {count} messages')
    return 0
