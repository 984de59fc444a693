"""The simulated Skywalker, one leg's side: the passive leg, the treadmill on its cam, the belt, and their contact
(seed 002, eqs. 6, 7, 15-18), stepped per control period inside the compiled loop.

- **The leg** is eq. (6) with the treadmill's forces on its right-hand side, M q_ddot + C q_dot + G = J_h^T F_h +
  J_t^T F_t + tau_stop + tau_d: the shank-plus-foot body of :mod:`cogait.models.offset_link`, its heel and toe points
  of :mod:`cogait.models.link_point`, a knee that stops at full extension (a stiff, damped passive stop: a passive
  knee would otherwise hyperextend as a free double pendulum does), and the disturbance torques tau_d of a patient
  who is not completely passive (Fig. 9b).
- **The treadmill** is a body of mass m on the cam's follower, its surface at z_s = top_z - f(theta) (eq. 17, f the
  drop). With the cam's angle as its coordinate, virtual work (tau dtheta = F dy, the reading behind eq. 18) gives
  (J + m f'^2) theta_ddot = tau + (m g + N) f' - m f' f'' theta_dot^2 - c theta_dot: the cam's torque tau, gravity
  and the leg's push N on the surface (N = the heel's and the toe's normal forces). On a dwell f' = 0: the cam
  turns without moving the treadmill and the load goes into the cam's structure, as cam.DWELL_LOAD_PATH says.
- **The belt** runs at the speed its velocity loop is commanded, reached with a first-order lag (its motor's own
  loop; the seed's motor is "controlled in real-time" in velocity). Its surface moves along -x at that speed.
- **The contact** at heel and toe is :mod:`cogait.models.belt_contact`'s: the surface only pushes, the belt drags
  within friction. Its inputs are the treadmill's height and speed and the belt's speed.

Integration: semi-implicit Euler, ``substeps`` per control period (4 at 1 kHz: a 0.25 ms step, which the contact's
stiffness needs). The plant's events (heel strike, heel lift, toe strike, toe off: a point's penetration changing
sign) are found inside each substep and their times refined by :mod:`cogait.devices.events`. A substep takes the
sines and cosines of q1 and q2 once (:func:`kinematics`) and builds the heel's and the toe's positions and
Jacobians and offset_link's M, C, G from them by angle addition, with two_link's forms from sines and cosines (the
heel and the toe are points of link 2).
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.devices.events import (
    FALLING,
    MAX_ITERATIONS,
    RISING,
    Events,
    bracket,
    crossed,
    log_event,
    narrow,
    next_fraction,
)
from cogait.devices.skywalker.cam import drop
from cogait.devices.skywalker.channels import PLANT, PLANT_STATE
from cogait.devices.skywalker.leg_trig import fixed_angles, kinematics, mapped_knee
from cogait.models import two_link as tl
from cogait.models.belt_contact import contact_force

_S = PLANT_STATE.ix
_Q = PLANT.ix

#: the plant's events, found where a point's penetration below the belt changes sign
PLANT_EVENTS = Events(("heel_strike", "heel_lift", "toe_strike", "toe_off"), (RISING, FALLING, RISING, FALLING))
HEEL_STRIKE_EVENT, HEEL_LIFT_EVENT, TOE_STRIKE_EVENT, TOE_OFF_EVENT = range(4)


@numba.njit(cache=True, nogil=True, inline="always")
def _point_contact(state, point, surface_z, surface_vz, belt_speed, contact):
    """(penetration [m], its rate [m/s], normal N, tangential F_t [N]) of a point (x, z, J) on the belt."""
    x, z, j11, j12, j21, j22 = point
    qd1, qd2 = state[_S.hip_rate], state[_S.knee_rate]
    vx = j11 * qd1 + j12 * qd2
    vz = j21 * qd1 + j22 * qd2
    depth = surface_z - z
    rate = surface_vz - vz
    normal, tangential = contact_force(depth, rate, -belt_speed - vx, contact)
    return depth, rate, normal, tangential


@numba.njit(cache=True, nogil=True, inline="always")
def _forces(state, kin, contact, prof, plant):
    """:func:`forces` from the state's :func:`kinematics`."""
    f, f1, f2 = drop(state[_S.cam], prof)
    surface_z = plant[_Q.top_z] - f
    surface_vz = -f1 * state[_S.cam_rate]
    _, _, _, _, heel, toe = kin
    hd, _, hn, ht = _point_contact(state, heel, surface_z, surface_vz, state[_S.belt_speed], contact)
    td, _, tn, tt = _point_contact(state, toe, surface_z, surface_vz, state[_S.belt_speed], contact)
    return hd, hn, ht, td, tn, tt, surface_z, surface_vz, f1, f2


@numba.njit(cache=True, nogil=True)
def forces(state, leg, heel, toe, contact, prof, plant):
    """The contact's forces and the treadmill's surface: (heel depth, heel N, heel F_t, toe depth, toe N, toe F_t,
    surface z [m], surface vz [m/s], f' [m/rad], f'' [m/rad^2])."""
    kin = kinematics(state[_S.hip], state[_S.knee], heel, toe, fixed_angles(leg, heel, toe))
    return _forces(state, kin, contact, prof, plant)


@numba.njit(cache=True, nogil=True)
def substep(state, h, cam_torque, belt_command, tau_hip, tau_knee, leg, heel, toe, contact, prof, plant):
    """One semi-implicit Euler step of ``h`` seconds under the held command and disturbance: the new state."""
    fixed = fixed_angles(leg, heel, toe)
    kin = kinematics(state[_S.hip], state[_S.knee], heel, toe, fixed)
    out = np.empty_like(state)
    _advance(state, kin, _forces(state, kin, contact, prof, plant), fixed, h, cam_torque, belt_command, tau_hip,
             tau_knee, leg, plant, out)
    return out


@numba.njit(cache=True, nogil=True)
def _advance(state, kin, at, fixed, h, cam_torque, belt_command, tau_hip, tau_knee, leg, plant, out):
    """:func:`substep` into ``out``, with the state's :func:`kinematics` ``kin`` and contact forces ``at``
    (:func:`forces`) already known."""
    _, hn, ht, _, tn, tt, _, _, f1, f2 = at
    s1, c1, s2, c2, heel, toe = kin
    _, _, h11, h12, h21, h22 = heel
    _, _, t11, t12, t21, t22 = toe
    q1, q2, qd1, qd2 = state[_S.hip], state[_S.knee], state[_S.hip_rate], state[_S.knee_rate]
    c, s = np.cos(plant[_Q.inclination]), np.sin(plant[_Q.inclination])
    # the contact's forces in the treadmill's frame turned into the world's (eq. 7)
    hx, hz = c * ht - s * hn, s * ht + c * hn
    tx, tz = c * tt - s * tn, s * tt + c * tn
    a1 = h11 * hx + h21 * hz + t11 * tx + t21 * tz
    a2 = h12 * hx + h22 * hz + t12 * tx + t22 * tz
    stop = 0.0
    if q2 < 0.0:  # the knee's extension stop, pushing back towards flexion
        stop = -plant[_Q.knee_stop_stiffness] * q2 - plant[_Q.knee_stop_damping] * min(qd2, 0.0)
    c2d, s2d, s12d = mapped_knee(s1, c1, s2, c2, fixed)
    qdd1, qdd2 = tl.forward_dynamics_constants(s1, c2d, s2d, s12d, qd1, qd2, a1 + tau_hip, a2 + stop + tau_knee,
                                               tl.leg_constants(leg), 0.0, 0.0)
    m = plant[_Q.treadmill_mass]
    theta_rate = state[_S.cam_rate]
    load = (m * plant[_Q.gravity] + hn + tn) * f1
    theta_acc = ((cam_torque + load - m * f1 * f2 * theta_rate * theta_rate - plant[_Q.cam_damping] * theta_rate)
                 / (plant[_Q.cam_inertia] + m * f1 * f1))
    out[_S.hip_rate] = qd1 + h * qdd1
    out[_S.knee_rate] = qd2 + h * qdd2
    out[_S.hip] = q1 + h * out[_S.hip_rate]
    out[_S.knee] = q2 + h * out[_S.knee_rate]
    out[_S.cam_rate] = theta_rate + h * theta_acc
    out[_S.cam] = state[_S.cam] + h * out[_S.cam_rate]
    lag = h / (plant[_Q.belt_time_constant] + h)
    out[_S.belt_speed] = state[_S.belt_speed] + lag * (belt_command - state[_S.belt_speed])
    out[_S.belt_position] = state[_S.belt_position] + h * out[_S.belt_speed]
    out[_S.cam_torque] = cam_torque


@numba.njit(cache=True, nogil=True)
def _depths(state, leg, heel, toe, contact, prof, plant):
    hd, _, _, td, _, _, _, _, _, _ = forces(state, leg, heel, toe, contact, prof, plant)
    return hd, td


@numba.njit(cache=True, nogil=True)
def _refine(state, h, which, g0, g1, cam_torque, belt_command, tau_hip, tau_knee, leg, heel, toe, contact, prof,
            plant):
    """The fraction of the substep at which the heel's (which = 0) or the toe's (1) penetration crosses zero."""
    b = bracket(g0, g1)
    theta = 1.0
    for _ in range(MAX_ITERATIONS):
        theta = next_fraction(b)
        at = substep(state, theta * h, cam_torque, belt_command, tau_hip, tau_knee, leg, heel, toe, contact, prof,
                     plant)
        g = _depths(at, leg, heel, toe, contact, prof, plant)[which]
        if narrow(b, theta, g):
            break
    return theta


@numba.njit(cache=True, nogil=True)
def period(state, t, dt, cam_torque, belt_command, tau_hip, tau_knee, leg, heel, toe, contact, prof, plant, log,
           count, sample):
    """One control period of ``dt`` seconds from time ``t``: ``substeps`` substeps, each point's contact events
    found and logged (refined to the substep's fraction) to ``log`` from row ``count``. (new state, new count, its
    :func:`kinematics`, its :func:`forces`): the last two are the last substep's, which the loop records instead of
    computing them again."""
    n = int(plant[_Q.substeps])
    h = dt / n
    fixed = fixed_angles(leg, heel, toe)
    kin = kinematics(state[_S.hip], state[_S.knee], heel, toe, fixed)
    now = _forces(state, kin, contact, prof, plant)
    for k in range(n):
        after = np.empty_like(state)
        _advance(state, kin, now, fixed, h, cam_torque, belt_command, tau_hip, tau_knee, leg, plant, after)
        kin_after = kinematics(after[_S.hip], after[_S.knee], heel, toe, fixed)
        then = _forces(after, kin_after, contact, prof, plant)
        t0 = t + k * h
        for which, g0, g1, rising, falling in ((0, now[0], then[0], HEEL_STRIKE_EVENT, HEEL_LIFT_EVENT),
                                               (1, now[3], then[3], TOE_STRIKE_EVENT, TOE_OFF_EVENT)):
            up = crossed(g0, g1, RISING)
            if up or crossed(g0, g1, FALLING):
                theta = _refine(state, h, which, g0, g1, cam_torque, belt_command, tau_hip, tau_knee, leg, heel, toe,
                                contact, prof, plant)
                count = log_event(log, count, rising if up else falling, t0 + theta * h, sample)
        state, now, kin = after, then, kin_after
    return state, count, kin, now
