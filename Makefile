# Two commands do all set-up on a fresh machine with Python 3.11 and pip:
#   make run    create .venv, install monoped-opt, solve the shipped default config
#   make test   install the test extras, lint, run the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin

.PHONY: run test lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# An editable install maps the packages that exist when it runs: redo it when one appears.
PACKAGES := $(wildcard */__init__.py)

$(VENV)/.installed: pyproject.toml $(PACKAGES) | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml $(PACKAGES) | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

run: $(VENV)/.installed
	$(BIN)/monoped-opt run configs/default.yaml

test: $(VENV)/.installed-test
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

clean:
	rm -rf $(VENV) build *.egg-info
