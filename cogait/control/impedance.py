"""Impedance control as in Jezernik 2004, section II-F and Fig. 4: an outer PD position loop makes a
reference drive torque and an inner PI loop makes the measured drive torque follow it, so that

    tau ~ tau_REF = tau_ff + [K + D s] (q_REF - q)                               (17)

The seed writes (17) in drive forces; cogait writes it in joint torques (force times the linkage's
known lever arm), which keeps the impedance in N m/rad whatever the linkage angle. ``tau_ff`` is an
optional model-based feedforward (inverse dynamics of orthosis + passive patient, eq. 3 with the
PAT+ORT model, less the torque J^T F of the treadmill load the model expects in stance) so that with
a passive patient the leg follows q_REF and the position deviation that remains is caused by the
patient: q - q_REF ~ tau_PAT,ACT / [K + D s]. Without it the leg sags by G / K, as a pure impedance
would.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import check_nonnegative, check_positive, check_range


@dataclass(frozen=True)
class ImpedanceGains:
    """Outer impedance K [N m/rad], D [N m s/rad] per joint, inner PI force loop gains.

    The force loop acts on the previous sample's measured torque. With the rotor's own acceleration fed
    forward (see :func:`impedance_current`) the leg-side torque answers the current within the sample,
    so the loop's error obeys z^2 + (kp - 1 + ki dt) z - kp = 0: kp must stay below 1. The defaults
    (kp = 0.3, ki = 20/s) put the poles at about 0.985 and -0.30.
    """

    hip_stiffness_nm_per_rad: float = 400.0
    hip_damping_nm_s_per_rad: float = 20.0
    knee_stiffness_nm_per_rad: float = 250.0
    knee_damping_nm_s_per_rad: float = 10.0
    force_kp: float = 0.3
    force_ki_per_s: float = 20.0
    model_feedforward: bool = True

    def __post_init__(self):
        check_positive("hip_stiffness_nm_per_rad", self.hip_stiffness_nm_per_rad, "N m/rad")
        check_positive("knee_stiffness_nm_per_rad", self.knee_stiffness_nm_per_rad, "N m/rad")
        check_nonnegative("hip_damping_nm_s_per_rad", self.hip_damping_nm_s_per_rad, "N m s/rad")
        check_nonnegative("knee_damping_nm_s_per_rad", self.knee_damping_nm_s_per_rad, "N m s/rad")
        check_range("force_kp", self.force_kp, 0.0, 0.9)
        check_nonnegative("force_ki_per_s", self.force_ki_per_s, "1/s")

    def stiffness(self) -> np.ndarray:
        """K per joint (hip, knee) [N m/rad]."""
        return np.array([self.hip_stiffness_nm_per_rad, self.knee_stiffness_nm_per_rad])

    def damping(self) -> np.ndarray:
        """D per joint (hip, knee) [N m s/rad]."""
        return np.array([self.hip_damping_nm_s_per_rad, self.knee_damping_nm_s_per_rad])

    def pack(self) -> np.ndarray:
        """[K_hip, K_knee, D_hip, D_knee, force_kp, force_ki, feedforward(0/1)]."""
        return np.array([self.hip_stiffness_nm_per_rad, self.knee_stiffness_nm_per_rad,
                         self.hip_damping_nm_s_per_rad, self.knee_damping_nm_s_per_rad,
                         self.force_kp, self.force_ki_per_s, float(self.model_feedforward)])


@numba.njit(cache=True, nogil=True, inline="always")
def impedance_current(tau_ff, q_ref, qd_ref, q, qd, tau_meas, integral, stiffness, damping,
                      force_kp, force_ki, amps_per_nm, rotor_current, dt):
    """One step of the cascade: returns (current [A], new force-error integral [N m s]).

    ``amps_per_nm`` is 1 / (K_T(q) k_m) [A/(N m)] of the model (:func:`cogait.models.drive.current_terms_psi`),
    which turns the torque command into a current; the PI loop corrects what that static map misses
    (friction, K_T error).
    ``rotor_current`` [A] is added outside the force loop: the current that accelerates the drive's own
    rotor along the reference, J_m (K_T q_ddot_ref + K_T' q_dot^2) / k_m, which the force sensor on the
    leg side never sees.
    """
    tau_ref = tau_ff + stiffness * (q_ref - q) + damping * (qd_ref - qd)  # [N m], eq. (17)
    error = tau_ref - tau_meas
    integral = integral + error * dt
    return (tau_ref + force_kp * error + force_ki * integral) * amps_per_nm + rotor_current, integral
