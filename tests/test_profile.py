"""The per-stride profile the 1-kHz kernel reads (cogait.devices.lokomat.profile)."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.devices.lokomat import profile as P
from cogait.gait.nominal import NominalGait, fourier_series
from cogait.gait.parameterisation import TrajectoryParams
from cogait.gait.phase_table import phase_table_of
from cogait.patient.treadmill import TreadmillContact, ground_force
from cogait.patient.virtual_patient import PREFERRED_STRIDE, VirtualPatient, desired_motion

GAIT = NominalGait(2.0)
DT = 0.001
PATIENT = VirtualPatient(desired=TrajectoryParams.from_degrees(a1=1.05, c1=1.03, d1=-4.0, a2=0.95, c2=0.98, d2=3.0))


def _profile(n: int, n_bins: int = 50) -> np.ndarray:
    treadmill = TreadmillContact(enabled=True).pack(75.0, 9.81)
    profiles = P.StrideProfiles(DT, phase_table_of(GAIT), PATIENT.pack(GAIT.stride_period_s), treadmill, n_bins)
    return profiles(n), treadmill


@pytest.mark.parametrize("n", [2000, 1999, 2037])
def test_profile_rows_are_the_leg_phase_quantities(n):
    """Row k, leg l lanes: phi_gen (to the table's 1e-5), desired motion, ankle force and bin at u = k/n + l/2."""
    profile, treadmill = _profile(n)
    table = phase_table_of(GAIT)
    patient = PATIENT.pack(GAIT.stride_period_s)
    rate, ratio = 1.0 / (n * DT), n * DT / patient[PREFERRED_STRIDE]
    span = np.ptp(table, axis=0)
    for leg in range(2):
        for k in range(0, n, 97):
            u = (k / n + 0.5 * leg) % 1.0
            hip, knee = P.joint_lane(leg, 0), P.joint_lane(leg, 1)
            row = profile[k]
            for j, lane in enumerate((hip, knee)):
                exact = fourier_series(u, GAIT.pack()[j])[:3]
                for m in range(3):
                    assert abs(row[P.F + m, lane] - exact[m]) < 1e-5 * span[3 * j + m]
            np.testing.assert_allclose([row[P.DES, hip], row[P.DES, knee], row[P.DESD, hip], row[P.DESD, knee]],
                                       desired_motion(u, rate, ratio, table, patient), rtol=1e-9, atol=1e-9)
            for lane in (hip, knee):
                np.testing.assert_allclose(row[[P.FORCE_X, P.FORCE_Z], lane], ground_force(u, treadmill), rtol=1e-9,
                                           atol=1e-6)
                assert row[P.BIN, lane] == np.floor(round(u * 50, 9))


def test_phase_bins_are_even_when_they_divide_the_stride():
    """With n a multiple of n_bins every bin holds exactly n / n_bins samples, in each leg."""
    profile, _ = _profile(2000, 50)
    for leg in range(2):
        np.testing.assert_array_equal(np.bincount(profile[:, P.BIN, leg].astype(int), minlength=50), 40)
