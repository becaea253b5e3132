"""control_msgs as the controller serves it has the real package's type hashes (REP 2011).

In the venv, control_msgs is the copy in control_msgs_venv/ built by make setup; on a ROS
install, the system's. Either way a client built against ros-jazzy-control-msgs (MoveIt's
gripper controller) must see the same types: the hashes, in the type description files the
generator writes next to the definitions, are compared with the real package's.
"""
from __future__ import annotations

import json
import pathlib

import pytest
from ament_index_python.packages import get_package_share_directory

# ros-controls/control_msgs, branch jazzy (5.8.0); the same on master
REAL_HASHES = {
    'control_msgs/action/GripperCommand':
        'RIHS01_e17c0e644eccf14bea84a0a93e0977182872c2eb7873ca6694900059b46dbc84',
    'control_msgs/action/ParallelGripperCommand':
        'RIHS01_adfd3c1ebe8abc38ebcc0e454b6423d291d4010dd5697d14eca5b9be4726ae18',
    'control_msgs/msg/GripperCommand':
        'RIHS01_57eb8f326c9889ca8bb34ead82cc94cc09bf6bc5c3b6c09546dca3a00b589890',
}


def type_hashes(type_name: str) -> dict[str, str]:
    """The hashes in ``type_name``'s type description file (it and every type it uses)."""
    package, kind, name = type_name.split('/')
    path = pathlib.Path(get_package_share_directory(package)) / kind / f'{name}.json'
    assert path.exists(), f'no type description {path}'
    return {entry['type_name']: entry['hash_string']
            for entry in json.loads(path.read_text())['type_hashes']}


@pytest.mark.parametrize('type_name', sorted(REAL_HASHES))
def test_type_hash_equals_the_real_packages(type_name):
    assert type_hashes(type_name)[type_name] == REAL_HASHES[type_name]


def test_the_action_uses_the_message_of_the_same_name():
    """action/GripperCommand's goal holds msg/GripperCommand: the one that has the real hash
    (the two share a file stem, which rosidl_cli's generator helper confuses)."""
    hashes = type_hashes('control_msgs/action/GripperCommand')
    assert hashes['control_msgs/msg/GripperCommand'] == \
        REAL_HASHES['control_msgs/msg/GripperCommand']


def test_the_python_types_import():
    from control_msgs.action import GripperCommand, ParallelGripperCommand
    from control_msgs.msg import GripperCommand as GripperCommandMsg
    goal = GripperCommand.Goal(command=GripperCommandMsg(position=0.03, max_effort=12.0))
    assert goal.command.max_effort == 12.0
    assert ParallelGripperCommand.Goal().command.name == []
