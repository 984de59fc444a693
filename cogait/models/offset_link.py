"""The two-link leg whose link 2 has its centre of mass off the shank's axis: the Skywalker's leg (seed 002, Fig. 7a,
eq. 6), thigh plus a shank with the foot bolted on at a rigid neutral ankle.

No new dynamics: two_link's M, C and G depend on link 2's centre of mass only through its distance r2 from the knee
and the knee angle between the thigh and the knee->COM ray. With the COM at polar (rho, delta) in link 2's frame
(rho from the knee, delta from the shank's axis in the knee-flexion sense, see
:func:`cogait.models.link_point.polar_offset`), the COM is at l1 u(q1) + rho u(q1 - (q2 + delta)): the COM of a
plain two-link leg with r2 = rho at the knee angle q2 + delta. delta is constant, so q2_dot and the partial d/dq2
are unchanged, and the Lagrangian, hence eq. (6)'s M(q), C(q, q_dot) q_dot and G(q), are two_link's at
(q1, q2 + delta):

    h = m2 l1 rho cos(q2 + delta),  s = m2 l1 rho sin(q2 + delta),  G2 = -g m2 rho sin(q1 - q2 - delta).

The foot's mass forward of the shank gives delta < 0. The kernels below are two_link's at q2 + delta and nothing
else; with delta = 0 they return two_link's bit for bit (the Lokomat's algebra is this one).

Parameters are packed as :data:`OFFSET_LEG`: two_link's :data:`~cogait.models.two_link.LEG` (so any two_link kernel
reads it), with ``shank_mass``, ``shank_com`` (= rho) and ``shank_inertia`` describing the whole link 2 (shank plus
foot; inertia about its own centre of mass), ``shank_length`` the knee-to-ankle length, then ``shank_com_angle`` delta
and its cosine and sine (written together with it: kernels that work from the joints' sines and cosines read them).

:func:`table2_leg` builds the seed's Table 2 leg with its heel and toe as :data:`cogait.models.link_point.POINT`s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from cogait.body.segments import Segment
from cogait.errors import ConfigError, check_nonnegative, check_positive
from cogait.layout import Layout
from cogait.models import two_link as tl
from cogait.models.link_point import pack_point
from cogait.models.rigid_body import PlanarBody, combine
from cogait.units import GRAVITY_M_S2

#: a two-link leg with link 2's COM at polar (shank_com, shank_com_angle) from the knee; the first fields are LEG's;
#: the angle's cosine and sine last, for kernels that work from the joints' sines and cosines (angle addition)
OFFSET_LEG = Layout("offset_leg", [*zip(tl.LEG.names, tl.LEG.units, strict=True), ("shank_com_angle", "rad"),
                                   ("cos_shank_com_angle", "1"), ("sin_shank_com_angle", "1")])
DELTA = OFFSET_LEG.ix.shank_com_angle


def pack_offset_leg(thigh: Segment, link2: PlanarBody, shank_length_m: float,
                    gravity_m_s2: float = GRAVITY_M_S2) -> np.ndarray:
    """The :data:`OFFSET_LEG` of a thigh (COM on its axis) and a link 2 (any rigid body in link 2's frame; the ankle at
    ``shank_length_m`` [m] down the shank's axis)."""
    check_positive("shank_length_m", shank_length_m, "m")
    check_nonnegative("gravity_m_s2", gravity_m_s2, "m/s^2")
    rho, delta = link2.com_polar
    return OFFSET_LEG.pack(thigh_mass=thigh.mass_kg, thigh_length=thigh.length_m, thigh_com=thigh.com_from_proximal_m,
                           thigh_inertia=thigh.inertia_com_kgm2, shank_mass=link2.mass_kg, shank_length=shank_length_m,
                           shank_com=rho, shank_inertia=link2.inertia_com_kgm2, gravity=gravity_m_s2,
                           shank_com_angle=delta, cos_shank_com_angle=math.cos(delta),
                           sin_shank_com_angle=math.sin(delta))


# ---- kernels: two_link's at the mapped knee angle q2 + delta ------------------------------------------------

@numba.njit(cache=True, nogil=True, inline="always")
def mass_matrix_entries(q2, p):
    """(M11, M12, M22) [kg m^2] of eq. (6)'s M(q)."""
    return tl.mass_matrix_entries(q2 + p[DELTA], p)


@numba.njit(cache=True, nogil=True, inline="always")
def coriolis_vector(q2, qd1, qd2, p):
    """C(q, q_dot) q_dot [N m] of eq. (6)."""
    return tl.coriolis_vector(q2 + p[DELTA], qd1, qd2, p)


@numba.njit(cache=True, nogil=True, inline="always")
def gravity_vector(q1, q2, p):
    """G(q) [N m] of eq. (6) (positive where gravity pulls toward extension)."""
    return tl.gravity_vector(q1, q2 + p[DELTA], p)


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics(q1, q2, qd1, qd2, qdd1, qdd2, p):
    """tau = M q_ddot + C q_dot + G [N m] (eq. 6 with joint torques on its right-hand side)."""
    return tl.inverse_dynamics(q1, q2 + p[DELTA], qd1, qd2, qdd1, qdd2, p)


@numba.njit(cache=True, nogil=True, inline="always")
def forward_dynamics(q1, q2, qd1, qd2, tau1, tau2, p):
    """q_ddot = M^-1 (tau - C q_dot - G) [rad/s^2]."""
    return tl.forward_dynamics(q1, q2 + p[DELTA], qd1, qd2, tau1, tau2, p)


@numba.njit(cache=True, nogil=True, inline="always")
def inverse_dynamics_partials(q1, q2, qd1, qd2, qdd1, qdd2, p):
    """(dtau/dq, dtau/dq_dot) as row-major 4-tuples (see :func:`cogait.models.two_link.inverse_dynamics_partials`)."""
    return tl.inverse_dynamics_partials(q1, q2 + p[DELTA], qd1, qd2, qdd1, qdd2, p)


# ---- array API (tests, analysis; not for hot paths) ----------------------------------------------------------

def _mapped(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    OFFSET_LEG.check(p)
    return np.array([float(q[0]), float(q[1]) + float(p[DELTA])])


def mass_matrix(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    """M(q) as a (2, 2) array [kg m^2]."""
    return tl.mass_matrix(_mapped(q, p), p)


def coriolis_matrix(q: np.ndarray, qd: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The Christoffel-symbol C(q, q_dot) [N m s] with C q_dot = :func:`coriolis_vector` (so M_dot - 2C is skew)."""
    return tl.coriolis_matrix(_mapped(q, p), qd, p)


def mass_matrix_derivative(q: np.ndarray, qd: np.ndarray, p: np.ndarray) -> np.ndarray:
    """dM/dt along the motion (q, q_dot), (2, 2) [kg m^2 / s]."""
    return tl.mass_matrix_derivative(_mapped(q, p), qd, p)


def total_energy(q: np.ndarray, qd: np.ndarray, p: np.ndarray) -> float:
    """Kinetic plus gravitational potential energy [J] (zero potential at the hip's height)."""
    return tl.total_energy(_mapped(q, p), qd, p)


# ---- the seed's leg -----------------------------------------------------------------------------------------

@dataclass(frozen=True)
class FootGeometry:
    """Where a rigid foot sits on the shank at a neutral ankle (foot perpendicular to the shank, toes forward).

    The foot is a segment along the sole, heel to toe, of length L3; its centre of mass is ell3 from the heel along
    the sole (Table 2 defines ell_i as from a segment's proximal end, and the foot's segment starts at the heel) and
    ``com_height_m`` above the sole. Table 2 prints neither the ankle's height above the sole nor the heel's place
    behind the ankle; these are chosen values (an adult's lateral malleolus is about 0.07-0.09 m above the floor and
    the back of the heel about 0.04-0.06 m behind it). With ankle_height_m = heel_behind_ankle_m = 0 the foot is the
    stick of Fig. 7a starting at the ankle, and ell3 is then measured from the ankle joint, Table 2's literal reading.
    """

    ankle_height_m: float = 0.08
    heel_behind_ankle_m: float = 0.05
    com_height_m: float = 0.0
    dorsiflexion_rad: float = 0.0

    def __post_init__(self):
        check_nonnegative("ankle_height_m", self.ankle_height_m, "m")
        check_nonnegative("heel_behind_ankle_m", self.heel_behind_ankle_m, "m")
        check_nonnegative("com_height_m", self.com_height_m, "m")
        if not -0.5 <= self.dorsiflexion_rad <= 0.5:
            raise ConfigError("dorsiflexion_rad", self.dorsiflexion_rad, "[-0.5, 0.5] rad")

    def _placed(self, shank_length_m: float, below_ankle_m: float, ahead_of_ankle_m: float) -> tuple[float, float]:
        """A point of the foot given from the ankle (below it, ahead of it, at a neutral ankle) in link 2's frame
        (along, forward) [m], the foot turned toes-up about the ankle by ``dorsiflexion_rad`` (a fixed ankle set
        in dorsiflexion, as an ankle-foot orthosis against drop-foot may be)."""
        c, s = math.cos(self.dorsiflexion_rad), math.sin(self.dorsiflexion_rad)
        return (shank_length_m + c * below_ankle_m - s * ahead_of_ankle_m, s * below_ankle_m + c * ahead_of_ankle_m)

    def heel(self, shank_length_m: float) -> tuple[float, float]:
        """The heel (the back of the sole) in link 2's frame (along, forward) [m]."""
        return self._placed(shank_length_m, self.ankle_height_m, -self.heel_behind_ankle_m)

    def toe(self, shank_length_m: float, foot_length_m: float) -> tuple[float, float]:
        """The toe (the front of the sole) in link 2's frame (along, forward) [m]."""
        return self._placed(shank_length_m, self.ankle_height_m, foot_length_m - self.heel_behind_ankle_m)

    def foot_body(self, foot: Segment, shank_length_m: float) -> PlanarBody:
        """The foot as a rigid body in link 2's frame."""
        along, forward = self._placed(shank_length_m, self.ankle_height_m - self.com_height_m,
                                      foot.com_from_proximal_m - self.heel_behind_ankle_m)
        return PlanarBody(foot.mass_kg, along, forward, foot.inertia_com_kgm2)


@dataclass(frozen=True)
class LegWithFoot:
    """A two-link leg with a rigid foot: the packed :data:`OFFSET_LEG` and its points as
    :data:`cogait.models.link_point.POINT`s (heel, toe, ankle), with the link-2 body they came from."""

    params: np.ndarray
    heel: np.ndarray
    toe: np.ndarray
    ankle: np.ndarray
    link2: PlanarBody
    foot_geometry: FootGeometry


#: Table 2 (seed 002): thigh, shank, foot — mass [kg], length [m], ell_i [m], inertia about the COM [kg m^2]
TABLE2_THIGH = Segment(8.00, 0.47, 0.20, 0.32)
TABLE2_SHANK = Segment(3.72, 0.45, 0.19, 0.14)
TABLE2_FOOT = Segment(1.16, 0.27, 0.11, 0.06)


def leg_with_foot(thigh: Segment, shank: Segment, foot: Segment, geometry: FootGeometry = FootGeometry(),
                  gravity_m_s2: float = GRAVITY_M_S2) -> LegWithFoot:
    """The leg of ``thigh`` and ``shank`` (COMs on their axes, from the proximal joint) with ``foot`` (length heel to
    toe, COM from the heel) fixed to the shank's end as ``geometry`` places it."""
    l2 = shank.length_m
    link2 = combine(PlanarBody(shank.mass_kg, shank.com_from_proximal_m, 0.0, shank.inertia_com_kgm2),
                    geometry.foot_body(foot, l2))
    l1 = thigh.length_m
    return LegWithFoot(pack_offset_leg(thigh, link2, l2, gravity_m_s2),
                       pack_point(*geometry.heel(l2), 2, l1), pack_point(*geometry.toe(l2, foot.length_m), 2, l1),
                       pack_point(l2, 0.0, 2, l1), link2, geometry)


def table2_leg(geometry: FootGeometry = FootGeometry(), gravity_m_s2: float = GRAVITY_M_S2) -> LegWithFoot:
    """The seed's Table 2 leg (thigh; shank with the foot at a rigid neutral ankle; heel and toe points)."""
    return leg_with_foot(TABLE2_THIGH, TABLE2_SHANK, TABLE2_FOOT, geometry, gravity_m_s2)

