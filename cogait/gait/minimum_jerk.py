"""A point-to-point move of least jerk: how a device takes the legs from where they stand to a walk's first posture.

Flash & Hogan (1985): among all moves from rest at q0 to rest at q1 in time T, the one minimising the integral of
the squared jerk is

    q(t) = q0 + (q1 - q0) s(tau),   s = 10 tau^3 - 15 tau^4 + 6 tau^5,   tau = t / T in [0, 1],

with zero velocity and acceleration at both ends and its peak velocity, 15/8 (q1 - q0) / T, at mid-move.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: the peak velocity of a unit move in unit time (ds/dtau at tau = 1/2)
PEAK_VELOCITY_FACTOR = 15.0 / 8.0


@dataclass(frozen=True)
class MinimumJerkMove:
    """The move from ``start`` to ``end`` (same shape, any unit) over ``duration_s`` [s]."""

    start: np.ndarray
    end: np.ndarray
    duration_s: float

    @classmethod
    def within(cls, start: np.ndarray, end: np.ndarray, peak_velocity: float, least_s: float) -> MinimumJerkMove:
        """The move whose fastest element peaks at ``peak_velocity`` [unit/s], but taking at least ``least_s``."""
        start, end = np.array(start, dtype=np.float64), np.array(end, dtype=np.float64)
        distance = float(np.max(np.abs(end - start))) if start.size else 0.0
        return cls(start, end, max(least_s, PEAK_VELOCITY_FACTOR * distance / peak_velocity))

    def at(self, t_s: float) -> tuple[np.ndarray, np.ndarray]:
        """(position, velocity [unit/s]) at ``t_s`` [s] after the start; at rest on ``start`` before it and on
        ``end`` after the move."""
        tau = min(max(t_s / self.duration_s, 0.0), 1.0)
        s = tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
        ds = 30.0 * tau**2 * (1.0 - tau) ** 2  # ds/dtau
        span = self.end - self.start
        return self.start + span * s, span * (ds / self.duration_s)
