"""What a stride of n samples holds before the plant moves, per sample and joint.

The nominal gait phi_gen and its phase derivatives at each leg's phase u (eq. 5 scales and shifts them
with the stride's parameters), the patient's desired motion (re-synchronised at heel strike) and the
treadmill's ankle force. All of it depends on n and the trial's fixed inputs only,
and a trial visits few stride lengths (five or so of 100 strides), so :class:`StrideProfiles` fills
each once; the 1-kHz kernel then reads rows in order instead of interpolating the fine phase table
three times per sample.

Layout (n, PROFILE, 4): sample, quantity, lane. The lanes are the kernel's (:mod:`lanes`): right hip,
left hip, right knee, left knee, so one aligned load gives a quantity for all four joints. A leg's
quantity (the ankle force) fills lanes (right, left, right, left).
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.devices.lokomat.reference import leg_phase
from cogait.gait.phase_table import D2F_COLUMN, DF_COLUMN, F_COLUMN, interpolate, lerp
from cogait.layout import Layout
from cogait.patient.stance_load import ground_force
from cogait.patient.virtual_patient import PREFERRED_STRIDE, desired_motion

PROFILE = Layout("profile", [("f", "rad"), ("df", "rad"), ("d2f", "rad"), ("desired", "rad"),
                             ("desired_velocity", "rad/s"), ("force_x", "N"), ("force_z", "N")])
F, DF, D2F, DES, DESD, FORCE_X, FORCE_Z = PROFILE.ix
N_COLUMNS = PROFILE.size
N_LANES = 4


@numba.njit(cache=True, nogil=True, inline="always")
def joint_lane(leg, joint):
    """The lane of leg (0 right, 1 left) and joint (0 hip, 1 knee): the joint's place in the channels' order
    (:data:`cogait.devices.lokomat.channels.JOINTS`)."""
    return 2 * joint + leg


@numba.njit(cache=True, nogil=True)
def fill_stride_profile(dt, table, patient, treadmill, out):
    """Fill ``out`` (n, N_COLUMNS, 4) for a stride of n samples of ``dt`` [s]; the right leg's phase is
    u = k / n, the left leg's u + 1/2 (mod 1)."""
    n = out.shape[0]
    rate = 1.0 / (n * dt)  # du/dt [1/s]
    ratio = n * dt / patient[PREFERRED_STRIDE]  # robot stride / patient's preferred stride duration
    half = n // 2
    for leg in range(2):
        if leg == 1 and 2 * half == n:  # the left leg's phase u + 1/2 is the right leg's row k + n/2
            for k in range(n):
                source = k + half if k < n - half else k + half - n
                for c in range(N_COLUMNS):
                    out[k, c, 1] = out[source, c, 0]
                    out[k, c, 3] = out[source, c, 2]
            return
        for k in range(n):
            u = leg_phase(k, n, leg)
            i, w = interpolate(table, u)
            for j in range(2):
                lane = joint_lane(leg, j)
                out[k, F, lane] = lerp(table, i, w, F_COLUMN[j])
                out[k, DF, lane] = lerp(table, i, w, DF_COLUMN[j])
                out[k, D2F, lane] = lerp(table, i, w, D2F_COLUMN[j])
            des_h, des_k, desd_h, desd_k = desired_motion(u, rate, ratio, table, patient)
            out[k, DES, leg] = des_h
            out[k, DES, 2 + leg] = des_k
            out[k, DESD, leg] = desd_h
            out[k, DESD, 2 + leg] = desd_k
            fx, fz = ground_force(u, treadmill)
            for lane in (leg, 2 + leg):
                out[k, FORCE_X, lane] = fx
                out[k, FORCE_Z, lane] = fz


class StrideProfiles:
    """The profile of each stride length a trial visits, filled on first use."""

    def __init__(self, dt: float, table: np.ndarray, patient: np.ndarray, treadmill: np.ndarray):
        self._args = (dt, table, patient, treadmill)
        self._profiles: dict[int, np.ndarray] = {}

    def __call__(self, n: int) -> np.ndarray:
        """The (n, N_COLUMNS, 4) profile of a stride of n samples."""
        profile = self._profiles.get(n)
        if profile is None:
            profile = np.empty((n, N_COLUMNS, N_LANES))
            fill_stride_profile(*self._args, profile)
            self._profiles[n] = profile
        return profile
