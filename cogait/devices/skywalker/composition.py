"""One stride of the Skywalker as one compiled loop: sense -> control -> plant, per control period (DESIGN.md: the
composition of the per-sample steps), until the next heel strike or a sample limit.

A stride is the samples between two heel strikes after a swing (the plant's events, refined between samples:
:func:`stride_boundary`). The loop logs the
device's events (:data:`EVENTS`: the plant's four contact events, the stance's planned end, the cam's raise back
to the heel-strike level) and records :data:`~cogait.devices.skywalker.channels.CHANNELS` each period.
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.devices.events import EVENT_ROW, RISING, Events, log_event
from cogait.devices.skywalker.cam import drop
from cogait.devices.skywalker.channels import (
    CHANNELS,
    CONTROLLER,
    CONTROLLER_STATE,
    ESTIMATOR,
    PLANT_STATE,
    SENSORS,
    SWING,
)
from cogait.devices.skywalker.controller import CLOCK_TOLERANCE_S, control
from cogait.devices.skywalker.heel_camera import camera_step
from cogait.devices.skywalker.heel_estimate import correct, propagate, seen
from cogait.devices.skywalker.plant import HEEL_STRIKE_EVENT, PLANT_EVENTS, TOE_OFF_EVENT, forces, period
from cogait.models.link_point import point_jacobian, point_position

_S = PLANT_STATE.ix
_M = SENSORS.ix
_X = CONTROLLER_STATE.ix
_C = CONTROLLER.ix
_R = CHANNELS.ix
_N_SENSORS = SENSORS.size
_E = EVENT_ROW.ix
_ON = ESTIMATOR.ix.on
#: the treadmill counts as lowered once its surface is this far below the heel-strike level, and as raised again
#: within this much of it [m]
RAISED_MARGIN_M = 0.005
RAISED_TOLERANCE_M = 1e-3

#: every event of the device: the plant's, then the controller's
EVENTS = Events((*PLANT_EVENTS.names, "stance_end", "cam_raised"), (*PLANT_EVENTS.directions, RISING, RISING))
STANCE_END_EVENT, CAM_RAISED_EVENT = EVENTS.index("stance_end"), EVENTS.index("cam_raised")


@numba.njit(cache=True, nogil=True)
def sense(state, heel, noise, sensors):
    """What the device measures each period (:data:`SENSORS` but the camera's fields, which
    cogait.devices.skywalker.heel_camera writes): the heel marker (true position and velocity plus ``noise``, the
    idealised 1 kHz marker), the encoders (cam, belt: exact) and the cam drive's torque over the last period."""
    q1, q2, qd1, qd2 = state[_S.hip], state[_S.knee], state[_S.hip_rate], state[_S.knee_rate]
    x, z = point_position(q1, q2, heel)
    j11, j12, j21, j22 = point_jacobian(q1, q2, heel)
    sensors[_M.heel_x] = x + noise[0]
    sensors[_M.heel_z] = z + noise[1]
    sensors[_M.heel_vx] = j11 * qd1 + j12 * qd2 + noise[2]
    sensors[_M.heel_vz] = j21 * qd1 + j22 * qd2 + noise[3]
    sensors[_M.cam] = state[_S.cam]
    sensors[_M.cam_rate] = state[_S.cam_rate]
    sensors[_M.belt_position] = state[_S.belt_position]
    sensors[_M.belt_speed] = state[_S.belt_speed]
    sensors[_M.cam_torque] = state[_S.cam_torque]


@numba.njit(cache=True, nogil=True)
def disturbance(t, pulses):
    """(hip, knee) torque [N m] at ``t`` of the rectangular ``pulses`` (rows: start [s], end [s], hip, knee), a
    pulse's edges met as the controller's deadlines are (within CLOCK_TOLERANCE_S)."""
    hip, knee = 0.0, 0.0
    for i in range(pulses.shape[0]):
        if pulses[i, 0] <= t + CLOCK_TOLERANCE_S < pulses[i, 1]:
            hip += pulses[i, 2]
            knee += pulses[i, 3]
    return hip, knee


#: no stride is shorter than this [s]: a heel strike sooner after the stride's own is a bounce
STRIDE_MIN_S = 0.1


@numba.njit(cache=True, nogil=True)
def stride_boundary(event, time, swung, earliest):
    """Where a stride ends, from the plant's events alone (so that the compiled loop and the Device, which sees no
    controller, cut the same strides): (whether plant event ``event`` at ``time`` [s] ends it, whether the foot has
    swung since it began). The toe leaving the treadmill arms it; the next heel strike at ``earliest`` [s] or later
    ends it (a bounce of the heel within the stance, the toe still down, does not)."""
    if event == TOE_OFF_EVENT:
        return False, True
    if event == HEEL_STRIKE_EVENT and swung and time >= earliest:
        return True, False
    return False, swung


@numba.njit(cache=True, nogil=True)
def run_stride(state_io, cs, k0, dt, limit, noise, pulses, leg, heel, toe, contact, prof, plant,
               cp, leg_m, heel_m, toe_m, prof_m, cam, camera, est, ring, ep, rows, log, count, earliest):
    """Up to ``limit`` periods from the sample ``k0`` (time k0 dt): stops after the period in which the stride ends
    (:func:`stride_boundary`: the heel strikes after the toe has left the treadmill, at ``earliest`` [s] or later).
    ``pulses`` hold absolute times. Returns (periods run,
    event count, whether it stopped at a heel strike, that strike's refined time [s]); ``state_io`` and ``cs``
    hold the state reached.

    ``noise`` (limit, 6): the marker's (x, z, vx, vz) and the camera frame's (x, z) for each period. The heel camera
    (``cam``, ``camera``) runs always; with the estimator on (``ep``), the controller sees the heel estimated from it
    and the encoders (``est``, ``ring``: cogait.devices.skywalker.heel_estimate) instead of the marker.

    Besides the plant's contact events and the stance's planned end it logs ``cam_raised``: where, in a swing, the
    treadmill's surface comes back up to the heel-strike level after having been lowered (the surface's height
    between two periods, interpolated)."""
    sensors = np.zeros(_N_SENSORS)
    state = state_io.copy()
    swung = False
    strike_z = cp[_C.top_z] - drop(cp[_C.strike_cam], prof_m)[0]
    lowered = False
    surface_before = forces(state, leg, heel, toe, contact, prof, plant)[6]
    for k in range(limit):
        sample = k0 + k
        t = sample * dt
        sense(state, heel, noise[k], sensors)
        true_x, true_z = point_position(state[_S.hip], state[_S.knee], heel)
        camera_step(t, true_x, true_z, noise[k, 4:6], cam, camera, sensors)
        tracked = ep[_ON] > 0.5
        if tracked:
            correct(t, dt, sample, sensors, est, ring, leg_m, heel_m, toe_m, prof_m, ep, camera)
            seen(est, heel_m, sensors)
        seen_x, seen_z = sensors[_M.heel_x], sensors[_M.heel_z]
        (torque, belt, asked_torque, asked_belt, tx, tz, cx, cz, fx, fz,
         ended) = control(t, sensors, cs, cp, leg_m, heel_m, toe_m, prof_m)
        if tracked:
            propagate(dt, sample, sensors, est, ring, leg_m, heel_m, toe_m, prof_m, ep)
        if ended:
            count = log_event(log, count, STANCE_END_EVENT, cs[_X.plan_t0] + cs[_X.plan_t_f], sample)
        hip_d, knee_d = disturbance(t, pulses)
        before = count
        state, count, kin, at = period(state, t, dt, torque, belt, hip_d, knee_d, leg, heel, toe, contact, prof, plant,
                                       log, count, sample)
        _, hn, ht, _, tn, tt, surface_z, _, _, _ = at
        _, _, _, _, heel_at, toe_at = kin
        if cs[_X.phase] == SWING:
            if surface_z < strike_z - RAISED_MARGIN_M:
                lowered = True
            elif lowered and surface_z >= strike_z - RAISED_TOLERANCE_M:
                rise = surface_z - surface_before
                crossing = (strike_z - RAISED_TOLERANCE_M - surface_before) / rise if rise > 0.0 else 1.0
                count = log_event(log, count, CAM_RAISED_EVENT, t + min(max(crossing, 0.0), 1.0) * dt, sample)
                lowered = False
        surface_before = surface_z
        row = rows[k]
        row[_R.time] = t + dt
        row[_R.hip], row[_R.knee] = state[_S.hip], state[_S.knee]
        row[_R.hip_rate], row[_R.knee_rate] = state[_S.hip_rate], state[_S.knee_rate]
        row[_R.heel_x], row[_R.heel_z] = heel_at[0], heel_at[1]
        row[_R.toe_x], row[_R.toe_z] = toe_at[0], toe_at[1]
        row[_R.surface_z], row[_R.cam], row[_R.cam_rate] = surface_z, state[_S.cam], state[_S.cam_rate]
        row[_R.belt_speed] = state[_S.belt_speed]
        row[_R.heel_normal], row[_R.heel_tangential], row[_R.toe_normal], row[_R.toe_tangential] = hn, ht, tn, tt
        row[_R.cam_torque], row[_R.belt_command] = torque, belt
        row[_R.cam_torque_asked], row[_R.belt_command_asked] = asked_torque, asked_belt
        row[_R.phase] = cs[_X.phase]
        row[_R.contact_x], row[_R.contact_z], row[_R.target_x], row[_R.target_z] = cx, cz, tx, tz
        row[_R.force_x], row[_R.force_z] = fx, fz
        row[_R.hip_disturbance], row[_R.knee_disturbance] = hip_d, knee_d
        row[_R.heel_x_seen], row[_R.heel_z_seen] = seen_x, seen_z
        row[_R.load_seen] = cs[_X.load]
        for i in range(before, min(count, log.shape[0])):
            ends, swung = stride_boundary(log[i, _E.event], log[i, _E.time], swung, earliest)
            if ends:
                state_io[:] = state
                return k + 1, count, True, log[i, _E.time]
    state_io[:] = state
    return limit, count, False, np.nan
