"""Inverse-dynamics-based adaptation, Jezernik 2004 section II-D, eqs. (6)-(10).

The change of reference delta q_r is sought whose model torque change (eq. 7, PAT+ORT model)

    delta tau(delta q_r) = tau(q_r + delta q_r) - tau(q_r)

matches w times the estimated active torque (eq. 6; with cogait's sign convention the seed's
"-tau_PAT,ACT" is our +tau_hat, see estimation.active_torque): a patient who pushes toward flexion
gets a reference that needs more flexing torque, i.e. more flexion. Z1, Z2 of eq. (10) rate the fit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cogait.adaptation.base import AdaptationSettings, StrideData, couple, fit, z_factor
from cogait.adaptation.residuals import INVERSE
from cogait.gait.nominal import NominalGait
from cogait.models.reference_torque import torque_profile


def model_torque(times: np.ndarray, p: np.ndarray, gait: NominalGait, model: np.ndarray,
                 dynamic: float = 1.0) -> np.ndarray:
    """tau(p) (m, 2) [N m] of the PAT+ORT model along the reference of parameters p (eq. 3)."""
    m = times.shape[0]
    tau = np.empty((m, 2))
    torque_profile(times, p, gait.pack(), gait.stride_period_s, model, dynamic, tau, np.empty((m, 2, 6)))
    return tau


@dataclass(frozen=True)
class InverseDynamicsLaw:
    """Eqs. (6)-(10) with the PAT+ORT ``model`` (packed two-link parameters)."""

    model: np.ndarray
    gait: NominalGait = field(default_factory=NominalGait)
    settings: AdaptationSettings = field(default_factory=AdaptationSettings)

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]:
        """(new coupled parameters (6,), diagnostics with Z1, Z2)."""
        dynamic = self.settings.dynamic
        base = model_torque(data.times_s, data.params, self.gait, self.model, dynamic)
        target = self.settings.extent_w * data.tau_hat
        p = fit(INVERSE, data, target, base, np.ones(2), self.settings, self.gait, self.model)
        achieved = model_torque(data.times_s, p, self.gait, self.model, dynamic) - base
        z = z_factor(target, achieved)
        return couple(p, self.settings), {"z1": float(z[0]), "z2": float(z[1])}
