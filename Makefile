# Two commands on a fresh machine: `make all`, then `make test`.
# RAW= and OUT= point the stages elsewhere (defaults raw and processed).

PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   := .venv
PY     := $(VENV)/bin/python
RAW    ?= raw
OUT    ?= processed
KICK   ?= kicks/paper-fig10.toml
STAMP  := $(VENV)/.installed

.PHONY: all venv demo watch check calibration tables psp trajectory dispersion qa docs lint test reliability benchmark clean

# Every stage in order; a stage whose inputs and parameters are unchanged is skipped.
all: demo
	$(PY) -m pipeline all --raw $(RAW) --out $(OUT) --kick $(KICK)

venv: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,docs,dev]'
	touch $(STAMP)

# The demo campaign is written only when $(RAW) holds no campaign.toml.
demo: $(STAMP)
	$(PY) -m pipeline demo --raw $(RAW) --if-missing

# Live reduction during a tunnel entry: runs until Ctrl-C.
watch: $(STAMP)
	$(PY) -m pipeline watch --raw $(RAW) --out $(OUT)

# Every problem of the campaign, one line each; reduces nothing.
check: demo
	$(PY) -m pipeline check --raw $(RAW)

calibration: demo
	$(PY) -m pipeline calibrate --raw $(RAW) --out $(OUT)

tables: demo
	$(PY) -m pipeline tables --raw $(RAW) --out $(OUT)

psp: demo
	$(PY) -m pipeline psp --raw $(RAW) --out $(OUT)

trajectory: tables
	$(PY) -m pipeline trajectory --tables $(OUT)/tables/coefficients.nc --kick $(KICK) --out $(OUT) --plots --sweep

# Monte Carlo of the kick's [spread] and the tables' standard errors.
dispersion: tables
	$(PY) -m pipeline dispersion --tables $(OUT)/tables/coefficients.nc --kick $(KICK) --out $(OUT)

qa: calibration tables psp trajectory dispersion
	$(PY) -m pipeline qa --raw $(RAW) --out $(OUT)

# Reference documentation: API pages from the docstrings, the examples executed.
docs: $(STAMP)
	$(PY) -m sphinx -W --keep-going -q -b html docs docs/_build/html
	@echo "docs/_build/html/index.html"

# ruff (lint and format) and mypy, as pre-commit runs them.
lint: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

test: $(STAMP)
	$(PY) -m pytest -q

# docs/reliability.md from the fault-injection suite (which `make test` runs too).
reliability: $(STAMP)
	RELIABILITY_DOC=docs/reliability.md $(PY) -m pytest -q tests/faults

# Every stage beside its floor (time, peak memory, ratio) from one run, then the details.
benchmark: tables
	$(PY) benchmarks/bench_stages.py --raw $(RAW)
	$(PY) benchmarks/bench_trajectory.py --tables $(OUT)/tables/coefficients.nc
	$(PY) benchmarks/bench_psp.py --raw $(RAW)

clean:
	rm -rf $(OUT) docs/_build
