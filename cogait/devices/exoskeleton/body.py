"""The orthosis and its patient as one planar seven-link biped (seed 001, Table I in section VI; issue 20): a
4.8 kg orthosis strapped to an 85 kg, 1.74 m patient, each limb the rigid union of the two.

**The patient** (Table I's right column): thigh 8.5 kg, leg+foot 5.2 kg, torso 57.6 kg, which are Winter's (2009,
Table 4.1) fractions of 85 kg (Thigh 0.100, Foot leg 0.061, HAT 0.678). Table I gives lengths along z: thigh
0.39 m, leg+foot 0.49 m (knee to sole), torso 0.87 m. The seven links split leg+foot into shank and foot in
Winter's own proportion (Leg 0.0465 : Foot 0.0145), with the ankle 0.039 H and the foot 0.152 H long (Drillis &
Contini, as Winter's Fig. 4.1): the shank is the 0.49 m less the ankle's height. Centres of mass and radii of
gyration are Winter's Thigh (GTR-KJC), Leg (KJC-MMAL), Foot (along its length) and HAT (head, arms and trunk, as
the seed's "torso" is). Winter measures HAT along GTR-SJC, hip to shoulder (0.288 H = 0.50 m by Drillis &
Contini), not along Table I's 0.87 m (hip to vertex), so its centre (0.626) and radius of gyration (0.496) are
taken on the 0.50 m: the trunk's centre sits 0.31 m above the hip, not 0.54 m.

**The orthosis** (left column): thigh 0.95 kg, leg+foot 0.72 kg, torso 1.49 kg over 0.39, 0.49 and 0.12 m. The
seed took its inertias from a CAD model and prints none: each piece here is a uniform rod along its limb (centre
at mid-length, I = m L^2 / 12), the orthosis's leg+foot all on the shank (its foot plate's share is not given).

**The chain** (:func:`biped_chain`, cogait.models.planar_chain) is rooted at the stance foot's ankle: link 0 the
stance foot (its angle from the world), then the stance shank and thigh going up, then the trunk and the swing
thigh both at the hip, the swing shank and foot. A link's frame points from its joint to its far end, so the
stance leg's and the trunk's links stand near phi = pi and the swing leg's hang near phi = 0; a link climbed from
its distal end has its centre measured from that end (``along`` = length - the proximal distance) and its
forward side mirrored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogait.body.segments import Segment
from cogait.data import load_table
from cogait.errors import ConfigError, check_positive
from cogait.models.planar_chain import ChainLink, pack_chain

WINTER_FILE = "winter2009_table4_1_segment_parameters.csv"
LENGTHS_FILE = "drillis_contini_segment_lengths_fraction_of_height.csv"

#: Table I (seed 001): (mass [kg], length along z [m]) per limb, orthosis and patient
TABLE1_ORTHOSIS = {"thigh": (0.95, 0.39), "leg_foot": (0.72, 0.49), "torso": (1.49, 0.12)}
TABLE1_PATIENT = {"thigh": (8.5, 0.39), "leg_foot": (5.2, 0.49), "torso": (57.6, 0.87)}
TABLE1_PATIENT_MASS_KG, TABLE1_PATIENT_HEIGHT_M = 85.0, 1.74
#: the link order of :func:`biped_chain`
LINKS = ("stance_foot", "stance_shank", "stance_thigh", "trunk", "swing_thigh", "swing_shank", "swing_foot")


@dataclass(frozen=True)
class Foot:
    """The foot as a segment from the heel to the toe along the sole: the ankle ``ankle_height_m`` above the sole
    and ``heel_behind_ankle_m`` ahead of the heel, the foot ``length_m`` long, its centre of mass ``com_from_heel_m``
    along the sole at ``com_height_m`` above it; its mass [kg] and inertia about its centre [kg m^2]."""

    mass_kg: float
    length_m: float
    ankle_height_m: float
    heel_behind_ankle_m: float
    com_from_heel_m: float
    com_height_m: float
    inertia_com_kgm2: float

    def __post_init__(self):
        check_positive("length_m", self.length_m, "m")
        check_positive("ankle_height_m", self.ankle_height_m, "m")


@dataclass(frozen=True)
class Biped:
    """The seven links' bodies: thigh, shank (knee to ankle), foot, trunk (hip up), the same on both legs."""

    thigh: Segment
    shank: Segment
    foot: Foot
    trunk: Segment

    @property
    def mass_kg(self) -> float:
        return 2.0 * (self.thigh.mass_kg + self.shank.mass_kg + self.foot.mass_kg) + self.trunk.mass_kg

    @property
    def leg_length_m(self) -> float:
        """Hip to sole with the leg straight [m]."""
        return self.thigh.length_m + self.shank.length_m + self.foot.ankle_height_m


def _winter(name: str) -> dict:
    return load_table(WINTER_FILE).row("segment", name)


def _rod(mass_kg: float, length_m: float) -> Segment:
    """A uniform rod along a limb: centre at mid-length, I = m L^2 / 12."""
    return Segment(mass_kg, length_m, 0.5 * length_m, mass_kg * length_m ** 2 / 12.0)


def _patient_segment(name: str, mass_kg: float, length_m: float) -> Segment:
    row = _winter(name)
    rg = float(row["rg_about_com"]) * length_m
    return Segment(mass_kg, length_m, float(row["com_from_proximal"]) * length_m, mass_kg * rg * rg)


def table1_biped() -> Biped:
    """The seed's orthosis on its patient (see the module docstring)."""
    lengths = load_table(LENGTHS_FILE)
    height = TABLE1_PATIENT_HEIGHT_M
    ankle = float(lengths.row("dimension", "ankle height")["fraction_of_body_height_H"]) * height
    foot_length = float(lengths.row("dimension", "foot length")["fraction_of_body_height_H"]) * height
    thigh_mass, thigh_length = TABLE1_PATIENT["thigh"]
    leg_foot_mass, leg_foot_length = TABLE1_PATIENT["leg_foot"]
    torso_mass, torso_length = TABLE1_PATIENT["torso"]
    hip_to_shoulder = (float(lengths.row("dimension", "shoulder height")["fraction_of_body_height_H"])
                       - float(lengths.row("dimension", "hip height (greater trochanter)")["fraction_of_body_height_H"])
                       ) * height
    leg_share, foot_share = float(_winter("Leg")["mass_fraction"]), float(_winter("Foot")["mass_fraction"])
    shank_length = leg_foot_length - ankle
    shank_mass = leg_foot_mass * leg_share / (leg_share + foot_share)
    foot_mass = leg_foot_mass - shank_mass

    o_thigh, o_leg, o_torso = (_rod(*TABLE1_ORTHOSIS[k]) for k in ("thigh", "leg_foot", "torso"))
    thigh = _patient_segment("Thigh", thigh_mass, thigh_length).combined_with(o_thigh)
    shank = _patient_segment("Leg", shank_mass, shank_length).combined_with(
        Segment(o_leg.mass_kg, shank_length, o_leg.com_from_proximal_m, o_leg.inertia_com_kgm2))
    hat = _patient_segment("HAT", torso_mass, hip_to_shoulder)
    trunk = Segment(torso_mass, torso_length, hat.com_from_proximal_m, hat.inertia_com_kgm2).combined_with(
        Segment(o_torso.mass_kg, torso_length, o_torso.com_from_proximal_m, o_torso.inertia_com_kgm2))
    rg_foot = float(_winter("Foot")["rg_about_com"]) * foot_length
    # Winter's foot runs from the lateral malleolus to the second metatarsal head; its centre is at mid-length,
    # taken here along the sole from the heel, the ankle a quarter of the foot ahead of the heel
    foot = Foot(foot_mass, foot_length, ankle, 0.25 * foot_length,
                float(_winter("Foot")["com_from_proximal"]) * foot_length, 0.5 * ankle, foot_mass * rg_foot ** 2)
    return Biped(thigh, shank, foot, trunk)


#: the stance foot's points the chain may be rooted at
PIVOTS = ("ankle", "heel")


def biped_chain(biped: Biped, pivot: str = "ankle") -> np.ndarray:
    """The packed seven-link chain of ``biped`` rooted at the stance ankle, or at the stance heel with ``pivot`` =
    "heel" (a foot rolling on its heel turns about it; once flat either root holds still) (:data:`LINKS`' order;
    see the module docstring). A foot's frame at phi = 0 is the foot flat under its ankle (along points down to the
    sole, forward to the toe); standing upright (:func:`standing`) is the stance foot at 0, the stance shank turned
    by pi (up), the stance thigh and the trunk straight on it (0), the swing thigh turned by pi (down), its shank and
    foot 0."""
    if pivot not in PIVOTS:
        raise ConfigError("pivot", pivot, f"one of {', '.join(PIVOTS)}")
    f, th, sh, tr = biped.foot, biped.thigh, biped.shank, biped.trunk
    foot_along = f.ankle_height_m - f.com_height_m
    foot_forward = f.com_from_heel_m - f.heel_behind_ankle_m
    # the root joint at the pivot: the stance foot's centre and the ankle measured from it in the foot's frame
    ankle_along, ankle_forward = (0.0, 0.0) if pivot == "ankle" else (-f.ankle_height_m, f.heel_behind_ankle_m)
    return pack_chain([
        ChainLink(-1, 0.0, 0.0, f.mass_kg, foot_along + ankle_along, foot_forward + ankle_forward,
                  f.inertia_com_kgm2),
        # the stance shank climbs from the ankle: its centre sh.length - com from the knee, its frame turned by pi
        ChainLink(0, ankle_along, ankle_forward, sh.mass_kg, sh.length_m - sh.com_from_proximal_m, 0.0,
                  sh.inertia_com_kgm2),
        ChainLink(1, sh.length_m, 0.0, th.mass_kg, th.length_m - th.com_from_proximal_m, 0.0, th.inertia_com_kgm2),
        ChainLink(2, th.length_m, 0.0, tr.mass_kg, tr.com_from_proximal_m, 0.0, tr.inertia_com_kgm2),
        ChainLink(2, th.length_m, 0.0, th.mass_kg, th.com_from_proximal_m, 0.0, th.inertia_com_kgm2),
        ChainLink(4, th.length_m, 0.0, sh.mass_kg, sh.com_from_proximal_m, 0.0, sh.inertia_com_kgm2),
        ChainLink(5, sh.length_m, 0.0, f.mass_kg, foot_along, foot_forward, f.inertia_com_kgm2),
    ])


def standing() -> np.ndarray:
    """The joint angles of standing upright on the stance foot, both feet flat (see :func:`biped_chain`)."""
    return np.array([0.0, np.pi, 0.0, 0.0, np.pi, 0.0, 0.0])


def foot_points(biped: Biped) -> dict[str, tuple[float, float]]:
    """The heel and the toe in a foot link's frame (along, forward) [m]."""
    f = biped.foot
    return {"heel": (f.ankle_height_m, -f.heel_behind_ankle_m),
            "toe": (f.ankle_height_m, f.length_m - f.heel_behind_ankle_m)}
