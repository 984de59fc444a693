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

import numpy as np

from cogait.adaptation.base import AdaptationSettings, StrideData, couple, fit, z_factor
from cogait.adaptation.direct_dynamics import reference_accelerations
from cogait.adaptation.periodic import periodic_response
from cogait.adaptation.residuals import IMPEDANCE
from cogait.gait.nominal import NominalGait


def impedance_deviation(tau_hat: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                        duration_s: float) -> np.ndarray:
    """Periodic solution of K e + D e_dot = tau_hat over one stride, per joint (m, 2) [rad]."""
    return periodic_response(tau_hat, duration_s, stiffness, damping)


@dataclass(frozen=True)
class ImpedanceLaw:
    """Eqs. (18)-(20) for the impedance K [N m/rad], D [N m s/rad] per joint (hip, knee)."""

    stiffness: np.ndarray
    damping: np.ndarray
    model: np.ndarray
    gait: NominalGait = field(default_factory=NominalGait)
    settings: AdaptationSettings = field(default_factory=AdaptationSettings)

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]:
        """(new coupled parameters (6,), diagnostics with Z1, Z2)."""
        q_old, _ = reference_accelerations(data.times_s, data.params, self.gait)
        delta_e = impedance_deviation(data.tau_hat, self.stiffness, self.damping, data.stride_duration_s)
        change = self.settings.extent_w * delta_e
        p = fit(IMPEDANCE, data, q_old + change, q_old, np.ones(2), self.settings, self.gait, self.model)
        q_new, _ = reference_accelerations(data.times_s, p, self.gait)
        z = z_factor(change, q_new - q_old)
        return couple(p, self.settings), {"z1": float(z[0]), "z2": float(z[1])}
