"""The seed's simulation protocol for the inverse and direct laws (Jezernik 2004, section II-G):
"it was enough to input the interaction torques into the adaptation algorithms".

No orthosis, controller or sensor is simulated: the orthosis is taken to follow its reference
exactly, and each stride the virtual patient's interaction torque along that reference,

    tau = K (q_des - q_r) + D (q_des_dot - q_r_dot)          (the spring-damper of section II-G)

is handed to the law as the estimate (:class:`cogait.estimation.base.GivenTorque`), through the same
stride loop as the closed loop: :class:`OpenLoopBackend` is a backend without samples that gives the
stride's torque profile at the phase bins' centres. The patient acts from its onset stride, the law adapts
from the config's baseline stride, as in the closed loop; the metrics are the same. cogait runs all three
laws closed loop by default; this protocol is for comparison with the seed's Table I.
"""

from __future__ import annotations

import time

import numpy as np

from cogait.adaptation.base import StrideData
from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.channels import RECORD
from cogait.devices.lokomat.config import LokomatConfig
from cogait.devices.lokomat.diagnostics import trial_diagnostics
from cogait.devices.lokomat.metrics import trial_metrics
from cogait.devices.lokomat.reference import stride_samples
from cogait.devices.lokomat.result import LokomatResult
from cogait.devices.lokomat.simulate import build_law, compile_kernels, z_factors
from cogait.devices.lokomat.trial import CHANNELS, LokomatTrial, controller_model
from cogait.devices.stride_loop import Stride, bin_times, run_stride_loop
from cogait.errors import ConfigError
from cogait.estimation.base import GivenTorque
from cogait.gait.nominal import NominalGait
from cogait.gait.phase_table import phase_table_of
from cogait.patient.virtual_patient import PREFERRED_STRIDE, desired_profile, patient_torque_profile


def interaction_torque(config: LokomatConfig, gait: NominalGait, p: np.ndarray, times: np.ndarray,
                       duration_s: float, leg: np.ndarray) -> np.ndarray:
    """The patient's torque (m, 2) [N m] along the reference p, the orthosis following it, through the patient's
    coupling on the packed ``leg`` (its lengths place the braces)."""
    patient = config.patient.pack(gait.stride_period_s)
    q_ref, qd_ref = TrajectoryParams.from_array(p).angles_and_rates(gait, times)
    ratio = duration_s / patient[PREFERRED_STRIDE]
    q_des, qd_des = desired_profile(times / duration_s, 1.0 / duration_s, ratio, phase_table_of(gait),
                                    patient)
    return patient_torque_profile(q_des, qd_des, q_ref, qd_ref, patient, leg)


class OpenLoopBackend:
    """Strides of the seed's open-loop protocol: the orthosis on its reference, the patient's torque as the profile."""

    def __init__(self, config: LokomatConfig, gait: NominalGait):
        self.config = config
        self.gait = gait
        self.leg = LokomatTrial(config).world.legs[0]  # the closed loop's right leg: its lengths place the braces

    def stride_data(self, params: np.ndarray, active: bool = True) -> StrideData:
        """What the law sees of a stride on reference ``params``: the phase bins' times and the patient's torque."""
        c = self.config
        duration = stride_samples(params, self.gait.stride_period_s, c.sample_time_s) * c.sample_time_s
        times = bin_times(c.phase_bins, duration)
        tau = (interaction_torque(c, self.gait, params, times, duration, self.leg) if active
               else np.zeros((times.size, 2)))
        return StrideData(times, tau, params, duration)

    def run_stride(self, stride: int, previous: np.ndarray, params: np.ndarray) -> Stride:
        data = self.stride_data(params, active=stride >= self.config.patient.onset_stride)
        tau = data.tau_hat
        return Stride(data.stride_duration_s, profile=tau, active_rms=np.sqrt(np.mean(tau**2, axis=0)))


def stride_map_jacobian(config: LokomatConfig, params: np.ndarray, step: float = 1e-5) -> np.ndarray:
    """d p_next / d p (6, 6) of the config's law in this protocol at ``params``, by central differences.

    One stride maps the reference p to the law's next p (the patient acting); at the desired gait p is a
    fixed point, and the stride loop leaves it where an eigenvalue of this matrix has modulus above one.
    """
    gait = NominalGait(config.stride_period_s)
    law = build_law(config, gait, controller_model(config.device, config.patient.person).pack())
    if law is None:
        raise ConfigError("algorithm", config.algorithm, "an adapting algorithm (inverse, direct, impedance)")
    backend = OpenLoopBackend(config, gait)
    jacobian = np.empty((6, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = step
        up, _ = law.adapt(backend.stride_data(params + e))
        down, _ = law.adapt(backend.stride_data(params - e))
        jacobian[:, i] = (up - down) / (2.0 * step)
    return jacobian


def simulate_open_loop(config: LokomatConfig) -> LokomatResult:
    """Run the seed's open-loop protocol; the result has no time series (an empty record)."""
    compile_s = compile_kernels()
    start = time.perf_counter()
    gait = NominalGait(config.stride_period_s)
    law = build_law(config, gait, controller_model(config.device, config.patient.person).pack())
    loop = run_stride_loop(OpenLoopBackend(config, gait), CHANNELS, GivenTorque(), law, TrajectoryParams().pack(),
                           strides=config.strides, adapt_from=config.baseline_strides, n_bins=config.phase_bins,
                           dt=config.sample_time_s, record_every=config.record_every, max_record_rows=0)
    metrics = trial_metrics(config, law is not None, loop.params[-1], loop.active_torque_rms, loop.simulated_s,
                            time.perf_counter() - start, loop.adaptation_s, protocol="open_loop")
    metrics["compile_s"] = compile_s
    diagnostics, notes = trial_diagnostics(config, loop.params, loop.tracking_rms, loop.peak_measured, metrics)
    metrics["diagnostics"] = diagnostics | {"notes": notes}
    return LokomatResult(config=config, record=RECORD.empty(0), params=loop.params,
                         z_factors=z_factors(loop.diagnostics, config.strides),
                         active_torque_rms_nm=loop.active_torque_rms,
                         estimate_rms_nm=loop.estimate_rms, metrics=metrics)
