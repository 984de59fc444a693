"""The heel camera as the device sees it, one control period at a time: frames at its own rate, each stamped at
mid-exposure and delivered to the controller a fixed latency later (seed 002, Fig. 5: 30 Hz; SEED-NOTES 002: about
50 ms late).

A frame's content is what the tracker (cogait.estimation.heel_marker) would report: the heel marker's centre in
the sagittal plane, the true heel at the frame's stamp plus the tracker's noise. The tracker itself runs on video
(``cogait skywalker track``); the closed loop takes its output at the rate and the delay a real camera and tracker
give, which is what the controller must live with. Frames are taken at the first control period at or after each
mid-exposure time (the loop's 1 ms grid), so the stamp is exact and the period's state is the frame's.

The state (:data:`~cogait.devices.skywalker.channels.CAMERA_STATE`) holds the frames in flight; a frame is delivered
in the first period at or after its due time, into the sensors' ``camera_x``, ``camera_z``, ``camera_t``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cogait.devices.skywalker.channels import CAMERA, CAMERA_SLOTS, CAMERA_STATE, SENSORS

_K = CAMERA.ix
_Q = CAMERA_STATE.ix
_M = SENSORS.ix
_SLOT = 4  # fields per frame in flight: stamp, x, z, due
_FIRST = _Q.t0


def initial_camera(first_frame_s: float = 0.0) -> np.ndarray:
    """A camera with no frame taken yet, its first at ``first_frame_s`` [s]."""
    state = CAMERA_STATE.zeros()
    state[:] = math.nan
    state[_Q.next_t] = first_frame_s
    return state


@numba.njit(cache=True, nogil=True)
def camera_step(t, heel_x, heel_z, noise, cam, params, sensors):
    """At time ``t`` [s], with the true heel at (``heel_x``, ``heel_z``) [m]: take a frame if one is due (its heel
    plus ``noise`` [m, two values]), deliver those whose latency has passed, and write the last delivered into
    ``sensors``. A frame that finds every slot taken is dropped (the tracker's queue is full)."""
    if t >= cam[_Q.next_t] - 1e-12:
        for i in range(CAMERA_SLOTS):
            k = _FIRST + _SLOT * i
            if math.isnan(cam[k]):
                cam[k], cam[k + 1], cam[k + 2] = t, heel_x + noise[0], heel_z + noise[1]
                cam[k + 3] = t + params[_K.latency]
                break
        cam[_Q.next_t] += 1.0 / params[_K.fps]
    for i in range(CAMERA_SLOTS):
        k = _FIRST + _SLOT * i
        if not math.isnan(cam[k]) and t >= cam[k + 3] - 1e-12:
            if not cam[k] <= cam[_Q.delivered_t]:  # of two frames due together the later stands
                cam[_Q.delivered_t], cam[_Q.delivered_x], cam[_Q.delivered_z] = cam[k], cam[k + 1], cam[k + 2]
            cam[k] = math.nan
    sensors[_M.camera_x] = cam[_Q.delivered_x]
    sensors[_M.camera_z] = cam[_Q.delivered_z]
    sensors[_M.camera_t] = cam[_Q.delivered_t]
