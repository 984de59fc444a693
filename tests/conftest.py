"""Shared fixtures: closed-loop Lokomat trials are simulated once per session and cached by config; the benchmarks'
modules (MuJoCo as the plant) imported for the tests that cross-check against them."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import pytest

from cogait.devices.lokomat.config import LokomatConfig
from cogait.devices.lokomat.simulate import simulate


@pytest.fixture(scope="session")
def run_trial():
    """simulate(config), memoised for the session (LokomatConfig is a frozen, hashable dataclass)."""
    cache: dict[LokomatConfig, object] = {}

    def run(config: LokomatConfig):
        if config not in cache:
            cache[config] = simulate(config)
        return cache[config]

    return run


BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="session")
def benchmark_module():
    """load(name): the module ``benchmarks/<name>.py`` (MuJoCo is a test dependency: the test is skipped only where
    it is missing)."""

    def load(name: str):
        pytest.importorskip("mujoco")
        if str(BENCHMARKS) not in sys.path:
            sys.path.insert(0, str(BENCHMARKS))
        return importlib.import_module(name)

    return load
