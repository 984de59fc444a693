"""Joint impedance control with an inner force loop, Jezernik 2004, section II-F and Fig. 4: an outer
impedance makes a reference joint torque and an inner PI loop makes the measured torque follow it,

    tau ~ tau_REF = tau_ff + [K + D s] (q_REF - q)                               (17)

The seed writes (17) in drive forces; cogait writes it in joint torques (force times the linkage's
known lever arm), which keeps the impedance in N m/rad whatever the linkage angle. ``tau_ff`` is an
optional model-based feedforward (the device's model of what the joint must carry along q_REF), so that
with a passive patient the leg follows q_REF and the deviation that remains is the patient's:
q - q_REF ~ tau_PAT,ACT / [K + D s]. Without it the leg sags by G / K, as a pure impedance would.

The step returns a torque command; turning it into a drive command (current, rotor inertia) is the
device's actuator model.
"""

from __future__ import annotations

import numba


@numba.njit(cache=True, nogil=True, inline="always")
def impedance_torque(tau_ff, q_ref, qd_ref, q, qd, tau_meas, integral, stiffness, damping, force_kp, force_ki, dt):
    """One step of the cascade: (torque command [N m], new force-error integral [N m s]).

    The force loop acts on ``tau_meas``, the last measured joint torque [N m]; with the drive answering
    within the sample its error obeys z^2 + (kp - 1 + ki dt) z - kp = 0, so kp must stay below 1.
    """
    tau_ref = tau_ff + stiffness * (q_ref - q) + damping * (qd_ref - qd)  # [N m], eq. (17)
    error = tau_ref - tau_meas
    integral = integral + error * dt
    return tau_ref + force_kp * error + force_ki * integral, integral
