"""Ball-screw drive, linkage gain K_T(q) and friction (cogait.models.drive)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogait.devices.lokomat.config import HIP_DRIVE_ROM_DEG, HIP_LINKAGE, KNEE_DRIVE_ROM_DEG, KNEE_LINKAGE
from cogait.errors import ConfigError
from cogait.models.drive import (
    DRIVE,
    I_MAX,
    JOINT_FRICTION,
    KM,
    BallScrewLinkage,
    DcMotor,
    JointFriction,
    LinearDrive,
    drive_torque,
    joint_friction_torque,
    smooth_sign,
    transmission_gain,
    transmission_gain_and_slope,
)

DRIVES = {"hip": (HIP_LINKAGE, HIP_DRIVE_ROM_DEG), "knee": (KNEE_LINKAGE, KNEE_DRIVE_ROM_DEG)}
drives = pytest.mark.parametrize("linkage, rom_deg", list(DRIVES.values()), ids=list(DRIVES))


@pytest.mark.parametrize("joint, k_min, k_max", [("hip", 297.0, 325.0), ("knee", 194.0, 246.0)])
def test_kt_spans_seed_range_over_drive_rom(joint, k_min, k_max):
    """K_T(q) over the drive's range of motion spans the seed's printed range (hip 297-325, knee 194-246)."""
    linkage, rom_deg = DRIVES[joint]
    k = linkage.transmission_gain(np.radians(np.linspace(*rom_deg, 4001)))
    assert k.min() == pytest.approx(k_min, abs=0.5)
    assert k.max() == pytest.approx(k_max, abs=0.5)


@drives
def test_kt_is_virtual_work_moment_arm(linkage, rom_deg):
    """K_T = (2 pi / lead) dL/dq: the screw's moment arm is the derivative of its length (virtual work)."""
    q = np.radians(np.linspace(*rom_deg, 31))
    h = 1e-6
    dl_dq = (linkage.screw_length_m(q + h) - linkage.screw_length_m(q - h)) / (2 * h)
    np.testing.assert_allclose(linkage.transmission_gain(q), 2 * np.pi / linkage.screw_lead_m * dl_dq,
                               rtol=1e-7)


def test_screw_length_law_of_cosines():
    """screw_length_m is the third side of the mount triangle: L = a - b at psi = 0, a + b at psi = pi."""
    lk = BallScrewLinkage(0.002, 0.25, 0.1, 0.5)
    assert lk.screw_length_m(-0.5) == pytest.approx(0.15, abs=1e-7)
    assert lk.screw_length_m(np.pi - 0.5) == pytest.approx(0.35, rel=1e-12)
    assert lk.screw_length_m(np.pi / 2 - 0.5) == pytest.approx(math.hypot(0.25, 0.1), rel=1e-12)


@drives
def test_numba_gain_equals_dataclass_gain(linkage, rom_deg):
    """The packed numba transmission_gain equals BallScrewLinkage.transmission_gain."""
    p = LinearDrive(linkage).pack()
    for q in np.radians(np.linspace(*rom_deg, 19)):
        assert transmission_gain(q, p) == pytest.approx(float(linkage.transmission_gain(q)), rel=1e-13)


@drives
@pytest.mark.parametrize("qd", [0.0, 0.5, -2.0])
def test_drive_torque_saturates_at_current_limit(linkage, rom_deg, qd):
    """Currents beyond +-i_max give the torque of +-i_max; inside the limit torque is linear in current."""
    motor = DcMotor()
    p = LinearDrive(linkage, motor).pack()
    q = math.radians(sum(rom_deg) / 2)
    i_max = p[I_MAX]
    kt = transmission_gain(q, p)
    at_limit = drive_torque(i_max, kt, qd, p)
    for i in (1.01 * i_max, 3.0 * i_max, 1e6):
        assert drive_torque(i, kt, qd, p) == at_limit
        assert drive_torque(-i, kt, qd, p) == drive_torque(-i_max, kt, qd, p)
    zero = drive_torque(0.0, kt, qd, p)
    for i in np.linspace(-i_max, i_max, 9):
        assert drive_torque(i, kt, qd, p) - zero == pytest.approx(kt * p[KM] * i, rel=1e-12, abs=1e-9)
    # the seed's scale: 10 A x 60 mN m/A x K_T ~ 300 -> ~180 N m at the hip
    assert at_limit - zero == pytest.approx(kt * motor.torque_constant_nm_per_a * motor.current_limit_a)


@drives
def test_drive_friction_opposes_motion(linkage, rom_deg):
    """At zero current the drive's friction torque opposes joint velocity: power -tau qd >= 0, odd in qd."""
    p = LinearDrive(linkage).pack()
    for q in np.radians(np.linspace(*rom_deg, 7)):
        kt = transmission_gain(q, p)
        for qd in np.linspace(-3.0, 3.0, 25):
            tau = drive_torque(0.0, kt, qd, p)
            assert -tau * qd >= 0.0
            if qd != 0.0:
                assert -tau * qd > 0.0
            assert drive_torque(0.0, kt, -qd, p) == pytest.approx(-tau, rel=1e-12, abs=1e-15)
        assert drive_torque(0.0, kt, 0.0, p) == 0.0


def test_drive_friction_reflected_through_kt():
    """Motor-side friction reaches the joint multiplied by K_T at the motor speed K_T qd (power balance)."""
    motor = DcMotor(coulomb_friction_nm=0.01, viscous_friction_nm_s_per_rad=2e-5,
                    friction_smoothing_rad_s=3.0)
    p = LinearDrive(HIP_LINKAGE, motor).pack()
    q, qd = 0.2, 0.005  # a slow joint: the motor turns inside the friction's smoothing band
    kt = float(HIP_LINKAGE.transmission_gain(q))
    omega = kt * qd
    y = omega / 3.0  # inside the smoothing band: the odd cubic y (3 - y^2) / 2
    assert 0.0 < y < 1.0
    expected = -kt * (0.01 * 0.5 * y * (3.0 - y * y) + 2e-5 * omega)
    assert drive_torque(0.0, kt, qd, p) == pytest.approx(expected, rel=1e-12)
    fast = 10.0 / kt  # beyond the band the Coulomb part is exactly the motor's Coulomb torque
    assert drive_torque(0.0, kt, fast, p) == pytest.approx(-kt * (0.01 + 2e-5 * 10.0), rel=1e-12)


def test_smooth_sign_is_a_c1_odd_saturation():
    """smooth_sign is odd, monotonic, exactly +-1 beyond one width, of slope 1.5/width at 0 and 0 at the edge."""
    width = 0.4
    x = np.linspace(-1.0, 1.0, 2001)
    y = np.array([smooth_sign(v, 1.0 / width) for v in x])
    np.testing.assert_allclose(y, -y[::-1], atol=1e-15)
    assert np.all(np.diff(y) >= 0.0)
    np.testing.assert_array_equal(y[np.abs(x) >= width], np.sign(x[np.abs(x) >= width]))
    eps = 1e-6
    assert (smooth_sign(eps, 1.0 / width) - smooth_sign(-eps, 1.0 / width)) / (2 * eps) == pytest.approx(1.5 / width)
    inner = (smooth_sign(width, 1.0 / width) - smooth_sign(width - eps, 1.0 / width)) / eps
    assert abs(inner) < 1e-4  # the slope falls to zero at the band's edge: no kink


@pytest.mark.parametrize("friction", [JointFriction(), JointFriction(1.0, 0.0, 0.1), JointFriction(0.0, 2.0)],
                         ids=["default", "coulomb_only", "viscous_only"])
def test_joint_friction_opposes_motion(friction):
    """Joint friction (subtracted from the joint torque) has the sign of qd, is odd and non-decreasing."""
    p = friction.pack()
    qd = np.linspace(-5.0, 5.0, 201)
    f = np.array([joint_friction_torque(x, p) for x in qd])
    assert np.all(f * qd >= 0.0)
    np.testing.assert_allclose(f, -f[::-1], atol=1e-15)
    assert np.all(np.diff(f) >= 0.0)
    assert joint_friction_torque(0.0, p) == 0.0
    assert joint_friction_torque(100.0, p) == pytest.approx(friction.coulomb_nm + 100.0
                                                            * friction.viscous_nm_s_per_rad, rel=1e-6)


@pytest.mark.parametrize("kwargs", [
    {"screw_lead_m": 0.0}, {"frame_mount_m": -0.1}, {"segment_mount_m": float("nan")},
    {"angle_offset_rad": 0.0}, {"angle_offset_rad": 3.5},
])
def test_linkage_rejects_bad_geometry(kwargs):
    """BallScrewLinkage rejects a non-positive lead or mount and an offset outside (0, pi] (ConfigError)."""
    args = {"screw_lead_m": 0.002, "frame_mount_m": 0.25, "segment_mount_m": 0.1, "angle_offset_rad": 1.0}
    with pytest.raises(ConfigError):
        BallScrewLinkage(**(args | kwargs))


@pytest.mark.parametrize("linkage", [HIP_LINKAGE, KNEE_LINKAGE], ids=["hip", "knee"])
def test_transmission_gain_slope_is_its_derivative(linkage):
    """dK_T/dq equals the central finite difference of the numpy K_T(q) of the linkage's geometry."""
    p = LinearDrive(linkage).pack()
    for q in np.linspace(-0.3, 1.3, 17):
        k_t, slope = transmission_gain_and_slope(q, p)
        assert k_t == pytest.approx(float(linkage.transmission_gain(q)), rel=1e-12)
        h = 1e-6
        fd = (float(linkage.transmission_gain(q + h)) - float(linkage.transmission_gain(q - h))) / (2 * h)
        assert slope == pytest.approx(fd, rel=1e-6, abs=1e-6)


def test_drive_torque_is_eq_1b_with_reflected_friction():
    """drive_torque = K_T (k_m sat(i) - b omega_m - tau_c smoothsign(omega_m / omega_s)), omega_m = K_T q_dot, written
    out by hand for currents inside and beyond the limit."""
    motor = DcMotor(coulomb_friction_nm=0.01, viscous_friction_nm_s_per_rad=2e-5, friction_smoothing_rad_s=3.0)
    p = LinearDrive(HIP_LINKAGE, motor).pack()
    kt = float(HIP_LINKAGE.transmission_gain(0.3))
    for current, qd in ((2.0, 0.004), (-1.0, -0.5), (30.0, 1.0)):
        omega = kt * qd
        y = min(max(omega / 3.0, -1.0), 1.0)
        i = min(max(current, -motor.current_limit_a), motor.current_limit_a)
        expected = kt * (0.06 * i - 2e-5 * omega - 0.01 * 0.5 * y * (3.0 - y * y))
        assert drive_torque(current, kt, qd, p) == pytest.approx(expected, rel=1e-12)


def test_layouts_pack_every_field():
    """The packed drive and joint friction have their layouts' lengths, and each field reads back by name."""
    p = LinearDrive(HIP_LINKAGE).pack()
    assert p.shape == (DRIVE.size,)
    fields = DRIVE.unpack(p)
    assert fields["lead"] == HIP_LINKAGE.screw_lead_m
    assert fields["gain_scale"] == pytest.approx(2 * math.pi * fields["frame_mount"] * fields["segment_mount"]
                                                 / fields["lead"])
    assert fields["force_arm"] * 2 * math.pi == pytest.approx(fields["lead"])
    f = JOINT_FRICTION.unpack(JointFriction(0.7, 0.2, 0.05).pack())
    assert (f["coulomb"], f["viscous"], f["smoothing"], f["inverse_smoothing"]) == (0.7, 0.2, 0.05, 20.0)
