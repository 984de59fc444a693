"""The seed's open-loop protocol for the inverse and direct laws (cogait.devices.lokomat.open_loop)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.config import LokomatConfig, seed_adaptation
from cogait.devices.lokomat.open_loop import interaction_torque, simulate_open_loop
from cogait.devices.lokomat.trial import LokomatTrial
from cogait.gait.nominal import NominalGait
from cogait.patient.virtual_patient import VirtualPatient

FIG5 = TrajectoryParams.from_degrees(a1=1.05, c1=1.0, d1=-4.0, a2=0.95, c2=1.0, d2=-4.0)


def test_interaction_torque_is_the_spring_on_an_offset():
    """A patient wanting only other offsets pushes with K * (d_des - d_ref) all stride long (closed form)."""
    patient = VirtualPatient(desired=TrajectoryParams.from_degrees(d1=-4.0, d2=3.0), hip_damping_nm_s_per_rad=7.0)
    config = LokomatConfig(patient=patient)
    gait = NominalGait()
    times = (np.arange(100) + 0.5) * 0.02
    tau = interaction_torque(config, gait, TrajectoryParams().pack(), times, 2.0, LokomatTrial(config).world.legs[0])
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


def test_stride_map_jacobian_is_the_impedance_law_closed_form():
    """For the impedance law the offsets' stride map is d_next = d + w K_patient (d_des - d) / K (closed form), so
    d d_next / d d = 1 - w K_patient / K."""
    from cogait.devices.lokomat.gains import ImpedanceGains
    from cogait.devices.lokomat.open_loop import stride_map_jacobian

    config = LokomatConfig(algorithm="impedance", patient=VirtualPatient())
    jacobian = stride_map_jacobian(config, TrajectoryParams().pack())
    w = config.adaptation_settings().extent_w
    want = 1.0 - w * np.array([150.0, 80.0]) / ImpedanceGains().stiffness()
    np.testing.assert_allclose(jacobian[[2, 5], [2, 5]], want, rtol=1e-6)


def test_seed_inverse_law_has_a_growing_knee_mode_only_with_inertia():
    """At the desired gait the seed's inverse law's stride map (open loop) has an eigenvalue above one when a2 and d2
    are fitted together with eq. (7)'s full model, none when a2 alone is fitted or with the quasi-static part."""
    import dataclasses

    from cogait.adaptation.jezernik2004.bounds import ParameterBounds
    from cogait.devices.lokomat.open_loop import stride_map_jacobian

    held, zero = (1.0, 1.0), (0.0, 0.0)
    knee_only = {"hip_a": held, "hip_c": held, "knee_c": held, "hip_d_deg": zero}
    a2_only = knee_only | {"knee_d_deg": zero}

    def largest(bounds: dict, torque_model: str) -> float:
        settings = dataclasses.replace(seed_adaptation("inverse"), torque_model=torque_model,
                                       bounds=ParameterBounds(**bounds))
        config = LokomatConfig(algorithm="inverse", patient=VirtualPatient(), adaptation=settings)
        return np.max(np.abs(np.linalg.eigvals(stride_map_jacobian(config, TrajectoryParams().pack(), 1e-6))))

    assert largest(knee_only, "full") > 1.005
    assert largest(a2_only, "full") < 0.99
    assert largest(knee_only, "quasi_static") < 0.95
    assert largest({}, "quasi_static") < 0.95
