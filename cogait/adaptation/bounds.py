"""The therapist's range: hard per-parameter bounds that adapted trajectory parameters never leave."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cogait.errors import ConfigError
from cogait.gait.parameterisation import A_LIMITS, C_LIMITS, D_LIMITS_DEG
from cogait.units import RAD_PER_DEG


@dataclass(frozen=True)
class ParameterBounds:
    """Allowed ranges of a (dimensionless), c (dimensionless) and d [deg] for hip and knee."""

    hip_a: tuple[float, float] = (0.7, 1.3)
    hip_c: tuple[float, float] = (0.8, 1.25)
    hip_d_deg: tuple[float, float] = (-15.0, 15.0)
    knee_a: tuple[float, float] = (0.7, 1.3)
    knee_c: tuple[float, float] = (0.8, 1.25)
    knee_d_deg: tuple[float, float] = (-15.0, 15.0)

    def __post_init__(self):
        limits = {"a": A_LIMITS, "c": C_LIMITS, "d_deg": D_LIMITS_DEG}
        for joint in ("hip", "knee"):
            for kind, (lo_lim, hi_lim) in limits.items():
                name = f"{joint}_{kind}"
                lo, hi = getattr(self, name)
                if not (lo_lim <= lo <= hi <= hi_lim):
                    raise ConfigError(name, (lo, hi),
                                      f"low <= high within [{lo_lim:g}, {hi_lim:g}]")
        if max(self.hip_c[0], self.knee_c[0]) > min(self.hip_c[1], self.knee_c[1]):
            raise ConfigError("knee_c", self.knee_c,
                              f"a range that overlaps hip_c {self.hip_c} (hip and knee share one period)")

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) as read-only (6,) arrays in PARAM_NAMES order, d in radians."""
        return self._arrays

    def shared_period_range(self) -> tuple[float, float]:
        """The c both joints may take: the intersection of hip_c and knee_c."""
        return max(self.hip_c[0], self.knee_c[0]), min(self.hip_c[1], self.knee_c[1])

    @cached_property
    def _arrays(self) -> tuple[np.ndarray, np.ndarray]:
        rows = [self.hip_a, self.hip_c, self.hip_d_deg, self.knee_a, self.knee_c, self.knee_d_deg]
        lower = np.array([r[0] for r in rows], dtype=np.float64)
        upper = np.array([r[1] for r in rows], dtype=np.float64)
        lower[[2, 5]] *= RAD_PER_DEG
        upper[[2, 5]] *= RAD_PER_DEG
        lower.setflags(write=False)
        upper.setflags(write=False)
        return lower, upper
