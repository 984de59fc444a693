"""Shared fixtures: closed-loop Lokomat trials are simulated once per session and cached by config."""

from __future__ import annotations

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
