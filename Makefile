# mtc_planner: set-up, test, demo and benchmark entry points.
#
#   make demo    sets itself up on first use, then runs the full system on the simulated arm,
#                recorded to MCAP under runs/
#   make test    sets itself up on first use, then runs the whole test suite
#
# Set-up installs requirements.txt into .venv, builds the interface package msg_defs/ into it,
# and installs this package in editable mode. Stamps make a second run start within seconds.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

# DDS discovery stays on this machine, on a domain of its own for every make invocation.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST
ROS_DOMAIN_ID ?= $(shell shuf -i 1-100 -n 1)
export ROS_DOMAIN_ID
unexport ROS_LOCALHOST_ONLY

MSG_SRCS := $(shell find msg_defs -type f -not -path '*/__pycache__/*')
PYTEST_ARGS ?=

.PHONY: setup test test-fast demo bench soak reproduce lint clean-shm clean

setup: $(VENV)/.stamp-kernels

$(VENV)/.stamp-deps: requirements.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	# The pip a new venv brings (23.x) installs an editable package's console scripts by
	# `setup.py develop`, which obeys setup.cfg and puts them in lib/mtc_planner (where
	# `ros2 run` looks) instead of the venv's bin/: install the pinned pip first.
	$(BIN)/python -m pip install --quiet --disable-pip-version-check \
		"$$(grep -E '^pip==' requirements.txt)"
	$(BIN)/python -m pip install --quiet --disable-pip-version-check -r requirements.txt
	# colcon must not crawl the ROS packages the wheels put under .venv/share
	touch $(VENV)/COLCON_IGNORE
	touch $@

$(VENV)/.stamp-msgs: $(VENV)/.stamp-deps $(MSG_SRCS) tools/build_msgs.sh
	tools/build_msgs.sh $(VENV)
	touch $@

$(VENV)/.stamp-pkg: $(VENV)/.stamp-msgs setup.py setup.cfg package.xml
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-deps \
		--no-build-isolation -e .
	touch $@

# numba's on-disk cache of the solvers' kernels (next to the sources), so that the first
# node start or solve does not compile for minutes; rebuilt whole after any change of the
# core (numba tracks a kernel's own file only, not the files of the kernels it calls).
$(VENV)/.stamp-kernels: $(VENV)/.stamp-pkg $(wildcard mtc_planner/core/*.py) tools/compile_kernels.py
	$(BIN)/python tools/compile_kernels.py
	touch $@

# The venv's scripts (colcon, the console scripts) come first on PATH, as after activation.
test: export PATH := $(abspath $(BIN)):$(PATH)
test: setup
	$(BIN)/python -m pytest test --durations=25 $(PYTEST_ARGS); rc=$$?; \
		$(BIN)/python -m mtc_planner.ros.dds_env; exit $$rc

test-fast: export PATH := $(abspath $(BIN)):$(PATH)
test-fast: setup
	$(BIN)/python -m pytest test -m 'not slow' $(PYTEST_ARGS)

demo: export PATH := $(abspath $(BIN)):$(PATH)
demo: setup
	$(BIN)/mtc-demo --out runs

bench: setup
	$(BIN)/python bench/run_all.py --out bench/results.json; rc=$$?; \
		$(BIN)/python bench/render_readme.py --results bench/results.json --readme README.md; \
		exit $$rc

soak: setup
	$(BIN)/python bench/soak.py --out bench/soak_report.json

reproduce: setup
	$(BIN)/mtc-reproduce --out docs/figures

lint: setup
	$(BIN)/python -m pytest test/test_lint.py

clean-shm:
	$(BIN)/python -m mtc_planner.ros.dds_env

clean:
	rm -rf build install log $(VENV)
