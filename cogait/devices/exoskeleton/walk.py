"""The exoskeleton's closed-loop walk over several steps (seed 001, sections III-VI): each step's pattern by the ZMP
criterion, tracked by the H-infinity (or computed-torque) feedback on the seven-link chain under eq. (22)'s patient
and eq. (12)'s disturbance, the heel strike's reset map between steps, and the step adaptation at each step's end.

The steps are the generic stride loop's strides (cogait.devices.stride_loop; :class:`_StepBackend`): Python works
per step, each step's control periods run in the compiled :func:`walk_kernel.walk_step`, and the loop hands the
step's sensed torques at the law's points to the adaptation (adaptation_law.StepAdaptation). The torques are by
role (stance leg, then swing leg), and each step reports which leg played each role.

**Between steps** the gait may change, and the walk is never exactly on its reference. The new step's pattern
starts from its own pose (the feet D_s apart); the walk stands as the last step left it. The reference is blended
from the walk's state at the heel strike into the new pattern over the step, by a quintic offset that starts at
the state's difference (angles and rates) and dies out with its rate and acceleration: the step is re-planned
from where the walk is. Blending from the last reference instead hands the landing leg's tracking error to the
new stance leg, whose correction swings the trunk and the ZMP by metres; blending over the double support alone
moves the hip by centimetres in 0.2 s, and the ZMP by decimetres.

**The law's torques** at its five points are the patient's interaction torques as the walk sensed them (the
cuffs' sensors are ideal here), taken to the chain's generalised forces as in :mod:`step_adaptation`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from fractions import Fraction

import numpy as np

from cogait.devices.events import EventLog
from cogait.devices.exoskeleton.adaptation_law import StepAdaptation
from cogait.devices.exoskeleton.body import Biped, biped_chain, foot_points
from cogait.devices.exoskeleton.channels import LAWS, PLANT, STEP_RECORD
from cogait.devices.exoskeleton.feedback_law import feedback_law
from cogait.devices.exoskeleton.heel_strike import land
from cogait.devices.exoskeleton.joints import (
    PHYSICAL_FROM_DRIVEN,
    GaitJoints,
    gait_joints,
    joint_angles,
    physical_angles,
)
from cogait.devices.exoskeleton.pattern import PatternShape, plan_step, step_pose
from cogait.devices.exoskeleton.plant import PLANT_EVENTS
from cogait.devices.exoskeleton.step_adaptation import (
    AdaptationSettings,
    Gait,
    VirtualPatient,
    optimal_gait,
    patient_gait,
    patient_stiffness,
)
from cogait.devices.exoskeleton.tracking_check import Disturbance, peak_torques, scaled_links
from cogait.devices.exoskeleton.tracking_lpv import TrackingDesign
from cogait.devices.exoskeleton.transition import rest_bases, transition_step
from cogait.devices.exoskeleton.walk_kernel import walk_step
from cogait.devices.stride_loop import Stride, StrideChannels, bin_times, run_stride_loop
from cogait.errors import ConfigError, ModelError, check_range
from cogait.estimation.base import GivenTorque
from cogait.units import GRAVITY_M_S2

#: how close to the ground a foot point counts as on it [m]
CONTACT_TOLERANCE_M = 2e-3
#: how far below the ground the swing heel must reach to strike before the pattern's T_c [m]: the pattern lands it
#: tangentially, at rest, and a heel that only grazes the ground early (its tracking error) is not a strike
STRIKE_TOLERANCE_M = -1e-3
#: the Baumgarte rate of the rear toe's contact [rad/s]: its drift dies out critically damped within ~0.1 s
CONTACT_STIFFNESS_RAD_S = 50.0
#: how high the swing heel rises before its coming down is a heel strike [m]
HEEL_ARM_M = 0.02
#: the walk's event log's rows per step
LOG_ROWS = 64
#: the leg that stands in the first step (0 left, 1 right: channels.LEGS), as in the seed's Fig. 8
STANCE_FIRST = 1
_R = STEP_RECORD.ix


@dataclass(frozen=True)
class WalkRequest:
    """What ``cogait exoskeleton simulate`` is asked: the steps, the gait walked first (D_s [m], T_c [s]), the
    patient's own gait (None: a passive patient, no torque), the feedback law, whether the law adapts the gait,
    the disturbance (None: none), the plant's masses over the model's, the control rate, and the law's, the
    feedback's and the pattern's settings."""

    steps: int = 6
    nominal: tuple[float, float] = (0.5, 0.9)
    patient: tuple[float, float] | None = None
    controller: str = "hinf"
    adapt: bool = True
    disturbance: Disturbance | None = field(default_factory=Disturbance)
    mass_scale: float = 1.0
    rate_hz: float = 1000.0
    settings: AdaptationSettings = field(default_factory=AdaptationSettings)
    design: TrackingDesign = field(default_factory=TrackingDesign)
    shape: PatternShape = field(default_factory=PatternShape)

    def __post_init__(self):
        check_range("steps", self.steps, 1, 100)
        if self.controller not in LAWS:
            raise ConfigError("controller", self.controller, f"one of {', '.join(LAWS)}")
        check_range("mass_scale", self.mass_scale, 0.5, 2.0)
        check_range("rate_hz", self.rate_hz, 200.0, 10000.0, "Hz")
        gaits = [("nominal", self.nominal)] + ([("patient", self.patient)] if self.patient is not None else [])
        for name, (ds, tc) in gaits:
            check_range(f"{name}.Ds", ds, *self.settings.ds_range_m, "m")
            check_range(f"{name}.Tc", tc, *self.settings.tc_range_s, "s")


@dataclass(frozen=True)
class WalkedStep:
    """One step walked: its gait, its start and its length [s] in the walk (to its heel strike), its control periods
    (STEP_RECORD rows, x in the step's own frame), its root (the stance heel) in the walk's frame [m] and the
    step's frame's shift to it [m], its events, its heel strike (heel_strike.Landing), and the reference's joint
    angles at its periods (record's rows, 7), the gait the law chose as walked from where the last step left."""

    gait: Gait
    start_s: float
    duration_s: float
    record: np.ndarray
    root: np.ndarray
    frame_shift_m: float
    events: EventLog
    landing: object
    reference_q: np.ndarray


def blend(ref: GaitJoints, offset: np.ndarray, offset_rate: np.ndarray, span_s: float) -> GaitJoints:
    """``ref`` plus an offset that starts at (``offset``, ``offset_rate``) and dies out over ``span_s`` with its
    rate and acceleration (transition.rest_bases)."""
    t = ref.t
    span = offset_rate * span_s
    out = []
    for nu, series in enumerate((ref.q, ref.qd, ref.qdd)):
        h0, h1 = rest_bases(t, span_s, nu)
        out.append(series + h0[:, None] * offset + h1[:, None] * span)
    return GaitJoints(t, *out, ref.root)


def blend_root(ref: GaitJoints, offset: float, offset_rate: float) -> GaitJoints:
    """``ref`` with its stance foot's roll (q_0) offset from (``offset``, ``offset_rate``) at 0 to none where the
    pattern has the foot flat (its roll's end), never below flat; the stance ankle (q_1) takes the opposite, so
    that the foot turns under a body that does not (in the chain's joints the root turns everything above it)."""
    flat = np.flatnonzero(ref.q[:, 0] <= 0.0)
    span = float(ref.t[flat[0]]) if len(flat) and flat[0] > 0 else 0.0
    if span <= 0.0:
        return ref
    q, qd, qdd = ref.q.copy(), ref.qd.copy(), ref.qdd.copy()
    for nu, series in enumerate((q, qd, qdd)):
        h0, h1 = rest_bases(ref.t, span, nu)
        series[:, 0] += h0 * offset + h1 * offset_rate * span
    below = q[:, 0] < 0.0
    q[below, 0], qd[below, 0], qdd[below, 0] = 0.0, 0.0, 0.0
    for series, original in ((q, ref.q), (qd, ref.qd), (qdd, ref.qdd)):
        series[:, 1] -= series[:, 0] - original[:, 0]
    return GaitJoints(ref.t, q, qd, qdd, ref.root)


def roll_duration(step) -> float:
    """How long ``step``'s pattern rolls the front foot from its landing to flat [s]: the world's heel rocker in
    the walk (plant module docstring)."""
    path = step.foot
    return float(path.t[4] - path.hold - path.t[3])


def plant_parameters(biped: Biped, root: np.ndarray, roll_s: float = 0.117,
                     strike_tolerance_m: float = STRIKE_TOLERANCE_M) -> np.ndarray:
    """The step's PLANT, its root the stance heel at ``root`` (x, z) [m], its stance foot rolling flat in
    ``roll_s``, its swing heel struck within ``strike_tolerance_m`` of the ground."""
    f = foot_points(biped)
    return PLANT.pack(gravity=GRAVITY_M_S2, root_x=float(root[0]), root_z=float(root[1]), roll=roll_s,
                      contact_tolerance=CONTACT_TOLERANCE_M, strike_tolerance=strike_tolerance_m,
                      heel_arm=HEEL_ARM_M,
                      contact_stiffness=CONTACT_STIFFNESS_RAD_S,
                      heel_along=f["heel"][0], heel_forward=f["heel"][1], toe_along=f["toe"][0],
                      toe_forward=f["toe"][1], foot_length=biped.foot.length_m)


def _at(times: np.ndarray, t: np.ndarray, columns: np.ndarray) -> np.ndarray:
    """``columns`` (n, j) sampled at ``t`` (n,), linearly at ``times`` (k,): (k, j)."""
    return np.stack([np.interp(times, t, columns[:, j]) for j in range(columns.shape[1])], axis=1)


class _StepBackend:
    """The walk's steps as a stride backend (cogait.devices.stride_loop): run_stride walks one step of the gait it
    is given, from where the last step left the walk, and hands back the patient's torques at the law's points as
    the cuffs sensed them (the profile's joints are roles, stance leg first), the step's events and which leg
    played each role. A step's heel strike is resolved when the next gait is known (its pattern picks the landed
    angles' branch): at the next call, or in :meth:`finish`."""

    def __init__(self, request: WalkRequest, biped: Biped, step_kernel, law, adaptation):
        self.request, self.biped, self.kernel, self.law, self.adaptation = request, biped, step_kernel, law, adaptation
        self.model = biped_chain(biped, "heel")
        self.plant_links = scaled_links(self.model, request.mass_scale)
        shape, settings = request.shape, request.settings
        self.gait, _ = optimal_gait(*request.nominal, biped, shape)
        self.patient = None
        if request.patient is not None:
            wants = patient_gait(self.gait, *request.patient, biped, shape)
            self.patient = VirtualPatient(wants, patient_stiffness(self.gait, wants, biped, shape, settings.points,
                                                                   settings.alignment))
        self.walked: list[WalkedStep] = []
        self.state = None  # (q, q_dot) the last step left
        self.start_s, self.landed_x = 0.0, None  # the walk's frame is the first step's
        self.compile_s = self.loop_s = 0.0
        self.step = None  # the pattern walked last
        self.pending = None  # the last step walked, its heel strike not yet resolved

    def run_stride(self, k: int, previous: np.ndarray, params: np.ndarray) -> Stride:
        request, biped, shape = self.request, self.biped, self.request.shape
        gait = Gait.of(params)
        before = None  # the step before this one, where this one is a transition from it
        if self.step is None:
            step = plan_step(gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, biped, shape)
        else:
            step = self._land(gait)
            before = self.step if gait != self.gait else None
        self.gait, self.step = gait, step
        rate, dt = request.rate_hz, 1.0 / request.rate_hz
        periods = int(round(gait.Tc * rate))  # the pattern's heel strike, unless the heel lands first
        ref = gait_joints(step, biped, 2.0 * rate, shape.trunk_rad, samples=2 * periods + 1)
        if self.state is None:
            self.state = (ref.q[0].copy(), ref.qd[0].copy())
        state = self.state
        # the reference from where the last step left the walk into this pattern (module docstring); the stance
        # foot's roll over the pattern's own roll only, so that the foot is flat when the pattern says
        offset, offset_rate = state[0] - ref.q[0], state[1] - ref.qd[0]
        offset[1] += offset[0]  # the ankle's share of the root's offset is blend_root's
        offset_rate[1] += offset_rate[0]
        ref = blend_root(blend(ref, np.r_[0.0, offset[1:]], np.r_[0.0, offset_rate[1:]], gait.Tc), offset[0],
                         offset_rate[0])
        patient = self.patient
        target = patient.angles(ref.t, biped, shape) if patient is not None else np.zeros((len(ref.t), 6))
        stiffness = patient.stiffness_nm_per_rad if patient is not None else np.zeros(6)
        disturbance = np.zeros((periods, 6))
        if request.disturbance is not None:  # a new draw each step
            disturbance = replace(request.disturbance, seed=request.disturbance.seed + k).torques(
                ref.t[:-1:2], gait.Tc, peak_torques(ref, self.model))
        record = STEP_RECORD.zeros(periods)
        log = PLANT_EVENTS.log(LOG_ROWS)
        plant = plant_parameters(biped, ref.root, roll_duration(step))
        shift = 0.0 if self.landed_x is None else self.landed_x - float(ref.root[0])
        arguments = (state[0], state[1], periods, dt, ref.q, ref.qd, ref.qdd, target, stiffness,
                     np.ascontiguousarray(disturbance), self.plant_links, self.model, plant, *self.law.arrays(),
                     record, log, 0, self.start_s)
        if k == 0:
            self.compile_s = _warm_up(self.kernel, arguments)
        tick = time.perf_counter()
        q_end, qd_end, walked_periods, fraction, count = self.kernel(*arguments)
        self.loop_s += time.perf_counter() - tick
        record = record[:walked_periods]
        if not (np.all(np.isfinite(q_end)) and np.all(np.isfinite(qd_end)) and np.all(np.isfinite(record))):
            # the kernels' solves give NaN, not an error, where the state has left every sane pose
            raise ModelError(f"step {k + 1}: the walk diverged (its joint state is no longer finite); a smaller "
                             "mass error or disturbance, or the computed_torque controller, may walk")
        duration = (walked_periods - 1 + fraction) * dt
        events = EventLog.of(PLANT_EVENTS, log, count)
        self.pending = (q_end, qd_end, ref, record, events, shift, duration)
        if self.adaptation is not None:
            self.adaptation.transition_from = before
        # the law's points: the stride loop's bin times of the step as walked
        times = bin_times(request.settings.points, duration)
        sensed = record[:, _R.patient_stance_hip:_R.patient_stance_hip + 6]
        physical = _at(times, record[:, _R.t], sensed)
        # the orthosis's angles there as its encoders measured them (the law's Newton step compares the patient's
        # pull with the motion walked, not with the reference)
        angles = _at(times, record[:, _R.t], physical_angles(record[:, _R.q0:_R.q0 + 7]))
        stance = STANCE_FIRST if k % 2 == 0 else 1 - STANCE_FIRST
        return Stride(duration, profile=physical @ PHYSICAL_FROM_DRIVEN,
                      active_rms=np.sqrt(np.mean(sensed ** 2, axis=0)), events=events,
                      roles=(stance,) * 3 + (1 - stance,) * 3, angles=angles)

    def _land(self, next_gait: Gait):
        """The last step's heel strike into ``next_gait``'s pattern (returned): its WalkedStep, the walk's state."""
        biped, shape = self.biped, self.request.shape
        q_end, qd_end, ref, record, events, shift, duration = self.pending
        nxt = transition_step(self.step, next_gait.Ds, next_gait.Tc, next_gait.x_ed, next_gait.x_sd, biped, shape)
        near = joint_angles(step_pose(nxt, biped, np.zeros(1)), shape.trunk_rad)[0]
        landing = land(q_end, qd_end, self.plant_links, ref.root, biped, near)
        self.walked.append(WalkedStep(self.gait, self.start_s, duration, record, ref.root + np.array([shift, 0.0]),
                                      shift, events, landing, ref.q[:-1:2][:len(record)]))
        self.landed_x = shift + float(landing.root[0])
        self.start_s += duration
        self.state = (landing.q, landing.qd)
        return nxt

    def finish(self, final: Gait) -> None:
        """The last step's heel strike, into the gait the next step would walk."""
        self._land(final)


def _warm_up(kernel, arguments: tuple) -> float:
    """The time [s] ``kernel`` takes to compile (or load its cache) and walk two periods on copies of ``arguments``
    (walk_step's), which the walk's own call then finds ready: the Lokomat's compile_s, kept out of the walk's."""
    copies = [a.copy() if isinstance(a, np.ndarray) else a for a in arguments]
    copies[2] = min(2, copies[2])
    tick = time.perf_counter()
    kernel(*copies)
    return time.perf_counter() - tick


def walk(request: WalkRequest, biped: Biped, step_kernel=walk_step) -> dict:
    """The walk (module docstring) on the stride loop (cogait.devices.stride_loop), a step per stride, the sensed
    torques given to the law as they are (the cuffs are ideal here): per step its gait, record, events and landing,
    with the numbers ``cogait exoskeleton simulate`` reports. ``step_kernel`` walks each step's control periods,
    with walk_kernel.walk_step's arguments and results (the benchmark passes one with MuJoCo as the plant)."""
    started = time.perf_counter()
    law = feedback_law(request.controller, request.design, biped)
    synthesis_s = time.perf_counter() - started
    settings = request.settings
    adapts = request.patient is not None and request.adapt
    adaptation = StepAdaptation(settings, biped, request.shape) if adapts else None
    backend = _StepBackend(request, biped, step_kernel, law, adaptation)
    patient_columns = tuple(range(_R.patient_stance_hip, _R.patient_stance_hip + 6))
    channels = StrideChannels(STEP_RECORD, (patient_columns,), (patient_columns,), (Fraction(0),))
    loop = run_stride_loop(backend, channels, GivenTorque(), adaptation, backend.gait.params(),
                           strides=request.steps, adapt_from=0, n_bins=settings.points, dt=1.0 / request.rate_hz,
                           record_every=1, max_record_rows=0, adapt_after_last=True)
    final = Gait.of(loop.params[-1])
    backend.finish(final)
    # as the Lokomat's: the walk alone, its kernels' compiling in compile_s and the synthesis in synthesis_s
    wall = time.perf_counter() - started - synthesis_s - backend.compile_s
    return {"steps": backend.walked, "wall_s": wall, "synthesis_s": synthesis_s, "compile_s": backend.compile_s,
            "loop_s": backend.loop_s, "simulated_s": backend.start_s,
            "gamma": None if np.isnan(law.gamma) else law.gamma, "patient": backend.patient, "final": final,
            "rate_hz": request.rate_hz, "links": backend.plant_links, "biped": biped, "shape": request.shape,
            "roles": loop.roles}
