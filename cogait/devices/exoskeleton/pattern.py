"""The walking pattern of seed 001, section II (after Huang et al. 2001): the swing foot's and the hip's
trajectories through their constraint points, interpolated by splines, and the legs' inverse kinematics.

**Step k** runs from t = k T_c, when the rear foot's heel lifts, to (k+1) T_c, when that foot's heel strikes ahead.
Double support is its first T_d (the issue's 20 % of the cycle); the swing foot's own trajectory spans k T_c to
(k+1) T_c + T_d: rolling onto its toe, swinging, landing on its heel and rolling flat (eqs. 1-3). The other foot
stands flat at (k+1) D_s from k T_c + T_d on, after rolling flat from its own heel strike.

Readings chosen here (SEED-NOTES 001), each a field of :class:`PatternShape`:

- **l_af is the ankle-to-toe distance** (eq. 2 rotates the rear foot about its toe by q_b: the ankle moves by
  l_an sin q_b + l_af (1 - cos q_b) only if l_af reaches the toe); the text's "heel-ankle" is l_ab's role.
- **The hip's highest point is at mid single support**, k T_c + 0.5 (T_c + T_d); eq. (4) prints 0.5 (T_c - T_d),
  which is inside double support for T_d > T_c / 3 and not the middle of anything (``peak_as_printed`` keeps it).
- **H_hmax** is eq. (8) with |alpha_1| |alpha_2| (issue 20): (1 - x^2)(1 - y^3.2) above D_s = 0.5 (the printed
  product) and (1 - y^3.2) below (the printed alpha_1 = 1, whose product with a negative alpha_2 is negative).
- **H_hmin is not given**: H_hmin = H_hmax - ``hip_dip_m`` (0.04 m by default; the inverse kinematics' domain in
  (x_ed, x_sd) grows from 4 % of the box with no dip to 45 % at 0.06 m, SEED-NOTES).
- Eq. (1)'s signs: the foot's angle to the ground is q_b toes down at lift-off and q_f toes up at landing; here a
  foot's angle is its sole's counter-clockwise angle, so lift-off is -q_b and landing +q_f.

The splines are scipy's piecewise polynomials, built by cogait.devices.exoskeleton.splines: the swing ankle's x and
z are cubics clamped by the rolls' slopes at their ends, the sole's angle is quintic pieces that start and end at
rest where the seed's pattern has the foot flat, and the hip's x and z are periodic cubics (its x repeats every step
shifted by D_s). Lengths [m], times [s], angles [rad]; x forward, z up, the ground at z = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PPoly

from cogait.devices.exoskeleton.body import Biped
from cogait.devices.exoskeleton.splines import clamped_cubic, periodic_cubic, quintic_pieces
from cogait.errors import ConfigError, check_positive, check_range

#: how the hip's highest point is set (PatternShape.hip_height)
HIP_HEIGHTS = ("empirical", "nominal")
#: the seed's nominal gait (D_s [m], T_c [s]), whose H_hmax the "nominal" height keeps
NOMINAL_GAIT = (0.5, 0.9)


@dataclass(frozen=True)
class PatternShape:
    """The pattern's shape apart from D_s and T_c: the double support's share of the step, the time of the swing
    ankle's highest point as a share of the step and that point's place (ahead of the step's start, as a share of
    D_s) and height (a share of D_s); the foot's angles at lift-off and landing; the hip's dip below H_hmax; the
    trunk's angle from upright; the reading of eq. (4)'s peak; how much of the double support each end overlaps
    (``overlap_share`` of T_d: the rear heel stays down that long after the front heel strikes, and the front foot
    is flat that long before the rear toe lifts; 0 is the seed's timing, where both happen at one instant and the
    support polygons before and after share a single point); the hip's highest point H_hmax, by eqs. (8)-(10)
    ("empirical", the seed's Fig. 5) or the nominal gait's for every step ("nominal", its Fig. 4: the seed's
    study without the relation). Ratios after the public re-implementation in
    shared data (T_d 0.2 T_c, T_m 0.45 T_c, L_ao 0.43 D_s, H_ao 0.27 D_s, q_b = q_f = 0.2 rad)."""

    double_support_share: float = 0.2
    peak_time_share: float = 0.45
    peak_ahead_share: float = 0.43
    peak_height_share: float = 0.27
    lift_off_rad: float = 0.2
    landing_rad: float = 0.2
    hip_dip_m: float = 0.04
    trunk_rad: float = 0.0
    peak_as_printed: bool = False
    overlap_share: float = 0.35
    hip_height: str = "empirical"

    def __post_init__(self):
        check_range("double_support_share", self.double_support_share, 0.01, 0.5, "1")
        check_range("peak_time_share", self.peak_time_share, self.double_support_share + 0.01, 0.99, "1")
        check_range("peak_ahead_share", self.peak_ahead_share, 0.0, 2.0, "1")
        check_range("peak_height_share", self.peak_height_share, 0.0, 1.0, "1")
        check_range("lift_off_rad", self.lift_off_rad, 0.0, 1.0, "rad")
        check_range("landing_rad", self.landing_rad, 0.0, 1.0, "rad")
        check_range("hip_dip_m", self.hip_dip_m, 0.0, 0.2, "m")
        check_range("trunk_rad", self.trunk_rad, -0.5, 0.5, "rad")
        check_range("overlap_share", self.overlap_share, 0.0, 0.45, "1")
        if self.hip_height not in HIP_HEIGHTS:
            raise ConfigError("hip_height", self.hip_height, f"one of {', '.join(HIP_HEIGHTS)}")
        if self.peak_as_printed and self.double_support_share >= 0.49:
            # eq. (4)'s printed peak 0.5 (T_c - T_d) must come after the lowest point, mid double support (T_d / 2)
            raise ConfigError("double_support_share", self.double_support_share,
                              "under 0.49 with peak_as_printed (the hip's peak after its lowest point)", "1")


def hip_height_max(step_length_m: float, step_period_s: float, biped: Biped) -> float:
    """H_hmax of eqs. (8)-(10), read as base |alpha_1| |alpha_2| (see the module docstring) [m]."""
    legs = biped.thigh.length_m + biped.shank.length_m
    if step_length_m / 2.0 >= legs:
        raise ConfigError("Ds", step_length_m, f"< {2.0 * legs:.3f} (twice the leg)", "m")
    base = math.sqrt(legs ** 2 - (step_length_m / 2.0) ** 2) + biped.foot.ankle_height_m
    x = (step_length_m - 0.5) / 0.5
    alpha1 = x * x - 1.0 if step_length_m - 0.5 > 0.0 else 1.0
    alpha2 = (abs(step_period_s - 0.9) / 0.9) ** 3.2 - 1.0
    return base * abs(alpha1) * abs(alpha2)


@dataclass(frozen=True)
class Step:
    """One step's trajectories (step 0: from t = 0; step k is step 0 shifted by k T_c and k D_s): the swing
    ankle's x, z and sole angle as splines over [0, T_c + T_d], the hip's x and z over [0, T_c], and the numbers
    that made them."""

    step_length_m: float
    step_period_s: float
    double_support_s: float
    x_ed: float
    x_sd: float
    hip_min_m: float
    hip_max_m: float
    foot: FootPath
    # the hip's paths, each called as f(t, nu) (transition.transition_step puts OffsetPaths in their place)
    hip_x: DriftingSpline
    hip_z: PPoly
    knots_s: np.ndarray


def hip_x_path(step_length_m: float, step_period_s: float, double_support_s: float, x_ed: float,
               x_sd: float) -> DriftingSpline:
    """Eq. (5): the hip's x, x_ed ahead of the rear ankle at 0, x_sd behind the front one at T_d, D_s further on at
    T_c, drifting D_s every T_c."""
    ds, tc, td = step_length_m, step_period_s, double_support_s
    return DriftingSpline([0.0, td, tc], [x_ed, ds - x_sd, ds + x_ed], ds / tc)


def plan_step(step_length_m: float, step_period_s: float, x_ed: float, x_sd: float, biped: Biped,
              shape: PatternShape = PatternShape(), rear_start_m: float = 0.0) -> Step:
    """The step of length D_s [m] and period T_c [s] with the hip x_ed ahead of the rear ankle as it begins and x_sd
    behind the front ankle as single support begins (eq. 5), on level ground. The rear foot starts flat at
    ``rear_start_m`` (0 in a steady walk; D_s less the last step's length where the length changes: transition.py),
    the front foot stands at D_s and the swing foot lands at 2 D_s."""
    check_positive("Ds", step_length_m, "m")
    check_range("Tc", step_period_s, 0.2, 5.0, "s")
    ds, tc = step_length_m, step_period_s
    td, tm = shape.double_support_share * tc, shape.peak_time_share * tc
    foot = biped.foot
    l_an, l_ab, l_af = foot.ankle_height_m, foot.heel_behind_ankle_m, foot.length_m - foot.heel_behind_ankle_m
    qb, qf = shape.lift_off_rad, shape.landing_rad
    # eqs. (1)-(3): the swing foot from flat at 0 D_s to flat at 2 D_s (h_gs = h_ge = 0, q_gs = q_ge = 0)
    t = np.array([0.0, td, tm, tc, tc + td])
    x = np.array([rear_start_m, rear_start_m + l_an * math.sin(qb) + l_af * (1.0 - math.cos(qb)),
                  shape.peak_ahead_share * ds,
                  2.0 * ds - l_an * math.sin(qf) - l_ab * (1.0 - math.cos(qf)), 2.0 * ds])
    z = np.array([l_an, l_af * math.sin(qb) + l_an * math.cos(qb), shape.peak_height_share * ds + l_an,
                  l_ab * math.sin(qf) + l_an * math.cos(qf), l_an])
    if not np.all(np.diff(x) > 0.0):
        raise ConfigError("peak_ahead_share", shape.peak_ahead_share,
                          "a peak between the lift-off and the landing points", "1")
    foot_path = FootPath(t, x, z, qb, qf, l_an, l_ab, l_af, shape.overlap_share * td)
    hip_x = hip_x_path(ds, tc, td, x_ed, x_sd)
    h_max = hip_height_max(ds, tc, biped) if shape.hip_height == "empirical" else hip_height_max(
        *NOMINAL_GAIT, biped)
    h_min = h_max - shape.hip_dip_m
    peak = 0.5 * (tc - td) if shape.peak_as_printed else 0.5 * (tc + td)
    # eq. (4): lowest at mid double support, highest at mid single support (or as printed), periodic over T_c
    lows = 0.5 * td
    hip_z = periodic_cubic([lows, peak, lows + tc], [h_min, h_max, h_min])
    return Step(ds, tc, td, x_ed, x_sd, h_min, h_max, foot_path, hip_x, hip_z, t)


class FootPath:
    """The swing foot over [0, T_c + T_d] through eqs. (1)-(3)'s five points: while it rolls (on its toe up to T_d,
    on its heel from T_c) its ankle turns rigidly about that point, so the foot neither slips nor sinks, by the
    sole's angle (through 0, -q_b, q_f, 0, at rest to its second derivative where it starts and ends, flat for
    ``hold`` s at both ends: the heel lifts
    ``hold`` after the other foot's heel has struck, and the foot is flat ``hold`` before the other's toe lifts); in
    swing the ankle's x and z are cubic splines through the lift-off point, the highest point and the landing
    point, their end slopes the rolls' own (the path is continuous with its velocity)."""

    def __init__(self, t, x, z, qb, qf, l_an, l_ab, l_af, hold=0.0):
        self.t = np.asarray(t, dtype=float)
        self.hold = hold
        # the clamped cubic through the four angles, then quintic pieces that keep its value, slope and curvature at
        # the inner knots and end at rest to the second derivative: a roll that starts with a jump in angular
        # acceleration jerks the ZMP for an instant as the heel lifts
        knots = [self.t[0] + hold, self.t[1], self.t[3], self.t[4] - hold]
        cubic = clamped_cubic(knots, [0.0, -qb, qf, 0.0], 0.0, 0.0)
        inner = np.stack([cubic(knots[1:3], nu) for nu in range(3)], axis=1)
        self._angle = quintic_pieces(knots, [[0.0, 0.0, 0.0], *inner, [0.0, 0.0, 0.0]])
        self.toe = np.array([x[0] + l_af, 0.0])  # the pivot of the lift-off roll, and its ankle offset
        self.from_toe = np.array([-l_af, l_an])
        self.heel = np.array([x[4] - l_ab, 0.0])  # the pivot of the landing roll
        self.from_heel = np.array([l_ab, l_an])
        t1, t3 = self.t[1], self.t[3]
        v1 = self._roll_velocity(t1, self.from_toe)
        v3 = self._roll_velocity(t3, self.from_heel)
        knots = self.t[1:4]
        self.swing_x = clamped_cubic(knots, x[1:4], v1[0], v3[0])
        self.swing_z = clamped_cubic(knots, z[1:4], v1[1], v3[1])

    def angle(self, t, nu: int = 0):
        """The sole's angle [rad] (or its nu-th derivative) at ``t``: flat before the roll and after the landing."""
        t = np.asarray(t, dtype=float)
        rolling = (t > self.t[0] + self.hold) & (t < self.t[4] - self.hold)
        return np.where(rolling, self._angle(t, nu), 0.0)

    def _roll_velocity(self, t, offset):
        a, rate = float(self.angle(t)), float(self.angle(t, 1))
        s, c = math.sin(a), math.cos(a)
        return rate * np.array([-s * offset[0] - c * offset[1], c * offset[0] - s * offset[1]])

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ankle x, ankle z, sole angle) at times ``t`` (clipped to the path's span)."""
        t = np.clip(np.asarray(t, dtype=float), self.t[0], self.t[-1])
        angle = self.angle(t)
        s, c = np.sin(angle), np.cos(angle)
        x, z = self.swing_x(t), self.swing_z(t)
        for span, pivot, r in ((t <= self.t[1], self.toe, self.from_toe), (t >= self.t[3], self.heel, self.from_heel)):
            x = np.where(span, pivot[0] + c * r[0] - s * r[1], x)
            z = np.where(span, pivot[1] + s * r[0] + c * r[1], z)
        return x, z, angle


class DriftingSpline:
    """A cubic spline through (t, y) that repeats every period t[-1] - t[0] shifted by y[-1] - y[0]: a constant
    ``drift`` [per s] plus a periodic cubic spline, so it is twice differentiable across steps too (the hip's x,
    D_s further on every T_c). Called as a scipy spline: f(t, nu) is the nu-th derivative."""

    def __init__(self, t, y, drift: float):
        t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
        self.drift = drift
        self._periodic = periodic_cubic(t, y - drift * t)

    def __call__(self, t, nu: int = 0):
        t = np.asarray(t, dtype=float)
        base = self.drift * t if nu == 0 else (np.full_like(t, self.drift) if nu == 1 else np.zeros_like(t))
        return base + self._periodic(t, nu)


@dataclass(frozen=True)
class Pose:
    """Where everything is at times t (arrays over t): the hip (x, z); each leg's ankle (x, z), sole angle, knee
    (x, z); whether the legs' inverse kinematics had a solution; which leg stands (the front leg, index 1)."""

    t: np.ndarray
    hip: np.ndarray
    ankles: np.ndarray
    soles: np.ndarray
    knees: np.ndarray
    reachable: np.ndarray


def step_pose(step: Step, biped: Biped, t: np.ndarray) -> Pose:
    """The pose at times ``t`` in [0, T_c) of ``step``: leg 0 swings (from its toe-off to its landing), leg 1 is the
    front foot, landed at D_s at the step before and rolling flat over the double support (the swing foot's
    trajectory of the step before, shifted), then flat."""
    t = np.asarray(t, dtype=float)
    ds, tc = step.step_length_m, step.step_period_s
    hip = np.stack([step.hip_x(t), step.hip_z(t)], axis=-1)
    ankles = np.empty((len(t), 2, 2))
    soles = np.empty((len(t), 2))
    ankles[:, 0, 0], ankles[:, 0, 1], soles[:, 0] = step.foot(t)
    # the front foot: its own landing (the path's last roll, t + T_c) while t < T_d, then flat at D_s
    x, z, angle = step.foot(t + tc)
    ankles[:, 1, 0], ankles[:, 1, 1], soles[:, 1] = x - ds, z, angle
    knees, reachable = legs_knees(hip, ankles, biped)
    return Pose(t, hip, ankles, soles, knees, reachable)


def legs_knees(hip: np.ndarray, ankles: np.ndarray, biped: Biped) -> tuple[np.ndarray, np.ndarray]:
    """Both legs' knees (n, 2, 2) from the hip (n, 2) and the ankles (n, 2, 2), and whether both had a solution."""
    knees = np.empty_like(ankles)
    reachable = np.ones(len(hip), dtype=bool)
    for leg in range(2):
        knees[:, leg], ok = knee_position(hip, ankles[:, leg], biped.thigh.length_m, biped.shank.length_m)
        reachable &= ok
    return knees, reachable


def knee_position(hip: np.ndarray, ankle: np.ndarray, thigh_m: float, shank_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The knee (n, 2) of legs from ``hip`` to ``ankle`` (n, 2) with the knee in front of the hip-ankle line (a
    human knee), and whether each had a solution (the distance within [|l1 - l2|, l1 + l2]); unreachable legs get
    the nearest straight or folded knee."""
    d = ankle - hip
    r = np.hypot(d[:, 0], d[:, 1])
    ok = (r <= thigh_m + shank_m) & (r >= abs(thigh_m - shank_m)) & (r > 0.0)
    rc = np.clip(r, abs(thigh_m - shank_m) + 1e-12, thigh_m + shank_m)
    along = (thigh_m ** 2 - shank_m ** 2 + rc ** 2) / (2.0 * rc)
    off = np.sqrt(np.maximum(thigh_m ** 2 - along ** 2, 0.0))
    ux, uz = d[:, 0] / np.maximum(r, 1e-12), d[:, 1] / np.maximum(r, 1e-12)
    # the line's normal toward +x when the leg hangs down (u = (0, -1) -> n = (1, 0)): n = (-uz, ux)
    knee = np.stack([hip[:, 0] + along * ux - off * uz, hip[:, 1] + along * uz + off * ux], axis=-1)
    return knee, ok
