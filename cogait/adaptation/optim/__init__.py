"""Generic least-squares optimisers over n parameters: a compiled residual and Jacobian passed in, boxes, and an
optional projection (:mod:`levenberg_marquardt`, :mod:`steepest_descent`).

A residual is an njit function ``residual(p, args, r, jac)`` that fills r (rows,) and its Jacobian jac (rows, n)
at p from the problem's own ``args`` tuple; a projection is an njit function ``project(p, args)`` that moves p
into the problem's feasible set in place, after the clip to the boxes (:func:`no_projection` leaves p as it is).
The optimisers are inlined into their caller (numba's ``inline="always"``): a problem's own compiled fit calls
one with its residual, so the residual call is static and the fit is cached like any kernel.
"""

from cogait.adaptation.optim.levenberg_marquardt import levenberg_marquardt
from cogait.adaptation.optim.projection import no_projection
from cogait.adaptation.optim.steepest_descent import steepest_descent

__all__ = ["levenberg_marquardt", "no_projection", "steepest_descent"]
