"""The quasi-LPV H-infinity synthesis (cogait.control.lpv_hinf, seed 001 eqs. 15-18): against the Riccati
equation's optimum for a plant that does not vary, by simulating a varying plant's L2 gain, and the degenerate case
that the floor on X exists for."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.control.lpv_hinf import (
    LpvPlant,
    SynthesisOptions,
    certify,
    grid_points,
    lmi_count,
    lmi_matrix,
    synthesize,
)


def _riccati_gamma(a, b1, b2, c1) -> float:
    """The least gamma for which the state-feedback H-infinity Riccati equation A'P + PA + P(B1B1'/g^2 - B2B2')P +
    C1'C1 = 0 has a stabilising P >= 0 (its Hamiltonian's stable subspace), by bisection."""
    n = a.shape[0]

    def solvable(g: float) -> bool:
        ham = np.block([[a, b1 @ b1.T / g ** 2 - b2 @ b2.T], [-c1.T @ c1, -a.T]])
        values, vectors = np.linalg.eig(ham)
        if np.min(np.abs(values.real)) < 1e-9:
            return False
        stable = vectors[:, values.real < 0]
        p = np.real(stable[n:] @ np.linalg.inv(stable[:n]))
        return np.linalg.eigvalsh(0.5 * (p + p.T)).min() > -1e-9

    low, high = 1e-3, 1e3
    for _ in range(60):
        mid = np.sqrt(low * high)
        low, high = (low, mid) if solvable(mid) else (mid, high)
    return high


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_constant_plant_reaches_the_riccati_optimum(seed):
    """For a plant with no parameters (B1 != B2), the LMIs' least gamma equals the Riccati equation's to 1e-5 (the
    solver at 1e-8: the claim is the formulation's, not the default tolerance's)."""
    rng = np.random.default_rng(seed)
    a, b1, b2, c1 = (rng.normal(size=s) for s in ((3, 3), (3, 2), (3, 1), (2, 3)))
    plant = LpvPlant(a, np.zeros((0, 3, 3)), b1, b2, c1, np.zeros((1, 3)), np.zeros(0))
    result = synthesize(plant, SynthesisOptions(grid=2, x_floor=1e-8, margin=1e-8, tolerance=1e-8))
    assert result.feasible
    assert result.gamma == pytest.approx(_riccati_gamma(a, b1, b2, c1), rel=1e-5)


def _varying_plant() -> LpvPlant:
    """A lightly damped oscillator whose stiffness and damping vary with two parameters at bounded rates."""
    a0 = np.array([[0.0, 1.0], [-4.0, -0.2]])
    a = np.array([[[0.0, 0.0], [-2.0, 0.0]], [[0.0, 0.0], [0.0, -0.15]]])
    b1 = np.array([[0.6], [0.3]])  # the disturbance moves the position too: u cannot cancel it
    b2 = np.array([[0.0], [1.0]])
    c1 = np.array([[1.0, 0.0]])
    return LpvPlant(a0, a, b1, b2, c1, np.zeros((1, 2)), np.array([2.0, 1.0]))


@pytest.fixture(scope="module")
def varying():
    plant = _varying_plant()
    return plant, synthesize(plant, SynthesisOptions(grid=5, x_floor=1e-3, margin=1e-4))


def test_the_count_of_inequalities_is_the_seeds_less_the_implied_floors(varying):
    """Eq. (17) at 2^m rate patterns of the L^m grid points for the affine X(rho) (section IV), once for a constant
    X, and X's floor at the box's 2^m corners only (once for a constant X): 104 and 26 on 5 x 5, where the seed
    counts 125 and 50."""
    plant, result = varying
    assert result.lmi_count == lmi_count(2, 5, "affine") == 2 ** 2 * 5 ** 2 + 2 ** 2
    assert lmi_count(2, 5, "constant") == 25 + 1
    assert grid_points(2, 5).shape == (25, 2)


def test_the_inequalities_hold_at_and_between_the_grid_points(varying):
    """Eq. (17) as printed (the full three-block matrix) is negative definite at every grid point and at every point
    of a grid three times finer, and X(rho) is positive definite there."""
    plant, result = varying
    assert result.feasible
    for rho in grid_points(2, 5):
        for signs in ((-1, -1), (-1, 1), (1, -1), (1, 1)):
            assert np.linalg.eigvalsh(lmi_matrix(plant, result, rho, np.array(signs, float)))[-1] < 0.0
    certificate = certify(plant, result)
    assert certificate.points_per_axis == 13
    assert certificate.holds, certificate


def test_the_simulated_gain_of_a_varying_plant_is_within_gamma(varying):
    """Along parameter trajectories inside the box and the rate bounds, from x(0) = 0 under a noise and a slow
    sine, the closed loop's ||z||_2 / ||w||_2 stays at most gamma, and the sine's reaches half of it (the bound is
    not idle) (RK4 at 1 ms over 20 s)."""
    plant, result = varying
    h, steps = 1e-3, 20_000
    t = np.arange(steps) * h
    rng = np.random.default_rng(3)
    rho_path = np.stack([np.sin(1.9 * t), np.cos(0.9 * t + 0.4)], axis=1)  # |rho_dot| <= 1.9 and 0.9
    gains = []
    for w_path in (rng.standard_normal(steps) * (t < 5.0), np.sin(0.5 * t) * (t < 12.0)):
        x = np.zeros(2)
        z_sq = w_sq = 0.0
        for k in range(steps):
            def f(state, rho=rho_path[k], w=w_path[k]):
                u = result.gain_at(plant, rho) @ state
                return plant.a_at(rho) @ state + plant.b1[:, 0] * w + plant.b2 @ u

            u = result.gain_at(plant, rho_path[k]) @ x
            z = np.concatenate([plant.c1 @ x, plant.c2 @ x + u])
            z_sq += float(z @ z) * h
            w_sq += w_path[k] ** 2 * h
            k1 = f(x)
            k2 = f(x + 0.5 * h * k1)
            k3 = f(x + 0.5 * h * k2)
            k4 = f(x + h * k3)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        gains.append(np.sqrt(z_sq / w_sq))
    assert max(gains) <= result.gamma
    assert gains[1] >= 0.5 * result.gamma, (gains, result.gamma)


def test_a_constant_x_is_no_better_than_the_affine_one():
    """The constant X is the affine basis with X_1 = X_2 = 0, so its gamma is at least the affine's."""
    plant = _varying_plant()
    constant = synthesize(plant, SynthesisOptions(grid=3, basis="constant", x_floor=1e-3, margin=1e-4))
    affine = synthesize(plant, SynthesisOptions(grid=3, basis="affine", x_floor=1e-3, margin=1e-4))
    assert constant.feasible and affine.feasible
    assert constant.gamma >= affine.gamma * (1.0 - 1e-6)


def test_where_disturbance_and_control_enter_alike_the_floor_bounds_the_gain():
    """With B1 = B2 (eq. 14's case) gamma falls toward 1 as the floor on X falls, and the gain grows as 1 / floor:
    the minimum exists only because the floor bounds the gain."""
    a = np.array([[0.0, 0.0], [1.0, 0.0]])  # a double integrator, the velocity first as in eq. (14)
    b = np.array([[1.0], [0.0]])
    plant = LpvPlant(a, np.zeros((0, 2, 2)), b, b, np.eye(2), np.zeros((1, 2)), np.zeros(0))
    gammas, gains = [], []
    for floor in (1e-1, 1e-2, 1e-3):
        result = synthesize(plant, SynthesisOptions(grid=2, x_floor=floor, margin=1e-9))
        gammas.append(result.gamma)
        gains.append(np.abs(result.gain_at(plant, np.zeros(0))).max())
    assert gammas[0] > gammas[1] > gammas[2] > 1.0
    assert gammas[2] < 1.01
    assert gains[2] > 5.0 * gains[1] > 25.0 * gains[0]


def test_the_box_bound_is_above_eq_17_everywhere_in_the_box(varying):
    """certify's bound over the box, from a coarse sample (3 x 3) and the solved X's curvature, is at least eq.
    (17)'s largest eigenvalue at 400 random points of the box (every rate pattern), and at least the 3 x 3 sample's
    own largest; from a finer sample it is lower (it tightens as (h / 2)^2)."""
    from cogait.control.lpv_hinf import curvature_lift

    plant, result = varying
    coarse, fine = certify(plant, result, per_axis=3), certify(plant, result, per_axis=9)
    rng = np.random.default_rng(7)
    worst = max(float(np.linalg.eigvalsh(lmi_matrix(plant, result, rho, np.array(signs, float)))[-1])
                for rho in rng.uniform(-1.0, 1.0, (400, 2)) for signs in ((-1, -1), (-1, 1), (1, -1), (1, 1)))
    assert worst <= coarse.box_bound and coarse.max_lmi_eigenvalue <= coarse.box_bound
    assert fine.box_bound <= coarse.box_bound
    lift = float(np.sum(curvature_lift(plant, result)))
    assert coarse.box_bound == pytest.approx(coarse.max_lmi_eigenvalue + lift * 0.5 ** 2, abs=1e-12)


def test_the_box_region_proves_eq_17_for_every_rho_with_its_corners_and_convexity(varying):
    """region="box": eq. (17) at the box's 4 corners (4 rate patterns each), X's floor there and He(A_i X_i) >= 0 for
    both parameters (22 inequalities); its corners alone bound it over the box below zero (proven), which a 25 x
    25 sample agrees with; its gamma lies between the 5 x 5 grid's (which it must satisfy too) and the constant X's
    (which is the box's with X_1 = X_2 = 0)."""
    plant, gridded = varying
    box = synthesize(plant, SynthesisOptions(x_floor=1e-3, margin=1e-4, region="box"))
    constant = synthesize(plant, SynthesisOptions(x_floor=1e-3, margin=1e-4, region="box", basis="constant"))
    assert box.feasible and box.lmi_count == lmi_count(2, 5, "affine", "box") == 22 and box.grid == 2
    assert constant.lmi_count == 5
    corners = certify(plant, box, per_axis=2)
    assert corners.proven and certify(plant, box, per_axis=25).max_lmi_eigenvalue < 0.0
    for i in range(2):
        curvature = plant.a[i] @ box.x[1 + i] + box.x[1 + i] @ plant.a[i].T
        assert np.linalg.eigvalsh(curvature)[0] >= -1e-7
    assert gridded.gamma * (1.0 - 1e-6) <= box.gamma <= constant.gamma * (1.0 + 1e-6)
