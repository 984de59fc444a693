"""The bilateral Lokomat closed loop (cogait.devices.lokomat): kernel, sensors, protocol, adaptation."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.config import LokomatConfig, default_adaptation
from cogait.devices.lokomat.gains import ImpedanceGains
from cogait.devices.lokomat.scenario import SensorNoise
from cogait.devices.lokomat.simulate import simulate
from cogait.gait.nominal import NominalGait, fourier_series
from cogait.gait.phase_table import TABLE_SIZE, interpolate, phase_table
from cogait.patient.stance_load import PrescribedStanceLoad
from cogait.patient.virtual_patient import VirtualPatient
from cogait.units import RAD_PER_DEG

ADAPTING = ("inverse", "direct", "impedance")
COLUMNS = ("hip_error_change", "knee_error_change", "hip_torque_change", "knee_torque_change")
NO_NOISE = SensorNoise(angle_sd_deg=0.0, force_sd_n=0.0)
HIP = [0, 2]  # right and left hip columns of the (T, 4) record arrays


#: The desired gait of the seed's Fig. 5 example.
FIG5 = TrajectoryParams.from_degrees(a1=1.05, c1=1.0, d1=-4.0, a2=0.95, c2=1.0, d2=-4.0)


def _fig5_config(algorithm: str, **kwargs) -> LokomatConfig:
    return LokomatConfig(algorithm=algorithm, patient=VirtualPatient(desired=FIG5), **kwargs)


def _short_config(algorithm: str, desired: TrajectoryParams, strides: int = 12, onset: int = 4,
                  coupling: str = "joint", **kwargs) -> LokomatConfig:
    """A short trial: passive for ``onset`` strides (the baseline), then the patient acts and adaptation runs."""
    return LokomatConfig(algorithm=algorithm, strides=strides, baseline_strides=onset,
                         patient=VirtualPatient(desired=desired, onset_stride=onset, coupling=coupling), **kwargs)


# --- MuJoCo as the plant: a second implementation of the orthosis + leg dynamics ---------------------------------

@pytest.fixture(scope="module")
def mujoco_backend(benchmark_module):
    """benchmarks/mujoco_baseline.py's MujocoBackend."""
    return benchmark_module("mujoco_baseline").MujocoBackend


@pytest.mark.parametrize(("algorithm", "feedforward", "noise", "coupling"),
                         [("impedance", True, NO_NOISE, "joint"), ("impedance", False, NO_NOISE, "joint"),
                          ("inverse", True, NO_NOISE, "joint"), ("impedance", True, SensorNoise(), "joint"),
                          ("inverse", True, NO_NOISE, "brace")],
                         ids=["impedance", "impedance_no_feedforward", "inverse", "impedance_noisy", "inverse_brace"])
def test_kernel_matches_mujoco_as_the_plant(algorithm, feedforward, noise, coupling, run_trial, mujoco_backend):
    """With MuJoCo integrating the same legs (the drives' rotor inertia as armature) under the same controller, sensor
    and patient steps, the trial is the kernel's: angles within 1e-9 deg RMS, parameters and metrics within 1e-9."""
    config = _short_config(algorithm, FIG5, coupling=coupling, noise=noise,
                           impedance_gains=ImpedanceGains(model_feedforward=feedforward))
    kernel = run_trial(config)
    mujoco = simulate(config, backend=mujoco_backend)
    assert mujoco.record.shape == kernel.record.shape
    angle_rms_deg = np.degrees(np.sqrt(np.mean((kernel.angle_rad - mujoco.angle_rad) ** 2, axis=0)))
    assert np.all(angle_rms_deg < 1e-9), angle_rms_deg
    torque_rms = np.sqrt(np.mean((kernel.active_torque_nm - mujoco.active_torque_nm) ** 2, axis=0))
    assert np.all(torque_rms < 1e-8), torque_rms
    np.testing.assert_allclose(kernel.params, mujoco.params, rtol=1e-9)
    # the adaptation has done something in these strides, so agreeing metrics are informative
    assert kernel.metrics["hip_error_change"] < -0.3
    for col in COLUMNS:
        assert kernel.metrics[col] == pytest.approx(mujoco.metrics[col], rel=1e-9, abs=1e-12), col


def test_mujoco_backend_refuses_what_it_does_not_model(mujoco_backend):
    """The MuJoCo plant applies no treadmill load and steps once per sample: other trials are refused by name."""
    backend = mujoco_backend
    from cogait.errors import ConfigError

    with pytest.raises(ConfigError, match="treadmill.enabled"):
        simulate(_short_config("impedance", FIG5, treadmill=PrescribedStanceLoad(enabled=True)), backend=backend)
    with pytest.raises(ConfigError, match="substeps"):
        simulate(_short_config("impedance", FIG5, substeps=2), backend=backend)


# --- integration, reproducibility, noise ------------------------------------------------------------------------

@pytest.mark.parametrize("algorithm", ["none", "impedance"])  # PD and impedance control
def test_plant_integration_converges_first_order(algorithm, run_trial):
    """Semi-implicit Euler substeps converge at first order: the angle error vs 32 substeps halves per doubling."""
    runs = {n: run_trial(_short_config(algorithm, FIG5, strides=6, onset=3, noise=NO_NOISE, substeps=n))
            for n in (1, 2, 4, 32)}
    ref = runs[32].angle_rad
    err = {n: np.sqrt(np.mean((runs[n].angle_rad - ref) ** 2)) for n in (1, 2, 4)}
    assert np.degrees(err[1]) < 0.05
    # exact first order against a finer reference: e(n) ~ C (1/n - 1/32)
    expected = (1 / 1 - 1 / 32) / (1 / 2 - 1 / 32), (1 / 2 - 1 / 32) / (1 / 4 - 1 / 32)
    for got, want in zip((err[1] / err[2], err[2] / err[4]), expected, strict=True):
        assert got == pytest.approx(want, rel=0.25)


def test_treadmill_without_load_is_bit_identical_to_none(run_trial):
    """An enabled treadmill that carries nothing (unloading 1.0) leaves the trial bit-identical to no treadmill."""
    plain = run_trial(_short_config("impedance", FIG5))
    unloaded = run_trial(_short_config("impedance", FIG5,
                                       treadmill=PrescribedStanceLoad(enabled=True, body_weight_unloading=1.0)))
    np.testing.assert_array_equal(unloaded.record, plain.record)
    np.testing.assert_array_equal(unloaded.params, plain.params)


def test_same_seed_is_bit_identical(run_trial):
    """The same config and seed give bit-identical records, parameters and metrics (no hidden state)."""
    config = _fig5_config("impedance", seed=3)
    a = run_trial(config)
    b = simulate(config)
    np.testing.assert_array_equal(a.record, b.record)
    np.testing.assert_array_equal(a.params, b.params)
    np.testing.assert_array_equal(a.z_factors, b.z_factors)
    for key, value in a.metrics.items():
        if key not in ("wall_s", "real_time_factor", "adaptation_ms_per_stride", "compile_s"):
            assert b.metrics[key] == value, key


def test_other_seed_changes_noise_not_conclusions(run_trial):
    """Another seed draws other noise (the record differs) but the Table I conclusions stay (metrics within 0.1)."""
    a = run_trial(_fig5_config("impedance", seed=3))
    b = run_trial(_fig5_config("impedance", seed=4))
    assert not np.array_equal(a.record, b.record)
    for col in COLUMNS:
        assert a.metrics[col] == pytest.approx(b.metrics[col], abs=0.1), col
        assert b.metrics[col] < -0.5, col


def test_default_sensor_noise_is_nonzero_and_realistic(run_trial):
    """Default noise is nonzero and shows in the record: noisy minus noise-free angles have RMS ~ 0.05 deg."""
    default = SensorNoise()
    assert default.angle_sd_deg > 0.0 and default.force_sd_n > 0.0
    assert LokomatConfig().noise == default
    patient = VirtualPatient(onset_stride=3)
    noisy = run_trial(LokomatConfig(algorithm="none", strides=6, patient=patient, baseline_strides=3))
    clean = run_trial(LokomatConfig(algorithm="none", strides=6, patient=patient, baseline_strides=3,
                                    noise=NO_NOISE))
    rms_deg = np.degrees(np.sqrt(np.mean((noisy.angle_rad - clean.angle_rad) ** 2, axis=0)))
    np.testing.assert_allclose(rms_deg, default.angle_sd_deg, rtol=0.25)


def test_phase_table_matches_fourier_series():
    """Interpolating the phase table gives phi and its three phase derivatives within 1e-5 of their range."""
    coeffs = NominalGait().pack()
    table = phase_table(coeffs)
    assert table.shape == (TABLE_SIZE + 1, 8)
    np.testing.assert_allclose(table[-1], table[0], rtol=1e-12, atol=1e-12)  # periodic
    rng = np.random.default_rng(0)
    for u in rng.uniform(0.0, 1.0, 400):
        i, w = interpolate(table, u)
        assert 0 <= i < TABLE_SIZE and 0.0 <= w <= 1.0
        value = (1.0 - w) * table[i] + w * table[i + 1]
        for joint in range(2):
            f, df, d2f, d3f = fourier_series(u, coeffs[joint])
            columns = [3 * joint, 3 * joint + 1, 3 * joint + 2, 6 + joint]
            got = value[columns]
            span = np.ptp(table[:, columns], axis=0)
            np.testing.assert_array_less(np.abs(got - [f, df, d2f, d3f]), 1e-5 * span)


# --- the protocol: passive patient, no adaptation, the sign of eq. (4) ---------------------------------------------

_PASSIVE_WARNINGS = pytest.mark.filterwarnings(  # torque-change metrics of a trial without onset are NaN
    "ignore:Mean of empty slice:RuntimeWarning", "ignore:invalid value encountered:RuntimeWarning")


@_PASSIVE_WARNINGS
@pytest.mark.parametrize("algorithm", ADAPTING)
def test_passive_patient_leaves_parameters_nominal(algorithm, run_trial):
    """Without noise, a patient who never acts has zero active torque, zero estimates, and nominal parameters."""
    config = LokomatConfig(algorithm=algorithm, strides=45, noise=NO_NOISE,
                           patient=VirtualPatient(desired=FIG5, onset_stride=1000))
    result = run_trial(config)
    assert np.all(result.active_torque_nm == 0.0)
    assert np.all(result.active_torque_rms_nm == 0.0)
    # the strides are periodic only up to the decay of the start-up transient (~1e-9 N m here)
    assert result.estimate_rms_nm.max() < 1e-6  # N m: the estimator sees no active torque
    np.testing.assert_allclose(result.params, np.tile(TrajectoryParams().pack(), (46, 1)), rtol=0, atol=1e-7)


@_PASSIVE_WARNINGS
@pytest.mark.parametrize("algorithm", ADAPTING)
def test_passive_patient_noise_only_jitters_parameters(algorithm, run_trial):
    """With default sensor noise a passive patient's parameters only jitter: 30 adapting strides stay within
    0.05 of nominal a, c and 1 deg of nominal d."""
    config = LokomatConfig(algorithm=algorithm, strides=60, patient=VirtualPatient(desired=FIG5, onset_stride=1000))
    result = run_trial(config)
    assert np.all(result.active_torque_nm == 0.0)
    drift = np.abs(result.params - TrajectoryParams().pack())
    assert drift[:, [0, 1, 3, 4]].max() < 0.05  # a and c
    assert drift[:, [2, 5]].max() < 1.0 * RAD_PER_DEG  # d


def test_no_adaptation_keeps_parameters_and_torque(run_trial):
    """algorithm 'none' never changes the parameters, fits nothing, and the interaction torque stays."""
    result = run_trial(_fig5_config("none"))
    np.testing.assert_array_equal(result.params, np.tile(TrajectoryParams().pack(), (101, 1)))
    assert np.all(np.isnan(result.z_factors))
    assert result.metrics["hip_error_change"] == 0.0 and result.metrics["knee_error_change"] == 0.0
    assert abs(result.metrics["hip_torque_change"]) < 0.02
    assert abs(result.metrics["knee_torque_change"]) < 0.02
    assert np.all(result.active_torque_rms_nm[30:] > 1.0)  # the patient does push


def test_measured_torque_falls_when_patient_pushes_along(run_trial):
    """Eq. (4): tau_BS = ... - tau_PAT,ACT, so a patient wanting more hip flexion lowers the measured hip torque by
    about the mean active torque (position control, no adaptation)."""
    config = LokomatConfig(algorithm="none", strides=40,
                           patient=VirtualPatient(desired=TrajectoryParams.from_degrees(d1=5.0)))
    result = run_trial(config)
    t = result.time_s
    passive = (t >= 10.0) & (t < 60.0)  # strides 5-29
    active = (t >= 62.0) & (t < 80.0)  # strides 31-39
    measured = result.measured_torque_nm[:, HIP]
    change = measured[active].mean() - measured[passive].mean()
    act = result.active_torque_nm[active][:, HIP].mean()
    assert act > 5.0  # flexion
    assert change < 0.0
    assert -change == pytest.approx(act, rel=0.2)


def test_impedance_force_loop_is_smooth(run_trial):
    """In impedance mode without noise the measured drive torque stays off the current limit and smooth."""
    result = run_trial(LokomatConfig(algorithm="impedance", strides=2, noise=NO_NOISE, record_every=1,
                                     baseline_strides=1, patient=VirtualPatient(onset_stride=1)))
    hip = result.measured_torque_nm[:, 0]
    saturation = 10.0 * 0.06 * 300.0  # I_max k_m K_T(hip) ~ 180 N m
    assert np.abs(hip).max() < 0.5 * saturation
    assert np.abs(np.diff(hip)).max() < 10.0  # N m per 1-ms sample


# --- adaptation in the closed loop: Table I's claim and the therapist's bounds -----------------------------------

@pytest.mark.parametrize("algorithm", ADAPTING)
def test_adaptation_moves_toward_patient_and_torque_falls(algorithm, run_trial):
    """Seed's central claim (Table I): on the Fig. 5 patient errors fall by > 60 % and interaction torques by > 50 %."""
    m = run_trial(_fig5_config(algorithm)).metrics
    assert m["hip_error_change"] < -0.6 and m["knee_error_change"] < -0.6
    assert m["hip_torque_change"] < -0.5 and m["knee_torque_change"] < -0.5


@pytest.mark.parametrize("algorithm", ADAPTING)
def test_per_stride_history_invariants(algorithm, run_trial):
    """Per stride: c1 = c2 (coupled period), parameters fixed before adaptation starts, Z factors in [0, sqrt 2]."""
    config = _fig5_config(algorithm)
    result = run_trial(config)
    params, z = result.params, result.z_factors
    np.testing.assert_array_equal(params[:, 1], params[:, 4])
    first = config.baseline_strides  # the fit after this stride (the first the patient acts in) is the first
    np.testing.assert_array_equal(params[: first + 1], np.tile(TrajectoryParams().pack(), (first + 1, 1)))
    assert np.all(np.isnan(z[:first]))
    used = z[first:-1, :2] if algorithm != "direct" else z[first:-1]
    assert np.all(np.isfinite(used))
    assert np.all((used >= 0.0) & (used <= np.sqrt(2.0) + 1e-12))
    assert result.metrics["final_params"] == pytest.approx(TrajectoryParams.from_array(params[-1]).to_degrees())


def _bounded_config(algorithm: str, bounds: ParameterBounds, desired: TrajectoryParams) -> LokomatConfig:
    settings = dataclasses.replace(default_adaptation(algorithm), bounds=bounds)
    return LokomatConfig(algorithm=algorithm, adaptation=settings, patient=VirtualPatient(desired=desired))


BOUND_CASES = {
    # a hip range of motion wide enough that the d1 box, not the range, is what holds
    "wish_beyond_default_bound": (ParameterBounds(hip_range_deg=(-40.0, 45.0)), {"d1": -25.0}, -15.0),
    "tightened_hip_offset": (ParameterBounds(hip_d_deg=(-2.0, 2.0)), None, -2.0),
}


@pytest.mark.parametrize("case", list(BOUND_CASES))
@pytest.mark.parametrize("algorithm", ADAPTING)
def test_parameters_stay_inside_therapist_bounds(algorithm, case, run_trial):
    """A patient wanting more than the bounds allow gets every per-stride parameter inside them, d1 at its bound."""
    bounds, wish, d1_bound_deg = BOUND_CASES[case]
    desired = FIG5 if wish is None else TrajectoryParams.from_degrees(**wish)
    result = run_trial(_bounded_config(algorithm, bounds, desired))
    lower, upper = bounds.arrays()
    assert np.all(result.params >= lower - 1e-12) and np.all(result.params <= upper + 1e-12)
    assert result.metrics["final_params"]["d1"] == pytest.approx(d1_bound_deg, abs=0.2)
    assert result.metrics["hip_error_change"] < 0.0  # still closer than the nominal gait


@pytest.mark.parametrize("algorithm", ADAPTING)
def test_hip_wish_beyond_bound_leaves_knee_offset(algorithm, run_trial):
    """A wish only in d1 beyond the hip bound does not drive the knee offset d2 more than 1.5 deg from the wish (0)."""
    bounds, wish, _ = BOUND_CASES["wish_beyond_default_bound"]
    result = run_trial(_bounded_config(algorithm, bounds, TrajectoryParams.from_degrees(**wish)))
    assert abs(result.metrics["final_params"]["d2"]) < 1.5


@pytest.mark.parametrize("algorithm", ADAPTING)
def test_reference_stays_inside_the_range_of_motion(algorithm, run_trial):
    """A patient pushing toward a hyperextended knee and an overextended hip gets a reference that never leaves the
    default range of motion (knee >= -10 deg, hip >= -20 deg) in any recorded sample (every 10th; the blend between
    two strides' sets keeps the rest between them), while the laws still move toward the wish."""
    desired = TrajectoryParams.from_degrees(a1=1.3, d1=-25.0, a2=1.3, d2=-25.0)
    result = run_trial(_bounded_config(algorithm, ParameterBounds(), desired))
    ref_deg = np.degrees(result.reference_rad)
    assert ref_deg[:, 0::2].min() >= -20.0 - 1e-6 and ref_deg[:, 1::2].min() >= -10.0 - 1e-6  # hips, knees
    assert result.metrics["final_params"]["d2"] < -2.0


def test_config_rejects_bad_values():
    """LokomatConfig and SensorNoise reject out-of-range values with ConfigError naming the field."""
    from cogait.errors import ConfigError

    for kwargs, field in (({"algorithm": "pid"}, "algorithm"), ({"strides": 0}, "strides"),
                          ({"substeps": 1.5}, "substeps"), ({"phase_bins": 600}, "phase_bins"),
                          ({"estimator": "oracle"}, "estimator")):
        with pytest.raises(ConfigError, match=re.escape(field)):
            LokomatConfig(**kwargs)
    with pytest.raises(ConfigError, match="angle_sd_deg"):
        SensorNoise(angle_sd_deg=-0.1)


def test_passive_baseline_must_end_before_the_patient_acts():
    """A passive baseline recorded while the patient already acts is refused (ConfigError naming it)."""
    from cogait.errors import ConfigError

    with pytest.raises(ConfigError, match="baseline_strides"):
        LokomatConfig(patient=VirtualPatient(onset_stride=10))
    LokomatConfig(patient=VirtualPatient(onset_stride=10), estimator="double_moving_average")  # no baseline


def test_save_writes_every_array(run_trial, tmp_path):
    """LokomatResult.save() writes the record, per-stride arrays and the JSON payload that np.load reads back."""
    import json

    result = run_trial(LokomatConfig(algorithm="impedance", strides=35, patient=VirtualPatient(
        desired=TrajectoryParams.from_degrees(d1=-4.0))))
    path = tmp_path / "trial.npz"
    result.save(path)
    with np.load(path) as data:
        np.testing.assert_array_equal(data["angle_rad"], result.angle_rad)
        np.testing.assert_array_equal(data["params"], result.params)
        np.testing.assert_array_equal(data["active_torque_rms_nm"], result.active_torque_rms_nm)
        payload = json.loads(str(data["metrics"]))
        assert payload["hip_error_change"] == result.metrics["hip_error_change"]
        assert payload["config"] == result.config.to_mapping() and "cogait_version" in payload


def test_json_is_written_whole_with_the_umask_mode(tmp_path):
    """write_json_atomic leaves the file readable as the umask allows (not mkstemp's 0600) and no temporary."""
    import json
    import os

    from cogait.devices.lokomat.result import write_json_atomic

    old = os.umask(0o022)
    try:
        path = tmp_path / "m.json"
        write_json_atomic(path, {"x": float("nan"), "y": [1.0, float("inf")]})
    finally:
        os.umask(old)
    assert os.stat(path).st_mode & 0o777 == 0o644
    assert json.loads(path.read_text()) == {"x": None, "y": [1.0, None]}
    assert [p.name for p in tmp_path.iterdir()] == ["m.json"]


def test_force_sensor_bias_reaches_the_measured_torque_through_the_lever_arm(run_trial):
    """Under PD control without adaptation (nothing reads the force sensors) a 20 N sensor bias shifts every measured
    drive torque by exactly the bias times the lever arm K_T(q) lead / 2 pi, and nothing else."""
    from cogait.devices.lokomat.trial import ForceSensorBias

    base = _short_config("none", FIG5, noise=NO_NOISE)
    biased_noise = dataclasses.replace(NO_NOISE, force_offset_sd_n=20.0)
    plain, biased = run_trial(base), run_trial(dataclasses.replace(base, noise=biased_noise))
    np.testing.assert_array_equal(biased.angle_rad, plain.angle_rad)
    offset = ForceSensorBias(biased_noise, base.seed).step(2.0)  # the same draw the trial made
    hw = base.hardware
    for channel, (leg, drive) in enumerate(((0, hw.hip_drive), (0, hw.knee_drive), (1, hw.hip_drive),
                                            (1, hw.knee_drive))):
        joint = channel % 2
        arm = drive.linkage.transmission_gain(plain.angle_rad[:, channel]) * drive.linkage.screw_lead_m / (2 * np.pi)
        shift = biased.measured_torque_nm[:, channel] - plain.measured_torque_nm[:, channel]
        np.testing.assert_allclose(shift, offset[leg, joint] * arm, rtol=1e-9, atol=1e-9)
    assert np.all(offset != 0.0)


def test_force_sensor_drift_is_a_random_walk_in_time():
    """The bias walks with steps of SD drift sqrt(T / 1 min) for strides of T seconds (4000 steps, within 5 %)."""
    from cogait.devices.lokomat.scenario import SensorNoise
    from cogait.devices.lokomat.trial import ForceSensorBias

    bias = ForceSensorBias(SensorNoise(force_drift_n_per_sqrt_min=6.0), seed=3)
    walk = np.array([bias.step(1.5) for _ in range(4001)])
    assert np.all(walk[0] == 0.0)  # no tare offset asked for
    steps = np.diff(walk, axis=0)
    assert np.std(steps) == pytest.approx(6.0 * np.sqrt(1.5 / 60.0), rel=0.05)
    assert abs(np.mean(steps)) < 0.1 * np.std(steps)
