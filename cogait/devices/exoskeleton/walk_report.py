"""What ``cogait exoskeleton simulate`` reports of a walk (walk.walk): per step its gait, events, ZMP margin, tracking
and heel strike, and the walk's totals (the JSON's keys)."""

from __future__ import annotations

import numpy as np

from cogait.devices.exoskeleton.channels import LEGS, STEP_RECORD
from cogait.devices.exoskeleton.joints import physical_angles, wrapped

_R = STEP_RECORD.ix


def tracking_error(record: np.ndarray) -> np.ndarray:
    """The orthosis's joints' angles less the reference's (periods, 6) [rad], wrapped."""
    walked = physical_angles(record[:, _R.q0:_R.q0 + 7])
    reference = record[:, _R.reference_stance_hip:_R.reference_stance_hip + 6]
    return wrapped(walked - reference)


def step_summary(index: int, step, roles: tuple[int, ...]) -> dict:
    """One step's line of ``events``: its gait, which leg stood and which swung (``roles``, the stride loop's: the
    leg of each of the profile's joints, the stance leg's three first), when it began and how long it took to its
    heel strike in the walk [s], its events (walk times [s]; the last heel strike is the step's end), the ZMP's
    least margin [m] and the share of periods it was outside, the tracking's RMS and largest error [rad], and the
    heel strike's speed [m/s], height [m] and energy taken [J]."""
    record = step.record
    margin = record[:, _R.zmp_margin]
    err = tracking_error(record)
    return {"step": index + 1, "stance_leg": LEGS[roles[0]], "swing_leg": LEGS[roles[-1]],
            "Ds": step.gait.Ds, "Tc": step.gait.Tc, "x_ed": step.gait.x_ed,
            "x_sd": step.gait.x_sd, "start_s": step.start_s, "duration_s": step.duration_s,
            **{name: times for name, times in step.events.as_dict().items()},
            "zmp_margin_min_m": float(margin.min()), "zmp_outside_share": float(np.mean(margin < 0.0)),
            "tracking_rms_rad": float(np.sqrt(np.mean(err ** 2))), "tracking_max_rad": float(np.abs(err).max()),
            "heel_speed_m_s": step.landing.heel_speed_m_s, "heel_height_m": step.landing.heel_height_m,
            "impact_energy_j": step.landing.energy_lost_j}


def walk_summary(result: dict) -> dict:
    """The contract's keys: ``zmp_margin_min_m``, ``tracking_rms_rad``, ``final`` {Ds, Tc} (the gait the next step
    would walk), ``events`` (per step), ``steps``, ``simulated_s``, ``wall_s`` (the walk, as the Lokomat's: its
    kernels' compiling in ``compile_s``, the synthesis in ``synthesis_s``), with the loop's own time (the compiled
    steps') and its real-time factor."""
    steps = result["steps"]
    events = [step_summary(i, s, roles) for i, (s, roles) in enumerate(zip(steps, result["roles"], strict=True))]
    errors = np.concatenate([tracking_error(s.record) for s in steps])
    final = result["final"]
    loop = result["loop_s"]
    return {"zmp_margin_min_m": min(e["zmp_margin_min_m"] for e in events),
            "tracking_rms_rad": float(np.sqrt(np.mean(errors ** 2))),
            "final": {"Ds": final.Ds, "Tc": final.Tc}, "events": events, "steps": len(steps),
            "simulated_s": result["simulated_s"], "wall_s": result["wall_s"], "compile_s": result["compile_s"],
            "loop_s": loop, "real_time_factor": result["simulated_s"] / loop if loop > 0 else None,
            "synthesis_s": result["synthesis_s"], "gamma": result["gamma"]}
