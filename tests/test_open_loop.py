"""The seed's open-loop protocol for the inverse and direct laws (cogait.devices.lokomat.open_loop)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.config import LokomatConfig, seed_adaptation
from cogait.devices.lokomat.open_loop import interaction_torque, simulate_open_loop
from cogait.gait.nominal import NominalGait
from cogait.patient.virtual_patient import VirtualPatient

FIG5 = TrajectoryParams.from_degrees(a1=1.05, c1=1.0, d1=-4.0, a2=0.95, c2=1.0, d2=-4.0)


def test_interaction_torque_is_the_spring_on_an_offset():
    """A patient wanting only other offsets pushes with K * (d_des - d_ref) all stride long (closed form)."""
    patient = VirtualPatient(desired=TrajectoryParams.from_degrees(d1=-4.0, d2=3.0), hip_damping_nm_s_per_rad=7.0)
    config = LokomatConfig(patient=patient)
    gait = NominalGait()
    times = (np.arange(100) + 0.5) * 0.02
    tau = interaction_torque(config, gait, TrajectoryParams().pack(), times, 2.0)
    np.testing.assert_allclose(tau[:, 0], 150.0 * math.radians(-4.0), rtol=1e-5)  # phase-table accuracy
    np.testing.assert_allclose(tau[:, 1], 80.0 * math.radians(3.0), rtol=1e-5)


@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
def test_cogait_laws_reach_the_desired_gait_on_exact_torques(algorithm):
    """Fed the true spring torque, cogait's laws converge to the patient's gait (their fixed point)."""
    m = simulate_open_loop(LokomatConfig(algorithm=algorithm, patient=VirtualPatient(desired=FIG5))).metrics
    assert m["protocol"] == "open_loop"
    assert m["hip_error_change"] < -0.95 and m["knee_error_change"] < -0.95
    assert m["hip_torque_change"] < -0.95 and m["knee_torque_change"] < -0.95


def test_seed_inverse_law_moves_the_hip_toward_the_desired():
    """The seed's inverse law on its own protocol adapts the hip toward the desired gait (section III-A)."""
    config = LokomatConfig(algorithm="inverse", patient=VirtualPatient(desired=FIG5),
                           adaptation=seed_adaptation("inverse"))
    m = simulate_open_loop(config).metrics
    assert m["hip_error_change"] < -0.3


def test_no_adaptation_before_the_baseline_and_none_never():
    """Parameters stay nominal until the baseline stride, and always with algorithm 'none'."""
    res = simulate_open_loop(LokomatConfig(algorithm="impedance", patient=VirtualPatient(desired=FIG5)))
    np.testing.assert_array_equal(res.params[:30], np.tile(TrajectoryParams().pack(), (30, 1)))
    none = simulate_open_loop(LokomatConfig(algorithm="none", patient=VirtualPatient(desired=FIG5)))
    np.testing.assert_array_equal(none.params, np.tile(TrajectoryParams().pack(), (101, 1)))
    assert none.metrics["hip_torque_change"] == pytest.approx(0.0, abs=1e-12)
