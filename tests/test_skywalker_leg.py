"""The Skywalker's leg (seed 002, Fig. 7a, eqs. 6, 8, 9): a two-link leg whose link 2 (shank + rigid foot) has an
off-axis centre of mass, points on its links, and its Cartesian dynamics at the heel and the toe.

Checked against MuJoCo simulating the same leg (the foot a welded child body, so MuJoCo does the combination
itself), finite differences, Lagrangian invariants, hand sums of point masses, and two_link's own kernels.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogait.body.anthropometry import Person, leg_segments
from cogait.body.segments import Segment
from cogait.models import cartesian as ca
from cogait.models import link_point as lp
from cogait.models import offset_link as ol
from cogait.models import two_link as tl
from cogait.models.rigid_body import PlanarBody, combine

TABLE2 = ol.table2_leg()


def _random_leg(seed: int) -> ol.LegWithFoot:
    """A random thigh, shank and foot; the foot's COM lands ahead of or behind the shank's axis."""
    rng = np.random.default_rng(seed)
    thigh = Segment(rng.uniform(3.0, 12.0), rng.uniform(0.3, 0.55), rng.uniform(0.1, 0.3), rng.uniform(0.05, 0.4))
    shank = Segment(rng.uniform(1.5, 6.0), rng.uniform(0.3, 0.5), rng.uniform(0.1, 0.3), rng.uniform(0.02, 0.2))
    foot = Segment(rng.uniform(0.5, 2.0), rng.uniform(0.2, 0.3), rng.uniform(0.0, 0.2), rng.uniform(0.005, 0.08))
    geometry = ol.FootGeometry(rng.uniform(0.0, 0.12), rng.uniform(0.0, 0.15), rng.uniform(0.0, 0.06))
    return ol.leg_with_foot(thigh, shank, foot, geometry, rng.uniform(5.0, 12.0))


LEGS = {"table2": TABLE2, "stick_foot": ol.table2_leg(ol.FootGeometry(0.0, 0.0, 0.0)),
        "random_1": _random_leg(1), "random_2": _random_leg(2), "random_3": _random_leg(3)}
legs = pytest.mark.parametrize("leg", list(LEGS.values()), ids=list(LEGS))


def _states(seed: int, n: int):
    """n random (q, qd, qdd) triples, angles over a full turn."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-np.pi, np.pi, 2), rng.uniform(-6.0, 6.0, 2), rng.uniform(-40.0, 40.0, 2)


def _points(leg: ol.LegWithFoot):
    """The heel, the toe, the ankle, and a point on the thigh 0.1 m ahead of its axis."""
    return {"heel": leg.heel, "toe": leg.toe, "ankle": leg.ankle,
            "thigh_front": lp.pack_point(0.3, 0.1, 1, leg.params[tl.L1])}


# ---- MuJoCo --------------------------------------------------------------------------------------------------

def _mjcf(thigh: Segment, shank: Segment, foot: Segment, geom: ol.FootGeometry, g: float) -> str:
    """The leg in MJCF, written from the raw segments: hip axis -y (+q1 swings the thigh forward), knee axis +y (+q2
    turns the shank back); the foot is a child body of the shank with no joint, its frame at the ankle, so MuJoCo
    welds it and combines the masses itself. In these frames x is forward and -z is down the link."""
    ha, hb, hc = geom.ankle_height_m, geom.heel_behind_ankle_m, geom.com_height_m
    return f"""
<mujoco model="skywalker_leg">
  <option gravity="0 0 {-g!r}" timestep="1e-4" integrator="RK4">
    <flag contact="disable" energy="enable"/>
  </option>
  <worldbody>
    <body name="thigh" pos="0 0 0">
      <joint name="hip" type="hinge" axis="0 -1 0"/>
      <inertial pos="0 0 {-thigh.com_from_proximal_m!r}" mass="{thigh.mass_kg!r}"
                diaginertia="{thigh.inertia_com_kgm2!r} {thigh.inertia_com_kgm2!r} {thigh.inertia_com_kgm2!r}"/>
      <site name="thigh_front" pos="0.1 0 -0.3"/>
      <body name="shank" pos="0 0 {-thigh.length_m!r}">
        <joint name="knee" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 {-shank.com_from_proximal_m!r}" mass="{shank.mass_kg!r}"
                  diaginertia="{shank.inertia_com_kgm2!r} {shank.inertia_com_kgm2!r} {shank.inertia_com_kgm2!r}"/>
        <body name="foot" pos="0 0 {-shank.length_m!r}">
          <inertial pos="{foot.com_from_proximal_m - hb!r} 0 {-(ha - hc)!r}" mass="{foot.mass_kg!r}"
                    diaginertia="{foot.inertia_com_kgm2!r} {foot.inertia_com_kgm2!r} {foot.inertia_com_kgm2!r}"/>
          <site name="ankle" pos="0 0 0"/>
          <site name="heel" pos="{-hb!r} 0 {-ha!r}"/>
          <site name="toe" pos="{foot.length_m - hb!r} 0 {-ha!r}"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _random_raw(seed: int):
    """Raw segments and geometry for a MuJoCo model and the same leg built by cogait."""
    rng = np.random.default_rng(seed)
    thigh = Segment(rng.uniform(3.0, 12.0), rng.uniform(0.3, 0.55), rng.uniform(0.1, 0.3), rng.uniform(0.05, 0.4))
    shank = Segment(rng.uniform(1.5, 6.0), rng.uniform(0.3, 0.5), rng.uniform(0.1, 0.3), rng.uniform(0.02, 0.2))
    foot = Segment(rng.uniform(0.5, 2.0), rng.uniform(0.2, 0.3), rng.uniform(0.0, 0.2), rng.uniform(0.005, 0.08))
    geom = ol.FootGeometry(rng.uniform(0.0, 0.12), rng.uniform(0.0, 0.15), rng.uniform(0.0, 0.06))
    return thigh, shank, foot, geom, rng.uniform(5.0, 12.0)


RAW = {"table2": (ol.TABLE2_THIGH, ol.TABLE2_SHANK, ol.TABLE2_FOOT, ol.FootGeometry(), 9.81),
       "random_11": _random_raw(11), "random_12": _random_raw(12), "random_13": _random_raw(13)}
raws = pytest.mark.parametrize("raw", list(RAW.values()), ids=list(RAW))


@raws
def test_mujoco_dynamics(raw):
    """MuJoCo's M(q), bias C q_dot + G, forward dynamics q_ddot and energy match offset_link's to ~1e-9."""
    mujoco = pytest.importorskip("mujoco")
    leg = ol.leg_with_foot(*raw)
    p = leg.params
    model = mujoco.MjModel.from_xml_string(_mjcf(*raw))
    data = mujoco.MjData(model)
    rng = np.random.default_rng(30)
    m_full = np.zeros((2, 2))
    for q, qd, _ in _states(31, 20):
        tau = rng.normal(0.0, 30.0, 2)
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = q, qd, tau
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, m_full)
        m = ol.mass_matrix(q, p)
        np.testing.assert_allclose(m_full, m, rtol=1e-9, atol=1e-12 * np.abs(m).max())
        bias = np.add(ol.coriolis_vector(q[1], qd[0], qd[1], p), ol.gravity_vector(q[0], q[1], p))
        np.testing.assert_allclose(data.qfrc_bias, bias, rtol=1e-9, atol=1e-9 * np.abs(bias).max())
        qdd = ol.forward_dynamics(q[0], q[1], qd[0], qd[1], tau[0], tau[1], p)
        np.testing.assert_allclose(data.qacc, qdd, rtol=1e-9, atol=1e-9 * np.abs(qdd).max())
        assert data.energy.sum() == pytest.approx(ol.total_energy(q, qd, p), rel=1e-9, abs=1e-9)


@raws
def test_mujoco_points_jacobians_and_bias_acceleration(raw):
    """Heel, toe, ankle and a thigh point: positions, Jacobians (mj_jacSite) and J_dot q_dot (mj_jacDot) match."""
    mujoco = pytest.importorskip("mujoco")
    leg = ol.leg_with_foot(*raw)
    model = mujoco.MjModel.from_xml_string(_mjcf(*raw))
    data = mujoco.MjData(model)
    jacp, jdot = np.zeros((3, 2)), np.zeros((3, 2))
    for q, qd, _ in _states(32, 15):
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(model, data)
        for name, pt in _points(leg).items():
            site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
            x, z = lp.point_position(q[0], q[1], pt)
            np.testing.assert_allclose(data.site_xpos[site], [x, 0.0, z], rtol=1e-9, atol=1e-12)
            mujoco.mj_jacSite(model, data, jacp, None, site)
            np.testing.assert_allclose(jacp[[0, 2]], lp.jacobian(q, pt), rtol=1e-9, atol=1e-12)
            mujoco.mj_jacDot(model, data, jdot, None, data.site_xpos[site], model.site_bodyid[site])
            bias = lp.bias_acceleration(q, qd, pt)
            np.testing.assert_allclose((jdot @ qd)[[0, 2]], bias, rtol=1e-9, atol=1e-9 * (np.abs(bias).max() + 1e-3))


# ---- the polar mapping -------------------------------------------------------------------------------------

def test_delta_zero_is_two_link_bit_for_bit():
    """With delta = 0 every offset_link kernel returns exactly (==) what two_link's returns for the same leg."""
    leg = leg_segments(Person()).pack()  # a Lokomat-style leg, COM on the shank's axis
    p = np.append(leg, [0.0, 1.0, 0.0])  # delta, its cosine and sine
    ol.OFFSET_LEG.check(p)
    for q, qd, qdd in _states(40, 50):
        q1, q2, qd1, qd2, a1, a2 = (float(v) for v in (*q, *qd, *qdd))
        assert ol.mass_matrix_entries(q2, p) == tl.mass_matrix_entries(q2, leg)
        assert ol.coriolis_vector(q2, qd1, qd2, p) == tl.coriolis_vector(q2, qd1, qd2, leg)
        assert ol.gravity_vector(q1, q2, p) == tl.gravity_vector(q1, q2, leg)
        assert ol.inverse_dynamics(q1, q2, qd1, qd2, a1, a2, p) == tl.inverse_dynamics(q1, q2, qd1, qd2, a1, a2, leg)
        assert ol.forward_dynamics(q1, q2, qd1, qd2, a1, a2, p) == tl.forward_dynamics(q1, q2, qd1, qd2, a1, a2, leg)
        assert (ol.inverse_dynamics_partials(q1, q2, qd1, qd2, a1, a2, p)
                == tl.inverse_dynamics_partials(q1, q2, qd1, qd2, a1, a2, leg))
        ankle = lp.pack_point(leg[tl.L2], 0.0, 2, leg[tl.L1])
        assert lp.point_position(q1, q2, ankle) == tl.ankle_position(q1, q2, leg)
        assert lp.point_jacobian(q1, q2, ankle) == tl.ankle_jacobian(q1, q2, leg)


@legs
def test_mass_matrix_equals_com_jacobian_form(leg):
    """M(q) equals m1 Jv1^T Jv1 + I1 w1^T w1 + m2 Jv2^T Jv2 + I2 w2^T w2 with link 2's COM as a point of link 2."""
    p = leg.params
    thigh_com = lp.pack_point(p[tl.R1], 0.0, 1, p[tl.L1])
    b = leg.link2
    com2 = lp.pack_point(b.com_along_m, b.com_forward_m, 2, p[tl.L1])
    w1, w2 = np.array([[1.0, 0.0]]), np.array([[1.0, -1.0]])
    for q, _, _ in _states(41, 30):
        j1, j2 = lp.jacobian(q, thigh_com), lp.jacobian(q, com2)
        m = p[tl.M1] * j1.T @ j1 + p[tl.I1] * w1.T @ w1 + p[tl.M2] * j2.T @ j2 + p[tl.I2] * w2.T @ w2
        np.testing.assert_allclose(ol.mass_matrix(q, p), m, rtol=1e-12, atol=1e-14)


@legs
def test_gravity_is_gradient_of_com_height(leg):
    """G(q) equals the gradient of g (m1 z1 + m2 z2), the COM heights computed as points of their links."""
    p = leg.params
    thigh_com = lp.pack_point(p[tl.R1], 0.0, 1, p[tl.L1])
    com2 = lp.pack_point(leg.link2.com_along_m, leg.link2.com_forward_m, 2, p[tl.L1])

    def potential(q):
        return p[tl.GRAV] * (p[tl.M1] * lp.position(q, thigh_com)[1] + p[tl.M2] * lp.position(q, com2)[1])

    h = 1e-6
    for q, _, _ in _states(42, 20):
        fd = [(potential(q + e) - potential(q - e)) / (2 * h) for e in (np.array([h, 0.0]), np.array([0.0, h]))]
        g = np.array(ol.gravity_vector(q[0], q[1], p))
        np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-7 * (np.abs(g).max() + 1.0))


# ---- invariants ----------------------------------------------------------------------------------------------

@legs
def test_mass_matrix_symmetric_positive_definite(leg):
    """M(q) is symmetric with positive eigenvalues over a grid of hip and knee angles."""
    for q1 in np.linspace(-np.pi, np.pi, 5):
        for q2 in np.linspace(-np.pi, np.pi, 37):
            m = ol.mass_matrix(np.array([q1, q2]), leg.params)
            np.testing.assert_array_equal(m, m.T)
            np.linalg.cholesky(m)


@legs
def test_mdot_minus_2c_is_skew_symmetric(leg):
    """C(q, qd) qd equals coriolis_vector, dM/dt equals a finite difference, and dM/dt - 2C is skew-symmetric."""
    p, h = leg.params, 1e-6
    for q, qd, _ in _states(43, 20):
        c = ol.coriolis_matrix(q, qd, p)
        vec = np.array(ol.coriolis_vector(q[1], qd[0], qd[1], p))
        np.testing.assert_allclose(c @ qd, vec, rtol=1e-12, atol=1e-12 * (np.abs(vec).max() + 1.0))
        mdot = ol.mass_matrix_derivative(q, qd, p)
        fd = (ol.mass_matrix(q + h * qd, p) - ol.mass_matrix(q - h * qd, p)) / (2 * h)
        np.testing.assert_allclose(mdot, fd, rtol=1e-6, atol=1e-7 * (np.abs(mdot).max() + 1e-3))
        n = mdot - 2.0 * c
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-12 * (np.abs(n).max() + 1.0))


def _rk4(p, q0, qd0, t_end, dt):
    y = np.array([*q0, *qd0], dtype=float)

    def f(y):
        a1, a2 = ol.forward_dynamics(y[0], y[1], y[2], y[3], 0.0, 0.0, p)
        return np.array([y[2], y[3], a1, a2])

    out = [y]
    for _ in range(round(t_end / dt)):
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out.append(y)
    return np.array(out)


@pytest.mark.parametrize("name", ["table2", "random_1"])
def test_energy_conserved_unforced(name):
    """An unforced RK4 simulation of forward_dynamics (2 s, dt 0.25 ms) keeps total_energy within 1e-8 relative."""
    p = LEGS[name].params
    y = _rk4(p, np.array([1.0, 0.6]), np.array([2.0, -3.0]), 2.0, 2.5e-4)
    energy = np.array([ol.total_energy(s[:2], s[2:], p) for s in y])
    scale = p[tl.GRAV] * (p[tl.M1] * p[tl.R1] + p[tl.M2] * (p[tl.L1] + p[tl.R2]))
    kinetic = energy - np.array([ol.total_energy(s[:2], np.zeros(2), p) for s in y])
    assert kinetic.max() > 0.1 * scale
    assert np.abs(y[:, 1] - y[0, 1]).max() > 1.0  # the knee swings through a wide arc
    assert np.abs(energy - energy[0]).max() < 1e-8 * scale


# ---- points: finite differences ------------------------------------------------------------------------------

@legs
def test_point_jacobian_matches_finite_differences(leg):
    """point_jacobian equals central differences of point_position, for points on both links."""
    h = 1e-6
    for pt in _points(leg).values():
        for q, _, _ in _states(44, 15):
            fd = np.column_stack([(lp.position(q + e, pt) - lp.position(q - e, pt)) / (2 * h)
                                  for e in (np.array([h, 0.0]), np.array([0.0, h]))])
            np.testing.assert_allclose(lp.jacobian(q, pt), fd, atol=1e-8)


@legs
def test_bias_acceleration_matches_finite_differences(leg):
    """J_dot q_dot equals (d/dt J) q_dot and x_ddot - J q_ddot, both by central differences along q(t)."""
    h = 1e-5
    for pt in _points(leg).values():
        for q, qd, qdd in _states(45, 15):
            def path(t, q=q, qd=qd, qdd=qdd):
                return q + qd * t + 0.5 * qdd * t * t
            bias = lp.bias_acceleration(q, qd, pt)
            jdot = (lp.jacobian(path(h), pt) - lp.jacobian(path(-h), pt)) / (2 * h)
            np.testing.assert_allclose(bias, jdot @ qd, rtol=1e-6, atol=1e-6 * (np.abs(bias).max() + 1.0))
            xdd = (lp.position(path(h), pt) - 2 * lp.position(path(0.0), pt) + lp.position(path(-h), pt)) / h ** 2
            acc = np.array(lp.point_acceleration(*q, *qd, *qdd, pt))
            np.testing.assert_allclose(acc, xdd, rtol=1e-4, atol=1e-4 * (np.abs(acc).max() + 1.0))


def test_jacobian_determinant_and_singular_configuration():
    """det J = l1 rho sin(q2 + beta) equals numpy's det, and vanishes where hip, knee and point are collinear."""
    for pt in (TABLE2.heel, TABLE2.toe, TABLE2.ankle):
        for q, _, _ in _states(46, 20):
            assert lp.point_jacobian_determinant(q[1], pt) == pytest.approx(np.linalg.det(lp.jacobian(q, pt)),
                                                                            abs=1e-14)
        beta = pt[lp.POINT.ix.angle]
        q = np.array([0.3, -beta])
        knee = np.array([math.sin(0.3), -math.cos(0.3)]) * pt[lp.POINT.ix.proximal_length]
        x = lp.position(q, pt)
        assert abs(knee[0] * x[1] - knee[1] * x[0]) < 1e-14  # hip (origin), knee and point on one line
        assert abs(np.linalg.det(lp.jacobian(q, pt))) < 1e-15


# ---- rigid-body combination ----------------------------------------------------------------------------------

def test_rigid_body_combination_equals_point_mass_sum():
    """combine() of point-mass clouds gives the mass, COM and COM inertia of the union computed directly."""
    rng = np.random.default_rng(50)

    def direct(m, xy):
        c = (m[:, None] * xy).sum(0) / m.sum()
        return m.sum(), c, float((m * ((xy - c) ** 2).sum(1)).sum())

    clouds = [(rng.uniform(0.1, 2.0, 7), rng.normal(0.0, 0.2, (7, 2)) + rng.normal(0.0, 0.3, 2)) for _ in range(3)]
    bodies = []
    for m, xy in clouds:
        mass, c, inertia = direct(m, xy)
        bodies.append(PlanarBody(mass, c[0], c[1], inertia))
    union = combine(*bodies)
    mass, c, inertia = direct(np.concatenate([m for m, _ in clouds]), np.concatenate([xy for _, xy in clouds]))
    assert union.mass_kg == pytest.approx(mass, rel=1e-14)
    np.testing.assert_allclose([union.com_along_m, union.com_forward_m], c, rtol=1e-12, atol=1e-14)
    assert union.inertia_com_kgm2 == pytest.approx(inertia, rel=1e-12)
    assert union.inertia_about(0.0, 0.0) == pytest.approx(float((np.concatenate([m for m, _ in clouds])
                                                                  * (np.concatenate([xy for _, xy in clouds]) ** 2)
                                                                  .sum(1)).sum()), rel=1e-12)


def test_table2_leg_geometry():
    """Table 2's link 2 is 3.72 + 1.16 kg with its COM ahead of the shank (delta < 0); with the leg straight the
    heel is 0.05 m behind and the toe 0.22 m ahead of the hip's vertical, both 0.47 + 0.45 + 0.08 m below the hip."""
    p = TABLE2.params
    assert p[tl.M2] == pytest.approx(4.88)
    along = (3.72 * 0.19 + 1.16 * (0.45 + 0.08)) / 4.88
    forward = 1.16 * (0.11 - 0.05) / 4.88
    assert p[tl.R2] == pytest.approx(math.hypot(along, forward), rel=1e-14)
    assert p[ol.DELTA] == pytest.approx(-math.atan2(forward, along), rel=1e-14)
    inertia = 0.14 + 3.72 * ((0.19 - along) ** 2 + forward ** 2) + 0.06 + 1.16 * ((0.53 - along) ** 2
                                                                                 + (0.06 - forward) ** 2)
    assert p[tl.I2] == pytest.approx(inertia, rel=1e-13)
    np.testing.assert_allclose(lp.position(np.zeros(2), TABLE2.heel), [-0.05, -1.00], atol=1e-15)
    np.testing.assert_allclose(lp.position(np.zeros(2), TABLE2.toe), [0.22, -1.00], atol=1e-15)
    np.testing.assert_allclose(lp.position(np.zeros(2), TABLE2.ankle), [0.0, -0.92], atol=1e-15)
    np.testing.assert_array_equal(lp.position(np.array([0.4, 0.3]), TABLE2.ankle),
                                  tl.ankle_position(0.4, 0.3, p))


# ---- Cartesian dynamics --------------------------------------------------------------------------------------

def _far_states(pt, seed, n, margin=0.3):
    """Random states whose mapped knee angle q2 + beta is at least ``margin`` rad from 0 and pi."""
    beta = pt[lp.POINT.ix.angle]
    got = 0
    for q, qd, qdd in _states(seed, 10 * n):
        s = abs(math.sin(q[1] + beta))
        if s > math.sin(margin):
            yield q, qd, qdd
            got += 1
            if got == n:
                return


@legs
def test_cartesian_mass_is_inverse_of_j_minv_jt(leg):
    """Away from the singularity M_x of eq. (9) equals (J M^-1 J^T)^-1 and is symmetric positive definite."""
    p = leg.params
    for pt in (leg.heel, leg.toe):
        for q, _, _ in _far_states(pt, 60, 15):
            j = lp.jacobian(q, pt)
            expected = np.linalg.inv(j @ np.linalg.inv(ol.mass_matrix(q, p)) @ j.T)
            t = ca.cartesian_terms(q, np.zeros(2), p, pt)
            assert t[ca.CARTESIAN.ix.damping] == 0.0
            mx = ca.cartesian_mass_matrix(q, p, pt)
            np.testing.assert_allclose(mx, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
            np.linalg.cholesky(mx)


@legs
def test_cartesian_terms_match_matrix_formulas(leg):
    """C_x and G_x equal eq. (9) computed with numpy: J^-T (C q_dot - M J^-1 J_dot q_dot) and J^-T G."""
    p = leg.params
    for pt in (leg.heel, leg.toe):
        for q, qd, _ in _far_states(pt, 61, 15):
            ji = np.linalg.inv(lp.jacobian(q, pt))
            m = ol.mass_matrix(q, p)
            cx = ji.T @ (ol.coriolis_matrix(q, qd, p) @ qd - m @ ji @ lp.bias_acceleration(q, qd, pt))
            gx = ji.T @ np.array(ol.gravity_vector(q[0], q[1], p))
            t = ca.cartesian_terms(q, qd, p, pt)
            ix = ca.CARTESIAN.ix
            np.testing.assert_allclose(t[[ix.cx_x, ix.cx_z]], cx, rtol=1e-9, atol=1e-9 * (np.abs(cx).max() + 1.0))
            np.testing.assert_allclose(t[[ix.gx_x, ix.gx_z]], gx, rtol=1e-9, atol=1e-9 * (np.abs(gx).max() + 1.0))


@legs
def test_cartesian_force_gives_the_commanded_acceleration(leg):
    """tau = J^T F with F = M_x a + C_x + G_x, fed to forward_dynamics, accelerates the point at exactly a."""
    p = leg.params
    rng = np.random.default_rng(62)
    for pt in (leg.heel, leg.toe):
        for q, qd, _ in _far_states(pt, 63, 20):
            a = rng.normal(0.0, 10.0, 2)
            fx, fz, lam = ca.force_for_acceleration(q[0], q[1], qd[0], qd[1], a[0], a[1], p, pt,
                                                    ca.SIGMA_THRESHOLD_M, ca.DAMPING_MAX_M)
            assert lam == 0.0
            tau = ca.force_to_torques(q[0], q[1], fx, fz, pt)
            qdd = ol.forward_dynamics(q[0], q[1], qd[0], qd[1], tau[0], tau[1], p)
            acc = lp.point_acceleration(q[0], q[1], qd[0], qd[1], qdd[0], qdd[1], pt)
            np.testing.assert_allclose(acc, a, rtol=1e-8, atol=1e-8 * (np.abs(a).max() + np.abs(qd).max() ** 2))


def test_damped_inverse_is_exact_far_and_bounded_near_the_singularity():
    """Far from the singularity the inverse is numpy's J^-1 (no damping); across the heel's singular knee angle the
    damping switches on continuously, |J^#| <= 1/eps, and the torques for a bounded acceleration stay bounded."""
    p, pt = TABLE2.params, TABLE2.heel
    eps, lam_max = ca.SIGMA_THRESHOLD_M, ca.DAMPING_MAX_M
    for q, _, _ in _far_states(pt, 70, 20):
        j = lp.jacobian(q, pt)
        inv, lam = ca.inverse(j)
        assert lam == 0.0
        np.testing.assert_allclose(inv, np.linalg.inv(j), rtol=1e-12, atol=1e-12 * np.abs(inv).max())
    beta = pt[lp.POINT.ix.angle]
    q2s = -beta + np.linspace(-0.4, 0.4, 801)  # exactly through the singular angle at the middle
    norms, torques, lams, smins = [], [], [], []
    for q2 in q2s:
        j = lp.jacobian(np.array([0.2, q2]), pt)
        inv, lam = ca.inverse(j)
        norms.append(np.linalg.norm(inv, 2))
        lams.append(lam)
        smins.append(np.linalg.svd(j, compute_uv=False).min())
        fx, fz, _ = ca.force_for_acceleration(0.2, q2, 0.5, -0.5, 3.0, 5.0, p, pt, eps, lam_max)
        torques.append(np.hypot(*ca.force_to_torques(0.2, q2, fx, fz, pt)))
    norms, lams, smins, torques = map(np.array, (norms, lams, smins, torques))
    assert smins[400] < 1e-12  # the sweep passes through the singular configuration
    assert np.all(norms <= 1.0 / eps * (1.0 + 1e-9))
    assert np.all(np.isfinite(torques)) and torques.max() < 200.0
    np.testing.assert_array_equal(lams > 0.0, smins < eps)
    assert lams[400] == pytest.approx(lam_max, rel=1e-9)
    np.testing.assert_allclose(lams, lam_max * np.sqrt(np.clip(1.0 - (smins / eps) ** 2, 0.0, None)), atol=1e-9)
    # without damping, the same sweep's torque grows without bound as the singularity nears
    _fx, _fz, _ = ca.force_for_acceleration(0.2, q2s[401], 0.5, -0.5, 3.0, 5.0, p, pt, 1e-12, 0.0)
    assert np.hypot(*ca.force_to_torques(0.2, q2s[401], _fx, _fz, pt)) > 10.0 * torques.max()


def test_singular_values_match_numpy():
    """singular_values gives numpy's (sigma_min, sigma_max) of J, also at a near-singular J."""
    for pt in (TABLE2.heel, TABLE2.toe):
        for q, _, _ in _states(71, 20):
            j = lp.jacobian(q, pt)
            s = np.linalg.svd(j, compute_uv=False)
            np.testing.assert_allclose(ca.singular_values(*j.ravel()), [s[1], s[0]], rtol=1e-10, atol=1e-15)
    j = lp.jacobian(np.array([0.2, -TABLE2.heel[lp.POINT.ix.angle] + 1e-9]), TABLE2.heel)
    s = np.linalg.svd(j, compute_uv=False)
    assert ca.singular_values(*j.ravel())[0] == pytest.approx(s[1], rel=1e-6)


# ---- reachability and inverse kinematics ---------------------------------------------------------------------

def test_inverse_kinematics_and_reach():
    """Inside the annulus |l1 - rho| <= r <= l1 + rho inverse kinematics puts the heel where asked (both knee
    branches); outside it reports not reachable, and is_reachable agrees with the annulus."""
    pt = TABLE2.heel
    r_min, r_max = lp.reach_annulus(pt)
    assert r_max == pytest.approx(0.47 + math.hypot(0.53, 0.05))
    rng = np.random.default_rng(80)
    for _ in range(50):
        r, ang = rng.uniform(r_min + 1e-3, r_max - 1e-3), rng.uniform(-np.pi, np.pi)
        x, z = r * math.sin(ang), -r * math.cos(ang)
        assert lp.is_reachable(x, z, pt)
        for sign in (1.0, -1.0):
            q1, q2, ok = lp.point_inverse_kinematics(x, z, sign, pt)
            assert ok
            np.testing.assert_allclose(lp.point_position(q1, q2, pt), (x, z), atol=1e-12)
            assert sign * math.sin(q2 + pt[lp.POINT.ix.angle]) >= 0.0
    for r in (r_max + 0.01, r_min - 0.01):
        assert not lp.is_reachable(0.0, -r, pt)
        assert not lp.point_inverse_kinematics(0.0, -r, 1.0, pt)[2]
    assert not lp.is_reachable(0.0, -(r_max - 0.01), pt, margin_m=0.02)
    # the seed's heel-strike point (x 0.50, 0.90 below the hip) lies outside the Table 2 heel's reach (SEED-NOTES)
    assert not lp.is_reachable(0.50, -0.90, pt)


def test_the_capped_cartesian_mass_keeps_its_eigenvectors_and_clips_its_eigenvalues():
    """cap_mass: numpy's eigenvalues of the result are min(lambda_i, cap) with the same eigenvectors; below the
    cap the matrix is returned as it was."""
    from cogait.models.cartesian import cap_mass

    rng = np.random.default_rng(3)
    for _ in range(200):
        a = rng.normal(size=(2, 2))
        m = a @ a.T * rng.uniform(0.1, 60.0) + np.eye(2) * 0.1
        cap = rng.uniform(1.0, 40.0)
        c11, c12, c22 = cap_mass(m[0, 0], m[0, 1], m[1, 1], cap)
        capped = np.array([[c11, c12], [c12, c22]])
        values, vectors = np.linalg.eigh(m)
        np.testing.assert_allclose(np.linalg.eigvalsh(capped), np.minimum(values, cap), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(capped @ vectors, vectors * np.minimum(values, cap), rtol=1e-8, atol=1e-8)
    assert cap_mass(2.0, 0.5, 3.0, 10.0) == (2.0, 0.5, 3.0)


def test_a_dorsiflexed_foot_is_the_neutral_one_turned_about_the_ankle():
    """FootGeometry(dorsiflexion_rad=a): heel, toe and the foot's centre of mass are the neutral ones rotated by a
    about the ankle, toes up (closer to the knee along the shank); the distances from the ankle are kept."""
    neutral, turned = ol.FootGeometry(), ol.FootGeometry(dorsiflexion_rad=0.2)
    l2, length = 0.45, 0.27
    for a, b in ((neutral.heel(l2), turned.heel(l2)), (neutral.toe(l2, length), turned.toe(l2, length))):
        rel_a = np.array(a) - [l2, 0.0]
        rel_b = np.array(b) - [l2, 0.0]
        rotation = np.array([[np.cos(0.2), -np.sin(0.2)], [np.sin(0.2), np.cos(0.2)]])
        np.testing.assert_allclose(rel_b, rotation @ rel_a, atol=1e-15)
    assert turned.toe(l2, length)[0] < neutral.toe(l2, length)[0]  # the toe is higher: toes up
    body_a, body_b = neutral.foot_body(ol.TABLE2_FOOT, l2), turned.foot_body(ol.TABLE2_FOOT, l2)
    assert np.hypot(body_a.com_along_m - l2, body_a.com_forward_m) == pytest.approx(
        np.hypot(body_b.com_along_m - l2, body_b.com_forward_m))
