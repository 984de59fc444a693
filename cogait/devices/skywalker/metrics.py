"""A Skywalker trial's metrics (issue 19's JSON contract): the stance's tracking of its plan, the recovery after each
disturbance, the heel strike's peak force, the swing's clearance, the least normal force the law asked for, the
actuators' peaks against their limits, and each stride's events.

The contact point is the controller's (the heel, then the toe once it is the sole's lowest point), compared with
the target the controller held for it at the same period (eq. 10's virtual point, eq. 12's error).
"""

from __future__ import annotations

import math

import numpy as np

from cogait.devices.skywalker.channels import CHANNELS, SWING, TOE_OFF
from cogait.devices.skywalker.simulate import Run

_R = CHANNELS.ix
#: the distance to the plan within which a disturbed contact point counts as recovered [m] (the issue's 2 mm)
RECOVERED_M = 0.002
#: how long after a heel strike its impact's peak force is looked for [s]
IMPACT_WINDOW_S = 0.05
#: the sole's height above the treadmill at which a swing's foot counts as having left it [m]
RELEASED_M = 0.005


def _finite(x) -> float | None:
    """A JSON number, or None for NaN / inf / no value."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def contact_point(rows: np.ndarray, on_toe: np.ndarray) -> np.ndarray:
    """(n, 2): the foot's point the controller holds in each row, the heel or (where ``on_toe``) the toe, at the
    period's start (the previous row's end; the first row's own)."""
    heel = rows[:, [_R.heel_x, _R.heel_z]]
    toe = rows[:, [_R.toe_x, _R.toe_z]]
    out = np.where(on_toe[:, None], toe, heel)
    if len(rows) > 1:
        out[1:] = np.where(on_toe[1:, None], toe[:-1], heel[:-1])
    return out


def true_contact(rows: np.ndarray) -> np.ndarray:
    """(n, 2): the true contact point each row's command was computed for: the heel, or the toe in toe-off
    (:func:`contact_point`). The controller's own ``contact_x``, ``contact_z`` are what it saw (the marker, or the
    camera's estimate) and would hide its sensing error."""
    return contact_point(rows, rows[:, _R.phase] == TOE_OFF)


def contact_error(rows: np.ndarray) -> np.ndarray:
    """|true contact point - its target| [m] per row (NaN in swing, where there is no target)."""
    point = true_contact(rows)
    return np.hypot(point[:, 0] - rows[:, _R.target_x], point[:, 1] - rows[:, _R.target_z])


def stance_rows(rows: np.ndarray) -> np.ndarray:
    """The rows in a stance phase (heel strike, stance, toe-off)."""
    return rows[:, _R.phase] != SWING


def recovery_times(run: Run) -> list[float | None]:
    """For each disturbance, the time [s] from its pulse's end until the contact point is within RECOVERED_M of the
    plan and stays there until its stance ends (None if it never does, if the stance ended first, or if its stride
    never came)."""
    error, stance = contact_error(run.rows), stance_rows(run.rows)
    return [_recovery(run, error, stance, d) for d in run.config.disturbances]


def pulse_order(run: Run) -> list[int]:
    """The indices of ``run``'s disturbances in the order their pulses begin."""
    pulses = run.config.disturbances
    return sorted(range(len(pulses)), key=lambda i: (pulses[i].stride, pulses[i].t_s))


def recovery_from_undisturbed(run: Run, twin: Run, index: int) -> float | None:
    """For disturbance ``index`` of ``run``, the time [s] from its pulse's end until the contact point is within
    RECOVERED_M of the same point of the foot in ``twin``, the trial with only the pulses that began before it
    (the same noise, which is drawn per stride: the earlier pulses are in both, so their strides line up), and
    stays there until the twin's stance ends or the next pulse begins (None as in :func:`recovery_times`, or if it
    is not back before the next pulse). The point is the one the twin's controller holds (the heel, then the toe),
    so both trials compare one point of the foot. This is the pulse's own effect: the gait's own transients, which
    :func:`recovery_times` counts against every pulse (a landing's, the toe's), are the twin's too and cancel."""
    n = min(len(run.rows), len(twin.rows))
    on_toe = twin.rows[:n, _R.phase] == TOE_OFF
    here, there = contact_point(run.rows[:n], on_toe), contact_point(twin.rows[:n], on_toe)
    order = pulse_order(run)
    rank = order.index(index)
    until = math.inf
    if rank + 1 < len(order):
        following = run.config.disturbances[order[rank + 1]]
        if following.stride <= len(run.stride_starts):
            until = run.stride_starts[following.stride - 1] + following.t_s
    return _recovery(run, np.hypot(*(here - there).T), stance_rows(twin.rows[:n]), run.config.disturbances[index],
                     until)


def _recovery(run: Run, distance: np.ndarray, stance: np.ndarray, pulse, until: float = math.inf) -> float | None:
    """From ``pulse``'s end, the time [s] until ``distance`` (per row) is within RECOVERED_M for the rest of the
    ``stance`` rows it falls in, up to the time ``until`` [s]."""
    if pulse.stride > len(run.stride_starts):
        return None
    # each row's distance is of the point at its period's start (contact_point), a period before the row's time
    t = run.rows[:len(distance), _R.time] - run.config.period_s
    end = run.stride_starts[pulse.stride - 1] + pulse.t_s + pulse.duration_s
    k0 = int(np.searchsorted(t, end))
    k1 = k0
    while k1 < len(t) and stance[k1] and t[k1] < until:
        k1 += 1
    window = distance[k0:k1]
    if window.size == 0:
        return None
    outside = np.flatnonzero(~(window <= RECOVERED_M))
    if outside.size == 0:
        return 0.0
    if outside[-1] + 1 < window.size:
        return float(t[k0 + outside[-1] + 1] - end)
    return None


def swing_clearance(rows: np.ndarray, raised_s: np.ndarray) -> np.ndarray:
    """The sole's lowest point above the treadmill [m] over each swing, from the moment the foot has left the belt
    (the swing's first period with the sole RELEASED_M above it: until then the toe rides the lowering treadmill,
    dragged back by the belt, the last of its toe-off) until the treadmill is back up at the heel-strike level (its
    ``raised_s`` event in that swing; the swing's end if it never is): negative where it scuffs or where the rising
    treadmill meets the foot before it is up; a foot that never leaves the surface counts its whole swing. After the
    raise the heel comes down to land, and its height above the surface is the landing, not a clearance."""
    t = rows[:, _R.time]
    swing = rows[:, _R.phase] == SWING
    gap = np.minimum(rows[:, _R.heel_z], rows[:, _R.toe_z]) - rows[:, _R.surface_z]
    free = gap > RELEASED_M
    keep = np.zeros(len(rows), dtype=bool)
    k = 0
    while k < len(rows):
        if not swing[k]:
            k += 1
            continue
        end = k
        while end < len(rows) and swing[end]:
            end += 1
        raised = raised_s[(raised_s >= t[k]) & (raised_s <= t[end - 1])]
        stop = end if raised.size == 0 else k + int(np.searchsorted(t[k:end], raised[0], side="right"))
        released = np.flatnonzero(free[k:stop])
        # a foot that never clears the surface by RELEASED_M before the raise drags through the swing: all of it
        keep[k + (released[0] if released.size else 0):stop] = True
        k = end
    return gap[keep]


def trial_metrics(run: Run) -> dict:
    """The metrics of ``run`` (see the module docstring); stance errors from the second stride when there is one,
    else from the first (``errors_from_stride`` says which)."""
    rows, config = run.rows, run.config
    t = rows[:, _R.time]
    stance = stance_rows(rows)
    error = contact_error(rows)
    first = 2 if len(run.stride_starts) >= 2 else 1
    since = run.stride_starts[first - 1] if len(run.stride_starts) else 0.0
    counted = stance & (t > since) & np.isfinite(error)
    rms = math.sqrt(float(np.mean(error[counted] ** 2))) if counted.any() else None
    clearance = swing_clearance(rows, run.events.times("cam_raised"))
    strikes = run.events.times("heel_strike")
    peaks = []
    for s in strikes:
        window = (t >= s) & (t <= s + IMPACT_WINDOW_S)
        if window.any():
            peaks.append(float(np.max(rows[window, _R.heel_normal])))
    hw = config.hardware
    cam_rate = np.abs(rows[:, _R.cam_rate])
    recoveries = recovery_times(run)
    worst = None if not recoveries or any(r is None for r in recoveries) else max(recoveries)
    return {
        "stance_rms_error_m": _finite(rms),
        "stance_max_error_m": _finite(np.max(error[counted])) if counted.any() else None,
        "errors_from_stride": first,
        "recovery_s": worst,
        "recoveries_s": recoveries,
        "heel_strike_peak_force_n": _finite(max(peaks)) if peaks else None,
        "min_swing_clearance_m": _finite(np.min(clearance)) if clearance.size else None,
        "min_commanded_normal_force_n": _finite(np.min(rows[stance, _R.force_z])) if stance.any() else None,
        "actuators": {
            "cam_torque_peak_nm": _finite(np.max(np.abs(rows[:, _R.cam_torque_asked]))),
            "cam_torque_limit_nm": hw.cam_torque_limit_nm,
            "cam_torque_saturated_share": _finite(np.mean(rows[:, _R.cam_torque] != rows[:, _R.cam_torque_asked])),
            "cam_speed_peak_rad_s": _finite(np.max(cam_rate)),
            "cam_speed_limit_rad_s": hw.cam_speed_limit_rad_s,
            "belt_speed_peak_m_s": _finite(np.max(np.abs(rows[:, _R.belt_command_asked]))),
            "belt_speed_limit_m_s": hw.belt_speed_limit_m_s,
        },
        "tracked": bool(config.tracked),
        "heel_seen_rms_error_m": _finite(heel_seen_rms(rows)),
        "events": stride_events(run),
        "events_lost": run.events.lost,
        "strides": int(len(run.stride_starts) - (0 if run.completed else 1)),
        "completed": bool(run.completed),
        "simulated_s": _finite(t[-1]) if len(t) else 0.0,
        "wall_s": run.wall_s,
        "compile_s": run.compile_s,
        "real_time_factor": _finite(t[-1] / run.wall_s) if len(t) and run.wall_s > 0 else None,
    }


def heel_seen_rms(rows: np.ndarray) -> float:
    """RMS [m] of the distance between the heel the controller saw for each period's command (the marker, or the
    camera-and-encoder estimate) and the true heel at that period's start (the previous row's end)."""
    if len(rows) < 2:
        return math.nan
    dx = rows[1:, _R.heel_x_seen] - rows[:-1, _R.heel_x]
    dz = rows[1:, _R.heel_z_seen] - rows[:-1, _R.heel_z]
    return math.sqrt(float(np.mean(dx * dx + dz * dz)))


def stride_events(run: Run) -> list[dict]:
    """Per stride (from its heel strike to the next), its start and the times [s] of each named event in it."""
    starts = list(run.stride_starts)
    end = float(run.rows[-1, _R.time]) if len(run.rows) else 0.0
    out = []
    for i, start in enumerate(starts):
        stop = starts[i + 1] if i + 1 < len(starts) else end + 1e-9
        entry = {"stride": i + 1, "start_s": float(start)}
        for name in run.events.events.names:
            times = run.events.times(name)
            entry[name] = [float(x) for x in times[(times >= start) & (times < stop)]]
        out.append(entry)
    return out
