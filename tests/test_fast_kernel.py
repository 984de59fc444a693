"""The Lokomat's backends give one trial: the fused kernel, the per-sample composition and the simulated device
stepped one control period at a time (cogait.devices.lokomat.trial)."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.config import LokomatConfig
from cogait.devices.lokomat.simulate import simulate
from cogait.devices.lokomat.trial import CompositionBackend, DeviceBackend
from cogait.patient.stance_load import PrescribedStanceLoad
from cogait.patient.virtual_patient import VirtualPatient

FIG5 = TrajectoryParams.from_degrees(a1=1.05, c1=1.0, d1=-4.0, a2=0.95, c2=1.0, d2=-4.0)
SLOWER = TrajectoryParams.from_degrees(a1=0.95, c1=1.05, d1=3.0, a2=1.05, c2=1.05, d2=2.0)
COLUMNS = ("hip_error_change", "knee_error_change", "hip_torque_change", "knee_torque_change")


def _config(algorithm: str, treadmill: bool, strides: int = 40, onset: int = 10, desired=FIG5,
            coupling: str = "joint") -> LokomatConfig:
    return LokomatConfig(algorithm=algorithm, strides=strides, baseline_strides=onset,
                         patient=VirtualPatient(desired=desired, onset_stride=onset, coupling=coupling),
                         treadmill=PrescribedStanceLoad(enabled=treadmill))


def _assert_same_trial(a, b, rtol=1e-9):
    assert a.record.shape == b.record.shape
    scale = np.max(np.abs(a.record), axis=0)
    assert np.all(np.abs(a.record - b.record) <= rtol * scale), np.max(np.abs(a.record - b.record) / scale)
    np.testing.assert_allclose(b.params, a.params, rtol=rtol)
    for col in COLUMNS:
        assert b.metrics[col] == pytest.approx(a.metrics[col], rel=rtol), col


@pytest.mark.parametrize("treadmill", [False, True], ids=["no_treadmill", "treadmill"])
@pytest.mark.parametrize("algorithm", ["inverse", "direct", "impedance"])
def test_fused_kernel_equals_the_composition_on_whole_trials(algorithm, treadmill, run_trial):
    """The fused kernel and the per-sample composition give the same trial (record, parameters, metrics) to 1e-9."""
    config = _config(algorithm, treadmill)
    fused = run_trial(config)
    assert fused.metrics["hip_error_change"] < -0.5  # the trial adapted: agreeing results are informative
    _assert_same_trial(fused, simulate(config, backend=CompositionBackend))


@pytest.mark.parametrize("algorithm", ["inverse", "impedance"])
def test_fused_kernel_equals_the_composition_with_a_brace_coupled_patient(algorithm, run_trial):
    """With the patient pushing at the braces, the fused kernel and the composition give the same trial to 1e-9."""
    config = _config(algorithm, True, coupling="brace")
    fused = run_trial(config)
    assert fused.metrics["hip_error_change"] < -0.3
    _assert_same_trial(fused, simulate(config, backend=CompositionBackend))


def test_composition_runs_until_the_heel_strike_of_a_slower_reference(run_trial):
    """With c > 1 strides take more samples than the nominal 2000 (and the buffers must hold them); the composition,
    stepping until its heel-strike event, still gives the fused kernel's trial."""
    config = _config("impedance", False, strides=40, desired=SLOWER)
    fused = run_trial(config)
    assert fused.params[-1, 1] > 1.02
    _assert_same_trial(fused, simulate(config, backend=CompositionBackend))


@pytest.mark.parametrize("algorithm", ["inverse", "impedance"])
def test_device_stepped_one_period_at_a_time_gives_the_stride_kernels_trial(algorithm, run_trial):
    """The simulated Lokomat and its controller, stepped one control period at a time from Python (read sensors,
    command, write, step) for a whole trial, give the fused kernel's result to 1e-9."""
    config = _config(algorithm, True, strides=16, onset=5)
    _assert_same_trial(run_trial(config), simulate(config, backend=DeviceBackend))


def test_the_simulated_device_and_its_controller_have_the_runtime_interfaces():
    """SimulatedLokomat offers the Device interface and LokomatController the Controller one; disabled, the device's
    drives get no current whatever is commanded."""
    from cogait.control.base import Controller
    from cogait.devices.base import Device
    from cogait.devices.lokomat.device import LokomatController, SimulatedLokomat
    from cogait.devices.lokomat.trial import LokomatTrial

    trial = LokomatTrial(_config("impedance", False, strides=2, onset=1))
    params = TrajectoryParams().pack()
    device = SimulatedLokomat(trial, params)
    controller = LokomatController(trial, device.controller_start())
    assert isinstance(device, Device) and isinstance(controller, Controller)
    device.start_stride(trial.samples_in(params), False, np.zeros((2, 2)))
    controller.start_stride(trial.samples_in(params), 200, params, params)
    command = controller.command(device.read_sensors())
    assert np.all(np.isfinite(command)) and np.any(command != 0.0)
    n = trial.samples_in(params)

    def one_period(enabled: bool, current: np.ndarray) -> np.ndarray:
        d = SimulatedLokomat(trial, params)
        if enabled:
            d.enable()
        d.start_stride(n, False, np.zeros((2, 2)))
        d.write_command(current)
        d.step()
        return d.read_sensors()["angle"]

    disabled = one_period(False, command)
    np.testing.assert_array_equal(disabled, one_period(True, np.zeros((2, 2))))
    assert not np.array_equal(disabled, one_period(True, command))
