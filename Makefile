# Workspace of the swarm project. See README.md, "Setup details".
#   make setup   venv + pinned deps + colcon build + compiled kernels (idempotent, incremental)
#   make test    setup, then the pytest suite in tests/
#   make demo    setup, then a demo run
#   make lint    ruff check .
#   make clean   remove build/, install/, log/ and caches (make distclean: also .venv)

SHELL := /bin/bash
.SHELLFLAGS := -e -o pipefail -c
.DEFAULT_GOAL := setup
MAKEFLAGS += --no-print-directory

PYTHON ?= python3
VENV := .venv
VENV_PY := $(VENV)/bin/python
REQUIREMENTS := requirements.txt
REQ_STAMP := $(VENV)/.requirements.stamp
FIX_STAMP := $(VENV)/.wheel-paths.stamp
BUILD_STAMP := install/.colcon-build.stamp
WARM_STAMP := install/.numba-cache.stamp
ENV := source ./env.sh

# Every top-level folder with a package.xml is a ROS package of this workspace.
PACKAGES := $(patsubst %/package.xml,%,$(wildcard */package.xml))
# What a rebuild depends on: all package files and folders, except the Python modules of
# the ament_python packages (symlink-installed, so edits to them are live without a build).
PACKAGE_FILES := $(shell find $(PACKAGES) \( -name __pycache__ -o -name '*.egg-info' \) -prune \
	-o \( -type d -o ! -name '*.py' -o -name setup.py \) -print)

COLCON_ARGS := --symlink-install --build-base build --install-base install \
	--base-paths $(PACKAGES) --event-handlers desktop_notification- \
	--cmake-args -DPython3_EXECUTABLE=$(abspath $(VENV_PY)) -DBUILD_TESTING=OFF

TEST_TIMEOUT ?= 120
PYTEST_ARGS ?=
DEMO_ARGS ?=

.PHONY: setup test demo lint clean distclean

setup: $(WARM_STAMP)

$(VENV_PY):
	$(PYTHON) -m venv $(VENV)
	touch $(VENV)/COLCON_IGNORE

$(REQ_STAMP): $(REQUIREMENTS) | $(VENV_PY)
	$(VENV_PY) -m pip install --disable-pip-version-check --no-input --progress-bar off -q \
		-r $(REQUIREMENTS)
	touch $@

# The ROS wheels' CMake exports name include dirs of the machine they were built on.
$(FIX_STAMP): $(REQ_STAMP) tools/fix_ros_wheel_paths.py
	$(VENV_PY) tools/fix_ros_wheel_paths.py $(VENV)
	touch $@

$(BUILD_STAMP): $(FIX_STAMP) $(PACKAGE_FILES) env.sh
	$(ENV) && colcon build $(COLCON_ARGS)
	touch $@

# numba's cache of the controller's and the world's kernels (the __pycache__ folders of
# swarm_robot and swarm_world): compiled here once, so that no process (swarm-sim, a robots
# or world node) compiles at its start; built anew after any change to either package (numba
# misses changes of a kernel's callees).
$(WARM_STAMP): $(BUILD_STAMP) $(shell find swarm_robot/swarm_robot swarm_world/swarm_world -name '*.py') tools/warm_kernels.py
	$(ENV) && python tools/warm_kernels.py --fresh
	touch $@

test: setup
	$(ENV) && python -m pytest -q --timeout=$(TEST_TIMEOUT) tests $(PYTEST_ARGS)

# The lead finalises the demo command.
# 400 robots, 5 leaders, strategy All over ROS 2 (world + 2 robot processes + evaluator +
# recorder), then snapshots and an animation of the recorded bag, all under demo/.
DEMO_DIR ?= demo
demo: setup
	rm -rf $(DEMO_DIR)/bag && mkdir -p $(DEMO_DIR)
	$(ENV) && swarm-launch --robots 400 --leaders 5 --strategy all --processes 2 \
		--bag $(DEMO_DIR)/bag --log-dir $(DEMO_DIR)/logs $(DEMO_ARGS) | tee $(DEMO_DIR)/result.json
	$(ENV) && swarm-render $(DEMO_DIR)/bag --times 10,40,70 --gif --every 30 --out $(DEMO_DIR)/render
	@echo "make demo: result $(DEMO_DIR)/result.json, pictures in $(DEMO_DIR)/render/"

lint: $(REQ_STAMP)
	$(VENV)/bin/ruff check .

clean:
	rm -rf build install log .pytest_cache .ruff_cache
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean
	rm -rf $(VENV)
