"""The Lokomat's controller, one leg per call: what it measures, its model, and its command.

It sees the potentiometer angles, the force sensors' last torques and its own model: the PAT+ORT legs
(section II-B), the drives (K_T, k_m, J_m) and the treadmill load the harness is set to. Per joint:

- the velocity: the measured angle's finite difference, low-passed (:mod:`cogait.control.velocity_filter`);
- PD position control (eq. 2, :mod:`cogait.control.joint_pd`): the gains give the motor current; or
- impedance control (eq. 17, :mod:`cogait.control.joint_impedance`) with the model feedforward (the model's
  inverse dynamics along the reference, less the J^T F of the expected treadmill load, which the drives
  carry too by eq. 4), and the actuator map from torque to current (:mod:`actuator`).
"""

from __future__ import annotations

import numba

from cogait.control.joint_impedance import impedance_torque
from cogait.control.joint_pd import pd_command
from cogait.control.velocity_filter import filtered_velocity
from cogait.devices.lokomat.actuator import torque_to_current
from cogait.devices.lokomat.channels import CONTROLLER, CONTROLLER_STATE
from cogait.models.two_link import ankle_jacobian, inverse_dynamics
from cogait.patient.stance_load import ground_force

_C = CONTROLLER.ix
_S = CONTROLLER_STATE.ix


@numba.njit(cache=True, nogil=True, inline="always")
def _joint_velocity(state, leg, joint, q_measured, gains, dt):
    """The filtered velocity of one joint [rad/s]; the controller's state moves on to this sample."""
    v = filtered_velocity(q_measured, state[leg, joint, _S.previous_angle], state[leg, joint, _S.velocity],
                          gains[_C.velocity_alpha], dt)
    state[leg, joint, _S.previous_angle] = q_measured
    state[leg, joint, _S.velocity] = v
    return v


@numba.njit(cache=True, nogil=True, inline="always")
def leg_currents(impedance, gains, model_leg, drives, treadmill, u, q1, q2, tau1, tau2, ref1, ref2, state, leg, dt):
    """The motor currents [A] of one leg's hip (1) and knee (2).

    ``gains`` (2 joints, CONTROLLER); ``model_leg``, ``drives`` (2 joints, DRIVE) and ``treadmill`` the
    controller's model; ``u`` the leg's phase; ``q`` the measured angles [rad], ``tau`` the last measured
    torques [N m]; ``ref`` the reference (q, q_dot, q_ddot) per joint; ``state`` (legs, joints,
    CONTROLLER_STATE) is read and updated for ``leg``.
    """
    g1, g2 = gains[0], gains[1]
    q_r1, qd_r1, qdd_r1 = ref1
    q_r2, qd_r2, qdd_r2 = ref2
    v1 = _joint_velocity(state, leg, 0, q1, g1, dt)
    v2 = _joint_velocity(state, leg, 1, q2, g2, dt)
    if not impedance:
        return (pd_command(q_r1, qd_r1, q1, v1, g1[_C.kp], g1[_C.kd]),
                pd_command(q_r2, qd_r2, q2, v2, g2[_C.kp], g2[_C.kd]))
    on = g1[_C.feedforward]
    qdd1 = on * qdd_r1
    qdd2 = on * qdd_r2
    ff1, ff2 = inverse_dynamics(q_r1, q_r2, qd_r1, qd_r2, qdd1, qdd2, model_leg)
    fx, fz = ground_force(u, treadmill)
    jx1, jx2, jz1, jz2 = ankle_jacobian(q_r1, q_r2, model_leg)
    ff1 = on * (ff1 - (jx1 * fx + jz1 * fz))
    ff2 = on * (ff2 - (jx2 * fx + jz2 * fz))
    tau_cmd1, i1 = impedance_torque(ff1, q_r1, qd_r1, q1, v1, tau1, state[leg, 0, _S.force_integral],
                                    g1[_C.stiffness], g1[_C.damping], g1[_C.force_kp], g1[_C.force_ki], dt)
    tau_cmd2, i2 = impedance_torque(ff2, q_r2, qd_r2, q2, v2, tau2, state[leg, 1, _S.force_integral],
                                    g2[_C.stiffness], g2[_C.damping], g2[_C.force_kp], g2[_C.force_ki], dt)
    state[leg, 0, _S.force_integral] = i1
    state[leg, 1, _S.force_integral] = i2
    return torque_to_current(tau_cmd1, q1, v1, qdd1, drives[0]), torque_to_current(tau_cmd2, q2, v2, qdd2, drives[1])
