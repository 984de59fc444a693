"""The Skywalker's leg from the joints' sines and cosines: the heel's and the toe's positions and Jacobians, and
eq. (9)'s Cartesian terms at either, for the kernels that run every substep and every period (the plant's
substep, the controller). Each takes sin and cos of q1 and q2 once and builds the rest by angle addition with the
angles fixed on link 2, which the packed point and leg carry with their cosines and sines: a substep took
eighteen sines and cosines, and the controller some twenty besides its inverse kinematics, when each point and
M, C, G took their own.

The algebra stays where it is written once: two_link's forms from sines and cosines (the ankle's position and
Jacobian, M, C q_dot, G), offset_link's mapping of link 2's centre of mass (the knee angle q2 + delta) and
link_point's of a point (the ankle of a leg with the point's radius, at q2 + beta), cartesian's terms from J,
J_dot q_dot, M, C q_dot and G. Tests hold each against link_point's, offset_link's and cartesian's forms from the
angles. The heel and the toe are points of link 2 (link_point's ``on_shank``).
"""

from __future__ import annotations

import math

import numba

from cogait.models import two_link as tl
from cogait.models.cartesian import cartesian_terms_from
from cogait.models.link_point import POINT
from cogait.models.offset_link import OFFSET_LEG

_PT = POINT.ix
_L = OFFSET_LEG.ix


@numba.njit(cache=True, nogil=True, inline="always")
def fixed_angles(leg, heel, toe):
    """cos and sin of the angles fixed on link 2, as the packed arrays carry them: the heel's and the toe's polar
    angle beta (link_point) and the shank-plus-foot body's centre of mass's delta (offset_link)."""
    return (heel[_PT.cos_angle], heel[_PT.sin_angle], toe[_PT.cos_angle], toe[_PT.sin_angle],
            leg[_L.cos_shank_com_angle], leg[_L.sin_shank_com_angle])


@numba.njit(cache=True, nogil=True, inline="always")
def _on_link2(pt, s1, c1, st, ct, cb, sb):
    """(x, z, j11, j12, j21, j22) of the link-2 point ``pt`` from sin and cos of q1, of link 2's axis angle q1 - q2
    and of the point's beta: two_link's ankle at the angle q1 - q2 - beta."""
    sp = st * cb - ct * sb
    cp = ct * cb + st * sb
    x, z = tl.ankle_position_trig(c1, s1, cp, sp, pt)
    j11, j12, j21, j22 = tl.ankle_jacobian_trig(c1, s1, cp, sp, pt)
    return x, z, j11, j12, j21, j22


@numba.njit(cache=True, nogil=True, inline="always")
def kinematics(q1, q2, heel, toe, fixed):
    """(sin q1, cos q1, sin q2, cos q2, the heel's (x, z, J), the toe's (x, z, J)) at the angles (q1, q2) [rad], J
    row-major as link_point's, from ``fixed`` (:func:`fixed_angles`). The heel and the toe must be link-2 points
    (config.pack checks it)."""
    s1, c1, s2, c2 = math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)
    st, ct = s1 * c2 - c1 * s2, c1 * c2 + s1 * s2  # link 2's axis, q1 - q2
    return (s1, c1, s2, c2, _on_link2(heel, s1, c1, st, ct, fixed[0], fixed[1]),
            _on_link2(toe, s1, c1, st, ct, fixed[2], fixed[3]))


@numba.njit(cache=True, nogil=True, inline="always")
def mapped_knee(s1, c1, s2, c2, fixed):
    """(cos q2', sin q2', sin(q1 - q2')) of offset_link's mapped knee angle q2' = q2 + delta: two_link's dynamics
    there are the leg's."""
    cd, sd = fixed[4], fixed[5]
    c2d, s2d = c2 * cd - s2 * sd, s2 * cd + c2 * sd
    return c2d, s2d, s1 * c2d - c1 * s2d


@numba.njit(cache=True, nogil=True, inline="always")
def cartesian_at(kin, point, pt, qd1, qd2, leg, fixed, sigma_threshold, damping_max):
    """cartesian.cartesian_dynamics at the link-2 point ``pt`` whose (x, z, J) ``point`` is in ``kin``
    (:func:`kinematics`), at the rates (qd1, qd2) [rad/s]. J_dot q_dot = -(l1 u(q1) qd1^2 + rho u(phi) (qd1 -
    qd2)^2) (link_point), with rho (cos phi, sin phi) read off J's second column (-J12, -J22)."""
    s1, c1, s2, c2 = kin[0], kin[1], kin[2], kin[3]
    _, _, j11, j12, j21, j22 = point
    a = pt[_PT.proximal_length] * qd1 * qd1
    b = (qd1 - qd2) * (qd1 - qd2)
    c2d, s2d, s12d = mapped_knee(s1, c1, s2, c2, fixed)
    lc = tl.leg_constants(leg)
    m11, m12, m22 = tl.mass_matrix_entries_constants(c2d, lc)
    cq1, cq2 = tl.coriolis_constants(s2d, qd1, qd2, lc)
    g1, g2 = tl.gravity_constants(s1, s12d, lc)
    return cartesian_terms_from(j11, j12, j21, j22, -a * s1 + b * j22, a * c1 - b * j12, m11, m12, m22, cq1, cq2,
                                g1, g2, sigma_threshold, damping_max)
