"""Rigid segments and their combination (an orthosis segment strapped to a patient's segment)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogait.errors import check_nonnegative, check_positive
from cogait.models.two_link import LEG
from cogait.units import GRAVITY_M_S2


@dataclass(frozen=True)
class Segment:
    """One planar rigid segment: mass [kg], length [m], centre of mass from the proximal joint [m],
    inertia about the centre of mass, sagittal axis [kg m^2]."""

    mass_kg: float
    length_m: float
    com_from_proximal_m: float
    inertia_com_kgm2: float

    def __post_init__(self):
        check_nonnegative("mass_kg", self.mass_kg, "kg")
        check_positive("length_m", self.length_m, "m")
        check_nonnegative("com_from_proximal_m", self.com_from_proximal_m, "m")
        check_nonnegative("inertia_com_kgm2", self.inertia_com_kgm2, "kg m^2")

    def combined_with(self, other: Segment) -> Segment:
        """The rigid union of two segments on the same joint axis (parallel-axis theorem).

        The length is this segment's (the orthosis is adjusted to the patient's segment length).
        """
        m = self.mass_kg + other.mass_kg
        if m == 0.0:
            return self
        com = (self.mass_kg * self.com_from_proximal_m + other.mass_kg * other.com_from_proximal_m) / m
        inertia = (self.inertia_com_kgm2 + self.mass_kg * (self.com_from_proximal_m - com) ** 2
                   + other.inertia_com_kgm2 + other.mass_kg * (other.com_from_proximal_m - com) ** 2)
        return Segment(m, self.length_m, com, inertia)

    def scaled(self, mass: float = 1.0, com: float = 1.0, inertia: float = 1.0) -> Segment:
        """A copy with mass, CoM distance and inertia multiplied by the given factors."""
        return Segment(self.mass_kg * mass, self.length_m, self.com_from_proximal_m * com,
                       self.inertia_com_kgm2 * inertia)


@dataclass(frozen=True)
class LegSegments:
    """Thigh and shank (with foot lumped in) of one leg, plus gravity [m/s^2]."""

    thigh: Segment
    shank: Segment
    gravity_m_s2: float = GRAVITY_M_S2

    def __post_init__(self):
        check_nonnegative("gravity_m_s2", self.gravity_m_s2, "m/s^2")

    def combined_with(self, other: LegSegments) -> LegSegments:
        """Segment-wise rigid union (orthosis + patient, Jezernik 2004 section II-B)."""
        return LegSegments(self.thigh.combined_with(other.thigh),
                           self.shank.combined_with(other.shank), self.gravity_m_s2)

    def pack(self) -> np.ndarray:
        """The :data:`cogait.models.two_link.LEG` array the two-link kernels take."""
        t, s = self.thigh, self.shank
        return LEG.pack(thigh_mass=t.mass_kg, thigh_length=t.length_m, thigh_com=t.com_from_proximal_m,
                        thigh_inertia=t.inertia_com_kgm2, shank_mass=s.mass_kg, shank_length=s.length_m,
                        shank_com=s.com_from_proximal_m, shank_inertia=s.inertia_com_kgm2, gravity=self.gravity_m_s2)
