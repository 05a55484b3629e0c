# Entry points for newcomers: `make run` and `make test` (both set up .venv first).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
VPY := $(VENV)/bin/python
STAMP := $(VENV)/.setup-stamp
SETUP_INPUTS := requirements.txt sim_node/setup.py controller_nodes/setup.py

# DDS stays on loopback for every process make starts.
export ROS_AUTOMATIC_DISCOVERY_RANGE := LOCALHOST

.PHONY: setup test run bench clean

setup: $(STAMP)

$(STAMP): $(SETUP_INPUTS)
	test -x $(VPY) || $(PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --disable-pip-version-check -q -r requirements.txt
	$(VPY) -m pip install --disable-pip-version-check -q --no-deps -e controller_nodes -e sim_node
	touch $(STAMP)

test: setup
	$(VENV)/bin/python -m pytest -q tests

run: setup
	$(VENV)/bin/lss simulate c5 --out runs/c5.npz

bench: setup
	$(VENV)/bin/python tests/bench/bench_step.py

clean:
	rm -rf $(VENV) build runs
