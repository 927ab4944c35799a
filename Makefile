# Two commands for a newcomer: `make demo` and `make test`. Both create .venv when it is missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/reproduce

.PHONY: demo test lint venv .venv clean bench mustshow

# `make .venv` (or `make venv`) only sets up the virtual environment.
.venv venv: $(STAMP)

$(STAMP): pyproject.toml
	test -d $(VENV) || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/usv-salvage reproduce --out $(OUT)

test: $(STAMP)
	$(BIN)/ruff check src tests
	$(BIN)/python -m pytest -n 2 tests

bench: $(STAMP)
	$(BIN)/usv-salvage bench

# Issue 9's must-show: the independent test plants (tests/plants) through `onboard`, then 200
# randomised missions on each plant with the onboarded boat (about an hour on 2 cores).
mustshow: $(STAMP)
	PYTHONPATH=tests $(BIN)/python -m plants.mustshow --out out/mustshow

lint: $(STAMP)
	$(BIN)/ruff check src tests

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
