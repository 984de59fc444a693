"""The reference of one joint at one sample: eq. (5) of Jezernik 2004 with the stride's update blended in.

    q_r(t) = a phi_gen(u) + d,   u = t / (c T) the leg's phase

A stride's update of a and d is blended in over its first ``blend_n`` samples by a smoothstep in time,
a(t) = a_old + (a_new - a_old) s(t) (d likewise), so an update never steps the reference angle; the
velocity and acceleration carry the blend's derivatives. c is the stride's own (it sets the phase rate).
The reference's period is a whole number n of samples, n = round(c T / dt), so that every heel strike
falls on a sample: the phase is u = k / n from the right heel strike, the left leg's half a stride on.
"""

from __future__ import annotations

import numba

from cogait.adaptation.jezernik2004.parameterisation import A_INDEX, C_INDEX, D_INDEX
from cogait.gait.phase_table import D2F_COLUMN, DF_COLUMN, F_COLUMN, interpolate, lerp


def stride_samples(params, nominal_period_s: float, dt_s: float) -> int:
    """The samples n of a stride under the eq.-(5) set ``params``: its period c T [s] in whole control periods."""
    return round(float(params[C_INDEX[0]]) * nominal_period_s / dt_s)


@numba.njit(cache=True, nogil=True, inline="always")
def leg_phase(k, n, leg):
    """The phase [cycles] of ``leg`` (0 right, 1 left) at sample k of a stride of n samples."""
    u = k / n + 0.5 * leg
    return u - 1.0 if u >= 1.0 else u


@numba.njit(cache=True, nogil=True, inline="always")
def heel_strike(k, n):
    """Whether sample k of a stride of n samples is the next right heel strike: the right leg's phase k / n,
    unwrapped, has reached a whole cycle."""
    return k / n >= 1.0


@numba.njit(cache=True, nogil=True, inline="always")
def blend_weights(k, blend_n, dt):
    """The smoothstep s and its time derivatives [1/s, 1/s^2] at sample k of a blend over ``blend_n`` samples;
    exactly (1, 0, 0) from sample ``blend_n`` on."""
    x = 1.0 if k >= blend_n else k / blend_n
    inv_blend = 1.0 / (blend_n * dt)
    ddblend = (6.0 - 12.0 * x) * inv_blend * inv_blend if x < 1.0 else 0.0
    return x * x * (3.0 - 2.0 * x), 6.0 * x * (1.0 - x) * inv_blend, ddblend


@numba.njit(cache=True, nogil=True, inline="always")
def joint_reference(u, rate, blend, old, new, table, joint):
    """(q_r [rad], q_r_dot [rad/s], q_r_ddot [rad/s^2]) of ``joint`` at phase u for a phase rate ``rate`` = du/dt
    [1/s], the :func:`blend_weights` ``blend`` and the parameter sets ``old`` and ``new`` (packed eq.-5 sets)."""
    s, ds, dds = blend
    i, w = interpolate(table, u)
    f = lerp(table, i, w, F_COLUMN[joint])
    df = lerp(table, i, w, DF_COLUMN[joint])
    d2f = lerp(table, i, w, D2F_COLUMN[joint])
    da = new[A_INDEX[joint]] - old[A_INDEX[joint]]
    dd = new[D_INDEX[joint]] - old[D_INDEX[joint]]
    a = old[A_INDEX[joint]] + da * s
    shift = da * f + dd  # d/ds of the blended reference
    q = a * f + old[D_INDEX[joint]] + dd * s
    qd = a * df * rate + shift * ds
    qdd = a * d2f * rate * rate + 2.0 * da * ds * df * rate + shift * dds
    return q, qd, qdd
