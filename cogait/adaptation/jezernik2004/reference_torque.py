"""Joint profiles of a parameterised reference and the model torque needed to follow it.

For sample times t_m [s] from heel strike and trajectory parameters p = (a1, c1, d1, a2, c2, d2)
(eq. 5, each joint with its own c during a fit) these kernels give q, q_ddot and the inverse-dynamics
torque tau(p) = M q_ddot + C + G (eq. 3 with the PAT+ORT model), with analytic Jacobians with respect
to p. They serve the torque variation of eq. (7), the acceleration fit of eq. (13), the position fit
of eq. (20) and the model-based torque baselines.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cogait.adaptation.jezernik2004.parameterisation import (
    A_INDEX,
    C_INDEX,
    D_INDEX,
    TRAJECTORY,
    reference_with_jacobian_table,
)
from cogait.models.two_link import (
    ankle_jacobian,
    inverse_dynamics_constants,
    inverse_dynamics_partials_constants,
    leg_constants,
    mass_matrix_entries_constants,
)

A1, C1, D1, A2, C2, D2 = TRAJECTORY.ix


@numba.njit(cache=True, nogil=True)
def reference_profile(times, p, table, period, q, q_jac, qdd, qdd_jac):
    """Fill q, q_ddot (m, 2) and their Jacobians (m, 2, 6) for the parameters ``p`` (6,)."""
    for k in range(times.shape[0]):
        for j in range(2):
            a = p[A_INDEX[j]]
            c = p[C_INDEX[j]]
            d = p[D_INDEX[j]]
            r = reference_with_jacobian_table(times[k], a, c, d, table, j, period)
            q[k, j] = r[0]
            qdd[k, j] = r[2]
            for m in range(6):
                q_jac[k, j, m] = 0.0
                qdd_jac[k, j, m] = 0.0
            q_jac[k, j, A_INDEX[j]] = r[3]
            q_jac[k, j, C_INDEX[j]] = r[4]
            q_jac[k, j, D_INDEX[j]] = 1.0
            qdd_jac[k, j, A_INDEX[j]] = r[7]
            qdd_jac[k, j, C_INDEX[j]] = r[8]


HELD_TERMS = 11  # held_reference's terms per sample and joint: reference_with_jacobian_table's 9, sin q, cos q


@numba.njit(cache=True, nogil=True)
def held_reference(times, hold, table, period):
    """Each joint's reference at the parameters ``hold`` with the sine and cosine of its angle, (m, 2,
    HELD_TERMS): what :func:`joint_torque_profile` reuses over a fit's evaluations instead of computing the
    held joint again each time."""
    out = np.empty((times.shape[0], 2, HELD_TERMS))
    for k in range(times.shape[0]):
        for j in range(2):
            r = reference_with_jacobian_table(times[k], hold[A_INDEX[j]], hold[C_INDEX[j]], hold[D_INDEX[j]], table, j,
                                              period)
            for i in range(9):
                out[k, j, i] = r[i]
            out[k, j, 9] = math.sin(r[0])
            out[k, j, 10] = math.cos(r[0])
    return out


@numba.njit(cache=True, nogil=True)
def joint_torque_profile(times, p, hold, held, table, period, model, dynamic, tau, tau_jac):
    """Like :func:`torque_profile`, but each joint's torque sees only its own parameters change.

    Joint i's torque is evaluated with joint i's reference from ``p`` and the other joint's from
    ``hold``; its Jacobian has joint i's three columns only. A fit on it cannot move one joint to make
    up for a torque the other joint's bound leaves unmet. ``held`` is :func:`held_reference` at ``hold``.
    A joint whose amplitude and period factor in ``p`` equal ``hold``'s is the held reference shifted by
    the offsets' difference (its sine and cosine rotated by it), as the direct law's offset fit has it.
    """
    tau_jac[:, :, :] = 0.0
    shift_hip = p[A1] == hold[A1] and p[C1] == hold[C1]
    shift_knee = p[A2] == hold[A2] and p[C2] == hold[C2]
    d_hip = p[D1] - hold[D1]
    d_knee = p[D2] - hold[D2]
    sd_hip, cd_hip = math.sin(d_hip), math.cos(d_hip)
    sd_knee, cd_knee = math.sin(d_knee), math.cos(d_knee)
    for k in range(times.shape[0]):
        h1, hs1, hc1 = _held(held, k, 0)
        h2, hs2, hc2 = _held(held, k, 1)
        if shift_hip:
            r1, s1, c1 = _shifted(h1, hs1, hc1, d_hip, sd_hip, cd_hip)
        else:
            r1 = reference_with_jacobian_table(times[k], p[A1], p[C1], p[D1], table, 0, period)
            s1, c1 = math.sin(r1[0]), math.cos(r1[0])
        if shift_knee:
            r2, s2, c2 = _shifted(h2, hs2, hc2, d_knee, sd_knee, cd_knee)
        else:
            r2 = reference_with_jacobian_table(times[k], p[A2], p[C2], p[D2], table, 1, period)
            s2, c2 = math.sin(r2[0]), math.cos(r2[0])
        # only the hip's row with the knee held and the knee's row with the hip held are kept: the
        # compiler drops the rest of each inlined evaluation
        t_hip, _, hip_row, _ = _sample_torque_trig(r1, h2, s1, c1, hs2, hc2, model, dynamic)
        _, t_knee, _, knee_row = _sample_torque_trig(h1, r2, hs1, hc1, s2, c2, model, dynamic)
        tau[k, 0] = t_hip
        tau[k, 1] = t_knee
        for c in range(3):
            tau_jac[k, 0, c] = hip_row[c]
            tau_jac[k, 1, 3 + c] = knee_row[3 + c]


@numba.njit(cache=True, nogil=True, inline="always")
def _held(held, k, j):
    """Joint j's held reference terms at sample k, and the sine and cosine of its angle."""
    return ((held[k, j, 0], held[k, j, 1], held[k, j, 2], held[k, j, 3], held[k, j, 4], held[k, j, 5], held[k, j, 6],
             held[k, j, 7], held[k, j, 8]), held[k, j, 9], held[k, j, 10])


@numba.njit(cache=True, nogil=True, inline="always")
def _shifted(r, s, c, delta, sin_delta, cos_delta):
    """Reference terms r moved by an offset delta [rad] (only the angle changes), with the angle's sine and
    cosine rotated from s, c."""
    return ((r[0] + delta, r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]), s * cos_delta + c * sin_delta,
            c * cos_delta - s * sin_delta)


@numba.njit(cache=True, nogil=True)
def torque_profile(times, p, table, period, model, dynamic, tau, tau_jac):
    """Fill the model torque tau(p) (m, 2) [N m] along the reference and d tau / d p (m, 2, 6).

    ``dynamic`` 1.0 keeps the whole of eq. (3); 0.0 keeps its quasi-static part G(q) only (velocities
    and accelerations of the reference are set to zero).
    """
    for k in range(times.shape[0]):
        r1 = reference_with_jacobian_table(times[k], p[A1], p[C1], p[D1], table, 0, period)
        r2 = reference_with_jacobian_table(times[k], p[A2], p[C2], p[D2], table, 1, period)
        t1, t2, row1, row2 = _sample_torque(r1, r2, model, dynamic)
        tau[k, 0] = t1
        tau[k, 1] = t2
        for c in range(6):
            tau_jac[k, 0, c] = row1[c]
            tau_jac[k, 1, c] = row2[c]


@numba.njit(cache=True, nogil=True)
def model_torque(times, p, table, period, model, dynamic):
    """The model torque tau(p) (m, 2) [N m] along the reference, as :func:`torque_profile` gives it, without
    the Jacobian (the torque baselines of the laws and estimators need none)."""
    tau = np.empty((times.shape[0], 2))
    for k in range(times.shape[0]):
        # the inlined references' Jacobian terms are unused here, so the compiler drops them
        r1 = reference_with_jacobian_table(times[k], p[A1], p[C1], p[D1], table, 0, period)
        r2 = reference_with_jacobian_table(times[k], p[A2], p[C2], p[D2], table, 1, period)
        s1, c1, s2, c2 = math.sin(r1[0]), math.cos(r1[0]), math.sin(r2[0]), math.cos(r2[0])
        tau[k, 0], tau[k, 1] = inverse_dynamics_constants(s1, c2, s2, s1 * c2 - c1 * s2, dynamic * r1[1],
                                                          dynamic * r2[1], dynamic * r1[2], dynamic * r2[2],
                                                          leg_constants(model))
    return tau


@numba.njit(cache=True, nogil=True, inline="always")
def _sample_torque(r1, r2, model, dynamic):
    """(tau1, tau2, d tau1 / d p, d tau2 / d p) at one sample from the hip and knee reference terms r1, r2
    of :func:`reference_with_jacobian_table` (each Jacobian row a 6-tuple)."""
    return _sample_torque_trig(r1, r2, math.sin(r1[0]), math.cos(r1[0]), math.sin(r2[0]), math.cos(r2[0]), model,
                               dynamic)


@numba.njit(cache=True, nogil=True, inline="always")
def _sample_torque_trig(r1, r2, s1, c1, s2, c2, model, dynamic):
    """:func:`_sample_torque` with the sines and cosines of the two angles given."""
    qd1, qdd1 = dynamic * r1[1], dynamic * r1[2]
    qd2, qdd2 = dynamic * r2[1], dynamic * r2[2]
    # two sine-cosine pairs serve the dynamics, its partials and the inertia (angle addition for q1 - q2)
    s12 = s1 * c2 - c1 * s2
    c12 = c1 * c2 + s1 * s2
    lc = leg_constants(model)
    t1, t2 = inverse_dynamics_constants(s1, c2, s2, s12, qd1, qd2, qdd1, qdd2, lc)
    dq, dqd = inverse_dynamics_partials_constants(c1, c2, s2, c12, qd1, qd2, qdd1, qdd2, lc)
    m11, m12, m22 = mass_matrix_entries_constants(c2, lc)
    # joint j's reference depends on its own (a, c, d) only: chain rule per joint column block
    row1 = _joint_columns(dq[0], dqd[0], m11, r1, dynamic) + _joint_columns(dq[1], dqd[1], m12, r2, dynamic)
    row2 = _joint_columns(dq[2], dqd[2], m12, r1, dynamic) + _joint_columns(dq[3], dqd[3], m22, r2, dynamic)
    return t1, t2, row1, row2


@numba.njit(cache=True, nogil=True, inline="always")
def _joint_columns(d_dq, d_dqd, d_dqdd, r, dynamic):
    """d tau_i / d (a, c, d) of one joint: tau_i's partials by that joint's q, q_dot, q_ddot times the
    reference's own Jacobian (r[3:9])."""
    return (d_dq * r[3] + d_dqd * dynamic * r[5] + d_dqdd * dynamic * r[7],
            d_dq * r[4] + d_dqd * dynamic * r[6] + d_dqdd * dynamic * r[8],
            d_dq)


@numba.njit(cache=True, nogil=True)
def contact_torque(times, p, table, period, model, force):
    """J(q_r)^T F (m, 2) [N m]: the joint torque of an ankle force ``force`` (m, 2) [N] (x forward, z up) along
    the reference, through the model's segment lengths."""
    tau = np.empty((times.shape[0], 2))
    for k in range(times.shape[0]):
        q1 = reference_with_jacobian_table(times[k], p[A1], p[C1], p[D1], table, 0, period)[0]
        q2 = reference_with_jacobian_table(times[k], p[A2], p[C2], p[D2], table, 1, period)[0]
        jx1, jx2, jz1, jz2 = ankle_jacobian(q1, q2, model)
        tau[k, 0] = jx1 * force[k, 0] + jz1 * force[k, 1]
        tau[k, 1] = jx2 * force[k, 0] + jz2 * force[k, 1]
    return tau
