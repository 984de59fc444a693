# Two commands on a fresh machine: `make run` (demo) and `make test`. Each creates .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: run test bench lint clean clean-jit

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	$(BIN)/cogait demo

lint: $(STAMP)
	$(BIN)/ruff check cogait tests benchmarks examples

test: lint
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_lokomat.py

# numba checks a cached kernel against its own file only: after editing a module other kernels call,
# delete the caches so that every kernel is compiled from the current sources
clean-jit:
	find cogait benchmarks tests -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-jit
	rm -rf $(VENV) out .pytest_cache
