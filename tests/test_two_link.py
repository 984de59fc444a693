"""Physics of the planar two-link leg (cogait.models.two_link).

Checked against invariants of Lagrangian mechanics, finite differences, a direct Jacobian-based
computation of M(q), and MuJoCo simulating the same double pendulum.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from cogait.body.anthropometry import Person, leg_segments, seed_rule_leg_segments
from cogait.body.segments import LegSegments, Segment
from cogait.models import two_link as tl


def _random_params(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    l1, l2 = rng.uniform(0.2, 0.6, size=2)
    return np.array([rng.uniform(0.5, 15.0), l1, rng.uniform(0.05, 1.0) * l1, rng.uniform(1e-3, 0.5),
                     rng.uniform(0.5, 10.0), l2, rng.uniform(0.05, 1.0) * l2, rng.uniform(1e-3, 0.3),
                     rng.uniform(1.0, 12.0)])


_ORTHOSIS = LegSegments(Segment(4.5, 0.43, 0.20, 0.08), Segment(2.5, 0.43, 0.20, 0.04))

PARAM_SETS = {
    "winter_75kg": leg_segments(Person()).pack(),
    "deleva_female": leg_segments(Person(60.0, 1.62, "F"), table="deleva").pack(),
    "seed_rule_plus_orthosis": seed_rule_leg_segments(Person(90.0, 1.85)).combined_with(_ORTHOSIS).pack(),
    "random_1": _random_params(1),
    "random_2": _random_params(2),
    "random_3": _random_params(3),
}
params = pytest.mark.parametrize("p", list(PARAM_SETS.values()), ids=list(PARAM_SETS))


def _states(seed: int, n: int):
    """n random (q, qd, qdd) triples, angles over a full turn."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi, 2), rng.uniform(-6.0, 6.0, 2), rng.uniform(-40.0, 40.0, 2)


def _mass_matrix_from_jacobians(q, p):
    """M = sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i, from the CoM kinematics written out independently."""
    m1, l1, r1, i1, m2, _l2, r2, i2, _g = p
    q1, q2 = q
    th2 = q1 - q2  # shank angle from the downward vertical
    # CoM (x, z): thigh r1 (sin q1, -cos q1); shank l1 (sin q1, -cos q1) + r2 (sin th2, -cos th2)
    jv1 = np.array([[r1 * np.cos(q1), 0.0], [r1 * np.sin(q1), 0.0]])
    jv2 = np.array([[l1 * np.cos(q1) + r2 * np.cos(th2), -r2 * np.cos(th2)],
                    [l1 * np.sin(q1) + r2 * np.sin(th2), -r2 * np.sin(th2)]])
    jw1 = np.array([[1.0, 0.0]])
    jw2 = np.array([[1.0, -1.0]])
    return m1 * jv1.T @ jv1 + i1 * jw1.T @ jw1 + m2 * jv2.T @ jv2 + i2 * jw2.T @ jw2


@params
def test_mass_matrix_symmetric_positive_definite(p):
    """M(q) is symmetric with positive eigenvalues on a grid of hip and knee angles."""
    for q1 in np.linspace(-np.pi, np.pi, 7):
        for q2 in np.linspace(-np.pi, np.pi, 37):
            m = tl.mass_matrix(np.array([q1, q2]), p)
            np.testing.assert_array_equal(m, m.T)
            assert np.linalg.eigvalsh(m).min() > 0.0
            np.linalg.cholesky(m)


@params
def test_mass_matrix_equals_jacobian_form(p):
    """M(q) equals sum_i m_i Jv_i^T Jv_i + I_i Jw_i^T Jw_i built from the segment CoM kinematics."""
    for q, _, _ in _states(10, 30):
        np.testing.assert_allclose(tl.mass_matrix(q, p), _mass_matrix_from_jacobians(q, p),
                                   rtol=1e-12, atol=1e-14)


@params
def test_mass_matrix_batch_matches_scalar(p):
    """mass_matrix_batch gives the same entries as mass_matrix for each knee angle."""
    q2 = np.linspace(-3.0, 3.0, 25)
    m11, m12, m22 = tl.mass_matrix_batch(q2, p)
    for k, x in enumerate(q2):
        m = tl.mass_matrix(np.array([0.3, x]), p)
        np.testing.assert_allclose([m11[k], m12[k], m22[k]], [m[0, 0], m[0, 1], m[1, 1]], rtol=1e-14)


@params
def test_mdot_minus_2c_skew_symmetric(p):
    """Mdot - 2C is skew-symmetric, so qd^T (Mdot - 2C) qd = 0 (passivity)."""
    for q, qd, _ in _states(11, 30):
        n = tl.mass_matrix_derivative(q, qd, p) - 2.0 * tl.coriolis_matrix(q, qd, p)
        scale = np.abs(tl.mass_matrix_derivative(q, qd, p)).max() + 1e-300
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-13 * scale)
        assert abs(qd @ n @ qd) <= 1e-12 * scale * (qd @ qd)


@params
def test_coriolis_matrix_times_qd_equals_vector(p):
    """coriolis_matrix(q, qd) @ qd equals coriolis_vector(q2, qd1, qd2)."""
    for q, qd, _ in _states(12, 30):
        vec = np.array(tl.coriolis_vector(q[1], qd[0], qd[1], p))
        np.testing.assert_allclose(tl.coriolis_matrix(q, qd, p) @ qd, vec, rtol=1e-12,
                                   atol=1e-12 * np.abs(vec).max())


@params
def test_coriolis_from_christoffel_symbols(p):
    """C(q, qd) qd equals the Christoffel-symbol sum built from finite-difference dM/dq."""
    h = 1e-6
    for q, qd, _ in _states(13, 10):
        dm = []  # dM/dq_k by central differences
        for k in range(2):
            e = np.zeros(2)
            e[k] = h
            dm.append((tl.mass_matrix(q + e, p) - tl.mass_matrix(q - e, p)) / (2 * h))
        c = np.zeros(2)
        for i in range(2):
            for j in range(2):
                for k in range(2):
                    gamma = 0.5 * (dm[k][i, j] + dm[j][i, k] - dm[i][j, k])
                    c[i] += gamma * qd[j] * qd[k]
        vec = np.array(tl.coriolis_vector(q[1], qd[0], qd[1], p))
        np.testing.assert_allclose(vec, c, rtol=1e-6, atol=1e-7 * (np.abs(c).max() + 1.0))


@params
def test_mass_matrix_derivative_matches_finite_difference(p):
    """mass_matrix_derivative equals d/dt M(q(t)) by central differences along q(t) = q0 + qd t + a t^2/2."""
    h = 1e-6
    for q, qd, qdd in _states(14, 20):
        def path(t, q=q, qd=qd, qdd=qdd):
            return q + qd * t + 0.5 * qdd * t * t
        fd = (tl.mass_matrix(path(h), p) - tl.mass_matrix(path(-h), p)) / (2 * h)
        exact = tl.mass_matrix_derivative(q, qd, p)
        np.testing.assert_allclose(exact, fd, rtol=1e-6, atol=1e-7 * (np.abs(exact).max() + 1e-3))


@params
def test_gravity_is_gradient_of_potential(p):
    """G(q) equals the gradient of the potential energy in total_energy (central differences)."""
    h = 1e-6
    zero = np.zeros(2)
    for q, _, _ in _states(15, 20):
        fd = [(tl.total_energy(q + e, zero, p) - tl.total_energy(q - e, zero, p)) / (2 * h)
              for e in (np.array([h, 0.0]), np.array([0.0, h]))]
        g = np.array(tl.gravity_vector(q[0], q[1], p))
        np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-7 * (np.abs(g).max() + 1.0))


def _integrate(p, q0, qd0, tau, t_end):
    def rhs(_t, y):
        a1, a2 = tl.forward_dynamics(y[0], y[1], y[2], y[3], tau[0], tau[1], p)
        return [y[2], y[3], a1, a2]
    t_eval = np.linspace(0.0, t_end, 301)
    sol = solve_ivp(rhs, (0.0, t_end), [*q0, *qd0], method="DOP853", rtol=1e-10, atol=1e-12, t_eval=t_eval)
    assert sol.success
    return sol.y[:2].T, sol.y[2:].T


def _energy_scale(p):
    return p[tl.GRAV] * (p[tl.M1] * p[tl.R1] + p[tl.M2] * (p[tl.L1] + p[tl.R2]))


@params
def test_energy_conserved_unforced(p):
    """Unforced motion (tau = 0, integrated with rtol 1e-10) keeps total_energy constant."""
    q, qd = _integrate(p, np.array([1.2, -0.8]), np.array([2.0, -3.0]), (0.0, 0.0), 3.0)
    energy = np.array([tl.total_energy(a, b, p) for a, b in zip(q, qd, strict=True)])
    kinetic = energy - np.array([tl.total_energy(a, np.zeros(2), p) for a in q])
    assert kinetic.max() > 0.1 * _energy_scale(p)  # the motion is not trivial
    assert np.abs(energy - energy[0]).max() < 1e-8 * _energy_scale(p)


@params
def test_work_of_constant_torque(p):
    """With constant joint torques tau, total_energy - tau . q is conserved (work-energy theorem)."""
    tau = np.array([0.3, -0.2]) * _energy_scale(p)
    q, qd = _integrate(p, np.array([0.4, 0.9]), np.array([-1.0, 2.5]), tau, 2.0)
    e = np.array([tl.total_energy(a, b, p) - tau @ a for a, b in zip(q, qd, strict=True)])
    assert np.abs(q - q[0]).max() > 0.5
    assert np.abs(e - e[0]).max() < 1e-8 * _energy_scale(p)


@params
def test_forward_and_inverse_dynamics_are_inverses(p):
    """forward_dynamics(inverse_dynamics(qdd)) = qdd and inverse_dynamics(forward_dynamics(tau)) = tau."""
    rng = np.random.default_rng(16)
    for q, qd, qdd in _states(16, 30):
        tau = tl.inverse_dynamics(q[0], q[1], qd[0], qd[1], qdd[0], qdd[1], p)
        back = tl.forward_dynamics(q[0], q[1], qd[0], qd[1], tau[0], tau[1], p)
        np.testing.assert_allclose(back, qdd, rtol=1e-9, atol=1e-9 * np.abs(qdd).max())
        tau2 = rng.normal(0.0, 50.0, 2)
        acc = tl.forward_dynamics(q[0], q[1], qd[0], qd[1], tau2[0], tau2[1], p)
        again = tl.inverse_dynamics(q[0], q[1], qd[0], qd[1], acc[0], acc[1], p)
        np.testing.assert_allclose(again, tau2, rtol=1e-9, atol=1e-9 * np.abs(tau2).max())


@params
def test_inverse_dynamics_equals_matrix_form(p):
    """inverse_dynamics equals M qdd + C(q, qd) qd + G from the array helpers."""
    for q, qd, qdd in _states(17, 20):
        tau = tl.inverse_dynamics(q[0], q[1], qd[0], qd[1], qdd[0], qdd[1], p)
        expected = (tl.mass_matrix(q, p) @ qdd + tl.coriolis_matrix(q, qd, p) @ qd
                    + np.array(tl.gravity_vector(q[0], q[1], p)))
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())


@params
def test_fused_kernels_mass_and_bias_are_m_and_c_qd_plus_g(p):
    """The forms from the angles' sines and cosines that the Lokomat's fused kernel and the fits call
    (mass_and_bias_constants, inverse_dynamics_constants, ankle_jacobian_trig) give M's entries and C(q, qd) qd + G
    of the Christoffel matrix form, the inverse dynamics and the ankle Jacobian."""

    lc = tl.leg_constants(p)
    for q, qd, qdd in _states(18, 20):
        s1, c1, s2, c2, s12, c12 = (np.sin(q[0]), np.cos(q[0]), np.sin(q[1]), np.cos(q[1]), np.sin(q[0] - q[1]),
                                    np.cos(q[0] - q[1]))
        np.testing.assert_allclose(tl.inverse_dynamics_constants(s1, c2, s2, s12, qd[0], qd[1], qdd[0], qdd[1], lc),
                                   tl.inverse_dynamics(q[0], q[1], qd[0], qd[1], qdd[0], qdd[1], p), rtol=1e-12,
                                   atol=1e-9)
        np.testing.assert_allclose(tl.ankle_jacobian_trig(c1, s1, c12, s12, p), tl.ankle_jacobian(q[0], q[1], p),
                                   rtol=1e-13, atol=1e-15)
        m11, m12, m22, bias1, bias2 = tl.mass_and_bias_constants(np.sin(q[0]), np.cos(q[1]), np.sin(q[1]),
                                                                 np.sin(q[0] - q[1]), qd[0], qd[1], lc)
        np.testing.assert_allclose([[m11, m12], [m12, m22]], tl.mass_matrix(q, p), rtol=1e-13)
        bias = tl.coriolis_matrix(q, qd, p) @ qd + np.array(tl.gravity_vector(q[0], q[1], p))
        np.testing.assert_allclose([bias1, bias2], bias, rtol=1e-12, atol=1e-12 * np.abs(bias).max())


@params
def test_inverse_dynamics_partials_match_finite_differences(p):
    """inverse_dynamics_partials equals central differences of inverse_dynamics wrt q and qd."""
    h = 1e-6
    for q, qd, qdd in _states(18, 20):
        def tau_of_q(x, qd=qd, qdd=qdd):
            return np.array(tl.inverse_dynamics(x[0], x[1], qd[0], qd[1], qdd[0], qdd[1], p))

        def tau_of_qd(x, q=q, qdd=qdd):
            return np.array(tl.inverse_dynamics(q[0], q[1], x[0], x[1], qdd[0], qdd[1], p))

        dq, dqd = tl.inverse_dynamics_partials(q[0], q[1], qd[0], qd[1], qdd[0], qdd[1], p)
        fd_q = np.zeros((2, 2))
        fd_qd = np.zeros((2, 2))
        for k in range(2):
            e = np.zeros(2)
            e[k] = h
            fd_q[:, k] = (tau_of_q(q + e) - tau_of_q(q - e)) / (2 * h)
            fd_qd[:, k] = (tau_of_qd(qd + e) - tau_of_qd(qd - e)) / (2 * h)
        scale = np.abs(tau_of_q(q)).max() + 1.0
        np.testing.assert_allclose(np.reshape(dq, (2, 2)), fd_q, rtol=1e-6, atol=1e-7 * scale)
        np.testing.assert_allclose(np.reshape(dqd, (2, 2)), fd_qd, rtol=1e-6, atol=1e-7 * scale)


@params
def test_ankle_jacobian_matches_finite_differences(p):
    """ankle_jacobian equals central differences of ankle_position."""
    h = 1e-6
    for q, _, _ in _states(19, 20):
        fd = np.zeros((2, 2))
        for k in range(2):
            e = np.zeros(2)
            e[k] = h
            hi, lo = np.array(tl.ankle_position(*(q + e), p)), np.array(tl.ankle_position(*(q - e), p))
            fd[:, k] = (hi - lo) / (2 * h)
        np.testing.assert_allclose(np.reshape(tl.ankle_jacobian(q[0], q[1], p), (2, 2)), fd, atol=1e-8)


def test_ankle_position_clinical_convention():
    """Hip flexion moves the ankle forward (+x); knee flexion of a vertical thigh moves it backward."""
    p = PARAM_SETS["winter_75kg"]
    l1, l2 = p[tl.L1], p[tl.L2]
    np.testing.assert_allclose(tl.ankle_position(0.0, 0.0, p), (0.0, -(l1 + l2)), atol=1e-15)
    assert tl.ankle_position(0.3, 0.0, p)[0] > 0.0
    assert tl.ankle_position(0.0, 0.6, p)[0] < 0.0
    np.testing.assert_allclose(tl.ankle_position(0.0, np.pi / 2, p), (-l2, -l1), atol=1e-15)


# ---- MuJoCo cross-check ----------------------------------------------------------------------------

def _mjcf(p) -> str:
    """The same double pendulum in MJCF: hip axis -y so that +q1 swings the thigh forward (+x); knee axis +y
    so that +q2 turns the shank backward relative to the thigh (absolute shank angle q1 - q2)."""
    m1, l1, r1, i1, m2, l2, r2, i2, g = (float(x) for x in p)
    return f"""
<mujoco model="two_link_leg">
  <option gravity="0 0 {-g!r}" timestep="1e-5" integrator="RK4">
    <flag contact="disable" energy="enable"/>
  </option>
  <worldbody>
    <body name="thigh" pos="0 0 0">
      <joint name="hip" type="hinge" axis="0 -1 0" damping="0" armature="0"/>
      <inertial pos="0 0 {-r1!r}" mass="{m1!r}" diaginertia="{i1!r} {i1!r} {i1!r}"/>
      <body name="shank" pos="0 0 {-l1!r}">
        <joint name="knee" type="hinge" axis="0 1 0" damping="0" armature="0"/>
        <inertial pos="0 0 {-r2!r}" mass="{m2!r}" diaginertia="{i2!r} {i2!r} {i2!r}"/>
        <site name="ankle" pos="0 0 {-l2!r}"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@params
def test_mujoco_same_model(p):
    """MuJoCo's mass matrix, bias forces, forward dynamics, energy, ankle site and its Jacobian match."""
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(_mjcf(p))
    data = mujoco.MjData(model)
    assert model.nv == 2
    rng = np.random.default_rng(20)
    m_full = np.zeros((2, 2))
    jacp = np.zeros((3, 2))
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ankle")
    for q, qd, _ in _states(21, 15):
        tau = rng.normal(0.0, 30.0, 2)
        data.qpos[:] = q
        data.qvel[:] = qd
        data.qfrc_applied[:] = tau
        mujoco.mj_forward(model, data)

        mujoco.mj_fullM(model, data, m_full)
        m = tl.mass_matrix(q, p)
        np.testing.assert_allclose(m_full, m, rtol=1e-9, atol=1e-12 * np.abs(m).max())

        bias = np.add(tl.coriolis_vector(q[1], qd[0], qd[1], p), tl.gravity_vector(q[0], q[1], p))
        np.testing.assert_allclose(data.qfrc_bias, bias, rtol=1e-9, atol=1e-9 * np.abs(bias).max())

        qdd = tl.forward_dynamics(q[0], q[1], qd[0], qd[1], tau[0], tau[1], p)
        np.testing.assert_allclose(data.qacc, qdd, rtol=1e-9, atol=1e-9 * np.abs(qdd).max())

        assert data.energy.sum() == pytest.approx(tl.total_energy(q, qd, p), rel=1e-9, abs=1e-9)

        x, z = tl.ankle_position(q[0], q[1], p)
        np.testing.assert_allclose(data.site_xpos[site], [x, 0.0, z], rtol=1e-9, atol=1e-12)

        mujoco.mj_jacSite(model, data, jacp, None, site)
        jac = np.reshape(tl.ankle_jacobian(q[0], q[1], p), (2, 2))
        np.testing.assert_allclose(jacp[[0, 2]], jac, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(jacp[1], 0.0, atol=1e-15)


def test_mujoco_simulation_matches_cogait_trajectory():
    """An unforced MuJoCo RK4 simulation of 0.5 s follows the solve_ivp trajectory of forward_dynamics."""
    mujoco = pytest.importorskip("mujoco")
    p = PARAM_SETS["winter_75kg"]
    model = mujoco.MjModel.from_xml_string(_mjcf(p))
    model.opt.timestep = 1e-3
    data = mujoco.MjData(model)
    q0, qd0 = np.array([0.9, 0.4]), np.array([-1.0, 3.0])
    data.qpos[:] = q0
    data.qvel[:] = qd0
    for _ in range(500):
        mujoco.mj_step(model, data)
    q, qd = _integrate(p, q0, qd0, (0.0, 0.0), data.time)
    np.testing.assert_allclose(data.qpos, q[-1], atol=1e-7)
    np.testing.assert_allclose(data.qvel, qd[-1], atol=1e-6)
