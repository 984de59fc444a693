"""The examples run headless and pass their own checks against known bounds."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs_and_meets_its_bound(path, tmp_path, monkeypatch):
    """Each example's main() runs to the end (its asserts are the known bounds it claims)."""
    monkeypatch.setenv("MPLBACKEND", "Agg")
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    args = (str(tmp_path),) if "out_dir" in module.main.__code__.co_varnames else ()
    assert isinstance(module.main(*args), dict)
