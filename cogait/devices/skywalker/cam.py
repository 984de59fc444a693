"""The MIT-Skywalker's cam (seed 002, Table 1, Figs. 3, 4 and 8, eqs. 16-18): the profile and its kinematics.

Geometry. Each treadmill rests, under gravity, on a disc cam below it (Fig. 8): a translating follower on the
vertical line through the cam's axis (a radial knife-edge follower; a roller whose centre runs on the same line
has the same numbers if ``min_radius_m`` is read as the radius of the pitch curve). The follower's height above the
axis is the cam's polar radius r at the contact, so the *largest* radius holds the treadmill raised and horizontal
(stance) and the *smallest*, Table 1's minimum radius r_min = 0.063 m, holds it lowered by the clearance:

    y = f(theta)                      the treadmill's drop below its raised position, >= 0, positive down (eq. 17)
    r(theta) = r_min + s - f(theta)   s = the stroke (Table 1's clearance, 0.09 m), so r_max = r_min + s

theta is the cam's rotation; the profile is drawn in the cam's frame at polar angle theta, measured against the
rotation, so that the follower reads r(theta) as the cam turns.

One lobe (2 pi / lobes, 2.094 rad for Table 1's three, Fig. 4b) holds, in the order the follower meets them:

    [0, b)              lowering flank   f = s p(u),        u = theta / b           (toe-off: make clearance)
    [b, b + d)          lowered dwell    f = s                                      (optional, d >= 0)
    [b + d, 2 b + d)    raising flank    f = s (1 - p(u))                           (back up for heel-strike)
    [2 b + d, lobe)     raised dwell     f = 0                                      (stance: the cam parks here)

with p(u) = 3 u^2 - 2 u^3, the one cubic (the seed's "3rd order polynomial", Fig. 4a) with p(0) = 0, p(1) = 1 and
zero slope at both ends, so position and velocity are continuous at every junction (C^1; the acceleration jumps).
The lobe is copied ``lobes`` times around the cam.

Allotment. Table 1's motor turns at most 40 rad/s through the 20:1 gearbox: 2 rad/s at the cam, so the 0.8 s swing
is 1.6 rad of cam rotation. Unless told otherwise (``flank_angle_rad``), both flanks and the lowered dwell fill
exactly that angle: the gentlest flanks the spec allows, hence the smallest pressure angle, follower acceleration
and torque, and a time margin of zero. What is left of the lobe is the stance dwell (0.494 rad for Table 1).

Forces. With the follower frictionless (eq. 16 assumes it) virtual work gives tau dtheta = F_y dy, so the cam torque
is tau = F_y df/dtheta (eq. 18), F_y the cam's force on the treadmill along the seed's y (down). Holding the
treadmill against gravity, F_y = -m (g - y''): the cam pushes up with F_up = m (g - y'') (cogait's z up).
On a dwell df/dtheta = 0, so eq. (18) gives tau = 0 whatever the force: there the contact normal passes through the
cam's axis and the treadmill's weight is carried by the cam's structure (profile, shaft and bearings) into the
frame, not by the motor; the vertical force is not controllable through the cam there.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import ConfigError, check_integer, check_range
from cogait.layout import Layout
from cogait.units import GRAVITY_M_S2

#: Where the raised treadmill's weight goes on a dwell, where eq. (18) gives tau = 0 for any force.
DWELL_LOAD_PATH = ("on a dwell df/dtheta = 0, so eq. (18) gives zero cam torque for any force: the contact normal "
                   "passes through the cam's axis and the cam's structure (profile, shaft, bearings) carries the "
                   "treadmill's weight into the frame, not the motor; the vertical force cannot be controlled there")

#: Table 1's walking speeds, 1-1.5 mph, at their upper end, and Table 2's gamma (m/s).
TABLE1_SPEED_M_S = 0.67
TABLE2_SPEED_M_S = 1.25


@dataclass(frozen=True)
class CamDesign:
    """One cam (Table 1 by default). SI units; angles in rad.

    stroke_m            the treadmill's drop, Table 1's clearance (m)
    min_radius_m        the cam's smallest radius, where the treadmill is lowered (m)
    swing_s             the swing the lowering and raising must fit in (s)
    motor_speed_rad_s   the motor's top speed (rad/s); the cam turns gear_ratio times slower
    gear_ratio          motor turns per cam turn (Table 1's text: 20:1)
    lobes               copies of the profile around the cam (Fig. 4b: 3)
    treadmill_mass_kg   the body the cam lifts (issue 19: a 30-50 kg treadmill)
    walking_speeds_m_s  speeds the margins are reported at (m/s): Table 1's 1.5 mph and Table 2's gamma
    leg_length_m        hip-to-ankle length that scales the normative swing (Table 2: L1 + L2 = 0.92 m)
    flank_angle_rad     each flank's cam angle (rad); None: both flanks and the lowered dwell fill the swing at
                        full cam speed (see the module docstring)
    lowered_dwell_rad   cam angle held at the lowered position between the flanks (rad)
    raised_dwell_min_rad  the least stance dwell a lobe must keep, so the cam can park on it (rad)
    """

    stroke_m: float = 0.09
    min_radius_m: float = 0.063
    swing_s: float = 0.8
    motor_speed_rad_s: float = 40.0
    gear_ratio: float = 20.0
    lobes: int = 3
    treadmill_mass_kg: float = 40.0
    walking_speeds_m_s: tuple[float, ...] = (TABLE1_SPEED_M_S, TABLE2_SPEED_M_S)
    leg_length_m: float = 0.92
    flank_angle_rad: float | None = None
    lowered_dwell_rad: float = 0.0
    raised_dwell_min_rad: float = 0.1

    def __post_init__(self):
        check_range("stroke_m", self.stroke_m, 0.0, 0.3, "m", low_open=True)
        # below ~1 cm there is no room for a shaft; above 0.5 m the cam alone outgrows the seed's 0.5 m of height
        check_range("min_radius_m", self.min_radius_m, 0.01, 0.5, "m")
        check_range("swing_s", self.swing_s, 0.0, 5.0, "s", low_open=True)
        check_range("motor_speed_rad_s", self.motor_speed_rad_s, 0.0, 1.0e4, "rad/s", low_open=True)
        check_range("gear_ratio", self.gear_ratio, 0.0, 1.0e3, "", low_open=True)
        check_integer("lobes", self.lobes, 1, 12)
        check_range("treadmill_mass_kg", self.treadmill_mass_kg, 0.0, 500.0, "kg", low_open=True)
        speeds = tuple(self.walking_speeds_m_s)
        if not speeds:
            raise ConfigError("walking_speeds_m_s", self.walking_speeds_m_s, "at least one speed", "m/s")
        for v in speeds:
            check_range("walking_speeds_m_s", v, 0.0, 3.0, "m/s", low_open=True)
        object.__setattr__(self, "walking_speeds_m_s", tuple(float(v) for v in speeds))
        check_range("leg_length_m", self.leg_length_m, 0.3, 1.5, "m")
        check_range("lowered_dwell_rad", self.lowered_dwell_rad, 0.0, self.lobe_rad, "rad")
        check_range("raised_dwell_min_rad", self.raised_dwell_min_rad, 0.0, self.lobe_rad, "rad", low_open=True)
        room = self.lobe_rad - self.raised_dwell_min_rad - self.lowered_dwell_rad  # what the two flanks may take
        if room <= 0.0:
            raise ConfigError("lowered_dwell_rad", self.lowered_dwell_rad,
                              f"< {self.lobe_rad - self.raised_dwell_min_rad:.4g} (the lobe less the stance dwell)",
                              "rad")
        if self.flank_angle_rad is not None:
            check_range("flank_angle_rad", self.flank_angle_rad, 0.0, room / 2.0, "rad", low_open=True)
        elif self.cam_speed_rad_s * self.swing_s - self.lowered_dwell_rad <= 0.0:
            raise ConfigError("lowered_dwell_rad", self.lowered_dwell_rad,
                              f"< {self.cam_speed_rad_s * self.swing_s:.4g} (the swing's cam angle at full speed)",
                              "rad")

    # -- derived geometry -------------------------------------------------------------------------------------
    @property
    def cam_speed_rad_s(self) -> float:
        """The cam's top speed: the motor's through the gearbox (rad/s)."""
        return self.motor_speed_rad_s / self.gear_ratio

    @property
    def lobe_rad(self) -> float:
        """One lobe's cam angle, 2 pi / lobes (rad)."""
        return 2.0 * math.pi / self.lobes

    @property
    def max_radius_m(self) -> float:
        """The raised (stance) radius r_min + stroke (m)."""
        return self.min_radius_m + self.stroke_m

    @property
    def flank_rad(self) -> float:
        """Each flank's cam angle b (rad): as given, or half of what the swing leaves at full speed after the
        lowered dwell, capped so that the stance dwell keeps at least ``raised_dwell_min_rad``."""
        if self.flank_angle_rad is not None:
            return float(self.flank_angle_rad)
        fill = self.cam_speed_rad_s * self.swing_s - self.lowered_dwell_rad
        room = self.lobe_rad - self.raised_dwell_min_rad - self.lowered_dwell_rad
        return 0.5 * min(fill, room)

    @property
    def motion_rad(self) -> float:
        """Cam angle from the start of lowering to the end of raising, 2 b + d (rad)."""
        return 2.0 * self.flank_rad + self.lowered_dwell_rad

    @property
    def raised_dwell_rad(self) -> float:
        """The stance dwell: the lobe less the motion (rad)."""
        return self.lobe_rad - self.motion_rad

    def junctions_rad(self) -> np.ndarray:
        """Every angle in [0, 2 pi) where one piece of the profile meets the next (rad), lobe by lobe."""
        b, d = self.flank_rad, self.lowered_dwell_rad
        inside = np.array([0.0, b, b + d, 2.0 * b + d])
        if d == 0.0:  # the dwell has no width: the two flanks meet at b
            inside = np.array([0.0, b, 2.0 * b])
        return (np.arange(self.lobes)[:, None] * self.lobe_rad + inside[None, :]).ravel()

    def to_mapping(self) -> dict:
        """The fields as plain JSON values (the ``config`` of the JSON)."""
        data = dataclasses.asdict(self)
        data["walking_speeds_m_s"] = list(self.walking_speeds_m_s)
        return data


# -- the profile (eq. 17) -----------------------------------------------------------------------------------------
#: a cam's profile packed for the compiled plant (:func:`drop`)
PROFILE = Layout("cam_profile", [("stroke", "m"), ("flank", "rad"), ("lowered_dwell", "rad"), ("lobe", "rad")])
_C = PROFILE.ix


def profile(design: CamDesign) -> np.ndarray:
    """The packed :data:`PROFILE` of ``design``."""
    return PROFILE.pack(stroke=design.stroke_m, flank=design.flank_rad, lowered_dwell=design.lowered_dwell_rad,
                        lobe=design.lobe_rad)


@numba.njit(cache=True, nogil=True)
def drop(theta, prof):
    """(f, df/dtheta, d^2f/dtheta^2) at the cam angle ``theta`` [rad]: the treadmill's drop below its raised
    position [m, positive down] (eq. 17), the follower's velocity per unit cam speed (eq. 18's lever) [m/rad] and its
    acceleration per unit cam speed squared [m/rad^2]. Each flank is s p(u) or s (1 - p(u)) with p(u) = 3u^2 - 2u^3,
    u the flank's fraction turned; the dwells are flat."""
    s, b, d = prof[_C.stroke], prof[_C.flank], prof[_C.lowered_dwell]
    phase = theta % prof[_C.lobe]
    if phase < b:
        sign, u, base = 1.0, phase / b, 0.0
    elif phase < b + d:
        return s, 0.0, 0.0
    elif phase < 2.0 * b + d:
        sign, u, base = -1.0, (phase - b - d) / b, s
    else:
        return 0.0, 0.0, 0.0
    return (base + sign * s * u * u * (3.0 - 2.0 * u), sign * s / b * 6.0 * u * (1.0 - u),
            sign * s / (b * b) * (6.0 - 12.0 * u))


@numba.njit(cache=True, nogil=True)
def _drops(theta, prof):
    out = np.empty((theta.size, 3))
    for i in range(theta.size):
        out[i, 0], out[i, 1], out[i, 2] = drop(theta[i], prof)
    return out


def _profile_at(design: CamDesign, theta) -> np.ndarray:
    """(..., 3): :func:`drop` at every angle of ``theta``."""
    theta = np.asarray(theta, dtype=float)
    return _drops(theta.ravel(), profile(design)).reshape(*theta.shape, 3)


def f(design: CamDesign, theta):
    """y = f(theta), the treadmill's drop below its raised position (m, positive down; eq. 17)."""
    return _profile_at(design, theta)[..., 0]


def df_dtheta(design: CamDesign, theta):
    """df/dtheta (m/rad): the follower's velocity per unit cam speed, and eq. (18)'s lever."""
    return _profile_at(design, theta)[..., 1]


def d2f_dtheta2(design: CamDesign, theta):
    """d^2f/dtheta^2 (m/rad^2): the follower's acceleration per unit cam speed squared (at constant speed)."""
    return _profile_at(design, theta)[..., 2]


def radius(design: CamDesign, theta):
    """The cam's polar radius r(theta) = r_min + s - f(theta) (m): largest when the treadmill is raised."""
    return design.max_radius_m - f(design, theta)


def dr_dtheta(design: CamDesign, theta):
    """dr/dtheta = -df/dtheta (m/rad)."""
    return -df_dtheta(design, theta)


def pressure_angle(design: CamDesign, theta):
    """The pressure angle phi = atan((dr/dtheta) / r) of the radial translating knife-edge follower (rad, signed):
    the angle between the profile's normal at the contact and the follower's line of motion."""
    return np.arctan(dr_dtheta(design, theta) / radius(design, theta))


# -- motion and load at a constant cam speed -----------------------------------------------------------------------
def follower_velocity(design: CamDesign, theta, cam_speed_rad_s: float):
    """y' = f'(theta) omega (m/s, positive down) at constant cam speed omega."""
    return df_dtheta(design, theta) * cam_speed_rad_s


def follower_acceleration(design: CamDesign, theta, cam_speed_rad_s: float):
    """y'' = f''(theta) omega^2 (m/s^2, positive down) at constant cam speed omega."""
    return d2f_dtheta2(design, theta) * cam_speed_rad_s ** 2


def lift_force(design: CamDesign, theta, cam_speed_rad_s: float, mass_kg: float | None = None):
    """F_up = m (g - y''): the cam's upward push that moves the treadmill along f at constant speed (N). Negative
    means the profile falls away faster than gravity can follow: the treadmill leaves the cam."""
    m = design.treadmill_mass_kg if mass_kg is None else mass_kg
    return m * (GRAVITY_M_S2 - follower_acceleration(design, theta, cam_speed_rad_s))


def cam_torque(design: CamDesign, theta, cam_speed_rad_s: float, mass_kg: float | None = None):
    """tau = F_y df/dtheta (eq. 18) with F_y = -F_up, the cam's force on the treadmill along the seed's y (down):
    the torque the cam shaft must supply (N m; positive while raising, negative while gravity lowers)."""
    return -lift_force(design, theta, cam_speed_rad_s, mass_kg) * df_dtheta(design, theta)


def motor_torque(design: CamDesign, theta, cam_speed_rad_s: float, mass_kg: float | None = None):
    """The motor's share of eq. (18)'s torque through an ideal (lossless) gearbox, tau / gear_ratio (N m)."""
    return cam_torque(design, theta, cam_speed_rad_s, mass_kg) / design.gear_ratio


def profile_xy(design: CamDesign, theta):
    """The profile in the cam's frame, (x, y) = r(theta) (cos theta, sin theta) (m), for figures and geometry."""
    r = radius(design, theta)
    return r * np.cos(theta), r * np.sin(theta)


def _max_on_unit(g, points: int = 2001) -> tuple[float, float]:
    """(u*, g(u*)): the maximum of a smooth vectorised g on [0, 1], from a grid refined by a bounded search."""
    from scipy.optimize import minimize_scalar

    u = np.linspace(0.0, 1.0, points)
    k = int(np.argmax(g(u)))
    lo, hi = u[max(k - 1, 0)], u[min(k + 1, points - 1)]
    best = minimize_scalar(lambda x: -float(g(np.array(x))), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-12})
    if best.success and -best.fun >= g(u[k]):
        return float(best.x), float(-best.fun)
    return float(u[k]), float(g(u[k]))


def flank_pressure_angle_max(stroke_m: float, min_radius_m: float, flank_rad: float) -> float:
    """The largest |pressure angle| on a cubic flank of ``flank_rad`` (rad), any lobe count. On the lowering flank
    r = r_min + s (1 - p(u)) and |dr/dtheta| = s p'(u) / b, so |phi| = atan(s p'(u) / (b r)); the raising flank is
    its mirror image and has the same maximum, near the small radius where the lever s p'/b is long."""
    flank = PROFILE.pack(stroke=stroke_m, flank=flank_rad, lowered_dwell=0.0, lobe=3.0 * flank_rad)

    def phi(u):
        y, lever, _ = _drops(np.atleast_1d(np.asarray(u, dtype=float)) * flank_rad, flank).T
        angle = np.arctan(lever / (min_radius_m + stroke_m - y))
        return angle if np.ndim(u) else float(angle[0])

    return _max_on_unit(phi)[1]


def max_pressure_angle(design: CamDesign) -> float:
    """The design's largest |pressure angle| (rad), on its flanks (zero on the dwells)."""
    return flank_pressure_angle_max(design.stroke_m, design.min_radius_m, design.flank_rad)
