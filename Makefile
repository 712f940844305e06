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
# Where runs train: cpu (default) or cuda; evaluation always runs on the CPU.
DEVICE ?= cpu
DATA := data
FIGURES := figures
BUILD := build

EXPERIMENTS := theorem invariants collapse context_probe blind_rollout action_binding ablations \
	lstm_tuning protocol_validation multiverse predictors belief regime testbeds
NOTEBOOKS := $(sort $(wildcard notebooks/[0-9][0-9]_*.ipynb))
EXECUTED := $(NOTEBOOKS:notebooks/%=$(BUILD)/executed/%)
SMOKE := $(NOTEBOOKS:notebooks/%=$(BUILD)/smoke/executed/%)
# Library code the notebooks call: editing a plot function re-runs the notebooks (not training).
# LIB is what every notebook shares (the flat modules, the audit, the registry); each notebook
# also depends on the folders of the experiments it reads (nb_lib), so editing one experiment's
# plots re-runs its own notebook (and 07, which reads all but predictors and belief, and 10,
# which reads every experiment), not the others.
LIB := $(wildcard uwm/*.py uwm/audit/*.py) uwm/experiments/__init__.py

# Notebook number -> the data files it reads (CONTRIBUTING.md); 03 and 05 draw the paper's
# values from paper_reported, and 03 the multiverse's other vector protocol; 02 also draws the
# vector-protocol search; 07 maps the multiverse (and audits in it every claim but those of
# predictors, belief and testbeds; the audit also reads the regime's universe, which 07 leaves out); 08 is the predictors; 09 the belief test, which also lists predictors
# because its runs are 08's; 10 audits them all and writes the cost block from bench and runs;
# 12 puts the testbeds beside the spring's context probe, blind rollout and indicator.
data_00 := theorem
data_01 := invariants
data_02 := collapse lstm_tuning
data_03 := context_probe paper_reported multiverse
data_04 := blind_rollout
data_05 := action_binding paper_reported
data_06 := ablations
data_07 := $(filter-out predictors belief testbeds,$(EXPERIMENTS)) paper_reported
data_08 := predictors
data_09 := belief predictors
data_10 := $(EXPERIMENTS) paper_reported bench runs
data_11 := regime
data_12 := testbeds context_probe blind_rollout action_binding belief paper_reported
nb_num = $(firstword $(subst _, ,$(notdir $(1))))
nb_data = $(patsubst %,$(DATA)/%.json,$(data_$(call nb_num,$(1))))
nb_lib = $(wildcard $(patsubst %,uwm/experiments/%/*.py,$(data_$(call nb_num,$(1)))))

# One kernel per notebook (papermill over IPC, uwm/build/papermill_runner.py: one log line per notebook
# with its wall time; kernelspec python3 from the ipykernel wheel in the venv), all-or-nothing:
# uwm.build.staging stages FIGURES_DIR and the README and moves them into place only when every cell
# has run; a failed notebook leaves figures/ and README.md as they were.
RUN_NOTEBOOK := $(PY) -m uwm.build.staging --cwd notebooks
# Smoke and tests: same thread count everywhere (results depend on it), no progress bars in logs.
QUIET_ENV := TQDM_DISABLE=1 OMP_NUM_THREADS=1

.PHONY: help setup figures executed data $(EXPERIMENTS:%=data-%) smoke html test bench clean distclean

help:  ## show this help (default)
	@echo "Usage: make TARGET   (every target but help, clean and distclean sets up $(VENV) first)"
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

setup: $(STAMP)  ## create .venv from requirements.lock (done first by every other target)

# ---------------------------------------------------------------- figures (main job)

# The notebooks run JOBS at a time (each is one kernel on one core) unless make was given its own -j.
figures: $(STAMP)  ## every figure and table from the committed data/ (no training)
	$(PY) -m uwm check-data --data $(DATA)
	@$(MAKE) --no-print-directory $(if $(findstring -j,$(MAKEFLAGS)),,-j$(JOBS)) executed

# Executed copies for reading on the repository's web page, volatile metadata stripped so that
# they are byte-identical across runs (uwm/build/reading.py); committed, regenerated by `make figures`.
READING := $(NOTEBOOKS:notebooks/%=notebooks/executed/%)

executed: $(EXECUTED) $(READING)

notebooks/executed/%.ipynb: $(BUILD)/executed/%.ipynb
	@mkdir -p $(@D)
	@$(PY) -m uwm.build.reading $< $@

$(BUILD)/executed/%.ipynb: notebooks/%.ipynb $(LIB) $(STAMP)
	@mkdir -p $(@D)
	UWM_AUDIT_MEMO=$(abspath $(AUDIT_MEMO)) $(RUN_NOTEBOOK) $< $@ --figures $(FIGURES) --readme README.md -p PROFILE paper -p RETRAIN False

$(foreach nb,$(EXECUTED),$(eval $(nb): $(call nb_data,$(nb)) $(call nb_lib,$(nb))))

# The audit, evaluated once for the notebooks that show it (uwm/audit/memo.py), before them
# (order-only: a new memo re-runs no notebook). A kernel uses it only when its key matches the
# code and data the kernel sees; otherwise it computes its claims as without the memo.
AUDIT_MEMO := $(BUILD)/audit/claims.pickle
AUDITED := $(patsubst notebooks/%,$(BUILD)/executed/%,$(shell grep -l 'audit\.\(section\|claims\)' $(NOTEBOOKS)))
$(AUDIT_MEMO): $(wildcard uwm/*.py uwm/*/*.py uwm/*/*/*.py $(DATA)/*.json $(DATA)/*/*) $(STAMP)
	@mkdir -p $(@D)
	PYTHONHASHSEED=0 UWM_PROFILE=paper $(PY) -m uwm.build.audit_memo $(DATA) $@
$(AUDITED): | $(AUDIT_MEMO)
# The data files' verdicts (schema, seeds, bounds, profile), kept across the processes of one build:
# the first kernel to load a file judges it, the others read the verdict (uwm/datafile.py, VERDICTS_ENV);
# check-data keeps none (a failed check leaves no build output).
$(EXECUTED) $(AUDIT_MEMO): export UWM_VERDICTS = $(abspath $(BUILD))/verdicts
# 10 and 12 both rewrite README blocks: one after the other, so neither publishes over the other.
$(filter %/12_testbeds.ipynb,$(EXECUTED)): | $(filter %/10_claim_audit.ipynb,$(EXECUTED))
$(foreach nb,$(SMOKE),$(eval $(nb): $(call nb_lib,$(nb))))

# The runner prints one line per notebook; the commands themselves stay out of the log
# (`make -n` still shows them).
.SILENT: $(EXECUTED) $(SMOKE) $(AUDIT_MEMO)

# No recipe retrains: a missing data file is reported, not rebuilt.
# (`test -f` keeps `make -B` from failing on files that do exist.)
$(DATA)/paper_reported.json:
	@test -f $@ || { echo "$@ is missing; restore it from the repository (it is committed, not generated)." >&2; exit 2; }
$(DATA)/bench.json:
	@test -f $@ || { echo "$@ is missing; regenerate it with \`make bench\`." >&2; exit 2; }
$(DATA)/runs.json:
	@test -f $@ || { echo "$@ is missing; regenerate it with \`make data\` (it records what make data trained)." >&2; exit 2; }
$(DATA)/%.json:
	@test -f $@ || { echo "$@ is missing; regenerate it with \`make data-$*\`." >&2; exit 2; }

# ---------------------------------------------------------------- retraining

# `run all` trains the union of every experiment's runs first (longest first, JOBS at a time),
# then evaluates each experiment from the run cache, and writes data/runs.json (what was
# trained or reused, and the total wall time). Interrupted, it resumes from the cache.
data: $(STAMP)  ## retrain every experiment (paper profile, on 2 cores), then make figures
	$(PY) -m uwm run all --profile paper --out $(DATA) --jobs $(JOBS) --device $(DEVICE)
	@$(MAKE) --no-print-directory figures

$(EXPERIMENTS:%=data-%): data-%: $(STAMP)
	$(PY) -m uwm run $* --profile paper --out $(DATA) --jobs $(JOBS) --device $(DEVICE)

bench: $(STAMP)  ## timing benchmark, written to data/
	$(PY) -m uwm bench --out $(DATA)

# ---------------------------------------------------------------- smoke run

# Paths are relative to notebooks/, the kernels' working directory.
SMOKE_PARAMS := -p RETRAIN True -p PROFILE smoke -p DATA_DIR ../$(BUILD)/smoke/data

smoke: $(SMOKE)  ## every notebook end to end on tiny budgets, into build/smoke/ only

$(BUILD)/smoke/executed/%.ipynb: notebooks/%.ipynb $(LIB) $(STAMP)
	@mkdir -p $(@D) $(BUILD)/smoke/data $(BUILD)/smoke/figures
	$(QUIET_ENV) UWM_RUNS=$(CURDIR)/$(BUILD)/smoke/runs $(RUN_NOTEBOOK) $< $@ --figures $(BUILD)/smoke/figures $(SMOKE_PARAMS)

# The multiverse (07) and the audit (10) read the smoke data of 00-06, plus the committed paper
# numbers; the audit also reads the multiverse and ours (08, 09, 11); 09 reuses 08's runs.
SMOKE_AUDIT := $(filter $(BUILD)/smoke/executed/07_% $(BUILD)/smoke/executed/10_%,$(SMOKE))
$(SMOKE_AUDIT): $(filter-out $(SMOKE_AUDIT),$(SMOKE)) $(BUILD)/smoke/data/paper_reported.json
$(filter %/10_claim_audit.ipynb,$(SMOKE)): $(filter %/07_multiverse.ipynb %/08_predictors.ipynb %/09_belief.ipynb,$(SMOKE))
$(filter %/09_belief.ipynb,$(SMOKE)): $(filter %/08_predictors.ipynb,$(SMOKE))
$(filter %/12_testbeds.ipynb,$(SMOKE)): $(filter %/03_% %/04_% %/05_% %/09_%,$(SMOKE))

$(BUILD)/smoke/data/paper_reported.json: $(DATA)/paper_reported.json
	@mkdir -p $(@D)
	cp $< $@

# ---------------------------------------------------------------- report, tests

html: figures  ## build/report/index.html: every notebook, figure and table; renders offline
	@$(PY) -m uwm.build.htmlreport --executed $(BUILD)/executed --report $(BUILD)/report --figures $(FIGURES)

test: $(STAMP)  ## unit tests + notebook smoke tests (pytest -n 2)
	$(QUIET_ENV) $(PY) -m pytest -n 2 -q

clean:  ## remove build/ (never data/ or figures/)
	rm -rf $(BUILD)

distclean: clean  ## also remove .venv
	rm -rf $(VENV)
