"""Each package.xml declares what its package's code imports, so that colcon and rosdep on a
ROS workspace bring in every dependency (the venv installs them from requirements.txt)."""
from __future__ import annotations

import ast
import pathlib
import sys
import xml.etree.ElementTree as ET

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
PYTHON_PACKAGES = ['gripper_description', 'gripper_common', 'gripper_driver',
                   'gripper_estimation', 'gripper_sim', 'gripper_control', 'gripper_bringup']
# Python module -> rosdep key, for the imports that are not ROS packages of the same name.
ROSDEP_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'serial': 'python3-serial', 'matplotlib': 'python3-matplotlib'}
# Imports with no rosdep key: pip only (requirements.txt), said in a package.xml comment.
PIP_ONLY = {'mcap', 'mcap_ros2'}
BUILD_ONLY = {'setuptools'}   # setup.py; ament_python's buildtool


def imported_modules(package: str) -> set[str]:
    modules: set[str] = set()
    folder = REPO / package
    for path in folder.rglob('*.py'):
        if 'build' in path.relative_to(folder).parts:
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                modules |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules.add(node.module.split('.')[0])
    return modules - set(sys.stdlib_module_names) - BUILD_ONLY - {package, '__future__'}


def declared(package: str) -> set[str]:
    root = ET.parse(REPO / package / 'package.xml').getroot()
    return {e.text for e in root if e.tag in ('depend', 'exec_depend', 'build_depend')}


@pytest.mark.parametrize('package', PYTHON_PACKAGES)
def test_every_import_is_declared(package):
    needed = {ROSDEP_KEYS.get(module, module) for module in imported_modules(package)} - PIP_ONLY
    missing = needed - declared(package)
    assert not missing, f'{package}/package.xml lacks exec_depend {sorted(missing)}'


def test_the_launch_file_nodes_are_declared():
    deps = declared('gripper_bringup')
    assert {'launch', 'launch_ros', 'ament_index_python', 'robot_state_publisher',
            'xacro'} <= deps
