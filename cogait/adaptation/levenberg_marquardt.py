"""Levenberg-Marquardt on the analytic Jacobian, with the bounds enforced by projection.

cogait's alternative to the seed's steepest descent: each step solves
(J^T J + lambda diag(J^T J)) delta = -J^T r (Marquardt's scaling keeps it unit-free), projects p + delta
onto the bounds, and keeps it only when the cost falls (lambda shrinks on success, grows on failure).
It stops early once a step no longer lowers the cost by a relative COST_RTOL, or the step itself is
below STEP_ATOL (parameters are O(1): amplitudes, period factors, offsets in rad). The per-stride problem
is nearly linear, so one or two steps usually reach it; the fitted phi_gen comes from the phase table
(1e-5 accuracy), far coarser than these tolerances.
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.adaptation.residuals import evaluate, n_rows

COST_RTOL = 1e-6
STEP_ATOL = 1e-10


@numba.njit(cache=True, nogil=True)
def levenberg_marquardt(algorithm, p0, lower, upper, iterations, damping0, times, target, base, scale,
                        table, period, model, options):
    """Minimise J = |r(p)|^2 from p0; returns the final parameters (6,)."""
    rows = n_rows(algorithm, times.shape[0])
    r = np.empty(rows)
    jac = np.empty((rows, 6))
    r_try = np.empty(rows)
    jac_try = np.empty((rows, 6))
    p = p0.copy()
    evaluate(algorithm, p, times, target, base, scale, table, period, model, options, p0, r, jac)
    cost = np.dot(r, r)
    lam = damping0
    for _ in range(iterations):
        a = jac.T @ jac
        g = jac.T @ r
        lhs = a.copy()
        for i in range(6):
            lhs[i, i] += lam * a[i, i] + 1e-12
        delta = np.linalg.solve(lhs, -g)
        if np.max(np.abs(delta)) < STEP_ATOL:
            break
        p_try = np.minimum(np.maximum(p + delta, lower), upper)
        evaluate(algorithm, p_try, times, target, base, scale, table, period, model, options, p0, r_try, jac_try)
        cost_try = np.dot(r_try, r_try)
        if cost_try < cost:
            converged = cost - cost_try <= COST_RTOL * cost
            p = p_try
            cost = cost_try
            r[:] = r_try
            jac[:, :] = jac_try
            lam *= 0.3
            if converged:
                break
        else:
            lam *= 10.0
            if lam > 1e10:
                break
    return p
