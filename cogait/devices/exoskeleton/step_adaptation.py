"""The exoskeleton's step adaptation by direct dynamics (seed 001, section V, eqs. 19-21) and its virtual patient
(section VI, eq. 22).

**The patient** wants its own gait (D_s, T_c)_pat and pushes toward it through a spring, eq. (22):
tau_pat,act = K (q^d_pat - q^d), at the orthosis's own joints (each leg's hip, knee and ankle: joints.PHYSICAL),
where its cuffs and force sensors are, then taken to the chain's generalised forces. The chain's coordinates would
not do: its q_4 is the swing thigh against the stance thigh, and a patient's step that ends before the
reference's continues into its next step with the legs' roles swapped, which only per-leg joint angles follow.
The five points are aligned in time by default (the patient at the same instant since the step began: a patient
who walks faster is further along), in phase as an option. K is diagonal, fixed from a stated torque, not tuned
to the law: the seed's patient (0.54/0.86 against the nominal 0.5/0.9) pushes each joint, at the point where its
gait differs most under the walk's alignment, with :data:`PATIENT_TORQUE_SHARE` of that joint's peak torque in
the nominal step. One stiffness for all joints would not
do: 15 N m is a nudge to the stance ankle (365 N m at its peak) and, through the foot's 0.005 kg m^2, an
acceleration of thousands of rad/s^2 to the swing ankle (2 N m).

**The law**, at the end of each step, from five equally spaced points: delta q_ddot = -M^-1 tau_pat,act (eq. 20
as printed, below), q_ddot_des,pat = q_ddot^d + omega delta q_ddot (eq. 20, the reference in force as the
nominal), and (D_s, T_c) minimising eq. (21)'s J = sum |q_ddot_des,pat - q_ddot_adap(D_s, T_c)|^2 by the generic
Levenberg-Marquardt (cogait.adaptation.optim) on the pattern's accelerations (central differences): a step is kept
only where J falls.

**Readings** (SEED-NOTES 001; :data:`READINGS`, one place, tested):
- "printed" (default): eq. (20) as printed, delta q_ddot = -M^-1 delta tau. The gait's joint angles oscillate,
  and for each harmonic q_ddot = -Omega^2 q: a reference whose angles move toward the patient's pull has its
  accelerations moved against it, which is the minus sign. This reading closes most of the seed's patient's D_s
  gap in one step.
- "eq19": delta q_ddot = +M^-1 tau, eq. (19)'s last term read as the acceleration to add: the law walks away from
  the patient's D_s (a test).
- Aligned in phase, T_c is hardly seen (the patient's angles at the same phase depend little on T_c).
Across steps (:mod:`adaptation_law`: the law as an AdaptationLaw, and ``cogait exoskeleton adapt``'s walk): the
fit's update makes the first step, and from the second on a Gauss-Newton step on the patient's torques with its
stiffness learnt from two steps (:mod:`newton_step`; Broyden's secant on the fit's updates, or the fit's update
alone, as options), a step shortened where its pattern would let the ZMP out.
While the law fits (D_s, T_c) it keeps the hip's x_ed and x_sd in proportion to D_s as the last pattern had them;
the new step's own x_ed, x_sd come from the ZMP search afterwards, started there.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogait.adaptation.optim import levenberg_marquardt
from cogait.devices.exoskeleton.body import Biped, biped_chain
from cogait.devices.exoskeleton.joints import (
    ACTUATED,
    PHYSICAL_FROM_DRIVEN,
    ROLES_SWAPPED,
    gait_joints,
    joint_angles,
    physical_angles,
    wrapped,
)
from cogait.devices.exoskeleton.pattern import PatternShape, plan_step, step_pose
from cogait.errors import ConfigError, check_positive, check_range
from cogait.models.planar_chain import inverse_dynamics_along, mass_matrix
from cogait.units import GRAVITY_M_S2

#: the signs of eq. (20) that may be read (module docstring)
READINGS = ("printed", "eq19")
#: how the patient's trajectory and the reference are compared at the points
ALIGNMENTS = ("time", "phase")
#: the seed's patient pushes each joint with this share of the joint's peak torque in the nominal step [1]
PATIENT_TORQUE_SHARE = 0.1
#: the rate at which a step's joint reference is sampled (the patient's own angles, physical_peak_torques) [Hz]
REFERENCE_HZ = 500.0
#: the law's accelerations: the central second difference's step [s] (the reference's sample spacing)
ACCELERATION_STEP_S = 1.0 / REFERENCE_HZ
#: the step rules across steps (adaptation_law.StepAdaptation): "newton" (newton_step: a Gauss-Newton step on the
#: patient's torques, its stiffness learnt from two steps), "broyden" (the law's updates corrected by their learnt
#: response), "plain" (the law's own update)
STEPS = ("newton", "broyden", "plain")
#: Levenberg-Marquardt's first damping of the fit (Marquardt's scaling). At 1e-3 the first, nearly Gauss-Newton,
#: step overshoots D_s on the seed's case (0.565 m) and the fit's four iterations end above the halved Gauss-Newton's
#: J; at 0.1-1 it ends at the same fit (J 6,482, the same gaits to 1e-4 over four steps) with fewer patterns built
FIT_DAMPING = 1.0
#: the fit's Jacobian: the forward difference's steps in D_s [m] and T_c [s] (a forward difference builds two
#: patterns a trial, a central one four; the fit's gaits agree to 1e-5)
DIFFERENCE_STEPS = np.array([1e-4, 1e-4])
#: the angles' sensitivity (angle_sensitivity): the central difference's steps in D_s [m] and T_c [s]
SENSITIVITY_STEPS = np.array([1e-3, 1e-3])


@dataclass(frozen=True)
class Gait:
    """A step's parameters and the hip's place in it: D_s [m], T_c [s], x_ed, x_sd [m] (eq. 5)."""

    Ds: float
    Tc: float
    x_ed: float
    x_sd: float

    def params(self) -> np.ndarray:
        """(D_s, T_c, x_ed, x_sd), the adaptation law's parameters (adaptation_law.StepLaw)."""
        return np.array([self.Ds, self.Tc, self.x_ed, self.x_sd])

    @classmethod
    def of(cls, params) -> Gait:
        """The gait of the parameters (D_s, T_c, x_ed, x_sd) (:meth:`params`)."""
        return cls(*(float(x) for x in params))

    def scaled_to(self, ds: float, tc: float) -> Gait:
        """This gait's hip shares at another step length and period."""
        return Gait(ds, tc, self.x_ed * ds / self.Ds, self.x_sd * ds / self.Ds)


def phase_points(count: int) -> np.ndarray:
    """``count`` equally spaced phases of a step, the middles of its equal parts."""
    return (np.arange(count) + 0.5) / count


class ReferenceAt:
    """A gait's joint reference (the chain rooted at the stance heel) at phases of its step: q, q_dot, q_ddot; the
    step into it from ``after`` (a pattern.Step, transition.transition_step) where the walk changes gait."""

    def __init__(self, gait: Gait, biped: Biped, shape: PatternShape, after=None):
        if after is None:
            step = plan_step(gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, biped, shape)
        else:
            from cogait.devices.exoskeleton.transition import transition_step

            step = transition_step(after, gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, biped, shape)
        self.joints = gait_joints(step, biped, REFERENCE_HZ, shape.trunk_rad)
        self.period = gait.Tc

    def at(self, phases: np.ndarray):
        """(q, q_dot, q_ddot) (k, 7) at ``phases`` (k,), linearly between samples."""
        t = phases * self.period
        out = []
        for series in (self.joints.q, self.joints.qd, self.joints.qdd):
            out.append(np.stack([np.interp(t, self.joints.t, series[:, j]) for j in range(7)], axis=1))
        return tuple(out)


@dataclass(frozen=True)
class VirtualPatient:
    """Eq. (22)'s patient: the gait it wants and the stiffness K (6,) [N m/rad] of its pull toward it at each of the
    orthosis's joints (joints.PHYSICAL: hip, knee and ankle of the stance leg, then of the swing leg)."""

    wants: Gait
    stiffness_nm_per_rad: np.ndarray

    def angles(self, t: np.ndarray, biped: Biped, shape: PatternShape) -> np.ndarray:
        """The patient's own joint angles (k, 6) at times ``t`` [s] since the step began, in the roles of that
        step's legs: past its own step's end (a faster patient) its next step, whose legs swap roles."""
        steps = np.floor(t / self.wants.Tc).astype(int)
        q, _, _ = ReferenceAt(self.wants, biped, shape).at((t - steps * self.wants.Tc) / self.wants.Tc)
        out = physical_angles(q)
        swapped = steps % 2 == 1
        out[swapped] = out[swapped][:, ROLES_SWAPPED]
        return out

    def physical_torque(self, reference: ReferenceAt, phases: np.ndarray, biped: Biped, shape: PatternShape,
                        alignment: str = "time") -> np.ndarray:
        """tau_pat,act (k, 6) [N m] at the orthosis's joints at ``phases`` of the reference's step: the patient at
        the same time since the step began (``alignment`` "time") or at the same phase ("phase")."""
        q_ref, _, _ = reference.at(phases)
        t = phases * (reference.period if alignment == "time" else self.wants.Tc)
        gap = wrapped(self.angles(t, biped, shape) - physical_angles(q_ref))
        return self.stiffness_nm_per_rad * gap

    def torque(self, reference: ReferenceAt, phases: np.ndarray, biped: Biped, shape: PatternShape,
               alignment: str = "time") -> np.ndarray:
        """The same torque as generalised forces (k, 6) [N m] on the chain's driven joints."""
        return self.physical_torque(reference, phases, biped, shape, alignment) @ PHYSICAL_FROM_DRIVEN


def physical_peak_torques(reference: ReferenceAt, biped: Biped) -> np.ndarray:
    """The orthosis's joints' largest |torque| [N m] (6,) over ``reference``'s step (its inverse dynamics)."""
    links = biped_chain(biped, "heel")
    j = reference.joints
    driven = inverse_dynamics_along(j.q, j.qd, j.qdd, links, j.root, GRAVITY_M_S2)[:, ACTUATED]
    return np.abs(np.linalg.solve(PHYSICAL_FROM_DRIVEN.T, driven.T).T).max(axis=0)


def patient_stiffness(nominal: Gait, patient: Gait, biped: Biped, shape: PatternShape, points: int = 5,
                      alignment: str = "time", share: float = PATIENT_TORQUE_SHARE) -> np.ndarray:
    """K (6,) [N m/rad] with which ``patient`` pushes each of the orthosis's joints with ``share`` of its peak torque
    in ``nominal``'s step at the joint's largest difference from it over the law's points, compared as the walk
    compares them (``alignment``)."""
    reference = ReferenceAt(nominal, biped, shape)
    unit = VirtualPatient(patient, np.ones(6)).physical_torque(reference, phase_points(points), biped, shape,
                                                                alignment)
    gap = np.abs(unit).max(axis=0)
    if not np.all(gap > 0.0):
        raise ConfigError("patient", patient, "a gait that differs from the nominal one at every joint")
    return share * physical_peak_torques(reference, biped) / gap


@dataclass(frozen=True)
class AdaptationSettings:
    """Eq. (20)'s omega [1] (the seed's 0.5 halves D_s's gap each step; 1 closes it in one, while T_c's gap
    closes by a quarter a step either way), its sign's reading, the points' alignment, the step rule across steps
    (:data:`STEPS`), the phase points per step, the fit's Levenberg-Marquardt iterations, and the box the step's
    parameters stay in (D_s [m], T_c [s])."""

    omega: float = 1.0
    reading: str = "printed"
    alignment: str = "time"
    step: str = "newton"
    points: int = 5
    iterations: int = 4
    ds_range_m: tuple[float, float] = (0.3, 0.7)
    tc_range_s: tuple[float, float] = (0.6, 1.3)

    def __post_init__(self):
        check_positive("omega", self.omega)
        if self.reading not in READINGS:
            raise ConfigError("reading", self.reading, f"one of {', '.join(READINGS)}")
        if self.step not in STEPS:
            raise ConfigError("step", self.step, f"one of {', '.join(STEPS)}")
        if self.alignment not in ALIGNMENTS:
            raise ConfigError("alignment", self.alignment, f"one of {', '.join(ALIGNMENTS)}")
        if self.step == "newton" and self.alignment != "time":
            # its model is the patient at the same time since the step began (newton_step); in phase, T_c settles
            # 6 % off the seed's patient
            raise ConfigError("step", self.step, "broyden or plain when the points are aligned in phase")
        check_range("points", self.points, 1, 100)
        check_range("iterations", self.iterations, 1, 50)
        for name, (low, high), unit in (("ds_range_m", self.ds_range_m, "m"), ("tc_range_s", self.tc_range_s, "s")):
            if not 0.0 < low < high:
                raise ConfigError(name, (low, high), "0 < low < high", unit)


def _step_into(gait: Gait, biped: Biped, shape: PatternShape, after=None):
    """The pattern of a step on ``gait``, or of the step into it from ``after`` (transition.transition_step)."""
    if after is None:
        return plan_step(gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, biped, shape)
    from cogait.devices.exoskeleton.transition import transition_step

    return transition_step(after, gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, biped, shape)


def _motion_at(gait: Gait, times: np.ndarray, biped: Biped, shape: PatternShape, after=None):
    """(q, q_ddot) (k, 7) of the step into ``gait`` (from ``after`` where given) at ``times`` [s] since it began: the
    pattern's joint angles there and a central second difference over :data:`ACCELERATION_STEP_S` either side.
    The law needs its accelerations at five instants only, for about twenty candidate patterns a step; the whole
    step's reference (gait_joints: every sample's inverse kinematics and a spline through them) cost a millisecond
    a candidate, as much as the pattern itself."""
    step = _step_into(gait, biped, shape, after)
    h = ACCELERATION_STEP_S
    t = (times[:, None] + np.array([-h, 0.0, h])).reshape(-1)
    q = joint_angles(step_pose(step, biped, t)).reshape(len(times), 3, -1)
    return q[:, 1], (q[:, 0] - 2.0 * q[:, 1] + q[:, 2]) / (h * h)


def reference_angles(gait: Gait, times: np.ndarray, biped: Biped, shape: PatternShape
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(angles, rates) (k, 6) [rad, rad/s]: the orthosis's joint angles of ``gait``'s steady step at ``times`` [s]
    since it began, and their rates (a central difference over :data:`ACCELERATION_STEP_S`)."""
    step = _step_into(gait, biped, shape, None)
    h = ACCELERATION_STEP_S
    at = [_orthosis_angles(step, biped, shape, times + d) for d in (0.0, h, -h)]
    return at[0], wrapped(at[1] - at[2]) / (2.0 * h)


def angle_sensitivity(gait: Gait, times: np.ndarray, biped: Biped, shape: PatternShape) -> np.ndarray:
    """Q (k, 6, 2) [rad/m, rad/s]: the orthosis's joint angles' derivatives by D_s and T_c at ``times`` [s] since the
    step began (a fixed time, not phase), of ``gait``'s steady step, the hip's shares kept; central differences
    over :data:`SENSITIVITY_STEPS` (newton_step's Q)."""
    p = np.array([gait.Ds, gait.Tc])
    columns = []
    for e in np.diag(SENSITIVITY_STEPS):
        ahead, behind = (_orthosis_angles(_step_into(gait.scaled_to(*(p + sign * e)), biped, shape, None), biped,
                                          shape, times) for sign in (1.0, -1.0))
        columns.append(wrapped(ahead - behind) / (2.0 * e.sum()))
    return np.stack(columns, axis=-1)


def _orthosis_angles(step, biped: Biped, shape: PatternShape, times: np.ndarray) -> np.ndarray:
    """The orthosis's joint angles (k, 6) [rad] of the pattern ``step`` at ``times`` [s], the trunk as ``shape``
    leans it."""
    return physical_angles(joint_angles(step_pose(step, biped, times), shape.trunk_rad))


def _accelerations(gait: Gait, times: np.ndarray, biped: Biped, shape: PatternShape, after=None) -> np.ndarray:
    """q_ddot of the driven joints at ``times`` [s] since the step began, flattened (k * 6,) (:func:`_motion_at`)."""
    return _motion_at(gait, times, biped, shape, after)[1][:, ACTUATED].reshape(-1)


def adapt_step(gait: Gait, tau: np.ndarray, settings: AdaptationSettings, biped: Biped,
               shape: PatternShape, after=None, times: np.ndarray | None = None) -> tuple[Gait, dict]:
    """Eqs. (20)-(21) after a step walked on ``gait`` with the active torques ``tau`` (points, 6) [N m] at
    ``times`` [s] since it began (default: the phase points of T_c): the fitted (D_s, T_c) with the hip's shares
    kept, and the fit's numbers. Where the step walked was the step into ``gait`` from ``after`` (the closed-loop
    walk's), the reference is such a step too: the torques were measured against it, not the steady gait's."""
    if times is None:
        times = phase_points(settings.points) * gait.Tc  # the instants compared, the same for every candidate
    links = biped_chain(biped, "heel")
    q_ref, qdd_ref = _motion_at(gait, times, biped, shape, after)
    sign = -1.0 if settings.reading == "printed" else 1.0
    delta = np.array([np.linalg.solve(mass_matrix(q, links)[ACTUATED, ACTUATED], t) for q, t in zip(q_ref, tau,
                                                                                                      strict=True)])
    desired = qdd_ref[:, ACTUATED].reshape(-1) + settings.omega * sign * delta.reshape(-1)  # eq. (20)
    p0 = np.array([gait.Ds, gait.Tc])
    low = np.array([settings.ds_range_m[0], settings.tc_range_s[0]])
    high = np.array([settings.ds_range_m[1], settings.tc_range_s[1]])

    costs = []

    def residual(at, _args, r, jac):  # eq. (21)'s, and its Jacobian by forward differences of the patterns
        here = _accelerations(gait.scaled_to(*at), times, biped, shape)
        r[:] = desired - here
        costs.append(float(r @ r))
        for i in range(2):
            e = np.zeros(2)
            e[i] = DIFFERENCE_STEPS[i]
            jac[:, i] = -(_accelerations(gait.scaled_to(*(at + e)), times, biped, shape) - here) / e[i]

    # the generic optimiser, run as Python: the residual builds the candidates' patterns (scipy splines)
    p, r = levenberg_marquardt.py_func(residual, p0, low, high, settings.iterations, FIT_DAMPING, desired.size, (),
                                       _no_projection)
    first, cost = costs[0], float(r @ r)
    return gait.scaled_to(*p), {"J_before": first, "J": cost, "delta_rms_rad_s2": float(np.sqrt(np.mean(
        delta ** 2)))}


def _no_projection(p, args):
    """The fit's box is its only constraint."""


def patient_gait(nominal: Gait, ds: float, tc: float, biped: Biped, shape: PatternShape) -> Gait:
    """The gait (D_s, T_c) eq. (22)'s patient wants, its hip by the ZMP search started at ``nominal``'s shares: the
    pattern nearest the nominal walk's (from the box's centre the search can end on another branch, e.g. at
    0.495/0.77 with the ZMP half a metre out, whose hip the law's (D_s, T_c) cannot follow)."""
    return optimal_gait(ds, tc, biped, shape, (nominal.x_ed * ds / nominal.Ds, nominal.x_sd * ds / nominal.Ds))[0]


def optimal_gait(ds: float, tc: float, biped: Biped, shape: PatternShape, start=None) -> tuple[Gait, float]:
    """The gait (D_s, T_c) with the hip's x_ed, x_sd that minimise eq. (6)'s J, and its least ZMP margin [m]."""
    from cogait.devices.exoskeleton.pattern_search import search

    result = search(ds, tc, biped, start, shape=shape)
    if not result.criterion.feasible:
        raise ConfigError("gait", (ds, tc), "a step length and period whose walking pattern has a solution", "m, s")
    return Gait(ds, tc, result.x_ed, result.x_sd), result.criterion.margin_min_m
