"""Rigid planar bodies in a link's frame and their rigid union (parallel-axis theorem).

A body is a mass [kg], its centre of mass as a 2-D offset in the link's frame (``along`` the link's axis from the
proximal joint, ``forward`` perpendicular to it, toward the toes; the frame of :mod:`cogait.models.link_point`) and
its inertia about that centre of mass, sagittal axis [kg m^2]. Two bodies bolted together (the Skywalker's shank and
its foot at a rigid neutral ankle) are one body: masses add, the centre of mass is the mass-weighted mean, and each
part's inertia moves to the common centre of mass by the parallel-axis theorem, I = sum I_i + m_i |c_i - c|^2.

:class:`cogait.body.segments.Segment` is the on-axis special case (forward = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cogait.errors import ConfigError, check_finite, check_nonnegative
from cogait.models.link_point import polar_offset


@dataclass(frozen=True)
class PlanarBody:
    """A rigid body in its link's frame: mass [kg], centre of mass (along, forward) [m], inertia about it [kg m^2]."""

    mass_kg: float
    com_along_m: float
    com_forward_m: float
    inertia_com_kgm2: float

    def __post_init__(self):
        check_nonnegative("mass_kg", self.mass_kg, "kg")
        check_finite("com_along_m", self.com_along_m, "m")
        check_finite("com_forward_m", self.com_forward_m, "m")
        check_nonnegative("inertia_com_kgm2", self.inertia_com_kgm2, "kg m^2")

    @property
    def com_polar(self) -> tuple[float, float]:
        """(rho [m], beta [rad]) of the centre of mass: see :func:`cogait.models.link_point.polar_offset`."""
        return polar_offset(self.com_along_m, self.com_forward_m)

    def inertia_about(self, along_m: float, forward_m: float) -> float:
        """The inertia about the sagittal axis through the link-frame point (along, forward) [kg m^2]."""
        d2 = (self.com_along_m - along_m) ** 2 + (self.com_forward_m - forward_m) ** 2
        return self.inertia_com_kgm2 + self.mass_kg * d2

    def moved(self, along_m: float, forward_m: float) -> PlanarBody:
        """The same body with its centre of mass shifted by (along, forward) [m] (re-expressing a part given in its
        own frame, e.g. a foot about its ankle, in the link's frame)."""
        return PlanarBody(self.mass_kg, self.com_along_m + along_m, self.com_forward_m + forward_m,
                          self.inertia_com_kgm2)


def combine(*bodies: PlanarBody) -> PlanarBody:
    """The rigid union of bodies given in the same link frame."""
    if not bodies:
        raise ConfigError("bodies", bodies, "at least one PlanarBody")
    m = math.fsum(b.mass_kg for b in bodies)
    if m == 0.0:
        raise ConfigError("mass_kg", 0.0, "a positive total mass", "kg")
    along = math.fsum(b.mass_kg * b.com_along_m for b in bodies) / m
    forward = math.fsum(b.mass_kg * b.com_forward_m for b in bodies) / m
    inertia = math.fsum(b.inertia_about(along, forward) for b in bodies)
    return PlanarBody(m, along, forward, inertia)
