"""The Cartesian impedance's gains, scheduled by gait phase (seed 002, eqs. 11, 13, 19; Table 2).

Eq. (11) multiplies (x0_ddot + B_x e_dot + K_x e) by M_x, so B_x and K_x are *accelerations* per unit error
[1/s, 1/s^2], whatever Table 2's units say (N s/m, N/m; SEED-NOTES 002), and the closed loop is eq. (13),
e_ddot + B e_dot + K e = 0, the same on both axes (Table 2 gives one value for both). Eq. (19) orders them
heel-strike > stance > toe-off, for B and for K.

Two sets:

- ``paper``: Table 2 as printed. Its stance poles are -1.75 +- 1.20j rad/s: a 2 % settling time of 4 / 1.75 =
  2.3 s against a 0.8 s stance, so an error never recovers within a stance.
- ``tuned``: the same set scaled in time by :data:`TIME_SCALE`: B -> alpha B and K -> alpha^2 K. That keeps each
  phase's damping ratio (heel 0.92, stance 0.82, toe 0.63) and the order of eq. (19), and moves every pole out by
  alpha. alpha = 12 puts the stance's poles at -21 +- 14j rad/s: an error decays as exp(-21 t), a 10 mm one to 2 mm
  in 77 ms, inside the issue's 0.1 s recovery; the stance's natural frequency (4.1 Hz) stays far below the 1 kHz
  loop's, and a stiffer set threw a heel that landed 10 mm below its point off the belt (the leg is light, the
  treadmill can only push).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from cogait.errors import ConfigError, check_positive

#: the tuned set's time scale over Table 2's (see the module docstring)
TIME_SCALE = 12.0
#: the phases whose impedance eq. (19) sets, in its order
PHASES = ("heel_strike", "stance", "toe_off")


@dataclass(frozen=True)
class ImpedanceGains:
    """B_x [1/s] and K_x [1/s^2] of each phase (the same on both axes, as Table 2's)."""

    heel_strike_b_per_s: float = 4.50
    stance_b_per_s: float = 3.50
    toe_off_b_per_s: float = 2.00
    heel_strike_k_per_s2: float = 6.00
    stance_k_per_s2: float = 4.50
    toe_off_k_per_s2: float = 2.50

    def __post_init__(self):
        for phase in PHASES:
            check_positive(f"{phase}_b_per_s", getattr(self, f"{phase}_b_per_s"), "1/s")
            check_positive(f"{phase}_k_per_s2", getattr(self, f"{phase}_k_per_s2"), "1/s^2")
        for kind, unit in (("b_per_s", "1/s"), ("k_per_s2", "1/s^2")):
            values = [getattr(self, f"{phase}_{kind}") for phase in PHASES]
            if not values[0] > values[1] > values[2]:
                raise ConfigError(f"gains {kind}", values, f"heel_strike > stance > toe_off (eq. 19) [{unit}]")

    def of(self, phase: str) -> tuple[float, float]:
        """(B [1/s], K [1/s^2]) of ``phase``."""
        if phase not in PHASES:
            raise ConfigError("phase", phase, f"one of {', '.join(PHASES)}")
        return getattr(self, f"{phase}_b_per_s"), getattr(self, f"{phase}_k_per_s2")

    def scaled(self, alpha: float) -> ImpedanceGains:
        """The set scaled in time by ``alpha``: B -> alpha B, K -> alpha^2 K (same damping, poles x alpha)."""
        check_positive("alpha", alpha, "1")
        return replace(self, **{f"{p}_b_per_s": alpha * self.of(p)[0] for p in PHASES},
                       **{f"{p}_k_per_s2": alpha ** 2 * self.of(p)[1] for p in PHASES})

    def poles(self, phase: str) -> tuple[complex, complex]:
        """The roots of s^2 + B s + K (eq. 13) of ``phase`` [rad/s]."""
        b, k = self.of(phase)
        root = complex(b * b - 4.0 * k) ** 0.5
        return (-b + root) / 2.0, (-b - root) / 2.0

    def damping_ratio(self, phase: str) -> float:
        """B / (2 sqrt K) of ``phase``."""
        b, k = self.of(phase)
        return b / (2.0 * math.sqrt(k))


#: the gain sets ``--gains`` names
GAIN_SETS = {"paper": ImpedanceGains(), "tuned": ImpedanceGains().scaled(TIME_SCALE)}
