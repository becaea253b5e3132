"""gripper_description/urdf: the xacro expands to a URDF that matches the suite.

Its joint is the one the controller publishes on joint_states, its limits are the description's
(config/gripper.yaml through description.py), its finger frames are those of the wrenches and
contact locations (README "Interfaces"), and two grippers fit on one robot.
"""
from __future__ import annotations

import ast
import pathlib

import numpy as np
import pytest
import xacro
from ament_index_python.packages import get_package_share_directory
from urdf_parser_py.urdf import URDF

from gripper_control.controller_node import GRIPPER_FRAME, OPENING_JOINT_NAME
from gripper_description.description import GripperDescription

REPO = pathlib.Path(__file__).resolve().parents[2]
SOURCE_URDF = REPO / 'gripper_description' / 'urdf'
LAUNCH_FILE = REPO / 'gripper_bringup' / 'launch' / 'gripper.launch.py'
MIMIC_JOINT = 'gripper_finger2_joint'
FINGER_FRAMES = ('gripper_finger1', 'gripper_finger2')


def installed_urdf() -> pathlib.Path:
    return pathlib.Path(get_package_share_directory('gripper_description'), 'urdf')


def expand(folder: pathlib.Path = SOURCE_URDF, **mappings: str) -> URDF:
    xml = xacro.process_file(str(folder / 'gripper.xacro'), mappings=mappings).toxml()
    return URDF.from_xml_string(xml)


@pytest.fixture(scope='module')
def description() -> GripperDescription:
    return GripperDescription.default()


def joint(robot: URDF, name: str):
    matches = [j for j in robot.joints if j.name == name]
    assert len(matches) == 1, f'{name}: {[j.name for j in robot.joints]}'
    return matches[0]


def transform(origin) -> np.ndarray:
    """4x4 of a URDF <origin> (fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll))."""
    xyz = origin.xyz if origin is not None and origin.xyz is not None else [0.0, 0.0, 0.0]
    rpy = origin.rpy if origin is not None and origin.rpy is not None else [0.0, 0.0, 0.0]
    (cr, sr), (cp, sp), (cy, sy) = ((np.cos(a), np.sin(a)) for a in rpy)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    t = np.eye(4)
    t[:3, :3] = rz @ ry @ rx
    t[:3, 3] = xyz
    return t


def frame_in_root(robot: URDF, link: str, positions: dict[str, float]) -> np.ndarray:
    """Forward kinematics of ``link`` in the root link; mimic joints follow their joint."""
    parents = {j.child: j for j in robot.joints}
    t = np.eye(4)
    while link in parents:
        j = parents[link]
        step = transform(j.origin)
        if j.type == 'prismatic':
            q = positions[j.mimic.joint] * j.mimic.multiplier + (j.mimic.offset or 0.0) \
                if j.mimic is not None else positions[j.name]
            slide = np.eye(4)
            slide[:3, 3] = q * np.asarray(j.axis)
            step = step @ slide
        t = step @ t
        link = j.parent
    return t


@pytest.mark.parametrize('folder', [SOURCE_URDF, None], ids=['source', 'installed'])
def test_expands_and_parses(folder):
    robot = expand(folder or installed_urdf())
    assert robot.get_root() == 'gripper_base'
    links = {link.name for link in robot.links}
    assert {'gripper_base', GRIPPER_FRAME, *FINGER_FRAMES} <= links
    assert len(robot.links) == len(robot.joints) + 1   # a tree


def test_the_actuated_joint_is_what_the_controller_publishes():
    robot = expand()
    moving = [j for j in robot.joints if j.type != 'fixed']
    actuated = [j.name for j in moving if j.mimic is None]
    assert actuated == [OPENING_JOINT_NAME]
    assert joint(robot, OPENING_JOINT_NAME).type == 'prismatic'
    mimic = joint(robot, MIMIC_JOINT).mimic
    assert (mimic.joint, mimic.multiplier, mimic.offset) == (OPENING_JOINT_NAME, -0.5, 0.0)


def test_limits_are_the_description(description):
    limit = joint(expand(), OPENING_JOINT_NAME).limit
    assert limit.lower == pytest.approx(description.stroke.min_opening_m, rel=1e-12)
    assert limit.upper == pytest.approx(description.stroke.max_opening_m, rel=1e-12)
    assert limit.velocity == pytest.approx(description.free_speed_m_per_s, rel=1e-9)
    assert limit.effort == pytest.approx(
        description.blocked_force_n_per_v * description.motor.max_voltage_v, rel=1e-9)
    mimic = joint(expand(), MIMIC_JOINT).limit
    assert (mimic.lower, mimic.upper) == pytest.approx(
        (-description.stroke.max_opening_m / 2, -description.stroke.min_opening_m / 2))


def test_limits_follow_another_description_file(tmp_path, description):
    text = (REPO / 'gripper_description' / 'config' / 'gripper.yaml').read_text()
    other = tmp_path / 'gripper.yaml'
    other.write_text(text.replace('value: 0.074387', 'value: 0.06'))
    limit = joint(expand(description_file=str(other)), OPENING_JOINT_NAME).limit
    assert limit.upper == 0.06 and limit.lower == description.stroke.min_opening_m


@pytest.mark.parametrize('opening_m', [0.0038, 0.03, 0.074387])
def test_finger_frames_follow_the_readme_convention(opening_m):
    """Face centres at -/+ opening/2 about the grasp centre; z into the object, y to the tip,
    x = y cross z; the two faces' z axes oppose and their y axes agree (SPEC §6)."""
    robot = expand()
    q = {OPENING_JOINT_NAME: opening_m}
    centre = frame_in_root(robot, GRIPPER_FRAME, q)
    f1, f2 = (frame_in_root(robot, name, q) for name in FINGER_FRAMES)
    assert np.linalg.norm(f1[:3, 3] - f2[:3, 3]) == pytest.approx(opening_m, abs=1e-12)
    np.testing.assert_allclose((f1[:3, 3] + f2[:3, 3]) / 2, centre[:3, 3], atol=1e-12)
    for face, other in ((f1, f2), (f2, f1)):
        into_object = other[:3, 3] - face[:3, 3]
        np.testing.assert_allclose(face[:3, 2], into_object / opening_m, atol=1e-12)
        np.testing.assert_allclose(np.cross(face[:3, 1], face[:3, 2]), face[:3, 0], atol=1e-12)
        np.testing.assert_allclose(face[:3, 1], [0, 0, 1], atol=1e-12)   # mount z: to the tips
    np.testing.assert_allclose(f1[:3, 0], -f2[:3, 0], atol=1e-12)


def test_prefix_names_every_frame_and_joint():
    robot = expand(prefix='left_')
    names = [link.name for link in robot.links] + [j.name for j in robot.joints]
    assert all(name.startswith('left_') for name in names), names
    assert joint(robot, 'left_' + OPENING_JOINT_NAME).mimic is None
    assert joint(robot, 'left_' + MIMIC_JOINT).mimic.joint == 'left_' + OPENING_JOINT_NAME
    assert {'left_' + name for name in FINGER_FRAMES} <= {link.name for link in robot.links}


def test_two_grippers_on_one_robot(tmp_path):
    robot_xacro = tmp_path / 'two.xacro'
    robot_xacro.write_text(f'''<?xml version="1.0"?>
<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="two_grippers">
  <xacro:include filename="{SOURCE_URDF / 'gripper.urdf.xacro'}"/>
  <link name="world"/>
  <xacro:gripper prefix="left_" parent="world" xyz="0 0.2 0"/>
  <xacro:gripper prefix="right_" parent="world" xyz="0 -0.2 0" rpy="0 0 3.14159"/>
</robot>''')
    robot = URDF.from_xml_string(xacro.process_file(str(robot_xacro)).toxml())
    links = [link.name for link in robot.links]
    joints = [j.name for j in robot.joints]
    assert len(set(links)) == len(links) and len(set(joints)) == len(joints)
    assert robot.get_root() == 'world'
    assert len(links) == 1 + 2 * (len(expand().links))
    for side in ('left_', 'right_'):
        assert joint(robot, side + 'gripper_mount_joint').parent == 'world'
        assert {side + name for name in FINGER_FRAMES} <= set(links)


def test_launch_file_offers_robot_state_publisher():
    """The launch file compiles and declares description:= and prefix:=, with
    robot_state_publisher on the xacro (launch is not installable here: read, do not import)."""
    source = LAUNCH_FILE.read_text()
    tree = ast.parse(source)
    compile(tree, str(LAUNCH_FILE), 'exec')
    declared = {call.args[0].value for call in ast.walk(tree)
                if isinstance(call, ast.Call) and getattr(call.func, 'id', '') ==
                'DeclareLaunchArgument'}
    assert {'description', 'prefix', 'backend', 'namespace'} <= declared
    keywords = {(kw.arg, kw.value.value) for call in ast.walk(tree)
                if isinstance(call, ast.Call) and getattr(call.func, 'id', '') == 'Node'
                for kw in call.keywords if isinstance(kw.value, ast.Constant)}
    assert {('package', 'robot_state_publisher'),
            ('executable', 'robot_state_publisher')} <= keywords
    assert "'gripper.xacro'" in source and 'OPENING_JOINT_NAME' in source
