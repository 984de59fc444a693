"""PD position control of a current-driven joint, Jezernik 2004, eq. (2):

    tau_DC = k_m i_DC,   i_DC = K_P (q_r - q) + K_D (q_r_dot - q_dot)

Gains are in ampere per radian (and per rad/s): the current command of the DC motor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import check_nonnegative


@dataclass(frozen=True)
class PositionGains:
    """K_P [A/rad] and K_D [A s/rad] for hip and knee.

    Through K_T k_m (about 18 and 13 N m/A) the defaults are a joint stiffness of about 4500 (hip) and
    2400 N m/rad (knee) with damping ratios of about 0.35 and 0.5 on the leg plus the drives' reflected
    rotor inertia: the stiff position control of a Lokomat-class orthosis.
    """

    hip_kp_a_per_rad: float = 250.0
    hip_kd_a_s_per_rad: float = 5.8
    knee_kp_a_per_rad: float = 180.0
    knee_kd_a_s_per_rad: float = 4.0

    def __post_init__(self):
        for name in ("hip_kp_a_per_rad", "knee_kp_a_per_rad"):
            check_nonnegative(name, getattr(self, name), "A/rad")
        for name in ("hip_kd_a_s_per_rad", "knee_kd_a_s_per_rad"):
            check_nonnegative(name, getattr(self, name), "A s/rad")

    def pack(self) -> np.ndarray:
        """[kp_hip, kp_knee, kd_hip, kd_knee]."""
        return np.array([self.hip_kp_a_per_rad, self.knee_kp_a_per_rad,
                         self.hip_kd_a_s_per_rad, self.knee_kd_a_s_per_rad])


@numba.njit(cache=True, nogil=True, inline="always")
def pd_current(q_ref, qd_ref, q, qd, kp, kd):
    """Motor current command of eq. (2) [A]."""
    return kp * (q_ref - q) + kd * (qd_ref - qd)
