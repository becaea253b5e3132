"""gripper_bringup: metadata and entry points in setup.cfg; data files and shims here."""
import glob
import os

from setuptools import setup

PACKAGE = 'gripper_bringup'


def shared(pattern: str, folder: str) -> list:
    files = sorted(glob.glob(pattern))
    return [(f'share/{PACKAGE}/{folder}', files)] if files else []


# In a venv (make setup) pip ignores install_scripts, so shims give `ros2 run` lib/<pkg>/<exe>.
venv_shims = [(f'lib/{PACKAGE}', sorted(glob.glob('shims/*')))] \
    if os.environ.get('GRIPPER_VENV_INSTALL') else []

setup(data_files=[
    ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE}']),
    (f'share/{PACKAGE}', ['package.xml']),
    *shared(f'{PACKAGE}/config/*.yaml', 'config'),
    *shared('launch/*.py', 'launch'),
    *shared('examples/*.py', 'examples'),
    *venv_shims,
])
