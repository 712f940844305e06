# The dependency graph: data/*.json --notebooks--> figures/ (+ build/executed/).
# Figures never depend on training rules: a fresh clone gives every file the same
# checkout-time mtime, and such a chain would retrain at random. Retraining is `make data`.

SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help
.DELETE_ON_ERROR:
MAKEFLAGS += --no-builtin-rules

VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
JOBS ?= 2
DATA := data
FIGURES := figures
BUILD := build

EXPERIMENTS := theorem invariants collapse context_probe blind_rollout action_binding ablations
NOTEBOOKS := $(sort $(wildcard notebooks/[0-9][0-9]_*.ipynb))
EXECUTED := $(NOTEBOOKS:notebooks/%=$(BUILD)/executed/%)
SMOKE := $(NOTEBOOKS:notebooks/%=$(BUILD)/smoke/executed/%)
# Library code the notebooks call: editing a plot function re-runs the notebooks (not training).
LIB := $(wildcard uwm/*.py)

# Notebook number -> the data files it reads (CONTRIBUTING.md); 07 audits them all.
data_00 := theorem
data_01 := invariants
data_02 := collapse
data_03 := context_probe
data_04 := blind_rollout
data_05 := action_binding
data_06 := ablations
data_07 := $(EXPERIMENTS) paper_reported
nb_num = $(firstword $(subst _, ,$(notdir $(1))))
nb_data = $(patsubst %,$(DATA)/%.json,$(data_$(call nb_num,$(1))))

# One kernel per notebook (papermill, kernelspec python3 from the ipykernel wheel in the venv),
# all-or-nothing: uwm.staging stages FIGURES_DIR and the README and moves them into place only when
# every cell has run; a failed notebook leaves figures/ and README.md as they were.
RUN_NOTEBOOK := $(PY) -m uwm.staging --cwd notebooks
# Smoke and tests: same thread count everywhere (results depend on it), no progress bars in logs.
QUIET_ENV := TQDM_DISABLE=1 OMP_NUM_THREADS=1

.PHONY: help setup figures executed data $(EXPERIMENTS:%=data-%) smoke html test bench clean distclean

help:  ## show this help (default)
	@echo "Usage: make TARGET   (first run of any target sets up $(VENV) by itself)"
	@grep -hE '^[a-zA-Z_%-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/^([^:]+):[^#]*## /\1\t/' | \
		awk -F'\t' '{printf "  %-14s %s\n", $$1, $$2}'
	@echo "  data-EXP       retrain one experiment (paper profile): EXP in"
	@echo "                 $(EXPERIMENTS)"

# ---------------------------------------------------------------- environment

# The last step checks that papermill's `-k python3` finds the venv's own kernelspec
# (from the ipykernel wheel), not a user-wide one; nothing is registered in $$HOME.
$(STAMP): requirements.lock pyproject.toml
	test -x $(PY) || python3 -m venv $(VENV)
	$(PY) -m pip install --quiet -r requirements.lock
	$(PY) -m pip install --quiet -e . --no-deps
	$(PY) -c "import sys; from jupyter_client.kernelspec import KernelSpecManager as K; \
		d = K().find_kernel_specs().get('python3', ''); \
		sys.exit(0 if d.startswith(sys.prefix) else 'python3 kernelspec is not inside the venv: ' + d)"
	touch $@

setup: $(STAMP)  ## create .venv from requirements.lock (done automatically by every target)

# ---------------------------------------------------------------- figures (main job)

figures: $(STAMP)  ## every figure and table from the committed data/ (no training)
	$(PY) -m uwm check-data --data $(DATA)
	@$(MAKE) --no-print-directory executed

executed: $(EXECUTED)

$(BUILD)/executed/%.ipynb: notebooks/%.ipynb $(LIB) $(STAMP)
	@mkdir -p $(@D)
	$(RUN_NOTEBOOK) $< $@ --figures $(FIGURES) --readme README.md -p PROFILE paper -p RETRAIN False

$(foreach nb,$(EXECUTED),$(eval $(nb): $(call nb_data,$(nb))))

# No recipe retrains: a missing data file is reported, not rebuilt.
# (`test -f` keeps `make -B` from failing on files that do exist.)
$(DATA)/paper_reported.json:
	@test -f $@ || { echo "$@ is missing; restore it from the repository (it is committed, not generated)." >&2; exit 2; }
$(DATA)/%.json:
	@test -f $@ || { echo "$@ is missing; regenerate it with \`make data-$*\`." >&2; exit 2; }

# ---------------------------------------------------------------- retraining

# `run all` trains the union of every experiment's runs first (longest first, JOBS at a time),
# then evaluates each experiment from the run cache, and writes data/runs.json (what was
# trained or reused, and the total wall time). Interrupted, it resumes from the cache.
data: $(STAMP)  ## retrain every experiment (paper profile, on 2 cores), then make figures
	$(PY) -m uwm run all --profile paper --out $(DATA) --jobs $(JOBS)
	@$(MAKE) --no-print-directory figures

$(EXPERIMENTS:%=data-%): data-%: $(STAMP)
	$(PY) -m uwm run $* --profile paper --out $(DATA) --jobs $(JOBS)

bench: $(STAMP)  ## timing benchmark, written to data/
	$(PY) -m uwm bench --out $(DATA)

# ---------------------------------------------------------------- smoke run

# Paths are relative to notebooks/, the kernels' working directory.
SMOKE_PARAMS := -p RETRAIN True -p PROFILE smoke -p DATA_DIR ../$(BUILD)/smoke/data

smoke: $(SMOKE)  ## every notebook end to end on tiny budgets, into build/smoke/ only

$(BUILD)/smoke/executed/%.ipynb: notebooks/%.ipynb $(LIB) $(STAMP)
	@mkdir -p $(@D) $(BUILD)/smoke/data $(BUILD)/smoke/figures
	$(QUIET_ENV) UWM_RUNS=$(CURDIR)/$(BUILD)/smoke/runs $(RUN_NOTEBOOK) $< $@ --figures $(BUILD)/smoke/figures $(SMOKE_PARAMS)

# The audit reads the smoke data of 00-06, plus the committed paper numbers.
SMOKE_AUDIT := $(filter $(BUILD)/smoke/executed/07_%,$(SMOKE))
$(SMOKE_AUDIT): $(filter-out $(SMOKE_AUDIT),$(SMOKE)) $(BUILD)/smoke/data/paper_reported.json

$(BUILD)/smoke/data/paper_reported.json: $(DATA)/paper_reported.json
	@mkdir -p $(@D)
	cp $< $@

# ---------------------------------------------------------------- report, tests

html: figures  ## static HTML of the executed notebooks + build/report/index.html
	@mkdir -p $(BUILD)/report
	$(if $(EXECUTED),$(VENV)/bin/jupyter nbconvert --to html --log-level ERROR --output-dir $(BUILD)/report $(EXECUTED))
	$(PY) -m uwm.htmlreport --executed $(BUILD)/executed --report $(BUILD)/report --figures $(FIGURES)

test: $(STAMP)  ## unit tests + notebook smoke tests (pytest -n 2)
	$(QUIET_ENV) $(PY) -m pytest -n 2 -q

clean:  ## remove build/ (never data/ or figures/)
	rm -rf $(BUILD)

distclean: clean  ## also remove .venv
	rm -rf $(VENV)
