"""The virtual patient's timing and the optional treadmill torque (cogait.patient)."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.body.anthropometry import Person, leg_segments
from cogait.models.two_link import ankle_jacobian, ankle_position
from cogait.patient.stance_load import PrescribedStanceLoad, ground_force
from cogait.patient.virtual_patient import MAX_RATIO, patient_phases

U = np.linspace(0.0, 1.0, 4001)[:-1]


@pytest.mark.parametrize("ratio", [0.5, 0.8, 0.95, 1.0, 1.05, 1.2, 1.6, 2.5, MAX_RATIO, 4.0])
@pytest.mark.parametrize("window", [0.1, 0.2, 0.5])
def test_patient_phase_is_monotone_and_resynchronises(ratio, window):
    """The patient's phase never runs backwards, starts at 0 with slope ratio, and reaches 1 at heel strike."""
    v, dv = patient_phases(U, ratio, window)
    assert np.all(dv >= -1e-12)
    assert np.all(np.diff(v) >= -1e-12)
    assert v[0] == 0.0
    u_end = np.array([1.0 - 1e-9])
    v_end, dv_end = patient_phases(u_end, ratio, window)
    assert v_end[0] == pytest.approx(1.0, abs=1e-6)
    assert dv_end[0] == pytest.approx(min(ratio, MAX_RATIO), rel=1e-6)  # C1 across heel strike


def test_patient_phase_derivative_is_the_slope():
    """dv/du returned with the phase equals the finite-difference slope of v (central differences)."""
    for ratio in (0.8, 1.3):
        v, dv = patient_phases(U, ratio, 0.2)
        slope = np.gradient(v, U)
        np.testing.assert_allclose(dv[2:-2], slope[2:-2], atol=2e-3 * max(1.0, ratio))


def test_ground_force_is_zero_in_swing_and_a_half_sine_in_stance():
    """In stance F_z is the half-sine of the unloaded weight and F_x = -mu F_z; in swing both are zero."""
    load = PrescribedStanceLoad(enabled=True, body_weight_unloading=0.8, stance_fraction=0.6, belt_friction=0.1)
    p = load.pack(75.0, 9.81)
    peak = 0.2 * 75.0 * 9.81
    fx, fz = ground_force(0.3, p)
    assert fz == pytest.approx(peak) and fx == pytest.approx(-0.1 * peak)
    assert ground_force(0.7, p) == (0.0, 0.0)
    assert ground_force(0.3, PrescribedStanceLoad(enabled=False).pack(75.0, 9.81)) == (0.0, 0.0)


def test_treadmill_joint_torque_is_virtual_work():
    """The kernel's J^T F torque does the work F . d(ankle) for a small joint motion (virtual work)."""
    p = leg_segments(Person()).pack()
    q = np.array([0.3, 0.4])
    f = np.array([-20.0, 150.0])
    jx1, jx2, jz1, jz2 = ankle_jacobian(q[0], q[1], p)
    tau = np.array([jx1 * f[0] + jz1 * f[1], jx2 * f[0] + jz2 * f[1]])
    dq = np.array([1e-6, -2e-6])
    before = np.array(ankle_position(q[0], q[1], p))
    after = np.array(ankle_position(q[0] + dq[0], q[1] + dq[1], p))
    assert tau @ dq == pytest.approx(f @ (after - before), rel=1e-5)
