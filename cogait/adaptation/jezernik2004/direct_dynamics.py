"""Direct-dynamics-based adaptation, Jezernik 2004 section II-E, eqs. (11)-(14).

The active torque is read as a wish for another acceleration (eq. 12 as printed, tau_hat the active
torque in cogait's sign, :mod:`cogait.estimation.base`):

    delta q_ddot = -M(q_r)^-1 tau_hat,    q_ddot_NEW = q_ddot_OLD + w delta q_ddot

a and c are fitted to q_ddot_NEW (eq. 13); accelerations carry no information on the offsets, so d is
fitted with the torque functional of eq. (6) as in the inverse law. Only M is needed for a and c.
Z1, Z2 (eq. 10) rate the d fit, Z3, Z4 (eq. 14) the acceleration fit.

``acceleration_model = "closed_loop"`` (cogait's option) reads eq. (11) for the orthosis as it runs: the
drive torque tau_BS answers the patient through the position loop, so the motion the estimated
torque would cause is the periodic solution of (K_c + D_c s + M s^2) delta q = tau_hat per joint
(K_c, D_c the loop's joint stiffness and damping, M the stride-mean diagonal inertia), and
delta q_ddot = s^2 delta q.

Both readings move an amplitude toward the patient: a spring-like patient's torque is in phase with
the angle error, while an amplitude change's acceleration is in anti-phase with its angle change
(-omega^2 delta q), which is eq. (12)'s minus (and, below the loop's resonance, the sign of
s^2 (K_c + D_c s + M s^2)^-1). ``"open_loop_eq11"`` keeps the other sign, eq. (11)'s last term
+M^-1 tau_hat: it moves the amplitudes away from the patient and diverges in the open-loop protocol and with
joint springs (README, "Why the seed's forms fall short"); it is there to rerun that experiment, not to adapt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np

from cogait.adaptation.base import StrideData
from cogait.adaptation.jezernik2004.coupling import NominalGaitTables, couple_packed
from cogait.adaptation.jezernik2004.fit import fit, z_factor
from cogait.adaptation.jezernik2004.periodic import dft_matrices, harmonic_response, periodic_response
from cogait.adaptation.jezernik2004.reference_torque import model_torque, reference_profile
from cogait.adaptation.jezernik2004.residuals import DIRECT
from cogait.adaptation.jezernik2004.settings import DYNAMIC, EXTENT_W, OFFSET_EXTENT_W, AdaptationSettings
from cogait.adaptation.jezernik2004.signs import ACCELERATION_SIGN, EQ11_ACCELERATION_SIGN, TORQUE_TARGET_SIGN
from cogait.errors import ConfigError
from cogait.gait.nominal import NominalGait
from cogait.models.two_link import mass_matrix_entries

HARMONICS = 4
#: the open-loop models' sign of M^-1 tau_hat in delta q_ddot: eq. (12) as printed, or eq. (11)'s last term
OPEN_LOOP_SIGN = {"open_loop": ACCELERATION_SIGN, "open_loop_eq11": EQ11_ACCELERATION_SIGN}
_NO_MATRIX = np.empty((0, 0))  # the open-loop model needs no Fourier matrices


def closed_loop_acceleration(tau_hat: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
                             inertia: np.ndarray, duration_s: float) -> np.ndarray:
    """s^2 (K + D s + M s^2)^-1 tau_hat, periodic over one stride, per joint (m, 2) [rad/s^2], from the
    first HARMONICS harmonics of tau_hat."""
    return periodic_response(tau_hat, duration_s, stiffness, damping, inertia, derivative=2, harmonics=HARMONICS)


@numba.njit(cache=True, nogil=True)
def reference_accelerations_kernel(times, p, table, period):
    """(q, q_ddot) profiles (m, 2) of the reference with parameters p, from the phase ``table``."""
    m = times.shape[0]
    q = np.empty((m, 2))
    qdd = np.empty((m, 2))
    reference_profile(times, p, table, period, q, np.empty((m, 2, 6)), qdd, np.empty((m, 2, 6)))
    return q, qdd


@numba.njit(cache=True, nogil=True)
def inertia_solve(q, tau, model):
    """M(q_k)^-1 tau_k for every sample k (m, 2)."""
    out = np.empty((q.shape[0], 2))
    for k in range(q.shape[0]):
        m11, m12, m22 = mass_matrix_entries(q[k, 1], model)
        inv_det = 1.0 / (m11 * m22 - m12 * m12)
        out[k, 0] = (m22 * tau[k, 0] - m12 * tau[k, 1]) * inv_det
        out[k, 1] = (m11 * tau[k, 1] - m12 * tau[k, 0]) * inv_det
    return out


# the law's residual kind as a typed integer, not a literal: one compiled optimiser serves all three laws
_ALGORITHM = np.int64(DIRECT)


@numba.njit(cache=True, nogil=True)
def direct_dynamics_step(times, tau_hat, params, duration, settings, lower, upper, extremes, table, period, model,
                         closed_loop, acceleration_sign, loop_stiffness, loop_damping, loop_extra_inertia, fwd_re,
                         fwd_im, back_re, back_im):
    """Eqs. (11)-(14) for one stride, packed ``settings``: (new coupled parameters (6,), (Z1, Z2, Z3, Z4)).

    ``acceleration_sign`` is the open-loop model's sign of M^-1 tau_hat (-1 eq. 12, +1 eq. 11's last term).
    ``closed_loop`` selects the closed-loop acceleration model, with the position loop's joint
    stiffness, damping and extra inertia and the first HARMONICS harmonics' Fourier matrices
    (:func:`cogait.adaptation.jezernik2004.periodic.dft_matrices`).
    """
    m = times.shape[0]
    dynamic = settings[DYNAMIC]
    q, qdd_old = reference_accelerations_kernel(times, params, table, period)
    if closed_loop:  # the stride-mean diagonal inertia with the drives' reflected rotor inertia
        inertia = loop_extra_inertia.copy()
        for k in range(m):
            m11, _, m22 = mass_matrix_entries(q[k, 1], model)
            inertia[0] += m11 / m
            inertia[1] += m22 / m
        change = np.empty((m, 2))
        harmonic_response(tau_hat, 2.0 * np.pi / duration, loop_stiffness, loop_damping, inertia, 2, fwd_re, fwd_im,
                          back_re, back_im, change)
    else:
        change = acceleration_sign * inertia_solve(q, tau_hat, model)
    delta_qdd = settings[EXTENT_W] * change  # eq. (12)
    torque_base = model_torque(times, params, table, period, model, dynamic)
    torque_target = TORQUE_TARGET_SIGN * settings[OFFSET_EXTENT_W] * tau_hat
    target = np.empty((m, 4))
    target[:, :2] = qdd_old + delta_qdd
    target[:, 2:] = torque_target
    base = np.zeros((m, 4))
    base[:, 2:] = torque_base
    scale = np.array([max(math.sqrt(np.mean(qdd_old**2)), 1e-9), max(math.sqrt(np.mean(torque_base**2)), 1e-9)])
    p, r = fit(_ALGORITHM, params, times, target, base, scale, settings, lower, upper, table, period, model)
    # what the fit's own models attribute to the new parameters, from the residual there (acceleration rows
    # q_ddot(p) - target, torque rows target - torque change, each block scaled): no model evaluated again
    qdd_change = r[:2 * m].reshape((m, 2)) * scale[0] + target[:, :2] - qdd_old
    z_acc = z_factor(delta_qdd, qdd_change)
    achieved = torque_target - r[2 * m:].reshape((m, 2)) * scale[1]
    z_tau = z_factor(torque_target, achieved)
    return couple_packed(p, settings, lower, upper, extremes), np.array([z_tau[0], z_tau[1], z_acc[0], z_acc[1]])


@dataclass(frozen=True)
class DirectDynamicsLaw(NominalGaitTables):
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
        self._check_range_of_motion()

    @cached_property
    def _loop(self) -> tuple:
        """(closed_loop, open-loop sign, stiffness, damping, extra inertia) as the stride kernel takes them."""
        model = self.settings.acceleration_model
        sign = OPEN_LOOP_SIGN.get(model, 0.0)
        zeros = np.zeros(2)
        as_array = lambda x: zeros if x is None else np.asarray(x, dtype=np.float64)  # noqa: E731
        return (model == "closed_loop", sign, as_array(self.loop_stiffness), as_array(self.loop_damping),
                as_array(self.loop_extra_inertia))

    def adapt(self, data: StrideData) -> tuple[np.ndarray, dict]:
        """(new coupled parameters (6,), diagnostics with Z1..Z4)."""
        closed, sign, stiffness, damping, extra = self._loop
        m = data.times_s.shape[0]
        matrices = dft_matrices(m, min(HARMONICS, m // 2)) if closed else (_NO_MATRIX,) * 4
        lower, upper = self.settings.bounds.arrays()
        p, z = direct_dynamics_step(data.times_s, data.tau_hat, data.params, data.stride_duration_s,
                                    self.settings.pack(), lower, upper, self._extremes, self._table,
                                    self.gait.stride_period_s, self.model, closed, sign, stiffness, damping, extra,
                                    *matrices)
        return p, {"z1": float(z[0]), "z2": float(z[1]), "z3": float(z[2]), "z4": float(z[3])}
