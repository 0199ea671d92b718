# uav_prop — every target does its own set-up on first use (venv + wheels, or apt Jazzy; colcon build).
SHELL := /bin/bash
.DEFAULT_GOAL := help
ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST))))
VENV ?= $(ROOT)/.venv
export UAV_PROP_VENV := $(VENV)
ifdef PYTHON312
export PYTHON312
endif
ENV := source $(ROOT)/scripts/env.sh &&
STAMP_SETUP := $(VENV)/.uav_prop_requirements.sha256
STAMP_BUILD := $(ROOT)/install/.uav_prop_built
SRC_FILES := $(shell find $(ROOT)/src $(ROOT)/config -type f \( -name '*.msg' -o -name '*.py' -o -name '*.xml' -o -name 'CMakeLists.txt' -o -name '*.yaml' -o -name '*.cfg' \) 2>/dev/null)
PYTEST_ARGS ?=
# make test: pytest-xdist workers (test/conftest.py keeps the DDS tests on one of them)
TEST_WORKERS ?= 2
MISSION ?= docile
SPEED ?= 0
COLCON_FLAGS := --event-handlers console_direct- --cmake-args -DPython3_EXECUTABLE=$(VENV)/bin/python -DBUILD_TESTING=OFF

.PHONY: help setup build test demo reproduce figures bags bench bench-mavlink bench-offline figures-check fleet soak mutation faults realdata clean lock

help:
	@echo "make demo      the main job: paper UAV, docile mission, full DDS graph (MISSION=dynamic, SPEED=<x real time>|0 fast)"
	@echo "make test      set up if needed, build, run the whole test suite"
	@echo "make reproduce the paper's figures 8-23 and summary.json into out/reproduce/"
	@echo "make figures   run demo, reproduce, realdata, bench and write the README's figures tables from them (dated)"
	@echo "make figures-check  rerun demo, reproduce, realdata and bench; check each README figure within the noise stated beside it"
	@echo "make bags      regenerate bags/ from the simulation (seeded)"
	@echo "make bench     accuracy and speed against other estimators, out/bench/"
	@echo "make bench-mavlink  MAVLink bridge latency, throughput, 30-min flight bridge vs ROS"
	@echo "make bench-offline  offline runner on bags/docile next to its bag-I/O floor (x real time, ratio)"
	@echo "make soak      long fuzz + 10-hour simulated flight"
	@echo "make faults    the faults of issue 27 flown through the estimator: valid share, beyond 2 sigma, confident wrong, time to flag (out/faults.json)"
	@echo "make mutation  inject known bugs into a copy of the tree: do the tests/soak catch them?"
	@echo "make fleet     uav_prop fleet on the 21 M100 flights (1 vs 2 Dask workers, figures vs make realdata) and a simulated fleet of known pack ageing (5 packs x 40 flights), out/fleet/"
	@echo "make realdata  the estimator on 21 real DJI M100 flights (nameplate only), then the real flights with their flight condition and aircraft files (issue 23), out/realdata/"

setup: $(STAMP_SETUP)
$(STAMP_SETUP): $(ROOT)/requirements.txt $(ROOT)/requirements-ros.txt $(ROOT)/scripts/setup.sh
	@$(ROOT)/scripts/setup.sh

build: $(STAMP_BUILD)
$(STAMP_BUILD): $(STAMP_SETUP) $(SRC_FILES)
	@echo "build: colcon build"
	@$(ENV) cd $(ROOT) && colcon build $(COLCON_FLAGS) > $(ROOT)/log/colcon-build.log 2>&1 \
	  || { tail -n 30 $(ROOT)/log/colcon-build.log; echo "colcon build failed: full log in log/colcon-build.log"; exit 1; }
	@touch $@

test: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m pytest test $$(python -c 'import xdist' 2>/dev/null \
	  && echo "-n $(TEST_WORKERS) --dist loadgroup") $(PYTEST_ARGS)

demo: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.cli.demo --mission $(MISSION) --speed $(SPEED) --out out/demo

reproduce: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench.reproduce --out out/reproduce

figures: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench.figures --run --readme README.md --out out

figures-check: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench.figures --run --check --readme README.md --out out/figures-check

bags: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bags.make_bags --out bags

bench: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench --out out/bench

bench-mavlink: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench.bench_mavlink

bench-offline: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench.offline_speed bags/docile

soak: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench.soak

faults: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && mkdir -p out && python -m uav_prop_model.bench.fault_cases --json out/faults.json

mutation: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench.mutation --root $(ROOT)

fleet: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.fleet.check --out out/fleet

REALDATA ?= $(ROOT)/../shared/data/flights/cmu_m100
JOBS ?= 2
realdata: $(STAMP_BUILD)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench.realdata --data $(REALDATA) --out out/realdata --jobs $(JOBS)
	@$(ENV) cd $(ROOT) && python -m uav_prop_model.bench.realdata_aircraft --out out/realdata/aircraft --jobs $(JOBS) --merge-into out/realdata/results.json

lock: $(STAMP_SETUP)
	@$(ENV) python $(ROOT)/scripts/lock_requirements.py > $(ROOT)/requirements.txt

clean:
	rm -rf $(ROOT)/build $(ROOT)/install $(ROOT)/log $(ROOT)/out
