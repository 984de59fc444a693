"""One step of the exoskeleton's closed-loop walk, compiled: the seven-link chain on its stance heel, driven at its six
joints by the computed torque of section III with eq. (18)'s feedback inside, pushed by eq. (22)'s patient and by
eq. (12)'s disturbance, its ZMP from the motion of all links and its events.

**The plant** (seed 001, section III: "the stance foot on the ground"). Within a step the chain is rooted at the
stance heel (body.biped_chain, ``pivot="heel"``), which the ground holds; the stance foot's roll onto its sole is
the pattern's (prescribed: its angle, rate and acceleration are the reference's), so the six driven joints are the
state. The ground carries the whole body through that root. In double support the rear foot is driven along the
pattern on its toe and carries nothing: the ZMP, the centre of pressure of the total ground reaction, is the
same however the two feet share the load, and it is what the seed's criterion and this walk check; the share
itself (and a foot that tips) is not modelled. RK4 over each control period, the drives' torque held.

**The ZMP from the dynamics.** The root joint's torque tau_0 of the inverse dynamics is the moment about the heel
that the ground must supply, and the ground's force is the body's weight with its centre of mass's acceleration,
F = m (c_ddot + g); on level ground the point of zero moment is x_heel + tau_0 / F_z (a test holds it to the
link-by-link formula of :mod:`cogait.devices.exoskeleton.zmp`).

**The support polygon** is from the walked feet, not the pattern's: the stance heel, the stance toe where it is on
the ground, and each of the other foot's points within ``contact_tolerance`` of it.

**Events** (cogait.devices.events): the rear toe's lift-off, where its height above ``toe_clearance`` changes sign
(refined by the Illinois method on the integrator's own partial period), and the ZMP's leaving and re-entering
the support polygon (at the period it was seen: the ZMP depends on the commanded torque). The step's end, the
swing heel's landing, is the pattern's: the step runs whole control periods, the nearest count to T_c.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cogait.devices.events import FALLING, MAX_ITERATIONS, RISING, Events, bracket, log_event, narrow, next_fraction
from cogait.devices.exoskeleton.channels import HINF, LAW, PLANT, STEP_RECORD
from cogait.devices.exoskeleton.joints import PHYSICAL_FROM_DRIVEN, PHYSICAL_OFFSET
from cogait.models.planar_chain import (
    bias_forces,
    center_of_mass,
    coriolis_matrix,
    inverse_dynamics,
    mass_matrix,
    point_position,
)

#: the step's events (heel strike, the step's end, is the walk's own: cogait.devices.exoskeleton.walk)
PLANT_EVENTS = Events(("toe_off", "zmp_exit", "zmp_return"), (RISING, FALLING, RISING))
TOE_OFF, ZMP_EXIT, ZMP_RETURN = range(3)

_P = PLANT.ix
_W = LAW.ix
_R = STEP_RECORD.ix
#: the orthosis's joints from the driven ones, and a torque at them from a generalised force: tau = P^-T f
_PFD = np.ascontiguousarray(PHYSICAL_FROM_DRIVEN)
_OFFSET = np.ascontiguousarray(PHYSICAL_OFFSET)
_PHYSICAL_FROM_GENERALISED = np.ascontiguousarray(np.linalg.inv(PHYSICAL_FROM_DRIVEN.T))
#: the directional step of J_c(q)'s derivative along q_dot [s]
_JDOT_STEP = 1e-7
#: the swing foot's link, and the stance foot's (the root)
_SWING_FOOT, _STANCE_FOOT = 6, 0


@numba.njit(cache=True, nogil=True, inline="always")
def _wrap(a):
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@numba.njit(cache=True, nogil=True)
def physical_angles(q):
    """The orthosis's joint angles (6,) [rad] (joints.PHYSICAL) of the chain's q (7,), in [-pi, pi)."""
    out = _PFD @ q[1:] + _OFFSET
    for i in range(6):
        out[i] = _wrap(out[i])
    return out


@numba.njit(cache=True, nogil=True)
def _row_at(series, s):
    """``series`` (n, k) linearly at the fractional row ``s``."""
    i = min(max(int(math.floor(s)), 0), series.shape[0] - 2)
    f = s - i
    return (1.0 - f) * series[i] + f * series[i + 1]


@numba.njit(cache=True, nogil=True)
def patient_torque(q, target, stiffness):
    """Eq. (22) at the orthosis's joints, K (q_pat - q) (6,) [N m], the angles' gaps wrapped."""
    out = physical_angles(q)
    for i in range(6):
        out[i] = stiffness[i] * _wrap(target[i] - out[i])
    return out


@numba.njit(cache=True, nogil=True)
def driven_acceleration(q, qd, s, tau, ref_q, ref_qd, ref_qdd, target, stiffness, links, gravity):
    """q_ddot (7,) [rad/s^2] at reference row ``s``: the root's the reference's, the driven joints' from M q_ddot + C
    q_dot + G = tau + the patient's torque (tau (7,) holds the drives' and the disturbance's generalised forces)."""
    qs = q.copy()
    qds = qd.copy()
    qs[0] = _row_at(ref_q, s)[0]
    qds[0] = _row_at(ref_qd, s)[0]
    root_acc = _row_at(ref_qdd, s)[0]
    m = mass_matrix(qs, links)
    rhs = tau - bias_forces(qs, qds, links, gravity) - m[:, 0] * root_acc
    rhs[1:] += _PFD.T @ patient_torque(qs, _row_at(target, s), stiffness)
    out = np.empty(7)
    out[0] = root_acc
    out[1:] = np.linalg.solve(m[1:, 1:], rhs[1:])
    return out


@numba.njit(cache=True, nogil=True)
def _rk4(q, qd, s, fraction, dt, tau, ref_q, ref_qd, ref_qdd, target, stiffness, links, gravity, k1):
    """RK4 over ``fraction`` of a period of ``dt`` s from reference row ``s`` (two rows a period), ``k1`` the
    acceleration at the start: (q, q_dot) after it, the root set on its reference."""
    h = fraction * dt
    ds = 2.0 * fraction
    q2 = q + 0.5 * h * qd
    v2 = qd + 0.5 * h * k1
    k2 = driven_acceleration(q2, v2, s + 0.5 * ds, tau, ref_q, ref_qd, ref_qdd, target, stiffness, links, gravity)
    q3 = q + 0.5 * h * v2
    v3 = qd + 0.5 * h * k2
    k3 = driven_acceleration(q3, v3, s + 0.5 * ds, tau, ref_q, ref_qd, ref_qdd, target, stiffness, links, gravity)
    q4 = q + h * v3
    v4 = qd + h * k3
    k4 = driven_acceleration(q4, v4, s + ds, tau, ref_q, ref_qd, ref_qdd, target, stiffness, links, gravity)
    q_new = q + h / 6.0 * (qd + 2.0 * v2 + 2.0 * v3 + v4)
    qd_new = qd + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    q_new[0] = _row_at(ref_q, s + ds)[0]
    qd_new[0] = _row_at(ref_qd, s + ds)[0]
    return q_new, qd_new


@numba.njit(cache=True, nogil=True)
def law_torque(q, qd, q_ref, qd_ref, qdd_ref, model, gravity, law, mean, directions, centre, half, xs, b2, c2):
    """The drives' generalised torques (7,) (row 0, the stance foot's, unused) of section III's computed torque
    tau = M_hat (q_ddot^d + u) + C_hat(q, q_dot) q_dot^d + G_hat on the ``model``'s chain, with u eq. (18)'s F(rho) x
    (``law[HINF]``: x = (q~_dot, omega q~), rho from N = M^-1 C on the scheduling's directions, clipped to its box,
    X(rho) = X_0 + sum rho_i X_i) or the PD -2 omega q~_dot - omega^2 q~ at the same bandwidth omega."""
    w = law[_W.bandwidth]
    m = mass_matrix(q, model)
    c = coriolis_matrix(q, qd, model)
    x = np.empty(12)
    for i in range(6):
        x[i] = qd[i + 1] - qd_ref[i + 1]
        x[6 + i] = w * (q[i + 1] - q_ref[i + 1])
    if int(law[_W.law]) == HINF:
        n = np.linalg.solve(np.ascontiguousarray(m[1:, 1:]), np.ascontiguousarray(c[1:, 1:]))
        x_rho = xs[0].copy()
        for p in range(int(law[_W.parameters])):
            coord = 0.0
            for a in range(6):
                for b in range(6):
                    coord += directions[p, 6 * a + b] * (n[a, b] - mean[6 * a + b])
            rho = min(max((coord - centre[p]) / half[p], -1.0), 1.0)
            if int(law[_W.basis_size]) > 1:
                x_rho += rho * xs[1 + p]
        u = -(np.linalg.solve(x_rho, b2).T @ x) - c2 @ x
    else:
        u = -2.0 * w * x[:6] - w * x[6:]
    acc = qdd_ref.copy()
    acc[1:] += u
    return m @ acc + c @ qd_ref + bias_forces(q, np.zeros(7), model, gravity)


@numba.njit(cache=True, nogil=True)
def zmp_of_motion(q, qd, qdd, links, root, gravity):
    """The ZMP's x [m] on level ground at ``root``'s height: x_heel + tau_0 / F_z (module docstring)."""
    tau0 = inverse_dynamics(q, qd, qdd, links, root, gravity)[0]
    _, _, jac = center_of_mass(q, links, root)
    _, _, ahead = center_of_mass(q + _JDOT_STEP * qd, links, root)
    _, _, behind = center_of_mass(q - _JDOT_STEP * qd, links, root)
    com_acc_z = jac[1] @ qdd + (ahead[1] - behind[1]) @ qd / (2.0 * _JDOT_STEP)
    return root[0] + tau0 / (links[:, 3].sum() * (com_acc_z + gravity))


@numba.njit(cache=True, nogil=True)
def foot_heights(q, links, root, plant):
    """The heights above the ground [m] and x [m] of the swing heel, the swing toe and the stance toe."""
    out = np.empty((3, 2))
    links_of = (_SWING_FOOT, _SWING_FOOT, _STANCE_FOOT)
    along = (plant[_P.heel_along], plant[_P.toe_along], 0.0)
    forward = (plant[_P.heel_forward], plant[_P.toe_forward], plant[_P.foot_length])
    for k in range(3):
        x, z = point_position(q, links, root, links_of[k], along[k], forward[k])
        out[k, 0], out[k, 1] = z - root[1], x
    return out


@numba.njit(cache=True, nogil=True)
def support_polygon(q, links, root, plant):
    """The support polygon's (back, front) x [m]: the stance heel, and every other foot point on the ground."""
    back = front = root[0]
    feet = foot_heights(q, links, root, plant)
    tol = plant[_P.contact_tolerance]
    for k in range(3):
        if feet[k, 0] <= tol:
            back = min(back, feet[k, 1])
            front = max(front, feet[k, 1])
    return back, front


@numba.njit(cache=True, nogil=True)
def _toe_guard(q, links, root, plant):
    return foot_heights(q, links, root, plant)[1, 0] - plant[_P.toe_clearance]


@numba.njit(cache=True, nogil=True)
def walk_step(q0, qd0, periods, dt, ref_q, ref_qd, ref_qdd, target, stiffness, disturbance, plant_links, model_links,
              plant, law, mean, directions, centre, half, xs, b2, c2, record, log, count, time0):
    """``periods`` control periods of ``dt`` [s] of one step from (q0, q_dot0) (7,): the reference q, q_dot, q_ddot
    (2 periods + 1, 7) and the patient's own angles ``target`` (rows alike, 6) sampled at twice the loop's rate, the
    patient's stiffness (6,) [N m/rad], the disturbance's generalised forces on the driven joints (periods, 6) [N m]
    held over each period, on the plant's chain, the law computing on the model's. Each period's start goes to
    ``record`` (periods, STEP_RECORD); events to ``log`` from row ``count``, their times from ``time0`` [s].
    (q, q_dot) at the step's end and the log's new count."""
    gravity = plant[_P.gravity]
    root = np.array([plant[_P.root_x], plant[_P.root_z]])
    q = q0.copy()
    qd = qd0.copy()
    q[0], qd[0] = ref_q[0, 0], ref_qd[0, 0]
    tau = np.zeros(7)
    toe_was = _toe_guard(q, plant_links, root, plant)
    margin_was = 1.0
    for k in range(periods):
        s = 2.0 * k
        tau[:] = law_torque(q, qd, ref_q[2 * k], ref_qd[2 * k], ref_qdd[2 * k], model_links, gravity, law, mean,
                            directions, centre, half, xs, b2, c2)
        tau[0] = 0.0
        tau[1:] += disturbance[k]
        acc = driven_acceleration(q, qd, s, tau, ref_q, ref_qd, ref_qdd, target, stiffness, plant_links, gravity)
        zmp = zmp_of_motion(q, qd, acc, plant_links, root, gravity)
        back, front = support_polygon(q, plant_links, root, plant)
        margin = min(zmp - back, front - zmp)
        row = record[k]
        row[_R.t] = k * dt
        row[_R.q0:_R.q0 + 7] = q
        row[_R.qd0:_R.qd0 + 7] = qd
        row[_R.drive_stance_hip:_R.drive_stance_hip + 6] = _PHYSICAL_FROM_GENERALISED @ (tau[1:] - disturbance[k])
        row[_R.patient_stance_hip:_R.patient_stance_hip + 6] = patient_torque(q, target[2 * k], stiffness)
        row[_R.disturbance_q1:_R.disturbance_q1 + 6] = disturbance[k]
        row[_R.reference_stance_hip:_R.reference_stance_hip + 6] = physical_angles(ref_q[2 * k])
        row[_R.zmp_x], row[_R.support_back], row[_R.support_front], row[_R.zmp_margin] = zmp, back, front, margin
        if k > 0 and margin < 0.0 <= margin_was:
            count = log_event(log, count, ZMP_EXIT, time0 + k * dt, k)
        elif k > 0 and margin_was < 0.0 <= margin:
            count = log_event(log, count, ZMP_RETURN, time0 + k * dt, k)
        margin_was = margin
        q_new, qd_new = _rk4(q, qd, s, 1.0, dt, tau, ref_q, ref_qd, ref_qdd, target, stiffness, plant_links, gravity,
                             acc)
        toe = _toe_guard(q_new, plant_links, root, plant)
        if toe_was < 0.0 <= toe:
            b = bracket(toe_was, toe)
            theta = 1.0
            for _ in range(MAX_ITERATIONS):
                theta = next_fraction(b)
                at, _ = _rk4(q, qd, s, theta, dt, tau, ref_q, ref_qd, ref_qdd, target, stiffness, plant_links,
                             gravity, acc)
                if narrow(b, theta, _toe_guard(at, plant_links, root, plant)):
                    break
            count = log_event(log, count, TOE_OFF, time0 + (k + theta) * dt, k)
        toe_was = toe
        q, qd = q_new, qd_new
    return q, qd, count
