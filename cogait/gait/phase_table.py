"""A fine phase table of the nominal gait for the 1-kHz kernel and the per-stride fits.

Evaluating the 8-harmonic series of phi_gen (and its derivatives) at every sample was most of the
kernel's time, and most of each fit's (a sine-cosine pair and an eight-step recurrence, about 80 ns).
The table holds the analytic phi and its first three phase derivatives for hip and knee at
``TABLE_SIZE`` equally spaced phases; users interpolate linearly. With 8192 nodes the interpolation
error is below 1e-5 of each quantity's range (checked by a test), far under the sensors' noise, and
the table (520 kB) stays in cache.
"""

from __future__ import annotations

from functools import lru_cache

import numba
import numpy as np

from cogait.gait.nominal import TWO_PI, NominalGait, fourier_pair, fourier_series
from cogait.layout import Layout

TABLE_SIZE = 8192
#: a table row: phi_gen and its phase derivatives [rad per cycle^n] for hip, then knee, then both third derivatives
PHASE_TABLE = Layout("phase_table", [("hip_f", "rad"), ("hip_df", "rad"), ("hip_d2f", "rad"),
                                     ("knee_f", "rad"), ("knee_df", "rad"), ("knee_d2f", "rad"),
                                     ("hip_d3f", "rad"), ("knee_d3f", "rad")])
N_COLUMNS = PHASE_TABLE.size
#: per joint (hip, knee): the columns of phi_gen, dphi/du, d2phi/du2 and d3phi/du3
F_COLUMN = (PHASE_TABLE.ix.hip_f, PHASE_TABLE.ix.knee_f)
DF_COLUMN = (PHASE_TABLE.ix.hip_df, PHASE_TABLE.ix.knee_df)
D2F_COLUMN = (PHASE_TABLE.ix.hip_d2f, PHASE_TABLE.ix.knee_d2f)
D3F_COLUMN = (PHASE_TABLE.ix.hip_d3f, PHASE_TABLE.ix.knee_d3f)


@numba.njit(cache=True, nogil=True)
def fill_phase_table(coeffs, table):
    """Fill ``table`` (TABLE_SIZE + 1, N_COLUMNS); the last row repeats the first (periodic)."""
    size = table.shape[0] - 1
    for i in range(size + 1):
        u = i / size
        fh, dfh, d2fh, fk, dfk, d2fk = fourier_pair(np.cos(TWO_PI * u), np.sin(TWO_PI * u), coeffs[0],
                                                     coeffs[1])
        table[i, F_COLUMN[0]] = fh
        table[i, DF_COLUMN[0]] = dfh
        table[i, D2F_COLUMN[0]] = d2fh
        table[i, F_COLUMN[1]] = fk
        table[i, DF_COLUMN[1]] = dfk
        table[i, D2F_COLUMN[1]] = d2fk
        table[i, D3F_COLUMN[0]] = fourier_series(u, coeffs[0])[3]
        table[i, D3F_COLUMN[1]] = fourier_series(u, coeffs[1])[3]


def phase_table(coeffs: np.ndarray, size: int = TABLE_SIZE) -> np.ndarray:
    """The table for a gait's Fourier coefficients (2, 2, K+1)."""
    table = np.empty((size + 1, N_COLUMNS))
    fill_phase_table(coeffs, table)
    return table


def phase_table_of(gait: NominalGait) -> np.ndarray:
    """The (read-only) phase table of a gait's coefficients, built once per distinct gait."""
    c = np.ascontiguousarray(gait.pack(), dtype=np.float64)
    return _cached_table(c.tobytes(), c.shape)


@lru_cache(maxsize=8)
def _cached_table(coefficient_bytes: bytes, shape: tuple[int, ...]) -> np.ndarray:
    table = phase_table(np.frombuffer(coefficient_bytes, dtype=np.float64).reshape(shape))
    table.flags.writeable = False
    return table


@numba.njit(cache=True, nogil=True, inline="always")
def interpolate(table, u):
    """Row index and weight of phase u in [0, 1): values are (1 - w) table[i] + w table[i + 1]."""
    x = u * (table.shape[0] - 1)
    i = min(max(int(x), 0), table.shape[0] - 2)  # a NaN phase reads row 0 and returns a NaN weight
    return i, x - i


@numba.njit(cache=True, nogil=True, inline="always")
def lerp(table, i, w, column):
    """``column`` of the table between rows i and i + 1 at weight w (:func:`interpolate`)."""
    return table[i, column] + w * (table[i + 1, column] - table[i, column])
