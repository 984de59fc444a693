"""A compliant, unilateral contact of a point (a heel, a toe) with a moving belt: the surface only pushes, the belt
only drags within friction.

Normal force (Hunt & Crossley 1975): with the point's penetration d below the surface (> 0 in contact) and its rate
d_dot (> 0 while it goes deeper),

    N = k d^n (1 + alpha d_dot)    clipped at 0: the surface never pulls (the damping term would at the rebound),

a force that is continuous at the touch-down (it grows from zero with d, unlike a spring-dashpot's jump by
c d_dot), so an impact needs no reset map and a fixed step goes through it without blowing up. For small losses the
coefficient of restitution is e ~ 1 - (2/3) alpha v at an impact speed v (Hunt & Crossley's own estimate), which
the tests check.

Tangential force: the belt drags the point towards its own speed, viscously, within the friction cone,

    F_t = clip(c_t (v_belt - v_x), -mu N, +mu N),

a regularised Coulomb law: below the cone the point creeps along the belt at (F_t / c_t) relative to it (c_t large:
the no-slip the seed assumes, its eq. 15's "no slippage of the leg"), at the cone it slides. v_belt is the belt
surface's speed along x (negative: a treadmill's belt runs backward under a walker facing +x).

Both are one compiled function of packed parameters (:data:`CONTACT`) so that the device's plant steps it per
sample at each contact point; the inputs are the surface's height and speed (the treadmill's, from its own body).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import check_nonnegative, check_positive
from cogait.layout import Layout

#: a contact's parameters, packed for the compiled plant
CONTACT = Layout("belt_contact", [("stiffness", "N/m^n"), ("exponent", "1"), ("damping", "s/m"),
                                  ("friction", "1"), ("drag", "N s/m")])
_K = CONTACT.ix


@dataclass(frozen=True)
class BeltContact:
    """A heel's or a toe's contact with the belt. The defaults: a shod heel's pad that takes 500 N at about 5 mm
    (k = 1.4e6 N/m^1.5 with n = 1.5), losses giving e ~ 0.3 at a 0.5 m/s landing (alpha = 2 s/m), rubber on a
    belt (mu = 0.8) and a drag of 5000 N s/m, under which a 50 N push creeps 1 cm/s along the belt."""

    stiffness_n_per_m_n: float = 1.4e6
    exponent: float = 1.5
    damping_s_per_m: float = 2.0
    friction: float = 0.8
    drag_n_s_per_m: float = 5000.0

    def __post_init__(self):
        check_positive("stiffness_n_per_m_n", self.stiffness_n_per_m_n, "N/m^n")
        check_positive("exponent", self.exponent, "1")
        check_nonnegative("damping_s_per_m", self.damping_s_per_m, "s/m")
        check_nonnegative("friction", self.friction, "1")
        check_nonnegative("drag_n_s_per_m", self.drag_n_s_per_m, "N s/m")

    def pack(self) -> np.ndarray:
        """The packed :data:`CONTACT`."""
        return CONTACT.pack(stiffness=self.stiffness_n_per_m_n, exponent=self.exponent,
                            damping=self.damping_s_per_m, friction=self.friction, drag=self.drag_n_s_per_m)


@numba.njit(cache=True, nogil=True)
def contact_force(depth, depth_rate, slip, p):
    """(normal N >= 0, tangential F_t) [N] on the point: ``depth`` its penetration below the surface [m] (> 0 in
    contact), ``depth_rate`` [m/s] (> 0 going deeper), ``slip`` = v_belt - v_x [m/s], the belt's speed relative to
    the point along x. N pushes the point up (and the surface down); F_t acts on the point along +x."""
    if depth <= 0.0:
        return 0.0, 0.0
    normal = p[_K.stiffness] * depth ** p[_K.exponent] * (1.0 + p[_K.damping] * depth_rate)
    if normal <= 0.0:
        return 0.0, 0.0
    cone = p[_K.friction] * normal
    tangential = min(max(p[_K.drag] * slip, -cone), cone)
    return normal, tangential
