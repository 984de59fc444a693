"""The generic optimisers (cogait.adaptation.optim) on a problem that is not eq. (5): a step length/duration surrogate.

A step of length L [m] and duration T [s] moves the swing heel along a minimum-jerk profile,
x(t) = L s(t / T), s(u) = 10 u^3 - 15 u^4 + 6 u^5 (u <= 1), 1 after; the fit recovers (L, T) from sampled heel
positions, as the exoskeleton's step adaptation will fit its two parameters.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from cogait.adaptation.optim import levenberg_marquardt, no_projection, steepest_descent
from cogait.adaptation.optim.levenberg_marquardt import normal_equations, predicted_decrease, solve_spd

TIMES = np.linspace(0.0, 0.9, 46)
TRUE = np.array([0.55, 0.8])  # L [m], T [s]
LOWER = np.array([0.2, 0.4])
UPPER = np.array([0.8, 1.2])


def _heel(p, t):
    """The surrogate's heel position [m], written apart from the residual (numpy, no Jacobian)."""
    u = np.minimum(t / p[1], 1.0)
    return p[0] * (10 * u**3 - 15 * u**4 + 6 * u**5)


@numba.njit
def step_residual(p, args, r, jac):
    """r = x(t; L, T) - measured, with d r / d (L, T) analytic."""
    times, measured = args
    length, duration = p[0], p[1]
    for k in range(times.shape[0]):
        u = times[k] / duration
        if u < 1.0:
            s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
            ds = 30.0 * u * u * (1.0 - u) * (1.0 - u)
        else:
            s, ds = 1.0, 0.0
        r[k] = length * s - measured[k]
        jac[k, 0] = s
        jac[k, 1] = -length * ds * times[k] / (duration * duration)


@numba.njit
def speed_limit(p, args):
    """The exoskeleton may not step faster than 0.6 m/s on average: L <= 0.6 T."""
    p[0] = min(p[0], 0.6 * p[1])


def _fit(optimiser, measured, iterations=30, project=no_projection, p0=(0.4, 1.0)):
    args = (TIMES, measured)
    p0 = np.array(p0)
    if optimiser == "levenberg_marquardt":
        return levenberg_marquardt(step_residual, p0, LOWER, UPPER, iterations, 1e-3, TIMES.size, args, project)
    return steepest_descent(step_residual, p0, LOWER, UPPER, iterations, 0.5, 0.9, TIMES.size, args, project)


def test_surrogate_jacobian_is_its_finite_difference():
    """The surrogate's analytic Jacobian equals central finite differences of the numpy heel position."""
    r, jac = np.empty(TIMES.size), np.empty((TIMES.size, 2))
    p = np.array([0.5, 0.85])
    step_residual(p, (TIMES, np.zeros(TIMES.size)), r, jac)
    np.testing.assert_allclose(r, _heel(p, TIMES), atol=1e-14)
    for i in range(2):
        h = np.zeros(2)
        h[i] = 1e-6
        fd = (_heel(p + h, TIMES) - _heel(p - h, TIMES)) / 2e-6
        np.testing.assert_allclose(jac[:, i], fd, atol=1e-7)


def test_levenberg_marquardt_recovers_step_length_and_duration():
    """From (0.4 m, 1.0 s), LM reaches the true (0.55 m, 0.8 s) of noise-free heel positions to 1e-7."""
    p, r = _fit("levenberg_marquardt", _heel(TRUE, TIMES))
    np.testing.assert_allclose(p, TRUE, atol=1e-7)
    assert np.dot(r, r) < 1e-12


def test_steepest_descent_lowers_the_cost():
    """The seed's steepest descent (eqs. 8-9) lowers the surrogate's cost by at least 90 % in 30 iterations."""
    measured = _heel(TRUE, TIMES)
    start = np.sum((_heel(np.array([0.4, 1.0]), TIMES) - measured) ** 2)
    p, r = _fit("steepest_descent", measured)
    assert np.dot(r, r) < 0.1 * start
    np.testing.assert_allclose(r, _heel(p, TIMES) - measured, atol=1e-14)  # the residual is the returned p's


@pytest.mark.parametrize("optimiser", ["levenberg_marquardt", "steepest_descent"])
def test_boxes_hold_a_target_beyond_them(optimiser):
    """A 1.0-m step (the box ends at 0.8 m) ends on the box's bound, inside it."""
    p, _ = _fit(optimiser, _heel(np.array([1.0, 0.8]), TIMES), iterations=60)
    assert np.all((p >= LOWER) & (p <= UPPER))
    assert p[0] == pytest.approx(UPPER[0], abs=1e-6 if optimiser == "levenberg_marquardt" else 0.05)


@pytest.mark.parametrize("optimiser", ["levenberg_marquardt", "steepest_descent"])
def test_projection_holds_the_speed_limit(optimiser):
    """With the projection L <= 0.6 T every result keeps the speed limit; for a 0.7-m, 0.8-s step (0.875 m/s) LM
    (which keeps only steps that lower the cost) ends at the limit's speed with a lower cost than its start."""
    measured = _heel(np.array([0.7, 0.8]), TIMES)
    p, r = _fit(optimiser, measured, iterations=60, project=speed_limit, p0=(0.4, 1.0))
    assert p[0] <= 0.6 * p[1] + 1e-12
    if optimiser == "levenberg_marquardt":
        assert p[0] == pytest.approx(0.6 * p[1], rel=1e-3)
        assert np.dot(r, r) < np.sum((_heel(np.array([0.4, 1.0]), TIMES) - measured) ** 2)


def test_normal_equations_and_cholesky_solve_match_numpy():
    """normal_equations gives J^T J and J^T r, and solve_spd solves a damped SPD system, as numpy does, for n = 3."""
    rng = np.random.default_rng(5)
    jac = rng.normal(size=(50, 3)) * np.array([1.0, 10.0, 0.1])
    r = rng.normal(size=50)
    a, g = np.empty((3, 3)), np.empty(3)
    normal_equations(jac, r, a, g)
    np.testing.assert_allclose(a, jac.T @ jac, rtol=1e-12)
    np.testing.assert_allclose(g, jac.T @ r, rtol=1e-12, atol=1e-12 * np.abs(jac.T @ r).max())
    x = np.empty(3)
    assert solve_spd(a.copy(), g, x)
    np.testing.assert_allclose(x, np.linalg.solve(a, g), rtol=1e-9)
    assert not solve_spd(-a.copy(), g, x)  # not positive definite: reported, not solved


def test_predicted_decrease_is_that_of_the_linearised_residual():
    """predicted_decrease(J^T J, J^T r, delta) is |r|^2 - |r - J delta|^2, the cost's fall for a linear residual."""
    rng = np.random.default_rng(3)
    for n in (2, 6):
        jac, r, delta = rng.normal(size=(40, n)), rng.normal(size=40), rng.normal(size=n) * 0.1
        expected = r @ r - (r - jac @ delta) @ (r - jac @ delta)
        assert predicted_decrease(jac.T @ jac, jac.T @ r, delta) == pytest.approx(expected, rel=1e-10, abs=1e-12)
