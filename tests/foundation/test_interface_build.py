"""The venv build of gripper_msgs: up to date when nothing changed, loud on a malformed file."""
from __future__ import annotations

import pathlib
import shutil
import subprocess
import sys

REPO = pathlib.Path(__file__).resolve().parents[2]
BUILD = REPO / 'gripper_msgs_py' / 'venv_build.py'


def run_build(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(BUILD), *args], capture_output=True, text=True,
                          timeout=120)


def test_second_build_with_nothing_changed_is_a_no_op():
    result = run_build('--prefix', sys.prefix)
    assert result.returncode == 0, result.stderr
    assert 'up to date' in result.stdout


def test_malformed_message_fails_with_the_generators_error(tmp_path):
    source = tmp_path / 'gripper_msgs_py'
    shutil.copytree(REPO / 'gripper_msgs_py', source)
    (source / 'msg' / 'Broken.msg').write_text('float64 opening\nfloat65 broken_type\n')
    result = run_build('--source-dir', str(source), '--generate-only',
                       '--build-dir', str(tmp_path / 'build'))
    assert result.returncode != 0
    assert "'float65' is an invalid message name" in result.stderr


def test_control_msgs_copy_is_built_with_the_same_script_and_up_to_date():
    result = run_build('--prefix', sys.prefix, '--source-dir', str(REPO / 'control_msgs_venv'),
                       '--unless-installed')
    assert result.returncode == 0, result.stderr
    assert 'control_msgs: up to date' in result.stdout


def test_an_installed_package_is_not_built_over(tmp_path):
    """On a ROS install control_msgs comes from the system: a package of that name that this
    script did not build (here std_msgs, from the wheels) is left alone."""
    source = tmp_path / 'copy'
    shutil.copytree(REPO / 'control_msgs_venv', source)
    xml = source / 'package.xml'
    xml.write_text(xml.read_text().replace('<name>control_msgs</name>', '<name>std_msgs</name>'))
    result = run_build('--prefix', sys.prefix, '--source-dir', str(source), '--unless-installed',
                       '--build-dir', str(tmp_path / 'build'))
    assert result.returncode == 0, result.stderr
    assert 'std_msgs: installed already' in result.stdout
    assert not (tmp_path / 'build').exists()
