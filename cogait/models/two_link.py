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


@numba.njit(cache=True, nogil=True, inline="always")
def mass_matrix_entries(q2, p):
    """(M11, M12, M22) [kg m^2] of the symmetric inertia matrix; it depends on the knee angle only."""
    a = p[I1] + p[M1] * p[R1] ** 2 + p[M2] * p[L1] ** 2
    b = p[I2] + p[M2] * p[R2] ** 2
    h = p[M2] * p[L1] * p[R2] * math.cos(q2)
    return a + b + 2.0 * h, -(b + h), b


@numba.njit(cache=True, nogil=True, inline="always")
def coriolis_vector(q2, qd1, qd2, p):
    """C(q, q_dot) q_dot [N m]: Coriolis and centrifugal torques."""
    s = p[M2] * p[L1] * p[R2] * math.sin(q2)
    return s * (qd2 * qd2 - 2.0 * qd1 * qd2), s * qd1 * qd1


@numba.njit(cache=True, nogil=True, inline="always")
def gravity_vector(q1, q2, p):
    """G(q) [N m]: gravity torques (positive where gravity pulls toward extension)."""
    g = p[GRAV]
    shank = g * p[M2] * p[R2] * math.sin(q1 - q2)
    return g * (p[M1] * p[R1] + p[M2] * p[L1]) * math.sin(q1) + shank, -shank


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics(q1, q2, qd1, qd2, qdd1, qdd2, p):
    """tau = M(q) q_ddot + C(q, q_dot) q_dot + G(q) [N m]  (Jezernik 2004, eq. 3)."""
    m11, m12, m22 = mass_matrix_entries(q2, p)
    c1, c2 = coriolis_vector(q2, qd1, qd2, p)
    g1, g2 = gravity_vector(q1, q2, p)
    return m11 * qdd1 + m12 * qdd2 + c1 + g1, m12 * qdd1 + m22 * qdd2 + c2 + g2


@numba.njit(cache=True, nogil=True, inline="always")
def forward_dynamics(q1, q2, qd1, qd2, tau1, tau2, p):
    """q_ddot = M(q)^-1 (tau - C q_dot - G) [rad/s^2]  (Jezernik 2004, eq. 11)."""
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
    g = p[GRAV]
    k = p[M2] * p[L1] * p[R2]
    h = k * math.cos(q2)
    s = k * math.sin(q2)
    shank = g * p[M2] * p[R2] * math.cos(q1 - q2)
    t11 = g * (p[M1] * p[R1] + p[M2] * p[L1]) * math.cos(q1) + shank
    t12 = -2.0 * s * qdd1 + s * qdd2 + h * (qd2 * qd2 - 2.0 * qd1 * qd2) - shank
    t21 = -shank
    t22 = s * qdd1 + h * qd1 * qd1 + shank
    return (t11, t12, t21, t22), (-2.0 * s * qd2, 2.0 * s * (qd2 - qd1), 2.0 * s * qd1, 0.0)


@numba.njit(cache=True, nogil=True, inline="always")
def ankle_position(q1, q2, p):
    """Ankle position in the hip-fixed world frame (x forward, z up) [m]."""
    x = p[L1] * math.sin(q1) + p[L2] * math.sin(q1 - q2)
    z = -p[L1] * math.cos(q1) - p[L2] * math.cos(q1 - q2)
    return x, z


@numba.njit(cache=True, nogil=True, inline="always")
def ankle_jacobian(q1, q2, p):
    """d(ankle x, z)/d(q1, q2), row-major 4-tuple (dx/dq1, dx/dq2, dz/dq1, dz/dq2) [m/rad]."""
    c12 = p[L2] * math.cos(q1 - q2)
    s12 = p[L2] * math.sin(q1 - q2)
    return p[L1] * math.cos(q1) + c12, -c12, p[L1] * math.sin(q1) + s12, -s12


# ---- array API (tests, analysis, plotting; not for hot paths) -----------------------------------

def mass_matrix(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """M(q) as a (2, 2) array [kg m^2]."""
    m11, m12, m22 = mass_matrix_entries(float(q[1]), p)
    return np.array([[m11, m12], [m12, m22]])


def coriolis_matrix(q: np.ndarray, qd: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The Christoffel-symbol Coriolis matrix C(q, q_dot) with C q_dot = :func:`coriolis_vector` [N m s]."""
    s = p[M2] * p[L1] * p[R2] * math.sin(q[1])
    return np.array([[-s * qd[1], -s * (qd[0] - qd[1])], [s * qd[0], 0.0]])


def mass_matrix_derivative(q: np.ndarray, qd: np.ndarray, p: np.ndarray) -> np.ndarray:
    """dM/dt along the motion (q, q_dot), (2, 2) [kg m^2 / s]."""
    s = p[M2] * p[L1] * p[R2] * math.sin(q[1])
    return np.array([[-2.0 * s * qd[1], s * qd[1]], [s * qd[1], 0.0]])


def total_energy(q: np.ndarray, qd: np.ndarray, p: np.ndarray) -> float:
    """Kinetic plus gravitational potential energy [J] (zero potential at the hip height)."""
    kinetic = 0.5 * qd @ mass_matrix(q, p) @ qd
    potential = -p[GRAV] * ((p[M1] * p[R1] + p[M2] * p[L1]) * math.cos(q[0])
                            + p[M2] * p[R2] * math.cos(q[0] - q[1]))
    return float(kinetic + potential)


def mass_matrix_batch(q2: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M11, M12, M22) for an array of knee angles [rad], vectorised [kg m^2]."""
    a = p[I1] + p[M1] * p[R1] ** 2 + p[M2] * p[L1] ** 2
    b = p[I2] + p[M2] * p[R2] ** 2
    h = p[M2] * p[L1] * p[R2] * np.cos(q2)
    return a + b + 2.0 * h, -(b + h), np.full_like(h, b)
