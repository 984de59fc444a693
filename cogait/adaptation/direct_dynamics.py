"""Direct-dynamics-based adaptation, Jezernik 2004 section II-E, eqs. (11)-(14).

The active torque is read as a wish for another acceleration (eq. 11-12, cogait's sign convention):

    delta q_ddot = M(q_r)^-1 tau_hat,    q_ddot_NEW = q_ddot_OLD + w delta q_ddot

a and c are fitted to q_ddot_NEW (eq. 13); accelerations carry no information on the offsets, so d is
fitted with the torque functional of eq. (6) as in the inverse law. Only M is needed for a and c.
Z1, Z2 (eq. 10) rate the d fit, Z3, Z4 (eq. 14) the acceleration fit.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cogait.adaptation.base import AdaptationSettings, StrideData, couple, fit, z_factor
from cogait.adaptation.inverse_dynamics import model_torque
from cogait.adaptation.residuals import DIRECT
from cogait.gait.nominal import NominalGait
from cogait.models.reference_torque import reference_profile
from cogait.models.two_link import mass_matrix_batch


def reference_accelerations(times, p, gait: NominalGait):
    """(q, q_ddot) profiles (m, 2) of the reference with parameters p."""
    m = times.shape[0]
    q = np.empty((m, 2))
    qdd = np.empty((m, 2))
    reference_profile(times, p, gait.pack(), gait.stride_period_s, q, np.empty((m, 2, 6)), qdd,
                      np.empty((m, 2, 6)))
    return q, qdd


def inertia_solve(q: np.ndarray, tau: np.ndarray, model: np.ndarray) -> np.ndarray:
    """M(q_k)^-1 tau_k for every sample k (m, 2)."""
    m11, m12, m22 = mass_matrix_batch(q[:, 1], model)
    det = m11 * m22 - m12 * m12
    return np.column_stack([(m22 * tau[:, 0] - m12 * tau[:, 1]) / det,
                            (m11 * tau[:, 1] - m12 * tau[:, 0]) / det])


@dataclass(frozen=True)
class DirectDynamicsLaw:
    """Eqs. (11)-(14) with the PAT+ORT ``model`` (packed two-link parameters)."""

    model: np.ndarray
    gait: NominalGait = field(default_factory=NominalGait)
    settings: AdaptationSettings = field(default_factory=AdaptationSettings)

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]:
        """(new coupled parameters (6,), diagnostics with Z1..Z4)."""
        w = self.settings.extent_w
        q, qdd_old = reference_accelerations(data.times_s, data.params, self.gait)
        delta_qdd = w * inertia_solve(q, data.tau_hat, self.model)  # eq. (12)
        torque_base = model_torque(data.times_s, data.params, self.gait, self.model)
        torque_target = w * data.tau_hat
        target = np.hstack([qdd_old + delta_qdd, torque_target])
        base = np.hstack([np.zeros_like(qdd_old), torque_base])
        scale = np.array([max(np.sqrt(np.mean(qdd_old**2)), 1e-9),
                          max(np.sqrt(np.mean(torque_base**2)), 1e-9)])
        p = fit(DIRECT, data, target, base, scale, self.settings, self.gait, self.model)
        _, qdd_new = reference_accelerations(data.times_s, p, self.gait)
        z_acc = z_factor(delta_qdd, qdd_new - qdd_old)
        z_tau = z_factor(torque_target, model_torque(data.times_s, p, self.gait, self.model) - torque_base)
        diagnostics = {"z1": float(z_tau[0]), "z2": float(z_tau[1]), "z3": float(z_acc[0]),
                       "z4": float(z_acc[1])}
        return couple(p, self.settings), diagnostics
