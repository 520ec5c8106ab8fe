# wbto: one command builds every figure, table and the thesis PDF; one command runs the tests.
#
#   make             venv + project install (pinned), TeX Live if missing (root only), then
#                    `snakemake --cores 2` (everything; without latexmk: everything but the PDF)
#   make test        install with the test extra and run pytest
#   make chapter3 | chapter4 | chapter5 | chapter6     one chapter's figures and tables
#   make thesis      only the PDF (with what is built)
#   make videos      MP4 of every MuJoCo validation (videos/; not part of `make`; needs EGL)
#   make report      build what is missing, then the HTML report (snakemake --report) of every
#                    figure and table, run times and provenance: report/report.html
#   make lint        snakemake --lint
#   make check       CI figure checks (reduced CI profile; workflow/ci/check.sh --update after an
#                    intended change of results)
#   make verify      check that every output in data/ loads and matches its metadata; lists
#                    what to rebuild
# An interrupted `make` is resumed by the next `make` (--rerun-incomplete, stale lock removed).
#   make constraints regenerate constraints.txt from the current .venv
#   make install-slurm  install with the slurm extra (snakemake-executor-plugin-slurm): run on a
#                    cluster with --workflow-profile workflow/profiles/slurm (README "On a cluster")
#   make slurm-test  run part of the pipeline on a one-node SLURM of this machine (as root;
#                    installs SLURM, munge, slurmdbd, MariaDB if missing) and check it against
#                    a local run (workflow/slurm/slurm_test.sh)
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := all

VENV ?= .venv
PYTHON := $(VENV)/bin/python
PIP := $(PYTHON) -m pip
SNAKEMAKE_BIN := $(VENV)/bin/snakemake
# an interrupted run leaves incomplete outputs: rebuild them instead of stopping; the greedy
# scheduler instead of the default ILP one (docs/workflow.md: the ILP selection was most of the
# main process's CPU time per job)
SNAKEMAKE := $(SNAKEMAKE_BIN) --rerun-incomplete --scheduler greedy
# a lock that no running Snakemake owns is removed first (workflow/tools/stale_lock.py)
UNLOCK = $(PYTHON) workflow/tools/stale_lock.py $(SNAKEMAKE_BIN)
CORES ?= 2
TEX_PACKAGES := latexmk texlive-latex-base texlive-latex-recommended poppler-utils
# EGL + OpenGL (glvnd) and Mesa's EGL with its software driver: MuJoCo offscreen rendering of the
# motion snapshots (wbto.simulation.render); installed by `latex` when missing and we are root
EGL_PACKAGES := libegl1 libopengl0 libegl-mesa0 libgl1-mesa-dri
INSTALLED := $(VENV)/.wbto-installed
INSTALLED_TEST := $(VENV)/.wbto-installed-test
INSTALLED_SLURM := $(VENV)/.wbto-installed-slurm

.PHONY: all results thesis test check lint verify venv install latex constraints clean \
        chapter3 chapter4 chapter5 chapter6 videos report install-slurm slurm-test

$(PYTHON):
	@if command -v python3.11 >/dev/null 2>&1; then py=python3.11; \
	elif python3 -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null; then py=python3; \
	else echo "wbto: Python 3.11 is required (python3.11 or python3 = 3.11 not found)" >&2; exit 1; fi; \
	echo "wbto: creating $(VENV) with $$py"; $$py -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip

venv: $(PYTHON)

# The compiled core (wbto._native: CMakeLists.txt, src/native/) is built against the venv's own
# pin wheel: its build requirements (pyproject.toml [build-system], pinned in constraints.txt)
# are installed first and the project is built without build isolation. The CMake tree stays in
# build/native/, so a change of a C++ file recompiles only that file. The compile time is
# written to build/native/compile_seconds.txt.
NATIVE_SOURCES := CMakeLists.txt $(wildcard src/native/*.cpp src/native/*.hpp)
# setuptools and wheel: the sdists among the dependencies (connection_pool) are built without
# build isolation too, and the venv's own setuptools 65 has no bdist_wheel (measured: a fresh
# venv with pip 26.3 failed there)
BUILD_REQUIREMENTS := scikit-build-core nanobind cmeel-eigen cmeel-urdfdom-headers pin proxsuite \
                      cmake ninja setuptools wheel
PIP_PROJECT := $(PIP) install --quiet --no-build-isolation -c constraints.txt
$(INSTALLED): $(PYTHON) pyproject.toml constraints.txt $(NATIVE_SOURCES)
	$(PIP) install --quiet -c constraints.txt $(BUILD_REQUIREMENTS)
	@mkdir -p build/native; start=$$(date +%s); \
	echo "wbto: building the project and its compiled core (a few minutes the first time)"; \
	$(PIP_PROJECT) -e .; \
	echo "$$(( $$(date +%s) - start ))" > build/native/compile_seconds.txt; \
	echo "wbto: install with the compiled core took $$(cat build/native/compile_seconds.txt) s"
	@touch $@

$(INSTALLED_TEST): $(INSTALLED)
	$(PIP_PROJECT) -e '.[test]'
	@touch $@

$(INSTALLED_SLURM): $(INSTALLED)
	$(PIP_PROJECT) -e '.[slurm]'
	@touch $@

install: $(INSTALLED)

install-slurm: $(INSTALLED_SLURM)

# TeX Live for the PDF (and pdftoppm for the figure checks): installed only when missing and
# we are root.
latex:
	@if command -v latexmk >/dev/null 2>&1 && command -v pdftoppm >/dev/null 2>&1; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "wbto: installing $(TEX_PACKAGES)"; \
	  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
	    --no-install-recommends $(TEX_PACKAGES); \
	else \
	  echo "wbto: latexmk is missing and cannot be installed (not root or no apt-get):" \
	       "thesis/build/thesis.pdf will NOT be built; every figure and table still is."; \
	fi
	@libs="$$({ ldconfig -p || /sbin/ldconfig -p; } 2>/dev/null || true)"; \
	if grep -q 'libEGL\.so\.1 ' <<<"$$libs" && grep -q 'lib\(OpenGL\.so\.0\|GL\.so\.1\) ' <<<"$$libs" \
	   && { grep -q 'libEGL_nvidia\.so\.0 ' <<<"$$libs" || { grep -q 'libEGL_mesa\.so\.0 ' <<<"$$libs" \
	        && compgen -G '/usr/lib/*/dri/swrast_dri.so' >/dev/null; }; }; then :; \
	elif [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "wbto: installing $(EGL_PACKAGES) (MuJoCo EGL rendering of the motion snapshots)"; \
	  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q \
	    --no-install-recommends $(EGL_PACKAGES); \
	else \
	  echo "wbto: EGL libraries are missing and cannot be installed (not root or no apt-get):" \
	       "the motion snapshot figures will only say that rendering was unavailable."; \
	fi

all: $(INSTALLED) latex
	@$(UNLOCK)
	@if command -v latexmk >/dev/null 2>&1; then \
	  $(SNAKEMAKE) --cores $(CORES) all; \
	else \
	  echo "wbto: latexmk not found: building every figure and table, NOT the thesis PDF."; \
	  $(SNAKEMAKE) --cores $(CORES) results; \
	fi

results chapter3 chapter4 chapter6 videos: $(INSTALLED)
	@$(UNLOCK)
	$(SNAKEMAKE) --cores $(CORES) $@

# Chapter 5 in full: the limit sweep in mode penalty (the thesis's table) and in mode constrained
# (every limit hard: the hard-limit table, the feasibility boundaries); it takes much longer than
# `make` (README "The system-limit study"). `make chapter5 CHAPTER5_SOLVERS='[penalty]'`: the
# thesis form only, as `make` builds it (config.yaml `sweep_solvers`).
CHAPTER5_SOLVERS ?= [penalty,constrained]
chapter5: $(INSTALLED)
	@$(UNLOCK)
	$(SNAKEMAKE) --cores $(CORES) chapter5 --config 'sweep_solvers=$(CHAPTER5_SOLVERS)'

thesis: $(INSTALLED) latex
	@$(UNLOCK)
	$(SNAKEMAKE) --cores $(CORES) thesis

# the HTML report: what it shows is built first (rule report_assets, workflow/rules/report.smk)
REPORT ?= report/report.html
report: $(INSTALLED) latex
	@$(UNLOCK)
	$(SNAKEMAKE) --cores $(CORES) report_assets
	$(SNAKEMAKE_BIN) --cores 1 --report $(REPORT) report_assets
	@echo "wbto: report written to $(REPORT)"

# the suite on $(CORES) worker processes (pytest-xdist), one test file per worker at a time:
# module fixtures (a solve shared by a file's tests) are computed once
test: $(INSTALLED_TEST)
	$(VENV)/bin/pytest -q -n $(CORES) --dist loadfile --durations=30

lint: $(INSTALLED)
	$(SNAKEMAKE_BIN) --lint

# CI figure checks: the reduced CI profile (configs/ci/) built in build/ci/, with and without
# RH5, checked against tests/expected/ and tests/baselines/ (workflow/ci/check.sh --update
# regenerates them after an intended change)
check: $(INSTALLED) latex
	workflow/ci/check.sh

# SLURM: the workflow through the executor plugin on a one-node cluster of this machine (state
# in build/slurm/), checked against a local run (sacct, byte-identical outputs, a failing job)
slurm-test: $(INSTALLED_SLURM)
	workflow/slurm/slurm_test.sh

verify: $(INSTALLED)
	$(PYTHON) -m wbto.pipeline.verify

constraints: $(PYTHON)
	$(PIP) freeze --all --exclude-editable | grep -iv '^wbto\b' | grep -iv '^pip==' > constraints.txt

clean:
	rm -rf figures thesis/generated thesis/build logs videos report build/native
