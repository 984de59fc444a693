# Two commands on a fresh machine: `make run` (demo) and `make test`. Each creates .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

.PHONY: run test bench lint clean clean-jit

# `make run` needs the package only; the tests and the benchmark also need MuJoCo, pytest and ruff
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	touch $(STAMP)

$(TEST_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(TEST_STAMP)

run: $(STAMP)
	$(BIN)/cogait demo

lint: $(TEST_STAMP)
	$(BIN)/ruff check cogait tests benchmarks examples experiments

test: lint
	$(BIN)/python -m pytest -q

bench: $(TEST_STAMP)
	$(BIN)/python benchmarks/bench_lokomat.py

# numba checks a cached kernel against its own file only: after editing a module other kernels call,
# delete the caches so that every kernel is compiled from the current sources
clean-jit:
	find cogait benchmarks tests -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-jit
	rm -rf $(VENV) out .pytest_cache
