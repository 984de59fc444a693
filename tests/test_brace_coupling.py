"""The brace-coupled virtual patient (cogait.patient.brace_coupling): kinematics, a conservative spring, the damper's
velocities, and the patient's dispatch between its two couplings."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.body.anthropometry import Person, leg_segments
from cogait.models.two_link import ankle_position
from cogait.patient.brace_coupling import brace_torque, cuff_kinematics
from cogait.patient.virtual_patient import VirtualPatient, patient_torque

LEG = leg_segments(Person()).pack()
L1, L2 = LEG[1], LEG[5]
THIGH_CUFF, SHANK_CUFF = 0.5 * L1, 0.5 * L2
RNG = np.random.default_rng(3)
POSES = RNG.uniform([-0.3, 0.0], [0.6, 1.2], size=(6, 2))


def _cuffs(q):
    """The cuffs' positions written out from the segments' directions (thigh at q1, shank at q1 - q2 from down)."""
    thigh = np.array([np.sin(q[0]), -np.cos(q[0])])
    shank = np.array([np.sin(q[0] - q[1]), -np.cos(q[0] - q[1])])
    return THIGH_CUFF * thigh, L1 * thigh + SHANK_CUFF * shank


def _energy(q, q_des, kt, ks):
    t, s = _cuffs(q)
    dt_, ds = _cuffs(q_des)
    return 0.5 * kt * np.sum((t - dt_) ** 2) + 0.5 * ks * np.sum((s - ds) ** 2)


def test_shank_cuff_at_the_shank_end_is_the_ankle():
    """A shank cuff at the shank's full length sits at two_link's ankle, with its Jacobian's columns."""
    for q1, q2 in POSES:
        k = cuff_kinematics(q1, q2, L1, THIGH_CUFF, L2)
        np.testing.assert_allclose(k[4:6], ankle_position(q1, q2, LEG), atol=1e-15)


@pytest.mark.parametrize("pose", range(len(POSES)))
def test_brace_springs_are_minus_the_gradient_of_their_energy(pose):
    """Without damping, the braces' torque is -dV/dq of V = sum K |x_b(q) - x_b(q_des)|^2 / 2 (central differences)."""
    q = POSES[pose]
    q_des = q + RNG.uniform(-0.2, 0.2, size=2)
    kt, ks = 400.0, 250.0
    tau = brace_torque(q_des[0], q_des[1], 0.0, 0.0, q[0], q[1], 0.0, 0.0, L1, THIGH_CUFF, SHANK_CUFF, kt, ks, 0.0,
                       0.0)
    h = 1e-6
    grad = [(_energy(q + e, q_des, kt, ks) - _energy(q - e, q_des, kt, ks)) / (2 * h) for e in np.eye(2) * h]
    np.testing.assert_allclose(tau, -np.array(grad), rtol=1e-7, atol=1e-9)


def test_brace_dampers_act_on_the_cuffs_velocities():
    """The dampers' force is D (x_b(q_des)' - x_b(q)') with the cuffs' velocities from differentiating their
    positions along a motion; its torque is J(q)^T of it (virtual power: tau . q_dot = F . x_dot)."""
    q, q_des = np.array([0.2, 0.5]), np.array([0.1, 0.7])
    qd, qd_des = np.array([1.3, -2.1]), np.array([0.4, 1.5])
    dt_, ds = 7.0, 11.0
    tau = np.array(brace_torque(q_des[0], q_des[1], qd_des[0], qd_des[1], q[0], q[1], qd[0], qd[1], L1, THIGH_CUFF,
                                SHANK_CUFF, 0.0, 0.0, dt_, ds))
    h = 1e-6

    def velocity(p, v):
        return [(a - b) / (2 * h) for a, b in zip(_cuffs(p + h * v), _cuffs(p - h * v), strict=True)]

    (vt, vs), (vt_des, vs_des) = velocity(q, qd), velocity(q_des, qd_des)
    forces = (dt_ * (vt_des - vt), ds * (vs_des - vs))
    np.testing.assert_allclose(tau @ qd, forces[0] @ vt + forces[1] @ vs, rtol=1e-7)
    # the thigh's damper alone loads the hip only
    thigh_only = brace_torque(q_des[0], q_des[1], qd_des[0], qd_des[1], q[0], q[1], qd[0], qd[1], L1, THIGH_CUFF,
                              SHANK_CUFF, 0.0, 0.0, dt_, 0.0)
    assert thigh_only[1] == 0.0 and thigh_only[0] != 0.0


def test_patient_torque_follows_the_coupling():
    """The packed patient's torque is the joint springs' for coupling "joint" and the braces' for "brace" (the
    other coupling's gains packed as zero), and nothing where the patient is where it wants to be."""
    q, qd, des, desd = (0.3, 0.4), (0.5, -1.0), (0.25, 0.6), (0.2, 0.1)
    joint = VirtualPatient(coupling="joint")
    tau = patient_torque(*des, *desd, *q, *qd, joint.pack(2.0), LEG)
    want = (150.0 * (des[0] - q[0]) + 5.0 * (desd[0] - qd[0]), 80.0 * (des[1] - q[1]) + 2.5 * (desd[1] - qd[1]))
    np.testing.assert_allclose(tau, want, rtol=1e-12)
    brace = VirtualPatient(coupling="brace")
    tau = patient_torque(*des, *desd, *q, *qd, brace.pack(2.0), LEG)
    want = brace_torque(*des, *desd, *q, *qd, L1, THIGH_CUFF, SHANK_CUFF, 300.0, 300.0, 10.0, 10.0)
    np.testing.assert_allclose(tau, want, rtol=1e-12)
    np.testing.assert_allclose(patient_torque(*q, *qd, *q, *qd, brace.pack(2.0), LEG), 0.0, atol=1e-12)


def test_default_braces_stiffen_the_hip_like_the_joint_springs():
    """Linearised at the straight leg, the default braces' hip stiffness is within 10 % of the joint springs' 150 N
    m/rad (the rule that set them), the knee's a tenth of it, and the matrix is symmetric positive definite."""
    packed = VirtualPatient(coupling="brace").pack(2.0)
    h = 1e-6
    stiffness = np.empty((2, 2))
    for j, e in enumerate(np.eye(2) * h):
        up = patient_torque(0.0, 0.0, 0.0, 0.0, *e, 0.0, 0.0, packed, LEG)
        down = patient_torque(0.0, 0.0, 0.0, 0.0, *(-e), 0.0, 0.0, packed, LEG)
        stiffness[:, j] = -(np.array(up) - np.array(down)) / (2 * h)
    np.testing.assert_allclose(stiffness, stiffness.T, rtol=1e-6)
    assert np.all(np.linalg.eigvalsh(stiffness) > 0.0)
    assert stiffness[0, 0] == pytest.approx(150.0, rel=0.1)
    assert 0.05 < stiffness[1, 1] / stiffness[0, 0] < 0.2


def test_brace_patient_rejects_bad_values():
    """Unknown couplings, negative brace gains and cuffs off their segment are ConfigErrors."""
    from cogait.errors import ConfigError

    for bad in ({"coupling": "elbow"}, {"shank_brace_stiffness_n_per_m": -1.0}, {"thigh_cuff_fraction": 0.0},
                {"shank_cuff_fraction": 1.5}, {"thigh_brace_damping_n_s_per_m": -2.0}):
        with pytest.raises(ConfigError):
            VirtualPatient(**bad)


def test_each_couplings_fields_are_the_patients_and_the_other_is_unused():
    """COUPLING_FIELDS names VirtualPatient fields; a patient's unused fields are exactly the other coupling's."""
    import dataclasses

    from cogait.patient.virtual_patient import COUPLING_FIELDS

    names = {f.name for f in dataclasses.fields(VirtualPatient)}
    assert all(fields <= names for fields in COUPLING_FIELDS.values())
    assert VirtualPatient(coupling="joint").unused_fields() == COUPLING_FIELDS["brace"]
    assert VirtualPatient(coupling="brace").unused_fields() == COUPLING_FIELDS["joint"]
