"""The walking pattern in the seven-link chain's joint angles (:func:`cogait.devices.exoskeleton.body.biped_chain`,
rooted at the stance heel), with their rates and accelerations: the reference q^d, q_dot^d, q_ddot^d of eq. (13).

Within a step of :func:`cogait.devices.exoskeleton.pattern.step_pose` leg 1 (the front foot) stands and leg 0
swings. The chain's links, in order: the stance foot (its absolute angle is the sole's), the stance shank and thigh
climbing from the ankle, the trunk on the hip, then the swing thigh, shank and foot hanging from it. A link's
absolute angle phi turns its axis u(phi) = (sin phi, -cos phi) from the joint to its far end (cogait.models.
planar_chain), so a link that climbs (the stance shank from ankle to knee) is at its hanging angle plus pi, and an
upright trunk leaning forward by theta is at pi - theta. Joint angles are the differences along the tree, unwrapped
to be continuous over the step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline

from cogait.devices.exoskeleton.body import Biped
from cogait.devices.exoskeleton.pattern import Step, step_pose
from cogait.devices.exoskeleton.zmp import sole_point

#: the legs of step_pose: leg 0 swings, leg 1 stands
SWING_LEG, STANCE_LEG = 0, 1
#: each chain link's parent (body.biped_chain's tree)
PARENTS = (-1, 0, 1, 2, 2, 4, 5)
#: the joints the drives move: every one but the stance foot's angle on the ground (link 0's)
ACTUATED = slice(1, 7)
#: the orthosis's own joints, by role: the stance leg's hip, knee and ankle, then the swing leg's
PHYSICAL = ("stance_hip", "stance_knee", "stance_ankle", "swing_hip", "swing_knee", "swing_ankle")
#: physical = PHYSICAL_FROM_DRIVEN @ q[1:7] + PHYSICAL_OFFSET: each a link's angle against its neighbour's, the
#: thighs and shanks hanging (0 down), the hip's against the trunk's downward line, the ankle the foot's against
#: the shank's. The chain's own q_4 is the swing thigh against the stance thigh, which no drive turns.
PHYSICAL_FROM_DRIVEN = np.array([
    [0.0, 0.0, -1.0, 0.0, 0.0, 0.0],   # stance hip: the stance thigh against the trunk, -q_3
    [0.0, -1.0, 0.0, 0.0, 0.0, 0.0],   # stance knee: the shank against the thigh, -q_2
    [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0],   # stance ankle: the foot against the shank, pi - q_1
    [0.0, 0.0, -1.0, 1.0, 0.0, 0.0],   # swing hip: the swing thigh against the trunk, q_4 - q_3 + pi
    [0.0, 0.0, 0.0, 0.0, 1.0, 0.0],    # swing knee, q_5
    [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],    # swing ankle, q_6
])
PHYSICAL_OFFSET = np.array([0.0, 0.0, np.pi, np.pi, 0.0, 0.0])
#: the physical joints' order after the legs' roles swap at a step's end
ROLES_SWAPPED = [3, 4, 5, 0, 1, 2]


def hanging_angle(top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    """The absolute angle of a link whose axis runs from ``top`` to ``bottom`` (n, 2)."""
    d = bottom - top
    return np.arctan2(d[:, 0], -d[:, 1])


def absolute_angles(pose, trunk_rad: float = 0.0) -> np.ndarray:
    """Each chain link's absolute angle phi (n, 7) [rad] over ``pose``'s samples."""
    hip = pose.hip
    stance_knee, stance_ankle = pose.knees[:, STANCE_LEG], pose.ankles[:, STANCE_LEG]
    swing_knee, swing_ankle = pose.knees[:, SWING_LEG], pose.ankles[:, SWING_LEG]
    phi = np.empty((len(pose.t), 7))
    phi[:, 0] = pose.soles[:, STANCE_LEG]
    phi[:, 1] = hanging_angle(stance_knee, stance_ankle) + np.pi  # climbing from the ankle
    phi[:, 2] = hanging_angle(hip, stance_knee) + np.pi
    phi[:, 3] = np.pi - trunk_rad
    phi[:, 4] = hanging_angle(hip, swing_knee)
    phi[:, 5] = hanging_angle(swing_knee, swing_ankle)
    phi[:, 6] = pose.soles[:, SWING_LEG]
    return phi


def joint_angles(pose, trunk_rad: float = 0.0) -> np.ndarray:
    """The chain's joint angles q (n, 7) [rad]: each link's absolute angle less its parent's (the root's from the
    world), unwrapped over the samples, the first in [-pi/2, 3pi/2) as :func:`body.standing` writes them."""
    phi = absolute_angles(pose, trunk_rad)
    q = phi.copy()
    for i, p in enumerate(PARENTS):
        if p >= 0:
            q[:, i] = phi[:, i] - phi[:, p]
    q = np.unwrap(q, axis=0)
    # the first sample in [-pi/2, 3pi/2), as body.standing() writes a link turned over (pi, not -pi)
    return q - 2.0 * np.pi * np.floor((q[:1] + 0.5 * np.pi) / (2.0 * np.pi))


def wrapped(angle):
    """``angle`` [rad] (any shape) brought into (-pi, pi]: an angle, or a difference of two, read the short way."""
    return np.angle(np.exp(1j * angle))


def physical_angles(q: np.ndarray) -> np.ndarray:
    """The orthosis's joint angles (n, 6) [rad] (:data:`PHYSICAL`) from the chain's (n, 7), in (-pi, pi]. A torque
    tau_phys at those joints is the generalised force PHYSICAL_FROM_DRIVEN^T tau_phys on the driven q."""
    return wrapped(q[:, ACTUATED] @ PHYSICAL_FROM_DRIVEN.T + PHYSICAL_OFFSET)


@dataclass(frozen=True)
class GaitJoints:
    """A step's reference in the chain's joints: times t (n,) [s], q (n, 7) [rad], q_dot [rad/s], q_ddot
    [rad/s^2], and the chain's root [m]: the stance heel, which the front foot rolls on, then stands on."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    root: np.ndarray


def gait_joints(step: Step, biped: Biped, rate_hz: float = 1000.0, trunk_rad: float = 0.0,
                samples: int | None = None) -> GaitJoints:
    """``step``'s joint reference for :func:`body.biped_chain` rooted at the stance heel (``pivot="heel"``), sampled
    at ``rate_hz`` over [0, T_c) (or ``samples`` samples from 0, which may reach T_c): the pattern's angles through a
    quintic interpolating spline, whose first and second derivatives are the rates and accelerations (the pattern's own
    splines are twice differentiable; the knees' inverse kinematics is smooth where it has a solution)."""
    n = max(int(round(step.step_period_s * rate_hz)), 8) if samples is None else samples
    t = np.arange(n) / rate_hz
    pose = step_pose(step, biped, t)
    q = joint_angles(pose, trunk_rad)
    spline = make_interp_spline(t, q, k=5, axis=0)
    heel = sole_point(pose.ankles[0, STANCE_LEG], pose.soles[0, STANCE_LEG], -biped.foot.heel_behind_ankle_m, biped)
    return GaitJoints(t, q, spline(t, 1), spline(t, 2), np.array([float(heel[0]), float(heel[1])]))
