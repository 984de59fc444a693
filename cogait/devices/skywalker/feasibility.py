"""Whether a stance plan can be walked by a passive leg on a treadmill that only pushes (SEED-NOTES 002: "feasible
is more than reachable"): the contact force the plan needs, by inverse dynamics along it.

Along the planned path x0(t) of the heel (the contact point of the stance), the leg's angles are the path's inverse
kinematics, their rates and accelerations J^-1 x0_dot and J^-1 (x0_ddot - J_dot q_dot), and the force the
treadmill must exert at the heel for the passive leg to follow is eq. (8) solved for it,

    F = J^-T (M q_ddot + C q_dot + G),

which must push (F_z >= 0) and stay inside the belt's friction cone (|F_x| <= mu F_z) everywhere, with the heel
inside its reach. This is the check behind the default geometry's hip height, and the paper geometry's report.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogait.devices.skywalker.planner import PLAN, stance_path
from cogait.models import offset_link as ol
from cogait.models.link_point import jacobian, point_bias_acceleration, point_inverse_kinematics, point_position


@dataclass(frozen=True)
class Feasibility:
    """The needed force along a plan: its times [s], the force [N] (x, z), whether the heel could reach each point,
    the knee's angle [rad] and the toe's height above the heel [m] there."""

    t_s: np.ndarray
    force_n: np.ndarray
    reachable: np.ndarray
    knee_rad: np.ndarray
    toe_above_heel_m: np.ndarray

    @property
    def min_normal_n(self) -> float:
        """The least vertical force the plan needs [N] (negative: a pull the treadmill cannot give)."""
        return float(np.nanmin(self.force_n[:, 1]))

    def friction_needed(self) -> float:
        """The largest |F_x| / F_z along the plan (inf where F_z <= 0)."""
        fz = self.force_n[:, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(fz > 0.0, np.abs(self.force_n[:, 0]) / fz, np.inf)
        return float(np.max(ratio))


def stance_forces(plan: np.ndarray, leg: np.ndarray, heel: np.ndarray, toe: np.ndarray,
                  samples: int = 401) -> Feasibility:
    """The force the treadmill must exert on the heel of ``leg`` along the packed ``plan`` (see the module
    docstring), at ``samples`` times over the stance (its ends excluded, where the plan's speed jumps), and how far
    the ``toe`` is above the heel there (the heel is the contact point only while that is positive)."""
    t0, t_f = float(plan[PLAN.ix.t0]), float(plan[PLAN.ix.t_f])
    t = t0 + np.linspace(0.0, t_f, samples + 2)[1:-1]
    path = stance_path(plan, t)
    forces = np.empty((len(t), 2))
    reachable = np.empty(len(t), dtype=bool)
    knees = np.empty(len(t))
    toe_above = np.empty(len(t))
    for i, (x, z, vx, vz, ax, az) in enumerate(path):
        q1, q2, ok = point_inverse_kinematics(x, z, 1.0, heel)
        reachable[i], knees[i] = ok, q2
        toe_above[i] = point_position(q1, q2, toe)[1] - z
        j = jacobian(np.array([q1, q2]), heel)
        if not ok or abs(np.linalg.det(j)) < 1e-9:
            forces[i] = np.nan
            continue
        qd = np.linalg.solve(j, [vx, vz])
        bias = np.array(point_bias_acceleration(q1, q2, qd[0], qd[1], heel))
        qdd = np.linalg.solve(j, np.array([ax, az]) - bias)
        tau = np.array(ol.inverse_dynamics(q1, q2, qd[0], qd[1], qdd[0], qdd[1], leg))
        forces[i] = np.linalg.solve(j.T, tau)
    return Feasibility(t, forces, reachable, knees, toe_above)
