"""Fast, reproducible Gaussian sensor noise for 1-kHz kernels.

Drawing numba's ``np.random.standard_normal`` costs about 60 ns here, more than the rest of a leg's
1-kHz step. Instead the kernel picks entries of a table of standard-normal quantiles by a counter-based
generator: the four draws of one leg at one sample are four fields of a 64-bit hash (splitmix64's
finaliser) of the trial's key and the sample's counter. No state is carried from draw to draw, so the
draws of different samples are independent computations (the CPU overlaps them with the plant's
serial chain), and a trial's noise depends only on its key and the global sample index, not on how the
trial is cut into strides. The table is small enough (32 kB) to stay in the L1 cache, off the sensor
path's latency.
"""

from __future__ import annotations

from functools import lru_cache

import numba
import numpy as np
import scipy.special

INDEX_BITS = 12
TABLE_SIZE = 1 << INDEX_BITS
GOLDEN_GAMMA = np.uint64(0x9E3779B97F4A7C15)  # splitmix64's counter increment: 2^64 / golden ratio
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@lru_cache(maxsize=4)
def normal_table(size: int = TABLE_SIZE) -> np.ndarray:
    """The standard-normal quantiles at probabilities (i + 1/2) / size, i = 0 .. size - 1 (read-only,
    computed once per size).

    A draw is an entry picked uniformly, so its distribution is N(0, 1) discretised to ``size``
    equally likely levels: symmetric, unbiased, tails to +-3.5 sigma at the default size.
    """
    if size & (size - 1) or not 1 < size <= 1 << 16:
        raise ValueError(f"size: got {size}; allowed: a power of two from 2 to 65536 (four draws share a 64-bit hash)")
    table = scipy.special.ndtri((np.arange(size) + 0.5) / size)
    table.setflags(write=False)
    return table


def trial_key(rng: np.random.Generator) -> np.ndarray:
    """The trial's noise key drawn from ``rng``, shape (1,) uint64."""
    return np.array([rng.integers(0, 2**63 - 1)], dtype=np.uint64)


@numba.njit(cache=True, nogil=True, inline="always")
def mix64(x):
    """splitmix64's finaliser: a bijective hash of a uint64 in which every input bit reaches every output bit."""
    x = (x ^ (x >> np.uint64(30))) * _MIX1
    x = (x ^ (x >> np.uint64(27))) * _MIX2
    return x ^ (x >> np.uint64(31))


@numba.njit(cache=True, nogil=True, inline="always")
def normal_quad(table, key, counter):
    """Four N(0, 1) draws for ``counter`` (a non-negative int) under ``key`` (uint64)."""
    x = mix64(key + np.uint64(counter) * GOLDEN_GAMMA)
    mask = np.uint64(table.shape[0] - 1)
    return (table[x & mask], table[(x >> np.uint64(16)) & mask], table[(x >> np.uint64(32)) & mask],
            table[(x >> np.uint64(48)) & mask])
