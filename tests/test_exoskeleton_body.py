"""The exoskeleton's body (cogait.devices.exoskeleton.body): Table I's masses and lengths, Winter's split of
leg+foot, and the seven-link chain standing upright, its centre of mass and its dynamics' invariants."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.devices.exoskeleton.body import (
    LINKS,
    TABLE1_ORTHOSIS,
    TABLE1_PATIENT,
    biped_chain,
    foot_points,
    standing,
    table1_biped,
)
from cogait.models import planar_chain as pc


@pytest.fixture(scope="module")
def biped():
    return table1_biped()


def test_each_limb_is_table1s_orthosis_plus_patient(biped):
    """Thigh, leg+foot (shank and foot together) and torso carry Table I's orthosis and patient masses, 89.8 kg in
    all, and the leg is Table I's 0.39 + 0.49 m from hip to sole."""
    assert biped.thigh.mass_kg == pytest.approx(TABLE1_ORTHOSIS["thigh"][0] + TABLE1_PATIENT["thigh"][0])
    assert biped.shank.mass_kg + biped.foot.mass_kg == pytest.approx(
        TABLE1_ORTHOSIS["leg_foot"][0] + TABLE1_PATIENT["leg_foot"][0])
    assert biped.trunk.mass_kg == pytest.approx(TABLE1_ORTHOSIS["torso"][0] + TABLE1_PATIENT["torso"][0])
    assert biped.mass_kg == pytest.approx(85.0 + 2 * (0.95 + 0.72) + 1.49)
    assert biped.leg_length_m == pytest.approx(0.39 + 0.49)


def test_the_patients_leg_foot_splits_in_winters_proportion(biped):
    """The patient's 5.2 kg leg+foot splits 0.0465 : 0.0145 (Winter's Leg and Foot), the orthosis's all on the
    shank."""
    patient_foot = biped.foot.mass_kg
    assert patient_foot / TABLE1_PATIENT["leg_foot"][0] == pytest.approx(0.0145 / 0.061)


def test_standing_upright_the_feet_are_flat_the_hip_over_the_ankle(biped):
    """In the standing posture the hip is straight above the stance ankle at the leg's length less the ankle's
    height, the swing ankle beside the stance one, both soles level with the ground, and the whole body's centre of
    mass 0.9-1.1 m above the sole (55-60 % of 1.74 m is 0.96-1.04 m)."""
    links, q, root = biped_chain(biped), standing(), np.zeros(2)
    _, joints = pc.link_frames(q, links, root)
    ankle = biped.foot.ankle_height_m
    hip = joints[LINKS.index("trunk")]
    assert hip == pytest.approx((0.0, biped.leg_length_m - ankle), abs=1e-12)
    assert joints[LINKS.index("swing_foot")] == pytest.approx((0.0, 0.0), abs=1e-12)
    for link in (LINKS.index("stance_foot"), LINKS.index("swing_foot")):
        for along, forward in foot_points(biped).values():
            assert pc.point_position(q, links, root, link, along, forward)[1] == pytest.approx(-ankle, abs=1e-12)
    _, com_z, _ = pc.center_of_mass(q, links, root)
    assert 0.9 <= com_z + ankle <= 1.1


def test_standing_still_needs_only_gravity_and_the_mass_matrix_is_spd(biped):
    """Standing still, the torques are G(q) alone, the swing foot's torque is its own weight's moment about its
    ankle, and M is symmetric positive definite."""
    links, q = biped_chain(biped), standing()
    tau = pc.inverse_dynamics(q, np.zeros(7), np.zeros(7), links, np.zeros(2), 9.81)
    np.testing.assert_allclose(tau, pc.gravity_vector(q, links, 9.81), atol=1e-12)
    f = biped.foot
    assert tau[LINKS.index("swing_foot")] == pytest.approx(
        f.mass_kg * 9.81 * (f.com_from_heel_m - f.heel_behind_ankle_m), rel=1e-12)
    m = pc.mass_matrix(q, links)
    assert np.allclose(m, m.T) and np.linalg.eigvalsh(m).min() > 0.0
