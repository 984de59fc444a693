"""The Skywalker's controller, one period at a time: the gait-phase planner's state machine and the Cartesian
impedance law, realised by the belt's speed and the cam's torque (seed 002, eqs. 10-19).

It sees what the device measures (DESIGN.md): the heel's position and velocity (the idealised marker's, or with
``--tracked`` the heel camera's fused with the encoders by cogait.devices.skywalker.heel_estimate) and the
treadmill's encoders (cam angle and rate, belt speed); never the simulated truth. The leg's angles come from the
heel by its own model's inverse kinematics (the knee bent the clinical way) and their rates from the heel's velocity
through the damped inverse of the heel's Jacobian.

Phases (:data:`~cogait.devices.skywalker.channels.PHASES`):

- **swing**: the treadmill is lowered and raised by a position loop on the cam (a minimum-jerk lowering to the
  flank's bottom, then a raise timed to be back at the heel-strike level ``raised_by_s`` after the swing began, both
  slowed where the cam's top speed requires: :func:`cam_plan`);
  the belt runs at the last stance's gamma; nothing touches the leg.
- **heel_strike**: from the moment the heel reaches the treadmill's level, the first ``heel_strike_s`` of the
  stance plan with the heel-strike gains. P_h is placed online at the heel's projection onto the treadmill (eq. 10).
- **stance**: the plan of eqs. (1)-(5), the heel as the contact point, the stance gains.
- **toe_off**: once the toe is the sole's lowest point (the shank tilted back far enough for the rigid foot to roll
  onto it), or for the stance's last ``toe_share``, the toe is the contact point; its target is the heel's plan
  shifted by the toe's offset from the measured heel at the switch (the heel's error carries over), then P_t. At
  the plan's end the swing begins: the cam lowers the treadmill away from the toe.

A target above the raised treadmill's top is held at the top: the surface cannot go higher, so neither can the
contact point it carries.

The law (eq. 11): u = M_x (x0_ddot + B_x e_dot + K_x e) + C_x + G_x at the contact point, by the model's
Cartesian dynamics (cogait.models.cartesian, damped near the singularity). It is turned into the treadmill's frame
(eq. 14) and realised as:

- **F_x by the belt** (eq. 15). A foot that does not slip on the belt (the seed's assumption behind eq. 15) moves
  with it: the belt's speed is the contact point's x velocity, and F_x = k omega_1 is whatever force that takes. So
  the law's x acceleration (x0_ddot + B e_dot + K e, eq. 11's bracket) is integrated into the belt's speed command,
  and eq. (13) holds along x as long as the foot sticks; a belt held at gamma could not correct an x error
  (SEED-NOTES 002).
- **F_y by the cam** (eq. 18): tau = -F_up f'(theta), where F_up = F_z + m (g + a_s) - b (z_s_dot - v_z) is the
  force the cam must put on the treadmill so that it pushes the leg with F_z while its own mass m moves as the
  impedance asks: a_s = z0_ddot + B (z0_dot - z_s_dot) + K (z0 - z_s), the law of eq. (11) on the treadmill's
  surface z_s, which the cam's encoder measures exactly. Eq. (18) maps a force to the cam's torque as if the
  treadmill had no mass; carried only by its planned acceleration (m (g + z0_ddot)), a 40 kg treadmill that a heel
  strike had pushed down went on moving away from the heel for tens of milliseconds, with nothing to bring it
  back (10-15 mm of stance error in every stride); with a_s the treadmill and the contact point it carries obey
  eq. (13) together. b damps the treadmill against the contact point's measured vertical speed v_z (the contact's
  own losses damp that mode only lightly). On a dwell (f' = 0) no torque makes a vertical force: the stance works
  on the lowering flank, the dwell is where the treadmill is parked.
- **The load loop.** F_up assumes the leg pushes on the surface with the law's F_z. At a heel strike or a toe's
  landing it pushes with kilonewtons, and the difference accelerates the 40 kg treadmill away and back: the surface
  sank under each landing, then lifted the heel faster than the leg could fall and threw it off for a tenth of a
  second, where no law acts (and the law asked for pulls). So the cam also closes a loop on the load N that an
  observer reads from its own encoder and torque (:func:`observe_load`, the treadmill's equation of motion over the
  last period): F_up += k_F (W - N), W = max(F_z, the preload) the push the law wants. With N read exactly the
  treadmill obeys m z_s_ddot = m a_s + (1 + k_F)(W - N) - b (z_s_dot - v_z): to the leg it is a treadmill of
  m / (1 + k_F) (10 kg at the default k_F = 3) that gives way where the leg pushes harder than the law asks and
  follows where it pushes less, so the contact force is the law's and the foot stays on the surface. k_F from 2
  to 6 gives the same stance error within half a millimetre (config.py says how the default was chosen). The
  observer reads the torque the drive measured (SENSORS' cam_torque), not the one this controller commanded, so a
  drive that a runtime disables or brakes is read as it is.

Every command is then held to its actuator's limit (cam torque, cam speed, belt speed), and both the asked and the
given values are returned, so the limits are reported.
"""

from __future__ import annotations

import math

import numba

from cogait.devices.skywalker.cam import drop
from cogait.devices.skywalker.channels import (
    CONTROLLER,
    CONTROLLER_STATE,
    HEEL_STRIKE,
    SENSORS,
    STANCE,
    SWING,
    TOE_OFF,
)
from cogait.devices.skywalker.leg_trig import cartesian_at, fixed_angles, kinematics
from cogait.devices.skywalker.planner import PLAN, stance_target, write_plan
from cogait.models.cartesian import damped_inverse, force_of_terms
from cogait.models.link_point import point_inverse_kinematics

_C = CONTROLLER.ix
#: how far short of a phase's deadline [s] a period's time may fall and still reach it: times and deadlines are
#: sums of periods, which differ in their last bits by where the clock started (a Device's side that starts later)
CLOCK_TOLERANCE_S = 1e-9
_X = CONTROLLER_STATE.ix
_M = SENSORS.ix
_P = PLAN.ix


@numba.njit(cache=True, nogil=True, inline="always")
def min_jerk(t, duration, start, end):
    """(position, velocity, acceleration) of a minimum-jerk move from ``start`` to ``end`` over ``duration``,
    ``t`` after it began (held at the ends)."""
    if t <= 0.0 or duration <= 0.0:
        return (start if t <= 0.0 else end), 0.0, 0.0
    if t >= duration:
        return end, 0.0, 0.0
    u = t / duration
    d = end - start
    return (start + d * u ** 3 * (10.0 - 15.0 * u + 6.0 * u * u),
            d / duration * 30.0 * u * u * (1.0 - u) ** 2,
            d / duration ** 2 * 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


@numba.njit(cache=True, nogil=True)
def cam_plan(t, cs, cp):
    """The swing's cam target (angle, rate, acceleration) at ``t``: down the flank to ``lowered_cam``, then up to
    ``strike_cam``, each a minimum-jerk move of at least ``lower_s`` / ``raise_s`` and never faster than the cam's
    top speed (a minimum-jerk move peaks at 1.875 times its mean speed); the raise ends ``raised_by_s`` after the
    swing began, or as soon after the lowering as the top speed allows."""
    since = t - cs[_X.swing_t0]
    top = cp[_C.cam_speed_limit]
    lower = max(cp[_C.lower_s], 1.875 * abs(cp[_C.lowered_cam] - cs[_X.swing_cam0]) / top)
    rise = max(cp[_C.raise_s], 1.875 * abs(cp[_C.lowered_cam] - cp[_C.strike_cam]) / top)
    raise_start = max(cp[_C.raised_by_s] - rise, lower)
    if since < raise_start:
        return min_jerk(since, lower, cs[_X.swing_cam0], cp[_C.lowered_cam])
    return min_jerk(since - raise_start, rise, cp[_C.lowered_cam], cp[_C.strike_cam])


@numba.njit(cache=True, nogil=True)
def observe_load(cs, theta, theta_rate, f1, f2, cp, torque):
    """The leg's push N [N] on the treadmill, from the cam's encoder and ``torque``, the torque its drive measured
    over the last period (SENSORS' cam_torque: from its current, 0 while disabled or braked): the treadmill's
    equation of motion on its cam (cogait.devices.skywalker.plant), (J + m f'^2) theta_ddot = tau + (m g + N) f'
    - m f' f'' theta_dot^2 - c theta_dot, solved for N over the last period (theta_ddot by the encoder's rate
    difference). Kept in ``cs[load]``, held where the flank has no lever (f' ~ 0: the dwell, where no vertical force
    reaches the cam); never below 0 (the surface only pushes)."""
    if abs(f1) > 1e-3:
        m = cp[_C.treadmill_mass]
        acc = (theta_rate - cs[_X.last_cam_rate]) / cp[_C.period]
        load = (((cp[_C.cam_inertia] + m * f1 * f1) * acc - torque + m * f1 * f2 * theta_rate * theta_rate
                 + cp[_C.cam_damping] * theta_rate) / f1 - m * cp[_C.gravity])
        cs[_X.load] = max(load, 0.0)
    return cs[_X.load]


@numba.njit(cache=True, nogil=True)
def control(t, sensors, cs, cp, leg, heel, toe, prof):
    """One period's command from ``sensors`` at time ``t``, updating the controller's state ``cs`` in place:
    (cam torque, belt speed, cam torque asked, belt speed asked, target x, target z, contact x, contact z,
    force x, force z, stance ended): the last True in the period where the stance's planned end began the swing."""
    hx, hz, hvx, hvz = sensors[_M.heel_x], sensors[_M.heel_z], sensors[_M.heel_vx], sensors[_M.heel_vz]
    theta, theta_rate = sensors[_M.cam], sensors[_M.cam_rate]
    f, f1, f2 = drop(theta, prof)
    surface_z = cp[_C.top_z] - f
    surface_vz = -f1 * theta_rate
    m, g = cp[_C.treadmill_mass], cp[_C.gravity]
    ended = False
    load = observe_load(cs, theta, theta_rate, f1, f2, cp, sensors[_M.cam_torque])

    q1, q2, _ = point_inverse_kinematics(hx, hz, 1.0, heel)
    fixed = fixed_angles(leg, heel, toe)
    kin = kinematics(q1, q2, heel, toe, fixed)
    _, _, _, _, heel_point, toe_point = kin
    _, _, j11, j12, j21, j22 = heel_point
    a11, a12, a21, a22, _, _, _ = damped_inverse(j11, j12, j21, j22, cp[_C.sigma_threshold], cp[_C.damping_max])
    qd1 = a11 * hvx + a12 * hvz
    qd2 = a21 * hvx + a22 * hvz

    phase = int(cs[_X.phase])
    plan = cs[_X.plan_t0:_X.plan_a4 + 1]
    if phase == SWING:
        if t - cs[_X.swing_t0] >= cp[_C.min_swing_s] - CLOCK_TOLERANCE_S and hz - surface_z <= cp[_C.contact_tolerance]:
            write_plan(plan, t, hx, surface_z, cp[_C.toe_off_x], cp[_C.stance_s], cp[_C.mid_rise], cp[_C.toe_off_rise])
            cs[_X.contact_vx] = -sensors[_M.belt_speed]  # the belt's surface, which the heel now moves with
            phase = HEEL_STRIKE
            cs[_X.phase_since] = t
            cs[_X.strikes] += 1.0
    if phase == HEEL_STRIKE and t - plan[_P.t0] >= cp[_C.heel_strike_s] - CLOCK_TOLERANCE_S:
        phase = STANCE
        cs[_X.phase_since] = t
    # the toe becomes the contact point once it is the sole's lowest point (the shank tilted back far enough for
    # the rigid foot to roll onto it), by the model's kinematics, or for the stance's last toe_share at the latest
    toe_x_now, toe_z_now = toe_point[0], toe_point[1]
    into = t - plan[_P.t0] + CLOCK_TOLERANCE_S
    rolled = toe_z_now < hz and into >= cp[_C.heel_strike_s]
    if (phase == HEEL_STRIKE or phase == STANCE) and (rolled or into >= (1.0 - cp[_C.toe_share]) * plan[_P.t_f]):
        # the toe's target is the heel's plan carried by the toe's offset from the measured heel: the heel's error
        # at the hand-over stays the toe's (an offset from the heel's target would zero it)
        cs[_X.toe_dx], cs[_X.toe_dz] = toe_x_now - hx, toe_z_now - hz
        phase = TOE_OFF
        cs[_X.phase_since] = t
    if phase != SWING and t >= plan[_P.t0] + plan[_P.t_f] - CLOCK_TOLERANCE_S:
        phase = SWING
        cs[_X.swing_t0] = t
        cs[_X.swing_cam0] = theta
        cs[_X.phase_since] = t
        ended = True
    cs[_X.phase] = phase

    if phase == SWING:
        ref, ref_rate, ref_acc = cam_plan(t, cs, cp)
        inertia = cp[_C.cam_inertia] + m * f1 * f1
        torque = (inertia * (ref_acc + cp[_C.cam_kp] * (ref - theta) + cp[_C.cam_kd] * (ref_rate - theta_rate))
                  - m * g * f1 + m * f1 * f2 * theta_rate * theta_rate)
        belt = cs[_X.plan_speed]  # the last stance's gamma, which the next heel strike lands on
        target_x, target_z, contact_x, contact_z, fx, fz = math.nan, math.nan, hx, hz, 0.0, 0.0
    else:
        x0, z0, x0d, z0d, x0dd, z0dd = stance_target(t, plan)
        if phase == TOE_OFF:
            pt, point = toe, toe_point
            x0 += cs[_X.toe_dx]
            z0 += cs[_X.toe_dz]
            contact_x, contact_z, k11, k12, k21, k22 = point
            vx, vz = k11 * qd1 + k12 * qd2, k21 * qd1 + k22 * qd2
            b, k = cp[_C.b_toe], cp[_C.k_toe]
        else:
            pt, point = heel, heel_point
            contact_x, contact_z, vx, vz = hx, hz, hvx, hvz
            b, k = (cp[_C.b_heel], cp[_C.k_heel]) if phase == HEEL_STRIKE else (cp[_C.b_stance], cp[_C.k_stance])
        if z0 > cp[_C.top_z]:
            # no surface rises above the treadmill's top (the cam's dwell), so neither can a contact point it
            # carries: a plan that climbs past it (the default's toe-off, 1 cm higher) is held there
            z0, z0d, z0dd = cp[_C.top_z], 0.0, 0.0
        # eq. (11): u = M_x (x0_ddot + B e_dot + K e) + C_x + G_x, e = x0 - x (eq. 12)
        ax = x0dd + b * (x0d - vx) + k * (x0 - contact_x)
        az = z0dd + b * (z0d - vz) + k * (z0 - contact_z)
        terms = cartesian_at(kin, point, pt, qd1, qd2, leg, fixed, cp[_C.sigma_threshold], cp[_C.damping_max])
        fx, fz, _ = force_of_terms(terms, ax, az, cp[_C.mass_cap])
        c, s = math.cos(cp[_C.inclination]), math.sin(cp[_C.inclination])
        fzt = -s * fx + c * fz  # eq. (14)'s vertical row: what the cam must make (the belt's is below)
        # eq. (15): with the foot on the belt without slipping (the seed's assumption) the contact point's x velocity
        # is the belt's, so the law's x acceleration is realised by integrating it into the belt's speed
        # (while the point is off the belt nothing drags it: the belt matches its speed instead of winding up)
        if contact_z - surface_z <= cp[_C.contact_tolerance]:
            cs[_X.contact_vx] += (c * ax + s * az) * cp[_C.period]
        else:
            cs[_X.contact_vx] = c * vx + s * vz
        belt = -cs[_X.contact_vx]
        # the treadmill can only push: a pull the law asks for (reported as asked) becomes the preload that keeps
        # the surface on the contact point
        a_s = z0dd + b * (z0d - surface_vz) + k * (z0 - surface_z)  # the same impedance on the treadmill's surface
        want = max(fzt, cp[_C.preload])
        lift = (want + m * (g + a_s) - cp[_C.treadmill_damping] * (surface_vz - vz)
                + cp[_C.force_gain] * (want - load))
        torque = -lift * f1  # eq. (18)
        if abs(f1) > 1e-3:  # the cam's own inertia, carried where the flank can move the treadmill
            torque += cp[_C.cam_inertia] * -(z0dd + f2 * theta_rate * theta_rate) / f1
        target_x, target_z = x0, z0

    asked_torque, asked_belt = torque, belt
    limit = cp[_C.cam_torque_limit]
    torque = min(max(torque, -limit), limit)
    if abs(theta_rate) >= cp[_C.cam_speed_limit] and torque * theta_rate > 0.0:
        torque = 0.0  # the motor at its top speed cannot speed up further
    belt = min(max(belt, -cp[_C.belt_speed_limit]), cp[_C.belt_speed_limit])
    cs[_X.last_cam_rate] = theta_rate
    return (torque, belt, asked_torque, asked_belt, target_x, target_z, contact_x, contact_z, fx, fz, ended)
