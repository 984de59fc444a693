"""Planar two-link leg (thigh, shank) hanging from a fixed hip: M(q), C(q, q_dot), G(q), kinematics.

Coordinates (clinical convention, DESIGN.md): q1 = hip flexion (thigh forward of the downward vertical
is +), q2 = knee flexion (shank behind the thigh line is +). The shank's absolute angle from the
downward vertical is q1 - q2. World frame: x forward, z up, hip joint at the origin.

Link i has mass m_i, length l_i, centre of mass r_i from its proximal joint along the link, and
inertia I_i about its centre of mass (sagittal axis). With A = I1 + m1 r1^2 + m2 l1^2,
B = I2 + m2 r2^2, h = m2 l1 r2 cos q2 and s = m2 l1 r2 sin q2 (Lagrange):

    M = [[A + B + 2h, -(B + h)], [-(B + h), B]]
    C(q, q_dot) q_dot = [s (q2_dot^2 - 2 q1_dot q2_dot), s q1_dot^2]
    G = g [(m1 r1 + m2 l1) sin q1 + m2 r2 sin(q1 - q2), -m2 r2 sin(q1 - q2)]

which is the M_ORT, C_ORT, G_ORT of Jezernik 2004, eq. (1a)/(3). Kernels take the packed parameter
array of :meth:`cogait.body.segments.LegSegments.pack`: [m1, l1, r1, I1, m2, l2, r2, I2, g].

The algebra is written once, on the five coefficients A, B, m2 l1 r2, g (m1 r1 + m2 l1), g m2 r2
(:func:`leg_constants`) and the angles' sines and cosines (the ``*_constants`` forms): the Lokomat's fused kernel
computes the coefficients once per stride and carries the sines along, the fits of eqs. (7) and (13) share two
sine-cosine pairs between the dynamics, its partials and the inertia, and the forms from the angles here call them.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cogait.layout import Layout

#: a packed leg (:meth:`cogait.body.segments.LegSegments.pack`)
LEG = Layout("leg", [("thigh_mass", "kg"), ("thigh_length", "m"), ("thigh_com", "m"), ("thigh_inertia", "kg m^2"),
                     ("shank_mass", "kg"), ("shank_length", "m"), ("shank_com", "m"), ("shank_inertia", "kg m^2"),
                     ("gravity", "m/s^2")])
M1, L1, R1, I1, M2, L2, R2, I2, GRAV = LEG.ix
N_PARAMS = LEG.size


# ---- the algebra, once: from the leg's five coefficients and the angles' sines and cosines ---------------
# A loop over samples computes the coefficients once (leg_constants) and carries each angle's sine and cosine
# along (the Lokomat's fused kernel, the fits of eqs. 7 and 13); the angle forms below call these.

@numba.njit(cache=True, nogil=True, inline="always")
def leg_constants(p):
    """The five coefficients M, C and G are made of, from a packed leg: (A = I1 + m1 r1^2 + m2 l1^2,
    B = I2 + m2 r2^2, m2 l1 r2, g (m1 r1 + m2 l1), g m2 r2)."""
    return (p[I1] + p[M1] * p[R1] ** 2 + p[M2] * p[L1] ** 2, p[I2] + p[M2] * p[R2] ** 2, p[M2] * p[L1] * p[R2],
            p[GRAV] * (p[M1] * p[R1] + p[M2] * p[L1]), p[GRAV] * p[M2] * p[R2])


@numba.njit(cache=True, nogil=True, inline="always")
def mass_matrix_entries_constants(cos_q2, lc):
    """(M11, M12, M22) [kg m^2] from cos q2, for the :func:`leg_constants` ``lc``."""
    a, b, k, _, _ = lc
    h = k * cos_q2
    return a + b + 2.0 * h, -(b + h), b


@numba.njit(cache=True, nogil=True, inline="always")
def coriolis_constants(sin_q2, qd1, qd2, lc):
    """C(q, q_dot) q_dot [N m] from sin q2, for ``lc``."""
    s = lc[2] * sin_q2
    return s * (qd2 * qd2 - 2.0 * qd1 * qd2), s * qd1 * qd1


@numba.njit(cache=True, nogil=True, inline="always")
def gravity_constants(sin_q1, sin_q12, lc):
    """G(q) [N m] from sin q1 and sin(q1 - q2), for ``lc``."""
    shank = lc[4] * sin_q12
    return lc[3] * sin_q1 + shank, -shank


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics_constants(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, qdd1, qdd2, lc):
    """:func:`inverse_dynamics` from sin q1, cos q2, sin q2 and sin(q1 - q2), for ``lc``."""
    m11, m12, m22 = mass_matrix_entries_constants(cos_q2, lc)
    c1, c2 = coriolis_constants(sin_q2, qd1, qd2, lc)
    g1, g2 = gravity_constants(sin_q1, sin_q12, lc)
    return m11 * qdd1 + m12 * qdd2 + c1 + g1, m12 * qdd1 + m22 * qdd2 + c2 + g2


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics_partials_constants(cos_q1, cos_q2, sin_q2, cos_q12, qd1, qd2, qdd1, qdd2, lc):
    """:func:`inverse_dynamics_partials` from cos q1, cos q2, sin q2 and cos(q1 - q2), for ``lc``."""
    _, _, k, g_thigh, g_shank = lc
    h = k * cos_q2
    s = k * sin_q2
    shank = g_shank * cos_q12
    t11 = g_thigh * cos_q1 + shank
    t12 = -2.0 * s * qdd1 + s * qdd2 + h * (qd2 * qd2 - 2.0 * qd1 * qd2) - shank
    t21 = -shank
    t22 = s * qdd1 + h * qd1 * qd1 + shank
    return (t11, t12, t21, t22), (-2.0 * s * qd2, 2.0 * s * (qd2 - qd1), 2.0 * s * qd1, 0.0)


@numba.njit(cache=True, nogil=True, inline="always")
def mass_and_bias_constants(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, lc):
    """M's entries and the bias torques C q_dot + G, (m11, m12, m22, bias1, bias2), for ``lc``: M q_ddot + bias
    = tau."""
    a, b, k, g_thigh, g_shank = lc
    h = k * cos_q2
    s = k * sin_q2
    shank = g_shank * sin_q12
    return (a + b + 2.0 * h, -(b + h), b, s * (qd2 * qd2 - 2.0 * qd1 * qd2) + g_thigh * sin_q1 + shank,
            s * qd1 * qd1 - shank)


@numba.njit(cache=True, nogil=True, inline="always")
def forward_dynamics_numerators(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, tau1, tau2, lc, extra1, extra2):
    """q_ddot = (n1, n2) / det M as (n1, n2, 1 / det M): adj(M) (tau - C q_dot - G) and the reciprocal, with extra
    inertia ``extra1``, ``extra2`` [kg m^2] on M's diagonal, for an integrator that scales 1 / det M by its step
    before the numerators arrive."""
    m11, m12, m22, bias1, bias2 = mass_and_bias_constants(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, lc)
    m11 = m11 + extra1
    m22 = m22 + extra2
    # the bias torques summed first: tau comes last in a time-stepping loop
    r1 = tau1 - bias1
    r2 = tau2 - bias2
    return m22 * r1 - m12 * r2, m11 * r2 - m12 * r1, 1.0 / (m11 * m22 - m12 * m12)


@numba.njit(cache=True, nogil=True, inline="always")
def forward_dynamics_constants(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, tau1, tau2, lc, extra1, extra2):
    """:func:`forward_dynamics` from sin q1, cos q2, sin q2 and sin(q1 - q2), for ``lc``, with extra inertia
    ``extra1``, ``extra2`` [kg m^2] on M's diagonal (its bias summed before tau:
    :func:`forward_dynamics_numerators`)."""
    n1, n2, inv_det = forward_dynamics_numerators(sin_q1, cos_q2, sin_q2, sin_q12, qd1, qd2, tau1, tau2, lc, extra1,
                                                  extra2)
    return n1 * inv_det, n2 * inv_det


@numba.njit(cache=True, nogil=True, inline="always")
def ankle_position_trig(cos_q1, sin_q1, cos_q12, sin_q12, p):
    """:func:`ankle_position` from cos q1, sin q1, cos(q1 - q2) and sin(q1 - q2)."""
    return p[L1] * sin_q1 + p[L2] * sin_q12, -p[L1] * cos_q1 - p[L2] * cos_q12


@numba.njit(cache=True, nogil=True, inline="always")
def ankle_jacobian_trig(cos_q1, sin_q1, cos_q12, sin_q12, p):
    """:func:`ankle_jacobian` from cos q1, sin q1, cos(q1 - q2) and sin(q1 - q2)."""
    c12 = p[L2] * cos_q12
    s12 = p[L2] * sin_q12
    return p[L1] * cos_q1 + c12, -c12, p[L1] * sin_q1 + s12, -s12


# ---- the same from the angles -------------------------------------------------------------------------

@numba.njit(cache=True, nogil=True, inline="always")
def mass_matrix_entries(q2, p):
    """(M11, M12, M22) [kg m^2] of the symmetric inertia matrix; it depends on the knee angle only."""
    return mass_matrix_entries_constants(math.cos(q2), leg_constants(p))


@numba.njit(cache=True, nogil=True, inline="always")
def coriolis_vector(q2, qd1, qd2, p):
    """C(q, q_dot) q_dot [N m]: Coriolis and centrifugal torques."""
    return coriolis_constants(math.sin(q2), qd1, qd2, leg_constants(p))


@numba.njit(cache=True, nogil=True, inline="always")
def gravity_vector(q1, q2, p):
    """G(q) [N m]: gravity torques (positive where gravity pulls toward extension)."""
    return gravity_constants(math.sin(q1), math.sin(q1 - q2), leg_constants(p))


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics(q1, q2, qd1, qd2, qdd1, qdd2, p):
    """tau = M(q) q_ddot + C(q, q_dot) q_dot + G(q) [N m]  (Jezernik 2004, eq. 3)."""
    return inverse_dynamics_constants(math.sin(q1), math.cos(q2), math.sin(q2), math.sin(q1 - q2), qd1, qd2, qdd1,
                                      qdd2, leg_constants(p))


@numba.njit(cache=True, nogil=True, inline="always")
def forward_dynamics(q1, q2, qd1, qd2, tau1, tau2, p):
    """q_ddot = M(q)^-1 (tau - C q_dot - G) [rad/s^2]  (Jezernik 2004, eq. 11); tau less C q_dot, then less G."""
    m11, m12, m22 = mass_matrix_entries(q2, p)
    c1, c2 = coriolis_vector(q2, qd1, qd2, p)
    g1, g2 = gravity_vector(q1, q2, p)
    r1 = tau1 - c1 - g1
    r2 = tau2 - c2 - g2
    det = m11 * m22 - m12 * m12
    return (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics_partials(q1, q2, qd1, qd2, qdd1, qdd2, p):
    """Partial derivatives of the inverse dynamics: (dtau/dq, dtau/dq_dot) as 4-tuples, row-major.

    dtau/dq_ddot is M itself (see :func:`mass_matrix_entries`). Used for the analytic Jacobian of the
    torque variation of eq. (7) with respect to the trajectory parameters.
    """
    return inverse_dynamics_partials_constants(math.cos(q1), math.cos(q2), math.sin(q2), math.cos(q1 - q2), qd1,
                                               qd2, qdd1, qdd2, leg_constants(p))


@numba.njit(cache=True, nogil=True, inline="always")
def ankle_position(q1, q2, p):
    """Ankle position in the hip-fixed world frame (x forward, z up) [m]."""
    return ankle_position_trig(math.cos(q1), math.sin(q1), math.cos(q1 - q2), math.sin(q1 - q2), p)


@numba.njit(cache=True, nogil=True, inline="always")
def ankle_jacobian(q1, q2, p):
    """d(ankle x, z)/d(q1, q2), row-major 4-tuple (dx/dq1, dx/dq2, dz/dq1, dz/dq2) [m/rad]."""
    return ankle_jacobian_trig(math.cos(q1), math.sin(q1), math.cos(q1 - q2), math.sin(q1 - q2), p)


# ---- array API (tests, analysis, plotting; not for hot paths) -----------------------------------

def mass_matrix(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """M(q) as a (2, 2) array [kg m^2]."""
    m11, m12, m22 = mass_matrix_entries(float(q[1]), p)
    return np.array([[m11, m12], [m12, m22]])


def coriolis_matrix(q: np.ndarray, qd: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The Christoffel-symbol Coriolis matrix C(q, q_dot) with C q_dot = :func:`coriolis_vector` [N m s]."""
    s = leg_constants(p)[2] * math.sin(q[1])
    return np.array([[-s * qd[1], -s * (qd[0] - qd[1])], [s * qd[0], 0.0]])


def mass_matrix_derivative(q: np.ndarray, qd: np.ndarray, p: np.ndarray) -> np.ndarray:
    """dM/dt along the motion (q, q_dot), (2, 2) [kg m^2 / s]."""
    s = leg_constants(p)[2] * math.sin(q[1])
    return np.array([[-2.0 * s * qd[1], s * qd[1]], [s * qd[1], 0.0]])


def total_energy(q: np.ndarray, qd: np.ndarray, p: np.ndarray) -> float:
    """Kinetic plus gravitational potential energy [J] (zero potential at the hip height)."""
    kinetic = 0.5 * qd @ mass_matrix(q, p) @ qd
    _, _, _, g_thigh, g_shank = leg_constants(p)
    potential = -(g_thigh * math.cos(q[0]) + g_shank * math.cos(q[0] - q[1]))
    return float(kinetic + potential)


def mass_matrix_batch(q2: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M11, M12, M22) for an array of knee angles [rad], vectorised [kg m^2]."""
    a, b, k, _, _ = leg_constants(p)
    h = k * np.cos(q2)
    return a + b + 2.0 * h, -(b + h), np.full_like(h, b)
