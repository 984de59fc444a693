"""The Skywalker's gait-phase planner (seed 002, "Planning Algorithm", eqs. 1-5, Fig. 6): where the leg's contact
point should be, phase by phase.

Three virtual points, in cogait's world frame (x forward, z up; the seed's y is -z, see the package docstring):

1. **heel-strike** P_h = (x_h, z_h): placed online, "as soon as the heel is ready to land", at the projection of the
   pre-landing heel onto the treadmill's level: x_h is the heel's x then, z_h the raised treadmill's surface;
2. **stance** from P_h to the desired toe-off point P_t ("the heel-strike position and the desired toe-off position
   as initial and final points"): x_s(t) = x_h - gamma t (eq. 1 with eq. 2's s < 0 read as a backward stride: gamma
   is the speed magnitude, the heel goes back with the belt; SEED-NOTES 002), gamma = |s| / t_f with s = x_t - x_h
   (eq. 2: the stance's duration t_f is fixed, its length follows from where the heel landed), and the quartic
   z_s(t) of eq. 3 through the boundary conditions of eq. 4 (z_s(0) = z_h, z_s(t_f/2) = z_s0, z_s(t_f) = z_t, no
   vertical speed at either end);
3. **toe-off** P_t = (x_t, z_t): a fixed point, "defined in order to provide the required initial conditions for the
   free leg swing phase", held from t_f on. Because it is fixed, every swing starts from the same state whatever the
   last landing was, so the landing point (and with it P_h) settles in one stride; a stance of fixed length instead
   would hand each landing's error to the next swing, amplified (a pendulum released further back swings further
   forward).

The quartic's coefficients (eq. 5) are linear in the three heights, so they hold for z = -y as printed. Note that
z_s0 is the plan's height at mid-stance, not its extreme (SEED-NOTES 002: with Table 2 the path bottoms near
0.957 m below the hip, early in stance, not at t_f/2).

The plan is packed as :data:`PLAN` so that the compiled step evaluates it per sample (:func:`stance_target`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import check_positive, check_range
from cogait.layout import Layout

#: one stance's plan, packed for the compiled step: its start, the quartic in time since heel strike, the speed
PLAN = Layout("stance_plan", [("t0", "s"), ("x_h", "m"), ("speed", "m/s"), ("t_f", "s"),
                              ("a0", "m"), ("a1", "m/s"), ("a2", "m/s^2"), ("a3", "m/s^3"), ("a4", "m/s^4")])
_P = PLAN.ix


@numba.njit(cache=True, nogil=True)
def quartic_coefficients(z_h, z_s0, z_t, t_f):
    """(a0, a1, a2, a3, a4) of eq. (5): the quartic of eq. (3) through the five boundary conditions of eq. (4)
    (t_f > 0: :class:`StanceShape` checks it)."""
    return (z_h, 0.0,
            (-11.0 * z_h + 16.0 * z_s0 - 5.0 * z_t) / t_f ** 2,
            (18.0 * z_h - 32.0 * z_s0 + 14.0 * z_t) / t_f ** 3,
            -(8.0 * z_h - 16.0 * z_s0 + 8.0 * z_t) / t_f ** 4)


#: the slowest stance the planner plans [m/s]: a heel that lands at or behind the toe-off point still goes back
MIN_SPEED_M_S = 0.1


@numba.njit(cache=True, nogil=True)
def stance_speed(x_h, x_t, t_f):
    """gamma = |s| / t_f of eq. (2), s = x_t - x_h [m/s]; at least :data:`MIN_SPEED_M_S`."""
    return max((x_h - x_t) / t_f, MIN_SPEED_M_S)


@numba.njit(cache=True, nogil=True)
def write_plan(out, t0, x_h, z_h, x_t, t_f, mid_rise, toe_off_rise):
    """Write into ``out`` (a :data:`PLAN`-shaped array or a slice of one) the stance that starts at ``t0`` [s] from
    the heel-strike point (``x_h``, ``z_h``) [m] and ends at the toe-off point's ``x_t`` [m] after ``t_f`` [s], its
    mid-stance and toe-off ``mid_rise`` and ``toe_off_rise`` [m] above the heel-strike level: what the controller
    does online at each heel strike."""
    speed = stance_speed(x_h, x_t, t_f)
    a0, a1, a2, a3, a4 = quartic_coefficients(z_h, z_h + mid_rise, z_h + toe_off_rise, t_f)
    out[_P.t0], out[_P.x_h], out[_P.speed], out[_P.t_f] = t0, x_h, speed, t_f
    out[_P.a0], out[_P.a1], out[_P.a2], out[_P.a3], out[_P.a4] = a0, a1, a2, a3, a4


@dataclass(frozen=True)
class StanceShape:
    """The stance's shape: the heights of mid-stance and toe-off above the heel-strike level [m] (Table 2:
    y_s0 - y_h = 0.05 m lower, y_t - y_h = 0.10 m higher: -0.05 and +0.10), the toe-off point's x_t [m] (forward of
    the hip; Table 2: -0.50) and the stance's duration t_f [s]."""

    mid_rise_m: float = -0.05
    toe_off_rise_m: float = 0.10
    toe_off_x_m: float = -0.50
    stance_s: float = 0.8

    def __post_init__(self):
        check_positive("stance_s", self.stance_s, "s")
        check_range("toe_off_x_m", self.toe_off_x_m, -1.0, 1.0, "m")

    def speed_m_s(self, x_h: float) -> float:
        """The contact point's backward speed gamma [m/s] of a stance that starts at ``x_h`` [m] (eq. 2)."""
        return float(stance_speed(x_h, self.toe_off_x_m, self.stance_s))

    def stride_m(self, x_h: float) -> float:
        """The stance's length |s| = gamma t_f (eq. 2) [m] from ``x_h`` [m]."""
        return self.speed_m_s(x_h) * self.stance_s

    def plan(self, t0: float, x_h: float, z_h: float) -> np.ndarray:
        """The packed :data:`PLAN` of a stance that starts at time ``t0`` [s] from the heel-strike point
        (``x_h``, ``z_h``) [m]: the point placed online at the pre-landing heel's projection onto the treadmill."""
        out = PLAN.zeros()
        write_plan(out, t0, x_h, z_h, self.toe_off_x_m, self.stance_s, self.mid_rise_m, self.toe_off_rise_m)
        return out


def heel_strike_point(heel_x_m: float, treadmill_z_m: float) -> tuple[float, float]:
    """P_h: the pre-landing heel projected onto the treadmill's level (the seed's online placement)."""
    return heel_x_m, treadmill_z_m


@numba.njit(cache=True, nogil=True)
def stance_target(t, plan):
    """The contact point's target at time ``t`` [s] on the packed ``plan``: (x, z, x_dot, z_dot, x_ddot, z_ddot)
    in m, m/s, m/s^2. Before the stance it is the heel-strike point, after t_f the toe-off point (eq. 10), each at
    rest; between, eqs. (1) and (3)."""
    tau = min(max(t - plan[_P.t0], 0.0), plan[_P.t_f])
    moving = 0.0 < t - plan[_P.t0] < plan[_P.t_f]
    a1, a2, a3, a4 = plan[_P.a1], plan[_P.a2], plan[_P.a3], plan[_P.a4]
    x = plan[_P.x_h] - plan[_P.speed] * tau
    z = plan[_P.a0] + tau * (a1 + tau * (a2 + tau * (a3 + tau * a4)))
    if not moving:
        return x, z, 0.0, 0.0, 0.0, 0.0
    zd = a1 + tau * (2.0 * a2 + tau * (3.0 * a3 + tau * 4.0 * a4))
    zdd = 2.0 * a2 + tau * (6.0 * a3 + tau * 12.0 * a4)
    return x, z, -plan[_P.speed], zd, 0.0, zdd


def stance_path(plan: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(len(t), 6) targets of :func:`stance_target` at the times ``t`` [s] (figures, tests)."""
    return np.array([stance_target(float(ti), plan) for ti in np.asarray(t, dtype=float)])
