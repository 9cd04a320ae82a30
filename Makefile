# TAIL-ILC testbed. The two commands: `make demo` (the study) and `make test`.
SHELL := /bin/bash
.DEFAULT_GOAL := help

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/' | expand -t 12

setup:  ## venv + pinned ROS 2 Jazzy wheels + colcon build (idempotent, ~2 s when done)
	@bash scripts/setup.sh

test: setup  ## ruff + the whole pytest suite (sets up first when needed)
	@bash scripts/test.sh

test-fast: setup  ## the core tests only (no ROS graph, nothing slow), on every core
	@bash scripts/test.sh -m "core and not slow"

lint: setup  ## ruff only
	@source env.sh && ruff check src tests bench scripts

demo: setup  ## the whole study through the ROS graph, with report (PRESET=default|paper, SIM_PARAMS=plant.yaml, LAB_DAY=1)
	@source env.sh && ros2 run tail_ilc_bringup demo --preset $(or $(PRESET),default) $(if $(SIM_PARAMS),--sim-params $(SIM_PARAMS)) $(if $(LAB_DAY),--lab-day)

datasets: setup  ## expert datasets of the class (train + test) through the ROS graph
	@bash scripts/build_datasets.sh

bench: setup  ## every benchmark, JSON + table (bench/feedforward.py needs `make datasets`), then docs
	@source env.sh && for b in bench/*.py; do case "$$b" in */benchlib.py|*/burst_publisher.py) continue;; esac; \
	  python "$$b" || exit 1; done && python scripts/benchmarks_page.py

config: setup  ## the config files generated from declared settings (mmpa.yaml, expert.yaml, train.yaml, both server.yaml)
	@source env.sh && python scripts/config_files.py

docs: setup  ## docs/benchmarks.md from bench/results/*.json
	@source env.sh && python scripts/benchmarks_page.py

clean:  ## remove build products (keeps the venv)
	rm -rf build install log

distclean: clean  ## remove build products and the venv
	rm -rf .venv

.PHONY: help setup test test-fast lint demo datasets bench config docs clean distclean
