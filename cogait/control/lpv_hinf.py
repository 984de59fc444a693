"""State-feedback H-infinity synthesis for quasi-LPV systems with bounded parameter rates (seed 001, section IV,
after Wu, Yang, Packard and Becker 1996): eqs. (15)-(18) as a semidefinite program, gridded over the parameters.

The plant (eq. 15), every parameter scaled to [-1, 1]:

    x_dot = A(rho) x + B1 w + B2 u,   z = [C1 x; C2 x + u],   A(rho) = A_0 + sum_i rho_i A_i,   |rho_dot_i| <= v_i

(B1, B2, C1, C2 constant: the tracking-error model of eq. (14) has them so). The unknown is X(rho) = sum_j f_j(rho)
X_j on a basis of functions f: "affine" is {1, rho_1, ..., rho_m}, "constant" is {1} (a single quadratic Lyapunov
function, which ignores the rates). At each of the L^m grid points and each of the 2^m sign patterns s of the
rate term, eq. (17):

    [[G_s(rho), X C1^T, B1], [C1 X, -I, 0], [B1^T, 0, -gamma^2 I]] < 0,
    G_s(rho) = -sum_i s_i v_i dX/drho_i + Ahat X + X Ahat^T - B2 B2^T,   Ahat = A - B2 C2,

and X(rho) >= x_floor I, which for X affine in rho the box's 2^m corners imply everywhere: 2^m L^m + 2^m
inequalities (the seed counts (2^m + 1) L^m, the floor at every point; the constant basis has no rate term, so its
2^m patterns are one and it needs L^m + 1). Solved in the equivalent form of the Schur complement of the
-gamma^2 I block,

    [[G_s(rho) + gamma^-2 B1 B1^T, X C1^T], [C1 X, -I]] <= -eps I,

linear in X and in gamma^-2, which the solver maximises: LMIs of n + q1 rows instead of n + q1 + p. The feedback
is eq. (18), u = -(B2^T X(rho)^-1 + C2) x.

**Why a floor on X.** Where w and u enter alike (B1 = B2, as in eq. 14), u = -w cancels any disturbance, and the
infimum of gamma is approached with X -> 0 and gains -> infinity (the infimum is the weight on u, not attained).
X >= x_floor I bounds the gain, |B2^T X^-1| <= |B2| / x_floor, and makes the minimum well posed.

**Why the margin.** The inequalities are imposed at the grid's points only; between them they are quadratic in
rho. :func:`certify` re-evaluates eq. (17) as printed on a grid ``per_interval`` times finer: a denser sample. The
strict margin eps leaves the inequalities room to stay negative between the points, and the sample's bound below
proves that they do.

**A proof for the whole box** (``region="box"``, after Gahinet, Apkarian and Chilali 1996, "Affine
parameter-dependent Lyapunov functions and real parametric uncertainty", IEEE TAC 41(3)). Eq. (17)'s left-hand side
L(rho) is quadratic in rho, and its second derivative along rho_i is [[2 He(A_i X_i), 0], [0, 0]] (He(M) = M +
M^T): where every He(A_i X_i) >= 0, v^T L(rho) v is convex along each parameter, so its largest value over the box
is at a corner. Eq. (17) at the 2^m corners and He(A_i X_i) >= 0 for each i then hold it for every rho of the box:
2^m (2^m + 1) + m inequalities (22 for m = 2, against 104 on the 5 x 5 grid), at the price of the m convexity
constraints' conservatism. A constant X has no curvature (L is affine in rho): its corners alone prove it.

**Certified between the points.** Whatever the region solved, :func:`certify` bounds L over the whole box from its
sample and the solved X's curvature: on a cell of the sample h wide, with delta_i = max(0, -lambda_min(He(A_i
X_i))), v^T L v + sum_i delta_i (rho_i - c_i)^2 is convex along each parameter, so L is at most the sample's largest
eigenvalue plus sum_i delta_i (h / 2)^2 (``box_bound``; below zero: eq. (17) holds at every rho of the box and every
rate within its bounds). A sample fine enough proves a grid's design; the corners alone prove a box's.
"""

from __future__ import annotations

import itertools
import time
import warnings
from dataclasses import dataclass

import numpy as np

from cogait.errors import ConfigError, check_positive, check_range

#: the open solvers of semidefinite programs that cvxpy drives and cogait installs
SOLVERS = ("CLARABEL", "SCS")
#: the bases X(rho) may be written on
BASES = ("affine", "constant")
#: where eq. (17) is imposed: at the grid's points (the seed's), or at the box's corners with convexity between them
REGIONS = ("grid", "box")


@dataclass(frozen=True)
class LpvPlant:
    """Eq. (15)'s data: A_0 (n, n), A_i (m, n, n) for rho in [-1, 1]^m, B1 (n, p), B2 (n, q2), C1 (q1, n), C2 (q2, n),
    and the rate bounds v (m,) [1/s] of the scaled parameters."""

    a0: np.ndarray
    a: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    c1: np.ndarray
    c2: np.ndarray
    rate: np.ndarray

    def __post_init__(self):
        n = self.a0.shape[0]
        if self.a0.shape != (n, n) or self.a.shape[1:] != (n, n) or self.a.shape[0] != self.rate.shape[0]:
            raise ConfigError("a", self.a.shape, f"(m, {n}, {n}) with one rate bound per parameter")
        if self.b1.shape[0] != n or self.b2.shape[0] != n or self.c1.shape[1] != n:
            raise ConfigError("b1/b2/c1", (self.b1.shape, self.b2.shape, self.c1.shape), f"{n} states")
        if self.c2.shape != (self.b2.shape[1], n):
            raise ConfigError("c2", self.c2.shape, f"({self.b2.shape[1]}, {n})")
        if np.any(self.rate < 0.0) or not np.all(np.isfinite(self.rate)):
            raise ConfigError("rate", self.rate, "finite and >= 0", "1/s")

    @property
    def states(self) -> int:
        return self.a0.shape[0]

    @property
    def parameters(self) -> int:
        return self.a.shape[0]

    def a_at(self, rho) -> np.ndarray:
        """A(rho) (n, n)."""
        return self.a0 + np.tensordot(np.asarray(rho, dtype=float), self.a, axes=1)


@dataclass(frozen=True)
class SynthesisOptions:
    """How to solve: L grid points per parameter, X's basis, the floor on X, the strict margin eps, the solver, its
    tolerance, and the region eq. (17) is imposed on (:data:`REGIONS`; "box" ignores the grid)."""

    grid: int = 5
    basis: str = "affine"
    x_floor: float = 1e-3
    margin: float = 1e-4
    solver: str = "CLARABEL"
    tolerance: float = 1e-6
    region: str = "grid"

    def __post_init__(self):
        check_range("grid", self.grid, 2, 25)
        if self.basis not in BASES:
            raise ConfigError("basis", self.basis, f"one of {', '.join(BASES)}")
        check_positive("x_floor", self.x_floor)
        check_positive("margin", self.margin)
        check_range("tolerance", self.tolerance, 1e-12, 1e-3)
        if self.solver not in SOLVERS:
            raise ConfigError("solver", self.solver, f"one of {', '.join(SOLVERS)}")
        if self.region not in REGIONS:
            raise ConfigError("region", self.region, f"one of {', '.join(REGIONS)}")

    @property
    def points_per_axis(self) -> int:
        """The points per parameter eq. (17) is imposed at: the grid's, or the box's two ends."""
        return 2 if self.region == "box" else self.grid


@dataclass(frozen=True)
class Synthesis:
    """The solved X(rho): gamma, whether the solver found the inequalities feasible (and its status), X_j (k, n, n)
    on the basis, the points per parameter eq. (17) was imposed at, the inequalities' count, the solve's time [s],
    the margin and the region (:data:`REGIONS`)."""

    gamma: float
    feasible: bool
    status: str
    x: np.ndarray
    basis: str
    grid: int
    lmi_count: int
    solve_s: float
    margin: float
    region: str = "grid"

    def x_at(self, rho) -> np.ndarray:
        """X(rho) (n, n)."""
        if self.basis == "constant":
            return self.x[0]
        return self.x[0] + np.tensordot(np.asarray(rho, dtype=float), self.x[1:], axes=1)

    def gain_at(self, plant: LpvPlant, rho) -> np.ndarray:
        """Eq. (18)'s F(rho) (q2, n), u = F x: -(B2^T X(rho)^-1 + C2)."""
        return -(np.linalg.solve(self.x_at(rho), plant.b2).T + plant.c2)


def _solver_settings(options: SynthesisOptions) -> dict:
    """The solver's stopping tolerances (feasibility and gap) at ``options.tolerance``, and Clarabel's linear algebra.
    The certificate, not the solver's own accuracy, decides whether the result holds, so 1e-6 is enough: Clarabel's
    1e-8 costs a few more interior-point iterations, and gamma agrees to 1e-6 (the exoskeleton's design: 1.329910 at
    1e-6 and 1e-7). Its KKT systems (104 dense 171-row blocks on 235 unknowns for the affine 5 x 5 grid) are
    factored by faer's supernodal LDL on one thread: 9.0 s where QDLDL's took 12.2 s, in the same runs on this
    2-core host (faer's threads cost more than they bring there)."""
    if options.solver == "CLARABEL":
        t = options.tolerance
        return {"tol_feas": t, "tol_gap_abs": t, "tol_gap_rel": t, "direct_solve_method": "faer", "max_threads": 1}
    return {"eps_abs": options.tolerance, "eps_rel": options.tolerance}


def grid_points(parameters: int, per_axis: int) -> np.ndarray:
    """The L^m points of [-1, 1]^m, L = ``per_axis`` evenly spaced per parameter (per_axis^m, m)."""
    axis = np.linspace(-1.0, 1.0, per_axis)
    points = list(itertools.product(axis, repeat=parameters))
    return np.array(points, dtype=float).reshape(len(points), parameters)


def _signs(parameters: int) -> list[np.ndarray]:
    return [np.array(s, dtype=float) for s in itertools.product((-1.0, 1.0), repeat=parameters)]


def lmi_count(parameters: int, per_axis: int, basis: str, region: str = "grid") -> int:
    """The inequalities solved: eq. (17)'s 2^m L^m for the affine basis (L^m for the constant one), and X(rho) >=
    x_floor I at the box's 2^m corners (once for the constant X): the seed's count, (2^m + 1) L^m, less the floors
    that the corners' imply (:func:`_is_floor_point`). The box: L = 2, and the affine X's m convexity constraints."""
    if region == "box":
        per_axis = 2
    if basis == "affine":
        return 2 ** parameters * per_axis ** parameters + 2 ** parameters + (parameters if region == "box" else 0)
    return per_axis ** parameters + 1


def _is_floor_point(rho: np.ndarray, count: int) -> bool:
    """Whether X(rho) >= x_floor I is imposed at ``rho``: X is affine in rho, so its smallest eigenvalue is concave
    and the floor at the box's corners holds at every point of the box (the grid's other points would repeat it,
    a fifth of the affine 5 x 5 problem's cones); a constant X needs it once, at the first point."""
    if count == 1:
        return bool(np.all(rho == -1.0))
    return bool(np.all(np.abs(rho) == 1.0))


def _symmetric_basis(n: int) -> np.ndarray:
    """The symmetric matrices E_ab (a <= b), flattened column-major: (n * n, n (n + 1) / 2), so that vec(X) = E x
    for x the upper triangle of a symmetric X."""
    pairs = [(a, b) for b in range(n) for a in range(b + 1)]
    out = np.zeros((n * n, len(pairs)))
    for k, (a, b) in enumerate(pairs):
        out[a + n * b, k] = 1.0
        out[b + n * a, k] = 1.0
    return out


def _unvech(x: np.ndarray, n: int) -> np.ndarray:
    return (_symmetric_basis(n) @ x).reshape(n, n, order="F")


def _lmi_data(plant: LpvPlant, rho: np.ndarray, signs: np.ndarray, count: int, basis: np.ndarray):
    """The folded eq. (17) at ``rho`` and ``signs`` as an affine map of the unknowns y = (x_0, ..., x_{count-1},
    gamma^-2), x_j the upper triangle of X_j: (A, c) with vec(LMI) = A y + c, column-major, (n + q1)^2 rows. Built
    numerically here, so that cvxpy receives one matrix per inequality rather than an expression tree to
    canonicalise (its compilation was a fifth of the solve)."""
    n, q1 = plant.states, plant.c1.shape[0]
    size = n + q1
    a_hat = plant.a_at(rho) - plant.b2 @ plant.c2
    e = _symmetric_basis(n)  # (n^2, k)
    k = e.shape[1]
    # each basis matrix E placed in the LMI: [[A E + E A^T, E C1^T], [C1 E, 0]] and, for the rate term, [[E, 0], [0, 0]]
    flow = np.zeros((size * size, k))
    rate = np.zeros((size * size, k))
    rows = np.arange(size * size).reshape(size, size, order="F")
    top = rows[:n, :n].reshape(-1, order="F")
    right = rows[:n, n:].reshape(-1, order="F")
    below = rows[n:, :n].reshape(-1, order="F")
    flow[top] = _he_columns(a_hat, e)
    for j in range(k):
        mat = e[:, j].reshape(n, n, order="F")
        flow[right, j] = (mat @ plant.c1.T).reshape(-1, order="F")
        flow[below, j] = (plant.c1 @ mat).reshape(-1, order="F")
        rate[top, j] = e[:, j]
    weights = [1.0] + [float(r) for r in rho[:count - 1]]
    blocks = [flow * weights[0]]
    for i in range(count - 1):
        blocks.append(flow * weights[1 + i] - signs[i] * plant.rate[i] * rate)
    gain = np.zeros(size * size)
    gain[top] = (plant.b1 @ plant.b1.T).reshape(-1, order="F")
    const = np.zeros((size, size))
    const[:n, :n] = -plant.b2 @ plant.b2.T
    const[n:, n:] = -np.eye(q1)
    return np.hstack(blocks + [gain[:, None]]), const.reshape(-1, order="F")


def _he_columns(a: np.ndarray, basis: np.ndarray) -> np.ndarray:
    """vec(He(a E_j)) = vec(a E_j + E_j a^T) for the basis matrices E_j (:func:`_symmetric_basis`): (n^2, k), so that
    vec(He(a X)) = this @ x for x the upper triangle of X."""
    n = a.shape[0]
    columns = []
    for j in range(basis.shape[1]):
        mat = basis[:, j].reshape(n, n, order="F")
        columns.append((a @ mat + mat @ a.T).reshape(-1, order="F"))
    return np.column_stack(columns)


def synthesize(plant: LpvPlant, options: SynthesisOptions = SynthesisOptions()) -> Synthesis:
    """The least gamma for which eq. (17) holds on the grid, with the margin (module docstring)."""
    import cvxpy as cp

    n, m = plant.states, plant.parameters
    q1 = plant.c1.shape[0]
    count = 1 + (m if options.basis == "affine" else 0)
    basis = _symmetric_basis(n)
    k = basis.shape[1]
    y = cp.Variable(count * k + 1)
    inverse_gamma_sq = y[-1]
    size = n + q1
    constraints = []
    for rho in grid_points(m, options.points_per_axis):
        if _is_floor_point(rho, count):
            weights = np.concatenate([[1.0], rho[:count - 1]])
            x = cp.reshape(np.hstack([w * basis for w in weights]) @ y[:count * k], (n, n), order="F")
            constraints.append(0.5 * (x + x.T) >> options.x_floor * np.eye(n))
        for signs in (_signs(m) if count > 1 else [np.zeros(m)]):
            a, c = _lmi_data(plant, rho, signs, count, basis)
            lmi = cp.reshape(a @ y + c, (size, size), order="F")
            constraints.append(0.5 * (lmi + lmi.T) << -options.margin * np.eye(size))
    if options.region == "box" and count > 1:  # eq. (17) convex along each parameter: the corners hold the box
        for i in range(m):
            curvature = cp.reshape(_he_columns(plant.a[i], basis) @ y[(1 + i) * k:(2 + i) * k], (n, n), order="F")
            constraints.append(0.5 * (curvature + curvature.T) >> 0)
    problem = cp.Problem(cp.Maximize(inverse_gamma_sq), [inverse_gamma_sq >= 0.0, *constraints])
    started = time.perf_counter()
    try:
        with warnings.catch_warnings():  # an inaccurate solution is in the status, and the certificate judges it
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=options.solver, **_solver_settings(options))
    except cp.error.SolverError as error:
        return Synthesis(float("nan"), False, f"solver error: {error}", np.full((count, n, n), np.nan),
                         options.basis, options.points_per_axis, len(constraints), time.perf_counter() - started,
                         options.margin, options.region)
    solve_s = time.perf_counter() - started
    feasible = bool(problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) and inverse_gamma_sq.value is not None
                    and inverse_gamma_sq.value > 0.0)
    x = (np.array([_unvech(y.value[j * k:(j + 1) * k], n) for j in range(count)]) if feasible
         else np.full((count, n, n), np.nan))
    gamma = float(1.0 / np.sqrt(inverse_gamma_sq.value)) if feasible else float("nan")
    return Synthesis(gamma, feasible, str(problem.status), x, options.basis, options.points_per_axis,
                     len(constraints), solve_s, options.margin, options.region)


def lmi_matrix(plant: LpvPlant, synthesis: Synthesis, rho, signs) -> np.ndarray:
    """Eq. (17)'s left-hand side at ``rho`` for the rate pattern ``signs`` (m,), with the solved X and gamma."""
    m = plant.parameters
    p, q1 = plant.b1.shape[1], plant.c1.shape[0]
    x = synthesis.x_at(rho)
    a_hat = plant.a_at(rho) - plant.b2 @ plant.c2
    g = a_hat @ x + x @ a_hat.T - plant.b2 @ plant.b2.T
    if synthesis.basis == "affine":
        g = g - sum(signs[i] * plant.rate[i] * synthesis.x[1 + i] for i in range(m))
    out = np.block([[g, x @ plant.c1.T, plant.b1],
                    [plant.c1 @ x, -np.eye(q1), np.zeros((q1, p))],
                    [plant.b1.T, np.zeros((p, q1)), -synthesis.gamma ** 2 * np.eye(p)]])
    return 0.5 * (out + out.T)


@dataclass(frozen=True)
class Certificate:
    """Eq. (17) re-checked on a grid: its points per parameter, the largest eigenvalue of any inequality's
    left-hand side there (< 0: they hold), and the least eigenvalue of X(rho) (> 0: X is positive definite); and
    ``box_bound``, an upper bound of that largest eigenvalue over the whole box: the sample's largest, plus what a
    negative curvature along each parameter can add between the sample's points (module docstring). X's least
    eigenvalue over the box is at a corner, which the sample holds (X is affine in rho)."""

    points_per_axis: int
    max_lmi_eigenvalue: float
    min_x_eigenvalue: float
    box_bound: float = float("nan")

    @property
    def holds(self) -> bool:
        return bool(self.max_lmi_eigenvalue < 0.0 and self.min_x_eigenvalue > 0.0)

    @property
    def proven(self) -> bool:
        """Eq. (17) holds at every rho of the box and every rate within its bounds, and X(rho) > 0 there."""
        return bool(self.box_bound < 0.0 and self.min_x_eigenvalue > 0.0)


def curvature_lift(plant: LpvPlant, synthesis: Synthesis) -> np.ndarray:
    """delta_i = max(0, -lambda_min(He(A_i X_i))) per parameter (m,): half the most negative second derivative of
    v^T L(rho) v along rho_i (module docstring); zero for a constant X, whose L is affine in rho."""
    if synthesis.basis == "constant":
        return np.zeros(plant.parameters)
    return np.array([max(0.0, -float(np.linalg.eigvalsh(plant.a[i] @ synthesis.x[1 + i]
                                                        + synthesis.x[1 + i] @ plant.a[i].T)[0]))
                     for i in range(plant.parameters)])


def certify(plant: LpvPlant, synthesis: Synthesis, per_interval: int = 3, per_axis: int | None = None) -> Certificate:
    """Eq. (17) as printed, sampled on the synthesis's grid refined ``per_interval`` times between its points
    ((L - 1) k + 1 points per parameter, or ``per_axis``; every rate pattern), and bounded over the box."""
    m = plant.parameters
    per_axis = (synthesis.grid - 1) * per_interval + 1 if per_axis is None else per_axis
    check_range("per_axis", per_axis, 2, 10_000)
    if not synthesis.feasible:
        return Certificate(per_axis, float("nan"), float("nan"))
    worst, least = -np.inf, np.inf
    for rho in grid_points(m, per_axis):
        least = min(least, float(np.linalg.eigvalsh(synthesis.x_at(rho))[0]))
        for signs in _signs(m):
            worst = max(worst, float(np.linalg.eigvalsh(lmi_matrix(plant, synthesis, rho, signs))[-1]))
    # each cell of the sample, h = 2 / (per_axis - 1) wide: v^T L v + sum_i delta_i (rho_i - c_i)^2 is convex along
    # every parameter, so at most its largest at the cell's corners: L <= worst + sum_i delta_i (h / 2)^2 there
    half_cell = 1.0 / (per_axis - 1)
    bound = worst + float(np.sum(curvature_lift(plant, synthesis))) * half_cell ** 2
    return Certificate(per_axis, worst, least, bound)
