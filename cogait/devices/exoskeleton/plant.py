"""The exoskeleton's plant, compiled: the seven-link chain on the ground, driven at its six joints, pushed by eq.
(22)'s patient, with its foot contacts, its events and its ZMP from the motion of all links. One control period
at a time (:func:`period`), the drives' torques held over it; the controller is not in here (walk_kernel.py runs
one against it offline; the Device steps it from outside).

**The root** (seed 001, section III: "the stance foot on the ground"). Within a step the chain is rooted at the
stance heel (body.biped_chain, ``pivot="heel"``), a pin the ground holds. The stance foot's roll on its heel is
prescribed by the world: from the angle and rate it landed with to flat and at rest over ``roll`` s
(:func:`stance_roll`, its acceleration held over each period), then flat; the six driven joints are the state. A
free roll was tried: the foot's 0.005 kg m^2 about the heel, between the ground and an 85 kg body, makes it the
fastest mode of the chain, and any torque the controller's model did not foresee (the seed's disturbance at 1 % of
its size) slapped it flat within milliseconds and threw the body off its contacts. The pin's moment during the
roll (``tau_0``, which a heel alone could not give) is what the prescription costs; it is in the ZMP below.

**Double support** is the rear foot held on the ground by holonomic constraints: while it is flat, its toe's
point and its angle (the ground's force and moment on it solved with the motion, C q_ddot = -C_dot q_dot under
Baumgarte's drift correction); once its heel lifts, the toe's point alone (no slip). The heel lifts when the
moment would need the heel to pull (the rear-heel-off event), the toe when its normal force falls to zero (the
toe-off event, the foot free). With both contacts the chain is closed and over-actuated: how the weight is shared
between the stance foot and the rear toe is up to the drives' torques (the controller's toe_share).

**Heel strike** ends the step: the swing heel, once it has risen above ``heel_arm``, coming down to within
``strike_tolerance`` of the ground (refined in the period); heel_strike.py's reset map follows. The pattern lands
the heel tangentially (at rest) at its T_c, so a heel a little high may not touch by then: the walk ends the step
at T_c in that case (walk.py), the heel put on the ground.

**The ZMP from the dynamics.** The root joint's torque tau_0 of the inverse dynamics is the moment about the heel
that the ground must supply, through both contacts, and the ground's force is the body's weight with its centre of
mass's acceleration, F = m (c_ddot + g); on level ground the point of zero moment is x_heel + tau_0 / F_z (a test
holds it to the link-by-link formula of :mod:`cogait.devices.exoskeleton.zmp`, another to the centre of pressure
of the contacts' forces). **The support polygon** is from the walked contacts at a period's start: the stance heel,
the stance toe once the foot is flat, and the rear foot's toe and heel while the contact holds them
(:func:`support_polygon`).

Crossings (the rear heel or toe coming down again, the heel strike) are found by the Illinois method on the
integrator's own partial period (cogait.devices.events); the rear heel's and toe's letting go and the ZMP's
leaving the support are seen at the period's start.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cogait.devices.events import FALLING, MAX_ITERATIONS, RISING, Events, bracket, log_event, narrow, next_fraction
from cogait.devices.exoskeleton.channels import CONTACT, PLANT
from cogait.devices.exoskeleton.joints import PHYSICAL_FROM_DRIVEN, PHYSICAL_OFFSET
from cogait.models.planar_chain import (
    SCRATCH_COLUMNS,
    link_frames,
    mass_and_bias_into,
    mass_matrix,
    point_in_frames,
    point_jacobian,
    point_motion,
    point_motion_in,
    point_position,
    root_reaction,
)
from cogait.small_products import dot, matmul, matvec
from cogait.spd import cholesky, cholesky_solve, solve_factored_columns, solve_factored_into

#: the plant's events within a step (its end, the heel strike, last)
PLANT_EVENTS = Events(("foot_flat", "rear_heel_off", "rear_heel_down", "toe_off", "rear_toe_down", "zmp_exit",
                       "zmp_return", "heel_strike"),
                      (FALLING, RISING, RISING, FALLING, FALLING, FALLING, RISING, FALLING))
FOOT_FLAT, REAR_HEEL_OFF, REAR_HEEL_DOWN, TOE_OFF, REAR_TOE_DOWN, ZMP_EXIT, ZMP_RETURN, HEEL_STRIKE = range(8)

_P = PLANT.ix
_C = CONTACT.ix
#: the orthosis's joints from the driven ones, and a torque at them from a generalised force: tau = P^-T f
_PFD = np.ascontiguousarray(PHYSICAL_FROM_DRIVEN)
_OFFSET = np.ascontiguousarray(PHYSICAL_OFFSET)
PHYSICAL_FROM_GENERALISED = np.ascontiguousarray(np.linalg.inv(PHYSICAL_FROM_DRIVEN.T))
#: how far below the level where it let go a rear toe is caught again [m]: its guard must start above zero to fall
#: through it, and a micrometre is below any drift the contact has
CATCH_BAND_M = 1e-6
#: the swing foot's link, and the stance foot's (the root)
SWING_FOOT, STANCE_FOOT = 6, 0
#: the joints whose angles sum to the swing (rear) foot's absolute angle: its path from the root (the trunk off it)
REAR_FOOT_PATH = (0, 1, 2, 4, 5, 6)


@numba.njit(cache=True, nogil=True, inline="always")
def _wrap(a):
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@numba.njit(cache=True, nogil=True)
def physical_angles(q):
    """The orthosis's joint angles (6,) [rad] (joints.PHYSICAL) of the chain's q (7,), in [-pi, pi)."""
    out = matvec(_PFD, q[1:]) + _OFFSET
    for i in range(6):
        out[i] = _wrap(out[i])
    return out


@numba.njit(cache=True, nogil=True)
def patient_torque(q, target, stiffness):
    """Eq. (22) at the orthosis's joints, K (q_pat - q) (6,) [N m], the angles' gaps wrapped."""
    out = physical_angles(q)
    for i in range(6):
        out[i] = stiffness[i] * _wrap(target[i] - out[i])
    return out


@numba.njit(cache=True, nogil=True)
def stance_roll(t, angle0, rate0, span):
    """The stance foot's roll on its heel (angle [rad], rate, acceleration) at ``t`` s after its heel strike: a
    quintic from its landing angle and rate (no acceleration) to flat and at rest at ``span`` s, flat after."""
    if t >= span or span <= 0.0:
        return 0.0, 0.0, 0.0
    s = t / span
    h0 = 1.0 - 10.0 * s ** 3 + 15.0 * s ** 4 - 6.0 * s ** 5
    h1 = s - 6.0 * s ** 3 + 8.0 * s ** 4 - 3.0 * s ** 5
    d0 = (-30.0 * s ** 2 + 60.0 * s ** 3 - 30.0 * s ** 4) / span
    d1 = (1.0 - 18.0 * s ** 2 + 32.0 * s ** 3 - 15.0 * s ** 4) / span
    dd0 = (-60.0 * s + 180.0 * s ** 2 - 120.0 * s ** 3) / span ** 2
    dd1 = (-36.0 * s + 96.0 * s ** 2 - 60.0 * s ** 3) / span ** 2
    b = rate0 * span
    return h0 * angle0 + h1 * b, d0 * angle0 + d1 * b, dd0 * angle0 + dd1 * b


@numba.njit(cache=True, nogil=True)
def rear_toe(q, links, root, plant):
    """The rear (swing) foot's toe: its position (x, z) [m] and its Jacobian (2, 7)."""
    along, forward = plant[_P.toe_along], plant[_P.toe_forward]
    x, z = point_position(q, links, root, SWING_FOOT, along, forward)
    return np.array([x, z]), point_jacobian(q, links, root, SWING_FOOT, along, forward)


@numba.njit(cache=True, nogil=True)
def swing_heel_height(q, links, root, plant):
    """The swing heel's height above the ground [m]."""
    return point_position(q, links, root, SWING_FOOT, plant[_P.heel_along], plant[_P.heel_forward])[1] - root[1]


@numba.njit(cache=True, nogil=True)
def rear_constraints(q, qd, links, root, plant, contact):
    """The rear foot's contact as constraints C q_ddot = goal: the toe's x and z (where ``contact`` pins it), and
    while the foot is flat its angle too (the sum of the joints from the root to it). (C (k, 7), goal (k,)), k = 0,
    2 or 3; goal = -C_dot q_dot - 2 w C q_dot - w^2 (C's positions - where they are held)."""
    rows = _held_rows(contact)
    if rows == 0:
        return np.zeros((0, 7)), np.zeros(0)
    p, jac, jac_dot_qd = point_motion(q, qd, links, root, SWING_FOOT, plant[_P.toe_along], plant[_P.toe_forward])
    return _holding(q, qd, p[0], p[1], jac, jac_dot_qd[0], jac_dot_qd[1], contact, rows)


@numba.njit(cache=True, nogil=True)
def _held_rows(contact):
    """How many constraints hold the rear foot: 0 (free), 2 (its toe), 3 (its toe and its angle, flat)."""
    if contact[_C.pinned] <= 0.0:
        return 0
    return 3 if contact[_C.rear_flat] > 0.0 else 2


@numba.njit(cache=True, nogil=True)
def _holding(q, qd, x, z, jac, bx, bz, contact, rows):
    """:func:`rear_constraints`' (C, goal) from the toe's motion: its position (x, z) [m], Jacobian ``jac`` (2, 7)
    and J_dot q_dot (bx, bz)."""
    w = contact[_C.stiffness]
    c = np.zeros((rows, q.shape[0]))
    goal = np.empty(rows)
    c[:2] = jac
    goal[0] = -bx - 2.0 * w * dot(jac[0], qd) - w * w * (x - contact[_C.x])
    goal[1] = -bz - 2.0 * w * dot(jac[1], qd) - w * w * (z - contact[_C.z])
    if rows == 3:
        for j in REAR_FOOT_PATH:
            c[2, j] = 1.0
        goal[2] = -2.0 * w * dot(c[2], qd) - w * w * (dot(c[2], q) - contact[_C.rear_angle])
    return c, goal


@numba.njit(cache=True, nogil=True)
def driven_acceleration(q, qd, tau, target, stiffness, links, gravity, root, plant, contact):
    """(q_ddot (7,) [rad/s^2], the rear foot's ground wrench (3,): the force on its toe [N] and, while it is flat,
    the moment about the toe [N m]): M q_ddot + C q_dot + G = tau + the patient's torque + C^T lambda, tau (7,) the
    drives' and the disturbance's generalised forces (tau_0 = 0: no drive at the root), the root's acceleration the
    prescribed roll's (``contact``), lambda holding the rear foot (:func:`rear_constraints`' constraints, here from
    the dynamics' own frames pass). Written with few arrays: it runs four or five times a control period, and
    numba's small arrays, each allocated apart, were a third of the period's cost."""
    n = links.shape[0]
    work = np.empty((n, SCRATCH_COLUMNS))
    m = np.empty((n, n))
    bias = np.empty(n)
    mass_and_bias_into(q, qd, links, gravity, work, m, bias)
    root_acc = contact[_C.root_acc]
    pull = patient_torque(q, target, stiffness)
    rhs = np.empty(n - 1)  # the driven joints' generalised forces less the bias and the root's acceleration's share
    for i in range(1, n):
        f = tau[i] - bias[i] - m[i, 0] * root_acc
        for j in range(6):
            f += _PFD[j, i - 1] * pull[j]
        rhs[i - 1] = f
    factor = cholesky(m[1:, 1:])
    out = np.empty(n)
    out[0] = root_acc
    wrench = np.zeros(3)
    rows = _held_rows(contact)
    if rows == 0:
        solve_factored_into(factor, rhs, out[1:])
        return out, wrench
    # rear_constraints' C q_ddot = goal from this pass's frames, the root's column apart: its acceleration is given
    jac = np.empty((2, n))
    x, z, bx, bz = point_motion_in(work, links, root, SWING_FOOT, plant[_P.toe_along], plant[_P.toe_forward], jac)
    c, goal = _holding(q, qd, x, z, jac, bx, bz, contact, rows)
    cf = c[:, 1:]
    for r in range(rows):
        goal[r] -= c[r, 0] * root_acc
    a_inv_b = np.empty(n - 1)
    solve_factored_into(factor, rhs, a_inv_b)
    a_inv_ct = np.empty((n - 1, rows))
    for r in range(rows):
        solve_factored_into(factor, cf[r], a_inv_ct[:, r])
    delassus = matmul(cf, a_inv_ct)
    lam = cholesky_solve(delassus, goal - matvec(cf, a_inv_b))
    for i in range(n - 1):
        v = a_inv_b[i]
        for r in range(rows):
            v += a_inv_ct[i, r] * lam[r]
        out[i + 1] = v
    wrench[:rows] = lam
    return out, wrench


@numba.njit(cache=True, nogil=True)
def rk4(q, qd, fraction, dt, tau, target0, slope, stiffness, links, gravity, root, plant, contact, k1):
    """RK4 over ``fraction`` of a period of ``dt`` s, the patient's angles ``target0`` at its start and moving by
    ``slope`` a whole period (linearly), ``k1`` the acceleration at the start: (q, q_dot) after it."""
    h = fraction * dt
    n = q.shape[0]
    mid = target0 + 0.5 * fraction * slope
    end = target0 + fraction * slope
    q2, v2 = np.empty(n), np.empty(n)
    for i in range(n):
        q2[i], v2[i] = q[i] + 0.5 * h * qd[i], qd[i] + 0.5 * h * k1[i]
    k2, _ = driven_acceleration(q2, v2, tau, mid, stiffness, links, gravity, root, plant, contact)
    q3, v3 = np.empty(n), np.empty(n)
    for i in range(n):
        q3[i], v3[i] = q[i] + 0.5 * h * v2[i], qd[i] + 0.5 * h * k2[i]
    k3, _ = driven_acceleration(q3, v3, tau, mid, stiffness, links, gravity, root, plant, contact)
    q4, v4 = np.empty(n), np.empty(n)
    for i in range(n):
        q4[i], v4[i] = q[i] + h * v3[i], qd[i] + h * k3[i]
    k4, _ = driven_acceleration(q4, v4, tau, end, stiffness, links, gravity, root, plant, contact)
    q_end, qd_end = np.empty(n), np.empty(n)
    for i in range(n):
        q_end[i] = q[i] + h / 6.0 * (qd[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
        qd_end[i] = qd[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return q_end, qd_end


@numba.njit(cache=True, nogil=True)
def contact_impact(q, qd, links, root, plant, contact):
    """q_dot after a plastic impact that stops the rear foot's held contacts (:func:`rear_constraints`), the root's
    rate kept (its roll is prescribed) and the drives impulse-free: M_aa dq_dot_a = C_a^T Lambda, C q_dot+ = 0."""
    rear, _ = rear_constraints(q, qd, links, root, plant, contact)
    if rear.shape[0] == 0:
        return qd.copy()
    a = np.ascontiguousarray(mass_matrix(q, links)[1:, 1:])
    ca = np.ascontiguousarray(rear[:, 1:])
    a_inv_ct = solve_factored_columns(cholesky(a), np.ascontiguousarray(ca.T))
    out = qd.copy()
    out[1:] += matvec(a_inv_ct, cholesky_solve(matmul(ca, a_inv_ct), -matvec(rear, qd)))
    return out


@numba.njit(cache=True, nogil=True)
def rear_foot_angle(q):
    """The rear foot's angle as the chain sums it (its turns of 2 pi kept)."""
    angle = 0.0
    for j in REAR_FOOT_PATH:
        angle += q[j]
    return angle


@numba.njit(cache=True, nogil=True)
def guards(q, links, root, plant, contact):
    """The guards (3,) whose zero is an event, each NaN where its event cannot happen now: the rear toe's height
    over the level it is caught at (``contact``'s z: the ground, or where it let go if that was below; falling:
    it comes down again before the swing), the rear foot's angle over its flat one (rising: its heel comes
    down again), the swing heel's height over the strike tolerance (falling, once it has risen: the heel
    strikes)."""
    out = np.full(3, np.nan)
    armed = contact[_C.heel_armed] > 0.0
    if contact[_C.pinned] == 0.0 and not armed:
        p, _ = rear_toe(q, links, root, plant)
        out[0] = p[1] - contact[_C.z]  # the level it is caught at: the ground, or lower where it let go
    elif contact[_C.pinned] > 0.0 and contact[_C.rear_flat] == 0.0:
        out[1] = rear_foot_angle(q) - contact[_C.rear_angle]
    if armed:
        out[2] = swing_heel_height(q, links, root, plant) - plant[_P.strike_tolerance]
    return out


#: each guard's direction (guards' order) and the event its crossing logs
_GUARD_DIRECTIONS = (FALLING, RISING, FALLING)
_GUARD_EVENTS = (REAR_TOE_DOWN, REAR_HEEL_DOWN, HEEL_STRIKE)
_STRIKE = 2
#: the most contact events one control period may hold
_EVENTS_PER_PERIOD = 8


@numba.njit(cache=True, nogil=True)
def _crossing(g0, g1, direction):
    if math.isnan(g0) or math.isnan(g1):
        return False
    if direction == FALLING:
        return g0 > 0.0 >= g1
    return g0 < 0.0 <= g1


@numba.njit(cache=True, nogil=True)
def _fraction_at_zero(q, qd, span, dt, tau, target0, slope, stiffness, links, gravity, root, plant, contact, k1,
                      which, g0, g1):
    """The fraction of ``span`` (of a period) at which guard ``which`` reaches zero, from g0 at its start to g1."""
    b = bracket(g0, g1)
    theta = 1.0
    for _ in range(MAX_ITERATIONS):
        theta = next_fraction(b)
        at, _ = rk4(q, qd, theta * span, dt, tau, target0, slope, stiffness, links, gravity, root, plant, contact,
                    k1)
        if narrow(b, theta, guards(at, links, root, plant, contact)[which]):
            break
    return theta


@numba.njit(cache=True, nogil=True)
def _make_contact(which, q, qd, links, root, plant, contact):
    """The reset of guard ``which``'s event at (q, q_dot): the contact it makes, and the impact that stops it."""
    if which == 0:
        p, _ = rear_toe(q, links, root, plant)
        contact[_C.pinned], contact[_C.x], contact[_C.z] = 1.0, p[0], root[1]
    else:
        contact[_C.rear_flat] = 1.0
    return q, contact_impact(q, qd, links, root, plant, contact)


@numba.njit(cache=True, nogil=True)
def period(q, qd, dt, tau, target0, target1, stiffness, links, gravity, root, plant, contact, log, count, t0,
           sample, start):
    """One control period of ``dt`` s from (q, q_dot) at time ``t0`` under the held ``tau`` (7,), the contacts
    (``contact``, updated) made and broken as they happen and logged from row ``count``: at the period's start a
    rear heel or toe whose ground would have to pull lets go; within it the first guard to cross (:func:`guards`)
    is found, its contact made with its impact, and the rest of the period run from there. ``start`` (CONTACT)
    gets the contacts the period started with, once those let go. (q, q_dot at the period's end, or at the heel
    strike; the acceleration and the rear foot's wrench at its start; the log's count; the fraction of the period
    at which the heel struck, or -1)."""
    acc, force = driven_acceleration(q, qd, tau, target0, stiffness, links, gravity, root, plant, contact)
    if contact[_C.rear_flat] > 0.0 and force[2] > 0.0:
        contact[_C.rear_flat] = 0.0  # the heel would have to pull: it lifts, the foot turns on its toe
        count = log_event(log, count, REAR_HEEL_OFF, t0, sample)
        acc, force = driven_acceleration(q, qd, tau, target0, stiffness, links, gravity, root, plant, contact)
    if contact[_C.pinned] > 0.0 and force[1] <= 0.0:
        contact[_C.pinned] = 0.0  # the ground cannot pull: the toe leaves it
        contact[_C.rear_flat] = 0.0
        # a toe let go a little below the ground (the contact's drift) is caught again just below that level, not
        # only once it falls through the ground's, which it would never cross from below
        contact[_C.z] = min(root[1], rear_toe(q, links, root, plant)[0][1] - CATCH_BAND_M)
        count = log_event(log, count, TOE_OFF, t0, sample)
        acc, force = driven_acceleration(q, qd, tau, target0, stiffness, links, gravity, root, plant, contact)
    start_acc, start_force = acc, force
    start[:] = contact
    done = 0.0  # the share of the period walked
    k1 = acc
    slope = target1 - target0
    for _ in range(_EVENTS_PER_PERIOD):
        span = 1.0 - done
        tgt0 = target0 + done * slope
        q1, qd1 = rk4(q, qd, span, dt, tau, tgt0, slope, stiffness, links, gravity, root, plant, contact, k1)
        if contact[_C.heel_armed] == 0.0 and swing_heel_height(q1, links, root, plant) > plant[_P.heel_arm]:
            contact[_C.heel_armed] = 1.0  # a heel that rose is in swing
        g0 = guards(q, links, root, plant, contact)
        g1 = guards(q1, links, root, plant, contact)
        first, theta = -1, 2.0
        for i in range(3):
            if _crossing(g0[i], g1[i], _GUARD_DIRECTIONS[i]):
                th = _fraction_at_zero(q, qd, span, dt, tau, tgt0, slope, stiffness, links, gravity, root, plant,
                                       contact, k1, i, g0[i], g1[i])
                if th < theta:
                    first, theta = i, th
        if first < 0:
            return q1, qd1, start_acc, start_force, count, -1.0
        qt, qdt = rk4(q, qd, theta * span, dt, tau, tgt0, slope, stiffness, links, gravity, root, plant, contact,
                      k1)
        done += theta * span
        count = log_event(log, count, _GUARD_EVENTS[first], t0 + done * dt, sample)
        if first == _STRIKE:
            return qt, qdt, start_acc, start_force, count, done
        q, qd = _make_contact(first, qt, qdt, links, root, plant, contact)
        k1, _ = driven_acceleration(q, qd, tau, target0 + done * slope, stiffness, links, gravity, root, plant,
                                    contact)
    return q, qd, start_acc, start_force, count, -1.0


@numba.njit(cache=True, nogil=True)
def ground_reaction(q, qd, qdd, links, root, gravity):
    """The ground's whole force on the body (2,) [N], m (c_ddot + g), and the ZMP's x [m] on level ground at
    ``root``'s height, x_heel + tau_0 / F_z (module docstring)."""
    tau, force = root_reaction(q, qd, qdd, links, root, gravity)
    return force, root[0] + tau[0] / force[1]


@numba.njit(cache=True, nogil=True)
def zmp_of_motion(q, qd, qdd, links, root, gravity):
    """The ZMP's x [m] (:func:`ground_reaction`)."""
    return ground_reaction(q, qd, qdd, links, root, gravity)[1]


@numba.njit(cache=True, nogil=True)
def foot_heights(q, links, root, plant):
    """The heights above the ground [m] and x [m] of the swing heel, the swing toe and the stance toe."""
    out = np.empty((3, 2))
    links_of = (SWING_FOOT, SWING_FOOT, STANCE_FOOT)
    along = (plant[_P.heel_along], plant[_P.toe_along], 0.0)
    forward = (plant[_P.heel_forward], plant[_P.toe_forward], plant[_P.foot_length])
    phi, joints = link_frames(q, links, root)  # once for the three points
    for k in range(3):
        x, z = point_in_frames(phi, joints, links_of[k], along[k], forward[k])
        out[k, 0], out[k, 1] = z - root[1], x
    return out


@numba.njit(cache=True, nogil=True)
def support_polygon(q, links, root, plant, contact, flat):
    """The support polygon's (back, front) x [m]: the stance heel; the stance toe once the stance foot is ``flat``
    (its roll done); the rear foot's toe where ``contact`` pins it, and its heel while it holds the foot flat. From
    the contacts' state, not the points' heights: within a height tolerance (2 mm) a rear heel that had lifted, and
    a stance toe still coming down, counted as support, and a ZMP 31 mm behind a rear toe on its own read as inside
    for 17 ms of the seed's disturbed walk."""
    back = front = root[0]
    feet = foot_heights(q, links, root, plant)  # the swing (rear) heel, its toe, the stance toe
    pinned = contact[_C.pinned] > 0.0
    touching = (pinned and contact[_C.rear_flat] > 0.0, pinned, flat)
    for k in range(3):
        if touching[k]:
            back = min(back, feet[k, 1])
            front = max(front, feet[k, 1])
    return back, front


