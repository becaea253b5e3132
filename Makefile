# One command sets everything up (make setup), one runs the tests (make test), one the demo (make demo).
# Every target is idempotent: a second `make setup` with nothing changed takes seconds.

SHELL := /bin/bash
PYTHON ?= python3.11
VENV := .venv
VPY := $(VENV)/bin/python
PY_PACKAGES := gripper_description gripper_common gripper_driver gripper_estimation gripper_sim \
	gripper_control gripper_bringup
MSG_SOURCES := $(wildcard gripper_msgs_py/msg/*.msg gripper_msgs_py/srv/*.srv \
	gripper_msgs_py/action/*.action) gripper_msgs_py/package.xml gripper_msgs_py/venv_build.py
# The venv copy of control_msgs (its three definitions the controller serves): built only when
# no control_msgs is installed (the PyPI wheels have none; a ROS install has the real one).
CONTROL_MSGS_SOURCES := $(wildcard control_msgs_venv/msg/*.msg control_msgs_venv/action/*.action) \
	control_msgs_venv/package.xml gripper_msgs_py/venv_build.py
PACKAGE_SOURCES := $(shell find $(PY_PACKAGES) config -type f \( -name "*.py" -o -name "*.cfg" \
	-o -name "*.xml" -o -name "*.yaml" -o -name "*.npz" -o -name "*.xacro" -o -path "*/shims/*" \) -not -path "*/build/*")
TEST_TIMEOUT_S ?= 300
# No reruns: a test that needs one is a defect. -rfE names the failures and errors at the end;
# --durations shows where the run's time went.
REPORT := -rfE --durations=15

# The project's own commands need no `source` step.
export AMENT_PREFIX_PATH := $(abspath $(VENV))

.PHONY: setup test lint unit demo figures bench clean reliability colcon-check

setup: $(VENV)/.stamp-packages

$(VENV)/.stamp-venv:
	$(PYTHON) -m venv $(VENV)
	touch $(VENV)/COLCON_IGNORE
	$(VPY) -m pip install -q --upgrade pip
	touch $@

$(VENV)/.stamp-deps: requirements.txt $(VENV)/.stamp-venv
	$(VPY) -m pip install -q -r requirements.txt
	$(VPY) -c "import sysconfig, pathlib; pathlib.Path(sysconfig.get_paths()['purelib'], 'gripper_env.pth').write_text(pathlib.Path('config/gripper_env.pth').read_text())"
	touch $@

$(VENV)/.stamp-msgs: $(MSG_SOURCES) $(VENV)/.stamp-deps
	$(VPY) gripper_msgs_py/venv_build.py --prefix $(VENV)
	touch $@

$(VENV)/.stamp-control-msgs: $(CONTROL_MSGS_SOURCES) $(VENV)/.stamp-deps
	$(VPY) gripper_msgs_py/venv_build.py --prefix $(VENV) --source-dir control_msgs_venv \
		--unless-installed
	touch $@

$(VENV)/.stamp-packages: $(PACKAGE_SOURCES) $(VENV)/.stamp-msgs $(VENV)/.stamp-control-msgs
	GRIPPER_VENV_INSTALL=1 $(VPY) -m pip install -q --no-deps --no-build-isolation \
		--force-reinstall $(foreach p,$(PY_PACKAGES),./$(p))
	touch $@

lint: setup
	$(VENV)/bin/ruff check .

test: setup lint
	$(VPY) -m pytest tests -q --timeout=$(TEST_TIMEOUT_S) $(REPORT)

# Only the fault injection, the outside tester and the property-based bad input (about 8 min).
reliability: setup
	$(VPY) -m pytest tests/reliability -q --timeout=$(TEST_TIMEOUT_S) $(REPORT)

unit: setup
	$(VPY) -m pytest tests -q --timeout=$(TEST_TIMEOUT_S) -m "not system"

# colcon build (and --symlink-install) of every package, in a venv of its own with colcon from
# the package index (build/colcon-venv, build/colcon-ws); not part of `make test` (minutes).
colcon-check:
	PYTHON=$(PYTHON) tools/colcon_check.sh

figures: setup
	PYTHONPATH=bench $(VPY) bench/figures.py --out out/figures

demo: setup
	$(VENV)/bin/gripper demo --figure out/demo.png

clean:
	rm -rf build $(VENV)
