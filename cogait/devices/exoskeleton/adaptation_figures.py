"""The step adaptation's figure (``cogait exoskeleton adapt --figures DIR``): the left shin's absolute angle over
the steps walked, nominal, patient-desired, adapted and actual, like the seed's Fig. 8.

The walk starts with the right leg in stance (the seed's Fig. 8), so the left leg swings in odd steps and stands in
even ones. The adapted curve is each walked step's reference (the gait the law chose after the step before); the
actual one is the chain tracking it under the H-infinity feedback with the patient's eq. (22) torque and the seed's
disturbance acting (tracking_check.simulate_step: the stance heel as the chain's root, the double support's
ground contact not modelled). The feedback for the figure is a quick synthesis (constant X on 3 x 3), not the
default design's 30 s one. A shin's absolute angle is its knee-to-ankle line from the vertical, positive with the
ankle ahead of the knee.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from cogait.devices.exoskeleton.body import Biped, biped_chain
from cogait.devices.exoskeleton.joints import STANCE_LEG, SWING_LEG, gait_joints, hanging_angle, wrapped
from cogait.devices.exoskeleton.pattern import PatternShape, plan_step, step_pose
from cogait.devices.exoskeleton.step_adaptation import Gait, ReferenceAt, VirtualPatient
from cogait.devices.exoskeleton.tracking_check import Disturbance, peak_torques, simulate_step
from cogait.devices.exoskeleton.tracking_lpv import TrackingDesign, synthesize_tracking
from cogait.units import RAD_PER_DEG

#: the figure's loop rate [Hz] (RK4 at it; the reference at twice it)
LOOP_HZ = 1000.0


def left_is_swing(step: int) -> bool:
    """The left leg swings in steps 1, 3, ... (the right leg stands first)."""
    return step % 2 == 1


def _shin(pose, leg: int) -> np.ndarray:
    return hanging_angle(pose.knees[:, leg], pose.ankles[:, leg])


def pattern_shin(gait: Gait, end_s: float, biped: Biped, shape: PatternShape, first: int = 1):
    """(t, left shin angle) of one gait walked from step number ``first`` up to ``end_s`` [s]."""
    steps = int(np.ceil(end_s / gait.Tc))
    times, angles = [], []
    step = plan_step(gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, biped, shape)
    t = np.arange(int(round(gait.Tc * LOOP_HZ))) / LOOP_HZ
    pose = step_pose(step, biped, t)
    for k in range(steps):
        leg = SWING_LEG if left_is_swing(first + k) else STANCE_LEG
        times.append(k * gait.Tc + t)
        angles.append(_shin(pose, leg))
    t, angle = np.concatenate(times), np.concatenate(angles)
    keep = t <= end_s
    return t[keep], angle[keep]


def chain_shin(q: np.ndarray, left_swings: bool) -> np.ndarray:
    """The left shin's absolute angle from the chain's joint angles (n, 7) (joints.PARENTS' tree)."""
    if left_swings:  # the swing shank, link 5: foot, shank, thigh, swing thigh, swing shank
        angle = q[:, 0] + q[:, 1] + q[:, 2] + q[:, 4] + q[:, 5]
    else:
        angle = q[:, 0] + q[:, 1] - np.pi  # the stance shank, link 1, climbs from the ankle
    return wrapped(angle)  # in (-pi, pi], as the pattern's own


def fig8(history: list[dict], nominal: Gait, patient: Gait, stiffness: np.ndarray, biped: Biped,
         shape: PatternShape, path: Path, steps: int = 3, alignment: str = "time") -> Path:
    """Write the figure of the first ``steps`` steps walked (``history`` as adapt_walk returns it) to ``path``, the
    patient's torque compared as the walk's law compares it (``alignment``)."""
    walked = [Gait(h["Ds"], h["Tc"], h["x_ed"], h["x_sd"]) for h in history[:steps]]
    controller = synthesize_tracking(biped, TrackingDesign(grid=3, basis="constant"))
    links = biped_chain(biped, "heel")
    virtual = VirtualPatient(patient, np.asarray(stiffness))
    adapted_t, adapted, actual = [], [], []
    start = 0.0
    for k, gait in enumerate(walked, start=1):
        ref = gait_joints(plan_step(gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, biped, shape), biped, 2.0 * LOOP_HZ)
        n = (len(ref.t) - 1) // 2
        t = ref.t[::2][:n]
        torque = virtual.torque(ReferenceAt(gait, biped, shape), t / gait.Tc, biped, shape, alignment)
        torque = torque + Disturbance(seed=k).torques(t, gait.Tc, peak_torques(ref, links))
        check = simulate_step(controller, links, ref, torque=torque)
        left_swings = left_is_swing(k)
        adapted_t.append(start + t)
        adapted.append(chain_shin(ref.q[::2][:n], left_swings))
        actual.append(chain_shin(check.q, left_swings))
        start += gait.Tc
    fig = Figure(figsize=(8.0, 4.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for gait, label, style in ((nominal, f"nominal (D_s {nominal.Ds:g} m, T_c {nominal.Tc:g} s)", ":"),
                               (patient, f"patient desired ({patient.Ds:g} m, {patient.Tc:g} s)", "--")):
        t, angle = pattern_shin(gait, start, biped, shape)
        ax.plot(t, angle / RAD_PER_DEG, style, lw=1.2, label=label)
    ax.plot(np.concatenate(adapted_t), np.concatenate(adapted) / RAD_PER_DEG, "-", lw=1.5, label="adapted")
    ax.plot(np.concatenate(adapted_t), np.concatenate(actual) / RAD_PER_DEG, "-", lw=0.8, color="k",
            label="actual (H-infinity, patient torque and disturbance)")
    for t in np.cumsum([g.Tc for g in walked])[:-1]:
        ax.axvline(t, color="0.8", lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("left shin's absolute angle [deg]")
    ax.set_title(f"Step adaptation toward the patient, {len(walked)} steps (cf. the seed's Fig. 8)")
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path
