"""Fast, reproducible Gaussian sensor noise for 1-kHz kernels.

Drawing numba's ``np.random.standard_normal`` costs about 60 ns here, more than the rest of a leg's
1-kHz step. Instead a trial draws a table of standard-normal samples once from a seeded numpy
Generator, and the kernel picks entries with an explicit-state xorshift64* index generator (about
2 ns a draw). The marginal distribution is exactly that of the table; the state is an explicit
uint64 array passed in and updated, so results depend only on the trial's seed.
"""

from __future__ import annotations

import numba
import numpy as np

TABLE_SIZE = 1 << 14


def normal_table(rng: np.random.Generator, size: int = TABLE_SIZE) -> np.ndarray:
    """A table of standard-normal samples (size must be a power of two)."""
    if size & (size - 1):
        raise ValueError(f"size: got {size}; allowed: a power of two")
    return rng.standard_normal(size)


def initial_state(rng: np.random.Generator) -> np.ndarray:
    """A nonzero xorshift64* state drawn from ``rng``, shape (1,) uint64."""
    return np.array([rng.integers(1, 2**63 - 1)], dtype=np.uint64)


@numba.njit(cache=True, nogil=True, inline="always")
def standard_normal(table, state):
    """One N(0, 1) draw: advances the xorshift64* ``state`` in place and returns a table entry."""
    x = state[0]
    x ^= x >> np.uint64(12)
    x ^= x << np.uint64(25)
    x ^= x >> np.uint64(27)
    state[0] = x
    index = (x * np.uint64(2685821657736338717)) >> np.uint64(40)
    return table[index & np.uint64(table.shape[0] - 1)]
