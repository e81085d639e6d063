# heli-ftc: `make paper` runs the paper's suite, `make test` the tests; both set up first.
SHELL := /bin/bash
.DEFAULT_GOAL := help
RUN := source ./env.sh &&

.PHONY: help setup test lint test-fast paper robustness tune bench clean
help:
	@echo "make setup       venv with ROS 2 Jazzy wheels + colcon build (idempotent)"
	@echo "make test        setup, then every test: the ones without DDS on every core, then the DDS ones"
	@echo "make test-fast   setup, then the tests that start no process over DDS (pure cores, CLIs, bags)"
	@echo "make lint        setup, then ruff check and ruff format --check (ruff.toml)"
	@echo "make paper       setup, then the paper's scenarios -> runs/paper/ (bags, metrics, report, plots),"
	@echo "                 and at the tuned gains (config/scenarios/paper_tuned.yaml) -> runs/paper_tuned/"
	@echo "make robustness  setup, then the Monte-Carlo study -> runs/robustness/"
	@echo "make tune        setup, then the gain search of all five laws -> config/gains/, runs/tune/"
	@echo "make bench       setup, then the benchmarks -> benchmarks/results-*.md"

setup:
	@bash tools/setup.sh

test: setup
	@$(RUN) bash tools/test.sh

test-fast: setup
	@$(RUN) bash tools/test.sh fast

lint: setup
	@$(RUN) ruff check . && ruff format --check .

paper: setup
	@$(RUN) heli_experiment config/scenarios/paper.yaml --out runs/paper --jobs 2 $(EXPERIMENT_ARGS)
	@# the same cases at equal tuning effort (written by make tune): report with the "Equal tuning effort" verdicts
	@$(RUN) if [ -f config/scenarios/paper_tuned.yaml ]; then heli_experiment config/scenarios/paper_tuned.yaml \
	    --out runs/paper_tuned --jobs 2 $(EXPERIMENT_ARGS); fi

robustness: setup
	@$(RUN) heli_montecarlo --out runs/robustness $(ROBUSTNESS_ARGS)

tune: setup
	@$(RUN) heli_tune $(TUNE_ARGS)

bench: setup
	@$(RUN) bash benchmarks/run_all.sh

clean:
	rm -rf build install log .venv .heli-mode
