"""The controller's heel from the heel camera and the encoders (``--tracked``): what the seed's camera-based loop
has instead of a 1 kHz marker (SEED-NOTES 002: in stance the heel moves with the belt and the treadmill, so the
encoders observe it at 1 kHz; the 30 Hz camera, about 50 ms late, serves the swing and the heel-strike planning).

The estimate is the leg's state (q, q_dot) in :data:`~cogait.devices.skywalker.channels.ESTIMATE_STATE`. Every
period it moves forward by one step of a model that needs no contact force (:func:`_step`):

- **on the treadmill** (the foot point nearest the surface is on it, within ``contact_tolerance``): that point
  moves with the belt and the surface, v = (-belt speed, -f'(theta) theta_dot), both from the encoders; q_dot =
  J^-1 v through the damped inverse of cogait.models.cartesian. A leg held at the hip and at its contact point has
  no motion of its own, so this is the leg's motion for as long as the foot sticks. An estimate found below the
  surface is put back onto it.
- **off it**: the free leg, by the controller's own model (the forward dynamics of cogait.models.offset_link with the
  knee's extension stop), semi-implicit Euler at the period.

Each period's estimate and encoder readings are kept in a ring. A camera frame stamped t_f arrives ``latency``
later; its innovation nu = heel_camera - heel(q_hat(t_f)) corrects the estimate *at t_f*: q by position_gain J# nu,
and, where the leg was free, q_dot by rate_gain J# nu fps (an alpha-beta filter: the steady state of a Kalman
filter for a constant measurement noise, without carrying a covariance), J# the damped inverse with the wider
``correction_damping`` (near the straight knee the heel's J^-1 would turn millimetres of camera noise into radians).
The periods since t_f are then replayed from the ring's encoder readings, so a late frame corrects the present as
exactly as the model allows (the delayed-measurement filter by recomputation).

The controller then sees the estimate's heel and its velocity (:func:`seen`) in place of the marker's.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cogait.devices.skywalker.cam import drop
from cogait.devices.skywalker.channels import CAMERA, ESTIMATE_STATE, ESTIMATOR, SENSORS
from cogait.models import offset_link as ol
from cogait.models.cartesian import damped_inverse
from cogait.models.link_point import point_jacobian, point_position

_E = ESTIMATE_STATE.ix
_P = ESTIMATOR.ix
_M = SENSORS.ix
_K = CAMERA.ix
#: the ring's columns: the estimate at a period (q, q_dot, and whether the leg was free) and that period's encoders
_Q1, _Q2, _QD1, _QD2, _FREE, _BELT, _CAM, _CAM_RATE = range(8)
RING_COLUMNS = 8


def initial_estimate(state_q: np.ndarray, history: int) -> tuple[np.ndarray, np.ndarray]:
    """(estimate, ring of ``history`` periods) starting at the leg's known posture and rates ``state_q`` (hip,
    knee, their rates): the trial starts from a posture the operator set, as a session starts from a calibration."""
    est = ESTIMATE_STATE.pack(hip=state_q[0], knee=state_q[1], hip_rate=state_q[2], knee_rate=state_q[3],
                              frame_t=-math.inf)
    ring = np.full((history, RING_COLUMNS), np.nan)
    return est, ring


@numba.njit(cache=True, nogil=True)
def _step(q1, q2, qd1, qd2, belt, cam, cam_rate, dt, leg, heel, toe, prof, ep):
    """One period of the model from (q, q_dot) with the period's encoder readings: (q1, q2, qd1, qd2, free)."""
    f, f1, _ = drop(cam, prof)
    surface = ep[_P.top_z] - f
    heel_z = point_position(q1, q2, heel)[1]
    toe_z = point_position(q1, q2, toe)[1]
    depth = surface - min(heel_z, toe_z)
    on_heel = heel_z <= toe_z
    pt = heel if on_heel else toe
    j11, j12, j21, j22 = point_jacobian(q1, q2, pt)
    a11, a12, a21, a22, _, _, lam = damped_inverse(j11, j12, j21, j22, ep[_P.sigma_threshold], ep[_P.damping_max])
    # held by the treadmill, unless it is the toe at the end of its reach (its J near singular, the knee bent about
    # 27 deg): there the belt pulls the toe off the surface rather than carrying it, and the leg swings free
    if depth >= -ep[_P.contact_tolerance] and (on_heel or lam == 0.0):
        vx, vz = -belt, -f1 * cam_rate
        qd1, qd2 = a11 * vx + a12 * vz, a21 * vx + a22 * vz
        if depth > 0.0:  # a foot cannot be inside the treadmill: lift the estimate onto it
            q1 += a12 * depth
            q2 += a22 * depth
        return q1 + dt * qd1, q2 + dt * qd2, qd1, qd2, False
    stop = 0.0
    if q2 < 0.0:
        stop = -ep[_P.knee_stop_stiffness] * q2 - ep[_P.knee_stop_damping] * min(qd2, 0.0)
    qdd1, qdd2 = ol.forward_dynamics(q1, q2, qd1, qd2, 0.0, stop, leg)
    qd1 += dt * qdd1
    qd2 += dt * qdd2
    return q1 + dt * qd1, q2 + dt * qd2, qd1, qd2, True


@numba.njit(cache=True, nogil=True)
def correct(t, dt, sample, sensors, est, ring, leg, heel, toe, prof, ep, camera):
    """Take a frame the sensors newly hold (``camera_t`` later than the last used) into the estimate at its stamp
    and replay the periods since (see the module docstring); ``est`` is the estimate at time ``t`` (``sample``)."""
    n = ring.shape[0]
    stamp = sensors[_M.camera_t]
    if math.isnan(stamp) or not stamp > est[_E.frame_t]:
        return
    est[_E.frame_t] = stamp
    back = int(round((t - stamp) / dt))
    if back < 0 or back >= n - 1:
        return
    k = (sample - back) % n
    row = ring[k]
    if math.isnan(row[_Q1]):
        return
    q1, q2, qd1, qd2 = row[_Q1], row[_Q2], row[_QD1], row[_QD2]
    hx, hz = point_position(q1, q2, heel)
    nx, nz = sensors[_M.camera_x] - hx, sensors[_M.camera_z] - hz
    j11, j12, j21, j22 = point_jacobian(q1, q2, heel)
    wide = ep[_P.correction_damping]
    a11, a12, a21, a22, _, _, _ = damped_inverse(j11, j12, j21, j22, wide, wide)
    d1, d2 = a11 * nx + a12 * nz, a21 * nx + a22 * nz
    if not (math.isfinite(d1) and math.isfinite(d2)):  # a frame that cannot be used is not taken in
        return
    q1 += ep[_P.position_gain] * d1
    q2 += ep[_P.position_gain] * d2
    if row[_FREE] > 0.5:  # on the treadmill the rates are the encoders'
        qd1 += ep[_P.rate_gain] * d1 * camera[_K.fps]
        qd2 += ep[_P.rate_gain] * d2 * camera[_K.fps]
    row[_Q1], row[_Q2], row[_QD1], row[_QD2] = q1, q2, qd1, qd2
    for i in range(back):  # replay the periods from the frame's to this one on their own encoder readings
        src = ring[(sample - back + i) % n]
        q1, q2, qd1, qd2, free = _step(q1, q2, qd1, qd2, src[_BELT], src[_CAM], src[_CAM_RATE], dt, leg, heel, toe,
                                       prof, ep)
        dst = ring[(sample - back + i + 1) % n]
        dst[_Q1], dst[_Q2], dst[_QD1], dst[_QD2], dst[_FREE] = q1, q2, qd1, qd2, 1.0 if free else 0.0
    est[_E.hip], est[_E.knee], est[_E.hip_rate], est[_E.knee_rate] = q1, q2, qd1, qd2


@numba.njit(cache=True, nogil=True)
def seen(est, heel, sensors):
    """Write the estimate's heel and its velocity into ``sensors``' heel fields: what the controller sees."""
    q1, q2, qd1, qd2 = est[_E.hip], est[_E.knee], est[_E.hip_rate], est[_E.knee_rate]
    x, z = point_position(q1, q2, heel)
    j11, j12, j21, j22 = point_jacobian(q1, q2, heel)
    sensors[_M.heel_x], sensors[_M.heel_z] = x, z
    sensors[_M.heel_vx] = j11 * qd1 + j12 * qd2
    sensors[_M.heel_vz] = j21 * qd1 + j22 * qd2


@numba.njit(cache=True, nogil=True)
def propagate(dt, sample, sensors, est, ring, leg, heel, toe, prof, ep):
    """The estimate one period of ``dt`` later on this period's encoder readings, both kept in the ring (the
    estimate at ``sample``, with this period's encoders; the next sample's estimate, free or not)."""
    n = ring.shape[0]
    belt, cam, cam_rate = sensors[_M.belt_speed], sensors[_M.cam], sensors[_M.cam_rate]
    row = ring[sample % n]
    row[_Q1], row[_Q2], row[_QD1], row[_QD2] = est[_E.hip], est[_E.knee], est[_E.hip_rate], est[_E.knee_rate]
    row[_BELT], row[_CAM], row[_CAM_RATE] = belt, cam, cam_rate
    q1, q2, qd1, qd2, free = _step(est[_E.hip], est[_E.knee], est[_E.hip_rate], est[_E.knee_rate], belt, cam,
                                   cam_rate, dt, leg, heel, toe, prof, ep)
    est[_E.hip], est[_E.knee], est[_E.hip_rate], est[_E.knee_rate] = q1, q2, qd1, qd2
    nxt = ring[(sample + 1) % n]
    nxt[_Q1], nxt[_Q2], nxt[_QD1], nxt[_QD2], nxt[_FREE] = q1, q2, qd1, qd2, 1.0 if free else 0.0
