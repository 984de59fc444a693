"""Impedance-control-based adaptation, Jezernik 2004 section II-F, eqs. (17)-(20).

Under the impedance of eq. (17) an active torque moves the leg off the reference by

    delta e = tau_hat / [K + D s]                                                   (18)

(the seed computes delta e from the force change; in cogait's sign convention tau_hat = -delta F).
The stride is periodic, so (18) is solved per harmonic: delta e_k = tau_hat_k / (K + i omega_k D).
The new reference q_REF,NEW = q_REF,OLD + w delta e (eq. 19, the seed's minus sign absorbed by the
sign of tau_hat) is then fitted with eq. (5) (eq. 20). Z1, Z2 are the eq.-(14) analogue on angles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np

from cogait.adaptation.base import StrideData
from cogait.adaptation.jezernik2004.coupling import NominalGaitTables, couple_packed
from cogait.adaptation.jezernik2004.direct_dynamics import reference_accelerations_kernel
from cogait.adaptation.jezernik2004.fit import fit, z_factor
from cogait.adaptation.jezernik2004.periodic import dft_matrices, harmonic_response, periodic_response
from cogait.adaptation.jezernik2004.residuals import IMPEDANCE
from cogait.adaptation.jezernik2004.settings import EXTENT_W, AdaptationSettings
from cogait.gait.nominal import NominalGait


def impedance_deviation(tau_hat: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                        duration_s: float) -> np.ndarray:
    """Periodic solution of K e + D e_dot = tau_hat over one stride, per joint (m, 2) [rad]."""
    return periodic_response(tau_hat, duration_s, stiffness, damping)


# the law's residual kind as a typed integer, not a literal: one compiled optimiser serves all three laws
_ALGORITHM = np.int64(IMPEDANCE)


@numba.njit(cache=True, nogil=True)
def impedance_step(times, tau_hat, params, duration, stiffness, damping, settings, lower, upper, extremes, table,
                   period, model, fwd_re, fwd_im, back_re, back_im):
    """Eqs. (18)-(20) for one stride, packed ``settings`` and the stride's Fourier matrices
    (:func:`cogait.adaptation.jezernik2004.periodic.dft_matrices`, all harmonics): (new coupled parameters (6,),
    (Z1, Z2))."""
    m = times.shape[0]
    q_old, _ = reference_accelerations_kernel(times, params, table, period)
    delta_e = np.empty((m, 2))
    harmonic_response(tau_hat, 2.0 * np.pi / duration, stiffness, damping, np.zeros(2), 0, fwd_re, fwd_im, back_re,
                      back_im, delta_e)  # eq. (18)
    change = settings[EXTENT_W] * delta_e  # eq. (19)
    p, r = fit(_ALGORITHM, params, times, q_old + change, q_old, np.ones(2), settings, lower, upper, table, period,
               model)  # eq. (20)
    # the reference's move q(p) - q_old from the fit's residual q(p) - (q_old + change)
    return couple_packed(p, settings, lower, upper, extremes), z_factor(change, r.reshape((m, 2)) + change)


@dataclass(frozen=True)
class ImpedanceLaw(NominalGaitTables):
    """Eqs. (18)-(20) for the impedance K [N m/rad], D [N m s/rad] per joint (hip, knee)."""

    stiffness: np.ndarray
    damping: np.ndarray
    model: np.ndarray
    gait: NominalGait = field(default_factory=NominalGait)
    settings: AdaptationSettings = field(default_factory=AdaptationSettings)

    def __post_init__(self):
        self._check_range_of_motion()

    @cached_property
    def _impedance(self) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.stiffness, dtype=np.float64), np.asarray(self.damping, dtype=np.float64)

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]:
        """(new coupled parameters (6,), diagnostics with Z1, Z2)."""
        m = data.times_s.shape[0]
        lower, upper = self.settings.bounds.arrays()
        p, z = impedance_step(data.times_s, data.tau_hat, data.params, data.stride_duration_s, *self._impedance,
                              self.settings.pack(), lower, upper, self._extremes, self._table,
                              self.gait.stride_period_s, self.model,
                              *dft_matrices(m, m // 2))
        return p, {"z1": float(z[0]), "z2": float(z[1])}
