"""Direct-dynamics-based adaptation, Jezernik 2004 section II-E, eqs. (11)-(14).

The active torque is read as a wish for another acceleration (eq. 11-12, cogait's sign convention):

    delta q_ddot = M(q_r)^-1 tau_hat,    q_ddot_NEW = q_ddot_OLD + w delta q_ddot

a and c are fitted to q_ddot_NEW (eq. 13); accelerations carry no information on the offsets, so d is
fitted with the torque functional of eq. (6) as in the inverse law. Only M is needed for a and c.
Z1, Z2 (eq. 10) rate the d fit, Z3, Z4 (eq. 14) the acceleration fit.

``acceleration_model = "closed_loop"`` (cogait's option) reads eq. (11) for the orthosis as it runs: the
drive torque tau_BS answers the patient through the position loop, so the motion the estimated
torque would cause is the periodic solution of (K_c + D_c s + M s^2) delta q = tau_hat per joint
(K_c, D_c the loop's joint stiffness and damping, M the stride-mean diagonal inertia), and
delta q_ddot = s^2 delta q. For a spring-like patient the open-loop reading points the amplitude the
wrong way (M^-1 tau_hat is in phase with the angle error, an amplitude change's acceleration is in
anti-phase); the closed-loop reading does not.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cogait.adaptation.base import AdaptationSettings, StrideData, couple, fit, z_factor
from cogait.adaptation.inverse_dynamics import fitted_torque_change, model_torque
from cogait.adaptation.periodic import periodic_response
from cogait.adaptation.residuals import DIRECT
from cogait.errors import ConfigError
from cogait.gait.nominal import NominalGait
from cogait.gait.phase_table import phase_table_of
from cogait.models.reference_torque import reference_profile
from cogait.models.two_link import mass_matrix_batch

HARMONICS = 4


def closed_loop_acceleration(tau_hat: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                             inertia: np.ndarray, duration_s: float) -> np.ndarray:
    """s^2 (K + D s + M s^2)^-1 tau_hat, periodic over one stride, per joint (m, 2) [rad/s^2], from the
    first HARMONICS harmonics of tau_hat."""
    return periodic_response(tau_hat, duration_s, stiffness, damping, inertia, derivative=2, harmonics=HARMONICS)


def reference_accelerations(times, p, gait: NominalGait):
    """(q, q_ddot) profiles (m, 2) of the reference with parameters p."""
    m = times.shape[0]
    q = np.empty((m, 2))
    qdd = np.empty((m, 2))
    reference_profile(times, p, phase_table_of(gait), gait.stride_period_s, q, np.empty((m, 2, 6)), qdd,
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
    """Eqs. (11)-(14) with the PAT+ORT ``model`` (packed two-link parameters).

    ``loop_stiffness`` [N m/rad], ``loop_damping`` [N m s/rad] and ``loop_extra_inertia`` (the drives'
    reflected rotor inertia, [kg m^2]) per joint describe the position loop for the closed-loop
    acceleration model.
    """

    model: np.ndarray
    gait: NominalGait = field(default_factory=NominalGait)
    settings: AdaptationSettings = field(default_factory=AdaptationSettings)
    loop_stiffness: np.ndarray | None = None
    loop_damping: np.ndarray | None = None
    loop_extra_inertia: np.ndarray | None = None

    def __post_init__(self):
        if self.settings.acceleration_model == "closed_loop" and (self.loop_stiffness is None
                                                                 or self.loop_damping is None):
            raise ConfigError("loop_stiffness", None, "the position loop's joint stiffness and damping "
                              "(needed by the closed-loop acceleration model)", "N m/rad, N m s/rad")

    def acceleration_change(self, q: np.ndarray, data: StrideData) -> np.ndarray:
        """delta q_ddot (m, 2) that the estimated active torque asks for (eq. 12, before w)."""
        if self.settings.acceleration_model == "open_loop":
            return inertia_solve(q, data.tau_hat, self.model)
        m11, _, m22 = mass_matrix_batch(q[:, 1], self.model)
        inertia = np.array([m11.mean(), m22.mean()])
        if self.loop_extra_inertia is not None:
            inertia = inertia + self.loop_extra_inertia
        return closed_loop_acceleration(data.tau_hat, self.loop_stiffness, self.loop_damping, inertia,
                                        data.stride_duration_s)

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]:
        """(new coupled parameters (6,), diagnostics with Z1..Z4)."""
        settings = self.settings
        w = settings.extent_w
        w_offset = w if settings.offset_extent_w is None else settings.offset_extent_w
        dynamic = settings.dynamic
        q, qdd_old = reference_accelerations(data.times_s, data.params, self.gait)
        delta_qdd = w * self.acceleration_change(q, data)  # eq. (12)
        torque_base = model_torque(data.times_s, data.params, self.gait, self.model, dynamic)
        torque_target = w_offset * data.tau_hat
        target = np.hstack([qdd_old + delta_qdd, torque_target])
        base = np.hstack([np.zeros_like(qdd_old), torque_base])
        scale = np.array([max(np.sqrt(np.mean(qdd_old**2)), 1e-9),
                          max(np.sqrt(np.mean(torque_base**2)), 1e-9)])
        p = fit(DIRECT, data, target, base, scale, self.settings, self.gait, self.model)
        _, qdd_new = reference_accelerations(data.times_s, p, self.gait)
        z_acc = z_factor(delta_qdd, qdd_new - qdd_old)
        offsets_only = data.params.copy()
        offsets_only[[2, 5]] = p[[2, 5]]
        achieved = fitted_torque_change(data.times_s, offsets_only, data.params, self.gait, self.model, settings,
                                        torque_base)
        z_tau = z_factor(torque_target, achieved)
        diagnostics = {"z1": float(z_tau[0]), "z2": float(z_tau[1]), "z3": float(z_acc[0]),
                       "z4": float(z_acc[1])}
        return couple(p, self.settings), diagnostics
