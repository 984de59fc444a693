"""cogait.spd, the kernels' Cholesky solves, against numpy's general solve."""

from __future__ import annotations

import numpy as np

from cogait import spd


def _spd(n: int, seed: int) -> np.ndarray:
    a = np.random.default_rng(seed).normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


def test_solves_equal_numpys():
    """cholesky_solve and cholesky_solve_columns equal np.linalg.solve for n = 1, 3, 6, 12 (1e-10 relative)."""
    for n in (1, 3, 6, 12):
        a = _spd(n, n)
        rng = np.random.default_rng(100 + n)
        b, bs = rng.normal(size=n), rng.normal(size=(n, 4))
        np.testing.assert_allclose(spd.cholesky_solve(a, b), np.linalg.solve(a, b), rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(spd.cholesky_solve_columns(a, bs), np.linalg.solve(a, bs), rtol=1e-10, atol=1e-12)
        factor = np.tril(spd.cholesky(a))
        np.testing.assert_allclose(factor @ factor.T, a, rtol=1e-12, atol=1e-12 * np.abs(a).max())


def test_a_matrix_that_is_not_positive_definite_gives_nan_not_a_wrong_answer():
    """An indefinite matrix: cholesky is all NaN and so is every solve; factor_in_place says False."""
    a = np.diag([1.0, -1.0, 2.0])
    assert np.isnan(spd.cholesky(a)).all()
    assert np.isnan(spd.cholesky_solve(a, np.ones(3))).all()
    assert not spd.factor_in_place(a.copy())
