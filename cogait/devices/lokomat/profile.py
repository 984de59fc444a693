"""What a stride of n samples holds before the plant moves, per leg and sample.

The nominal gait phi_gen and its phase derivatives at the leg's phase u (eq. 5 scales and shifts them
with the stride's parameters), the patient's desired motion (re-synchronised at heel strike), the
treadmill's ankle force and the phase bin. All of it depends on n and the trial's fixed inputs only,
and a trial visits few stride lengths (five or so of 100 strides), so :class:`StrideProfiles` fills
each once; the 1-kHz
kernel then reads rows in order instead of interpolating the fine phase table three times per sample.
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.gait.phase_table import interpolate
from cogait.patient.treadmill import ground_force
from cogait.patient.virtual_patient import PREFERRED_STRIDE, desired_motion

F_H, DF_H, D2F_H, F_K, DF_K, D2F_K, DES_H, DES_K, DESD_H, DESD_K, FORCE_X, FORCE_Z, BIN = range(13)
N_COLUMNS = 13


@numba.njit(cache=True, nogil=True)
def fill_stride_profile(dt, table, patient, treadmill, n_bins, out):
    """Fill ``out`` (2, n, N_COLUMNS) for a stride of n samples of ``dt`` [s]; the right leg's phase is
    u = k / n, the left leg's u + 1/2 (mod 1)."""
    n = out.shape[1]
    rate = 1.0 / (n * dt)  # du/dt [1/s]
    ratio = n * dt / patient[PREFERRED_STRIDE]  # robot stride / patient's preferred stride duration
    half = n // 2
    for leg in range(2):
        if leg == 1 and 2 * half == n:  # the left leg's phase u + 1/2 is the right leg's row k + n/2
            for k in range(n):
                out[1, k] = out[0, (k + half) % n]
            return
        for k in range(n):
            u = k / n + 0.5 * leg
            if u >= 1.0:
                u -= 1.0
            i, w = interpolate(table, u)
            row = out[leg, k]
            for c in range(6):
                row[F_H + c] = table[i, c] + w * (table[i + 1, c] - table[i, c])
            row[DES_H], row[DES_K], row[DESD_H], row[DESD_K] = desired_motion(u, rate, ratio, table, patient)
            row[FORCE_X], row[FORCE_Z] = ground_force(u, treadmill)
            # floor(u n_bins) in integers: exactly n / n_bins samples per bin when n_bins divides n
            row[BIN] = ((2 * k + leg * n) * n_bins // (2 * n)) % n_bins


class StrideProfiles:
    """The profile of each stride length a trial visits, filled on first use."""

    def __init__(self, dt: float, table: np.ndarray, patient: np.ndarray, treadmill: np.ndarray, n_bins: int):
        self._args = (dt, table, patient, treadmill, n_bins)
        self._profiles: dict[int, np.ndarray] = {}

    def __call__(self, n: int) -> np.ndarray:
        """The (2, n, N_COLUMNS) profile of a stride of n samples."""
        profile = self._profiles.get(n)
        if profile is None:
            profile = np.empty((2, n, N_COLUMNS))
            fill_stride_profile(*self._args, profile)
            self._profiles[n] = profile
        return profile
