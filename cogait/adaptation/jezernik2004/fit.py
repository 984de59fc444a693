"""One stride's fit of eq. (5)'s parameters by the seed's functionals, and the Z factors that rate it.

:func:`fit` runs the generic optimiser the settings name (:mod:`cogait.adaptation.optim`) on the residual of
:mod:`residuals` for the law's ``algorithm``; it is the laws' one compiled fit.
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.adaptation.jezernik2004.residuals import held_residual_terms, n_rows, residual
from cogait.adaptation.jezernik2004.settings import (
    COUPLED,
    DAMPING0,
    DYNAMIC,
    ITERATIONS,
    OPTIMISER,
    STEEPEST_DESCENT,
    STEP_DECAY,
    STEP_SCALE,
)
from cogait.adaptation.optim import levenberg_marquardt, no_projection, steepest_descent


@numba.njit(cache=True, nogil=True)
def fit(algorithm, params, times, target, base, scale, settings, lower, upper, table, period, model):
    """Run the packed ``settings``' optimiser from the current parameters clipped to the bounds; returns the
    fitted (uncoupled) parameters (6,) and the residual there (rows, see :mod:`residuals`)."""
    p0 = np.minimum(np.maximum(params, lower), upper)
    options = settings[DYNAMIC:COUPLED + 1]
    held = held_residual_terms(algorithm, times, p0, table, period, options)
    args = (algorithm, times, target, base, scale, table, period, model, options, p0, held)
    rows = n_rows(algorithm, times.shape[0])
    if settings[OPTIMISER] == STEEPEST_DESCENT:
        return steepest_descent(residual, p0, lower, upper, int(settings[ITERATIONS]), settings[STEP_SCALE],
                                settings[STEP_DECAY], rows, args, no_projection)
    return levenberg_marquardt(residual, p0, lower, upper, int(settings[ITERATIONS]), settings[DAMPING0], rows, args,
                               no_projection)


@numba.njit(cache=True, nogil=True)
def z_factor(target_change: np.ndarray, achieved_change: np.ndarray) -> np.ndarray:
    """Normalised residual per joint, eqs. (10) and (14): |t - a| / sqrt(|t|^2 + |a|^2), in [0, sqrt 2].

    0 is a perfect fit of the asked-for change. Columns are joints. For eq. (14) the seed's printed
    |q_NEW| in the denominator is read as |q_ddot_NEW| (SEED-NOTES), and both eq. (14) and its analogue
    for the impedance law are taken on the changes, as eq. (10) is.
    """
    z = np.zeros(target_change.shape[1])
    for j in range(z.shape[0]):
        num = 0.0
        den = 0.0
        for k in range(target_change.shape[0]):
            t = target_change[k, j]
            a = achieved_change[k, j]
            num += (t - a) * (t - a)
            den += t * t + a * a
        if den > 0.0:
            z[j] = np.sqrt(num / den)
    return z
