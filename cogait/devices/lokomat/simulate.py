"""The bilateral Lokomat trial: the 1-kHz kernel per stride, estimation and adaptation between strides.

``simulate(config)`` is the one entry used by the CLI, the reproduction, the tests and the benchmark.
Per stride (Python, about 1 per 2 s of simulated time): run the kernel, average each leg's phase bins
(both legs share one set of parameters, so their profiles are averaged), estimate the active torque,
adapt, record. Left and right legs walk half a stride apart; the stride boundary is the right heel
strike.
"""

from __future__ import annotations

import dataclasses
import math
import time
from functools import lru_cache

import numba
import numpy as np

from cogait.adaptation.base import StrideData
from cogait.adaptation.direct_dynamics import DirectDynamicsLaw
from cogait.adaptation.impedance import ImpedanceLaw
from cogait.adaptation.inverse_dynamics import InverseDynamicsLaw
from cogait.body.anthropometry import leg_segments, scattered, seed_rule_leg_segments
from cogait.body.segments import LegSegments
from cogait.devices.lokomat import kernel as K
from cogait.devices.lokomat.config import LokomatConfig, default_adaptation, seed_adaptation
from cogait.devices.lokomat.metrics import trial_metrics
from cogait.devices.lokomat.profile import StrideProfiles
from cogait.devices.lokomat.result import LokomatResult
from cogait.errors import ModelError
from cogait.estimation.active_torque import make_estimator
from cogait.gait.nominal import NominalGait, fourier_series
from cogait.gait.parameterisation import TrajectoryParams
from cogait.gait.phase_table import phase_table_of
from cogait.models import noise
from cogait.models.reference_torque import contact_torque, model_torque
from cogait.patient.treadmill import ground_force
from cogait.patient.virtual_patient import VirtualPatient
from cogait.units import RAD_PER_DEG

_compiled = False


def _patient_legs(config: LokomatConfig, rng: np.random.Generator) -> list[LegSegments]:
    patient = config.patient
    nominal = leg_segments(patient.person, patient.segment_table)
    return [scattered(nominal, rng, patient.segment_scatter) for _ in range(2)]


def controller_model(config: LokomatConfig) -> LegSegments:
    """The controller's orthosis + passive patient model (PAT+ORT, section II-B)."""
    person = config.patient.person
    patient = seed_rule_leg_segments(person) if config.model_rule == "seed" else leg_segments(person)
    return _fit_orthosis(config, patient).combined_with(patient)


def _fit_orthosis(config: LokomatConfig, patient: LegSegments) -> LegSegments:
    """The orthosis segments adjusted to the patient's segment lengths (as the Lokomat is)."""
    o = config.hardware.orthosis
    return LegSegments(dataclasses.replace(o.thigh, length_m=patient.thigh.length_m),
                       dataclasses.replace(o.shank, length_m=patient.shank.length_m), o.gravity_m_s2)


def _controller_array(config: LokomatConfig) -> np.ndarray:
    c = np.zeros(K.N_CTRL)
    c[K.MODE] = K.MODE_IMPEDANCE if config.algorithm == "impedance" else K.MODE_POSITION
    c[K.KP_H:K.KD_K + 1] = config.position_gains.pack()
    c[K.IMP_K_H:K.FEEDFORWARD + 1] = config.impedance_gains.pack()
    c[K.VEL_ALPHA] = np.exp(-2.0 * np.pi * config.noise.velocity_filter_hz * config.sample_time_s)
    return c


def _position_loop_impedance(config: LokomatConfig, gait: NominalGait) -> tuple[np.ndarray, ...]:
    """The PD loop as the joints feel it, averaged over the nominal stride: stiffness K_T k_m K_P
    [N m/rad], damping K_T k_m K_D [N m s/rad] and the drives' reflected rotor inertia J_m K_T^2 [kg m^2]
    (read-only; they depend on the hardware, the gains and the gait alone, not on the patient)."""
    coefficients = np.ascontiguousarray(gait.pack(), dtype=np.float64)
    return _loop_impedance(config.hardware, config.position_gains, gait.stride_period_s, coefficients.tobytes(),
                           coefficients.shape)


@lru_cache(maxsize=16)
def _loop_impedance(hw, position_gains, period: float, coefficient_bytes: bytes, shape: tuple[int, ...]):
    gait = NominalGait(period, np.frombuffer(coefficient_bytes, dtype=np.float64).reshape(shape))
    gains = position_gains.pack()
    angles = gait.angles(np.linspace(0.0, gait.stride_period_s, 200, endpoint=False))
    drives = (hw.hip_drive, hw.knee_drive)
    k_t = [drive.linkage.transmission_gain(angles[:, j]) for j, drive in enumerate(drives)]
    per_amp = np.array([np.mean(k) * d.motor.torque_constant_nm_per_a for k, d in zip(k_t, drives, strict=True)])
    reflected = np.array([d.motor.rotor_inertia_kgm2 * np.mean(k**2) for k, d in zip(k_t, drives, strict=True)])
    out = (per_amp * gains[:2], per_amp * gains[2:], reflected)
    for a in out:
        a.setflags(write=False)
    return out


def build_law(config: LokomatConfig, gait: NominalGait, model: np.ndarray):
    """The adaptation law the config names (None for 'none')."""
    settings = config.adaptation_settings()
    if config.algorithm == "inverse":
        return InverseDynamicsLaw(model, gait, settings)
    if config.algorithm == "direct":
        stiffness, damping, reflected = _position_loop_impedance(config, gait)
        return DirectDynamicsLaw(model, gait, settings, stiffness, damping, reflected)
    if config.algorithm == "impedance":
        g = config.impedance_gains
        return ImpedanceLaw(g.stiffness(), g.damping(), model, gait, settings)
    return None


def _initial_state(gait: NominalGait, params: TrajectoryParams) -> np.ndarray:
    """Both legs on the reference of eq. (5) at their heel-strike phases (right 0, left half a stride)."""
    state = np.zeros((2, K.N_STATE))
    p = params.pack()
    for leg in range(2):
        t = 0.5 * leg * gait.stride_period_s * p[1]
        for j in range(2):
            a, c, d = p[3 * j:3 * j + 3]
            period = c * gait.stride_period_s
            f, df, _, _ = fourier_series(t / period, gait.pack()[j])
            state[leg, K.Q1 + j] = state[leg, K.QM1_PREV + j] = a * f + d
            state[leg, K.QD1 + j] = state[leg, K.VF1 + j] = a * df / period
    return state


@numba.njit(cache=True, nogil=True)
def _stride_summary(state, bins, counts, act_sq, n, measured, act_rms):
    """After a stride: whether both legs' angles and velocities are still finite; the mean measured drive
    torque per phase bin averaged over both legs into ``measured`` (n_bins, 2) (they share one set of
    parameters), the RMS true active torque per joint into ``act_rms`` (2,); then zeroes the kernel's
    accumulators for the next stride."""
    finite = True
    for leg in range(2):
        for i in range(4):
            finite = finite and math.isfinite(state[leg, i])
    for b in range(bins.shape[1]):
        for j in range(2):
            measured[b, j] = 0.5 * (bins[0, b, j] / counts[0, b] + bins[1, b, j] / counts[1, b])
    for j in range(2):
        act_rms[j] = math.sqrt((act_sq[0, j] + act_sq[1, j]) / (2 * n))
    bins[:] = 0.0
    counts[:] = 0.0
    act_sq[:] = 0.0
    return finite


@numba.njit(cache=True, nogil=True)
def _column_rms(x, out):
    """The RMS of each column of x (m, k) into out (k,)."""
    for j in range(x.shape[1]):
        total = 0.0
        for i in range(x.shape[0]):
            total += x[i, j] * x[i, j]
        out[j] = math.sqrt(total / x.shape[0])


@lru_cache(maxsize=64)
def _bin_times(n_bins: int, duration_s: float) -> np.ndarray:
    """The phase bins' centre times over a stride of ``duration_s`` [s] (read-only)."""
    times = (np.arange(n_bins) + 0.5) * (duration_s / n_bins)
    times.setflags(write=False)
    return times


class ForceSensorBias:
    """The four force sensors' bias [N] (legs x hip/knee), stride by stride: a tare residual, then a random
    walk (:class:`~cogait.devices.lokomat.config.SensorNoise`), from its own stream of the trial's seed so
    that it leaves every other draw of the trial as it was."""

    def __init__(self, noise, seed: int):
        self._drift = noise.force_drift_n_per_sqrt_min
        self._rng = np.random.default_rng([seed, 1])
        self._offset = noise.force_offset_sd_n * self._rng.standard_normal((2, 2))

    def step(self, duration_s: float) -> np.ndarray:
        """The bias over the next stride, of ``duration_s`` [s]; by the stride after it has walked that long."""
        bias = self._offset
        if self._drift > 0.0:
            self._offset = bias + self._drift * math.sqrt(duration_s / 60.0) * self._rng.standard_normal((2, 2))
        return bias


def _bin_ground_force(n_bins: int, treadmill: np.ndarray) -> np.ndarray:
    """The treadmill's ankle force (n_bins, 2) [N] (x, z) at each phase bin's centre, as each leg sees it in its
    own phase (the bins' profiles are in each leg's phase)."""
    return np.array([ground_force((b + 0.5) / n_bins, treadmill) for b in range(n_bins)])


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
                               patient=VirtualPatient(onset_stride=1)), K.run_stride)
    _compiled = True
    return time.perf_counter() - start


def simulate(config: LokomatConfig, stride_runner=None) -> LokomatResult:
    """Run one closed-loop trial; the result's metrics include wall_s (simulation) and compile_s (JIT).

    ``stride_runner`` replaces the 1-kHz kernel :func:`kernel.run_stride` by another implementation of
    the same signature (the benchmark's MuJoCo loop); estimation, adaptation and metrics stay the same.
    """
    if stride_runner is None:
        compile_s = compile_kernels()
        result = _run(config, K.run_stride)
    else:
        compile_s = 0.0
        result = _run(config, stride_runner)
    result.metrics["compile_s"] = compile_s
    return result


def _run(config: LokomatConfig, stride_runner) -> LokomatResult:
    start = time.perf_counter()
    rng = np.random.default_rng(config.seed)
    gait = NominalGait(config.stride_period_s)
    dt = config.sample_time_s
    period = gait.stride_period_s
    patient = config.patient
    hw = config.hardware
    patient_legs = _patient_legs(config, rng)
    legs_true = np.stack([_fit_orthosis(config, leg).combined_with(leg).pack() for leg in patient_legs])
    model = controller_model(config).pack()
    drives = np.stack([hw.hip_drive.pack(), hw.knee_drive.pack()])
    joint_fric = np.stack([hw.hip_friction.pack(), hw.knee_friction.pack()])
    ctrl = _controller_array(config)
    patient_array = patient.pack(period)
    treadmill = config.treadmill.pack(patient.person.body_mass_kg, hw.orthosis.gravity_m_s2)
    sigma = np.array([config.noise.angle_sd_deg * RAD_PER_DEG, config.noise.force_sd_n])
    noise_table = noise.normal_table()
    noise_key = noise.trial_key(rng)
    estimator = make_estimator(config.estimator, config.baseline_strides, config.estimator_window,
                               config.estimator_forgetting)
    law = build_law(config, gait, model)
    settings = config.adaptation_settings()

    gait_table = phase_table_of(gait)
    profiles = StrideProfiles(dt, gait_table, patient_array, treadmill, config.phase_bins)
    nominal = TrajectoryParams()
    params = nominal.pack()
    state = _initial_state(gait, nominal)
    n_bins = config.phase_bins
    est_state = estimator.init_state((n_bins, 2))
    strides = config.strides
    max_samples = int(round(max(1.0, settings.bounds.shared_period_range()[1]) * period / dt)) + 2
    rows_per_stride = max_samples // config.record_every + 2
    record = np.empty((strides * rows_per_stride, K.N_RECORD_COLUMNS))
    params_hist = np.empty((strides + 1, 6))
    z_hist = np.full((strides, 4), np.nan)
    act_rms = np.empty((strides, 2))
    est_rms = np.empty((strides, 2))
    bins = np.zeros((2, n_bins, 2))
    counts = np.zeros((2, n_bins))
    act_sq = np.zeros((2, 2))
    adapt_time = 0.0
    rows_total = 0
    k0 = 0
    prev = params.copy()
    measured = np.empty((n_bins, 2))
    needs_model_torque = estimator.uses_reference_torque
    treadmill_force = _bin_ground_force(n_bins, treadmill) if config.treadmill.enabled else None
    force_bias = ForceSensorBias(config.noise, config.seed)
    reference_torque = torque_params = torque_times = None
    blend_fraction, substeps, record_every = config.blend_fraction, config.substeps, config.record_every
    for stride in range(strides):
        params_hist[stride] = params
        n = int(round(params[1] * period / dt))
        active = stride >= patient.onset_stride
        rows = stride_runner(n, dt, substeps, max(1, int(blend_fraction * n)), prev, params, gait_table, profiles(n),
                             legs_true, model, drives, joint_fric, ctrl, patient_array, active, treadmill, sigma,
                             noise_table, noise_key, force_bias.step(n * dt), state, bins, counts, act_sq,
                             record[rows_total:], record_every, k0)
        if not _stride_summary(state, bins, counts, act_sq, n, measured, act_rms[stride]):
            advice = ("lower the treadmill load (raise treadmill.body_weight_unloading) or stiffen the controller"
                      if config.treadmill.enabled else "check the controller gains and the sample time")
            raise ModelError(f"stride {stride}: the simulated leg diverged (joint angles or velocities are no "
                             f"longer finite); {advice}")
        rows_total += rows
        k0 += n
        t_adapt = time.perf_counter()
        duration = n * dt
        times = _bin_times(n_bins, duration)
        if needs_model_torque and (params is not torque_params or times is not torque_times):
            # the reference's model torque, computed again only when the reference or the bins moved
            reference_torque = model_torque(times, params, gait_table, period, model, 1.0)
            if treadmill_force is not None:
                # the drives carry the treadmill's load too (eq. 4): the estimate expects its torque along the
                # reference, through the model's legs, as it expects gravity's
                reference_torque = reference_torque - contact_torque(times, params, gait_table, period, model,
                                                                     treadmill_force)
            torque_params, torque_times = params, times
        tau_hat, est_state = estimator.update(measured, reference_torque, est_state)
        _column_rms(tau_hat, est_rms[stride])
        prev = params
        if law is not None and stride >= config.baseline_strides and stride + 1 < strides:
            new, diag = law.adapt(StrideData(times, tau_hat, params, duration))
            z_hist[stride] = [diag.get(key, np.nan) for key in ("z1", "z2", "z3", "z4")]
            params = new
        adapt_time += time.perf_counter() - t_adapt
    params_hist[strides] = params
    wall = time.perf_counter() - start

    metrics = trial_metrics(config, law is not None, params, act_rms, k0 * dt, wall, adapt_time)
    return LokomatResult(config=config, record=record[:rows_total].copy(), params=params_hist,
                         z_factors=z_hist, active_torque_rms_nm=act_rms, estimate_rms_nm=est_rms,
                         metrics=metrics)
