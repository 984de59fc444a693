"""Rigid segments and anthropometric tables (cogait.body)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogait.body.anthropometry import (
    Person,
    leg_segments,
    radius_of_gyration_m,
    scattered,
    seed_rule_leg_segments,
)
from cogait.body.segments import LegSegments, Segment
from cogait.errors import ConfigError

PAIRS = [
    (Segment(4.5, 0.43, 0.20, 0.08), Segment(7.5, 0.43, 0.186, 0.144)),
    (Segment(2.5, 0.43, 0.20, 0.04), Segment(4.575, 0.43, 0.261, 0.147)),
    (Segment(1.0, 0.5, 0.0, 0.0), Segment(3.0, 0.5, 0.5, 0.01)),
    (Segment(0.0, 0.4, 0.1, 0.0), Segment(2.0, 0.4, 0.3, 0.02)),
]
pairs = pytest.mark.parametrize("a, b", PAIRS)


@pairs
def test_combined_conserves_mass_and_gives_mass_weighted_com(a, b):
    """combined_with sums the masses and puts the CoM at the mass-weighted mean of the two CoMs."""
    c = a.combined_with(b)
    assert c.mass_kg == pytest.approx(a.mass_kg + b.mass_kg, rel=1e-15)
    expected_com = (a.mass_kg * a.com_from_proximal_m + b.mass_kg * b.com_from_proximal_m) / (a.mass_kg
                                                                                              + b.mass_kg)
    assert c.com_from_proximal_m == pytest.approx(expected_com, rel=1e-14)
    assert c.length_m == a.length_m


@pairs
def test_combined_inertia_about_joint_is_sum(a, b):
    """combined_with obeys the parallel-axis theorem: I + m r^2 about the joint = sum_i (I_i + m_i r_i^2)."""
    c = a.combined_with(b)
    about_joint = sum(s.inertia_com_kgm2 + s.mass_kg * s.com_from_proximal_m**2 for s in (a, b))
    assert c.inertia_com_kgm2 + c.mass_kg * c.com_from_proximal_m**2 == pytest.approx(about_joint, rel=1e-13)
    assert c.inertia_com_kgm2 >= a.inertia_com_kgm2 + b.inertia_com_kgm2 - 1e-15


@pairs
def test_combined_is_symmetric_in_mass_properties(a, b):
    """The union's mass, CoM and inertia do not depend on the order of the two segments."""
    ab, ba = a.combined_with(b), b.combined_with(a)
    assert ab.mass_kg == pytest.approx(ba.mass_kg, rel=1e-15)
    assert ab.com_from_proximal_m == pytest.approx(ba.com_from_proximal_m, rel=1e-14)
    assert ab.inertia_com_kgm2 == pytest.approx(ba.inertia_com_kgm2, rel=1e-13)


def test_combined_point_masses_inertia():
    """Two point masses m at 0 and 1 m combine to 2m at 0.5 m with inertia 2 m 0.5^2 about their CoM."""
    c = Segment(1.5, 1.0, 0.0, 0.0).combined_with(Segment(1.5, 1.0, 1.0, 0.0))
    assert (c.mass_kg, c.com_from_proximal_m) == (3.0, 0.5)
    assert c.inertia_com_kgm2 == pytest.approx(2 * 1.5 * 0.25, rel=1e-15)


def test_leg_combined_segment_wise():
    """LegSegments.combined_with combines thigh with thigh and shank with shank, keeping gravity."""
    a = LegSegments(PAIRS[0][0], PAIRS[1][0], gravity_m_s2=9.7)
    b = LegSegments(PAIRS[0][1], PAIRS[1][1])
    c = a.combined_with(b)
    assert c.thigh == PAIRS[0][0].combined_with(PAIRS[0][1])
    assert c.shank == PAIRS[1][0].combined_with(PAIRS[1][1])
    assert c.gravity_m_s2 == 9.7
    np.testing.assert_array_equal(c.pack()[[0, 4, 8]], [c.thigh.mass_kg, c.shank.mass_kg, 9.7])


@pytest.mark.parametrize("mass, height", [(75.0, 1.75), (50.0, 1.55), (110.0, 1.95)])
def test_winter_leg_segments(mass, height):
    """Winter Table 4.1: thigh 0.100 M, foot+leg 0.061 M; Drillis-Contini lengths 0.245 H and 0.246 H;
    CoM 0.433 / 0.606 of the length from the proximal joint; radius of gyration 0.323 / 0.416 of it."""
    leg = leg_segments(Person(mass, height))
    assert leg.thigh.mass_kg == pytest.approx(0.100 * mass, rel=1e-12)
    assert leg.shank.mass_kg == pytest.approx(0.061 * mass, rel=1e-12)
    assert leg.thigh.length_m == pytest.approx(0.245 * height, rel=1e-12)
    assert leg.shank.length_m == pytest.approx(0.246 * height, rel=1e-12)
    assert leg.thigh.com_from_proximal_m == pytest.approx(0.433 * 0.245 * height, rel=1e-12)
    assert leg.shank.com_from_proximal_m == pytest.approx(0.606 * 0.246 * height, rel=1e-12)
    assert radius_of_gyration_m(leg.thigh) == pytest.approx(0.323 * 0.245 * height, rel=1e-12)
    assert radius_of_gyration_m(leg.shank) == pytest.approx(0.416 * 0.246 * height, rel=1e-12)
    assert leg.gravity_m_s2 == pytest.approx(9.81)


def test_winter_75kg_numbers():
    """A 75 kg, 1.75 m person: thigh 7.5 kg, shank+foot 4.575 kg, thigh 0.42875 m, shank 0.4305 m."""
    p = leg_segments(Person(75.0, 1.75)).pack()
    np.testing.assert_allclose(p[[0, 1, 4, 5]], [7.5, 0.42875, 4.575, 0.4305], rtol=1e-12)


@pytest.mark.parametrize("mass", [45.0, 75.0, 120.0])
def test_seed_rule_masses(mass):
    """The seed's rule (Jezernik 2004, II-B): thigh 10.6 %, shank 6.4 % of body mass."""
    leg = seed_rule_leg_segments(Person(mass, 1.75))
    assert leg.thigh.mass_kg == pytest.approx(0.106 * mass, rel=1e-12)
    assert leg.shank.mass_kg == pytest.approx(0.064 * mass, rel=1e-12)
    winter = leg_segments(Person(mass, 1.75))
    assert leg.thigh.com_from_proximal_m == winter.thigh.com_from_proximal_m
    assert radius_of_gyration_m(leg.shank) == pytest.approx(radius_of_gyration_m(winter.shank), rel=1e-12)


def test_deleva_male_thigh():
    """de Leva Table 4, male thigh: 14.16 % of mass, CoM 40.95 % from the hip, sagittal r_g 32.9 %."""
    person = Person(80.0, 1.80, "M")
    leg = leg_segments(person, table="deleva")
    length = 0.245 * 1.80
    assert leg.thigh.mass_kg == pytest.approx(0.1416 * 80.0, rel=1e-12)
    assert leg.thigh.com_from_proximal_m == pytest.approx(0.4095 * length, rel=1e-12)
    assert radius_of_gyration_m(leg.thigh) == pytest.approx(0.329 * length, rel=1e-12)


@pytest.mark.parametrize("sex, shank_pct, foot_pct, com_pct, rg_pct", [("M", 4.33, 1.37, 43.95, 25.1),
                                                                       ("F", 4.81, 1.29, 43.52, 26.7)])
def test_deleva_shank_with_foot_at_ankle(sex, shank_pct, foot_pct, com_pct, rg_pct):
    """de Leva shank+foot: shank row plus the foot as a point mass at the ankle (parallel-axis union)."""
    mass, height = 70.0, 1.70
    length = 0.246 * height
    leg = leg_segments(Person(mass, height, sex), table="deleva")
    m_s, m_f = shank_pct / 100 * mass, foot_pct / 100 * mass
    r_s = com_pct / 100 * length
    i_s = m_s * (rg_pct / 100 * length) ** 2
    assert leg.shank.mass_kg == pytest.approx(m_s + m_f, rel=1e-12)
    com = (m_s * r_s + m_f * length) / (m_s + m_f)
    assert leg.shank.com_from_proximal_m == pytest.approx(com, rel=1e-12)
    about_knee = i_s + m_s * r_s**2 + m_f * length**2
    assert leg.shank.inertia_com_kgm2 + (m_s + m_f) * com**2 == pytest.approx(about_knee, rel=1e-12)


@pytest.mark.parametrize("kwargs", [
    {"body_mass_kg": 19.9}, {"body_mass_kg": 251.0}, {"body_mass_kg": float("nan")}, {"height_m": 0.99},
    {"height_m": 2.31}, {"height_m": float("inf")}, {"sex": "X"}, {"sex": "m"}, {"body_mass_kg": "heavy"},
])
def test_person_rejects_out_of_range(kwargs):
    """Person rejects a body mass outside [20, 250] kg, a height outside [1, 2.3] m or a sex not M/F."""
    with pytest.raises(ConfigError):
        Person(**kwargs)


def test_person_accepts_range_ends():
    """Person accepts the ends of its ranges and keeps them as given."""
    low, high = Person(20.0, 1.0, "F"), Person(250.0, 2.3, "M")
    assert (low.body_mass_kg, low.height_m, low.sex) == (20.0, 1.0, "F")
    assert (high.body_mass_kg, high.height_m, high.sex) == (250.0, 2.3, "M")


def test_unknown_table_rejected():
    """leg_segments rejects an unknown table name with ConfigError."""
    with pytest.raises(ConfigError):
        leg_segments(Person(), table="dempster")


@pytest.mark.parametrize("kwargs", [{"mass_kg": -1.0}, {"length_m": 0.0}, {"com_from_proximal_m": -0.1},
                                    {"inertia_com_kgm2": float("nan")}])
def test_segment_rejects_bad_values(kwargs):
    """Segment rejects negative mass, CoM or inertia and a non-positive length with ConfigError."""
    args = {"mass_kg": 1.0, "length_m": 0.4, "com_from_proximal_m": 0.2, "inertia_com_kgm2": 0.01}
    with pytest.raises(ConfigError):
        Segment(**(args | kwargs))


def test_scattered_within_spread():
    """scattered scales each segment's mass, CoM and inertia by factors within 1 +- spread, lengths kept."""
    leg = leg_segments(Person())
    rng = np.random.default_rng(5)
    for _ in range(20):
        s = scattered(leg, rng, spread=0.1)
        both = ((s.thigh, leg.thigh), (s.shank, leg.shank))
        ratios = [getattr(new, f) / getattr(old, f) for new, old in both
                  for f in ("mass_kg", "com_from_proximal_m", "inertia_com_kgm2")]
        assert all(0.9 - 1e-12 <= r <= 1.1 + 1e-12 for r in ratios)
        assert (s.thigh.length_m, s.shank.length_m) == (leg.thigh.length_m, leg.shank.length_m)
    assert math.isclose(radius_of_gyration_m(Segment(0.0, 0.4, 0.2, 0.0)), 0.0)
