"""The walking pattern's spline constructors against scipy's own (cogait.devices.exoskeleton.splines)."""

import numpy as np
import pytest
from scipy.interpolate import BPoly, CubicSpline

from cogait.devices.exoskeleton.splines import clamped_cubic, periodic_cubic, quintic_pieces


def _knots(rng, n):
    return np.sort(rng.uniform(0.0, 1.0, n)) + np.arange(n) * 0.05  # distinct, some close together


def _relative_gap(a, b, t):
    """The largest difference of a and b and of their first two derivatives at ``t``, over each one's scale."""
    return max(float(np.abs(a(t, nu) - b(t, nu)).max() / np.abs(a(t, nu)).max()) for nu in range(3))


@pytest.mark.parametrize("n", [3, 4, 5, 8])
def test_clamped_cubic_is_scipys_clamped_spline(n):
    """clamped_cubic equals CubicSpline with the same end slopes, and its two derivatives, inside and beyond."""
    rng = np.random.default_rng(n)
    x, y = _knots(rng, n), rng.normal(size=n)
    t = np.linspace(x[0] - 0.3, x[-1] + 0.3, 301)
    ours = clamped_cubic(x, y, 0.7, -1.3)
    assert _relative_gap(CubicSpline(x, y, bc_type=((1, 0.7), (1, -1.3))), ours, t) < 1e-12
    assert ours(x[0], 1) == pytest.approx(0.7) and ours(x[-1], 1) == pytest.approx(-1.3)


@pytest.mark.parametrize("n", [3, 4, 5, 8])
def test_periodic_cubic_is_scipys_periodic_spline(n):
    """periodic_cubic equals CubicSpline(bc_type="periodic"), and its two derivatives, two periods either side."""
    rng = np.random.default_rng(10 + n)
    x, y = _knots(rng, n), rng.normal(size=n)
    y[-1] = y[0]
    span = x[-1] - x[0]
    t = np.linspace(x[0] - 2.0 * span, x[-1] + 2.0 * span, 601)
    assert _relative_gap(CubicSpline(x, y, bc_type="periodic"), periodic_cubic(x, y), t) < 1e-12


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_quintic_pieces_are_scipys_from_derivatives(n):
    """quintic_pieces equals BPoly.from_derivatives (a value, slope and curvature per knot), extrapolated too."""
    rng = np.random.default_rng(20 + n)
    x, conditions = _knots(rng, n), rng.normal(size=(n, 3))
    t = np.linspace(x[0] - 0.2, x[-1] + 0.2, 301)
    ours = quintic_pieces(x, conditions)
    assert _relative_gap(BPoly.from_derivatives(x, conditions), ours, t) < 1e-12
    for nu in range(3):
        assert np.allclose(ours(x, nu), conditions[:, nu], rtol=1e-12, atol=1e-12)


def test_knots_that_do_not_increase_are_refused():
    """Each constructor raises ValueError, as scipy's do, for knots that repeat or go back, or a periodic spline
    that does not end where it starts."""
    with pytest.raises(ValueError):
        clamped_cubic([0.0, 0.5, 0.5], [0.0, 1.0, 2.0], 0.0, 0.0)
    with pytest.raises(ValueError):
        periodic_cubic([0.0, 0.4, 0.3], [1.0, 2.0, 1.0])
    with pytest.raises(ValueError):
        periodic_cubic([0.0, 0.4, 0.9], [1.0, 2.0, 1.5])
    with pytest.raises(ValueError):
        quintic_pieces([0.0, 0.0], np.zeros((2, 3)))
