# monopod — every target creates .venv on first use.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
FIGS   ?=

.PHONY: demo test test-all docs lint fuzz derive verify reproduce bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[derive,test,bench,dev,docs]"
	touch $(STAMP)

demo: $(STAMP)          ## the main job on built-in defaults
	$(PY) -m monopod.cli demo

test: $(STAMP) lint     ## the lint, then the fast tier (every test not marked slow) on 2 workers
	$(PY) -m pytest -m "not slow" -n 2 --dist loadfile

test-all: $(STAMP) lint ## the lint, every test (what CI runs) on 2 workers, then the site
	$(PY) -m pytest -n 2 --dist loadfile
	$(MAKE) docs

docs: $(STAMP)          ## the documentation site into docs/_build/html (Sphinx; warnings are errors; offline)
	$(VENV)/bin/sphinx-build -b html -E -W --keep-going -q docs docs/_build/html

lint: $(STAMP)          ## ruff (pyflakes, isort, pyupgrade, line length, numpy docstrings)
	$(VENV)/bin/ruff check monopod derive tests benchmarks examples docs

fuzz: $(STAMP)          ## 10 000 random simulator runs (hypothesis), counts by outcome (not in test)
	$(PY) tests/fuzz_report.py

derive: $(STAMP)        ## regenerate generated/ from derive/ (SymPy)
	$(PY) -m derive

verify: $(STAMP)        ## re-derive in memory, print the verification table
	$(PY) -m derive verify

reproduce: $(STAMP)     ## figures, summary.json, REPORT.md in reproduction/ (FIGS="fig4 fig6" for a subset)
	$(PY) -m monopod.reproduce $(FIGS)

bench: $(STAMP)         ## speed ratios against baselines, not a test (BENCH="sim --repeats 5": a subset, more pairs)
	$(PY) -m benchmarks $(BENCH)

clean:
	rm -rf $(VENV) .pytest_cache docs/_build docs/gallery docs/sg_execution_times.rst
