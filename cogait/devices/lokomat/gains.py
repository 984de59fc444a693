"""The Lokomat controller's gains: PD position control (eq. 2) and impedance control (eq. 17), per joint.

The control laws themselves are generic (:mod:`cogait.control.joint_pd`, :mod:`cogait.control.joint_impedance`);
these are the Lokomat's values, packed per joint into :data:`cogait.devices.lokomat.channels.CONTROLLER`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cogait.errors import check_nonnegative, check_positive, check_range


@dataclass(frozen=True)
class PositionGains:
    """K_P [A/rad] and K_D [A s/rad] for hip and knee.

    Through K_T k_m (about 18 and 13 N m/A) the defaults are a joint stiffness of about 4500 (hip) and
    2400 N m/rad (knee) with damping ratios of about 0.35 and 0.5 on the leg plus the drives' reflected
    rotor inertia: the stiff position control of a Lokomat-class orthosis.
    """

    hip_kp_a_per_rad: float = 250.0
    hip_kd_a_s_per_rad: float = 5.8
    knee_kp_a_per_rad: float = 180.0
    knee_kd_a_s_per_rad: float = 4.0

    def __post_init__(self):
        for name in ("hip_kp_a_per_rad", "knee_kp_a_per_rad"):
            check_nonnegative(name, getattr(self, name), "A/rad")
        for name in ("hip_kd_a_s_per_rad", "knee_kd_a_s_per_rad"):
            check_nonnegative(name, getattr(self, name), "A s/rad")


@dataclass(frozen=True)
class ImpedanceGains:
    """Outer impedance K [N m/rad], D [N m s/rad] per joint, inner PI force loop gains.

    The force loop acts on the previous sample's measured torque. With the rotor's own acceleration fed
    forward (:func:`cogait.devices.lokomat.actuator.torque_to_current`) the leg-side torque answers the current
    within the sample,
    so the loop's error obeys z^2 + (kp - 1 + ki dt) z - kp = 0: kp must stay below 1. The defaults
    (kp = 0.3, ki = 20/s) put the poles at about 0.985 and -0.30.
    """

    hip_stiffness_nm_per_rad: float = 400.0
    hip_damping_nm_s_per_rad: float = 20.0
    knee_stiffness_nm_per_rad: float = 250.0
    knee_damping_nm_s_per_rad: float = 10.0
    force_kp: float = 0.3
    force_ki_per_s: float = 20.0
    model_feedforward: bool = True

    def __post_init__(self):
        check_positive("hip_stiffness_nm_per_rad", self.hip_stiffness_nm_per_rad, "N m/rad")
        check_positive("knee_stiffness_nm_per_rad", self.knee_stiffness_nm_per_rad, "N m/rad")
        check_nonnegative("hip_damping_nm_s_per_rad", self.hip_damping_nm_s_per_rad, "N m s/rad")
        check_nonnegative("knee_damping_nm_s_per_rad", self.knee_damping_nm_s_per_rad, "N m s/rad")
        check_range("force_kp", self.force_kp, 0.0, 0.9)
        check_nonnegative("force_ki_per_s", self.force_ki_per_s, "1/s")

    def stiffness(self) -> np.ndarray:
        """K per joint (hip, knee) [N m/rad]."""
        return np.array([self.hip_stiffness_nm_per_rad, self.knee_stiffness_nm_per_rad])

    def damping(self) -> np.ndarray:
        """D per joint (hip, knee) [N m s/rad]."""
        return np.array([self.hip_damping_nm_s_per_rad, self.knee_damping_nm_s_per_rad])
