"""The velocity a controller sees: a first-order low-pass of the measured angle's finite difference."""

from __future__ import annotations

import math

import numba


def filter_pole(cutoff_hz: float, dt_s: float) -> float:
    """The discrete pole alpha = exp(-2 pi f_c dt) of a first-order low-pass at ``cutoff_hz`` sampled every ``dt_s``."""
    return math.exp(-2.0 * math.pi * cutoff_hz * dt_s)


@numba.njit(cache=True, nogil=True, inline="always")
def filtered_velocity(q, q_previous, v_previous, alpha, dt):
    """v_k = alpha v_{k-1} + (1 - alpha) (q_k - q_{k-1}) / dt [rad/s]."""
    return alpha * v_previous + (1.0 - alpha) * (q - q_previous) / dt
