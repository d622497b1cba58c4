# The commands of the README. Each creates .venv and installs into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin

# Files already in ruff's format; the rest of the tree is formatted by hand (aligned
# continuation lines) and joins this list when it is reformatted as a whole.
FORMATTED := benchmarks/_timing.py gaitcore/validation.py gaitcore/vhc/phase_grid.py \
	server/cli/output.py server/state/results.py tests/conftest.py tests/reference.py \
	tests/planning_fixtures.py tests/core/test_layering.py tests/core/vhc/test_phase_grid.py \
	$(wildcard gaitcore/__init__.py gaitcore/*/__init__.py)

.PHONY: run test test-fast lint bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

run: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	$(BIN)/gait-explorer serve

# The whole suite, slow tests included.
test: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	$(MAKE) lint
	$(BIN)/python -m pytest

# Everything but the tests marked slow (each over ~10 s on a loaded two-core machine).
test-fast: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	$(BIN)/python -m pytest -m "not slow"

# mypy reads [tool.mypy] in pyproject.toml (gaitcore and server) and needs the project's own
# dependencies installed to check the calls into them.
lint: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	$(BIN)/ruff check .
	$(BIN)/ruff format --check $(FORMATTED)
	$(BIN)/python -m mypy

bench: $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache .mypy_cache
