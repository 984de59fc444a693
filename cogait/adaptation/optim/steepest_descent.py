"""Steepest descent with a geometric step decay, as Jezernik 2004 minimises its functionals (eqs. 8-9):

    p_{n+1} = p_n - eta_{p,n} dJ/dp |_{p_n},     eta_{p,n+1} = q eta_{p,n},  q < 1

K iterations from the starting parameters, over n parameters. The seed does not print its initial step sizes
eta_{p,0}; cogait takes eta_{p,0} = step_scale / (2 [J^T J]_pp) at the start, the inverse curvature of the cost
along each parameter, which makes the step size unit-free. After each step p is clipped to the boxes and
projected.
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.adaptation.optim.projection import clip_to_box


@numba.njit(cache=True, nogil=True, inline="always")
def steepest_descent(residual, p0, lower, upper, iterations, step_scale, decay, rows, args, project):
    """Minimise |r(p)|^2 from p0 by ``iterations`` steps of eqs. (8)-(9); returns the final parameters (n,) and the
    residual there (rows,). ``residual`` and ``project`` as for :func:`levenberg_marquardt`."""
    n = p0.shape[0]
    r = np.empty(rows)
    jac = np.empty((rows, n))
    p = p0.copy()
    residual(p, args, r, jac)
    eta = np.empty(n)
    for i in range(n):
        curvature = 2.0 * np.sum(jac[:, i] ** 2)
        eta[i] = step_scale / curvature if curvature > 1e-300 else 0.0
    for _ in range(iterations):
        grad = 2.0 * (jac.T @ r)  # dJ/dp, eq. (8)
        for i in range(n):
            p[i] = p[i] - eta[i] * grad[i]
            eta[i] *= decay  # eq. (9)
        clip_to_box(p, lower, upper)
        project(p, args)
        residual(p, args, r, jac)
    return p, r
