"""The choice of (x_ed, x_sd) that keeps the ZMP nearest the support polygon's centre: eq. (6)'s J minimised over
(0, 0.5 D_s)^2 (seed 001, section II-C).

Three optimisers, each a descent on J with central differences:

- ``seed``: eq. (7) as the seed runs it, X_{n+1} = X_n - eta grad J, clipped to the box, with J = 0 where the legs'
  inverse kinematics has no solution; a step that lands there (grad J = 0) moves perpendicular to the last
  nonzero gradient until it is back in the domain. An independent study found that rule stuck outside the
  domain for eta >= 0.1 and slow below: kept as the seed's option.
- ``projected``: the same direction with a backtracking (Armijo) line search, each trial point projected onto the
  box and rejected where no pattern exists, so every iterate is feasible and J never rises. A start outside the
  domain moves first to the feasible point of a coarse grid nearest it.
- ``gauss_newton`` (the default): ``projected``'s backtracking and projection along the Gauss-Newton direction
  -(A^T A)^-1 A^T r of J = |r|^2 (J is a mean of squares: r the ZMP's offsets from the support's centre, A their
  Jacobian, by one-sided differences), first trying the whole step. Steepest descent zig-zags down J's narrow
  valley (about a thousand evaluations from the box's centre); this direction reaches the same optimum in tens.

Both stop when a step changes J by less than ``tol`` or after ``max_iterations``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cogait.devices.exoskeleton.body import Biped
from cogait.devices.exoskeleton.pattern import PatternShape
from cogait.devices.exoskeleton.zmp import Criterion, StepFamily
from cogait.errors import ConfigError, check_positive

OPTIMISERS = ("gauss_newton", "projected", "seed")
#: the central difference's step [m]
GRADIENT_STEP_M = 1e-4
#: a Gauss-Newton step shorter than this ends the search [m] (a hundredth of a millimetre of the hip: the
#: one-sided differences' own bias is of that order)
STEP_TOLERANCE_M = 1e-5


@dataclass(frozen=True)
class PatternRequest:
    """What ``cogait exoskeleton pattern`` is asked: the step's length D_s [m] and period T_c [s], the optimiser,
    its rate eta [1], where it starts (x_ed, x_sd) [m] (the box's centre when not given), and the pattern's
    shape."""

    Ds: float = 0.5
    Tc: float = 0.9
    optimiser: str = "gauss_newton"
    rate: float = 10.0
    start_x_ed_m: float | None = None
    start_x_sd_m: float | None = None
    shape: PatternShape = field(default_factory=PatternShape)

    def __post_init__(self):
        check_positive("Ds", self.Ds, "m")
        check_positive("Tc", self.Tc, "s")
        if self.optimiser not in OPTIMISERS:
            raise ConfigError("optimiser", self.optimiser, f"one of {', '.join(OPTIMISERS)}")
        check_positive("rate", self.rate, "1")
        if (self.start_x_ed_m is None) != (self.start_x_sd_m is None):
            raise ConfigError("start_x_sd_m" if self.start_x_sd_m is None else "start_x_ed_m", None,
                              "given with the other start coordinate, or both left out")
        for name in ("start_x_ed_m", "start_x_sd_m"):
            value = getattr(self, name)
            if value is not None and not 0.0 < value < 0.5 * self.Ds:
                raise ConfigError(name, value, f"inside (0, {0.5 * self.Ds:g}) (0.5 D_s)", "m")

    @property
    def start(self) -> tuple[float, float] | None:
        return None if self.start_x_ed_m is None else (self.start_x_ed_m, self.start_x_sd_m)


@dataclass(frozen=True)
class SearchResult:
    """Where the search ended: (x_ed, x_sd) [m], its criterion, the iterates visited, J's evaluations."""

    x_ed: float
    x_sd: float
    criterion: Criterion
    path: np.ndarray
    evaluations: int
    converged: bool
    notes: list[str] = field(default_factory=list)


class _Objective:
    """J at (x_ed, x_sd), counted; the box (0, 0.5 D_s)^2 kept a gradient step inside its open ends."""

    def __init__(self, ds, tc, biped, shape):
        self.family, self.count = StepFamily(ds, tc, biped, shape), 0
        self.low, self.high = 2.0 * GRADIENT_STEP_M, 0.5 * ds - 2.0 * GRADIENT_STEP_M

    def __call__(self, x) -> Criterion:
        self.count += 1
        return self.family.criterion(float(x[0]), float(x[1]))

    def clip(self, x):
        return np.clip(x, self.low, self.high)

    def residuals(self, x) -> tuple[np.ndarray | None, Criterion]:
        self.count += 1
        return self.family.residuals(float(x[0]), float(x[1]))

    def gauss_newton(self, x, r=None) -> tuple[np.ndarray, np.ndarray] | None:
        """J's gradient and the Gauss-Newton direction at x (whose residuals ``r`` are known, or found), from
        one-sided differences of the residuals (forward, or backward where the forward neighbour has no pattern:
        the direction needs no more, and each costs one J); None where neither neighbour has one."""
        r = self.residuals(x)[0] if r is None else r
        if r is None:
            return None
        columns = []
        for i in range(2):
            e = np.zeros(2)
            e[i] = GRADIENT_STEP_M
            for sign in (1.0, -1.0):
                other, _ = self.residuals(x + sign * e)
                if other is not None:
                    columns.append(sign * (other - r) / GRADIENT_STEP_M)
                    break
            else:
                return None
        a = np.stack(columns, axis=1)
        gradient = 2.0 * a.T @ r
        return gradient, -np.linalg.lstsq(a, r, rcond=None)[0]

    def gradient(self, x) -> np.ndarray:
        """Central differences of J; zero where J's neighbours are not all feasible (J is the seed's 0 there)."""
        grad = np.zeros(2)
        for i in range(2):
            e = np.zeros(2)
            e[i] = GRADIENT_STEP_M
            up, down = self(x + e), self(x - e)
            grad[i] = (up.J - down.J) / (2.0 * GRADIENT_STEP_M)
        return grad


def search(step_length_m: float, step_period_s: float, biped: Biped, start: tuple[float, float] | None = None,
           optimiser: str = "gauss_newton", rate: float = 1.0, tol: float = 1e-9, max_iterations: int = 200,
           shape: PatternShape | None = None) -> SearchResult:
    """Minimise J over (x_ed, x_sd) from ``start`` [m] (default the box's centre) with ``optimiser``; ``rate`` is
    eta of eq. (7) [1] (for ``projected``, the line search's first try): J is in m^2 and its gradient in m, so
    eta grad J is a length."""
    if optimiser not in OPTIMISERS:
        raise ConfigError("optimiser", optimiser, f"one of {', '.join(OPTIMISERS)}")
    check_positive("rate", rate, "1")
    shape = PatternShape() if shape is None else shape
    f = _Objective(step_length_m, step_period_s, biped, shape)
    x = f.clip(np.array(start if start is not None else (0.25 * step_length_m, 0.25 * step_length_m), float))
    if optimiser == "seed":
        return _seed(f, x, rate, tol, max_iterations)
    return _projected(f, x, rate, tol, max_iterations, gauss_newton=optimiser == "gauss_newton")


def _nearest_feasible(f: _Objective, x: np.ndarray) -> tuple[np.ndarray, Criterion] | None:
    grid = np.linspace(f.low, f.high, 12)
    best = None
    for a in grid:
        for b in grid:
            c = f(np.array([a, b]))
            if c.feasible:
                d = math.hypot(a - x[0], b - x[1])
                if best is None or d < best[0]:
                    best = (d, np.array([a, b]), c)
    return None if best is None else (best[1], best[2])


def _projected(f: _Objective, x, rate, tol, max_iterations, gauss_newton: bool = False) -> SearchResult:
    notes = []
    here = f(x)
    if not here.feasible:
        found = _nearest_feasible(f, x)
        if found is None:
            return SearchResult(float(x[0]), float(x[1]), here, x[None], f.count, False,
                                ["no (x_ed, x_sd) in the box has a pattern: the legs cannot reach"])
        x, here = found
        notes.append(f"started outside the domain; moved to ({x[0]:.4f}, {x[1]:.4f})")
    path = [x.copy()]
    converged = False
    residuals = None  # at x, where the line search found them
    for _ in range(max_iterations):
        if gauss_newton:
            found = f.gauss_newton(x, residuals)
            grad, direction = found if found is not None else (f.gradient(x), None)
        else:
            grad, direction = f.gradient(x), None
        if not np.all(np.isfinite(grad)) or not grad.any():
            converged = True
            break
        if direction is None:  # steepest descent, the line search's first try ``rate``
            direction, step = -grad, rate
        elif np.linalg.norm(f.clip(x + direction) - x) < STEP_TOLERANCE_M:  # already at the optimum
            converged = True
            break
        else:
            step = 1.0
        accepted = False
        while step > 1e-8:
            trial = f.clip(x + step * direction)
            residuals, c = f.residuals(trial) if gauss_newton else (None, f(trial))
            # Armijo on the projected step: a decrease at least a tenth of the linear model's
            if c.feasible and c.J <= here.J - 0.1 * grad @ (x - trial):
                accepted = True
                break
            step *= 0.5
        if not accepted:
            converged = True
            break
        change = here.J - c.J
        x, here = trial, c
        path.append(x.copy())
        if change < tol:
            converged = True
            break
    return SearchResult(float(x[0]), float(x[1]), here, np.array(path), f.count, converged, notes)


def _seed(f: _Objective, x, rate, tol, max_iterations) -> SearchResult:
    here = f(x)
    path, last_grad, converged, notes = [x.copy()], None, False, []
    for _ in range(max_iterations):
        grad = f.gradient(x) if here.feasible else np.zeros(2)
        if grad.any():
            last_grad = grad
            new = f.clip(x - rate * grad)
        elif last_grad is not None:  # outside the domain: perpendicular to the last nonzero gradient (section II-C)
            perpendicular = np.array([-last_grad[1], last_grad[0]])
            new = f.clip(x + rate * perpendicular)
        else:
            notes.append("the start has no pattern and no gradient was ever found: the seed's rule cannot move")
            break
        c = f(new)
        change = abs(here.J - c.J)
        x, here = new, c
        path.append(x.copy())
        if here.feasible and change < tol:
            converged = True
            break
    if not here.feasible:
        notes.append("ended outside the domain (J = 0 there): the seed's rule did not find its way back")
    return SearchResult(float(x[0]), float(x[1]), here, np.array(path), f.count, converged and here.feasible,
                        notes)
