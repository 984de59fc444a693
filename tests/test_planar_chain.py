"""The planar chain (cogait.models.planar_chain): the two-link leg as its n = 2 case against the closed form,
MuJoCo on a branched seven-link tree, the invariants (M symmetric positive definite, q_dot^T (M_dot - 2C) q_dot = 0,
the power balance), and the points', the centre of mass's Jacobians against finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.errors import ConfigError
from cogait.models import offset_link as ol
from cogait.models import planar_chain as pc

G = 9.81


def _leg_chain(leg: ol.LegWithFoot) -> np.ndarray:
    """The Table 2 leg (thigh; shank with the foot) as a chain, from the segments' own numbers."""
    thigh, body = ol.TABLE2_THIGH, leg.link2
    return pc.pack_chain([
        pc.ChainLink(-1, 0.0, 0.0, thigh.mass_kg, thigh.com_from_proximal_m, 0.0, thigh.inertia_com_kgm2),
        pc.ChainLink(0, thigh.length_m, 0.0, body.mass_kg, body.com_along_m, body.com_forward_m,
                     body.inertia_com_kgm2)])


def _tree(seed: int) -> np.ndarray:
    """A random seven-link biped-shaped tree: foot, shank, thigh (the stance leg from its root), then trunk and the
    swing thigh both at the hip (the stance thigh's end), the swing shank and foot."""
    rng = np.random.default_rng(seed)
    parents = [-1, 0, 1, 2, 2, 4, 5]
    links = []
    for p in parents:
        length_of_parent = 0.0 if p < 0 else float(rng.uniform(0.1, 0.5))
        links.append(pc.ChainLink(p, length_of_parent, float(rng.uniform(-0.05, 0.05)), float(rng.uniform(0.5, 20)),
                                  float(rng.uniform(0.0, 0.4)), float(rng.uniform(-0.08, 0.08)),
                                  float(rng.uniform(0.005, 0.5))))
    return pc.pack_chain(links)


def _states(seed: int, count: int, n: int):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-1.5, 1.5, n), rng.normal(0.0, 2.0, n), rng.normal(0.0, 5.0, n)


def test_the_two_link_leg_is_the_chains_n2_case():
    """With q = (q_hip, -q_knee) and tau likewise, the chain's M, C q_dot + G, G and forward dynamics equal
    offset_link's closed form (two_link's algebra at the offset COM) to 1e-12."""
    leg = ol.table2_leg(ol.FootGeometry(dorsiflexion_rad=0.28))
    links, p, flip = _leg_chain(leg), leg.params, np.array([1.0, -1.0])
    for q, qd, tau in _states(1, 20, 2):
        qc, qdc = q * flip, qd * flip
        m = pc.mass_matrix(qc, links)
        np.testing.assert_allclose(np.outer(flip, flip) * m, ol.mass_matrix(q, p), rtol=1e-12, atol=1e-12)
        bias = np.add(ol.coriolis_vector(q[1], qd[0], qd[1], p), ol.gravity_vector(q[0], q[1], p))
        np.testing.assert_allclose(flip * pc.bias_forces(qc, qdc, links, G), bias, rtol=1e-12, atol=1e-10)
        np.testing.assert_allclose(flip * pc.gravity_vector(qc, links, G), ol.gravity_vector(q[0], q[1], p),
                                   rtol=1e-12, atol=1e-10)
        qdd = ol.forward_dynamics(q[0], q[1], qd[0], qd[1], tau[0], tau[1], p)
        np.testing.assert_allclose(flip * pc.forward_dynamics(qc, qdc, flip * tau, links, G), qdd, rtol=1e-10,
                                   atol=1e-10)


def test_points_of_the_leg_are_link_points_heel_and_toe():
    """The heel and toe as chain points of link 2 are cogait.models.link_point's (the leg's own kinematics)."""
    from cogait.models.link_point import point_position as leg_point

    leg = ol.table2_leg(ol.FootGeometry(dorsiflexion_rad=0.28))
    links, geom, l2 = _leg_chain(leg), leg.foot_geometry, ol.TABLE2_SHANK.length_m
    for q, _, _ in _states(2, 10, 2):
        for point, (along, forward) in ((leg.heel, geom.heel(l2)), (leg.toe, geom.toe(l2, ol.TABLE2_FOOT.length_m))):
            got = pc.point_position(np.array([q[0], -q[1]]), links, np.zeros(2), 1, along, forward)
            assert got == pytest.approx(leg_point(q[0], q[1], point), abs=1e-12)


def _mjcf(links: np.ndarray, root: np.ndarray) -> str:
    """The tree in MJCF: every joint a hinge about -y (counter-clockwise in x-z), a link's frame with -z along it
    and +x forward, written from the packed numbers."""
    ix = pc.CHAIN_LINK.ix
    n = links.shape[0]
    children = {i: [j for j in range(n) if int(links[j, ix.parent]) == i] for i in range(n)}

    def body(i: int) -> str:
        row = [float(x) for x in links[i]]
        pos = (f"{float(root[0])!r} 0 {float(root[1])!r}" if i == 0
               else f"{row[ix.joint_forward]!r} 0 {-row[ix.joint_along]!r}")
        inner = "".join(body(j) for j in children[i])
        inertia = row[ix.inertia]
        return (f'<body name="l{i}" pos="{pos}"><joint name="j{i}" type="hinge" axis="0 -1 0"/>'
                f'<inertial pos="{row[ix.com_forward]!r} 0 {-row[ix.com_along]!r}" mass="{row[ix.mass]!r}" '
                f'diaginertia="{inertia!r} {inertia!r} {inertia!r}"/>{inner}</body>')

    return (f'<mujoco><option gravity="0 0 {-G!r}"><flag contact="disable" energy="enable"/></option>'
            f"<worldbody>{body(0)}</worldbody></mujoco>")


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_a_branched_seven_link_tree_matches_mujoco(seed):
    """MuJoCo's M(q) (mj_fullM), bias C q_dot + G (qfrc_bias) and energy equal the chain's to 1e-9 for a random
    biped-shaped tree with its root joint off the origin."""
    mujoco = pytest.importorskip("mujoco")
    links, root = _tree(seed), np.array([0.3, -0.2])
    model = mujoco.MjModel.from_xml_string(_mjcf(links, root))
    data = mujoco.MjData(model)
    full = np.zeros((7, 7))
    for q, qd, _ in _states(seed + 10, 15, 7):
        data.qpos[:], data.qvel[:] = q, qd
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, full)
        m = pc.mass_matrix(q, links)
        np.testing.assert_allclose(full, m, rtol=1e-9, atol=1e-9 * np.abs(m).max())
        bias = pc.bias_forces(q, qd, links, G)
        np.testing.assert_allclose(data.qfrc_bias, bias, rtol=1e-9, atol=1e-9 * np.abs(bias).max())
        assert data.energy.sum() == pytest.approx(pc.total_energy(q, qd, links, root, G), rel=1e-9, abs=1e-9)


@pytest.mark.parametrize("seed", [6, 7])
def test_the_mass_matrix_is_spd_and_m_dot_minus_2c_is_skew(seed):
    """M is symmetric positive definite, and q_dot^T M_dot q_dot = 2 q_dot^T C q_dot (M_dot - 2C skew, with
    C q_dot = bias - G and M_dot by a central difference along q_dot)."""
    links = _tree(seed)
    for q, qd, _ in _states(seed, 10, 7):
        m = pc.mass_matrix(q, links)
        np.testing.assert_allclose(m, m.T, atol=1e-12)
        assert np.linalg.eigvalsh(m).min() > 0.0
        h = 1e-6
        m_dot = (pc.mass_matrix(q + h * qd, links) - pc.mass_matrix(q - h * qd, links)) / (2 * h)
        c_qd = pc.bias_forces(q, qd, links, G) - pc.gravity_vector(q, links, G)
        assert qd @ m_dot @ qd == pytest.approx(2.0 * qd @ c_qd, rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("seed", [6, 7])
def test_the_coriolis_matrix_is_christoffel_s(seed):
    """C(q, q_dot) q_dot is the bias less gravity (1e-10), M_dot - 2C is a skew matrix (every entry, M_dot by a
    central difference along q_dot: 1e-6), and C equals the Christoffel symbols from central differences of M."""
    links = _tree(seed)
    h = 1e-6
    for q, qd, _ in _states(seed + 20, 6, 7):
        c = pc.coriolis_matrix(q, qd, links)
        c_qd = pc.bias_forces(q, qd, links, G) - pc.gravity_vector(q, links, G)
        np.testing.assert_allclose(c @ qd, c_qd, rtol=1e-10, atol=1e-10 * np.abs(c_qd).max())
        m_dot = (pc.mass_matrix(q + h * qd, links) - pc.mass_matrix(q - h * qd, links)) / (2 * h)
        np.testing.assert_allclose(m_dot - 2 * c, -(m_dot - 2 * c).T, atol=1e-6 * np.abs(m_dot).max())
        dm = np.stack([(pc.mass_matrix(q + h * e, links) - pc.mass_matrix(q - h * e, links)) / (2 * h)
                       for e in np.eye(7)], axis=-1)  # dm[i, j, k] = dM_ij / dq_k
        symbols = 0.5 * (dm + dm.transpose(0, 2, 1) - dm.transpose(2, 1, 0))
        np.testing.assert_allclose(pc.christoffel(q, links), symbols, atol=1e-6 * np.abs(dm).max())


def test_power_balance_under_the_forward_dynamics():
    """Under constant joint torques, dE/dt = q_dot . tau along the forward dynamics (RK4 at 0.1 ms over 0.2 s: the
    energy's change equals the torques' work to 1e-6 of the energy's range)."""
    links, root = _tree(8), np.zeros(2)
    q, qd = np.full(7, 0.2), np.zeros(7)
    tau = np.linspace(-3.0, 3.0, 7)

    def f(state):
        return np.concatenate([state[7:], pc.forward_dynamics(state[:7], state[7:], tau, links, G)])

    state, h, work = np.concatenate([q, qd]), 1e-4, 0.0
    start = pc.total_energy(q, qd, links, root, G)
    energies = [start]
    for _ in range(2000):
        k1 = f(state)
        k2 = f(state + h / 2 * k1)
        k3 = f(state + h / 2 * k2)
        k4 = f(state + h * k3)
        step = h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        work += tau @ step[:7]
        state = state + step
        energies.append(pc.total_energy(state[:7], state[7:], links, root, G))
    assert energies[-1] - start == pytest.approx(work, abs=1e-6 * np.ptp(energies))


def test_jacobians_are_the_positions_derivatives():
    """A point's Jacobian and the centre of mass's equal central differences of their positions."""
    links, root = _tree(9), np.array([0.1, 0.05])
    for q, _, _ in _states(9, 5, 7):
        for link, along, forward in ((6, 0.1, 0.05), (3, 0.3, -0.02), (0, 0.0, 0.0)):
            jac = pc.point_jacobian(q, links, root, link, along, forward)
            for j in range(7):
                e = np.zeros(7)
                e[j] = 1e-6
                diff = (np.array(pc.point_position(q + e, links, root, link, along, forward))
                        - np.array(pc.point_position(q - e, links, root, link, along, forward))) / 2e-6
                np.testing.assert_allclose(jac[:, j], diff, atol=1e-8)
        _, _, jac = pc.center_of_mass(q, links, root)
        for j in range(7):
            e = np.zeros(7)
            e[j] = 1e-6
            diff = (np.array(pc.center_of_mass(q + e, links, root)[:2])
                    - np.array(pc.center_of_mass(q - e, links, root)[:2])) / 2e-6
            np.testing.assert_allclose(jac[:, j], diff, atol=1e-8)


@pytest.mark.parametrize("links", [[], [pc.ChainLink(0, 0, 0, 1, 0, 0, 0.1)],
                                   [pc.ChainLink(-1, 0, 0, 1, 0, 0, 0.1), pc.ChainLink(2, 0, 0, 1, 0, 0, 0.1)]])
def test_a_chain_with_a_bad_parent_is_refused(links):
    """No link, a root that is not the first, or a parent after its child: ConfigError naming the field."""
    with pytest.raises(ConfigError, match="link"):
        pc.pack_chain(links)


def test_the_mass_matrix_is_the_inverse_dynamics_columns():
    """M(q)'s energy sum equals the torques of unit accelerations with no rate or gravity (1e-12), on the biped."""
    from cogait.devices.exoskeleton.body import biped_chain, table1_biped

    links = biped_chain(table1_biped(), "heel")
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-np.pi, np.pi, 7)
        columns = np.column_stack([pc.inverse_dynamics(q, np.zeros(7), e, links, np.zeros(2), 0.0)
                                   for e in np.eye(7)])
        np.testing.assert_allclose(pc.mass_matrix(q, links), columns, atol=1e-12)


def test_the_centre_of_mass_jacobian_is_its_derivative():
    """center_of_mass's Jacobian equals central differences of its position (1e-8)."""
    from cogait.devices.exoskeleton.body import biped_chain, table1_biped

    links = biped_chain(table1_biped(), "heel")
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, 7)
    root = np.array([0.3, 0.0])
    _, _, jac = pc.center_of_mass(q, links, root)
    h = 1e-6
    for j in range(7):
        e = np.zeros(7)
        e[j] = h
        ahead, behind = pc.center_of_mass(q + e, links, root), pc.center_of_mass(q - e, links, root)
        np.testing.assert_allclose([(ahead[0] - behind[0]) / (2 * h), (ahead[1] - behind[1]) / (2 * h)], jac[:, j],
                                   atol=1e-8)


def test_the_christoffel_symbols_are_the_bias_forces_quadratic_form():
    """christoffel's symbols equal the polarised bias forces, (b(e_j + e_k) - b(e_j) - b(e_k)) / 2 (1e-11)."""
    from cogait.devices.exoskeleton.body import biped_chain, table1_biped

    links = biped_chain(table1_biped(), "heel")
    q = np.random.default_rng(5).uniform(-np.pi, np.pi, 7)
    eye, zero, origin = np.eye(7), np.zeros(7), np.zeros(2)

    def bias(v):
        return pc.inverse_dynamics(q, v, zero, links, origin, 0.0)

    c = pc.christoffel(q, links)
    for j in range(7):
        for k in range(7):
            expected = bias(eye[j]) if j == k else 0.5 * (bias(eye[j] + eye[k]) - bias(eye[j]) - bias(eye[k]))
            np.testing.assert_allclose(c[:, j, k], expected, atol=1e-11)


@pytest.mark.parametrize("seed", [6, 7])
def test_the_one_pass_coriolis_matrix_is_the_christoffel_contraction(seed):
    """coriolis_matrix's one pass equals sum_k christoffel[:, :, k] q_dot_k to rounding (1e-13 of its size)."""
    links = _tree(seed)
    for q, qd, _ in _states(seed + 40, 6, 7):
        expected = np.einsum("ijk,k->ij", pc.christoffel(q, links), qd)
        np.testing.assert_allclose(pc.coriolis_matrix(q, qd, links), expected, atol=1e-13 * np.abs(expected).max())


def test_a_points_bias_acceleration_is_its_jacobians_rate():
    """point_motion's position and Jacobian are point_position's and point_jacobian's, and its J_dot q_dot equals
    a central difference of J q_dot along q_dot (1e-7)."""
    links, root = _tree(10), np.array([0.1, 0.05])
    h = 1e-6
    for q, qd, _ in _states(10, 5, 7):
        for link, along, forward in ((6, 0.1, 0.05), (3, 0.3, -0.02), (0, 0.2, 0.01)):
            p, jac, bias = pc.point_motion(q, qd, links, root, link, along, forward)
            np.testing.assert_allclose(p, pc.point_position(q, links, root, link, along, forward), atol=1e-15)
            np.testing.assert_allclose(jac, pc.point_jacobian(q, links, root, link, along, forward), atol=1e-15)
            rate = (pc.point_jacobian(q + h * qd, links, root, link, along, forward)
                    - pc.point_jacobian(q - h * qd, links, root, link, along, forward)) @ qd / (2 * h)
            np.testing.assert_allclose(bias, rate, atol=1e-7 * max(1.0, np.abs(rate).max()))


def test_the_in_place_dynamics_and_point_motion_are_the_allocating_ones():
    """mass_and_bias_into's M and bias are mass_and_bias's, and point_motion_in on its scratch gives point_motion's
    position, Jacobian and J_dot q_dot (to rounding: the same sums in another order)."""
    links, root = _tree(11), np.array([0.1, 0.05])
    work, m, bias, jac = np.empty((7, pc.SCRATCH_COLUMNS)), np.empty((7, 7)), np.empty(7), np.empty((2, 7))
    for q, qd, _ in _states(11, 5, 7):
        pc.mass_and_bias_into(q, qd, links, G, work, m, bias)
        m_ref, bias_ref = pc.mass_and_bias(q, qd, links, G)
        np.testing.assert_array_equal(m, m_ref)
        np.testing.assert_array_equal(bias, bias_ref)
        for link, along, forward in ((6, 0.1, 0.05), (3, 0.3, -0.02), (0, 0.2, 0.01)):
            x, z, bx, bz = pc.point_motion_in(work, links, root, link, along, forward, jac)
            p, jac_ref, bias_ref = pc.point_motion(q, qd, links, root, link, along, forward)
            np.testing.assert_allclose([x, z], p, rtol=0, atol=1e-15)
            np.testing.assert_allclose(jac, jac_ref, rtol=0, atol=1e-15)
            np.testing.assert_allclose([bx, bz], bias_ref, rtol=1e-13, atol=1e-13)


def test_the_roots_reaction_is_the_weight_and_the_centre_of_mass_acceleration():
    """root_reaction's force is m (c_ddot + g), c_ddot = J_c q_ddot + J_c_dot q_dot from center_of_mass by central
    differences (1e-6 of the weight), and its torques are inverse_dynamics'."""
    links, root = _tree(11), np.array([0.2, 0.0])
    mass = links[:, pc.CHAIN_LINK.ix.mass].sum()
    h = 1e-6
    for q, qd, qdd in _states(11, 5, 7):
        tau, force = pc.root_reaction(q, qd, qdd, links, root, G)
        np.testing.assert_allclose(tau, pc.inverse_dynamics(q, qd, qdd, links, root, G), atol=1e-12)
        jac = pc.center_of_mass(q, links, root)[2]
        rate = (pc.center_of_mass(q + h * qd, links, root)[2] - pc.center_of_mass(q - h * qd, links, root)[2]) / (2 * h)
        expected = mass * (jac @ qdd + rate @ qd + np.array([0.0, G]))
        np.testing.assert_allclose(force, expected, atol=1e-6 * mass * G)


def test_a_trajectorys_torques_are_each_samples_inverse_dynamics():
    """inverse_dynamics_along over k samples (its scratch reused) gives each sample's inverse_dynamics exactly."""
    links, root = _tree(12), np.array([0.3, -0.1])
    q, qd, qdd = (np.array(rows) for rows in zip(*_states(12, 9, 7), strict=True))
    along = pc.inverse_dynamics_along(q, qd, qdd, links, root, G)
    each = np.array([pc.inverse_dynamics(*state, links, root, G) for state in zip(q, qd, qdd, strict=True)])
    assert along.shape == (9, 7)
    np.testing.assert_array_equal(along, each)
