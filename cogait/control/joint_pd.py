"""PD position control of a current-driven joint, Jezernik 2004, eq. (2):

    tau_DC = k_m i_DC,   i_DC = K_P (q_r - q) + K_D (q_r_dot - q_dot)

The gains map the position error straight to the drive's command (for the Lokomat: ampere per radian
and per rad/s, the DC motor's current).
"""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True, inline="always")
def pd_command(q_ref, qd_ref, q, qd, kp, kd):
    """The command of eq. (2) (for gains in A/rad and A s/rad: the motor current [A])."""
    return kp * (q_ref - q) + kd * (qd_ref - qd)
