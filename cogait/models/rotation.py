"""Sine and cosine of an angle that moved a little, without calling sin and cos.

The 1-kHz loop needs sin and cos of every joint angle each step, and the angle moves by
delta = h * q_dot (a few milliradians); the controller needs them at the measured angle (the noise
away) and along the reference. Rotating a known pair by delta with the Taylor series of
sin/cos(delta) to order 8 costs a dozen multiplications instead of two transcendental calls; its
truncation error is below delta^9 / 9! (1e-11 at the 0.25-rad limit, 1e-24 for a 1-kHz step). The
kernel re-anchors the pairs exactly at every stride start.
"""

from __future__ import annotations

import numba

SMALL_ANGLE_RAD = 0.25


@numba.njit(cache=True, nogil=True, inline="always")
def rotate_small(sin_a, cos_a, delta):
    """(sin(a + delta), cos(a + delta)) from sin a, cos a, for |delta| <= SMALL_ANGLE_RAD (a 1-kHz step,
    a sensor's noise, the reference's step).

    Branch-free, so the 1-kHz loop stays one straight block in which the compiler can interleave both
    legs; a step beyond the limit (250 rad/s at 1 kHz) only happens in a simulation that has diverged.
    """
    sd, cd = _small_sin_cos(delta)
    return sin_a * cd + cos_a * sd, cos_a * cd - sin_a * sd


@numba.njit(cache=True, nogil=True, inline="always")
def _small_sin_cos(delta):
    """(sin delta, cos delta) by their Taylor series to order 8."""
    # Estrin's scheme: the series split in d2 and d4 halves evaluated side by side, because the
    # rotation sits on the plant's serial chain and Horner's rule would chain five multiply-adds
    d2 = delta * delta
    d4 = d2 * d2
    sd = delta * ((1.0 - d2 * (1.0 / 6.0)) + d4 * ((1.0 / 120.0) - d2 * (1.0 / 5040.0)))
    cd = (1.0 - d2 * 0.5) + d4 * (((1.0 / 24.0) - d2 * (1.0 / 720.0)) + d4 * (1.0 / 40320.0))
    return sd, cd


@numba.njit(cache=True, nogil=True, inline="always")
def rotate_small_both(sin_a, cos_a, sin_b, cos_b, delta):
    """:func:`rotate_small` of two angles a and b moved by the same delta (the series is summed once)."""
    sd, cd = _small_sin_cos(delta)
    return sin_a * cd + cos_a * sd, cos_a * cd - sin_a * sd, sin_b * cd + cos_b * sd, cos_b * cd - sin_b * sd
