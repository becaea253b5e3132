"""Launch the gripper suite on a colcon install: ``ros2 launch gripper_bringup gripper.launch.py``.

Arguments (the same as ``gripper up``): backend:=sim|serial|virtual (default sim), port:=DEV
(serial), namespace:=gripper, params_file:=FILE (ROS params YAML for all nodes; default the
suite's config/suite_params.yaml), scenario:=centred (sim and virtual).
"""
import os

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _suite(context):
    backend = LaunchConfiguration('backend').perform(context)
    namespace = LaunchConfiguration('namespace').perform(context)
    params_file = LaunchConfiguration('params_file').perform(context)
    scenario = LaunchConfiguration('scenario').perform(context)
    port = LaunchConfiguration('port').perform(context)
    params = [params_file] if params_file else []
    actions = []
    driver_params = {'backend': 'sim', 'sim.scenario': scenario}
    if backend in ('serial', 'virtual'):
        if backend == 'virtual':
            port = port or '/tmp/gripper_virtual_tty'
            actions.append(ExecuteProcess(
                cmd=[os.path.join(get_package_prefix('gripper_sim'), 'lib', 'gripper_sim',
                                  'virtual_device'), '--link', port, '--scenario', scenario],
                output='screen'))
        driver_params = {'backend': 'serial', 'serial.port': port}
    for package, executable in (('gripper_driver', 'driver'),
                                ('gripper_estimation', 'estimator'),
                                ('gripper_control', 'controller')):
        actions.append(Node(
            package=package, executable=executable, namespace=namespace, output='screen',
            respawn=True, respawn_delay=1.0,
            parameters=params + ([driver_params] if executable == 'driver' else [])))
    return actions


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(get_package_share_directory('gripper_bringup'), 'config',
                                  'suite_params.yaml')
    return LaunchDescription([
        DeclareLaunchArgument('backend', default_value='sim',
                              description='sim (in-process simulator), serial, or virtual'),
        DeclareLaunchArgument('port', default_value='', description='serial device'),
        DeclareLaunchArgument('namespace', default_value='gripper'),
        DeclareLaunchArgument('params_file', default_value=default_params),
        DeclareLaunchArgument('scenario', default_value='centred'),
        OpaqueFunction(function=_suite),
    ])
