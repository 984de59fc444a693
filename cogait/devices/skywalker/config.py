"""The Skywalker's configuration: the geometry (where the hip hangs over the treadmill, the cam's stroke, the foot,
the raise's timing), the stance's shape, the gains, the hardware's limits, the contact, and the trial.

Two named geometries (``--geometry``):

- ``paper``: the seed's numbers as printed (Table 1's 0.09 m stroke, Table 2's points with the hip at their origin
  and heel strike on the raised treadmill, Table 2's stance). SEED-NOTES 002 says how they fail: the heel-strike
  point lies beyond the leg's reach, the stance needs the treadmill to pull, a 0.09 m drop does not clear a
  swinging leg, and on the raised dwell the cam cannot make a vertical force at all.
- ``default``: a geometry that walks (see :data:`DEFAULT_GEOMETRY` for each choice and its reason).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cogait.devices.skywalker.cam import CamDesign, drop, profile
from cogait.devices.skywalker.channels import CAMERA, CAMERA_SLOTS, CONTROLLER, ESTIMATOR, PLANT
from cogait.devices.skywalker.gains import GAIN_SETS, ImpedanceGains
from cogait.devices.skywalker.planner import StanceShape
from cogait.errors import ConfigError, check_nonnegative, check_positive, check_range
from cogait.models.belt_contact import BeltContact
from cogait.models.link_point import POINT, is_reachable
from cogait.models.offset_link import FootGeometry, LegWithFoot, table2_leg
from cogait.units import GRAVITY_M_S2


@dataclass(frozen=True)
class Geometry:
    """Where the leg hangs over its treadmill [m, s]: the raised surface's depth below the (fixed) hip, the drop at
    which heels strike (the stance's working point on the cam's lowering flank, where eq. 18's lever df/dtheta is not
    zero), the cam's stroke, the foot, the first heel strike's place ahead of the hip, and the swing's cam timing
    (lowering, raising, and how long after the swing began the treadmill is back at the heel-strike level)."""

    top_depth_m: float
    strike_drop_m: float
    stroke_m: float
    heel_strike_x_m: float
    lower_s: float
    raise_s: float
    raised_by_s: float
    foot: FootGeometry = FootGeometry()
    swing_drop_m: float | None = None

    def __post_init__(self):
        check_positive("top_depth_m", self.top_depth_m, "m")
        check_positive("stroke_m", self.stroke_m, "m")
        check_range("strike_drop_m", self.strike_drop_m, 0.0, self.stroke_m, "m")
        for name in ("lower_s", "raise_s", "raised_by_s"):
            check_positive(name, getattr(self, name), "s")
        if self.raise_s > self.raised_by_s:
            raise ConfigError("raise_s", self.raise_s, f"at most raised_by_s ({self.raised_by_s} s)")
        if self.swing_drop_m is not None:
            check_range("swing_drop_m", self.swing_drop_m, 0.0, self.stroke_m, "m")

    @property
    def swing_depth_m(self) -> float:
        """How far the swing lowers the treadmill below its raised top [m]: the whole stroke unless told less (a
        shorter lowering is a shorter move for a cam limited in speed)."""
        return self.stroke_m if self.swing_drop_m is None else self.swing_drop_m

    @property
    def strike_z_m(self) -> float:
        """The heel-strike level's height (negative: below the hip) [m]."""
        return -(self.top_depth_m + self.strike_drop_m)


#: Table 1 and Table 2 as printed (the hip at Table 2's origin; heel strike on the raised treadmill)
PAPER_GEOMETRY = Geometry(top_depth_m=0.90, strike_drop_m=0.0, stroke_m=0.09, heel_strike_x_m=0.50,
                          lower_s=0.4, raise_s=0.4, raised_by_s=0.8)
#: the default geometry, a limit cycle of the passive leg (its stance, then its free swing from the fixed toe-off
#: point, land the heel where the next stance starts; tests/test_skywalker_gait.py): the raised top 0.865 m below the
#: hip and heel strike 0.055 m down the cam's lowering flank (0.92 m below the hip, where eq. 18 has a lever and the
#: swinging heel, highest at its forward turning point about 0.43 m ahead of the hip and 0.89 m below it, comes down
#: onto the surface moving back, at about 0.4 m/s down and 0.4 m/s back, about 0.39 m ahead of the hip; Table 2's
#: (0.50, 0.90) is beyond the heel's reach); a 0.25 m stroke, the lowered belt 15 cm under the swinging sole; the foot
#: turned 0.28 rad toes-up, so that the heel stays the sole's lowest point until mid-stance; the cam lowered over at
#: least 0.38 s and raised over at least 0.35 s, back up 0.95 s into the swing or as soon as its 2 rad/s allows (it
#: is, 25 ms before the heel lands). The numbers were chosen by a search of the closed loop (stance error, swing
#: clearance, the force asked of the treadmill), then rounded; the first heel strike's point 0.45 m ahead starts
#: the trial near the cycle
DEFAULT_GEOMETRY = Geometry(top_depth_m=0.865, strike_drop_m=0.055, stroke_m=0.25, heel_strike_x_m=0.45,
                            lower_s=0.38, raise_s=0.35, raised_by_s=0.95, foot=FootGeometry(dorsiflexion_rad=0.28))
GEOMETRIES = {"default": DEFAULT_GEOMETRY, "paper": PAPER_GEOMETRY}
#: the stances: Table 2's for the paper (its 1.25 m/s from x_h = 0.50 to x_t = -0.50 over 0.8 s); for the
#: default, the toe-off point 0.42 m behind the hip (the plan's end: the toe, 0.27 m ahead of the heel once the foot
#: has rolled onto it, leaves the plan about 0.15 m behind the hip and rides the lowering treadmill back to about
#: 0.35 m, from where the leg swings through to land about 0.39 m ahead) over 0.85 s: about 0.95 m/s (2.1 mph)
#: from where the heel lands, inside the cam's 1-2.8 mph; the heel-strike level held to mid-stance (+5 mm) and a
#: toe-off 6.5 cm above it, where the toe's reach takes it: 1 cm above the raised treadmill's top, so the plan's last
#: ~0.1 s is held at the top (cogait.devices.skywalker.controller), where the dwell parks the surface and the toe
#: leaves it (a plan that ends at or below the top, 5.5 cm or less, lost the cycle in every draw tried)
STANCES = {"paper": StanceShape(mid_rise_m=-0.05, toe_off_rise_m=0.10, toe_off_x_m=-0.50, stance_s=0.8),
           "default": StanceShape(mid_rise_m=0.005, toe_off_rise_m=0.065, toe_off_x_m=-0.42, stance_s=0.85)}


@dataclass(frozen=True)
class Hardware:
    """The treadmill's body and its drives: the treadmill's mass (the issue's 30-50 kg), the cam's and motor's
    inertia at the cam (20:1 gearbox), the cam's viscous loss, the cam motor's torque and speed at the cam, the belt's
    speed loop and top speed, the treadmill's inclination (0 only, for now)."""

    treadmill_mass_kg: float = 40.0
    cam_inertia_kgm2: float = 0.12
    cam_damping_nm_s_per_rad: float = 0.5
    cam_torque_limit_nm: float = 800.0
    cam_speed_limit_rad_s: float = 2.0
    belt_time_constant_s: float = 0.01
    belt_speed_limit_m_s: float = 3.0
    inclination_rad: float = 0.0

    def __post_init__(self):
        check_positive("treadmill_mass_kg", self.treadmill_mass_kg, "kg")
        check_positive("cam_inertia_kgm2", self.cam_inertia_kgm2, "kg m^2")
        check_nonnegative("cam_damping_nm_s_per_rad", self.cam_damping_nm_s_per_rad, "N m s/rad")
        check_positive("cam_torque_limit_nm", self.cam_torque_limit_nm, "N m")
        check_positive("cam_speed_limit_rad_s", self.cam_speed_limit_rad_s, "rad/s")
        check_positive("belt_time_constant_s", self.belt_time_constant_s, "s")
        check_positive("belt_speed_limit_m_s", self.belt_speed_limit_m_s, "m/s")
        if self.inclination_rad != 0.0:  # the controller turns its force by phi (eqs. 7, 14); the plant's contact
            # still measures penetration and slip along the world's axes, which only a level treadmill makes right
            raise ConfigError("inclination_rad", self.inclination_rad, "0: the simulated treadmill is level", "rad")


@dataclass(frozen=True)
class Disturbance:
    """A torque pulse: in stride ``stride`` (1 = the first), ``t_s`` after its heel strike, for ``duration_s``, of
    ``hip_nm`` and ``knee_nm`` at the joints."""

    stride: int
    t_s: float
    hip_nm: float
    knee_nm: float
    duration_s: float

    def __post_init__(self):
        if not isinstance(self.stride, int) or self.stride < 1:
            raise ConfigError("disturbance stride", self.stride, "an integer >= 1")
        if not 0.0 <= self.t_s <= 2.0:
            raise ConfigError("disturbance t", self.t_s, "[0, 2] s after the stride's heel strike")
        if not 0.0 < self.duration_s <= 1.0:
            raise ConfigError("disturbance dur", self.duration_s, "(0, 1] s")
        for name, value in (("hip", self.hip_nm), ("knee", self.knee_nm)):
            if not np.isfinite(value) or abs(value) > 100.0:
                raise ConfigError(f"disturbance {name}", value, "[-100, 100] N m")


@dataclass(frozen=True)
class HeelCamera:
    """The heel camera and the tracker behind it, as the closed loop sees them: frames per second, the delay from
    a frame's mid-exposure to its heel reaching the controller (SEED-NOTES 002: about 50 ms), and the tracked
    centre's noise per axis (the tracker's goal on synthetic frames is 0.5 mm RMS; it measures 0.1-0.2 mm: README);
    and the estimator's gains: the share of a frame's innovation taken into the angles, and into the swing's rates,
    and the damping of the inverse that maps it to the angles (cogait.devices.skywalker.heel_estimate)."""

    fps_hz: float = 30.0
    latency_s: float = 0.05
    noise_m: float = 0.0005
    position_gain: float = 0.8
    rate_gain: float = 0.5
    correction_damping_m_per_rad: float = 0.1

    def __post_init__(self):
        check_range("fps_hz", self.fps_hz, 1.0, 1000.0, "Hz")
        check_range("latency_s", self.latency_s, 0.0, 0.1, "s")
        check_nonnegative("noise_m", self.noise_m, "m")
        check_range("position_gain", self.position_gain, 0.0, 1.0, "1")
        check_range("rate_gain", self.rate_gain, 0.0, 1.0, "1")
        check_positive("correction_damping_m_per_rad", self.correction_damping_m_per_rad, "m/rad")


@dataclass(frozen=True)
class SkywalkerConfig:
    """One offline trial: ``geometry`` and ``gains`` by name, the hardware, the contact, the knee's extension stop,
    the heel marker's noise, the heel camera (which the controller sees instead of the marker when ``tracked``),
    the strides, where the first heel strike is (``start_x_m`` ahead of the hip, the geometry's own point unless
    given; ``start_below_m`` under its level), and the phase timing of the planner."""

    geometry: str = "default"
    gains: str = "tuned"
    strides: int = 5
    seed: int = 0
    legs: int = 1
    tracked: bool = False
    disturbances: tuple[Disturbance, ...] = ()
    hardware: Hardware = field(default_factory=Hardware)
    contact: BeltContact = field(default_factory=BeltContact)
    camera: HeelCamera = field(default_factory=HeelCamera)
    knee_stop_stiffness_nm_per_rad: float = 300.0
    knee_stop_damping_nm_s_per_rad: float = 5.0
    marker_noise_m: float = 0.0002
    marker_rate_noise_m_s: float = 0.002
    start_below_m: float = 0.01
    start_x_m: float | None = None
    heel_strike_s: float = 0.05
    toe_share: float = 0.32
    # the treadmill's realisation of the law (cogait.devices.skywalker.controller): its damping against the contact
    # point, the load loop's gain k_F (the treadmill appears as m / (1 + k_F) to the leg), the Cartesian mass the
    # law may multiply by, and the push that stands in for a pull. Chosen together by a search of the closed gait
    # (20 draws of ten strides: stance error, the force asked, the tracked gait), then rounded; inside a plateau:
    # k_F 2-6, caps of 40-50 kg and dampings of 200-800 N s/m give medians of 4.1-4.6 mm. With the load loop the law can
    # use more of the leg's apparent mass than the 15 kg it was held to before (a heel that landed 10 mm below its
    # point was then thrown off the belt)
    treadmill_damping_n_s_per_m: float = 200.0
    force_gain: float = 3.0
    cam_bandwidth_hz: float = 8.0
    mass_cap_kg: float = 40.0
    preload_n: float = 40.0
    substeps: int = 4
    period_s: float = 0.001

    def __post_init__(self):
        if self.geometry not in GEOMETRIES:
            raise ConfigError("geometry", self.geometry, f"one of {', '.join(GEOMETRIES)}")
        if self.gains not in GAIN_SETS:
            raise ConfigError("gains", self.gains, f"one of {', '.join(GAIN_SETS)}")
        if not isinstance(self.strides, int) or not 1 <= self.strides <= 10000:
            raise ConfigError("strides", self.strides, "an integer in [1, 10000]")
        if self.legs not in (1, 2):
            raise ConfigError("legs", self.legs, "1 or 2")
        for d in self.disturbances:
            if d.stride > self.strides:
                raise ConfigError("disturbance stride", d.stride, f"1 .. strides ({self.strides})")
        check_nonnegative("marker_noise_m", self.marker_noise_m, "m")
        check_nonnegative("marker_rate_noise_m_s", self.marker_rate_noise_m_s, "m/s")
        check_range("start_below_m", self.start_below_m, 0.0, 0.05, "m")
        if self.start_x_m is not None:
            check_range("start_x_m", self.start_x_m, self.shape.toe_off_x_m, 0.6, "m")
            heel = table2_leg(self.the_geometry.foot).heel
            if not is_reachable(self.start_x_m, self.the_geometry.strike_z_m, heel):
                raise ConfigError("start_x_m", self.start_x_m, f"a heel-strike point the heel reaches at "
                                  f"{-self.the_geometry.strike_z_m:.3f} m below the hip", "m")
        in_flight = math.ceil(self.camera.latency_s * self.camera.fps_hz) + 1
        if in_flight > CAMERA_SLOTS:
            raise ConfigError("camera.latency_s", self.camera.latency_s,
                              f"at most {(CAMERA_SLOTS - 1) / self.camera.fps_hz:.3f} s at {self.camera.fps_hz:g} Hz "
                              f"({CAMERA_SLOTS} frames in flight)", "s")
        if self.camera.fps_hz > 1.0 / self.period_s:
            raise ConfigError("camera.fps_hz", self.camera.fps_hz, f"at most the loop's {1.0 / self.period_s:g} Hz",
                              "Hz")
        check_range("toe_share", self.toe_share, 0.0, 0.9, "1")
        check_positive("heel_strike_s", self.heel_strike_s, "s")
        check_positive("cam_bandwidth_hz", self.cam_bandwidth_hz, "Hz")
        check_positive("mass_cap_kg", self.mass_cap_kg, "kg")
        check_range("force_gain", self.force_gain, 0.0, 20.0, "1")
        check_nonnegative("preload_n", self.preload_n, "N")
        if not isinstance(self.substeps, int) or not 1 <= self.substeps <= 64:
            raise ConfigError("substeps", self.substeps, "an integer in [1, 64]")
        check_range("period_s", self.period_s, 1e-4, 0.01, "s")

    @property
    def the_geometry(self) -> Geometry:
        return GEOMETRIES[self.geometry]

    @property
    def first_strike_x_m(self) -> float:
        """Where the first heel strike is, ahead of the hip [m]."""
        return self.the_geometry.heel_strike_x_m if self.start_x_m is None else self.start_x_m

    @property
    def shape(self) -> StanceShape:
        return STANCES[self.geometry]

    @property
    def the_gains(self) -> ImpedanceGains:
        return GAIN_SETS[self.gains]

    @property
    def planned_stride_s(self) -> float:
        """The stride this config plans [s]: its stance and its swing's raise (a walked stride is longer: the heel
        comes down onto the raised treadmill after the raise)."""
        return self.shape.stance_s + self.the_geometry.raised_by_s

    def cam(self) -> CamDesign:
        """The cam of this geometry's stroke (Table 1's otherwise)."""
        return CamDesign(stroke_m=self.the_geometry.stroke_m)


def flank_angle(prof: np.ndarray, drop_m: float) -> float:
    """The cam angle on the first lowering flank at which the treadmill has dropped ``drop_m`` [rad] (bisection:
    the flank is monotonic)."""
    lo, hi = 0.0, float(prof[1])
    if drop_m >= float(prof[0]):
        return hi
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if drop(mid, prof)[0] < drop_m:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class Packed:
    """A trial's packed arrays: the plant's (the true leg, heel, toe, contact, cam and scalars) and the
    controller's (its parameters and its own model of the leg, heel, toe and cam)."""

    leg: np.ndarray
    heel: np.ndarray
    toe: np.ndarray
    contact: np.ndarray
    profile: np.ndarray
    plant: np.ndarray
    controller: np.ndarray
    model: LegWithFoot
    camera: np.ndarray
    estimator: np.ndarray


def pack(config: SkywalkerConfig) -> Packed:
    """The packed arrays of ``config`` (the controller's model is the same leg: Table 2's)."""
    geometry, hw = config.the_geometry, config.hardware
    leg = table2_leg(geometry.foot)
    for name, point in (("heel", leg.heel), ("toe", leg.toe)):
        if point[POINT.ix.on_shank] != 1.0:  # the plant's and the controller's kernels (leg_trig) assume link 2
            raise ConfigError(name, "a thigh point", "a point of link 2 (the shank and foot)")
    prof = profile(config.cam())
    plant = PLANT.pack(top_z=-geometry.top_depth_m, treadmill_mass=hw.treadmill_mass_kg,
                       cam_inertia=hw.cam_inertia_kgm2, cam_damping=hw.cam_damping_nm_s_per_rad,
                       belt_time_constant=hw.belt_time_constant_s,
                       knee_stop_stiffness=config.knee_stop_stiffness_nm_per_rad,
                       knee_stop_damping=config.knee_stop_damping_nm_s_per_rad, gravity=GRAVITY_M_S2,
                       substeps=config.substeps, inclination=hw.inclination_rad)
    gains, shape = config.the_gains, config.shape
    omega = 2.0 * math.pi * config.cam_bandwidth_hz
    controller = CONTROLLER.pack(
        b_heel=gains.heel_strike_b_per_s, b_stance=gains.stance_b_per_s, b_toe=gains.toe_off_b_per_s,
        k_heel=gains.heel_strike_k_per_s2, k_stance=gains.stance_k_per_s2, k_toe=gains.toe_off_k_per_s2,
        heel_strike_s=config.heel_strike_s, toe_share=config.toe_share, period=config.period_s,
        toe_off_x=shape.toe_off_x_m,
        stance_s=shape.stance_s, mid_rise=shape.mid_rise_m, toe_off_rise=shape.toe_off_rise_m,
        top_z=-geometry.top_depth_m, strike_cam=flank_angle(prof, geometry.strike_drop_m),
        lowered_cam=flank_angle(prof, geometry.swing_depth_m), lower_s=geometry.lower_s, raise_s=geometry.raise_s,
        raised_by_s=geometry.raised_by_s, min_swing_s=0.5 * geometry.raised_by_s, contact_tolerance=0.002,
        treadmill_mass=hw.treadmill_mass_kg, cam_inertia=hw.cam_inertia_kgm2,
        cam_damping=hw.cam_damping_nm_s_per_rad, treadmill_damping=config.treadmill_damping_n_s_per_m,
        force_gain=config.force_gain, cam_kp=omega ** 2, cam_kd=2.0 * omega,
        cam_torque_limit=hw.cam_torque_limit_nm,
        cam_speed_limit=hw.cam_speed_limit_rad_s, belt_speed_limit=hw.belt_speed_limit_m_s,
        sigma_threshold=0.03, damping_max=0.03, mass_cap=config.mass_cap_kg, preload=config.preload_n,
        gravity=GRAVITY_M_S2, inclination=hw.inclination_rad)
    cam = config.camera
    camera = CAMERA.pack(fps=cam.fps_hz, latency=cam.latency_s)
    estimator = ESTIMATOR.pack(on=1.0 if config.tracked else 0.0, position_gain=cam.position_gain,
                               rate_gain=cam.rate_gain, knee_stop_stiffness=config.knee_stop_stiffness_nm_per_rad,
                               knee_stop_damping=config.knee_stop_damping_nm_s_per_rad, sigma_threshold=0.03,
                               damping_max=0.03, correction_damping=cam.correction_damping_m_per_rad,
                               top_z=-geometry.top_depth_m, contact_tolerance=0.001)
    return Packed(leg.params, leg.heel, leg.toe, config.contact.pack(), prof, plant, controller, leg, camera,
                  estimator)
