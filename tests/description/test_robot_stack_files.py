"""The robot-stack files of README "From a robot stack": the two-gripper launch file, the MoveIt
controller configuration and the example client, read and checked without ROS tooling
(``launch`` is not installable here and CI cannot fetch it: the launch files are compiled and
read, never imported). The example itself runs in tests/system/test_examples.py.
"""
from __future__ import annotations

import ast
import pathlib

import pytest
import yaml
from ament_index_python.packages import get_package_share_directory

from gripper_control.controller_node import OPENING_JOINT_NAME
from gripper_estimation.estimator_node import FINGER_FRAMES

REPO = pathlib.Path(__file__).resolve().parents[2]
LAUNCH = REPO / 'gripper_bringup' / 'launch'
SINGLE = LAUNCH / 'gripper.launch.py'
TWO = LAUNCH / 'two_grippers.launch.py'
MOVEIT = REPO / 'gripper_bringup' / 'config' / 'moveit_controllers.yaml'
EXAMPLE = REPO / 'gripper_bringup' / 'examples' / 'gripper_cmd_client.py'


def parse(path: pathlib.Path) -> ast.Module:
    tree = ast.parse(path.read_text(), str(path))
    compile(tree, str(path), 'exec')
    return tree


def calls(tree: ast.AST, name: str) -> list[ast.Call]:
    return [node for node in ast.walk(tree) if isinstance(node, ast.Call) and
            getattr(node.func, 'id', getattr(node.func, 'attr', '')) == name]


def declared_arguments(tree: ast.AST) -> set[str]:
    return {call.args[0].value for call in calls(tree, 'DeclareLaunchArgument')}


def test_two_grippers_include_the_single_launch_file_scoped():
    tree = parse(TWO)
    source = TWO.read_text()
    assert "'gripper.launch.py'" in source and SINGLE.exists()
    assert len(calls(tree, 'IncludeLaunchDescription')) == 1, 'one include, made per side'
    assert calls(tree, 'PythonLaunchDescriptionSource')
    (group,) = calls(tree, 'GroupAction')
    assert any(kw.arg == 'scoped' and kw.value.value is True for kw in group.keywords), \
        "each include in a scoped group: an include's arguments outlive it otherwise"
    module = {n.targets[0].id: ast.literal_eval(n.value) for n in tree.body
              if isinstance(n, ast.Assign) and isinstance(n.targets[0], ast.Name)}
    assert module['SIDES'] == ('left', 'right')
    assert "('namespace', side)" in source and "('prefix', f'{side}_')" in source
    # Every argument passed to the single launch file is one it declares.
    passed = set(module['SHARED_ARGUMENTS']) | {'namespace', 'prefix', 'port'}
    assert passed <= declared_arguments(parse(SINGLE)), passed - declared_arguments(
        parse(SINGLE))
    assert {f'{side}_port' for side in module['SIDES']} | set(module['SHARED_ARGUMENTS']) \
        <= declared_arguments(tree)


def test_single_launch_file_prefixes_the_estimator_frames():
    """prefix:=left_ gives the estimator's wrenches and contact_markers the URDF's frames."""
    source = SINGLE.read_text()
    parse(SINGLE)
    assert 'FINGER_FRAMES' in source and "'finger1_frame_id'" in source
    assert "'finger2_frame_id'" in source
    assert FINGER_FRAMES == ('gripper_finger1', 'gripper_finger2')


@pytest.mark.parametrize('folder', [REPO / 'gripper_bringup',
                                    pathlib.Path(get_package_share_directory('gripper_bringup'))],
                         ids=['source', 'installed'])
def test_moveit_controllers_yaml(folder):
    config = yaml.safe_load((folder / 'config' / 'moveit_controllers.yaml').read_text())
    assert config['moveit_controller_manager'] == \
        'moveit_simple_controller_manager/MoveItSimpleControllerManager'
    manager = config['moveit_simple_controller_manager']
    (name,) = manager['controller_names']
    controller = manager[name]
    assert controller['type'] == 'GripperCommand'
    assert controller['action_ns'] == 'gripper_cmd'
    assert controller['joints'] == [OPENING_JOINT_NAME]
    assert 0.0 < controller['max_effort'] <= 40.0   # the controller's default max_force_n


def test_launch_files_and_example_are_installed():
    share = pathlib.Path(get_package_share_directory('gripper_bringup'))
    for path in (share / 'launch' / TWO.name, share / 'launch' / SINGLE.name,
                 share / 'examples' / EXAMPLE.name):
        assert path.is_file(), path
    parse(EXAMPLE)
