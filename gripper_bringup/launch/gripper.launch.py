"""Launch the gripper suite on a colcon install: ``ros2 launch gripper_bringup gripper.launch.py``.

Arguments (the same as ``gripper up``): backend:=sim|serial|virtual (default sim), port:=DEV
(serial), namespace:=gripper, params_file:=FILE (ROS params YAML for all nodes; default the
suite's config/suite_params.yaml), scenario:=centred (sim and virtual), description:=true
(also start robot_state_publisher with gripper_description's URDF, expanded by xacro, so the
finger frames of finger1/wrench and finger2/wrench are on /tf), prefix:=left_ (the URDF's
frame and joint prefix; the controller then publishes ``<prefix>gripper_opening`` in frame
``<prefix>gripper``, and the estimator its wrenches and contact_markers in
``<prefix>gripper_finger1/2``).
"""
import os

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from gripper_control.controller_node import GRIPPER_FRAME, OPENING_JOINT_NAME
from gripper_estimation.estimator_node import FINGER_FRAMES


def _robot_state_publisher(namespace: str, prefix: str) -> Node:
    """robot_state_publisher on the expanded gripper.xacro; it follows the controller's
    ``joint_states`` in the same namespace (the mimic finger follows the opening joint)."""
    import xacro  # only with description:=true: the suite itself needs no xacro
    urdf_file = os.path.join(get_package_share_directory('gripper_description'), 'urdf',
                             'gripper.xacro')
    urdf = xacro.process_file(urdf_file, mappings={'prefix': prefix}).toxml()
    return Node(package='robot_state_publisher', executable='robot_state_publisher',
                namespace=namespace, output='screen', respawn=True, respawn_delay=1.0,
                parameters=[{'robot_description': urdf}])


def _suite(context):
    backend = LaunchConfiguration('backend').perform(context)
    namespace = LaunchConfiguration('namespace').perform(context)
    params_file = LaunchConfiguration('params_file').perform(context)
    scenario = LaunchConfiguration('scenario').perform(context)
    port = LaunchConfiguration('port').perform(context)
    prefix = LaunchConfiguration('prefix').perform(context)
    description = LaunchConfiguration('description').perform(context).lower() in ('true', '1')
    params = [params_file] if params_file else []
    actions = [_robot_state_publisher(namespace, prefix)] if description else []
    controller_params = [{'joint_name': prefix + OPENING_JOINT_NAME,
                          'frame_id': prefix + GRIPPER_FRAME}] if prefix else []
    estimator_params = [{'finger1_frame_id': prefix + FINGER_FRAMES[0],
                         'finger2_frame_id': prefix + FINGER_FRAMES[1]}] if prefix else []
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
            parameters=params + ([driver_params] if executable == 'driver' else [])
            + (controller_params if executable == 'controller' else [])
            + (estimator_params if executable == 'estimator' else [])))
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
        DeclareLaunchArgument('description', default_value='false',
                              description='true: robot_state_publisher with the gripper URDF'),
        DeclareLaunchArgument('prefix', default_value='',
                              description='URDF frame and joint prefix, e.g. left_'),
        OpaqueFunction(function=_suite),
    ])
