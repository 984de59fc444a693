"""The fused kernel's drive forms (cogait.devices.lokomat._fast.drive) against the linkage's geometry and eq. (1b)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogait.devices.lokomat._fast.drive import (
    current_terms_psi,
    drive_torque_split_sq,
    linkage_angle_trig,
    transmission_terms_psi,
)
from cogait.devices.lokomat.config import HIP_LINKAGE, KNEE_LINKAGE
from cogait.models.drive import DcMotor, LinearDrive

LINKAGES = pytest.mark.parametrize("linkage", [HIP_LINKAGE, KNEE_LINKAGE], ids=["hip", "knee"])


def _gain_and_fd_slope(linkage, q, h=1e-6):
    k = float(linkage.transmission_gain(q))
    return k, (float(linkage.transmission_gain(q + h)) - float(linkage.transmission_gain(q - h))) / (2 * h)


@LINKAGES
def test_transmission_terms_from_the_linkage_angle(linkage):
    """From (cos, sin) of psi0 + q by angle addition: K_T, K_T^2 and K_T dK_T/dq of the numpy geometry (slope by
    finite differences) and the screw's squared length."""
    p = LinearDrive(linkage).pack()
    for q in np.linspace(-0.3, 1.3, 9):
        psi = linkage.angle_offset_rad + q
        cos_psi, sin_psi = linkage_angle_trig(math.cos(q), math.sin(q), p)
        assert (cos_psi, sin_psi) == pytest.approx((math.cos(psi), math.sin(psi)), abs=1e-15)
        k_t, slope = _gain_and_fd_slope(linkage, q)
        got = transmission_terms_psi(cos_psi, sin_psi, p)
        assert got[:2] == pytest.approx((k_t, k_t * k_t), rel=1e-12)
        assert got[2] == pytest.approx(k_t * slope, rel=1e-6, abs=1e-4)
        assert got[3] == pytest.approx(float(linkage.screw_length_m(q)) ** 2, rel=1e-13)


def test_split_drive_torque_is_eq_1b():
    """The two parts are K_T (k_m sat(i)) - b K_T^2 q_dot and K_T tau_c smoothsign(K_T q_dot / omega_s), by hand."""
    motor = DcMotor(coulomb_friction_nm=0.01, viscous_friction_nm_s_per_rad=2e-5, friction_smoothing_rad_s=3.0)
    p = LinearDrive(HIP_LINKAGE, motor).pack()
    kt = float(HIP_LINKAGE.transmission_gain(0.3))
    for current, qd in ((2.0, 0.004), (-1.0, -0.5), (30.0, 1.0)):
        omega = kt * qd
        y = min(max(omega / 3.0, -1.0), 1.0)
        i = min(max(current, -motor.current_limit_a), motor.current_limit_a)
        smooth, coulomb = drive_torque_split_sq(current, kt, kt * kt, qd, p)
        assert smooth == pytest.approx(kt * (0.06 * i - 2e-5 * omega), rel=1e-12)
        assert coulomb == pytest.approx(kt * 0.01 * 0.5 * y * (3.0 - y * y), rel=1e-12)


@LINKAGES
def test_current_terms_are_the_inverse_torque_per_amp_and_the_rotor_current(linkage):
    """1 / (K_T k_m) and J_m (K_T q_ddot + K_T' q_dot^2) / k_m, with K_T from the numpy geometry and K_T' by finite
    differences."""
    motor = DcMotor(rotor_inertia_kgm2=3e-5)
    p = LinearDrive(linkage, motor).pack()
    for q, qdd, qd in ((-0.2, 30.0, 1.5), (0.4, -12.0, -3.0), (1.1, 0.0, 0.5)):
        psi = linkage.angle_offset_rad + q
        k_t, slope = _gain_and_fd_slope(linkage, q)
        amps, rotor = current_terms_psi(math.cos(psi), math.sin(psi), qdd, qd, p)
        assert amps == pytest.approx(1.0 / (k_t * motor.torque_constant_nm_per_a), rel=1e-12)
        expected = 3e-5 * (k_t * qdd + slope * qd * qd) / motor.torque_constant_nm_per_a
        assert rotor == pytest.approx(expected, rel=1e-6, abs=1e-9)
