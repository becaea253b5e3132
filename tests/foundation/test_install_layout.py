"""The venv holds the layout that ament_index and ros2cli expect of a ROS 2 prefix."""
from __future__ import annotations

import os
import pathlib
import sys

import pytest

PREFIX = pathlib.Path(sys.prefix)
PACKAGES = {'gripper_driver': ['driver'], 'gripper_control': ['controller'],
            'gripper_estimation': ['estimator'], 'gripper_sim': ['virtual_device'],
            'gripper_msgs': [], 'gripper_description': [], 'gripper_common': [],
            'gripper_bringup': ['gripper', 'composed']}
INTERFACES = ['msg/SensorReadings', 'msg/ArmatureCommand', 'msg/FingerContact',
              'msg/ContactEstimate', 'msg/GripperState', 'msg/SimGroundTruth',
              'msg/IdentifiedPlant',
              'srv/SetOpening', 'srv/SetForce', 'action/GripperCommand']


@pytest.mark.parametrize('package', PACKAGES)
def test_package_marker_and_manifest(package):
    marker = PREFIX / 'share/ament_index/resource_index/packages' / package
    assert marker.is_file() and marker.read_text() == ''
    assert (PREFIX / 'share' / package / 'package.xml').is_file()


@pytest.mark.parametrize('package,executable',
                         [(p, e) for p, exes in PACKAGES.items() for e in exes])
def test_executables_where_ros2_run_looks(package, executable):
    path = PREFIX / 'lib' / package / executable
    assert path.is_file() and os.access(path, os.X_OK)
    target = PREFIX / 'bin' / executable
    assert target.is_file() and str(executable) in path.read_text()


def test_ament_index_finds_our_packages():
    from ament_index_python.packages import get_package_share_directory, get_packages_with_prefixes
    found = get_packages_with_prefixes()
    for package in PACKAGES:
        assert pathlib.Path(found[package]).resolve() == PREFIX.resolve()
    assert pathlib.Path(get_package_share_directory('gripper_description'), 'config',
                        'gripper.yaml').is_file()
    for urdf in ('gripper.xacro', 'gripper.urdf.xacro'):
        assert pathlib.Path(get_package_share_directory('gripper_description'), 'urdf',
                            urdf).is_file()
    assert pathlib.Path(get_package_share_directory('gripper_bringup'), 'config',
                        'suite_params.yaml').is_file()
    assert pathlib.Path(get_package_share_directory('gripper_bringup'), 'launch',
                        'gripper.launch.py').is_file()


@pytest.mark.parametrize('interface', INTERFACES)
def test_interface_files_installed(interface):
    share = PREFIX / 'share/gripper_msgs'
    suffix = interface.split('/')[0]
    for extension in (suffix, 'idl', 'json'):
        assert (share / f'{interface}.{extension}').is_file(), f'{interface}.{extension}'
    index = (PREFIX / 'share/ament_index/resource_index/rosidl_interfaces/gripper_msgs').read_text()
    assert f'{interface}.idl' in index.split()


def test_type_description_hash_matches_the_typesupport(ros):
    """The generated .json hash is the one the compiled typesupport announces on the graph."""
    import json

    from gripper_msgs.msg import SensorReadings
    description = json.loads((PREFIX / 'share/gripper_msgs/msg/SensorReadings.json').read_text())
    hashes = {entry['type_name']: entry['hash_string'] for entry in description['type_hashes']}
    expected = hashes['gripper_msgs/msg/SensorReadings']
    assert expected.startswith('RIHS01_')
    ros.publisher(SensorReadings, '/layout_test/sensors')
    info = ros.node.get_publishers_info_by_topic('/layout_test/sensors')
    assert info and str(info[0].topic_type_hash) == expected


def test_shared_libraries_and_extensions():
    for suffix in ('rosidl_generator_c', 'rosidl_typesupport_c', 'rosidl_typesupport_fastrtps_c',
                   'rosidl_typesupport_introspection_c', 'rosidl_generator_py'):
        assert (PREFIX / 'lib' / f'libgripper_msgs__{suffix}.so').is_file()
    import gripper_msgs
    package_dir = pathlib.Path(gripper_msgs.__file__).parent
    for typesupport in ('rosidl_typesupport_c', 'rosidl_typesupport_fastrtps_c',
                        'rosidl_typesupport_introspection_c'):
        assert (package_dir / f'gripper_msgs_s__{typesupport}.so').is_file()
