"""The Lokomat's plant, one leg per call: orthosis + patient leg + drives, integrated one step.

Jezernik 2004, eq. (1a) with the drive torque of eq. (1b):

    (M(q) + diag(J_m K_T^2)) q_ddot + C(q, q_dot) q_dot + G(q)
        = K_T (k_m i - tau_FRICT,BS+DC) - J_m K_T K_T' q_dot^2 - tau_FRICT,JOINTS + tau_PAT,ACT + J^T F

with the true orthosis + patient segments (:mod:`cogait.models.two_link`), the ball-screw drives and their
reflected rotor inertia (:mod:`cogait.models.drive`), joint friction and the treadmill's ankle force F
(zero in swing). Semi-implicit Euler: q_dot += h q_ddot, then q += h q_dot. Besides the new state the step
gives what the force sensors see, the drive torque net of the rotor's inertia torque (eq. 4's tau_BS), and
each sensor's lever arm.
"""

from __future__ import annotations

import numba

from cogait.models.drive import DRIVE, drive_torque, joint_friction_torque, transmission_gain_and_slope
from cogait.models.two_link import ankle_jacobian, coriolis_vector, gravity_vector, mass_matrix_entries

_ROTOR = DRIVE.ix.rotor_inertia
_FORCE_ARM = DRIVE.ix.force_arm


@numba.njit(cache=True, nogil=True, inline="always")
def _drive(current, q, qd, drive):
    """(leg-side drive torque before the rotor's inertia torque [N m], J_m K_T^2 [kg m^2], the force sensor's
    lever arm [m])."""
    k_t, slope = transmission_gain_and_slope(q, drive)
    rotor = drive[_ROTOR]
    motor = drive_torque(current, k_t, qd, drive) - rotor * k_t * slope * qd * qd
    return motor, rotor * k_t * k_t, k_t * drive[_FORCE_ARM]


@numba.njit(cache=True, nogil=True, inline="always")
def leg_step(h, q1, q2, qd1, qd2, current1, current2, active1, active2, force_x, force_z, leg, drive1, drive2,
             friction1, friction2):
    """One step of ``h`` [s] of one leg (1 hip, 2 knee) driven by motor currents [A] under the patient's active
    torques [N m] and the treadmill's ankle force [N]: (q1, q2, qd1, qd2 after the step, the force sensors'
    drive torques tau_BS1, tau_BS2 [N m] and lever arms [m] during it)."""
    motor1, reflected1, arm1 = _drive(current1, q1, qd1, drive1)
    motor2, reflected2, arm2 = _drive(current2, q2, qd2, drive2)
    jx1, jx2, jz1, jz2 = ankle_jacobian(q1, q2, leg)
    m11, m12, m22 = mass_matrix_entries(q2, leg)
    m11 = m11 + reflected1
    m22 = m22 + reflected2
    c1, c2 = coriolis_vector(q2, qd1, qd2, leg)
    g1, g2 = gravity_vector(q1, q2, leg)
    r1 = motor1 + active1 - joint_friction_torque(qd1, friction1) + jx1 * force_x + jz1 * force_z - c1 - g1  # [N m]
    r2 = motor2 + active2 - joint_friction_torque(qd2, friction2) + jx2 * force_x + jz2 * force_z - c2 - g2
    det = m11 * m22 - m12 * m12
    qdd1 = (m22 * r1 - m12 * r2) / det  # [rad/s^2]
    qdd2 = (m11 * r2 - m12 * r1) / det
    qd1 = qd1 + h * qdd1
    qd2 = qd2 + h * qdd2
    return (q1 + h * qd1, q2 + h * qd2, qd1, qd2, motor1 - reflected1 * qdd1, motor2 - reflected2 * qdd2, arm1,
            arm2)
