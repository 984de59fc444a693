"""The seed's simulation protocol for the inverse and direct laws (Jezernik 2004, section II-G):
"it was enough to input the interaction torques into the adaptation algorithms".

No orthosis, controller or sensor is simulated: the orthosis is taken to follow its reference
exactly, and each stride the virtual patient's interaction torque along that reference,

    tau = K (q_des - q_r) + D (q_des_dot - q_r_dot)          (the spring-damper of section II-G)

is handed to the law as the estimate. The patient acts from its onset stride, the law adapts from
the config's baseline stride, as in the closed loop; the metrics are the same. cogait runs all three
laws closed loop by default; this protocol is for comparison with the seed's Table I.
"""

from __future__ import annotations

import time

import numpy as np

from cogait.adaptation.base import StrideData
from cogait.devices.lokomat.config import LokomatConfig
from cogait.devices.lokomat.kernel import N_RECORD_COLUMNS
from cogait.devices.lokomat.metrics import trial_metrics
from cogait.devices.lokomat.result import LokomatResult
from cogait.devices.lokomat.simulate import build_law, compile_kernels, controller_model
from cogait.gait.nominal import NominalGait
from cogait.gait.parameterisation import TrajectoryParams
from cogait.gait.phase_table import phase_table_of
from cogait.patient.virtual_patient import (
    DAMPING_HIP,
    DAMPING_KNEE,
    PREFERRED_STRIDE,
    STIFFNESS_HIP,
    STIFFNESS_KNEE,
    desired_profile,
)


def interaction_torque(config: LokomatConfig, gait: NominalGait, p: np.ndarray, times: np.ndarray,
                       duration_s: float) -> np.ndarray:
    """The patient's spring-damper torque (m, 2) [N m] along the reference p, the orthosis following it."""
    patient = config.patient.pack(gait.stride_period_s)
    q_ref, qd_ref = TrajectoryParams.from_array(p).angles_and_rates(gait, times)
    ratio = duration_s / patient[PREFERRED_STRIDE]
    q_des, qd_des = desired_profile(times / duration_s, 1.0 / duration_s, ratio, phase_table_of(gait),
                                    patient)
    stiffness = patient[[STIFFNESS_HIP, STIFFNESS_KNEE]]
    damping = patient[[DAMPING_HIP, DAMPING_KNEE]]
    return stiffness * (q_des - q_ref) + damping * (qd_des - qd_ref)


def simulate_open_loop(config: LokomatConfig) -> LokomatResult:
    """Run the seed's open-loop protocol; the result has no time series (an empty record)."""
    compile_s = compile_kernels()
    start = time.perf_counter()
    gait = NominalGait(config.stride_period_s)
    law = build_law(config, gait, controller_model(config).pack())
    params = TrajectoryParams().pack()
    strides = config.strides
    params_hist = np.empty((strides + 1, 6))
    z_hist = np.full((strides, 4), np.nan)
    act_rms = np.zeros((strides, 2))
    est_rms = np.zeros((strides, 2))
    simulated = 0.0
    adapt_time = 0.0
    for stride in range(strides):
        params_hist[stride] = params
        duration = round(params[1] * gait.stride_period_s / config.sample_time_s) * config.sample_time_s
        times = (np.arange(config.phase_bins) + 0.5) * (duration / config.phase_bins)
        tau = (interaction_torque(config, gait, params, times, duration)
               if stride >= config.patient.onset_stride else np.zeros((times.size, 2)))
        act_rms[stride] = est_rms[stride] = np.sqrt(np.mean(tau**2, axis=0))
        simulated += duration
        t = time.perf_counter()
        if law is not None and stride >= config.baseline_strides and stride + 1 < strides:
            params, diag = law.adapt(StrideData(times, tau, params, duration))
            z_hist[stride] = [diag.get(key, np.nan) for key in ("z1", "z2", "z3", "z4")]
        adapt_time += time.perf_counter() - t
    params_hist[strides] = params
    metrics = trial_metrics(config, law is not None, params, act_rms, simulated, time.perf_counter() - start,
                            adapt_time, protocol="open_loop")
    metrics["compile_s"] = compile_s
    return LokomatResult(config=config, record=np.empty((0, N_RECORD_COLUMNS)), params=params_hist,
                         z_factors=z_hist, active_torque_rms_nm=act_rms, estimate_rms_nm=est_rms, metrics=metrics)
