"""The force a stance plan needs (cogait.devices.skywalker.feasibility): the inverse dynamics checked by running
the forward dynamics under that force, and the seed's plan's pull (SEED-NOTES 002)."""

from __future__ import annotations

import numpy as np

from cogait.devices.skywalker.config import DEFAULT_GEOMETRY, STANCES
from cogait.devices.skywalker.feasibility import stance_forces
from cogait.devices.skywalker.planner import StanceShape, stance_path
from cogait.models import offset_link as ol
from cogait.models.cartesian import force_to_torques
from cogait.models.link_point import jacobian, point_acceleration, point_inverse_kinematics


def test_the_needed_force_gives_the_plans_acceleration_through_the_forward_dynamics():
    """At points along the default stance, the force found is the one whose torques J^T F, through the leg's
    forward dynamics, give the heel the plan's acceleration (to 1e-9 m/s^2)."""
    leg = ol.table2_leg(DEFAULT_GEOMETRY.foot)
    plan = STANCES["default"].plan(0.0, 0.34, DEFAULT_GEOMETRY.strike_z_m)
    needed = stance_forces(plan, leg.params, leg.heel, leg.toe, samples=21)
    for t, (fx, fz) in zip(needed.t_s, needed.force_n, strict=True):
        x, z, vx, vz, ax, az = stance_path(plan, np.array([t]))[0]
        q1, q2, ok = point_inverse_kinematics(x, z, 1.0, leg.heel)
        assert ok
        qd = np.linalg.solve(jacobian(np.array([q1, q2]), leg.heel), [vx, vz])
        tau = force_to_torques(q1, q2, fx, fz, leg.heel)
        qdd = ol.forward_dynamics(q1, q2, qd[0], qd[1], tau[0], tau[1], leg.params)
        got = point_acceleration(q1, q2, qd[0], qd[1], qdd[0], qdd[1], leg.heel)
        np.testing.assert_allclose(got, (ax, az), atol=1e-9)


def test_the_default_stance_needs_a_push_from_a_bent_knee_and_the_seeds_a_pull():
    """From a heel strike 0.34 m ahead (the knee bent 25 deg) the default stance needs the treadmill to push all
    along the heel's part, the belt's drag inside a 0.8 friction cone; from the cycle's landing 0.39 m ahead (the
    knee bent about 15 deg) it needs a pull at its start (the heel near the end of its reach, taken back at once:
    the least normal force the closed loop asks); Table 2's stance (1.25 m/s from x_h = 0.5 to x_t = -0.5, 0.10 m
    rise) from a hip 0.05 m lower than its origin needs a pull (SEED-NOTES 002 reports -431 N for its leg)."""
    leg = ol.table2_leg(DEFAULT_GEOMETRY.foot)
    bent = stance_forces(STANCES["default"].plan(0.0, 0.34, DEFAULT_GEOMETRY.strike_z_m), leg.params, leg.heel,
                         leg.toe)
    heel_part = bent.toe_above_heel_m > 0.0
    assert bent.reachable.all() and np.all(bent.force_n[heel_part, 1] > 0.0)
    assert np.all(np.abs(bent.force_n[heel_part, 0]) <= 0.8 * bent.force_n[heel_part, 1])
    landing = stance_forces(STANCES["default"].plan(0.0, 0.39, DEFAULT_GEOMETRY.strike_z_m), leg.params, leg.heel,
                            leg.toe)
    assert landing.force_n[0, 1] < 0.0 < np.min(landing.force_n[landing.t_s > 0.05, 1][:100])
    seed = ol.table2_leg()
    paper = StanceShape(mid_rise_m=-0.05, toe_off_rise_m=0.10, toe_off_x_m=-0.5, stance_s=0.8).plan(0.0, 0.5, -0.85)
    assert stance_forces(paper, seed.params, seed.heel, seed.toe).min_normal_n < 0.0
