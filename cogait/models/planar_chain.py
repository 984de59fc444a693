"""A planar tree of rigid links joined by revolute joints, rooted at a fixed point: its dynamics by the recursive
Newton-Euler algorithm, its points, their Jacobians, and the centre of mass (issue 20: one planar chain for every
device; the two-link leg is its n = 2 case, tests/test_planar_chain.py).

**Links and angles.** Link i hangs from its joint; its axis points along u(phi_i) = (sin phi_i, -cos phi_i) (down
at phi = 0, the distal end swinging forward, +x, as phi grows: counter-clockwise in the sagittal x-z plane, z up)
and its forward normal is n(phi_i) = (cos phi_i, sin phi_i). A point of a link is (along, forward) in that frame.
Each link's absolute angle is its parent's plus its own joint angle, phi_i = phi_parent(i) + q_i (the root's
phi_0 = q_0, from the world). A link's joint sits on its parent at (joint_along, joint_forward) in the parent's
frame (the parent's distal end is (length, 0)); the root's joint is the chain's fixed ``root`` point in the world.
Links are ordered parent before child, so a tree (a biped's stance leg, pelvis, trunk and swing leg) is one array.

The two-link leg of cogait.models.two_link / offset_link is the chain (thigh, shank) with q = (q_hip, -q_knee):
its knee angle grows as the shank turns back.

**Dynamics.** Eq. (6)'s form, M(q) q_ddot + C(q, q_dot) q_dot + G(q) = tau, with tau_i the torque of joint i on its
link (the generalised force of q_i). :func:`inverse_dynamics` is the recursive Newton-Euler algorithm written for
the plane (angular quantities are scalars, the cross product a x b = a_x b_z - a_z b_x): a forward pass of angular
velocities and of the joints' and centres' accelerations, gravity entering as an upward acceleration g of the root,
then a backward pass of each subtree's force and of its moment about the link's joint. C q_dot + G is one call with
q_ddot = 0. M(q) is the links' kinetic energy in the joints' rates: joint j turns every link k below it about
joint j's position p_j, so M_ij = sum over the links k below both i and j of m_k (c_k - p_i).(c_k - p_j) + I_k,
c_k the link's centre (one pass over the frames; 3x faster than M's columns by inverse dynamics, which a test
holds it to).

Parameters are packed per link as :data:`CHAIN_LINK`, an (n, CHAIN_LINK.size) array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import ConfigError, check_finite, check_nonnegative
from cogait.layout import Layout

#: one link of a chain: its parent's index (-1 for the root), where its joint sits on the parent (the parent's
#: frame), its mass, its centre of mass in its own frame and its inertia about that centre (sagittal axis)
CHAIN_LINK = Layout("chain_link", [("parent", "1"), ("joint_along", "m"), ("joint_forward", "m"), ("mass", "kg"),
                                   ("com_along", "m"), ("com_forward", "m"), ("inertia", "kg m^2")])
_L = CHAIN_LINK.ix


@dataclass(frozen=True)
class ChainLink:
    """A link for :func:`pack_chain`: ``parent`` (-1 for the root), the joint's place on the parent (along, forward)
    [m] (ignored for the root), mass [kg], centre of mass (along, forward) [m], inertia about it [kg m^2]."""

    parent: int
    joint_along_m: float
    joint_forward_m: float
    mass_kg: float
    com_along_m: float
    com_forward_m: float
    inertia_com_kgm2: float

    def __post_init__(self):
        for name in ("joint_along_m", "joint_forward_m", "com_along_m", "com_forward_m"):
            check_finite(name, getattr(self, name), "m")
        check_nonnegative("mass_kg", self.mass_kg, "kg")
        check_nonnegative("inertia_com_kgm2", self.inertia_com_kgm2, "kg m^2")


def pack_chain(links: list[ChainLink] | tuple[ChainLink, ...]) -> np.ndarray:
    """The (n, CHAIN_LINK.size) array of ``links``: exactly one root, the first, and every parent before its
    child."""
    if not links:
        raise ConfigError("links", links, "at least one link")
    out = np.empty((len(links), CHAIN_LINK.size))
    for i, link in enumerate(links):
        if (i == 0) != (link.parent == -1) or not -1 <= link.parent < i:
            raise ConfigError(f"links[{i}].parent", link.parent,
                              "-1 for the first link only, else the index of an earlier link")
        out[i] = CHAIN_LINK.pack(parent=float(link.parent), joint_along=link.joint_along_m,
                                 joint_forward=link.joint_forward_m, mass=link.mass_kg, com_along=link.com_along_m,
                                 com_forward=link.com_forward_m, inertia=link.inertia_com_kgm2)
    return out


# ---- kernels ---------------------------------------------------------------------------------------------------

@numba.njit(cache=True, nogil=True, inline="always")
def in_world(phi, along, forward):
    """The link-frame offset (along, forward) at absolute angle ``phi`` in the world: along u(phi) + forward n(phi)."""
    return _offset(math.sin(phi), math.cos(phi), along, forward)


@numba.njit(cache=True, nogil=True, inline="always")
def _offset(s, c, along, forward):
    """:func:`in_world` from the angle's sine ``s`` and cosine ``c``."""
    return along * s + forward * c, -along * c + forward * s


@numba.njit(cache=True, nogil=True)
def link_frames(q, links, root):
    """(phi (n), joint positions (n, 2)) of the chain at ``q`` with its root joint at ``root`` (x, z) [m]."""
    n = links.shape[0]
    phi = np.empty(n)
    joints = np.empty((n, 2))
    for i in range(n):
        p = int(links[i, _L.parent])
        if p < 0:
            phi[i] = q[i]
            joints[i, 0], joints[i, 1] = root[0], root[1]
        else:
            phi[i] = phi[p] + q[i]
            dx, dz = in_world(phi[p], links[i, _L.joint_along], links[i, _L.joint_forward])
            joints[i, 0], joints[i, 1] = joints[p, 0] + dx, joints[p, 1] + dz
    return phi, joints


@numba.njit(cache=True, nogil=True)
def link_centres(q, links, root):
    """(joint positions (n, 2), centres of mass (n, 2)) [m] of the chain at ``q``, its root joint at ``root``."""
    phi, joints = link_frames(q, links, root)
    centres = np.empty_like(joints)
    for k in range(links.shape[0]):
        dx, dz = in_world(phi[k], links[k, _L.com_along], links[k, _L.com_forward])
        centres[k, 0], centres[k, 1] = joints[k, 0] + dx, joints[k, 1] + dz
    return joints, centres


#: the columns of one pass's scratch over the links: each link's absolute angle, its joint's position, its centre's
#: offset from the joint and its centre's position, its absolute rate and acceleration, its joint's linear
#: acceleration, the force its subtree needs, its joint's and centre's velocities (for C), the sine and cosine of
#: its angle, and zeros (no joint acceleration, for the bias alone). One (n, columns) array per call: numba
#: allocates every array apart, and the dozen small ones a pass would otherwise take cost four times the pass's
#: arithmetic.
(_PHI, _JX, _JZ, _RX, _RZ, _CX, _CZ, _W, _AL, _AX, _AZ, _FX, _FZ, _VJX, _VJZ, _VCX, _VCZ, _SIN, _COS, _ZERO,
 _COLUMNS) = range(21)


@numba.njit(cache=True, nogil=True)
def _frames_into(q, links, root_x, root_z, work):
    """Each link's absolute angle, its joint's position and its centre's (offset and position) into ``work``."""
    for i in range(links.shape[0]):
        p = int(links[i, _L.parent])
        if p < 0:
            phi = q[i]
            work[i, _JX], work[i, _JZ] = root_x, root_z
        else:
            phi = work[p, _PHI] + q[i]
            dx, dz = _offset(work[p, _SIN], work[p, _COS], links[i, _L.joint_along], links[i, _L.joint_forward])
            work[i, _JX], work[i, _JZ] = work[p, _JX] + dx, work[p, _JZ] + dz
        work[i, _PHI] = phi
        # each link's sine and cosine once, for its centre and its children's joints: the trigonometry was most of a
        # pass's cost
        work[i, _SIN], work[i, _COS] = math.sin(phi), math.cos(phi)
        rx, rz = _offset(work[i, _SIN], work[i, _COS], links[i, _L.com_along], links[i, _L.com_forward])
        work[i, _RX], work[i, _RZ] = rx, rz
        work[i, _CX], work[i, _CZ] = work[i, _JX] + rx, work[i, _JZ] + rz


@numba.njit(cache=True, nogil=True)
def _newton_euler_into(qd, qdd, links, gravity, work, tau):
    """The planar recursive Newton-Euler algorithm on :func:`_frames_into`'s frames: tau (n,) into ``tau``; returns
    the force (x, z) the root gives the chain (module docstring)."""
    n = links.shape[0]
    for i in range(n):
        p = int(links[i, _L.parent])
        if p < 0:
            work[i, _W], work[i, _AL] = qd[i], qdd[i]
            work[i, _AX], work[i, _AZ] = 0.0, gravity  # gravity as the root's upward acceleration
        else:
            w, al = work[p, _W], work[p, _AL]
            work[i, _W], work[i, _AL] = w + qd[i], al + qdd[i]
            rx, rz = work[i, _JX] - work[p, _JX], work[i, _JZ] - work[p, _JZ]
            work[i, _AX] = work[p, _AX] - al * rz - w * w * rx
            work[i, _AZ] = work[p, _AZ] + al * rx - w * w * rz
        rx, rz = work[i, _RX], work[i, _RZ]
        w, al = work[i, _W], work[i, _AL]
        m = links[i, _L.mass]
        work[i, _FX] = m * (work[i, _AX] - al * rz - w * w * rx)
        work[i, _FZ] = m * (work[i, _AZ] + al * rx - w * w * rz)
        tau[i] = links[i, _L.inertia] * al + rx * work[i, _FZ] - rz * work[i, _FX]
    for i in range(n - 1, 0, -1):  # children after parents: accumulate each subtree into its parent
        p = int(links[i, _L.parent])
        rx, rz = work[i, _JX] - work[p, _JX], work[i, _JZ] - work[p, _JZ]
        tau[p] += tau[i] + rx * work[i, _FZ] - rz * work[i, _FX]
        work[p, _FX] += work[i, _FX]
        work[p, _FZ] += work[i, _FZ]
    return work[0, _FX], work[0, _FZ]


@numba.njit(cache=True, nogil=True)
def _mass_into(links, work, out):
    """M (the module docstring's sum) into ``out`` from :func:`_frames_into`'s frames."""
    out[:, :] = 0.0
    for k in range(links.shape[0]):
        mass, inertia = links[k, _L.mass], links[k, _L.inertia]
        cx, cz = work[k, _CX], work[k, _CZ]
        i = k
        while i >= 0:  # every pair (i, j) of joints on k's path to the root, j at or above i
            ax, az = cx - work[i, _JX], cz - work[i, _JZ]
            j = i
            while j >= 0:
                term = mass * (ax * (cx - work[j, _JX]) + az * (cz - work[j, _JZ])) + inertia
                out[i, j] += term
                if j != i:
                    out[j, i] += term
                j = int(links[j, _L.parent])
            i = int(links[i, _L.parent])


@numba.njit(cache=True, nogil=True)
def root_reaction(q, qd, qdd, links, root, gravity):
    """(tau (n,) [N m], the force (2,) [N] the root must give the chain) of the planar recursive Newton-Euler
    algorithm (see the module docstring): tau = M(q) q_ddot + C(q, q_dot) q_dot + G(q), and the force is the
    backward pass's last sum, sum_k m_k (c_ddot_k + g) (a root on the ground: the ground's whole force);
    ``gravity`` [m/s^2] pulls along -z."""
    n = links.shape[0]
    work = np.empty((n, _COLUMNS))
    _frames_into(q, links, root[0], root[1], work)
    tau = np.empty(n)
    fx, fz = _newton_euler_into(qd, qdd, links, gravity, work, tau)
    return tau, np.array([fx, fz])


@numba.njit(cache=True, nogil=True)
def inverse_dynamics(q, qd, qdd, links, root, gravity):
    """tau = M(q) q_ddot + C(q, q_dot) q_dot + G(q) [N m] (n) (:func:`root_reaction`)."""
    return root_reaction(q, qd, qdd, links, root, gravity)[0]


@numba.njit(cache=True, nogil=True)
def inverse_dynamics_along(q, qd, qdd, links, root, gravity):
    """tau (k, n) [N m] of :func:`inverse_dynamics` at each of k samples (rows of q, q_dot, q_ddot (k, n)): a
    trajectory's torques in one compiled loop."""
    k, n = q.shape[0], links.shape[0]
    out = np.empty((k, n))
    work = np.empty((n, _COLUMNS))
    for i in range(k):
        _frames_into(q[i], links, root[0], root[1], work)
        _newton_euler_into(qd[i], qdd[i], links, gravity, work, out[i])
    return out


@numba.njit(cache=True, nogil=True)
def mass_matrix(q, links):
    """M(q) [kg m^2] (n, n): symmetric positive definite for links with mass (the module docstring's sum)."""
    n = links.shape[0]
    work = np.empty((n, _COLUMNS))
    _frames_into(q, links, 0.0, 0.0, work)
    out = np.empty((n, n))
    _mass_into(links, work, out)
    return out


@numba.njit(cache=True, nogil=True)
def bias_forces(q, qd, links, gravity):
    """C(q, q_dot) q_dot + G(q) [N m] (n)."""
    return inverse_dynamics(q, qd, np.zeros(links.shape[0]), links, np.zeros(2), gravity)


@numba.njit(cache=True, nogil=True)
def mass_and_bias(q, qd, links, gravity):
    """(M(q) (n, n), C(q, q_dot) q_dot + G(q) (n,)) in one pass over the frames: a step of the forward dynamics
    needs both."""
    n = links.shape[0]
    work = np.empty((n, _COLUMNS))
    _frames_into(q, links, 0.0, 0.0, work)
    m = np.empty((n, n))
    _mass_into(links, work, m)
    bias = np.empty(n)
    _newton_euler_into(qd, np.zeros(n), links, gravity, work, bias)
    return m, bias


#: the columns of the scratch :func:`mass_and_bias_into` takes: (n, SCRATCH_COLUMNS)
SCRATCH_COLUMNS = _COLUMNS


@numba.njit(cache=True, nogil=True)
def mass_and_bias_into(q, qd, links, gravity, work, m, bias):
    """:func:`mass_and_bias` into ``m`` (n, n) and ``bias`` (n,), for a kernel that calls it several times a period
    (numba allocates each small array apart, which cost as much as the pass). ``work`` (n, :data:`SCRATCH_COLUMNS`)
    is left holding the frames (the root joint at the origin) and the links' absolute rates, which
    :func:`point_motion_in` reads."""
    _frames_into(q, links, 0.0, 0.0, work)
    _mass_into(links, work, m)
    work[:, _ZERO] = 0.0
    _newton_euler_into(qd, work[:, _ZERO], links, gravity, work, bias)


@numba.njit(cache=True, nogil=True)
def point_motion_in(work, links, root, link, along, forward, jac):
    """:func:`point_motion` from :func:`mass_and_bias_into`'s ``work`` at the same (q, q_dot): the Jacobian into
    ``jac`` (2, n); (x, z, J_dot q_dot's x and z)."""
    dx, dz = _offset(work[link, _SIN], work[link, _COS], along, forward)
    x, z = work[link, _JX] + dx, work[link, _JZ] + dz
    jac[:, :] = 0.0
    bx = bz = 0.0
    ex, ez = x, z  # the arm's far end: the point, then each joint below the one turning
    j = link
    while j >= 0:
        jx, jz = work[j, _JX], work[j, _JZ]
        jac[0, j] = -(z - jz)
        jac[1, j] = x - jx
        w = work[j, _W]
        bx -= w * w * (ex - jx)
        bz -= w * w * (ez - jz)
        ex, ez = jx, jz
        j = int(links[j, _L.parent])
    return root[0] + x, root[1] + z, bx, bz


@numba.njit(cache=True, nogil=True)
def christoffel(q, links):
    """The Christoffel symbols of the first kind c[i, j, k] [kg m^2] (n, n, n), symmetric in (j, k), with
    C(q, q_dot) q_dot = sum_jk c[i, j, k] q_dot_j q_dot_k: c_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2, M's
    derivatives exact from mass_matrix's sum (joint l turns c_k about p_l where link k is below it, and p_i where
    joint i is; 3x faster than polarising the bias forces, n + n (n - 1) / 2 passes, which a test holds it to)."""
    n = links.shape[0]
    joints, centres = link_centres(q, links, np.zeros(2))
    cx, cz = centres[:, 0], centres[:, 1]
    below = np.zeros((n, n))  # below[l, k]: link k is at or below joint l
    for k in range(n):
        j = k
        while j >= 0:
            below[j, k] = 1.0
            j = int(links[j, _L.parent])
    dm = np.zeros((n, n, n))  # dm[i, j, l] = dM_ij / dq_l
    for k in range(n):
        m = links[k, _L.mass]
        for i in range(n):
            if below[i, k] == 0.0:
                continue
            ax, az = cx[k] - joints[i, 0], cz[k] - joints[i, 1]
            for j in range(n):
                if below[j, k] == 0.0:
                    continue
                bx, bz = cx[k] - joints[j, 0], cz[k] - joints[j, 1]
                for l in range(n):
                    if below[l, k] == 0.0:
                        continue
                    # d(c_k - p_i)/dq_l = z x (c_k - p_l), or z x (c_k - p_i) where joint l is above joint i too
                    above_i = below[l, i] > 0.0 and l != i
                    above_j = below[l, j] > 0.0 and l != j
                    ox, oz = (ax, az) if above_i else (cx[k] - joints[l, 0], cz[k] - joints[l, 1])
                    px, pz = (bx, bz) if above_j else (cx[k] - joints[l, 0], cz[k] - joints[l, 1])
                    dm[i, j, l] += m * (-oz * bx + ox * bz - ax * pz + az * px)  # z x (x, z) = (-z, x)
    out = np.empty((n, n, n))
    for i in range(n):
        for j in range(n):
            for k in range(n):
                out[i, j, k] = 0.5 * (dm[i, j, k] + dm[i, k, j] - dm[j, k, i])
    return out


@numba.njit(cache=True, nogil=True)
def coriolis_matrix(q, qd, links):
    """The Coriolis matrix C(q, q_dot) [kg m^2/s] (n, n) of Christoffel form: C q_dot is the bias without gravity,
    and M_dot - 2C is skew (the passivity that eq. (14)'s -M^-1 C relies on).

    christoffel's symbols contracted with q_dot, in one pass like mass_matrix's: C = (M_dot + D - D^T) / 2 with
    D_ij = d(M q_dot)_i / dq_j at fixed q_dot. (M q_dot)_i = sum over links k below joint i of
    m_k (z x (c_k - p_i)).v_k + I_k w_k, and turning joint j (on k's path) moves v_k by z x (v_k - v_j) and
    c_k - p_i by z x (c_k - p_i) or z x (c_k - p_j), whichever of joints i and j is lower; so D_ij is the sum over
    the links k below both of m_k (-(c_k - p_lower).v_k + (c_k - p_i).(v_k - v_j)), v the velocities of the
    centres and the joints (a test holds it to christoffel's contraction)."""
    n = links.shape[0]
    work = np.empty((n, _COLUMNS))
    _frames_into(q, links, 0.0, 0.0, work)
    for i in range(n):  # the links' absolute rates, the joints' and the centres' velocities
        p = int(links[i, _L.parent])
        if p < 0:
            work[i, _W] = qd[i]
            work[i, _VJX] = work[i, _VJZ] = 0.0
        else:
            w = work[p, _W]
            work[i, _W] = w + qd[i]
            work[i, _VJX] = work[p, _VJX] - w * (work[i, _JZ] - work[p, _JZ])
            work[i, _VJZ] = work[p, _VJZ] + w * (work[i, _JX] - work[p, _JX])
        work[i, _VCX] = work[i, _VJX] - work[i, _W] * (work[i, _CZ] - work[i, _JZ])
        work[i, _VCZ] = work[i, _VJZ] + work[i, _W] * (work[i, _CX] - work[i, _JX])
    m_dot = np.zeros((n, n))
    d = np.zeros((n, n))
    for k in range(n):
        mass = links[k, _L.mass]
        cx, cz, vcx, vcz = work[k, _CX], work[k, _CZ], work[k, _VCX], work[k, _VCZ]
        i = k
        while i >= 0:  # every pair (i, j) of joints on k's path to the root, j at or above i (i the lower)
            ax, az = cx - work[i, _JX], cz - work[i, _JZ]
            ux, uz = vcx - work[i, _VJX], vcz - work[i, _VJZ]
            a_vk = ax * vcx + az * vcz
            j = i
            while j >= 0:
                bx, bz = cx - work[j, _JX], cz - work[j, _JZ]
                vjx, vjz = work[j, _VJX], work[j, _VJZ]
                term = mass * (ux * bx + uz * bz + ax * (vcx - vjx) + az * (vcz - vjz))
                m_dot[i, j] += term
                d[i, j] -= mass * (ax * vjx + az * vjz)
                if j != i:
                    m_dot[j, i] += term
                    d[j, i] += mass * (bx * ux + bz * uz - a_vk)
                j = int(links[j, _L.parent])
            i = int(links[i, _L.parent])
    for i in range(n):  # C = (M_dot + D - D^T) / 2, into M_dot's array
        for j in range(n):
            m_dot[i, j] = 0.5 * (m_dot[i, j] + d[i, j] - d[j, i])
    return m_dot


@numba.njit(cache=True, nogil=True)
def gravity_vector(q, links, gravity):
    """G(q) [N m] (n)."""
    n = links.shape[0]
    return inverse_dynamics(q, np.zeros(n), np.zeros(n), links, np.zeros(2), gravity)


@numba.njit(cache=True, nogil=True)
def forward_dynamics(q, qd, tau, links, gravity):
    """q_ddot [rad/s^2] (n) under the joint torques ``tau`` [N m]: M^-1 (tau - C q_dot - G)."""
    m, bias = mass_and_bias(q, qd, links, gravity)
    return np.linalg.solve(m, tau - bias)


@numba.njit(cache=True, nogil=True)
def point_position(q, links, root, link, along, forward):
    """The world position (x, z) [m] of the point (along, forward) of ``link``."""
    phi, joints = link_frames(q, links, root)
    return point_in_frames(phi, joints, link, along, forward)


@numba.njit(cache=True, nogil=True)
def point_in_frames(phi, joints, link, along, forward):
    """:func:`point_position` from :func:`link_frames`' frames: several points, one pass."""
    dx, dz = in_world(phi[link], along, forward)
    return joints[link, 0] + dx, joints[link, 1] + dz


@numba.njit(cache=True, nogil=True)
def point_jacobian(q, links, root, link, along, forward):
    """d(x, z)/dq (2, n) of the point (along, forward) of ``link``: joint j on the path from the root turns it about
    joint j's position; the others do not move it."""
    n = links.shape[0]
    phi, joints = link_frames(q, links, root)
    dx, dz = in_world(phi[link], along, forward)
    x, z = joints[link, 0] + dx, joints[link, 1] + dz
    jac = np.zeros((2, n))
    j = link
    while j >= 0:
        jac[0, j] = -(z - joints[j, 1])
        jac[1, j] = x - joints[j, 0]
        j = int(links[j, _L.parent])
    return jac


@numba.njit(cache=True, nogil=True)
def point_motion(q, qd, links, root, link, along, forward):
    """(position (2,) [m], Jacobian (2, n), J_dot q_dot (2,) [m/s^2]) of the point (along, forward) of ``link``, in
    one pass: J_dot q_dot is the point's acceleration at q_ddot = 0, each link on its path turning at its absolute
    rate w about its joint, -w^2 times the arm from its joint to the next joint (or to the point)
    (:func:`point_motion_in` on this pass's frames and rates)."""
    n = links.shape[0]
    work = np.empty((n, _COLUMNS))
    _frames_into(q, links, 0.0, 0.0, work)
    for i in range(n):  # the links' absolute rates
        p = int(links[i, _L.parent])
        work[i, _W] = qd[i] if p < 0 else work[p, _W] + qd[i]
    jac = np.empty((2, n))
    x, z, bx, bz = point_motion_in(work, links, root, link, along, forward, jac)
    return np.array([x, z]), jac, np.array([bx, bz])


@numba.njit(cache=True, nogil=True)
def center_of_mass(q, links, root):
    """(x, z) [m] of the whole chain's centre of mass and its Jacobian (2, n): joint j moves every centre below it
    about its position."""
    n = links.shape[0]
    joints, centres = link_centres(q, links, root)
    total, x, z = 0.0, 0.0, 0.0
    jac = np.zeros((2, n))
    for k in range(n):
        m = links[k, _L.mass]
        px, pz = centres[k, 0], centres[k, 1]
        x += m * px
        z += m * pz
        total += m
        j = k
        while j >= 0:
            jac[0, j] -= m * (pz - joints[j, 1])
            jac[1, j] += m * (px - joints[j, 0])
            j = int(links[j, _L.parent])
    return x / total, z / total, jac / total


@numba.njit(cache=True, nogil=True)
def total_energy(q, qd, links, root, gravity):
    """Kinetic plus potential energy [J] (zero potential at z = 0)."""
    _, centres = link_centres(q, links, root)
    return 0.5 * qd @ (mass_matrix(q, links) @ qd) + gravity * np.sum(links[:, _L.mass] * centres[:, 1])
