# creaselab: the two commands of the README.
#   make demo   creates .venv, installs creaselab, runs the main job on sample_data/, writes out/
#   make test   creates .venv with the test extras and runs the test suite
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml | md5sum | cut -c1-12)

.PHONY: demo test lint bench sysdeps clean robustness-report figures

sysdeps:
	@bash scripts/sysdeps.sh

$(STAMP): pyproject.toml
	@$(MAKE) --no-print-directory sysdeps
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -e '.[test]'
	@rm -f $(VENV)/.installed-* && touch $@

demo: $(STAMP)
	@bash scripts/demo.sh

test: $(STAMP)
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check accordion photo scan sim compare tests benchmarks

bench: $(STAMP)
	$(PY) benchmarks/circle_fit.py

# the paper's figures from our simulator (issue 4): resumable, about an hour on 2 cores
figures: $(STAMP)
	$(PY) scripts/figures.py all

robustness-report: $(STAMP)
	$(PY) -m pytest -q tests/robustness
	cp out/robustness.md docs/robustness.md

clean:
	rm -rf $(VENV) out
