"""The fused kernel's per-stride profile (cogait.devices.lokomat._fast.profile) against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat._fast import profile as P
from cogait.gait.nominal import NominalGait, fourier_series
from cogait.gait.phase_table import phase_table_of
from cogait.patient.stance_load import PrescribedStanceLoad
from cogait.patient.virtual_patient import VirtualPatient

GAIT = NominalGait(2.0)
DT = 0.001
TREADMILL = PrescribedStanceLoad(enabled=True, body_weight_unloading=0.7, stance_fraction=0.6, belt_friction=0.1)


def _profile(n: int, patient: VirtualPatient) -> np.ndarray:
    profiles = P.StrideProfiles(DT, phase_table_of(GAIT), patient.pack(GAIT.stride_period_s),
                                TREADMILL.pack(75.0, 9.81))
    return profiles(n)


def _leg_phases(n: int, leg: int) -> np.ndarray:
    return (np.arange(n) / n + 0.5 * leg) % 1.0


@pytest.mark.parametrize("n", [2000, 1999, 2037])
def test_nominal_gait_columns_are_the_fourier_series(n):
    """Each lane's phi_gen and its first two phase derivatives equal the Fourier series at the leg's phase (to 1e-5
    of each quantity's range: the phase table's accuracy)."""
    profile = _profile(n, VirtualPatient())
    for leg in range(2):
        u = _leg_phases(n, leg)
        for j in range(2):
            exact = np.array([fourier_series(x, GAIT.pack()[j])[:3] for x in u])
            lane = P.joint_lane(leg, j)
            for m, column in enumerate((P.F, P.DF, P.D2F)):
                span = np.ptp(exact[:, m])
                assert np.max(np.abs(profile[:, column, lane] - exact[:, m])) < 1e-5 * span


def test_desired_motion_is_the_patients_eq5_gait_when_its_period_is_the_robots():
    """With the patient's period equal to the stride's, its desired angle and velocity are a phi_gen(u) + d and
    a dphi_gen/dt, from the analytic series (no re-synchronisation warp), to the table's accuracy."""
    desired = TrajectoryParams.from_degrees(a1=1.05, d1=-4.0, a2=0.95, d2=3.0)
    n = 2000  # the nominal 2-s stride at 1 kHz
    profile = _profile(n, VirtualPatient(desired=desired))
    for leg in range(2):
        t = _leg_phases(n, leg) * GAIT.stride_period_s
        q, qd = desired.angles_and_rates(GAIT, t)
        for j in range(2):
            lane = P.joint_lane(leg, j)
            np.testing.assert_allclose(profile[:, P.DES, lane], q[:, j], atol=1e-5)
            np.testing.assert_allclose(profile[:, P.DESD, lane], qd[:, j], atol=1e-4)


@pytest.mark.parametrize("n", [2000, 1999])
def test_ankle_force_is_the_stance_half_sine(n):
    """In stance F_z = (1 - unloading) m g sin(pi u / stance) and F_x = -mu F_z; both are 0 in swing."""
    profile = _profile(n, VirtualPatient())
    peak = 0.3 * 75.0 * 9.81
    for leg in range(2):
        u = _leg_phases(n, leg)
        fz = np.where(u < 0.6, peak * np.sin(np.pi * u / 0.6), 0.0)
        for j in range(2):
            lane = P.joint_lane(leg, j)
            np.testing.assert_allclose(profile[:, P.FORCE_Z, lane], fz, atol=1e-9)
            np.testing.assert_allclose(profile[:, P.FORCE_X, lane], -0.1 * fz, atol=1e-9)
