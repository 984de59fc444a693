"""Points fixed on the thigh (link 1) or on link 2 of the planar two-link leg: position, Jacobian, bias acceleration.

A point is given in its link's frame: ``along`` [m] from the link's proximal joint down the link's axis (hip to knee
for the thigh, knee to ankle for the shank), ``forward`` [m] perpendicular to the axis, positive toward the front of
the leg (the toes' side). Both frames turn with their link; with the leg straight and vertical, along is down (-z)
and forward is +x.

**The polar mapping.** A point at (along, forward) on link 2 lies at distance rho = hypot(along, forward) from the
knee, on the ray that the shank's axis makes after turning by beta = atan2(-forward, along) in the knee's flexion
sense (behind the shank is +, the heel's side). Since the shank's absolute angle is q1 - q2, that ray's absolute
angle is q1 - (q2 + beta): the point is exactly the *ankle* of a two-link leg whose shank is rho long, at the knee
angle q2 + beta. So :func:`cogait.models.two_link.ankle_position` and :func:`~cogait.models.two_link.ankle_jacobian`
serve any point of link 2 unchanged (beta is constant, so d/dq2 is the same). A point of the thigh is the ankle of a
leg with a zero-length thigh whose "shank" is rho long at the constant angle beta, with its q2 column zeroed.

The kernels take a point packed as :data:`POINT`. That layout puts the proximal link's length and rho in the slots
where :data:`cogait.models.two_link.LEG` keeps ``thigh_length`` and ``shank_length``, so a packed point *is* the
parameter array that two_link's ankle kernels read (they read nothing else); the other slots carry the point's
angle, its link, its Cartesian offsets and the angle's cosine and sine (written together with it:
kernels that build a point from the joints' sines and cosines read them).

**Singularity.** For a point on link 2, det J = l1 rho sin(q2 + beta): J is singular where hip, knee and point are
collinear (q2 = -beta or pi - beta), not at the straight knee unless the point is on the shank's axis. A thigh
point's J has rank 1 always (the knee moves nothing on the thigh). See :mod:`cogait.models.cartesian`.

The bias acceleration J_dot(q, q_dot) q_dot (needed by the Cartesian dynamics, seed 002 eq. 9) is written here, once.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cogait.errors import ConfigError, check_finite, check_nonnegative, check_positive
from cogait.layout import Layout
from cogait.models import two_link as tl


def _point_layout() -> Layout:
    """The :data:`POINT` fields, arranged so that two_link's L1 and L2 slots hold the proximal length and rho."""
    others = iter([("angle", "rad"), ("on_shank", ""), ("along", "m"), ("forward", "m"), ("cos_angle", "1"),
                   ("sin_angle", "1")])
    fields = []
    for i in range(tl.N_PARAMS):
        if i == tl.L1:
            fields.append(("proximal_length", "m"))
        elif i == tl.L2:
            fields.append(("radius", "m"))
        else:
            fields.append(next(others, (f"pad{i}", "")))
    return Layout("link_point", fields)


#: a point fixed on a link: proximal_length = the thigh's length l1 for a link-2 point, 0 for a thigh point [m];
#: radius rho from the link's proximal joint [m]; angle beta from the link's axis in the knee-flexion sense [rad];
#: on_shank 1.0 for link 2, 0.0 for the thigh; along, forward: the point in its link's frame [m] (for reference);
#: cos beta and sin beta, for kernels that build the point from the joints' sines and cosines (angle addition)
POINT = _point_layout()
_P = POINT.ix


def polar_offset(along_m: float, forward_m: float) -> tuple[float, float]:
    """(rho [m], beta [rad]) of a link-frame offset: the distance from the link's proximal joint and the angle from
    the link's axis, positive toward the back of the leg (the knee-flexion sense), so the offset's ray has absolute
    angle (link angle) - beta. A point ahead of the axis (forward > 0, the toes) has beta < 0."""
    along_m = check_finite("along_m", along_m, "m")
    forward_m = check_finite("forward_m", forward_m, "m")
    return math.hypot(along_m, forward_m), math.atan2(-forward_m, along_m)


def pack_point(along_m: float, forward_m: float, link: int, thigh_length_m: float) -> np.ndarray:
    """A :data:`POINT` for the point (along, forward) [m] of ``link`` (1: thigh, 2: the link below the knee); the
    thigh's length l1 [m] places the knee."""
    if link not in (1, 2):
        raise ConfigError("link", link, "1 (thigh) or 2 (shank)")
    check_positive("thigh_length_m", thigh_length_m, "m")
    rho, beta = polar_offset(along_m, forward_m)
    p = np.zeros(POINT.size)
    p[_P.proximal_length] = thigh_length_m if link == 2 else 0.0
    p[_P.radius] = rho
    p[_P.angle] = beta
    p[_P.cos_angle], p[_P.sin_angle] = math.cos(beta), math.sin(beta)
    p[_P.on_shank] = 1.0 if link == 2 else 0.0
    p[_P.along] = along_m
    p[_P.forward] = forward_m
    return p


# ---- kernels -------------------------------------------------------------------------------------------------

@numba.njit(cache=True, nogil=True, inline="always")
def _mapped_knee(q2, pt):
    """The knee angle at which the point is two_link's ankle: q2 + beta on link 2, beta on the thigh [rad]."""
    return pt[_P.on_shank] * q2 + pt[_P.angle]


@numba.njit(cache=True, nogil=True, inline="always")
def point_position(q1, q2, pt):
    """The point's (x, z) in the hip-fixed world frame (x forward, z up) [m]."""
    return tl.ankle_position(q1, _mapped_knee(q2, pt), pt)


@numba.njit(cache=True, nogil=True, inline="always")
def point_jacobian(q1, q2, pt):
    """J = d(x, z)/d(q1, q2) of the point, row-major 4-tuple (dx/dq1, dx/dq2, dz/dq1, dz/dq2) [m/rad]."""
    j11, j12, j21, j22 = tl.ankle_jacobian(q1, _mapped_knee(q2, pt), pt)
    s = pt[_P.on_shank]
    return j11, s * j12, j21, s * j22


@numba.njit(cache=True, nogil=True, inline="always")
def point_bias_acceleration(q1, q2, qd1, qd2, pt):
    """J_dot(q, q_dot) q_dot [m/s^2]: the point's acceleration at q_ddot = 0, so that x_ddot = J q_ddot + J_dot q_dot.

    Each link's contribution to the position is a length times the unit vector u(theta) = (sin theta, -cos theta)
    of its absolute angle; d^2/dt^2 of u at constant angular rate is -u theta_dot^2 (the centripetal term), so
    J_dot q_dot = -(l1 u(q1) q1_dot^2 + rho u(q1 - q2 - beta) (q1_dot - q2_dot)^2), with l1 = 0 for a thigh point.
    """
    l1 = pt[_P.proximal_length]
    rho = pt[_P.radius]
    th = q1 - _mapped_knee(q2, pt)
    thd = qd1 - pt[_P.on_shank] * qd2
    a = l1 * qd1 * qd1
    b = rho * thd * thd
    return -(a * math.sin(q1) + b * math.sin(th)), a * math.cos(q1) + b * math.cos(th)


@numba.njit(cache=True, nogil=True, inline="always")
def point_acceleration(q1, q2, qd1, qd2, qdd1, qdd2, pt):
    """x_ddot = J q_ddot + J_dot q_dot [m/s^2]: the point's acceleration."""
    j11, j12, j21, j22 = point_jacobian(q1, q2, pt)
    b1, b2 = point_bias_acceleration(q1, q2, qd1, qd2, pt)
    return j11 * qdd1 + j12 * qdd2 + b1, j21 * qdd1 + j22 * qdd2 + b2


@numba.njit(cache=True, nogil=True, inline="always")
def point_jacobian_determinant(q2, pt):
    """det J [m^2/rad^2] = l1 rho sin(q2 + beta) for a link-2 point (0 for a thigh point): zero where hip, knee and
    point are collinear."""
    return pt[_P.proximal_length] * pt[_P.radius] * math.sin(_mapped_knee(q2, pt)) * pt[_P.on_shank]


@numba.njit(cache=True, nogil=True)
def point_inverse_kinematics(x, z, knee_sign, pt):
    """(q1, q2, ok) [rad] that put a link-2 point (not a thigh point) at (x, z) [m]; knee_sign +1 picks the branch
    with q2 + beta in [0, pi] (the knee bent the clinical way for a point on the shank's axis), -1 the other. Outside
    the annulus of reach the nearest boundary configuration is returned with ok = False."""
    l1 = pt[_P.proximal_length]
    rho = pt[_P.radius]
    r2 = x * x + z * z
    # law of cosines on the hip-knee-point triangle, q2' = q2 + beta: |p|^2 = l1^2 + rho^2 + 2 l1 rho cos q2'
    c = (r2 - l1 * l1 - rho * rho) / (2.0 * l1 * rho)
    ok = (c >= -1.0) and (c <= 1.0)
    c = min(1.0, max(-1.0, c))
    q2m = math.acos(c) if knee_sign >= 0.0 else -math.acos(c)
    # in the thigh's frame the point is l1 + rho exp(-i q2'): its direction is q1 + phi from the downward vertical
    phi = math.atan2(-rho * math.sin(q2m), l1 + rho * math.cos(q2m))
    q1 = math.atan2(x, -z) - phi
    return q1, q2m - pt[_P.angle], ok


# ---- Python helpers (tests, planning, plotting; not for hot paths) ------------------------------------------

def reach_annulus(pt: np.ndarray) -> tuple[float, float]:
    """(r_min, r_max) [m]: the distances from the hip that a point on link 2 can reach, |l1 - rho| to l1 + rho
    (joint limits not applied); a thigh point reaches only r = rho."""
    POINT.check(pt)
    l1, rho = float(pt[_P.proximal_length]), float(pt[_P.radius])
    return abs(l1 - rho), l1 + rho


def is_reachable(x_m: float, z_m: float, pt: np.ndarray, margin_m: float = 0.0) -> bool:
    """Whether the point can be placed at (x, z) [m] from the hip with ``margin_m`` [m] to spare at both edges of the
    annulus of reach (a margin keeps the Jacobian away from its singularity at the boundary)."""
    check_nonnegative("margin_m", margin_m, "m")
    r_min, r_max = reach_annulus(pt)
    r = math.hypot(x_m, z_m)
    return r_min + margin_m <= r <= r_max - margin_m


def position(q: np.ndarray, pt: np.ndarray) -> np.ndarray:
    """The point's (x, z) [m] as an array."""
    return np.array(point_position(float(q[0]), float(q[1]), pt))


def jacobian(q: np.ndarray, pt: np.ndarray) -> np.ndarray:
    """J(q) as a (2, 2) array [m/rad]."""
    return np.reshape(point_jacobian(float(q[0]), float(q[1]), pt), (2, 2))


def bias_acceleration(q: np.ndarray, qd: np.ndarray, pt: np.ndarray) -> np.ndarray:
    """J_dot q_dot [m/s^2] as an array."""
    return np.array(point_bias_acceleration(float(q[0]), float(q[1]), float(qd[0]), float(qd[1]), pt))
