"""A ball-screw linear drive acting on a joint through a linkage, and the friction terms of
Jezernik 2004, eq. (1):

    tau_BS = K_T(q) tau_DC(i_DC) - tau_FRICT,BS+DC                           (1b)

The motor turns a ball screw of lead p: a motor torque tau makes an axial force 2 pi tau / p. The
screw spans a triangle between a frame mount at distance a from the joint and a segment mount at
distance b; the angle between the two mount directions is psi = psi0 + q. Its length is
L = sqrt(a^2 + b^2 - 2ab cos psi) and its moment arm about the joint r = dL/dpsi = ab sin(psi) / L, so

    K_T(q) = (2 pi / p) * a b sin(psi) / L            [N m of joint torque per N m of motor torque]

the dimensionless "torque transmission gain with a nonlinear geometrical dependency" of section II-B.
By power balance the motor turns at omega_m = K_T(q) q_dot. Motor and screw friction (Coulomb, smoothed
over a small speed band by an odd cubic, plus viscous) act at the motor and reach the joint multiplied by K_T; joint
friction acts at the joint. Both oppose motion.

The rotor (and screw) inertia J_m sits on the motor side of the force sensor. Its kinetic energy
J_m (K_T q_dot)^2 / 2 makes the joint see an extra inertia J_m K_T^2 and a velocity torque
J_m K_T K_T' q_dot^2 (Lagrange), and the sensor measures the drive torque net of them:

    tau_BS = K_T (k_m i - tau_friction) - J_m K_T^2 q_ddot - J_m K_T K_T' q_dot^2
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import check_nonnegative, check_positive, check_range
from cogait.layout import Layout

#: a packed drive: the parameters, then constants derived from them once so the 1-kHz loop never divides by a
#: parameter
DRIVE = Layout("drive", [
    ("lead", "m"), ("frame_mount", "m"), ("segment_mount", "m"), ("angle_offset", "rad"),
    ("torque_constant", "N m/A"), ("current_limit", "A"), ("coulomb_friction", "N m"),
    ("viscous_friction", "N m s/rad"), ("friction_smoothing", "rad/s"),
    ("cos_angle_offset", ""), ("sin_angle_offset", ""), ("rotor_inertia", "kg m^2"),
    ("gain_scale", "m"),             # 2 pi a b / lead
    ("mount_product", "m^2"),        # a b
    ("mount_square_sum", "m^2"),     # a^2 + b^2
    ("inverse_smoothing", "s/rad"),  # 1 / friction_smoothing
    ("inverse_torque_constant", "A/(N m)"),
    ("force_arm", "m"),              # lead / 2 pi: the force sensor's axial force times K_T this is a torque
])
(LEAD, FRAME_MOUNT, SEGMENT_MOUNT, PSI0, KM, I_MAX, TAU_C, VISC, OMEGA_S, COS_PSI0, SIN_PSI0, ROTOR, GAIN_SCALE,
 AB, A2_B2, INV_OMEGA_S, INV_KM, FORCE_ARM) = DRIVE.ix
N_DRIVE_PARAMS = DRIVE.size

#: a packed joint friction
JOINT_FRICTION = Layout("joint_friction", [("coulomb", "N m"), ("viscous", "N m s/rad"), ("smoothing", "rad/s"),
                                           ("inverse_smoothing", "s/rad")])
JC, JV, JS, INV_JS = JOINT_FRICTION.ix
N_JOINT_FRICTION_PARAMS = JOINT_FRICTION.size


@dataclass(frozen=True)
class BallScrewLinkage:
    """Ball-screw lead [m] and the linkage triangle: frame mount a [m], segment mount b [m], psi0 [rad]."""

    screw_lead_m: float
    frame_mount_m: float
    segment_mount_m: float
    angle_offset_rad: float

    def __post_init__(self):
        check_positive("screw_lead_m", self.screw_lead_m, "m")
        check_positive("frame_mount_m", self.frame_mount_m, "m")
        check_positive("segment_mount_m", self.segment_mount_m, "m")
        check_range("angle_offset_rad", self.angle_offset_rad, 0.0, math.pi, "rad", low_open=True)

    def transmission_gain(self, q_rad):
        """K_T(q), dimensionless, for a joint angle or an array of them [rad]."""
        a, b = self.frame_mount_m, self.segment_mount_m
        psi = self.angle_offset_rad + np.asarray(q_rad, dtype=np.float64)
        length = np.sqrt(a * a + b * b - 2.0 * a * b * np.cos(psi))
        return 2.0 * np.pi / self.screw_lead_m * a * b * np.sin(psi) / length

    def screw_length_m(self, q_rad):
        """Length L of the screw between its mounts [m]."""
        a, b = self.frame_mount_m, self.segment_mount_m
        psi = self.angle_offset_rad + np.asarray(q_rad, dtype=np.float64)
        return np.sqrt(a * a + b * b - 2.0 * a * b * np.cos(psi))


@dataclass(frozen=True)
class DcMotor:
    """A current-controlled DC motor with its ball-screw friction, all on the motor side.

    torque constant k_m [N m / A], current limit [A], Coulomb friction [N m], viscous friction
    [N m s / rad], the motor speed [rad/s] over which Coulomb friction is smoothed, and the rotor +
    screw inertia [kg m^2] (1.4e-5, a 150-W class motor: about 1.3 kg m^2 at the hip through K_T).
    """

    torque_constant_nm_per_a: float = 0.06
    current_limit_a: float = 10.0
    coulomb_friction_nm: float = 0.004
    viscous_friction_nm_s_per_rad: float = 1.5e-6
    friction_smoothing_rad_s: float = 5.0
    rotor_inertia_kgm2: float = 1.4e-5

    def __post_init__(self):
        check_positive("torque_constant_nm_per_a", self.torque_constant_nm_per_a, "N m/A")
        check_positive("current_limit_a", self.current_limit_a, "A")
        check_nonnegative("coulomb_friction_nm", self.coulomb_friction_nm, "N m")
        check_nonnegative("viscous_friction_nm_s_per_rad", self.viscous_friction_nm_s_per_rad, "N m s/rad")
        check_positive("friction_smoothing_rad_s", self.friction_smoothing_rad_s, "rad/s")
        check_nonnegative("rotor_inertia_kgm2", self.rotor_inertia_kgm2, "kg m^2")


@dataclass(frozen=True)
class LinearDrive:
    """Motor + ball screw + linkage driving one joint."""

    linkage: BallScrewLinkage
    motor: DcMotor = DcMotor()

    def pack(self) -> np.ndarray:
        """The :data:`DRIVE` array: the parameters and the constants derived from them."""
        lk, m = self.linkage, self.motor
        a, b, lead = lk.frame_mount_m, lk.segment_mount_m, lk.screw_lead_m
        return DRIVE.pack(
            lead=lead, frame_mount=a, segment_mount=b, angle_offset=lk.angle_offset_rad,
            torque_constant=m.torque_constant_nm_per_a, current_limit=m.current_limit_a,
            coulomb_friction=m.coulomb_friction_nm, viscous_friction=m.viscous_friction_nm_s_per_rad,
            friction_smoothing=m.friction_smoothing_rad_s, cos_angle_offset=math.cos(lk.angle_offset_rad),
            sin_angle_offset=math.sin(lk.angle_offset_rad), rotor_inertia=m.rotor_inertia_kgm2,
            gain_scale=2.0 * math.pi * a * b / lead, mount_product=a * b, mount_square_sum=a * a + b * b,
            inverse_smoothing=1.0 / m.friction_smoothing_rad_s,
            inverse_torque_constant=1.0 / m.torque_constant_nm_per_a,
            force_arm=lead / (2.0 * math.pi))


@dataclass(frozen=True)
class JointFriction:
    """tau_FRICT,JOINTS of eq. (1a): Coulomb [N m] (smoothed over [rad/s]) plus viscous [N m s/rad]."""

    coulomb_nm: float = 0.5
    viscous_nm_s_per_rad: float = 0.3
    smoothing_rad_s: float = 0.02

    def __post_init__(self):
        check_nonnegative("coulomb_nm", self.coulomb_nm, "N m")
        check_nonnegative("viscous_nm_s_per_rad", self.viscous_nm_s_per_rad, "N m s/rad")
        check_positive("smoothing_rad_s", self.smoothing_rad_s, "rad/s")

    def pack(self) -> np.ndarray:
        """The :data:`JOINT_FRICTION` array."""
        return JOINT_FRICTION.pack(coulomb=self.coulomb_nm, viscous=self.viscous_nm_s_per_rad,
                                   smoothing=self.smoothing_rad_s, inverse_smoothing=1.0 / self.smoothing_rad_s)


@numba.njit(cache=True, nogil=True, inline="always")
def smooth_sign(x, inv_width):
    """sign(x) smoothed over |x| < width for Coulomb friction: y (3 - y^2) / 2 with y = x / width clipped
    to [-1, 1] (``inv_width`` = 1 / width).

    Odd, monotonic, continuously differentiable, exactly sign(x) beyond one width, slope 1.5 / width at
    zero, and no square root or division."""
    y = min(max(x * inv_width, -1.0), 1.0)
    return 0.5 * y * (3.0 - y * y)


@numba.njit(cache=True, nogil=True, inline="always")
def transmission_gain_and_slope(q, p):
    """(K_T(q), dK_T/dq [1/rad]) of a packed :class:`LinearDrive` at joint angle q [rad].

    With psi = psi0 + q, L^2 = a^2 + b^2 - 2 a b cos psi and c = 2 pi a b / lead: K_T = c sin(psi) / L and
    dK_T/dq = (c / L) (cos psi - a b sin^2(psi) / L^2)."""
    psi = p[PSI0] + q
    cos_psi, sin_psi = math.cos(psi), math.sin(psi)
    length = math.sqrt(p[A2_B2] - 2.0 * p[AB] * cos_psi)  # [m]
    k_t = p[GAIN_SCALE] * sin_psi / length
    slope = p[GAIN_SCALE] / length * (cos_psi - p[AB] * sin_psi * sin_psi / (length * length))
    return k_t, slope


@numba.njit(cache=True, nogil=True, inline="always")
def transmission_gain(q, p):
    """K_T(q) of a packed :class:`LinearDrive` (dimensionless)."""
    return transmission_gain_and_slope(q, p)[0]


@numba.njit(cache=True, nogil=True, inline="always")
def drive_torque(current_a, k_t, qd, p):
    """The drive's torque on the joint from motor torque and friction, eq. (1b) [N m], for a commanded current
    [A] and the transmission gain ``k_t`` at the joint's angle, before the rotor's inertial terms.

    The current saturates at the motor's limit; motor + screw friction (viscous, and Coulomb smoothed over
    the motor speed omega_m = K_T q_dot) is reflected by K_T."""
    i = min(max(current_a, -p[I_MAX]), p[I_MAX])
    omega_m = k_t * qd  # [rad/s]
    friction = p[VISC] * omega_m + p[TAU_C] * smooth_sign(omega_m, p[INV_OMEGA_S])  # at the motor [N m]
    return k_t * (p[KM] * i - friction)


@numba.njit(cache=True, nogil=True, inline="always")
def joint_friction_torque(qd, p):
    """tau_FRICT,JOINTS [N m] for a packed :class:`JointFriction`."""
    return p[JC] * smooth_sign(qd, p[INV_JS]) + p[JV] * qd
