"""One stride of the Skywalker as one compiled loop: sense -> control -> plant, per control period (DESIGN.md: the
composition of the per-sample steps), until the next heel strike or a sample limit.

A stride is the samples between two heel strikes (the plant's event, refined between samples). The loop logs the
device's events (:data:`EVENTS`: the plant's four contact events, the stance's planned end, the cam's raise back
to the heel-strike level) and records :data:`~cogait.devices.skywalker.channels.CHANNELS` each period.
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.devices.events import RISING, Events, log_event
from cogait.devices.skywalker.channels import CHANNELS, CONTROLLER, CONTROLLER_STATE, PLANT_STATE, SENSORS, SWING
from cogait.devices.skywalker.controller import control
from cogait.devices.skywalker.plant import HEEL_STRIKE_EVENT, PLANT_EVENTS, forces, period
from cogait.models.link_point import point_jacobian, point_position

_S = PLANT_STATE.ix
_M = SENSORS.ix
_X = CONTROLLER_STATE.ix
_C = CONTROLLER.ix
_R = CHANNELS.ix
_N_SENSORS = SENSORS.size

#: every event of the device: the plant's, then the controller's
EVENTS = Events((*PLANT_EVENTS.names, "stance_end", "cam_raised"), (*PLANT_EVENTS.directions, RISING, RISING))
STANCE_END_EVENT, CAM_RAISED_EVENT = 4, 5


@numba.njit(cache=True, nogil=True)
def sense(state, heel, noise, sensors):
    """What the device measures (:data:`SENSORS`): the heel marker (true position and velocity plus ``noise``, the
    idealised 1 kHz marker) and the encoders (cam, belt: exact)."""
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


@numba.njit(cache=True, nogil=True)
def disturbance(t, pulses):
    """(hip, knee) torque [N m] at ``t`` of the rectangular ``pulses`` (rows: start [s], end [s], hip, knee)."""
    hip, knee = 0.0, 0.0
    for i in range(pulses.shape[0]):
        if pulses[i, 0] <= t < pulses[i, 1]:
            hip += pulses[i, 2]
            knee += pulses[i, 3]
    return hip, knee


@numba.njit(cache=True, nogil=True)
def run_stride(state_io, cs, t0, dt, limit, noise, pulses, leg, heel, toe, contact, prof, plant,
               cp, leg_m, heel_m, toe_m, prof_m, rows, log, count, first):
    """Up to ``limit`` periods from ``t0``: stops after the period in which the heel strikes after a swing (the
    stance's planned end began one; a bounce of the heel within the stance is no stride's end, nor a strike in the
    stride's first ``first`` seconds). Returns (periods run, event count, whether it stopped at a heel strike);
    ``state_io`` and ``cs`` hold the state reached."""
    sensors = np.zeros(_N_SENSORS)
    state = state_io.copy()
    swung = False
    for k in range(limit):
        t = t0 + k * dt
        sense(state, heel, noise[k], sensors)
        was_swing = cs[_X.phase] == SWING
        since_before = t - cs[_X.swing_t0]
        (torque, belt, asked_torque, asked_belt, tx, tz, cx, cz, fx, fz,
         ended) = control(t, sensors, cs, cp, leg_m, heel_m, toe_m, prof_m)
        if ended:
            swung = True
            count = log_event(log, count, STANCE_END_EVENT, cs[_X.plan_t0] + cs[_X.plan_t_f], t0 / dt + k)
        raised_at = cs[_X.swing_t0] + cp[_C.raised_by_s]
        if was_swing and cs[_X.phase] == SWING and since_before < cp[_C.raised_by_s] <= since_before + dt:
            count = log_event(log, count, CAM_RAISED_EVENT, raised_at, t0 / dt + k)
        hip_d, knee_d = disturbance(t, pulses)
        before = count
        state, count = period(state, t, dt, torque, belt, hip_d, knee_d, leg, heel, toe, contact, prof, plant, log,
                              count, t0 / dt + k)
        hd, hn, ht, td, tn, tt, surface_z, _, _, _ = forces(state, leg, heel, toe, contact, prof, plant)
        row = rows[k]
        row[_R.time] = t + dt
        row[_R.hip], row[_R.knee] = state[_S.hip], state[_S.knee]
        row[_R.hip_rate], row[_R.knee_rate] = state[_S.hip_rate], state[_S.knee_rate]
        row[_R.heel_x], row[_R.heel_z] = point_position(state[_S.hip], state[_S.knee], heel)
        row[_R.toe_x], row[_R.toe_z] = point_position(state[_S.hip], state[_S.knee], toe)
        row[_R.surface_z], row[_R.cam], row[_R.cam_rate] = surface_z, state[_S.cam], state[_S.cam_rate]
        row[_R.belt_speed] = state[_S.belt_speed]
        row[_R.heel_normal], row[_R.heel_tangential], row[_R.toe_normal], row[_R.toe_tangential] = hn, ht, tn, tt
        row[_R.cam_torque], row[_R.belt_command] = torque, belt
        row[_R.cam_torque_asked], row[_R.belt_command_asked] = asked_torque, asked_belt
        row[_R.phase] = cs[_X.phase]
        row[_R.contact_x], row[_R.contact_z], row[_R.target_x], row[_R.target_z] = cx, cz, tx, tz
        row[_R.force_x], row[_R.force_z] = fx, fz
        row[_R.hip_disturbance], row[_R.knee_disturbance] = hip_d, knee_d
        for i in range(before, min(count, log.shape[0])):
            if swung and log[i, 0] == HEEL_STRIKE_EVENT and log[i, 1] >= t0 + first:
                state_io[:] = state
                return k + 1, count, True
    state_io[:] = state
    return limit, count, False
