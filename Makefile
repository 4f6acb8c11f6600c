# The front door: `make run` runs the main job, `make test` runs the tests.
# Both create the virtual environment .venv themselves from pyproject.toml.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
OUT ?= constrained-control-report

.PHONY: run run-quick test test-slow lint docs bench clean

$(BIN)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@

# reproduce exits 1 when a thesis check does not hold (the summary and the report say which);
# the main job has still run, so only other codes (bad input, a crash) fail the target.
run: $(BIN)/.installed
	$(BIN)/constrained-control reproduce --out $(OUT) || [ $$? -eq 1 ]

run-quick: $(BIN)/.installed
	$(BIN)/constrained-control reproduce --quick --out $(OUT) || [ $$? -eq 1 ]

test: $(BIN)/.installed
	$(BIN)/python -m pytest -n 2

test-slow: $(BIN)/.installed
	$(BIN)/python -m pytest -n 2 -m slow

lint: $(BIN)/.installed
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/mypy

docs: $(BIN)/.installed
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict --quiet

bench: $(BIN)/.installed
	$(BIN)/python benchmarks/bench_simulator.py

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache build
