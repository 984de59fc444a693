"""The walking pattern's splines, built straight into scipy's piecewise polynomials: a cubic spline clamped by its
end slopes, a periodic one, and quintic pieces through a value, slope and curvature at each knot.

They are scipy's ``CubicSpline(..., bc_type=((1, d0), (1, d1)))``, ``CubicSpline(..., bc_type="periodic")`` and
``BPoly.from_derivatives`` (tests/test_exoskeleton_splines.py holds them to those), evaluated by scipy's ``PPoly``.
Only the construction is written here: a pattern has three to five knots per spline, the walk's adaptation builds
about twenty-five patterns a step, and scipy's constructors, which check and broadcast their input for any shape,
cost about 0.1 ms a spline, five times these (a pattern 1.4-1.5 ms against 0.43-0.47 ms; the seed's six-step walk
0.49 s against 0.26 s on 2026-12-21).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PPoly


def _hermite_cubic(x: np.ndarray, y: np.ndarray, slopes: np.ndarray, extrapolate) -> PPoly:
    """The piecewise cubic through (x, y) with these slopes at the knots."""
    h = np.diff(x)
    secant = np.diff(y) / h
    m0, m1 = slopes[:-1], slopes[1:]
    c = np.array([(m0 + m1 - 2.0 * secant) / h ** 2, (3.0 * secant - 2.0 * m0 - m1) / h, m0, y[:-1]])
    return PPoly.construct_fast(c, x, extrapolate)


def _continuity_row(h_before: float, h_after: float, s_before: float, s_after: float):
    """The slopes' equation at a knot that makes the curvature continuous: coefficients of the slopes before, at
    and after it, and the right-hand side."""
    return h_after, 2.0 * (h_before + h_after), h_before, 3.0 * (h_after * s_before + h_before * s_after)


def _check_knots(x: np.ndarray, y: np.ndarray) -> None:
    """ValueError, as scipy's constructors raise it, unless x strictly increases and y matches it."""
    if x.ndim != 1 or x.shape != y.shape or len(x) < 2 or not np.all(np.diff(x) > 0.0):
        raise ValueError(f"a spline's knots must be at least two and strictly increasing, with a value each: {x}")


def clamped_cubic(x, y, start_slope: float, end_slope: float) -> PPoly:
    """The cubic spline through (x, y) (increasing x) with the given first derivatives at its ends."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    _check_knots(x, y)
    n = len(x)
    h = np.diff(x)
    secant = np.diff(y) / h
    a = np.zeros((n, n))
    b = np.zeros(n)
    a[0, 0], b[0] = 1.0, start_slope
    a[-1, -1], b[-1] = 1.0, end_slope
    for i in range(1, n - 1):
        before, at, after, b[i] = _continuity_row(h[i - 1], h[i], secant[i - 1], secant[i])
        a[i, i - 1], a[i, i], a[i, i + 1] = before, at, after
    return _hermite_cubic(x, y, np.linalg.solve(a, b), True)


def periodic_cubic(x, y) -> PPoly:
    """The periodic cubic spline through (x, y) (increasing x, y[-1] == y[0]), extrapolated periodically."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    _check_knots(x, y)
    if not np.isclose(y[-1], y[0], rtol=1e-15, atol=1e-15):  # scipy's own tolerance for "identical"
        raise ValueError(f"a periodic spline must end where it starts: {y[0]} and {y[-1]}")
    n = len(x) - 1  # the distinct knots; the last is the first one period on
    h = np.diff(x)
    secant = np.diff(y) / h
    a = np.zeros((n, n))
    b = np.zeros(n)
    for i in range(n):
        before, at, after, b[i] = _continuity_row(h[i - 1], h[i], secant[i - 1], secant[i])
        a[i, (i - 1) % n] += before
        a[i, i] += at
        a[i, (i + 1) % n] += after
    slopes = np.linalg.solve(a, b)
    return _hermite_cubic(x, y, np.append(slopes, slopes[0]), "periodic")


def quintic_pieces(x, conditions) -> PPoly:
    """The piecewise quintic through each knot's (value, slope, curvature) in ``conditions`` (len(x), 3)."""
    x = np.asarray(x, dtype=float)
    p = np.asarray(conditions, dtype=float)
    _check_knots(x, p[:, 0])
    h = np.diff(x)
    y0, v0, a0 = p[:-1, 0], p[:-1, 1], p[:-1, 2]
    # what the start's own Taylor quadratic leaves of the end's value, slope and curvature (d, e, f); the top three
    # coefficients (c5 h^5, c4 h^4, c3 h^3) solve [[1, 1, 1], [5, 4, 3], [20, 12, 6]] (c h^k) = (d, e h, f h^2)
    d = p[1:, 0] - y0 - v0 * h - 0.5 * a0 * h ** 2
    e = p[1:, 1] - v0 - a0 * h
    f = p[1:, 2] - a0
    c = np.array([(6.0 * d - 3.0 * e * h + 0.5 * f * h ** 2) / h ** 5,
                  (-15.0 * d + 7.0 * e * h - f * h ** 2) / h ** 4,
                  (10.0 * d - 4.0 * e * h + 0.5 * f * h ** 2) / h ** 3,
                  0.5 * a0, v0, y0])
    return PPoly.construct_fast(c, x, True)
