"""Operational-space (Cartesian) dynamics of the leg at a contact point (seed 002, eqs. 8-9), with a damped inverse
of the point's Jacobian near its singularity.

Eq. (6) with the treadmill's force F at the contact point x (heel or toe) is M q_ddot + C q_dot + G = J^T F. With
x_ddot = J q_ddot + J_dot q_dot it becomes eq. (8), M_x x_ddot + C_x + G_x = F, with (eq. 9)

    M_x = J^-T M J^-1,   C_x = J^-T (C q_dot - M J^-1 J_dot q_dot),   G_x = J^-T G.

C_x is a vector here: the seed's (C - M J^-1 J_dot) q_dot, with C q_dot two_link's Coriolis vector and J_dot q_dot
:func:`cogait.models.link_point.point_bias_acceleration`. The torques a force F produces are tau = J^T F
(:func:`force_to_torques`, always with the exact J: that is the physics, not the controller).

**Singularity.** For a point on link 2, det J = l1 rho sin(q2 + beta) (:mod:`cogait.models.link_point`): J^-1 does
not exist where hip, knee and point are collinear. For the Table 2 leg that is q2 = -0.094 rad for the heel (5.4 deg
of knee hyperextension; the heel is 0.05 m behind the shank's axis) but q2 = +0.393 rad (22.5 deg of flexion) for the
toe, inside the range a real toe-off passes through. There M_x grows like 1/sigma_min^2 and the commanded torque
tau = J^T F like 1/sigma_min. The inverse used here is therefore the damped least-squares one (Nakamura & Hanafusa
1986; Wampler 1986), J^# = J^T (J J^T + lambda^2 I)^-1, with the damping switched on only near the singularity
(Chiaverini's schedule, as Maciejewski & Klein):

    lambda^2 = 0                                            for sigma_min >= eps,
    lambda^2 = lambda_max^2 (1 - (sigma_min / eps)^2)       for sigma_min <  eps,

sigma_min being J's smallest singular value [m/rad]. Above eps the exact J^-1 (adjugate over determinant) is used,
so the terms are eq. (9)'s exactly; the schedule is continuous at eps. With lambda_max = eps (the default) the
inverse's gain sigma / (sigma^2 + lambda^2) never exceeds 1/eps, so |J^#| <= 1/eps everywhere and the torques stay
bounded, at the price of not reaching the commanded acceleration along the singular direction inside the band.
Default eps = lambda_max = :data:`SIGMA_THRESHOLD_M` = 0.03 m/rad; for the Table 2 heel that band is about
|q2 + beta| < 0.13 rad around the straight (collinear) leg. damping_max = 0 turns the damping off: then a J with
sigma_min = 0 exactly divides by zero (numba raises ZeroDivisionError), so keep damping_max > 0 in a control loop.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cogait.errors import check_nonnegative, check_positive
from cogait.layout import Layout
from cogait.models import offset_link as ol
from cogait.models.link_point import point_bias_acceleration, point_jacobian

#: sigma_min below which the inverse is damped [m/rad], and the default damping at sigma_min = 0 [m/rad]
SIGMA_THRESHOLD_M = 0.03
DAMPING_MAX_M = 0.03

#: what :func:`cartesian_dynamics` returns, in its order
CARTESIAN = Layout("cartesian_terms", [("mx11", "kg"), ("mx12", "kg"), ("mx22", "kg"), ("cx_x", "N"), ("cx_z", "N"),
                                       ("gx_x", "N"), ("gx_z", "N"), ("sigma_min", "m/rad"), ("sigma_max", "m/rad"),
                                       ("damping", "m/rad")])


@numba.njit(cache=True, nogil=True, inline="always")
def singular_values(j11, j12, j21, j22):
    """(sigma_min, sigma_max) [m/rad] of the 2x2 J; sigma_min as |det J| / sigma_max, free of cancellation."""
    t = j11 * j11 + j12 * j12 + j21 * j21 + j22 * j22
    d = j11 * j22 - j12 * j21
    smax = math.sqrt(0.5 * (t + math.sqrt(max(t * t - 4.0 * d * d, 0.0))))
    if smax == 0.0:
        return 0.0, 0.0
    return abs(d) / smax, smax


@numba.njit(cache=True, nogil=True, inline="always")
def damped_inverse(j11, j12, j21, j22, sigma_threshold, damping_max):
    """(a11, a12, a21, a22, sigma_min, sigma_max, lambda): J^-1 when sigma_min >= sigma_threshold, else the damped
    least-squares J^T (J J^T + lambda^2 I)^-1 with lambda^2 = damping_max^2 (1 - (sigma_min/sigma_threshold)^2)."""
    smin, smax = singular_values(j11, j12, j21, j22)
    if smin >= sigma_threshold:
        d = j11 * j22 - j12 * j21
        return j22 / d, -j12 / d, -j21 / d, j11 / d, smin, smax, 0.0
    r = smin / sigma_threshold
    lam2 = damping_max * damping_max * (1.0 - r * r)
    a11 = j11 * j11 + j12 * j12 + lam2
    a12 = j11 * j21 + j12 * j22
    a22 = j21 * j21 + j22 * j22 + lam2
    det = a11 * a22 - a12 * a12
    return ((j11 * a22 - j21 * a12) / det, (j21 * a11 - j11 * a12) / det,
            (j12 * a22 - j22 * a12) / det, (j22 * a11 - j12 * a12) / det, smin, smax, math.sqrt(lam2))


@numba.njit(cache=True, nogil=True)
def cartesian_dynamics(q1, q2, qd1, qd2, p, pt, sigma_threshold, damping_max):
    """Eq. (9) at the point ``pt`` of the leg ``p`` (:data:`~cogait.models.offset_link.OFFSET_LEG`): the
    :data:`CARTESIAN` tuple (M_x11, M_x12, M_x22 [kg], C_x [N], G_x [N], sigma_min, sigma_max, lambda [m/rad]);
    lambda > 0 flags the damped inverse (see the module docstring), sigma_max / sigma_min is J's condition number."""
    j11, j12, j21, j22 = point_jacobian(q1, q2, pt)
    b1, b2 = point_bias_acceleration(q1, q2, qd1, qd2, pt)
    m11, m12, m22 = ol.mass_matrix_entries(q2, p)
    c1, c2 = ol.coriolis_vector(q2, qd1, qd2, p)
    g1, g2 = ol.gravity_vector(q1, q2, p)
    return cartesian_terms_from(j11, j12, j21, j22, b1, b2, m11, m12, m22, c1, c2, g1, g2, sigma_threshold,
                                damping_max)


@numba.njit(cache=True, nogil=True, inline="always")
def cartesian_terms_from(j11, j12, j21, j22, b1, b2, m11, m12, m22, c1, c2, g1, g2, sigma_threshold, damping_max):
    """:func:`cartesian_dynamics` from the point's J and J_dot q_dot (b1, b2) and the joints' M, C q_dot and G, for a
    kernel that has them already (the Skywalker's controller builds them from the joints' sines and cosines)."""
    a11, a12, a21, a22, smin, smax, lam = damped_inverse(j11, j12, j21, j22, sigma_threshold, damping_max)
    # M_x = A^T M A with A = J^-1 (or J^#)
    ma11 = m11 * a11 + m12 * a21
    ma12 = m11 * a12 + m12 * a22
    ma21 = m12 * a11 + m22 * a21
    ma22 = m12 * a12 + m22 * a22
    mx11 = a11 * ma11 + a21 * ma21
    mx12 = a11 * ma12 + a21 * ma22
    mx22 = a12 * ma12 + a22 * ma22
    # C_x = A^T (C q_dot - M A J_dot q_dot)
    r1 = c1 - (ma11 * b1 + ma12 * b2)
    r2 = c2 - (ma21 * b1 + ma22 * b2)
    return (mx11, mx12, mx22, a11 * r1 + a21 * r2, a12 * r1 + a22 * r2, a11 * g1 + a21 * g2, a12 * g1 + a22 * g2,
            smin, smax, lam)


@numba.njit(cache=True, nogil=True, inline="always")
def force_to_torques(q1, q2, fx, fz, pt):
    """tau = J^T F [N m]: the joint torques of a force (fx, fz) [N] applied at the point."""
    j11, j12, j21, j22 = point_jacobian(q1, q2, pt)
    return j11 * fx + j21 * fz, j12 * fx + j22 * fz


@numba.njit(cache=True, nogil=True)
def force_for_acceleration(q1, q2, qd1, qd2, ax, az, p, pt, sigma_threshold, damping_max, mass_cap=math.inf):
    """(fx, fz [N], lambda [m/rad]): the force F = M_x a + C_x + G_x at the point that gives it the acceleration
    (ax, az) [m/s^2] (eq. 8 solved for F; eq. 11's u_f with a = x0_ddot + B e_dot + K e), M_x's eigenvalues held
    to ``mass_cap`` [kg] (:func:`cap_mass`; none by default)."""
    return force_of_terms(cartesian_dynamics(q1, q2, qd1, qd2, p, pt, sigma_threshold, damping_max), ax, az,
                          mass_cap)


@numba.njit(cache=True, nogil=True, inline="always")
def force_of_terms(terms, ax, az, mass_cap=math.inf):
    """:func:`force_for_acceleration` from the point's :data:`CARTESIAN` ``terms``."""
    mx11, mx12, mx22, cx, cz, gx, gz, _smin, _smax, lam = terms
    mx11, mx12, mx22 = cap_mass(mx11, mx12, mx22, mass_cap)
    return mx11 * ax + mx12 * az + cx + gx, mx12 * ax + mx22 * az + cz + gz, lam


@numba.njit(cache=True, nogil=True)
def cap_mass(mx11, mx12, mx22, cap):
    """M_x with its eigenvalues held to at most ``cap`` [kg] (its eigenvectors kept): the apparent mass a law may
    multiply by. Near the straight-knee singularity M_x grows like 1 / sigma_min^2 along the leg's axis, where the
    leg is all but rigid, so eq. (11)'s M_x (x0_ddot + B e_dot + K e) asks thousands of newtons for millimetres of
    error there; capped, that direction's closed loop is slower (its stiffness is cap K instead of M_x K) and the
    others keep eq. (13)."""
    half_trace = 0.5 * (mx11 + mx22)
    gap = math.sqrt(0.25 * (mx11 - mx22) ** 2 + mx12 * mx12)
    big, small = half_trace + gap, half_trace - gap
    if big <= cap:
        return mx11, mx12, mx22
    if gap == 0.0:
        return cap, 0.0, cap
    # the unit eigenvector of the big eigenvalue
    if abs(mx12) > 0.0:
        vx, vz = mx12, big - mx11
    else:
        vx, vz = (1.0, 0.0) if mx11 >= mx22 else (0.0, 1.0)
    norm = math.hypot(vx, vz)
    vx, vz = vx / norm, vz / norm
    small = min(small, cap)
    # M = small I + (big - small) v v^T with big replaced by cap
    d = cap - small
    return small + d * vx * vx, d * vx * vz, small + d * vz * vz


# ---- array API (tests, analysis; not for hot paths) ----------------------------------------------------------

def _check_guard(sigma_threshold: float, damping_max: float) -> None:
    check_positive("sigma_threshold", sigma_threshold, "m/rad")
    check_nonnegative("damping_max", damping_max, "m/rad")


def cartesian_terms(q: np.ndarray, qd: np.ndarray, p: np.ndarray, pt: np.ndarray,
                    sigma_threshold: float = SIGMA_THRESHOLD_M, damping_max: float = DAMPING_MAX_M) -> np.ndarray:
    """The :data:`CARTESIAN` array of :func:`cartesian_dynamics`."""
    _check_guard(sigma_threshold, damping_max)
    return np.array(cartesian_dynamics(float(q[0]), float(q[1]), float(qd[0]), float(qd[1]), p, pt,
                                       float(sigma_threshold), float(damping_max)))


def cartesian_mass_matrix(q: np.ndarray, p: np.ndarray, pt: np.ndarray, sigma_threshold: float = SIGMA_THRESHOLD_M,
                          damping_max: float = DAMPING_MAX_M) -> np.ndarray:
    """M_x(q) as a (2, 2) array [kg]."""
    t = cartesian_terms(q, np.zeros(2), p, pt, sigma_threshold, damping_max)
    ix = CARTESIAN.ix
    return np.array([[t[ix.mx11], t[ix.mx12]], [t[ix.mx12], t[ix.mx22]]])


def inverse(j: np.ndarray, sigma_threshold: float = SIGMA_THRESHOLD_M,
            damping_max: float = DAMPING_MAX_M) -> tuple[np.ndarray, float]:
    """(J^-1 or J^#, lambda [m/rad]) of a (2, 2) J [m/rad]."""
    _check_guard(sigma_threshold, damping_max)
    a11, a12, a21, a22, _smin, _smax, lam = damped_inverse(float(j[0, 0]), float(j[0, 1]), float(j[1, 0]),
                                                           float(j[1, 1]), float(sigma_threshold), float(damping_max))
    return np.array([[a11, a12], [a21, a22]]), lam
