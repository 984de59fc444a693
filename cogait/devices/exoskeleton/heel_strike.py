"""The reset map at a step's end: the swing heel lands, the impact is resolved, and the chain is re-rooted at the new
stance heel with the legs' roles swapped.

**Impact** (perfectly plastic, no slip, the drives impulse-free: the classical reset of walking robots). The heel
strikes while the stance foot stays on the ground (the rear foot is flat, or on its toe, as double support
begins), so the root's motion is kept and the driven joints' rates jump by the heel's impulse Lambda (2,):

    M_aa (q_dot_a+ - q_dot_a-) = J_a^T Lambda,    J q_dot+ = 0,

M_aa the driven joints' block of M, J the landing heel's Jacobian (2, 7), J_a its driven columns. The heel stops
dead; with the stance foot flat (its rate nil, as at every strike of the walk) kinetic energy can only be lost (a
test); a root turning at a prescribed rate could feed some in. The pattern lands its heel at rest, so on the
reference the impulse is nil; the walk reports the heel's speed just before.

**Re-rooting.** Every link keeps its absolute angle and rate; the new chain lists them from the new stance foot
(the old swing foot) up its leg, the trunk, and down the old stance leg. A link that hung now climbs (or the
reverse), which turns its frame by pi (joints' module docstring); joint angles are then the differences along the
tree, each put within pi of ``near`` (the next step's reference) so the walk's angles stay continuous with it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogait.devices.exoskeleton.body import Biped, foot_points
from cogait.devices.exoskeleton.joints import PARENTS
from cogait.models.planar_chain import link_frames, mass_matrix, point_jacobian, point_position

#: the new chain's links from the old one's, and the turn [rad] each link's frame takes (hanging <-> climbing)
NEW_FROM_OLD = (6, 5, 4, 3, 2, 1, 0)
FRAME_TURN = np.array([0.0, np.pi, np.pi, 0.0, -np.pi, -np.pi, 0.0])
#: the swing foot's link in the chain
SWING_FOOT = 6


@dataclass(frozen=True)
class Landing:
    """The state after a heel strike, re-rooted: q, q_dot (7,) of the new chain and its root (x, z) [m], with the
    heel's speed [m/s] just before the impact, its height above the ground [m] where it landed (the walk puts it
    on the ground), the kinetic energy the impact took [J], and the impulse (2,) [N s]."""

    q: np.ndarray
    qd: np.ndarray
    root: np.ndarray
    heel_speed_m_s: float
    heel_height_m: float
    energy_lost_j: float
    impulse_ns: np.ndarray


def impact(q: np.ndarray, qd: np.ndarray, links: np.ndarray, root: np.ndarray, biped: Biped
           ) -> tuple[np.ndarray, np.ndarray]:
    """q_dot+ (7,) after the swing heel's plastic impact (module docstring) and the impulse Lambda (2,) [N s]."""
    heel = foot_points(biped)["heel"]
    jac = point_jacobian(q, links, root, SWING_FOOT, heel[0], heel[1])
    m = mass_matrix(q, links)[1:, 1:]
    ja = jac[:, 1:]
    m_inv_jt = np.linalg.solve(m, ja.T)
    impulse = np.linalg.solve(ja @ m_inv_jt, -(jac @ qd))
    out = qd.copy()
    out[1:] += m_inv_jt @ impulse
    return out, impulse


def absolute(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each link's absolute angle and rate along the tree (joints.PARENTS)."""
    phi, omega = q.copy(), qd.copy()
    for i, p in enumerate(PARENTS):
        if p >= 0:
            phi[i] += phi[p]
            omega[i] += omega[p]
    return phi, omega


def reroot(q: np.ndarray, qd: np.ndarray, near: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The same body's q, q_dot (7,) in the chain rooted at the old swing foot (module docstring), each angle
    within pi of ``near``'s."""
    phi, omega = absolute(q, qd)
    new_phi = phi[list(NEW_FROM_OLD)] + FRAME_TURN
    new_omega = omega[list(NEW_FROM_OLD)]
    q_new, qd_new = new_phi.copy(), new_omega.copy()
    for i, p in enumerate(PARENTS):
        if p >= 0:
            q_new[i] = new_phi[i] - new_phi[p]
            qd_new[i] = new_omega[i] - new_omega[p]
    q_new += 2.0 * np.pi * np.round((near - q_new) / (2.0 * np.pi))
    return q_new, qd_new


def land(q: np.ndarray, qd: np.ndarray, links: np.ndarray, root: np.ndarray, biped: Biped, near: np.ndarray
         ) -> Landing:
    """The heel strike of the state (q, q_dot) of the chain rooted at ``root``: the impact, then the chain re-rooted
    at the landed heel, put on the ground (``root``'s height)."""
    heel = foot_points(biped)["heel"]
    x, z = point_position(q, links, root, SWING_FOOT, heel[0], heel[1])
    jac = point_jacobian(q, links, root, SWING_FOOT, heel[0], heel[1])
    after, impulse = impact(q, qd, links, root, biped)
    m = mass_matrix(q, links)
    lost = 0.5 * (qd @ m @ qd - after @ m @ after)
    q_new, qd_new = reroot(q, after, near)
    return Landing(q_new, qd_new, np.array([x, root[1]]), float(np.linalg.norm(jac @ qd)), float(z - root[1]),
                   float(lost), impulse)


def link_positions(q: np.ndarray, links: np.ndarray, root: np.ndarray) -> np.ndarray:
    """Every joint's position (7, 2) [m] (the root's first)."""
    return link_frames(q, links, root)[1]
