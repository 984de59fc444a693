# Two commands on a fresh machine: `make run` (demo) and `make test`. Each creates .venv when missing.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test

WEB := cogait/dashboard/web
WEB_STAMP := $(WEB)/node_modules/.installed
FOXGLOVE := tests/foxglove
FOXGLOVE_STAMP := $(FOXGLOVE)/node_modules/.installed
# root in CI and in the sandbox; elsewhere apt-get needs sudo
APT := $(shell [ "$$(id -u)" = 0 ] && echo apt-get || echo sudo apt-get)

.PHONY: run test kernels bench bench-against soak serve setup browser lint clean clean-jit

# `make run` needs the package only; the tests and the benchmark also need MuJoCo, pytest and ruff
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e .
	touch $(STAMP)

$(TEST_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(TEST_STAMP)

# numba's JIT, ahead of the first run and with a line per module (a minute or two on a fresh clone, silent for
# that long otherwise); each kernel lands in the on-disk cache that the demo and the tests then load. With the
# caches warm it compiles nothing and prints nothing (a few seconds), so it runs every time: after
# `make clean-jit` or an edited kernel it compiles again, out loud
kernels: $(STAMP)
	@$(BIN)/python -m cogait.cli.compile_ahead

run: $(STAMP) kernels
	$(BIN)/cogait demo

# the dashboard's chart package (uPlot), pinned by package-lock.json, from the npm registry
$(WEB_STAMP): $(WEB)/package-lock.json
	cd $(WEB) && npm ci --no-audit --no-fund --loglevel=error
	touch $(WEB_STAMP)

# the MCAP reader Foxglove opens files with (@mcap/core, zstd), for the tests of the recordings
$(FOXGLOVE_STAMP): $(FOXGLOVE)/package-lock.json
	cd $(FOXGLOVE) && npm ci --no-audit --no-fund --loglevel=error
	touch $(FOXGLOVE_STAMP)

# Debian's Chromium, which the dashboard's end-to-end test drives through Playwright (no browser download)
browser:
	@test -x /usr/bin/chromium || ($(APT) update -q && DEBIAN_FRONTEND=noninteractive $(APT) install -y -q chromium)

setup: $(TEST_STAMP) $(WEB_STAMP) $(FOXGLOVE_STAMP) browser

serve: $(STAMP) $(WEB_STAMP)
	$(BIN)/cogait serve --device lokomat --port 8765

lint: $(TEST_STAMP)
	$(BIN)/ruff check cogait tests benchmarks examples experiments

test: lint kernels $(WEB_STAMP) $(FOXGLOVE_STAMP) browser
	$(BIN)/python -m pytest -q

bench: $(TEST_STAMP)
	$(BIN)/python benchmarks/bench_lokomat.py
	$(BIN)/python benchmarks/skywalker_mujoco.py
	$(BIN)/python benchmarks/exoskeleton_lmi.py
	$(BIN)/python benchmarks/exoskeleton_pattern.py
	$(BIN)/python benchmarks/exoskeleton_mujoco.py

# bench's fused trials against an older revision's, alternating processes (default: before the redesign)
REV ?= 15d5364
bench-against: $(TEST_STAMP)
	$(BIN)/python benchmarks/against_revision.py $(REV)

# 10 minutes at 1 kHz with dashboards connected (SOAK_S=60 for a shorter run)
soak: $(TEST_STAMP) $(WEB_STAMP)
	$(BIN)/python benchmarks/soak.py

# numba checks a cached kernel against its own file only: after editing a module other kernels call,
# delete the caches so that every kernel is compiled from the current sources
clean-jit:
	find cogait benchmarks tests -name '*.nbi' -delete -o -name '*.nbc' -delete

clean: clean-jit
	rm -rf $(VENV) out .pytest_cache $(WEB)/node_modules $(FOXGLOVE)/node_modules
