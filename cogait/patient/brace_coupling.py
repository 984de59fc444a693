"""A patient coupled to the orthosis at its braces: the seed's "virtual spring-like coupling between the
desired and the actual position of the Lokomat braces" (Jezernik 2004, section II-G).

Each brace (cuff) is a point on its segment: the thigh cuff ``r_t`` from the hip along the thigh, the shank
cuff ``r_s`` from the knee along the shank. A spring K_b [N/m] and a damper D_b [N s/m] pull each cuff from
where it is toward where the patient's desired motion would put it, and act on the leg as a force at the cuff:

    F_b = K_b (x_b(q_des) - x_b(q)) + D_b (J_b(q_des) q_des_dot - J_b(q) q_dot)
    tau_PAT,ACT = J_t(q)^T F_t + J_s(q)^T F_s

x_b the cuff's position in the hip frame (x forward, z up; :mod:`cogait.models.two_link`'s angles), J_b its
Jacobian. The thigh cuff's spring loads the hip only; the shank cuff's loads both joints, and through a lever
of the whole thigh plus r_s at the hip against r_s at the knee, so per N/m it stiffens the hip several times
more than the knee. The springs' part is conservative: tau = -dV/dq, V = sum_b K_b |x_b(q) - x_b(q_des)|^2 / 2.
"""

from __future__ import annotations

import math

import numba


@numba.njit(cache=True, nogil=True, inline="always")
def cuff_kinematics(q1, q2, thigh_length, thigh_cuff, shank_cuff):
    """The cuffs' positions and Jacobians for hip and knee flexion q1, q2 [rad], the thigh's length [m] and the cuffs'
    distances [m] from the hip (thigh cuff) and the knee (shank cuff): (thigh x, z, dx/dq1, dz/dq1; shank x, z,
    dx/dq1, dx/dq2, dz/dq1, dz/dq2) [m, m/rad]. The thigh cuff does not move with the knee."""
    s1, c1 = math.sin(q1), math.cos(q1)
    s12, c12 = math.sin(q1 - q2), math.cos(q1 - q2)
    return (thigh_cuff * s1, -thigh_cuff * c1, thigh_cuff * c1, thigh_cuff * s1,
            thigh_length * s1 + shank_cuff * s12, -thigh_length * c1 - shank_cuff * c12,
            thigh_length * c1 + shank_cuff * c12, -shank_cuff * c12,
            thigh_length * s1 + shank_cuff * s12, -shank_cuff * s12)


@numba.njit(cache=True, nogil=True, inline="always")
def brace_torque(des1, des2, desd1, desd2, q1, q2, qd1, qd2, thigh_length, thigh_cuff, shank_cuff, thigh_stiffness,
                 shank_stiffness, thigh_damping, shank_damping):
    """The active torques (hip, knee) [N m] of the two braces' spring-dampers between the desired motion (des, desd)
    and the actual one (q, qd) [rad, rad/s]; lengths [m], stiffnesses [N/m], dampings [N s/m]."""
    tx, tz, tx1, tz1, sx, sz, sx1, sx2, sz1, sz2 = cuff_kinematics(q1, q2, thigh_length, thigh_cuff, shank_cuff)
    dtx, dtz, dtx1, dtz1, dsx, dsz, dsx1, dsx2, dsz1, dsz2 = cuff_kinematics(des1, des2, thigh_length, thigh_cuff,
                                                                             shank_cuff)
    thigh_fx = thigh_stiffness * (dtx - tx) + thigh_damping * (dtx1 * desd1 - tx1 * qd1)
    thigh_fz = thigh_stiffness * (dtz - tz) + thigh_damping * (dtz1 * desd1 - tz1 * qd1)
    shank_fx = shank_stiffness * (dsx - sx) + shank_damping * (dsx1 * desd1 + dsx2 * desd2 - sx1 * qd1 - sx2 * qd2)
    shank_fz = shank_stiffness * (dsz - sz) + shank_damping * (dsz1 * desd1 + dsz2 * desd2 - sz1 * qd1 - sz2 * qd2)
    hip = tx1 * thigh_fx + tz1 * thigh_fz + sx1 * shank_fx + sz1 * shank_fz
    knee = sx2 * shank_fx + sz2 * shank_fz
    return hip, knee
