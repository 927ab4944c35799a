# Two commands for a newcomer: `make demo` and `make test`. Both create .venv when it is missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out/reproduce

.PHONY: demo test lint venv .venv clean bench fuzz mustshow heldout fair-tuning stability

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
	$(BIN)/ruff check src tests scripts
	$(BIN)/python -m pytest -n 2 tests

bench: $(STAMP)
	$(BIN)/usv-salvage bench

# 100,000 random good and bad inputs through each salvage controller's update (the predictive
# default and the paper's STT; 20,000 each with the small boat); prints the counts and fails
# unless every count that must be 0 is 0 (outside the test suite: ~5-8 min).
FUZZ_CALLS ?= 100000
fuzz: $(STAMP)
	$(BIN)/python scripts/fuzz_controller.py --controller predictive --calls $(FUZZ_CALLS) --seed 0
	$(BIN)/python scripts/fuzz_controller.py --controller predictive --calls 20000 --seed 1 --vessel small-boat
	$(BIN)/python scripts/fuzz_controller.py --controller paper --calls $(FUZZ_CALLS) --seed 0
	$(BIN)/python scripts/fuzz_controller.py --controller paper --calls 20000 --seed 1 --vessel small-boat
# Issue 9's must-show: the independent test plants (tests/plants) through `onboard`, then 200
# randomised missions on each plant with the onboarded boat (about an hour on 2 cores).
mustshow: $(STAMP)
	PYTHONPATH=tests $(BIN)/python -m plants.mustshow --out out/mustshow
# Guidance beyond the paper (README, Guidance): the held-out comparison of the six laws (~8 min
# on one core), the fair tuning of every law's free parameters (~31 min), the linearised loop's
# eigenvalues.
heldout: $(STAMP)
	$(BIN)/usv-salvage heldout --out out/heldout --workers 1

fair-tuning: $(STAMP)
	$(BIN)/python -m usv_salvage.guidance.fairness --out out/fair/guidance_defaults.toml --workers 1

stability: $(STAMP)
	$(BIN)/python -m usv_salvage.guidance.stability

lint: $(STAMP)
	$(BIN)/ruff check src tests scripts

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
