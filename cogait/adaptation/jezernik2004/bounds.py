"""The therapist's range: hard per-parameter bounds that adapted trajectory parameters never leave, and
the range of motion that the reference's joint angles never leave."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from cogait.adaptation.jezernik2004.parameterisation import A_LIMITS, C_LIMITS, D_LIMITS_DEG
from cogait.errors import ConfigError
from cogait.units import RAD_PER_DEG

ANGLE_LIMITS_DEG = (-60.0, 150.0)  # what any joint-angle range may span [deg]


@dataclass(frozen=True)
class ParameterBounds:
    """Allowed ranges of a (dimensionless), c (dimensionless) and d [deg] for hip and knee, and the range of
    motion [deg] of each joint's reference angle.

    The parameter boxes alone would let a, d combine into a knee reference of -19 deg (hyperextension)
    or a hip one of -23 deg; the ranges of motion hold the reference's extremes a min(phi_gen) + d and
    a max(phi_gen) + d inside them (:func:`cogait.adaptation.jezernik2004.coupling.couple_packed`). A law refuses ranges
    that exclude the nominal reference or leave no room for the boxes
    (:func:`cogait.adaptation.jezernik2004.coupling.check_range_of_motion`), so neither limit is ever left. The defaults
    admit every desired gait of the seed's protocol (hip -11.7 .. 26.9 deg, knee -7.6 .. 79.7 deg).
    """

    hip_a: tuple[float, float] = (0.7, 1.3)
    hip_c: tuple[float, float] = (0.8, 1.25)
    hip_d_deg: tuple[float, float] = (-15.0, 15.0)
    knee_a: tuple[float, float] = (0.7, 1.3)
    knee_c: tuple[float, float] = (0.8, 1.25)
    knee_d_deg: tuple[float, float] = (-15.0, 15.0)
    hip_range_deg: tuple[float, float] = (-20.0, 45.0)
    knee_range_deg: tuple[float, float] = (-10.0, 90.0)

    def __post_init__(self):
        limits = {"a": A_LIMITS, "c": C_LIMITS, "d_deg": D_LIMITS_DEG}
        for joint in ("hip", "knee"):
            for kind, (lo_lim, hi_lim) in limits.items():
                name = f"{joint}_{kind}"
                lo, hi = getattr(self, name)
                if not (lo_lim <= lo <= hi <= hi_lim):
                    raise ConfigError(name, (lo, hi),
                                      f"low <= high within [{lo_lim:g}, {hi_lim:g}]")
        for name in ("hip_range_deg", "knee_range_deg"):
            lo, hi = getattr(self, name)
            if not (ANGLE_LIMITS_DEG[0] <= lo < hi <= ANGLE_LIMITS_DEG[1]):
                raise ConfigError(name, (lo, hi), f"low < high within [{ANGLE_LIMITS_DEG[0]:g}, "
                                                  f"{ANGLE_LIMITS_DEG[1]:g}]", "deg")
        if max(self.hip_c[0], self.knee_c[0]) > min(self.hip_c[1], self.knee_c[1]):
            raise ConfigError("knee_c", self.knee_c,
                              f"a range that overlaps hip_c {self.hip_c} (hip and knee share one period)")

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) as read-only (6,) arrays in PARAM_NAMES order, d in radians."""
        return self._arrays

    def range_of_motion_rad(self) -> tuple[float, float, float, float]:
        """(hip low, hip high, knee low, knee high) of the reference angles [rad]."""
        return tuple(x * RAD_PER_DEG for x in (*self.hip_range_deg, *self.knee_range_deg))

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
