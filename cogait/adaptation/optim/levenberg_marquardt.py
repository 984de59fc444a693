"""Levenberg-Marquardt on an analytic Jacobian over n parameters, with boxes and an optional projection.

Each step solves (J^T J + lambda diag(J^T J)) delta = J^T r (Marquardt's scaling keeps it unit-free; an n x n
Cholesky solve, no BLAS or LAPACK call for the small n of a gait fit), clips p - delta to the boxes, projects
it, and keeps it only when the cost |r|^2 falls (lambda shrinks on success, grows on failure).
It stops early once a step no longer lowers the cost by a relative COST_RTOL, or the linearised residual
predicts that the next step (while lambda is at most its start) would not; once a step smaller than
REJECTED_ATOL fails to lower it (at that size rounding, not curvature, stops the descent, and more damping
would only shrink the step); or once the step itself is below STEP_ATOL. The tolerances assume parameters of
order one (amplitudes, period factors, offsets in rad, step lengths in m, durations in s).
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.adaptation.optim.projection import clip_to_box
from cogait.spd import factor_in_place, solve_factored_into

COST_RTOL = 1e-6
REJECTED_ATOL = 1e-6
STEP_ATOL = 1e-10


@numba.njit(cache=True, nogil=True, inline="always")
def levenberg_marquardt(residual, p0, lower, upper, iterations, damping0, rows, args, project):
    """Minimise |r(p)|^2 from p0 for at most ``iterations`` steps; returns the final parameters (n,) and the residual
    there (rows,). ``residual(p, args, r, jac)`` fills r and jac (rows, n); ``project(p, args)`` (after the clip to
    [lower, upper]) moves a trial point into the feasible set; ``damping0`` is the starting lambda."""
    n = p0.shape[0]
    r = np.empty(rows)
    jac = np.empty((rows, n))
    r_try = np.empty(rows)
    jac_try = np.empty((rows, n))
    a = np.empty((n, n))
    g = np.empty(n)
    lhs = np.empty((n, n))
    delta = np.empty(n)
    p = p0.copy()
    residual(p, args, r, jac)
    cost = np.dot(r, r)
    lam = damping0
    normal_equations(jac, r, a, g)
    for _ in range(iterations):
        lhs[:, :] = a
        for i in range(n):
            lhs[i, i] += lam * a[i, i] + 1e-12
        if not solve_spd(lhs, g, delta):  # not positive definite in floating point: damp harder
            lam *= 10.0
            if lam > 1e10:
                break
            continue
        if np.max(np.abs(delta)) < STEP_ATOL:
            break
        if lam <= damping0 and predicted_decrease(a, g, delta) <= COST_RTOL * cost:
            break  # the linearised residual promises less than the tolerance: not worth an evaluation
        p_try = p - delta
        clip_to_box(p_try, lower, upper)
        project(p_try, args)
        residual(p_try, args, r_try, jac_try)
        cost_try = np.dot(r_try, r_try)
        if cost_try < cost:
            converged = cost - cost_try <= COST_RTOL * cost
            p = p_try
            cost = cost_try
            r[:] = r_try
            jac[:, :] = jac_try
            normal_equations(jac, r, a, g)
            lam *= 0.3
            if converged:
                break
        else:
            if np.max(np.abs(delta)) < REJECTED_ATOL:
                break
            lam *= 10.0
            if lam > 1e10:
                break
    return p, r


@numba.njit(cache=True, nogil=True)
def predicted_decrease(a, g, delta):
    """The decrease of |r|^2, 2 g.delta - delta.(J^T J) delta, that the linearised residual predicts for the
    step p - delta (a = J^T J, g = J^T r)."""
    decrease = 0.0
    for i in range(delta.shape[0]):
        row = 0.0
        for j in range(delta.shape[0]):
            row += a[i, j] * delta[j]
        decrease += delta[i] * (2.0 * g[i] - row)
    return decrease


@numba.njit(cache=True, nogil=True)
def normal_equations(jac, r, a, g):
    """a = J^T J (n, n) and g = J^T r (n,) in one pass over the rows (small n: no BLAS call)."""
    n = jac.shape[1]
    a[:, :] = 0.0
    g[:] = 0.0
    for k in range(jac.shape[0]):
        for i in range(n):
            x = jac[k, i]
            g[i] += x * r[k]
            for j in range(i + 1):
                a[i, j] += x * jac[k, j]
    for i in range(n):
        for j in range(i):
            a[j, i] = a[i, j]


@numba.njit(cache=True, nogil=True)
def solve_spd(m, b, x):
    """Solve m x = b for a symmetric positive definite (n, n) m by Cholesky, in place of m's lower triangle;
    False (x untouched) when a pivot is not positive."""
    if not factor_in_place(m):
        return False
    solve_factored_into(m, b, x)
    return True
