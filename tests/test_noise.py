"""The kernels' sensor noise (cogait.models.noise): a counter-based hash picking normal quantiles."""

from __future__ import annotations

import numba
import numpy as np
import pytest
import scipy.stats

from cogait.models import noise

MASK64 = (1 << 64) - 1


def _splitmix64(key: int, counter: int) -> int:
    """splitmix64's output for state key + counter * gamma, in plain Python integers (a second implementation)."""
    x = (key + counter * 0x9E3779B97F4A7C15) & MASK64
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & MASK64
    return x ^ (x >> 31)


@numba.njit
def _draws(table, key, count):
    out = np.empty((count, 4))
    for k in range(count):
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = noise.normal_quad(table, key, k)
    return out


def test_normal_quad_picks_the_table_at_four_16_bit_fields_of_splitmix64():
    """normal_quad(key, k) = table at bits 0, 16, 32, 48 of splitmix64(key + k gamma) (a Python splitmix64 checks)."""
    table = noise.normal_table()
    key = int(noise.trial_key(np.random.default_rng(3))[0])
    draws = _draws(table, np.uint64(key), 300)
    for k in range(300):
        x = _splitmix64(key, k)
        expected = [table[(x >> shift) & (table.size - 1)] for shift in (0, 16, 32, 48)]
        np.testing.assert_array_equal(draws[k], expected)


def test_normal_table_is_the_standard_normal_quantile_grid():
    """The table is symmetric with mean 0, variance within 0.2 % of 1, and CDF within one level of Phi."""
    table = noise.normal_table()
    assert table.size == noise.TABLE_SIZE
    np.testing.assert_allclose(table, -table[::-1], atol=1e-12)
    assert abs(table.mean()) < 1e-12
    assert table.var() == pytest.approx(1.0, abs=2e-3)
    ks = scipy.stats.kstest(table, "norm").statistic
    assert ks <= 1.0 / table.size + 1e-12
    with pytest.raises(ValueError, match="power of two"):
        noise.normal_table(1000)


def test_draws_are_standard_normal_and_uncorrelated():
    """200 000 draws: mean ~ 0, SD ~ 1, normal by KS, and no correlation between fields or successive counters."""
    table = noise.normal_table()
    draws = _draws(table, np.uint64(12345), 50_000)
    x = draws.ravel()
    assert abs(x.mean()) < 0.01
    assert x.std() == pytest.approx(1.0, abs=0.01)
    assert scipy.stats.kstest(x, "norm").pvalue > 1e-3
    corr = np.corrcoef(draws.T)
    assert np.max(np.abs(corr - np.eye(4))) < 0.02
    lag1 = np.corrcoef(draws[:-1, 0], draws[1:, 0])[0, 1]
    assert abs(lag1) < 0.02


def test_draws_depend_on_key_and_counter_only():
    """The same (key, counter) gives the same draws in any order; another key gives other draws."""
    table = noise.normal_table()
    forward = _draws(table, np.uint64(99), 100)
    assert noise.normal_quad(table, np.uint64(99), 57) == tuple(forward[57])
    other = _draws(table, np.uint64(100), 100)
    assert np.mean(forward == other) < 0.01
