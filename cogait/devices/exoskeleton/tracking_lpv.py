"""The exoskeleton's tracking error as a quasi-LPV system (seed 001, eqs. 13-14) and its H-infinity synthesis
(section IV, cogait.control.lpv_hinf).

**The model.** With the computed torque tau = M (q_ddot^d + u) + C q_dot^d + G of section III, the error
x = (q_dot - q_dot^d, q - q^d) of the six driven joints (the stance foot's angle on the ground is not driven)
obeys eq. (14): d/dt q~_dot = -N q~_dot + u + w, N = M^-1 C, with C the Coriolis matrix of Christoffel form
(cogait.models.planar_chain.coriolis_matrix; SEED-NOTES: C in -M^-1 C is the matrix, not the vector) on the chain
rooted at the stance heel, and w = M^-1 delta the composed disturbance.

**The scheduling parameters** (SEED-NOTES 001: few, from what varies most in M^-1 C over the gait). N is sampled
over the steps of the gaits the adaptation visits (:data:`GAITS`, each at its optimal pattern); rho_1, rho_2 are
the coordinates of N on the first two principal components of those samples (91 % and 7 % of N's variance over
the four gaits; the third has 1 %), centred and scaled to [-1, 1] over their range with a margin. rho is a
function of the state, rho(q, q_dot) = P (vec N(q, q_dot) - mean), so the system is quasi-LPV; the part of N
off the two components is left to w, as the seed leaves parametric errors to delta. The rate bounds v are the
largest |rho_dot| over the samples, with a margin.

**Scaling and weights** (SEED-NOTES 001: C1 and C2 are not given). The state is scaled as (q~_dot, omega q~),
omega the tracking bandwidth [rad/s], so both halves are in rad/s; z1 = omega (q~_dot + omega q~), a sliding
variable weighted to rad/s^2, and z2 = u (C2 = 0), so the gain gamma is between accelerations. Disturbance and
control enter alike (B1 = B2 = [I; 0]): X >= I / k_max bounds the feedback's gain by k_max [1/s] (the module
docstring of lpv_hinf says why it must be bounded). omega = 20 rad/s and k_max = 100 /s give a PD-like feedback
(position gains about 600 /s^2, rate gains about 70 /s) whose slowest closed-loop poles are near -9 rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cogait.control.lpv_hinf import LpvPlant, Synthesis, SynthesisOptions, synthesize
from cogait.devices.exoskeleton.body import Biped, biped_chain
from cogait.devices.exoskeleton.joints import ACTUATED, gait_joints
from cogait.errors import ConfigError, check_positive, check_range
from cogait.models.planar_chain import coriolis_matrix, mass_matrix

#: the gaits (D_s [m], T_c [s]) whose steps the scheduling parameters cover: the seed's nominal, the seed's
#: first and second steps of Fig. 7 and its patient (section VI)
GAITS = ((0.5, 0.9), (0.45, 0.9), (0.54, 0.86), (0.58, 0.8))
#: the driven joints
DRIVEN = 6


@dataclass(frozen=True)
class TrackingDesign:
    """The synthesis's choices: the bandwidth omega [rad/s] of the state's scaling and of z1, the gain bound k_max
    [1/s], the scheduling parameters' count, the margins on their range and rates [1], the gaits sampled and at
    what rate [Hz], and the LMI solve's options (grid, basis, margin eps, solver, and the region eq. (17) is imposed
    on: the grid's points, or the box's corners with convexity between them, ``control.lpv_hinf.REGIONS``)."""

    bandwidth_rad_s: float = 20.0
    gain_bound_per_s: float = 100.0
    parameters: int = 2
    range_margin: float = 0.1
    rate_margin: float = 0.25
    gaits: tuple[tuple[float, float], ...] = GAITS
    sample_hz: float = 200.0
    grid: int = 5
    basis: str = "affine"
    margin: float = 1e-3
    solver: str = "CLARABEL"
    region: str = "grid"

    def __post_init__(self):
        check_positive("bandwidth_rad_s", self.bandwidth_rad_s, "rad/s")
        check_positive("gain_bound_per_s", self.gain_bound_per_s, "1/s")
        check_range("parameters", self.parameters, 1, 4)
        check_range("range_margin", self.range_margin, 0.0, 2.0)
        check_range("rate_margin", self.rate_margin, 0.0, 5.0)
        check_range("sample_hz", self.sample_hz, 20.0, 5000.0, "Hz")
        if not self.gaits:
            raise ConfigError("gaits", self.gaits, "at least one (D_s, T_c) pair", "m, s")
        _ = self.options  # the solve's own checks, before any gait is sampled

    @property
    def options(self) -> SynthesisOptions:
        return SynthesisOptions(self.grid, self.basis, 1.0 / self.gain_bound_per_s, self.margin, self.solver,
                                region=self.region)


def coupling(q: np.ndarray, qd: np.ndarray, links: np.ndarray) -> np.ndarray:
    """N = M^-1 C (6, 6) [1/s] of the driven joints at (q, q_dot) (the chain's seven joints)."""
    m = mass_matrix(q, links)[ACTUATED, ACTUATED]
    c = coriolis_matrix(q, qd, links)[ACTUATED, ACTUATED]
    return np.linalg.solve(m, c)


@dataclass(frozen=True)
class Scheduling:
    """rho(q, q_dot): the mean of vec N, the principal directions P (m, 36), the centre and half-range of their
    coordinates (so that rho is in [-1, 1]), the rate bounds v (m,) [1/s] of the scaled rho, and the share of N's
    variance over the samples that the m directions carry."""

    mean: np.ndarray
    directions: np.ndarray
    centre: np.ndarray
    half_range: np.ndarray
    rate: np.ndarray
    explained: float

    def rho(self, n_matrix: np.ndarray) -> np.ndarray:
        """The scaled parameters (m,) of N (6, 6)."""
        return (self.directions @ (n_matrix.reshape(-1) - self.mean) - self.centre) / self.half_range

    def n_at(self, rho) -> np.ndarray:
        """N (6, 6) of the scaled parameters rho: the model's N, on the m directions."""
        coords = self.centre + self.half_range * np.asarray(rho, dtype=float)
        return (self.mean + coords @ self.directions).reshape(DRIVEN, DRIVEN)


def gait_couplings(design: TrackingDesign, biped: Biped) -> list[np.ndarray]:
    """N over each of the design's gaits' steps (samples at ``sample_hz``), each gait at its optimal pattern."""
    from cogait.devices.exoskeleton.pattern import plan_step
    from cogait.devices.exoskeleton.pattern_search import search

    links = biped_chain(biped, "heel")
    out = []
    for ds, tc in design.gaits:
        best = search(ds, tc, biped)
        if not best.criterion.feasible:
            raise ConfigError("gaits", (ds, tc), "gaits whose walking pattern has a solution", "m, s")
        ref = gait_joints(plan_step(ds, tc, best.x_ed, best.x_sd, biped), biped, design.sample_hz)
        out.append(np.array([coupling(q, qd, links) for q, qd in zip(ref.q, ref.qd, strict=True)]))
    return out


def scheduling(couplings: list[np.ndarray], design: TrackingDesign) -> Scheduling:
    """The principal directions of N over the samples, their scaled range and rate bounds (module docstring)."""
    flat = np.concatenate([n.reshape(len(n), -1) for n in couplings])
    mean = flat.mean(axis=0)
    _, spread, vt = np.linalg.svd(flat - mean, full_matrices=False)
    directions = vt[:design.parameters]
    coords = [(n.reshape(len(n), -1) - mean) @ directions.T for n in couplings]
    every = np.concatenate(coords)
    low, high = every.min(axis=0), every.max(axis=0)
    centre = 0.5 * (low + high)
    half = 0.5 * (high - low) * (1.0 + design.range_margin)
    # the rates within each gait's step (a step's samples are 1 / sample_hz apart)
    rates = np.max([np.abs(np.diff(c, axis=0)).max(axis=0) for c in coords], axis=0) * design.sample_hz
    share = float(np.sum(spread[:design.parameters] ** 2) / np.sum(spread ** 2))
    return Scheduling(mean, directions, centre, half, rates / half * (1.0 + design.rate_margin), share)


def error_plant(sched: Scheduling, design: TrackingDesign) -> LpvPlant:
    """Eq. (14) in the scaled state (q~_dot, omega q~), rho in [-1, 1]^m (module docstring)."""
    n, w = DRIVEN, design.bandwidth_rad_s
    a0 = np.zeros((2 * n, 2 * n))
    a0[:n, :n] = -sched.n_at(np.zeros(len(sched.centre)))
    a0[n:, :n] = w * np.eye(n)
    a = np.zeros((len(sched.centre), 2 * n, 2 * n))
    for i in range(len(sched.centre)):
        a[i, :n, :n] = -(sched.half_range[i] * sched.directions[i]).reshape(n, n)
    b = np.vstack([np.eye(n), np.zeros((n, n))])
    c1 = w * np.hstack([np.eye(n), np.eye(n)])
    return LpvPlant(a0, a, b, b, c1, np.zeros((n, 2 * n)), sched.rate)


@dataclass(frozen=True)
class TrackingController:
    """The synthesised state feedback of eq. (18) with what made it: u = F(rho(q, q_dot)) (q~_dot, omega q~)."""

    design: TrackingDesign
    sched: Scheduling
    plant: LpvPlant
    synthesis: Synthesis
    extra: dict = field(default_factory=dict)

    def rho(self, q: np.ndarray, qd: np.ndarray, links: np.ndarray) -> np.ndarray:
        """The scheduling parameters (m,) at the state (q, q_dot) of the chain's seven joints (not clipped)."""
        return self.sched.rho(coupling(q, qd, links))

    def error_state(self, q, qd, q_ref, qd_ref) -> np.ndarray:
        """The scaled error x = (q~_dot, omega q~) (12,) of the driven joints."""
        w = self.design.bandwidth_rad_s
        return np.concatenate([qd[ACTUATED] - qd_ref[ACTUATED], w * (q[ACTUATED] - q_ref[ACTUATED])])

    def feedback(self, rho: np.ndarray, x: np.ndarray) -> np.ndarray:
        """u [rad/s^2] (6,) of eq. (18), F(rho) x, rho clipped to its box."""
        return self.synthesis.gain_at(self.plant, np.clip(rho, -1.0, 1.0)) @ x


def synthesize_tracking(biped: Biped, design: TrackingDesign = TrackingDesign()) -> TrackingController:
    """Sample N over the design's gaits, choose rho, and solve eq. (17) on the grid."""
    sched = scheduling(gait_couplings(design, biped), design)
    plant = error_plant(sched, design)
    return TrackingController(design, sched, plant, synthesize(plant, design.options))
