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

# packed drive: the parameters, then constants derived from them once so the 1-kHz loop never divides
# by a parameter: 2 pi a b / lead, a b, a^2 + b^2, 1 / omega_s, 1 / k_m, lead / 2 pi
(LEAD, FRAME_MOUNT, SEGMENT_MOUNT, PSI0, KM, I_MAX, TAU_C, VISC, OMEGA_S, COS_PSI0, SIN_PSI0, ROTOR, GAIN_SCALE,
 AB, A2_B2, INV_OMEGA_S, INV_KM, FORCE_ARM) = range(18)
N_DRIVE_PARAMS = 18
JC, JV, JS, INV_JS = range(4)
N_JOINT_FRICTION_PARAMS = 4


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
        """[lead, a, b, psi0, k_m, i_max, tau_c, viscous, omega_s, cos psi0, sin psi0, J_m] and the derived
        [2 pi a b / lead, a b, a^2 + b^2, 1 / omega_s, 1 / k_m, lead / 2 pi]."""
        lk, m = self.linkage, self.motor
        a, b, lead = lk.frame_mount_m, lk.segment_mount_m, lk.screw_lead_m
        return np.array([lead, a, b, lk.angle_offset_rad, m.torque_constant_nm_per_a, m.current_limit_a,
                         m.coulomb_friction_nm, m.viscous_friction_nm_s_per_rad, m.friction_smoothing_rad_s,
                         math.cos(lk.angle_offset_rad), math.sin(lk.angle_offset_rad), m.rotor_inertia_kgm2,
                         2.0 * math.pi * a * b / lead, a * b, a * a + b * b, 1.0 / m.friction_smoothing_rad_s,
                         1.0 / m.torque_constant_nm_per_a, lead / (2.0 * math.pi)])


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
        """[coulomb, viscous, smoothing, 1 / smoothing]."""
        return np.array([self.coulomb_nm, self.viscous_nm_s_per_rad, self.smoothing_rad_s, 1.0 / self.smoothing_rad_s])


@numba.njit(cache=True, nogil=True, inline="always")
def smooth_sign(x, inv_width):
    """sign(x) smoothed over |x| < width for Coulomb friction: y (3 - y^2) / 2 with y = x / width clipped
    to [-1, 1] (``inv_width`` = 1 / width).

    Odd, monotonic, continuously differentiable, exactly sign(x) beyond one width, slope 1.5 / width
    at zero. It needs no square root or division, which sit on the plant's serial chain in the
    1-kHz loop."""
    return scaled_smooth_sign(x * inv_width, 1.0)


@numba.njit(cache=True, nogil=True, inline="always")
def scaled_smooth_sign(y, gain):
    """gain * :func:`smooth_sign` of a speed already divided by its width (y = x / width).

    The gain joins the cubic's first factor, (gain y / 2) (3 - y^2), so it costs no step after it."""
    y = min(max(y, -1.0), 1.0)
    return (0.5 * gain * y) * (3.0 - y * y)


@numba.njit(cache=True, nogil=True, inline="always")
def transmission_gain(q, p):
    """K_T(q) of a packed :class:`LinearDrive` (dimensionless)."""
    return transmission_gain_trig(math.cos(q), math.sin(q), p)


@numba.njit(cache=True, nogil=True, inline="always")
def transmission_gain_trig(cos_q, sin_q, p):
    """K_T from the joint angle's cosine and sine (psi = psi0 + q by angle addition)."""
    return transmission_gain_slope_trig(cos_q, sin_q, p)[0]  # inlined: the unused slope compiles away


@numba.njit(cache=True, nogil=True, inline="always")
def transmission_gain_slope_trig(cos_q, sin_q, p):
    """(K_T, dK_T/dq [1/rad]) from the joint angle's cosine and sine (psi = psi0 + q)."""
    cos_psi, sin_psi = linkage_angle_trig(cos_q, sin_q, p)
    return transmission_gain_slope_psi(cos_psi, sin_psi, p)


@numba.njit(cache=True, nogil=True, inline="always")
def linkage_angle_trig(cos_q, sin_q, p):
    """(cos psi, sin psi) of the linkage angle psi = psi0 + q, by angle addition."""
    c0 = p[COS_PSI0]
    s0 = p[SIN_PSI0]
    return c0 * cos_q - s0 * sin_q, s0 * cos_q + c0 * sin_q


@numba.njit(cache=True, nogil=True, inline="always")
def transmission_gain_slope_psi(cos_psi, sin_psi, p):
    """(K_T, dK_T/dq [1/rad]) from the linkage angle's cosine and sine, for a loop that carries those along."""
    length_sq = p[A2_B2] - 2.0 * p[AB] * cos_psi
    # 1 / L as L / L^2: the root and the reciprocal run side by side, not one after the other
    inv_length = math.sqrt(length_sq) * (1.0 / length_sq)
    k_t = p[GAIN_SCALE] * sin_psi * inv_length
    slope = p[GAIN_SCALE] * inv_length * (cos_psi - p[AB] * sin_psi * sin_psi * inv_length * inv_length)
    return k_t, slope


@numba.njit(cache=True, nogil=True, inline="always")
def transmission_terms_psi(cos_psi, sin_psi, p):
    """(K_T, K_T^2, K_T dK_T/dq [1/rad], L^2 [m^2]) from the linkage angle's cosine and sine.

    For a loop whose serial chain runs through the drive: K_T itself needs the root of the screw
    length L^2, but K_T^2 (the rotor's reflected inertia, the viscous friction) and K_T K_T' (the
    rotor's velocity torque) do not, so they need not wait for it."""
    length_sq = p[A2_B2] - 2.0 * p[AB] * cos_psi
    inv_length_sq = 1.0 / length_sq
    gain_sin = p[GAIN_SCALE] * sin_psi
    k_t = (gain_sin * inv_length_sq) * math.sqrt(length_sq)
    k_t_sq = gain_sin * gain_sin * inv_length_sq
    k_t_slope = gain_sin * p[GAIN_SCALE] * (cos_psi - p[AB] * sin_psi * sin_psi * inv_length_sq) * inv_length_sq
    return k_t, k_t_sq, k_t_slope, length_sq


@numba.njit(cache=True, nogil=True, inline="always")
def drive_torque_split_sq(current_a, k_t, k_t_sq, qd, p):
    """:func:`drive_torque_split` with K_T^2 given (:func:`transmission_terms_psi`): the viscous part
    K_T^2 c_v q_dot then needs no product after K_T."""
    i = min(max(current_a, -p[I_MAX]), p[I_MAX])
    smooth = p[KM] * i * k_t - p[VISC] * qd * k_t_sq
    # omega_m / omega_s as K_T (q_dot / omega_s): one product after K_T
    return smooth, scaled_smooth_sign(k_t * (qd * p[INV_OMEGA_S]), k_t * p[TAU_C])


@numba.njit(cache=True, nogil=True, inline="always")
def current_terms_psi(cos_psi, sin_psi, qdd, qd, p):
    """What a controller needs to command a leg-side torque through the drive at linkage angle psi:
    (1 / (K_T k_m) [A / N m], the rotor's own current J_m (K_T q_ddot + dK_T/dq q_dot^2) / k_m [A]).

    With K_T = c sin psi / L and dK_T/dq = (c / L)(cos psi - a b sin^2 psi / L^2) (c = 2 pi a b / lead),
    1 / K_T = L / (c sin psi): both terms need one root, of L^2, and one reciprocal, of L^2 c sin psi,
    side by side, where K_T's own reciprocal would wait for K_T."""
    length_sq = p[A2_B2] - 2.0 * p[AB] * cos_psi
    gain_sin = p[GAIN_SCALE] * sin_psi
    inv_both = 1.0 / (length_sq * gain_sin)
    inv_length_sq = gain_sin * inv_both
    root = math.sqrt(length_sq)
    k_t_sq = gain_sin * gain_sin * inv_length_sq
    # a b sin^2 psi / L^2 = (a b / c^2) K_T^2; the constants' products are loop-invariant
    slope_term = cos_psi - (p[AB] / (p[GAIN_SCALE] * p[GAIN_SCALE])) * k_t_sq
    rotor = ((p[ROTOR] * p[GAIN_SCALE] * p[INV_KM]) * (root * inv_length_sq)) * (sin_psi * qdd + slope_term * (qd * qd))
    return root * (length_sq * inv_both) * p[INV_KM], rotor


@numba.njit(cache=True, nogil=True, inline="always")
def drive_torque(current_a, q, qd, p):
    """Drive torque on the joint from motor torque and friction, eq. (1b) [N m], for a commanded current [A]
    (before the rotor's inertial terms, which the kernel subtracts).

    The current saturates at the motor's limit; motor + screw friction is reflected by K_T.
    """
    return drive_torque_gain(current_a, transmission_gain(q, p), qd, p)


@numba.njit(cache=True, nogil=True, inline="always")
def drive_torque_gain(current_a, k_t, qd, p):
    """:func:`drive_torque` for a K_T already evaluated at the joint angle."""
    smooth, coulomb = drive_torque_split(current_a, k_t, qd, p)
    return smooth - coulomb


@numba.njit(cache=True, nogil=True, inline="always")
def drive_torque_split(current_a, k_t, qd, p):
    """:func:`drive_torque_gain` in two parts, (motor minus viscous friction, Coulomb friction) [N m]; the
    drive torque is their difference.

    In a time-stepping loop the Coulomb part is the last term known (it waits for K_T, then for the
    friction's smoothed sign), so a caller on the loop's serial chain subtracts it after all the rest.
    """
    return drive_torque_split_sq(current_a, k_t, k_t * k_t, qd, p)


@numba.njit(cache=True, nogil=True, inline="always")
def joint_friction_torque(qd, p):
    """tau_FRICT,JOINTS [N m] for a packed :class:`JointFriction`."""
    return p[JC] * smooth_sign(qd, p[INV_JS]) + p[JV] * qd
