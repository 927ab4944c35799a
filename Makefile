# Two commands for a newcomer: `make demo` and `make test`. Both create .venv when it is missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/reproduce

.PHONY: demo test lint venv .venv clean bench heldout fair-tuning stability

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

# Guidance beyond the paper (README, Guidance): the held-out comparison of the six laws (~30 min
# on one core), the fair tuning of every law's free parameters, the linearised loop's eigenvalues.
heldout: $(STAMP)
	$(BIN)/usv-salvage heldout --out out/heldout --workers 1

fair-tuning: $(STAMP)
	$(BIN)/python -m usv_salvage.guidance.fairness --out out/fair/guidance_defaults.toml --workers 1

stability: $(STAMP)
	$(BIN)/python -m usv_salvage.guidance.stability

lint: $(STAMP)
	$(BIN)/ruff check src tests

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
