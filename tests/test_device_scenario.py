"""The Lokomat's device (hardware, controller, gains) apart from its scenario (patient, noise, treadmill, seed)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.cli import scenario as toml_scenario
from cogait.devices.lokomat.config import LokomatConfig
from cogait.devices.lokomat.gains import PositionGains
from cogait.devices.lokomat.trial import LokomatTrial
from cogait.errors import ConfigError
from cogait.patient.virtual_patient import VirtualPatient


def _arrays_equal(a, b) -> bool:
    return all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_the_controller_sees_the_device_not_the_simulated_patient():
    """A stiffer, differently scattered patient leaves every controller array as it was; other gains leave every
    world array as it was."""
    base = LokomatConfig(algorithm="inverse")
    other_patient = dataclasses.replace(base, patient=VirtualPatient(hip_stiffness_nm_per_rad=400.0,
                                                                     segment_scatter=0.3), seed=7)
    assert _arrays_equal(LokomatTrial(base).controller, LokomatTrial(other_patient).controller)
    assert not _arrays_equal(LokomatTrial(base).world, LokomatTrial(other_patient).world)
    other_gains = dataclasses.replace(base, position_gains=PositionGains(hip_kp_a_per_rad=300.0))
    assert _arrays_equal(LokomatTrial(base).world, LokomatTrial(other_gains).world)
    assert not _arrays_equal(LokomatTrial(base).controller, LokomatTrial(other_gains).controller)


@pytest.mark.parametrize(("algorithm", "controller"), [("inverse", "position"), ("direct", "position"),
                                                       ("impedance", "impedance"), ("none", "position")])
def test_default_pairing_is_the_seeds(algorithm, controller):
    """Without a controller named, the impedance law runs the impedance controller and the others PD control."""
    config = LokomatConfig(algorithm=algorithm)
    assert config.device.controller == controller


def test_controller_is_chosen_apart_from_the_law(run_trial):
    """With a patient pushing, the inverse law under the soft impedance controller gives way to it more than twice as
    much as under the stiff PD controller (RMS angle minus reference once it acts), and the JSON names it."""
    desired = TrajectoryParams.from_degrees(a1=1.05, d1=-4.0, a2=0.95, d2=-4.0)
    common = {"algorithm": "inverse", "strides": 8, "baseline_strides": 3,
              "patient": VirtualPatient(desired=desired, onset_stride=3)}
    stiff = run_trial(LokomatConfig(**common))
    soft = run_trial(LokomatConfig(controller="impedance", **common))
    acting = stiff.time_s >= 3 * 2.0  # from the patient's onset
    lag = [np.sqrt(np.mean((r.angle_rad[acting] - r.reference_rad[acting]) ** 2)) for r in (stiff, soft)]
    assert lag[1] > 2 * lag[0], lag
    assert (stiff.metrics["controller"], soft.metrics["controller"]) == ("position", "impedance")


def test_scenario_file_names_the_controller():
    """``controller`` in a scenario file picks the controller; an unknown one is refused by name."""
    assert toml_scenario.lokomat_config({"algorithm": "direct", "controller": "impedance"}).controller_kind == \
        "impedance"
    with pytest.raises(ConfigError, match="controller"):
        toml_scenario.lokomat_config({"controller": "pid"})


@pytest.mark.parametrize("controller", ["position", "impedance"])
def test_the_laws_model_the_controller_in_force(controller):
    """The direct and impedance laws see the loop of the controller that runs: its K and D under impedance control;
    under PD control K_T k_m K_P and K_T k_m K_D with K_T averaged over the nominal hip and knee (from the linkages'
    geometry), and the rotor's J_m K_T^2."""
    from cogait.devices.lokomat.simulate import build_law, loop_impedance
    from cogait.gait.nominal import NominalGait

    config = LokomatConfig(algorithm="direct", controller=controller)
    gait = NominalGait(config.stride_period_s)
    stiffness, damping, extra = loop_impedance(config, gait)
    device = config.device
    if controller == "impedance":
        np.testing.assert_array_equal(stiffness, device.impedance_gains.stiffness())
        np.testing.assert_array_equal(damping, device.impedance_gains.damping())
        np.testing.assert_array_equal(extra, 0.0)
    else:
        angles = gait.angles(np.linspace(0.0, gait.stride_period_s, 200, endpoint=False))
        hw, pd = device.hardware, device.position_gains
        k_t = [d.linkage.transmission_gain(angles[:, j]) for j, d in enumerate((hw.hip_drive, hw.knee_drive))]
        per_amp = np.array([k.mean() * 0.06 for k in k_t])  # the default 60 mN m/A motor
        np.testing.assert_allclose(stiffness, per_amp * [pd.hip_kp_a_per_rad, pd.knee_kp_a_per_rad], rtol=1e-12)
        np.testing.assert_allclose(damping, per_amp * [pd.hip_kd_a_s_per_rad, pd.knee_kd_a_s_per_rad], rtol=1e-12)
        np.testing.assert_allclose(extra, [1.4e-5 * np.mean(k**2) for k in k_t], rtol=1e-12)
    law = build_law(config, gait, LokomatTrial(config).model_leg)
    np.testing.assert_array_equal(law.loop_stiffness, stiffness)
    impedance_law = build_law(dataclasses.replace(config, algorithm="impedance"), gait, law.model)
    np.testing.assert_array_equal(impedance_law.stiffness, stiffness)
