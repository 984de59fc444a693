"""The drive of :mod:`cogait.models.drive` in the forms the fused kernel's serial chain needs.

The fused kernel carries each linkage angle's sine and cosine along instead of calling sin and cos, and
orders every sum so that its late terms come last; these are the drive's functions from those pairs,
each equal to the plain form in :mod:`cogait.models.drive` (tests/test_fast_drive.py checks them).
"""

from __future__ import annotations

import math

import numba

from cogait.models.drive import (
    A2_B2,
    AB,
    COS_PSI0,
    GAIN_SCALE,
    I_MAX,
    INV_KM,
    INV_OMEGA_S,
    KM,
    ROTOR,
    SIN_PSI0,
    TAU_C,
    VISC,
)


@numba.njit(cache=True, nogil=True, inline="always")
def scaled_smooth_sign(y, gain):
    """gain * smooth_sign of a speed already divided by its width (y = x / width).

    The gain joins the cubic's first factor, (gain y / 2) (3 - y^2), so it costs no step after it."""
    y = min(max(y, -1.0), 1.0)
    return (0.5 * gain * y) * (3.0 - y * y)


@numba.njit(cache=True, nogil=True, inline="always")
def linkage_angle_trig(cos_q, sin_q, p):
    """(cos psi, sin psi) of the linkage angle psi = psi0 + q, by angle addition."""
    c0 = p[COS_PSI0]
    s0 = p[SIN_PSI0]
    return c0 * cos_q - s0 * sin_q, s0 * cos_q + c0 * sin_q


@numba.njit(cache=True, nogil=True, inline="always")
def transmission_terms_psi(cos_psi, sin_psi, p):
    """(K_T, K_T^2, K_T dK_T/dq [1/rad], L^2 [m^2]) from the linkage angle's cosine and sine.

    K_T itself needs the root of the screw length L^2, but K_T^2 (the rotor's reflected inertia, the viscous
    friction) and K_T K_T' (the rotor's velocity torque) do not, so they need not wait for it."""
    length_sq = p[A2_B2] - 2.0 * p[AB] * cos_psi
    inv_length_sq = 1.0 / length_sq
    gain_sin = p[GAIN_SCALE] * sin_psi
    k_t = (gain_sin * inv_length_sq) * math.sqrt(length_sq)
    k_t_sq = gain_sin * gain_sin * inv_length_sq
    k_t_slope = gain_sin * p[GAIN_SCALE] * (cos_psi - p[AB] * sin_psi * sin_psi * inv_length_sq) * inv_length_sq
    return k_t, k_t_sq, k_t_slope, length_sq


@numba.njit(cache=True, nogil=True, inline="always")
def drive_torque_split_sq(current_a, k_t, k_t_sq, qd, p):
    """The drive torque of :func:`cogait.models.drive.drive_torque` in two parts, (motor minus viscous friction,
    Coulomb friction) [N m], with K_T^2 given: the Coulomb part waits for K_T and the smoothed sign, so the
    serial chain subtracts it after all the rest."""
    i = min(max(current_a, -p[I_MAX]), p[I_MAX])
    smooth = p[KM] * i * k_t - p[VISC] * qd * k_t_sq
    # omega_m / omega_s as K_T (q_dot / omega_s): one product after K_T
    return smooth, scaled_smooth_sign(k_t * (qd * p[INV_OMEGA_S]), k_t * p[TAU_C])


@numba.njit(cache=True, nogil=True, inline="always")
def current_terms_psi(cos_psi, sin_psi, qdd, qd, p):
    """What the actuator map of :func:`cogait.devices.lokomat.actuator.torque_to_current` needs at linkage angle
    psi: (1 / (K_T k_m) [A / N m], the rotor's own current J_m (K_T q_ddot + dK_T/dq q_dot^2) / k_m [A]).

    Both need one root, of L^2, and one reciprocal, of L^2 c sin psi, side by side, where K_T's own reciprocal
    would wait for K_T."""
    length_sq = p[A2_B2] - 2.0 * p[AB] * cos_psi
    gain_sin = p[GAIN_SCALE] * sin_psi
    inv_both = 1.0 / (length_sq * gain_sin)
    inv_length_sq = gain_sin * inv_both
    root = math.sqrt(length_sq)
    k_t_sq = gain_sin * gain_sin * inv_length_sq
    # a b sin^2 psi / L^2 = (a b / c^2) K_T^2; the constants' products are loop-invariant
    slope_term = cos_psi - (p[AB] / (p[GAIN_SCALE] * p[GAIN_SCALE])) * k_t_sq
    rotor = ((p[ROTOR] * p[GAIN_SCALE] * p[INV_KM]) * (root * inv_length_sq)) * (sin_psi * qdd + slope_term * (qd * qd))
    return root * (length_sq * inv_both) * p[INV_KM], rotor
