"""The two-link leg of :mod:`cogait.models.two_link` from precomputed sines and cosines, for the fits.

A fit evaluates the model torque and its partials at every bin of a stride many times, and each angle's sine
and cosine serve the dynamics, the partials and the inertia (and, for a joint held at its old parameters, are
rotated by the offset's change rather than computed again). These forms take them; each equals its plain form
in :mod:`cogait.models.two_link` (tests/test_reference_torque.py checks them).
"""

from __future__ import annotations

import numba

from cogait.models.two_link import GRAV, I1, I2, L1, M1, M2, R1, R2


@numba.njit(cache=True, nogil=True, inline="always")
def mass_matrix_entries_trig(cos_q2, p):
    """:func:`cogait.models.two_link.mass_matrix_entries` from a precomputed cos q2."""
    a = p[I1] + p[M1] * p[R1] ** 2 + p[M2] * p[L1] ** 2
    b = p[I2] + p[M2] * p[R2] ** 2
    h = p[M2] * p[L1] * p[R2] * cos_q2
    return a + b + 2.0 * h, -(b + h), b


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics_trig(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, qdd1, qdd2, p):
    """:func:`cogait.models.two_link.inverse_dynamics` from precomputed sin q1, cos q2, sin q2 and sin(q1 - q2)."""
    m11, m12, m22 = mass_matrix_entries_trig(cos_q2, p)
    s = p[M2] * p[L1] * p[R2] * sin_q2
    shank = p[GRAV] * p[M2] * p[R2] * sin_q12
    g1 = p[GRAV] * (p[M1] * p[R1] + p[M2] * p[L1]) * sin_q1 + shank
    return (m11 * qdd1 + m12 * qdd2 + s * (qd2 * qd2 - 2.0 * qd1 * qd2) + g1,
            m12 * qdd1 + m22 * qdd2 + s * qd1 * qd1 - shank)


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics_partials_trig(cos_q1, cos_q2, sin_q2, cos_q12, qd1, qd2, qdd1, qdd2, p):
    """:func:`cogait.models.two_link.inverse_dynamics_partials` from precomputed cos q1, cos q2, sin q2 and
    cos(q1 - q2)."""
    g = p[GRAV]
    k = p[M2] * p[L1] * p[R2]
    h = k * cos_q2
    s = k * sin_q2
    shank = g * p[M2] * p[R2] * cos_q12
    dg1_dq1 = g * (p[M1] * p[R1] + p[M2] * p[L1]) * cos_q1 + shank
    t11 = dg1_dq1
    t12 = -2.0 * s * qdd1 + s * qdd2 + h * (qd2 * qd2 - 2.0 * qd1 * qd2) - shank
    t21 = -shank
    t22 = s * qdd1 + h * qd1 * qd1 + shank
    v11 = -2.0 * s * qd2
    v12 = 2.0 * s * (qd2 - qd1)
    v21 = 2.0 * s * qd1
    v22 = 0.0
    return (t11, t12, t21, t22), (v11, v12, v21, v22)
