"""Segment parameters of a person of given mass and height from published tables.

Sources (shipped in ``cogait/data`` with their source lines):
- Winter (2009) Table 4.1 (Dempster): mass fractions, CoM and radii of gyration of "Thigh" and
  "Foot leg" (shank with the foot lumped in, since the Lokomat's foot is carried by foot lifters).
- de Leva (1996) Table 4: mass fractions, CoM and radii of gyration of "Thigh", "Shank", "Foot".
- Drillis & Contini (1966), via Winter Fig. 4.1: segment lengths as fractions of body height.

The seed's own rule (Jezernik 2004, section II-B): the patient's thigh is 10.6 % and the shank 6.4 %
of body mass; it gives masses only, so CoM and radius of gyration come from the Winter table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from cogait.body.segments import LegSegments, Segment
from cogait.data import load_table
from cogait.errors import check_choice, check_range

WINTER_FILE = "winter2009_table4_1_segment_parameters.csv"
DELEVA_FILE = "deleva1996_table4_segment_parameters.csv"
LENGTHS_FILE = "drillis_contini_segment_lengths_fraction_of_height.csv"

TABLES = ("winter", "deleva")
SEED_THIGH_MASS_FRACTION = 0.106  # Jezernik 2004, section II-B
SEED_SHANK_MASS_FRACTION = 0.064


@dataclass(frozen=True)
class Person:
    """A person: body mass [kg], height [m], sex ('M' or 'F', used by the de Leva table)."""

    body_mass_kg: float = 75.0
    height_m: float = 1.75
    sex: str = "M"

    def __post_init__(self):
        check_range("body_mass_kg", self.body_mass_kg, 20.0, 250.0, "kg")
        check_range("height_m", self.height_m, 1.0, 2.3, "m")
        check_choice("sex", self.sex, ("M", "F"))


def _segment_lengths(person: Person) -> tuple[float, float]:
    table = load_table(LENGTHS_FILE)
    thigh = float(table.row("dimension", "thigh length (hip-knee)")["fraction_of_body_height_H"])
    shank = float(table.row("dimension", "shank length (knee-ankle)")["fraction_of_body_height_H"])
    return thigh * person.height_m, shank * person.height_m


def _winter_segment(name: str, mass_kg: float, length_m: float, mass_fraction: float | None = None):
    row = load_table(WINTER_FILE).row("segment", name)
    fraction = float(row["mass_fraction"]) if mass_fraction is None else mass_fraction
    m = fraction * mass_kg
    rg = float(row["rg_about_com"]) * length_m
    return Segment(m, length_m, float(row["com_from_proximal"]) * length_m, m * rg * rg)


def _deleva_segment(name: str, person: Person, length_m: float) -> Segment:
    row = load_table(DELEVA_FILE).row("segment", name)
    sex = person.sex
    m = float(row[f"mass_pct_{sex}"]) / 100.0 * person.body_mass_kg
    rg = float(row[f"rg_sagittal_pct_{sex}"]) / 100.0 * length_m
    com = float(row[f"com_pct_from_origin_{sex}"]) / 100.0 * length_m
    return Segment(m, length_m, com, m * rg * rg)


def leg_segments(person: Person, table: str = "winter") -> LegSegments:
    """One leg's thigh and shank(+foot) segments of ``person`` from the Winter or de Leva table."""
    check_choice("table", table, TABLES)
    thigh_len, shank_len = _segment_lengths(person)
    if table == "winter":
        thigh = _winter_segment("Thigh", person.body_mass_kg, thigh_len)
        shank = _winter_segment("Foot leg", person.body_mass_kg, shank_len)
        return LegSegments(thigh, shank)
    thigh = _deleva_segment("Thigh", person, thigh_len)
    shank = _deleva_segment("Shank", person, shank_len)
    foot_row = load_table(DELEVA_FILE).row("segment", "Foot")
    foot_mass = float(foot_row[f"mass_pct_{person.sex}"]) / 100.0 * person.body_mass_kg
    # The foot hangs below the ankle: a point mass at the ankle is what a sagittal 2-link model keeps.
    foot = Segment(foot_mass, shank_len, shank_len, 0.0)
    return LegSegments(thigh, shank.combined_with(foot))


def seed_rule_leg_segments(person: Person) -> LegSegments:
    """The seed's rule: thigh 10.6 %, shank 6.4 % of body mass; CoM and gyration from Winter."""
    thigh_len, shank_len = _segment_lengths(person)
    thigh = _winter_segment("Thigh", person.body_mass_kg, thigh_len, SEED_THIGH_MASS_FRACTION)
    shank = _winter_segment("Foot leg", person.body_mass_kg, shank_len, SEED_SHANK_MASS_FRACTION)
    return LegSegments(thigh, shank)


def scattered(leg: LegSegments, rng, spread: float = 0.10) -> LegSegments:
    """A per-patient variant: mass, CoM distance and inertia of each segment scaled by U(1 - spread,
    1 + spread) factors drawn from ``rng`` (a numpy Generator)."""
    check_range("spread", spread, 0.0, 0.5)
    f = rng.uniform(1.0 - spread, 1.0 + spread, size=6)
    return LegSegments(leg.thigh.scaled(f[0], f[1], f[2]), leg.shank.scaled(f[3], f[4], f[5]),
                       leg.gravity_m_s2)


def radius_of_gyration_m(segment: Segment) -> float:
    """sqrt(I / m) [m]."""
    return math.sqrt(segment.inertia_com_kgm2 / segment.mass_kg) if segment.mass_kg else 0.0
