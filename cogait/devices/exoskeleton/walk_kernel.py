"""The exoskeleton's controller against its plant, compiled, for the offline walk: section III's computed torque with
eq. (18)'s feedback inside, the rear toe's share of the load in double support, and one step's control periods
(:func:`walk_step`), each the law's torque held over a plant.period.

The controller knows what a real one would: the joint angles and rates, the feet's contacts (the rear toe's, for
its share), the reference; the plant's contact forces and events are its own.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cogait.devices.events import log_event
from cogait.devices.exoskeleton.channels import CONTACT, HINF, LAW, PLANT, STEP_RECORD
from cogait.devices.exoskeleton.plant import (
    FOOT_FLAT,
    PHYSICAL_FROM_GENERALISED,
    REAR_FOOT_PATH,
    ZMP_EXIT,
    ZMP_RETURN,
    ground_reaction,
    patient_torque,
    period,
    physical_angles,
    rear_constraints,
    rear_foot_angle,
    rear_toe,
    stance_roll,
    support_polygon,
    zmp_of_motion,
)
from cogait.models.planar_chain import coriolis_matrix, mass_and_bias
from cogait.small_products import matmul, matvec, matvec_t
from cogait.spd import cholesky_solve, cholesky_solve_columns

_P = PLANT.ix
_W = LAW.ix
_R = STEP_RECORD.ix
_C = CONTACT.ix
#: how near its flat angle a rear foot counts as flat [rad]
FLAT_RAD = 1e-3
#: the rear foot's planned centre of pressure behind its toe while the pattern keeps it flat [share of the foot]
HEEL_PRESS_SHARE = 0.1


@numba.njit(cache=True, nogil=True)
def feedback(q, qd, q_ref, qd_ref, m, c, law, mean, directions, centre, half, xs, b2, c2):
    """u (7,) [rad/s^2] in the chain's joints: on the driven joints eq. (18)'s F(rho) x (``law[HINF]``: x = (q~_dot,
    omega q~), rho from N = M^-1 C on the scheduling's directions, clipped to its box, X(rho) = X_0 + sum rho_i X_i)
    or the PD -2 omega q~_dot - omega^2 q~ at the same bandwidth omega; none on the root, whose roll the world
    prescribes. The stance shank's error is its absolute angle's (root plus ankle): where the foot rolls otherwise
    than the reference, the shank still follows the pattern, not its angle to the foot."""
    w = law[_W.bandwidth]
    x = np.empty(12)
    for i in range(6):
        x[i] = qd[i + 1] - qd_ref[i + 1]
        x[6 + i] = w * (q[i + 1] - q_ref[i + 1])
    x[0] += qd[0] - qd_ref[0]
    x[6] += w * (q[0] - q_ref[0])
    out = np.empty(7)
    out[0] = 0.0
    if int(law[_W.law]) == HINF:
        n = cholesky_solve_columns(np.ascontiguousarray(m[1:, 1:]), np.ascontiguousarray(c[1:, 1:]))
        x_rho = xs[0].copy()
        for p in range(int(law[_W.parameters])):
            coord = 0.0
            for a in range(6):
                for b in range(6):
                    coord += directions[p, 6 * a + b] * (n[a, b] - mean[6 * a + b])
            rho = min(max((coord - centre[p]) / half[p], -1.0), 1.0)
            if int(law[_W.basis_size]) > 1:
                x_rho += rho * xs[1 + p]
        # (X^-1 B_2)^T x = B_2^T X^-1 x, X symmetric
        out[1:] = -matvec_t(b2, cholesky_solve(x_rho, x)) - matvec(c2, x)
    else:
        out[1:] = -2.0 * w * x[:6] - w * x[6:]
    return out


@numba.njit(cache=True, nogil=True)
def consistent(acc, q, qd, m, model, root, plant, contact):
    """``acc`` (7,) made consistent with the rear foot's contact, C acc = goal (plant.rear_constraints), by the
    least change in M's metric (the dynamically consistent projection) of the driven joints' (the root's roll is
    prescribed).
    The feedback's corrections, joint by joint, would otherwise push the closed chain against the ground: forces
    that change nothing in the motion, and can lift a foot the pattern keeps down."""
    cons, goal = rear_constraints(q, qd, model, root, plant, contact)
    cf = np.ascontiguousarray(cons[:, 1:])
    a = np.ascontiguousarray(m[1:, 1:])
    a_inv_ct = cholesky_solve_columns(a, np.ascontiguousarray(cf.T))
    out = acc.copy()
    out[1:] -= matvec(a_inv_ct, cholesky_solve(matmul(cf, a_inv_ct), matvec(cons, acc) - goal))
    return out


@numba.njit(cache=True, nogil=True)
def law_torque(q, qd, q_ref, qd_ref, qdd_ref, model, gravity, root, plant, contact, law, mean, directions, centre,
               half, xs, b2, c2):
    """The drives' generalised torques (7,) (tau_0 = 0: no drive at the root) of section III's computed torque on
    the ``model``'s chain, tau = M_hat (q_ddot^d + u) + C_hat(q, q_dot) q_dot^d + G_hat - C^T w_d (u
    :func:`feedback`), w_d the wrench the drives plan on the ground giving the rear foot while it stands (the open
    chain's computed torque alone would leave it unloaded):

    - its force f_d = a F, F the reference's whole ground force, a = (x_heel - x_zmp) / (x_heel - x_toe) in
      [0, 1]: the load passes from the rear foot to the front as the reference's ZMP does;
    - a rear foot the pattern keeps flat carries the part of F's moment behind its toe too (the ZMP under it), and
      presses its heel with at least :data:`HEEL_PRESS_SHARE` of the foot's length as the lever: planned to lift
      exactly when the load leaves it, the heel chatters on and off the ground.

    The desired accelerations are first made consistent with the rear foot's contacts that the pattern keeps
    (:func:`consistent`): where it lifts the heel, the toe's alone, so that the heel's moment turns and lets go;
    where it lifts the toe, none (a patient pressing the toe down would otherwise hold it there)."""
    m, g = mass_and_bias(q, np.zeros(7), model, gravity)
    c = coriolis_matrix(q, qd, model)
    acc = qdd_ref + feedback(q, qd, q_ref, qd_ref, m, c, law, mean, directions, centre, half, xs, b2, c2)
    # the stance foot rolls as the world rolls it; the ankle takes the difference, so that the shank and all above
    # it move as the pattern has them (in the chain's joints the root's acceleration turns everything above it)
    acc[1] += acc[0] - contact[_C.root_acc]
    acc[0] = contact[_C.root_acc]
    # the contacts the drives plan on: the rear heel and toe only while the pattern keeps them down as well
    planned = contact.copy()
    if abs(rear_foot_angle(q_ref) - contact[_C.rear_angle]) >= FLAT_RAD:
        planned[_C.rear_flat] = 0.0
    if rear_toe(q_ref, model, root, plant)[0][1] - root[1] > plant[_P.contact_tolerance]:
        planned[_C.pinned] = 0.0
        planned[_C.rear_flat] = 0.0
    if planned[_C.pinned] > 0.0:
        acc = consistent(acc, q, qd, m, model, root, plant, planned)
    tau = matvec(m, acc) + matvec(c, qd_ref) + g
    if planned[_C.pinned] > 0.0:
        force, zmp = ground_reaction(q_ref, qd_ref, qdd_ref, model, root, gravity)
        toe, jac = rear_toe(q, model, root, plant)
        arm_x = toe[0] - root[0]
        share = min(max((zmp - root[0]) / arm_x, 0.0), 1.0) if arm_x < -1e-6 else 0.0
        f = share * force
        moment = 0.0
        if planned[_C.rear_flat] > 0.0:
            # while the pattern keeps the rear foot flat, its heel presses too (the centre of pressure a tenth of
            # the foot behind the toe, or under the ZMP where that is further back), so it does not chatter
            press = -HEEL_PRESS_SHARE * plant[_P.foot_length] * f[1]
            moment = min((zmp - toe[0]) * force[1], press) if share >= 1.0 else press
        tau -= matvec_t(jac, f)
        if moment != 0.0:
            for j in REAR_FOOT_PATH:
                tau[j] -= moment
    tau[0] = 0.0
    return tau


@numba.njit(cache=True, nogil=True)
def initial_contact(q, links, root, plant):
    """A step's contacts as it begins (CONTACT): the rear toe pinned where it stands if it is on the ground, and
    the rear foot held at its angle if it is flat; the swing heel not yet risen."""
    toe, _ = rear_toe(q, links, root, plant)
    on_ground = toe[1] - root[1] <= plant[_P.contact_tolerance]
    angle = 0.0
    for j in REAR_FOOT_PATH:
        angle += q[j]
    # the chain's sum along the path is the foot's angle up to turns of 2 pi (its climbing links are turned by pi)
    flat_angle = 2.0 * math.pi * math.floor(angle / (2.0 * math.pi) + 0.5)
    flat = on_ground and abs(angle - flat_angle) < FLAT_RAD
    return np.array([1.0 if on_ground else 0.0, toe[0], root[1], plant[_P.contact_stiffness],
                     1.0 if flat else 0.0, angle if flat else flat_angle, 0.0, 0.0])


@numba.njit(cache=True, nogil=True)
def record_period(row, k, dt, q, qd, acc, tau, disturbance, target, stiffness, ref_q, force, links, root, plant,
                  contact, gravity, log, count, time0, margin_was):
    """Period ``k``'s start into ``row`` (STEP_RECORD): the state, the drives', the patient's and the disturbance's
    torques, the reference's angles, the ZMP of the motion (``acc`` the period's start acceleration) against the
    walked support polygon (the rear foot's contacts the period started with, ``contact``; the stance toe from
    the end of its roll, to a nanosecond: the roll's length is a difference of the pattern's times), and the rear
    foot's ground wrench ``force``; the ZMP's leaving or re-entering the support logged. (The log's count, the ZMP's
    margin [m])."""
    zmp = zmp_of_motion(q, qd, acc, links, root, gravity)
    back, front = support_polygon(q, links, root, plant, contact, k * dt >= plant[_P.roll] - 1e-9)
    margin = min(zmp - back, front - zmp)
    row[_R.t] = k * dt
    row[_R.q0:_R.q0 + 7] = q
    row[_R.qd0:_R.qd0 + 7] = qd
    row[_R.drive_stance_hip:_R.drive_stance_hip + 6] = matvec(PHYSICAL_FROM_GENERALISED, tau[1:] - disturbance)
    row[_R.patient_stance_hip:_R.patient_stance_hip + 6] = patient_torque(q, target, stiffness)
    row[_R.disturbance_q1:_R.disturbance_q1 + 6] = disturbance
    row[_R.reference_stance_hip:_R.reference_stance_hip + 6] = physical_angles(ref_q)
    row[_R.zmp_x], row[_R.support_back], row[_R.support_front], row[_R.zmp_margin] = zmp, back, front, margin
    row[_R.toe_force_x], row[_R.toe_force_z], row[_R.rear_moment] = force[0], force[1], force[2]
    if margin < 0.0 <= margin_was:
        count = log_event(log, count, ZMP_EXIT, time0 + k * dt, k)
    elif k > 0 and margin_was < 0.0 <= margin:
        count = log_event(log, count, ZMP_RETURN, time0 + k * dt, k)
    return count, margin


@numba.njit(cache=True, nogil=True)
def walk_step(q0, qd0, periods, dt, ref_q, ref_qd, ref_qdd, target, stiffness, disturbance, plant_links, model_links,
              plant, law, mean, directions, centre, half, xs, b2, c2, record, log, count, time0):
    """Up to ``periods`` control periods of ``dt`` [s] of one step from (q0, q_dot0) (7,), until the heel strikes:
    the reference q, q_dot, q_ddot (2 periods + 1, 7) and the patient's own angles ``target`` (rows alike, 6)
    sampled at twice the loop's rate, the patient's stiffness (6,) [N m/rad], the disturbance's generalised forces
    on the driven joints (periods, 6) [N m] held over each period, on the plant's chain, the law computing on the
    model's. Each period's start goes to ``record`` (STEP_RECORD); events to ``log`` from row ``count``, their
    times from ``time0`` [s]. (q, q_dot at the heel strike or the last period's end, the periods walked (the last
    one partly), the fraction of the last one walked, the log's new count)."""
    gravity = plant[_P.gravity]
    root = np.array([plant[_P.root_x], plant[_P.root_z]])
    q = q0.copy()
    qd = qd0.copy()
    contact = initial_contact(q, plant_links, root, plant)
    start = contact.copy()  # each period's contacts as it began
    tau = np.zeros(7)
    margin_was = 1.0
    for k in range(periods):
        i = 2 * k
        # the stance foot's roll, the world's (plant module docstring)
        q[0], qd[0], contact[_C.root_acc] = stance_roll(k * dt, q0[0], qd0[0], plant[_P.roll])
        if (k - 1) * dt < plant[_P.roll] <= k * dt:
            count = log_event(log, count, FOOT_FLAT, time0 + plant[_P.roll], k)
        tau[:] = law_torque(q, qd, ref_q[i], ref_qd[i], ref_qdd[i], model_links, gravity, root, plant, contact, law,
                            mean, directions, centre, half, xs, b2, c2)
        tau[1:] += disturbance[k]
        q_new, qd_new, acc, force, count, struck = period(q, qd, dt, tau, target[i], target[i + 2], stiffness,
                                                          plant_links, gravity, root, plant, contact, log, count,
                                                          time0 + k * dt, k, start)
        count, margin_was = record_period(record[k], k, dt, q, qd, acc, tau, disturbance[k], target[i], stiffness,
                                          ref_q[i], force, plant_links, root, plant, start, gravity, log, count,
                                          time0, margin_was)
        q, qd = q_new, qd_new
        if struck >= 0.0:
            return q, qd, k + 1, struck, count
    return q, qd, periods, 1.0, count
