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
from cogait.gait.phase_table import phase_table_of
from cogait.models.reference_torque import joint_torque_profile, torque_profile


def model_torque(times: np.ndarray, p: np.ndarray, gait: NominalGait, model: np.ndarray,
                 dynamic: float = 1.0, hold: np.ndarray | None = None) -> np.ndarray:
    """tau(p) (m, 2) [N m] of the PAT+ORT model along the reference of parameters p (eq. 3).

    With ``hold``, each joint's torque sees only its own parameters from p (the other joint's come from
    ``hold``), as the per-joint torque model of :class:`AdaptationSettings` fits it.
    """
    m = times.shape[0]
    tau = np.empty((m, 2))
    jac = np.empty((m, 2, 6))
    if hold is None:
        torque_profile(times, p, phase_table_of(gait), gait.stride_period_s, model, dynamic, tau, jac)
    else:
        joint_torque_profile(times, p, hold, phase_table_of(gait), gait.stride_period_s, model, dynamic, tau, jac)
    return tau


def fitted_torque_change(times, p_new, p_old, gait, model, settings: AdaptationSettings,
                         old_torque: np.ndarray | None = None) -> np.ndarray:
    """The torque change the fit's own model attributes to p_old -> p_new (for the Z factors);
    ``old_torque`` is the fit's model torque at p_old when the caller has it already."""
    hold = p_old if settings.model_options[1] == 0.0 else None
    dynamic = settings.dynamic
    if old_torque is None:
        old_torque = model_torque(times, p_old, gait, model, dynamic)
    return model_torque(times, p_new, gait, model, dynamic, hold) - old_torque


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
        achieved = fitted_torque_change(data.times_s, p, data.params, self.gait, self.model, self.settings, base)
        z = z_factor(target, achieved)
        return couple(p, self.settings), {"z1": float(z[0]), "z2": float(z[1])}
