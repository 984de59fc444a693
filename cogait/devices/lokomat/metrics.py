"""The metrics of a trial, as the issue defines them (and Table I of the seed reports them).

- error change, per joint (:func:`relative_error_change`): (RMS(adapted - desired) - RMS(initial - desired)) /
  RMS(initial - desired) over one nominal stride from heel strike, adapted = the final stride's reference,
  initial = nominal;
- torque change, per joint: (RMS of the true interaction torque over the last 10 strides - RMS over
  the first stride after the patient starts acting) / the latter.
"""

from __future__ import annotations

import numpy as np

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat.config import LokomatConfig, adaptation_mapping
from cogait.gait.nominal import NominalGait


def rms_difference(p: TrajectoryParams, q: TrajectoryParams, gait: NominalGait,
                   samples: int = 1000) -> np.ndarray:
    """RMS of eq.-(5) trajectory p minus q over one nominal stride from heel strike, per joint [rad]."""
    t = np.arange(samples) * (gait.stride_period_s / samples)
    diff = p.angles(gait, t) - q.angles(gait, t)
    return np.sqrt(np.mean(diff**2, axis=0))


def relative_error_change(initial: TrajectoryParams, adapted: TrajectoryParams,
                          desired: TrajectoryParams, gait: NominalGait) -> np.ndarray:
    """(RMS(adapted - desired) - RMS(initial - desired)) / RMS(initial - desired), per joint.

    -1 is a perfect adaptation, 0 none, positive a move away from the desired trajectory. NaN for a
    joint whose initial trajectory already equals the desired one.
    """
    before = rms_difference(initial, desired, gait)
    after = rms_difference(adapted, desired, gait)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(before > 1e-12, (after - before) / before, np.nan)


def torque_change(active_torque_rms: np.ndarray, onset: int) -> np.ndarray:
    """Relative change of the per-stride RMS interaction torque (strides, 2) -> (2,); NaN if never active."""
    strides = active_torque_rms.shape[0]
    if onset >= strides:
        return np.full(2, np.nan)
    first = active_torque_rms[onset]
    last = np.sqrt(np.mean(active_torque_rms[max(onset, strides - 10):] ** 2, axis=0))
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(first > 0, (last - first) / first, np.nan)


def trial_metrics(config: LokomatConfig, adapting: bool, final_params: np.ndarray, active_torque_rms: np.ndarray,
                  simulated_s: float, wall_s: float, adaptation_s: float, protocol: str = "closed_loop") -> dict:
    """The metrics dict of a trial (plain floats and dicts, JSON-ready)."""
    settings = config.adaptation_settings()
    gait = NominalGait(config.stride_period_s)
    desired = config.patient.walked
    final = TrajectoryParams.from_array(final_params)
    error = relative_error_change(TrajectoryParams(), final, desired, gait)
    torque = torque_change(active_torque_rms, config.patient.onset_stride)
    strides = active_torque_rms.shape[0]
    # the law's settings that apply to it, none that do not (an impedance run has no torque model)
    applied = adaptation_mapping(config.algorithm, settings) if adapting else {}
    law = {key: applied[key] for key in ("optimiser", "extent_w", "offset_extent_w", "torque_model",
                                         "acceleration_model") if key in applied}
    return {
        "algorithm": config.algorithm,
        "controller": config.controller_kind,
        "protocol": protocol,
        "coupling": config.patient.coupling,
        "estimator": config.estimator if protocol == "closed_loop" else "true interaction torque",
        **law,
        "hip_error_change": float(error[0]),
        "knee_error_change": float(error[1]),
        "hip_torque_change": float(torque[0]),
        "knee_torque_change": float(torque[1]),
        "final_params": final.to_degrees(),
        "desired_params": desired.to_degrees(),
        "strides": strides,
        "simulated_s": simulated_s,
        "wall_s": wall_s,
        "real_time_factor": simulated_s / wall_s if wall_s > 0 else float("inf"),
        "adaptation_ms_per_stride": 1e3 * adaptation_s / strides,
        "compile_s": 0.0,
        "seed": config.seed,
    }
