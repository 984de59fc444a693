"""An optional stance-phase treadmill torque tau_TM (Jezernik 2004, eq. 1a).

In stance (leg phase u < stance_fraction) the belt carries part of the body weight that the harness
does not: a half-sine vertical force F_z peaking at (1 - unloading) * m g * peak_share, and a belt
drag F_x = -mu F_z pulling the foot backward. The force acts at the ankle; its joint torque is
J(q)^T F, and tau_TM of eq. (1a) is its negative (the torque the leg exerts on the treadmill).

The load is known to the controller as it would be on the device (the harness sets the unloading):
the impedance controller's feedforward and the reference-following estimators expect J(q_r)^T F along
the reference, through the model's legs. Unexpected, its configuration dependence (the stance leg under
load is an inverted pendulum) reads as patient effort and the impedance law drifts away.

The virtual patient has no extensor tone of its own, so the orthosis carries the whole load: the
default unloading is 80 % (the seed unloaded its SCI patients by 50-90 %); with the impedance
controller's default stiffness a limp leg under 50 % of body weight collapses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import check_range
from cogait.layout import Layout

#: a packed treadmill load (:meth:`PrescribedStanceLoad.pack`)
TREADMILL = Layout("treadmill", [("peak_force", "N"), ("stance_fraction", ""), ("belt_friction", "")])
_PEAK, _STANCE, _FRICTION = TREADMILL.ix


@dataclass(frozen=True)
class PrescribedStanceLoad:
    """Stance-phase ground force on the ankle; off unless ``enabled``."""

    enabled: bool = False
    body_weight_unloading: float = 0.8
    stance_fraction: float = 0.6
    peak_share_of_weight: float = 1.0
    belt_friction: float = 0.1

    def __post_init__(self):
        check_range("body_weight_unloading", self.body_weight_unloading, 0.0, 1.0)
        check_range("stance_fraction", self.stance_fraction, 0.3, 0.8)
        check_range("peak_share_of_weight", self.peak_share_of_weight, 0.0, 1.5)
        check_range("belt_friction", self.belt_friction, 0.0, 1.0)

    def pack(self, body_mass_kg: float, gravity_m_s2: float) -> np.ndarray:
        """The :data:`TREADMILL` array; its peak vertical force is 0 when disabled."""
        peak = (1.0 - self.body_weight_unloading) * body_mass_kg * gravity_m_s2 * self.peak_share_of_weight
        return TREADMILL.pack(peak_force=peak if self.enabled else 0.0, stance_fraction=self.stance_fraction,
                              belt_friction=self.belt_friction)


@numba.njit(cache=True, nogil=True, inline="always")
def ground_force(u, p):
    """(F_x, F_z) on the ankle [N] at leg phase u [cycles]; zero in swing."""
    if p[_PEAK] == 0.0 or u >= p[_STANCE]:
        return 0.0, 0.0
    fz = p[_PEAK] * math.sin(math.pi * u / p[_STANCE])
    return -p[_FRICTION] * fz, fz
