"""Two grippers side by side: ``ros2 launch gripper_bringup two_grippers.launch.py``.

Includes ``gripper.launch.py`` twice, each in a scoped group (an include's arguments would
otherwise stay set for the next one): namespace ``left`` with the URDF prefix ``left_``, and
namespace ``right`` with ``right_``. So ``/left/gripper_cmd`` moves the joint
``left_gripper_opening``, whose ``/left/joint_states`` are in frame ``left_gripper``, and the
estimator of ``/left`` publishes its wrenches and ``contact_markers`` in
``left_gripper_finger1/2``; the same for ``/right``.

Arguments: backend:=sim|serial|virtual (default sim, both grippers), left_port:=DEV and
right_port:=DEV (serial or virtual; defaults /tmp/gripper_left_tty and /tmp/gripper_right_tty,
so two virtual devices do not share a pty), params_file:=FILE, scenario:=centred,
description:=true (a robot_state_publisher per gripper: both put their prefixed frames on /tf).
"""
import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction, IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration

SIDES = ('left', 'right')
# Passed through to both includes unchanged.
SHARED_ARGUMENTS = ('backend', 'params_file', 'scenario', 'description')


def _gripper(single_launch_file: str, side: str) -> GroupAction:
    arguments = [(name, LaunchConfiguration(name)) for name in SHARED_ARGUMENTS]
    arguments += [('namespace', side), ('prefix', f'{side}_'),
                  ('port', LaunchConfiguration(f'{side}_port'))]
    return GroupAction(scoped=True, actions=[IncludeLaunchDescription(
        PythonLaunchDescriptionSource(single_launch_file), launch_arguments=arguments)])


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory('gripper_bringup')
    single_launch_file = os.path.join(share, 'launch', 'gripper.launch.py')
    return LaunchDescription([
        DeclareLaunchArgument('backend', default_value='sim',
                              description='sim (in-process simulator), serial, or virtual'),
        DeclareLaunchArgument('left_port', default_value='/tmp/gripper_left_tty',
                              description='serial device of the left gripper'),
        DeclareLaunchArgument('right_port', default_value='/tmp/gripper_right_tty',
                              description='serial device of the right gripper'),
        DeclareLaunchArgument('params_file', default_value=os.path.join(
            share, 'config', 'suite_params.yaml')),
        DeclareLaunchArgument('scenario', default_value='centred'),
        DeclareLaunchArgument('description', default_value='false',
                              description='true: a robot_state_publisher per gripper'),
        *(_gripper(single_launch_file, side) for side in SIDES),
    ])
