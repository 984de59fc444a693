"""What a trial's user should hear: before it, the wishes the therapist's bounds keep out of reach; after it, what
went wrong in a trial that ran: a drive at its limit, a parameter held at the therapist's bound, a runaway.

A trial can finish and still mean nothing: with a current limit of a microampere the leg hangs, with zero
position gains it swings free, with an impedance of 1e5 N m/rad the loop rings. Each finding is reported in
the metrics' ``diagnostics`` and as a sentence for the command line's notes:

- ``drive_saturation``: per joint, the share of strides in which a measured drive torque came within 10 % of
  what the drive can give at its weakest linkage angle (K_T,min k_m i_max);
- ``tracking_error_deg``: per joint, the RMS of measured angle minus reference over the last 10 strides;
- ``params_at_bound``: the strides each trajectory parameter spent on a bound of its box;
- ``runaway``: the orthosis no longer follows its reference (tracking error above RUNAWAY_TRACKING_DEG) or the
  adaptation moved the reference away from the patient (an error change above RUNAWAY_ERROR_CHANGE).
"""

from __future__ import annotations

import numpy as np

from cogait.adaptation.jezernik2004.coupling import angle_extremes
from cogait.adaptation.jezernik2004.parameterisation import PARAM_NAMES
from cogait.devices.lokomat.config import HIP_DRIVE_ROM_DEG, KNEE_DRIVE_ROM_DEG, LokomatConfig
from cogait.gait.nominal import NominalGait
from cogait.gait.phase_table import phase_table_of
from cogait.units import DEG_PER_RAD, RAD_PER_DEG

SATURATION_SHARE = 0.9  # a measured torque this close to the drive's least capacity counts as at the limit
LOOSE_TRACKING_DEG = 1.0  # a Lokomat-class position loop holds its reference to a few tenths of a degree
RUNAWAY_TRACKING_DEG = 5.0
RUNAWAY_ERROR_CHANGE = 1.0  # +100 %: the reference ended twice as far from the patient's gait as it started
LAST_STRIDES = 10
_BOUND_FIELDS = {"a1": "hip_a", "c1": "hip_c", "d1": "hip_d_deg", "a2": "knee_a", "c2": "knee_c", "d2": "knee_d_deg"}


def drive_capacity_nm(config: LokomatConfig) -> np.ndarray:
    """The least torque (hip, knee) [N m] each drive can give over its range: min K_T times k_m i_max."""
    out = []
    for drive, rom in ((config.hardware.hip_drive, HIP_DRIVE_ROM_DEG), (config.hardware.knee_drive,
                                                                         KNEE_DRIVE_ROM_DEG)):
        q = np.linspace(rom[0], rom[1], 91) * RAD_PER_DEG
        motor = drive.motor
        out.append(float(np.min(drive.linkage.transmission_gain(q))) * motor.torque_constant_nm_per_a
                   * motor.current_limit_a)
    return np.array(out)


def trial_diagnostics(config: LokomatConfig, params: np.ndarray, tracking_rms: np.ndarray,
                      peak_measured: np.ndarray, metrics: dict) -> tuple[dict, list[str]]:
    """(the ``diagnostics`` dict, the notes) of a trial: ``params`` (strides + 1, 6), ``tracking_rms`` and
    ``peak_measured`` (strides, 2) from the stride loop (NaN where no samples were watched)."""
    out: dict = {}
    notes: list[str] = []
    joints = ("hip", "knee")
    watched = bool(np.all(np.isfinite(tracking_rms)))
    if watched:
        at_limit = peak_measured >= SATURATION_SHARE * drive_capacity_nm(config)
        out["drive_saturation"] = {j: float(np.mean(at_limit[:, i])) for i, j in enumerate(joints)}
        last = tracking_rms[-LAST_STRIDES:]
        tracking = np.sqrt(np.mean(last**2, axis=0)) * DEG_PER_RAD
        out["tracking_error_deg"] = {j: float(tracking[i]) for i, j in enumerate(joints)}
        for i, j in enumerate(joints):
            if LOOSE_TRACKING_DEG < tracking[i] <= RUNAWAY_TRACKING_DEG:
                notes.append(f"the {j} tracks its reference to {tracking[i]:.1f} deg RMS over the last "
                             f"{LAST_STRIDES} strides: the controller is soft (its gains) or overloaded")
        for j, share in out["drive_saturation"].items():
            if share > 0.0:
                margin = 100 * (1 - SATURATION_SHARE)
                notes.append(f"the {j} drive came within {margin:.0f} % of the least torque it can give (its current "
                             f"limit at its weakest linkage angle) in {100 * share:.0f} % of the strides: it may "
                             "saturate (hardware.*_drive.motor.current_limit_a, the gains, or the load)")
    else:
        tracking = np.zeros(2)
    if metrics.get("algorithm", "none") != "none":
        lower, upper = config.adaptation_settings().bounds.arrays()
        adapted = params[config.baseline_strides + 1:-1]  # the strides run on adapted references (the last
        # row, the final set, repeats the last stride's)
        tol = 1e-9 * np.maximum(1.0, np.abs(np.concatenate([lower, upper])))
        on_bound = (np.abs(adapted - lower) <= tol[:6]) | (np.abs(adapted - upper) <= tol[6:])
        held = {name: int(on_bound[:, i].sum()) for i, name in enumerate(PARAM_NAMES)
                if on_bound[:, i].any() and lower[i] < upper[i]}
        out["params_at_bound"] = held
        for name, count in held.items():
            i = PARAM_NAMES.index(name)
            final = params[-1, i]
            bound = lower[i] if abs(final - lower[i]) <= abs(final - upper[i]) else upper[i]
            shown = f"{bound * DEG_PER_RAD:g} deg" if name.startswith("d") else f"{bound:g}"
            notes.append(f"{name} sat on its bound {shown} for {count} of {adapted.shape[0]} strides "
                         f"(adaptation.bounds.{_BOUND_FIELDS[name]})")
    errors = [metrics.get(f"{j}_error_change", np.nan) for j in joints]
    worst_error = max((e for e in errors if np.isfinite(e)), default=0.0)
    runaway = bool(np.any(tracking > RUNAWAY_TRACKING_DEG) or worst_error > RUNAWAY_ERROR_CHANGE
                   or not np.all(np.isfinite(params)))
    out["runaway"] = runaway
    if runaway:
        what = []
        if np.any(tracking > RUNAWAY_TRACKING_DEG):
            worst = joints[int(np.argmax(tracking))]
            what.append(f"the orthosis does not follow its reference ({worst} tracking error "
                        f"{float(np.max(tracking)):.1f} deg RMS over the last {LAST_STRIDES} strides)")
        if worst_error > RUNAWAY_ERROR_CHANGE:
            what.append(f"the reference ended {100 * worst_error:+.0f} % farther from the patient's gait")
        notes.append("the trial ran away: " + "; ".join(what or ["its parameters are not finite"]))
    return out, notes


def unreachable_wishes(config: LokomatConfig) -> list[str]:
    """Before a trial: a sentence for each part of the patient's desired gait that the therapist's bounds keep the
    reference from reaching (the adaptation stops at the bound)."""
    if config.algorithm == "none":
        return []
    bounds = config.adaptation_settings().bounds
    lower, upper = bounds.arrays()
    wanted = config.patient.walked.pack()
    notes = []
    for i, name in enumerate(PARAM_NAMES):
        if lower[i] <= wanted[i] <= upper[i] or (name == "c2" and wanted[4] == wanted[1] and not
                                                 lower[1] <= wanted[1] <= upper[1]):
            continue  # (the walked c2 is c1: one note for the shared period)
        bound = lower[i] if wanted[i] < lower[i] else upper[i]
        scale, unit = (DEG_PER_RAD, " deg") if name.startswith("d") else (1.0, "")
        walked = " (the stride both joints walk)" if name.startswith("c") else ""
        notes.append(f"the patient wants {name} = {wanted[i] * scale:g}{unit}{walked}, beyond the therapist's bound "
                     f"{bound * scale:g}{unit} (adaptation.bounds.{_BOUND_FIELDS[name]}): the reference stops there")
    table = phase_table_of(NominalGait(config.stride_period_s))
    extremes = angle_extremes(table)
    for j, (joint, field) in enumerate((("hip", "hip_range_deg"), ("knee", "knee_range_deg"))):
        a, d = wanted[3 * j], wanted[3 * j + 2]
        low, high = sorted((a * extremes[2 * j] + d, a * extremes[2 * j + 1] + d))
        allowed = getattr(bounds, field)
        if low * DEG_PER_RAD < allowed[0] or high * DEG_PER_RAD > allowed[1]:
            notes.append(f"the patient's {joint} moves over {low * DEG_PER_RAD:.1f} .. {high * DEG_PER_RAD:.1f} deg, "
                         f"outside the therapist's range of motion {allowed[0]:g} .. {allowed[1]:g} deg "
                         f"(adaptation.bounds.{field}): the reference stays inside it")
    return notes
