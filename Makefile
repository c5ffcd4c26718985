# Quick start:  make demo   (the paper's example end to end: model, verification, figures)
#               make test   (the whole test suite, notebooks included)
# Each target creates the virtual environment .venv from pyproject.toml when it is missing
# or older than pyproject.toml.
PYTHON ?= python3
VENV := .venv
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: demo test venv clean benchmark

$(STAMP): pyproject.toml
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet --upgrade pip
	$(VENV)/bin/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/mm-drake demo --out $(OUT)

test: $(STAMP)
	$(VENV)/bin/python -m pytest -q -n auto

benchmark: $(STAMP)
	$(VENV)/bin/python benchmarks/bench_closed_loop.py

clean:
	rm -rf $(VENV) $(OUT)
