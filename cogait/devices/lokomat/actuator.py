"""The Lokomat's actuator model on the controller's side: a joint-torque command as a motor current.

The drive of eq. (1b) turns a current i into the joint torque K_T(q) k_m i (before friction), and the
rotor, on the motor side of the force sensor, takes J_m (K_T q_ddot + K_T' q_dot^2) of the motor's
torque for its own acceleration (:mod:`cogait.models.drive`). A controller that wants a leg-side torque
therefore commands

    i = tau / (K_T(q) k_m) + J_m (K_T(q) q_ddot + K_T'(q) q_dot^2) / k_m

at the measured angle, with the reference's acceleration and the measured velocity; the force loop
corrects what this static map misses (friction, K_T error).
"""

from __future__ import annotations

import numba

from cogait.models.drive import DRIVE, transmission_gain_and_slope

_KM = DRIVE.ix.torque_constant
_ROTOR = DRIVE.ix.rotor_inertia


@numba.njit(cache=True, nogil=True, inline="always")
def torque_to_current(tau_command, q, qd, qdd, drive):
    """The motor current [A] that makes ``tau_command`` [N m] at the joint and accelerates the rotor along
    ``qdd`` [rad/s^2], at joint angle ``q`` [rad] and velocity ``qd`` [rad/s] (a packed drive)."""
    k_t, slope = transmission_gain_and_slope(q, drive)
    rotor_current = drive[_ROTOR] * (k_t * qdd + slope * qd * qd) / drive[_KM]
    return tau_command / (k_t * drive[_KM]) + rotor_current
