"""The zero-moment point of a walking pattern from the motion of all seven links, its support polygon, and eq. (6)'s
criterion J (seed 001, section II-B).

**ZMP.** With the ground at z = 0 and each link i of mass m_i at its centre (x_i, z_i), turning at phi_i with
inertia I_i, the point on the ground about which gravity and the links' inertial forces have no moment is

    x_zmp = [sum m_i (z_i'' + g) x_i - sum m_i x_i'' z_i + sum I_i phi_i''] / sum m_i (z_i'' + g),

Vukobratovic's definition for a planar multibody. The angles phi_i turn counter-clockwise in the x-z plane (a
thigh swinging forward, a toe rising: the chain's convention), so the links' spin enters with a plus: the
textbooks' -I theta'' is for the angle about the lateral axis y, which turns the other way. (Written with the
minus, the ZMP was 6 mm off on the nominal step; the compiled walk's ZMP from the root's inverse dynamics holds
this one to it, tests/test_exoskeleton_walk.py.) The accelerations are central differences of the pose sampled
every ``dt`` (second order; one-sided at the step's ends).

**Support polygon** (a segment in the sagittal plane): the foot points on the ground, the heel and the toe of a
flat foot, the toe of a foot rolling onto it, the heel of a foot landing on it. In single support it is the
stance foot's heel-to-toe; in double support from the rear foot's toe to the front foot's heel (toe once flat).
d_ZMP is the distance from the ZMP to the polygon's centre; the margin is the distance to its nearer edge
(negative outside).

**J** (eq. 6) is the mean of d_ZMP^2 over the step's samples; where the legs' inverse kinematics has no solution
the seed sets J = 0 (:func:`criterion` reports it as not feasible instead, and the optimisers decide).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cogait.devices.exoskeleton.body import Biped
from cogait.devices.exoskeleton.pattern import PatternShape, Pose, hip_x_path, legs_knees, plan_step, step_pose
from cogait.units import GRAVITY_M_S2

#: how close to the ground a foot point counts as on it [m]
ON_GROUND_M = 1e-6
#: link_states' links that (x_ed, x_sd) move (the trunk, the thighs, the shanks) and those they do not (the feet)
MOVED, FEET = [0, 1, 2, 4, 5], [3, 6]


@dataclass(frozen=True)
class ZmpTrace:
    """Over a step's samples: the time [s], the ZMP's x [m], the support polygon's ends [m], the margin [m],
    d_ZMP [m], whether the pose was reachable."""

    t: np.ndarray
    zmp_x: np.ndarray
    support: np.ndarray
    margin: np.ndarray
    distance: np.ndarray
    reachable: np.ndarray


def _rotate(angle, x, z):
    s, c = np.sin(angle), np.cos(angle)
    return c * x - s * z, s * x + c * z


def sole_point(ankle: np.ndarray, sole, forward: float, biped: Biped) -> tuple[np.ndarray, np.ndarray]:
    """(x, z) [m] of the sole's point ``forward`` of the ankle (negative: behind it), the foot at ``sole`` [rad]."""
    dx, dz = _rotate(sole, forward, -biped.foot.ankle_height_m)
    return ankle[..., 0] + dx, ankle[..., 1] + dz


def link_states(pose: Pose, biped: Biped, trunk_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(masses (7,), inertias (7,), centres (n, 7, 2) and absolute angles (n, 7)): trunk, then per leg (swing,
    stance) thigh, shank, foot."""
    n = len(pose.t)
    th, sh, f, tr = biped.thigh, biped.shank, biped.foot, biped.trunk
    masses = np.array([tr.mass_kg, th.mass_kg, sh.mass_kg, f.mass_kg, th.mass_kg, sh.mass_kg, f.mass_kg])
    inertias = np.array([tr.inertia_com_kgm2, th.inertia_com_kgm2, sh.inertia_com_kgm2, f.inertia_com_kgm2,
                         th.inertia_com_kgm2, sh.inertia_com_kgm2, f.inertia_com_kgm2])
    centres = np.empty((n, 7, 2))
    angles = np.empty((n, 7))
    hip = pose.hip
    up = np.array([math.sin(trunk_rad), math.cos(trunk_rad)])
    centres[:, 0] = hip + tr.com_from_proximal_m * up
    angles[:, 0] = trunk_rad
    for leg in range(2):
        knee, ankle, sole = pose.knees[:, leg], pose.ankles[:, leg], pose.soles[:, leg]
        k = 1 + 3 * leg
        for link, top, bottom, seg in ((k, hip, knee, th), (k + 1, knee, ankle, sh)):
            d = bottom - top
            centres[:, link] = top + seg.com_from_proximal_m / seg.length_m * d
            angles[:, link] = np.arctan2(d[:, 0], -d[:, 1])
        cx, cz = _rotate(sole, f.com_from_heel_m - f.heel_behind_ankle_m, f.com_height_m - f.ankle_height_m)
        centres[:, k + 2, 0], centres[:, k + 2, 1] = ankle[:, 0] + cx, ankle[:, 1] + cz
        angles[:, k + 2] = sole
    return masses, inertias, centres, angles


def second_difference(samples: int, dt: float) -> np.ndarray:
    """The matrix (samples, samples) of the ZMP's accelerations: the second-order central difference applied twice
    (one-sided at the ends), as np.gradient does it, written once for many calls."""
    first = np.gradient(np.eye(samples), dt, axis=0, edge_order=2)
    return first @ first


def zmp_sums(masses, inertias, centres, angles, dt: float, gravity: float = GRAVITY_M_S2,
             difference: np.ndarray | None = None):
    """The ZMP's numerator and denominator (the module docstring's sums) over the links given, per sample: the
    moment about the origin [N m] and the weight with the vertical inertial forces [N]. ``difference`` is
    :func:`second_difference`'s matrix where the caller keeps one."""
    if difference is None:
        acc = np.gradient(np.gradient(centres, dt, axis=0, edge_order=2), dt, axis=0, edge_order=2)
        ang_acc = np.gradient(np.gradient(angles, dt, axis=0, edge_order=2), dt, axis=0, edge_order=2)
    else:
        acc = np.tensordot(difference, centres, axes=1)
        ang_acc = difference @ angles
    weight = masses * (acc[:, :, 1] + gravity)
    moment = weight * centres[:, :, 0] - masses * acc[:, :, 0] * centres[:, :, 1] + inertias * ang_acc
    return moment.sum(axis=1), weight.sum(axis=1)


def zmp_x(pose: Pose, biped: Biped, dt: float, trunk_rad: float = 0.0, gravity: float = GRAVITY_M_S2) -> np.ndarray:
    """The ZMP's x [m] at each of ``pose``'s samples (``dt`` [s] apart)."""
    moment, weight = zmp_sums(*link_states(pose, biped, trunk_rad), dt, gravity)
    return moment / weight


def foot_contacts(pose: Pose, biped: Biped) -> tuple[np.ndarray, np.ndarray]:
    """(lowest, highest) x [m] of the foot points on the ground at each sample: the support polygon's ends."""
    f = biped.foot
    lo = np.full(len(pose.t), np.inf)
    hi = np.full(len(pose.t), -np.inf)
    for leg in range(2):
        ankle, sole = pose.ankles[:, leg], pose.soles[:, leg]
        for forward in (-f.heel_behind_ankle_m, f.length_m - f.heel_behind_ankle_m):
            x, z = sole_point(ankle, sole, forward, biped)
            on = z <= ON_GROUND_M
            lo = np.where(on, np.minimum(lo, x), lo)
            hi = np.where(on, np.maximum(hi, x), hi)
    return lo, hi


def trace(pose: Pose, biped: Biped, dt: float, trunk_rad: float = 0.0) -> ZmpTrace:
    """The ZMP against its support polygon over ``pose``."""
    x = zmp_x(pose, biped, dt, trunk_rad)
    lo, hi = foot_contacts(pose, biped)
    margin = np.minimum(x - lo, hi - x)
    return ZmpTrace(pose.t, x, np.stack([lo, hi], axis=-1), margin, np.abs(x - 0.5 * (lo + hi)), pose.reachable)


@dataclass(frozen=True)
class Criterion:
    """Eq. (6) at one (x_ed, x_sd): J [m^2] (the mean of d_ZMP^2; the seed's 0 where infeasible), whether every
    sample's pose is reachable, and the least ZMP margin [m]."""

    J: float
    feasible: bool
    margin_min_m: float


class StepFamily:
    """The steps of one D_s, T_c and shape over the hip's (x_ed, x_sd), sampled at ``samples`` points: the feet's
    paths and the hip's height do not depend on (x_ed, x_sd), and the hip's x is eq. (5)'s spline through values
    linear in them, so it is linear in them too, x_hip = a + x_ed b + x_sd c. Built once (one plan), each J is
    then a few vector operations: what the search evaluates dozens of times a step."""

    def __init__(self, step_length_m: float, step_period_s: float, biped: Biped, shape: PatternShape | None = None,
                 samples: int = 90):
        self.shape = PatternShape() if shape is None else shape
        self.biped = biped
        self.dt = step_period_s / samples
        t = np.arange(samples) * self.dt
        base = plan_step(step_length_m, step_period_s, 0.0, 0.0, biped, self.shape)
        self.pose = step_pose(base, biped, t)
        # what (x_ed, x_sd) do not move: the support polygon, and the feet's share of the ZMP's sums
        self.support = np.stack(foot_contacts(self.pose, biped), axis=-1)
        masses, inertias, centres, angles = link_states(self.pose, biped, self.shape.trunk_rad)
        self.feet_sums = zmp_sums(masses[FEET], inertias[FEET], centres[:, FEET], angles[:, FEET], self.dt)
        self.difference = second_difference(samples, self.dt)
        self.hip_x = base.hip_x(t)
        td = base.double_support_s
        self.per_x_ed = hip_x_path(step_length_m, step_period_s, td, 1.0, 0.0)(t) - self.hip_x
        self.per_x_sd = hip_x_path(step_length_m, step_period_s, td, 0.0, 1.0)(t) - self.hip_x

    def pose_at(self, x_ed: float, x_sd: float) -> Pose:
        """The step's pose with the hip's (x_ed, x_sd)."""
        base = self.pose
        hip = base.hip.copy()
        hip[:, 0] = self.hip_x + x_ed * self.per_x_ed + x_sd * self.per_x_sd
        knees, reachable = legs_knees(hip, base.ankles, self.biped)
        return Pose(base.t, hip, base.ankles, base.soles, knees, reachable)

    def criterion(self, x_ed: float, x_sd: float) -> Criterion:
        """Eq. (6)'s J at (x_ed, x_sd) (:class:`Criterion`)."""
        return self.residuals(x_ed, x_sd)[1]

    def residuals(self, x_ed: float, x_sd: float) -> tuple[np.ndarray | None, Criterion]:
        """J's residuals r (n,) [m], J = |r|^2 (the ZMP's signed offsets from the support's centre over sqrt n: J is
        a mean of squares, smooth where the distance is not), and the criterion; r is None where no pattern
        exists."""
        pose = self.pose_at(x_ed, x_sd)
        if not pose.reachable.all():
            return None, Criterion(0.0, False, -math.inf)
        masses, inertias, centres, angles = link_states(pose, self.biped, self.shape.trunk_rad)
        moment, weight = zmp_sums(masses[MOVED], inertias[MOVED], centres[:, MOVED], angles[:, MOVED], self.dt,
                                  difference=self.difference)
        x = (moment + self.feet_sums[0]) / (weight + self.feet_sums[1])
        lo, hi = self.support[:, 0], self.support[:, 1]
        offset = x - 0.5 * (lo + hi)
        return offset / math.sqrt(len(x)), Criterion(float(np.mean(offset ** 2)), True,
                                                     float(np.min(np.minimum(x - lo, hi - x))))


def criterion(step_length_m: float, step_period_s: float, x_ed: float, x_sd: float, biped: Biped,
              shape: PatternShape | None = None, samples: int = 90) -> Criterion:
    """J of eq. (6) over ``samples`` points of the step with (x_ed, x_sd) (the default :class:`PatternShape`
    unless given)."""
    return StepFamily(step_length_m, step_period_s, biped, shape, samples).criterion(x_ed, x_sd)
