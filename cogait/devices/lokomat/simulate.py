"""The bilateral Lokomat trial: strides by a backend, estimation and adaptation between them.

``simulate(config)`` is the one entry used by the CLI, the reproduction, the tests and the benchmark. It
builds the trial's arrays (:class:`~cogait.devices.lokomat.trial.LokomatTrial`), the estimator and the
law the config names, and hands them to the stride loop (:func:`cogait.devices.stride_loop.run_stride_loop`)
with a backend: the fused kernel by default, or any other that runs a stride (the composition, the
simulated device stepped sample by sample, the benchmark's MuJoCo plant). Left and right legs walk half a
stride apart; the stride boundary is the right heel strike.
"""

from __future__ import annotations

import dataclasses
import time
from functools import lru_cache

import numpy as np

from cogait.adaptation.jezernik2004.direct_dynamics import DirectDynamicsLaw
from cogait.adaptation.jezernik2004.impedance import ImpedanceLaw
from cogait.adaptation.jezernik2004.inverse_dynamics import InverseDynamicsLaw
from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.config import LokomatConfig, default_adaptation, seed_adaptation
from cogait.devices.lokomat.diagnostics import trial_diagnostics
from cogait.devices.lokomat.metrics import trial_metrics
from cogait.devices.lokomat.result import LokomatResult
from cogait.devices.lokomat.trial import CHANNELS, FusedBackend, LokomatTrial
from cogait.devices.stride_loop import run_stride_loop
from cogait.estimation.active_torque import make_estimator
from cogait.gait.nominal import NominalGait
from cogait.patient.virtual_patient import VirtualPatient

__all__ = ["build_law", "compile_kernels", "simulate", "z_factors"]

_compiled = False
Z_FACTORS = ("z1", "z2", "z3", "z4")


def loop_impedance(config: LokomatConfig, gait: NominalGait) -> tuple[np.ndarray, ...]:
    """The controller in force as the joints feel it: (stiffness [N m/rad], damping [N m s/rad], extra inertia
    [kg m^2]) per joint (read-only).

    Under impedance control, its K and D (the model feedforward carries the rotor's inertia); under PD control,
    the loop averaged over the nominal stride: K_T k_m K_P, K_T k_m K_D and the drives' reflected rotor inertia
    J_m K_T^2 (they depend on the hardware, the gains and the gait alone, not on the patient)."""
    device = config.device
    if device.controller == "impedance":
        g = device.impedance_gains
        out = (g.stiffness(), g.damping(), np.zeros(2))
        for a in out:  # read-only as the PD loop's: one compiled signature serves both controllers
            a.setflags(write=False)
        return out
    coefficients = np.ascontiguousarray(gait.pack(), dtype=np.float64)
    return _loop_impedance(device.hardware, device.position_gains, gait.stride_period_s, coefficients.tobytes(),
                           coefficients.shape)


@lru_cache(maxsize=16)
def _loop_impedance(hw, position_gains, period: float, coefficient_bytes: bytes, shape: tuple[int, ...]):
    gait = NominalGait(period, np.frombuffer(coefficient_bytes, dtype=np.float64).reshape(shape))
    pd = position_gains
    angles = gait.angles(np.linspace(0.0, gait.stride_period_s, 200, endpoint=False))
    drives = (hw.hip_drive, hw.knee_drive)
    k_t = [drive.linkage.transmission_gain(angles[:, j]) for j, drive in enumerate(drives)]
    per_amp = np.array([np.mean(k) * d.motor.torque_constant_nm_per_a for k, d in zip(k_t, drives, strict=True)])
    reflected = np.array([d.motor.rotor_inertia_kgm2 * np.mean(k**2) for k, d in zip(k_t, drives, strict=True)])
    out = (per_amp * np.array([pd.hip_kp_a_per_rad, pd.knee_kp_a_per_rad]),
           per_amp * np.array([pd.hip_kd_a_s_per_rad, pd.knee_kd_a_s_per_rad]), reflected)
    for a in out:
        a.setflags(write=False)
    return out


def build_law(config: LokomatConfig, gait: NominalGait, model: np.ndarray):
    """The adaptation law the config names (None for 'none'), with the controller in force as its model of the
    loop (:func:`loop_impedance`): the direct law's closed-loop acceleration, the impedance law's deviation."""
    settings = config.adaptation_settings()
    if config.algorithm == "inverse":
        return InverseDynamicsLaw(model, gait, settings)
    stiffness, damping, extra_inertia = loop_impedance(config, gait)
    if config.algorithm == "direct":
        return DirectDynamicsLaw(model, gait, settings, stiffness, damping, extra_inertia)
    if config.algorithm == "impedance":
        return ImpedanceLaw(stiffness, damping, model, gait, settings)
    return None


def z_factors(diagnostics: dict, strides: int) -> np.ndarray:
    """The laws' Z factors (strides, 4) from the stride loop's diagnostics (NaN where not used)."""
    return np.stack([diagnostics.get(name, np.full(strides, np.nan)) for name in Z_FACTORS], axis=1)


def compile_kernels() -> float:
    """Compile (or load from the cache) every kernel once by a one-stride run; returns seconds spent."""
    global _compiled
    if _compiled:
        return 0.0
    start = time.perf_counter()
    for algorithm in ("impedance", "inverse", "direct"):
        for settings in (default_adaptation(algorithm), seed_adaptation(algorithm)):
            _run(LokomatConfig(algorithm=algorithm, strides=3, baseline_strides=1,
                               adaptation=dataclasses.replace(settings, iterations=1),
                               patient=VirtualPatient(onset_stride=1)), FusedBackend)
    # the fused kernel compiles once per patient coupling (its springs' type)
    _run(LokomatConfig(algorithm="none", strides=2, baseline_strides=1,
                       patient=VirtualPatient(onset_stride=1, coupling="brace")), FusedBackend)
    _compiled = True
    return time.perf_counter() - start


def simulate(config: LokomatConfig, backend=None, record: bool = True) -> LokomatResult:
    """Run one closed-loop trial; the result's metrics include wall_s (simulation) and compile_s (JIT).

    ``backend(trial, params0)`` makes the stride backend (:mod:`cogait.devices.lokomat.trial`): the fused
    kernel when None; estimation, adaptation and metrics stay the same whichever runs the strides.
    ``record`` False keeps no time series (the result's record is empty; metrics, per-stride arrays and
    figures need none); a record that would not fit in memory is refused before the run (ConfigError).
    """
    trial = LokomatTrial(config)
    if record:
        trial.check_record_memory()
    compile_s = compile_kernels() if backend is None else 0.0
    result = _run(config, FusedBackend if backend is None else backend, trial, record)
    result.metrics["compile_s"] = compile_s
    return result


def _run(config: LokomatConfig, make_backend, trial: LokomatTrial | None = None,
         record: bool = True) -> LokomatResult:
    start = time.perf_counter()
    trial = LokomatTrial(config) if trial is None else trial
    estimator = make_estimator(config.estimator, config.baseline_strides, config.estimator_window,
                               config.estimator_forgetting)
    law = build_law(config, trial.gait, trial.model_leg)
    params0 = TrajectoryParams().pack()
    loop = run_stride_loop(make_backend(trial, params0), CHANNELS, estimator, law, params0, strides=config.strides,
                           adapt_from=config.baseline_strides, n_bins=config.phase_bins, dt=trial.dt,
                           record_every=config.record_every, max_record_rows=trial.max_record_rows() if record else 0,
                           expected_torque=trial.expected_torque, divergence_advice=trial.divergence_advice())
    wall = time.perf_counter() - start
    metrics = trial_metrics(config, law is not None, loop.params[-1], loop.active_torque_rms, loop.simulated_s, wall,
                            loop.adaptation_s)
    diagnostics, notes = trial_diagnostics(config, loop.params, loop.tracking_rms, loop.peak_measured, metrics)
    metrics["diagnostics"] = diagnostics | {"notes": notes}
    return LokomatResult(config=config, record=loop.record, params=loop.params,
                         z_factors=z_factors(loop.diagnostics, config.strides),
                         active_torque_rms_nm=loop.active_torque_rms, estimate_rms_nm=loop.estimate_rms,
                         metrics=metrics)
