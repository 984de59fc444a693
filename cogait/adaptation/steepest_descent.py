"""Steepest descent with a geometric step decay, as the seed minimises its functionals (eqs. 8-9):

    p_{n+1} = p_n - eta_{p,n} dJ/dp |_{p_n},     eta_{p,n+1} = q eta_{p,n},  q < 1

K iterations from the current parameters. The seed does not print its initial step sizes eta_{p,0};
cogait takes eta_{p,0} = step_scale / (2 [J^T J]_pp) at the start, the inverse curvature of J along
each parameter, which makes the step size unit-free. After each step p is clipped to the bounds.
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.adaptation.residuals import evaluate, held_residual_terms, n_rows


@numba.njit(cache=True, nogil=True)
def steepest_descent(algorithm, p0, lower, upper, iterations, step_scale, decay, times, target, base,
                     scale, table, period, model, options):
    """Minimise J = |r(p)|^2 from p0; returns the final parameters (6,) and the residual r there (rows,)."""
    rows = n_rows(algorithm, times.shape[0])
    r = np.empty(rows)
    jac = np.empty((rows, 6))
    p = p0.copy()
    held = held_residual_terms(algorithm, times, p0, table, period, options)
    evaluate(algorithm, p, times, target, base, scale, table, period, model, options, p0, held, r, jac)
    eta = np.empty(6)
    for i in range(6):
        curvature = 2.0 * np.sum(jac[:, i] ** 2)
        eta[i] = step_scale / curvature if curvature > 1e-300 else 0.0
    for _ in range(iterations):
        grad = 2.0 * (jac.T @ r)  # dJ/dp
        for i in range(6):
            p[i] = min(max(p[i] - eta[i] * grad[i], lower[i]), upper[i])
            eta[i] *= decay
        evaluate(algorithm, p, times, target, base, scale, table, period, model, options, p0, held, r, jac)
    return p, r
