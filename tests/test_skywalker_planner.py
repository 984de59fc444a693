"""The Skywalker's stance plan (cogait.devices.skywalker.planner): eq. (5)'s coefficients against eq. (4)'s boundary
conditions solved independently, the targets' derivatives, the seed's Table 2 path as SEED-NOTES describes it."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.devices.skywalker.planner import (
    MIN_SPEED_M_S,
    PLAN,
    StanceShape,
    quartic_coefficients,
    stance_path,
    stance_target,
)
from cogait.errors import ConfigError

#: Table 2's heights below the hip (the seed's y, downward), its toe-off point's x, its stance's duration and speed
Y_H, Y_S0, Y_T, X_T, T_F, GAMMA = 0.90, 0.95, 0.80, -0.50, 0.80, 1.25


@pytest.mark.parametrize(("z_h", "z_s0", "z_t", "t_f"), [(-Y_H, -Y_S0, -Y_T, T_F), (0.0, -0.02, 0.05, 0.6),
                                                         (1.0, 1.0, 1.0, 1.3), (0.3, 0.1, -0.2, 0.45)])
def test_eq5_is_the_quartic_through_eq4s_five_conditions(z_h, z_s0, z_t, t_f):
    """Eq. (5)'s a0..a4 equal the solution of eq. (4)'s linear system (values at 0, t_f/2, t_f; no slope at the
    ends), solved here with numpy, for several heights and durations."""
    rows = [[1, 0, 0, 0, 0], [1, t_f / 2, (t_f / 2) ** 2, (t_f / 2) ** 3, (t_f / 2) ** 4],
            [1, t_f, t_f ** 2, t_f ** 3, t_f ** 4], [0, 1, 0, 0, 0], [0, 1, 2 * t_f, 3 * t_f ** 2, 4 * t_f ** 3]]
    solved = np.linalg.solve(np.array(rows, dtype=float), [z_h, z_s0, z_t, 0.0, 0.0])
    np.testing.assert_allclose(quartic_coefficients(z_h, z_s0, z_t, t_f), solved, rtol=1e-12, atol=1e-12)


def test_the_plan_meets_every_boundary_condition_of_eq4_and_eq1():
    """The packed plan's target: z(0) = z_h, z(t_f/2) = z_s0, z(t_f) = z_t, z'(0+) = z'(t_f-) = 0, and x = x_h -
    gamma t with x' = -gamma inside the stance (eq. 1, the heel going back with the belt), ending at x_t (eq. 2:
    gamma = |x_t - x_h| / t_f, Table 2's 1.25 m/s from x_h = 0.5)."""
    shape = StanceShape(mid_rise_m=Y_H - Y_S0, toe_off_rise_m=Y_H - Y_T, toe_off_x_m=X_T, stance_s=T_F)
    assert shape.speed_m_s(0.5) == pytest.approx(GAMMA) and shape.stride_m(0.5) == pytest.approx(1.0)
    plan = shape.plan(t0=2.0, x_h=0.5, z_h=-Y_H)
    eps = 1e-9
    x0, z0, *_ = stance_target(2.0, plan)
    _, zm, *_ = stance_target(2.0 + T_F / 2, plan)
    xf, zf, *_ = stance_target(2.0 + T_F, plan)
    assert (x0, z0) == pytest.approx((0.5, -Y_H), abs=1e-12)
    assert zm == pytest.approx(-Y_S0, abs=1e-12) and zf == pytest.approx(-Y_T, abs=1e-12)
    assert xf == pytest.approx(X_T, abs=1e-12)
    assert stance_target(2.0 + eps, plan)[3] == pytest.approx(0.0, abs=1e-6)
    assert stance_target(2.0 + T_F - eps, plan)[3] == pytest.approx(0.0, abs=1e-6)
    assert stance_target(2.3, plan)[2] == pytest.approx(-GAMMA, abs=1e-12)


@pytest.mark.parametrize("x_h", [0.2, 0.35, 0.5])
def test_every_stance_ends_at_the_same_toe_off_point_wherever_the_heel_landed(x_h):
    """P_t is fixed (eq. 2 with t_f fixed: gamma follows from the landing), so the swing that follows starts from
    the same place each stride; a heel landing behind P_t still goes back, at the planner's least speed."""
    shape = StanceShape(toe_off_x_m=-0.3, stance_s=0.8)
    plan = shape.plan(t0=0.0, x_h=x_h, z_h=-0.9)
    assert stance_target(0.8, plan)[0] == pytest.approx(-0.3, abs=1e-12)
    assert shape.speed_m_s(-0.35) == pytest.approx(MIN_SPEED_M_S)


def test_velocity_and_acceleration_are_the_positions_derivatives():
    """Inside the stance the target's velocity and acceleration equal central differences of its position."""
    plan = StanceShape().plan(t0=0.0, x_h=0.5, z_h=-0.9)
    t = np.linspace(0.01, 0.79, 40)
    h = 1e-5
    path, ahead, behind = stance_path(plan, t), stance_path(plan, t + h), stance_path(plan, t - h)
    np.testing.assert_allclose(path[:, 2:4], (ahead[:, :2] - behind[:, :2]) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(path[:, 4:6], (ahead[:, 2:4] - behind[:, 2:4]) / (2 * h), atol=1e-4)


def test_before_and_after_the_stance_the_target_is_the_heel_strike_and_the_toe_off_point_at_rest():
    """Eq. (10): P_h before the stance starts, P_t = the plan's end from t_f on, neither moving."""
    plan = StanceShape().plan(t0=1.0, x_h=0.5, z_h=-0.9)
    before, after, end = stance_target(0.5, plan), stance_target(5.0, plan), stance_target(1.8, plan)
    assert before == pytest.approx((0.5, -0.9, 0, 0, 0, 0))
    assert after[:2] == pytest.approx(end[:2]) and after[2:] == (0.0, 0.0, 0.0, 0.0)


def test_table2s_path_bottoms_early_and_not_at_mid_stance():
    """With Table 2 the quartic's lowest point is near 0.957 m below the hip early in stance, not y_s0 at t_f/2
    (SEED-NOTES 002), and it ends 0.10 m above the heel-strike level."""
    shape = StanceShape(mid_rise_m=Y_H - Y_S0, toe_off_rise_m=Y_H - Y_T, toe_off_x_m=X_T, stance_s=T_F)
    plan = shape.plan(t0=0.0, x_h=0.5, z_h=-Y_H)
    t = np.linspace(0.0, T_F, 8001)
    z = stance_path(plan, t)[:, 1]
    assert -z.min() == pytest.approx(0.957, abs=0.001) and t[np.argmin(z)] < T_F / 2
    assert z[-1] - z[0] == pytest.approx(0.10, abs=1e-12)


def test_the_plans_layout_names_every_field():
    """The packed plan is PLAN's size, every field named with a unit."""
    plan = StanceShape().plan(t0=0.0, x_h=0.5, z_h=-0.9)
    assert plan.shape == (PLAN.size,) and all(PLAN.units)


@pytest.mark.parametrize(("field", "value"), [("toe_off_x_m", 3.0), ("stance_s", -0.8)])
def test_a_bad_stance_is_refused_with_its_field(field, value):
    """A toe-off point out of any leg's reach or a non-positive duration: ConfigError naming the field."""
    with pytest.raises(ConfigError, match=field):
        StanceShape(**{field: value})
