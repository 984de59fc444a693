"""The two-link leg of :mod:`cogait.models.two_link` in the forms the fused kernel's serial chain needs.

The fused kernel computes each leg's five inertial and gravity coefficients once per stride
(:func:`leg_constants`) and carries each angle's sine and cosine along, so these take the coefficients and
the sines and cosines instead of the packed leg and the angles. Each equals its plain form in
:mod:`cogait.models.two_link` (tests/test_two_link.py checks them).
"""

from __future__ import annotations

import numba

from cogait.models.two_link import GRAV, I1, I2, L1, L2, M1, M2, R1, R2


@numba.njit(cache=True, nogil=True, inline="always")
def leg_constants(p):
    """The five coefficients M, C and G are made of, from a packed leg: (I1 + m1 r1^2 + m2 l1^2,
    B = I2 + m2 r2^2, m2 l1 r2, g (m1 r1 + m2 l1), g m2 r2). A loop over samples computes them once."""
    return (p[I1] + p[M1] * p[R1] ** 2 + p[M2] * p[L1] ** 2, p[I2] + p[M2] * p[R2] ** 2, p[M2] * p[L1] * p[R2],
            p[GRAV] * (p[M1] * p[R1] + p[M2] * p[L1]), p[GRAV] * p[M2] * p[R2])


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics_constants(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, qdd1, qdd2, lc):
    """:func:`cogait.models.two_link.inverse_dynamics` from precomputed sin q1, cos q2, sin q2 and sin(q1 - q2),
    for the :func:`leg_constants` ``lc``."""
    a, b, k, g_thigh, g_shank = lc
    h = k * cos_q2
    s = k * sin_q2
    m11 = a + b + 2.0 * h
    m12 = -(b + h)
    shank = g_shank * sin_q12
    g1 = g_thigh * sin_q1 + shank
    return (m11 * qdd1 + m12 * qdd2 + s * (qd2 * qd2 - 2.0 * qd1 * qd2) + g1,
            m12 * qdd1 + b * qdd2 + s * qd1 * qd1 - shank)


@numba.njit(cache=True, nogil=True, inline="always")
def forward_dynamics_constants(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, tau1, tau2, lc, extra1, extra2):
    """:func:`cogait.models.two_link.forward_dynamics` from precomputed sin q1, cos q2, sin q2 and sin(q1 - q2),
    for the :func:`leg_constants` ``lc``, with extra inertia ``extra1``, ``extra2`` [kg m^2] on M's diagonal."""
    n1, n2, inv_det = forward_dynamics_numerators(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, tau1, tau2, lc, extra1,
                                                  extra2)
    return n1 * inv_det, n2 * inv_det


@numba.njit(cache=True, nogil=True, inline="always")
def mass_and_bias_constants(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, lc):
    """M's entries and the bias torques C q_dot + G, (m11, m12, m22, bias1, bias2), for the
    :func:`leg_constants` ``lc``: M q_ddot + bias = tau."""
    a, b, k, g_thigh, g_shank = lc
    h = k * cos_q2
    s = k * sin_q2
    shank = g_shank * sin_q12
    return (a + b + 2.0 * h, -(b + h), b, s * (qd2 * qd2 - 2.0 * qd1 * qd2) + g_thigh * sin_q1 + shank,
            s * qd1 * qd1 - shank)


@numba.njit(cache=True, nogil=True, inline="always")
def forward_dynamics_numerators(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, tau1, tau2, lc, extra1, extra2):
    """q_ddot = (n1, n2) / det M as (n1, n2, 1 / det M): adj(M) (tau - C q_dot - G) and the reciprocal, for
    an integrator that scales 1 / det M by its step before the numerators arrive."""
    m11, m12, m22, bias1, bias2 = mass_and_bias_constants(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, lc)
    m11 = m11 + extra1
    m22 = m22 + extra2
    # the bias torques summed first: tau comes last in a time-stepping loop
    r1 = tau1 - bias1
    r2 = tau2 - bias2
    return m22 * r1 - m12 * r2, m11 * r2 - m12 * r1, 1.0 / (m11 * m22 - m12 * m12)


@numba.njit(cache=True, nogil=True, inline="always")
def ankle_jacobian_trig(cos_q1, sin_q1, cos_q12, sin_q12, p):
    """:func:`cogait.models.two_link.ankle_jacobian` from precomputed cos q1, sin q1, cos(q1 - q2) and sin(q1 - q2)."""
    c12 = p[L2] * cos_q12
    s12 = p[L2] * sin_q12
    return p[L1] * cos_q1 + c12, -c12, p[L1] * sin_q1 + s12, -s12
