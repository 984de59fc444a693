"""The exoskeleton's default step rule across steps (adaptation_law.StepAdaptation, ``step = "newton"``): a
Gauss-Newton step on the patient's torques, with the patient's stiffness learnt from the torques of the last two
steps.

**Why the law's own update falls short.** Eqs. (20)-(21) turn the patient's torque into an acceleration to match
(delta q_ddot = -M^-1 tau): near the patient's gait p* the update after a step on p is F(p) ~ G (p* - p), with G
set by how hard the patient pushes (eq. 22's K, which the law does not know). For D_s the seed's omega = 1 gives
G ~ 1 on the seed's patient; for T_c, G is 0.04-0.2: a change of period is not a change of amplitude, which the
-Omega^2 reading behind eq. (20)'s sign assumes. So a T_c gap closes by a tenth a step. Broyden's secant learns G
from the updates, but one rank-one correction a step learns only the direction the gait moved in, mostly D_s's.

**The model.** Eq. (22)'s patient pulls each orthosis joint j toward its own trajectory through a stiffness:
tau_j(t) = K_j (q*_j(t) - q_j(t)), q the angles walked. The patient's own angles are then q* = q + tau / K, and to
first order in the gait, q*(t) - r(t; p) = Q(t) (p* - p), with r the gait's steady pattern and Q = dr/dp at the
step's instants t (at a fixed time since the step began: that a patient who walks faster is further along at
time t is q*'s own motion, which to first order is the reference's). r is the steady pattern even where the step
walked a transition into the gait (transition.py): the patient's q* is a steady gait's, and the transition's offset
from the last step, read as a gap, cost the walk's patients 11-15 % away in T_c a fourth step. The law knows r,
Q, the torques and (in the walk) the angles walked; K and p* it does not. One step cannot tell them apart (tau is
K times an angle gap: twice K and half the gap give the same torques), two steps can:

1. **The first step** is the law's own update (the fit of eqs. 20-21): a probe that moves the gait.
2. **K** from each later pair of steps: between them the torque changed by delta tau = K (delta q* - delta q), with
   delta q* the patient's own motion between the two steps' instants (the reference's rate times their shift) and
   delta q the change of the angles walked there; by least squares over the points, joint by joint. A pair whose
   step was large is explained worse by this linear model and would mislead, so each joint keeps the estimate
   whose pair the model explained best (the least relative residual).
3. **The step**: p* - p = argmin sum_t,j (tau_j / K_j + q_j - r_j - (Q (p* - p))_j)^2, the patient's own angles
   against the reference, projected onto the pattern's two parameters; at most :data:`STEP_CAP` of each a step.

At the patient's gait the torque and the walked motion's offset from the reference vanish, and so does the step.
The torques and angles are read at the orthosis's own joints (joints.PHYSICAL), where eq. (22) acts and K is
diagonal. Offline (``cogait exoskeleton adapt``) the angles walked are the reference's; in the closed-loop walk
they are the encoders' (StrideData.angles), which differ by the tracking and by the blend from the landed state:
with the reference's angles instead, the walk's patients took four to six steps instead of three or four.

**Measured** (``cogait exoskeleton adapt``, 2026-12-21; patients on even grids over D_s 0.425-0.575 m x T_c
0.765-1.035 s around the nominal 0.5/0.9, gaps up to 15 %): within 1 % of both D_s and T_c after three steps in
all 48 of the 7 x 7 grid (median 0.04 %, worst 0.80 %) and all 80 of the 9 x 9 (worst 0.92 %), against 13 of the
80 within with Broyden's secant (median 3.8 %, worst 42 %); on the 6 x 8 and 8 x 6 grids one patient each misses,
at D_s 0.485-0.489 m and T_c 0.765 s (D_s -1.01 % and -1.10 %). Tried and worse, as patients missed of 48 on a
7 x 7 grid (its T_c values uneven, the same box): the Newton step on the law's own update (F's Jacobian from the
model, A K Q with A = dF/dtau: 12), the same with F's curvature added (31), K and p* fitted together to all the
steps so far (27), each new pair's K taken whatever its fit (6), a 10 % cap (1).
"""

from __future__ import annotations

import numpy as np

from cogait.devices.exoskeleton.joints import PHYSICAL_FROM_DRIVEN, wrapped

#: the most a step moves D_s or T_c, as a share of its value: a linear model's step from a 15 % gap, capped here,
#: lands within about 3 % of the patient, where the next step is accurate
STEP_CAP = 0.15
#: the chain's driven generalised forces to the orthosis's joint torques (joints.PHYSICAL_FROM_DRIVEN, inverted)
_PHYSICAL_FROM_GENERALISED = np.linalg.inv(PHYSICAL_FROM_DRIVEN)


class NewtonStep:
    """The step rule of the module docstring; one object per walk (it keeps the last step's torques and angles and
    its stiffness estimates)."""

    def __init__(self):
        self.stiffness = np.full(6, np.nan)  # K_j [N m/rad], NaN until a pair of steps has given one
        self.residual = np.full(6, np.inf)   # the relative residual of the pair each K_j came from
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def __call__(self, p: np.ndarray, times: np.ndarray, tau_generalised: np.ndarray, walked: np.ndarray,
                 reference: np.ndarray, reference_rates: np.ndarray, sensitivity: np.ndarray) -> np.ndarray | None:
        """The step from ``p`` (D_s [m], T_c [s]) after the step walked there: at the law's ``times`` (k,) [s] since
        it began, the patient's torques (k, 6) [N m] as the chain's driven generalised forces, the orthosis's
        angles walked, the reference's and its rates (k, 6) [rad, rad/s], Q there (k, 6, 2)
        (step_adaptation.angle_sensitivity). None where it cannot step yet (fewer than two joints' K known, or Q
        ill-conditioned): the law's own update instead."""
        tau = tau_generalised @ _PHYSICAL_FROM_GENERALISED
        if self._last is not None:
            self._learn(times, tau, walked, reference_rates)
        self._last = (times.copy(), tau, walked.copy(), reference_rates.copy())
        known = np.isfinite(self.stiffness)
        if known.sum() < 2:
            return None
        gap = (tau[:, known] / self.stiffness[known] + wrapped(walked - reference)[:, known]).reshape(-1)
        q = sensitivity[:, known].reshape(-1, 2)
        if np.linalg.cond(q) > 1e6:
            return None
        step = np.linalg.lstsq(q, gap, rcond=None)[0]
        return step * min(1.0, float(np.min(STEP_CAP * np.abs(p) / np.maximum(np.abs(step), 1e-300))))

    def _learn(self, times: np.ndarray, tau: np.ndarray, walked: np.ndarray, rates: np.ndarray) -> None:
        """K_j from the change since the last step (module docstring, 2), where its pair fits better than the
        one that gave the estimate held."""
        last_times, last_tau, last_walked, last_rates = self._last
        patient_moved = 0.5 * (rates + last_rates) * (times - last_times)[:, None]
        predicted = wrapped(walked - last_walked) - patient_moved  # -(delta tau) / K
        change = tau - last_tau
        power = (predicted ** 2).sum(axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            k = -(change * predicted).sum(axis=0) / power
            residual = np.sqrt(((change + k * predicted) ** 2).sum(axis=0) / (change ** 2).sum(axis=0))
        better = (power > 0.0) & np.isfinite(k) & (k > 0.0) & np.isfinite(residual) & (residual < self.residual)
        self.stiffness = np.where(better, k, self.stiffness)
        self.residual = np.where(better, residual, self.residual)
