"""Configuration of a Lokomat trial: the device (hardware, controller, gains) and the trial that joins it to a scenario.

Numbers the seed prints are used as printed (K_T ranges, the 10.6 % / 6.4 % rule, 1 ms loop, 2-s
stride, 30 following strides). Numbers it does not print are cogait's assumptions, chosen to be
physically plausible for a Lokomat-class orthosis, and say so:
- orthosis segment masses (thigh 4.5 kg, shank 2.5 kg),
- the drive: 2-mm-lead ball screw, 60 mN m/A motor limited to 10 A, linkage triangles fitted so that
  K_T spans 297-325 (hip, over -12..33 deg) and 194-246 (knee, over 0..75 deg),
- joint and drive friction, sensor noise (potentiometer 0.05 deg, force sensor 5 N, 1 sigma),
- the motor's rotor + screw inertia (1.4e-5 kg m^2, reflected through K_T^2),
- controller gains (hip ~4500 N m/rad, knee ~2400 N m/rad position stiffness).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

from cogait.adaptation.jezernik2004.coupling import angle_extremes, check_range_of_motion
from cogait.adaptation.jezernik2004.settings import AdaptationSettings
from cogait.body.segments import LegSegments, Segment
from cogait.devices.lokomat.gains import ImpedanceGains, PositionGains
from cogait.devices.lokomat.scenario import LokomatScenario, SensorNoise
from cogait.errors import ConfigError, check_choice, check_integer, check_range
from cogait.estimation.active_torque import ESTIMATORS
from cogait.gait.nominal import NominalGait
from cogait.gait.phase_table import phase_table_of
from cogait.mapping import to_mapping
from cogait.models.drive import BallScrewLinkage, DcMotor, JointFriction, LinearDrive
from cogait.patient.stance_load import PrescribedStanceLoad
from cogait.patient.virtual_patient import VirtualPatient

ALGORITHMS = ("none", "inverse", "direct", "impedance")
CONTROLLERS = ("position", "impedance")
BASELINE_ESTIMATORS = ("passive_baseline", "compensated_baseline")
MODEL_RULES = ("seed", "winter")

#: K_T linkage geometry, fitted once (scipy least squares) to the seed's ranges; tests re-check them.
HIP_LINKAGE = BallScrewLinkage(0.002, 0.25, 0.103451, 0.974297)
KNEE_LINKAGE = BallScrewLinkage(0.002, 0.25, 0.078304, 0.658966)
HIP_DRIVE_ROM_DEG = (-12.0, 33.0)
KNEE_DRIVE_ROM_DEG = (0.0, 75.0)


#: the orthosis segments' length as built [m]; a trial adjusts them to the patient's (trial.fit_orthosis)
ORTHOSIS_LENGTH_M = 0.43


def _orthosis_segments() -> LegSegments:
    # Lokomat-class leg: aluminium tubes, braces, drives; lengths are set to the patient's.
    return LegSegments(Segment(4.5, ORTHOSIS_LENGTH_M, 0.20, 0.08), Segment(2.5, ORTHOSIS_LENGTH_M, 0.20, 0.04))


@dataclass(frozen=True)
class LokomatHardware:
    """Orthosis segments (without patient), drives and joint friction of one leg (both legs alike).

    The segments' lengths are not settable: like a Lokomat's, they are adjusted to the patient's legs
    (patient.person and patient.segment_table give those)."""

    orthosis: LegSegments = field(default_factory=_orthosis_segments)
    hip_drive: LinearDrive = LinearDrive(HIP_LINKAGE, DcMotor())
    knee_drive: LinearDrive = LinearDrive(KNEE_LINKAGE, DcMotor())
    hip_friction: JointFriction = JointFriction()
    knee_friction: JointFriction = JointFriction()

    def __post_init__(self):
        for name in ("thigh", "shank"):
            length = getattr(self.orthosis, name).length_m
            if length != ORTHOSIS_LENGTH_M:
                raise ConfigError(f"orthosis.{name}.length_m", length,
                                  "left unset: the orthosis's segments are adjusted to the patient's legs (set "
                                  "patient.person.height_m or patient.segment_table instead)", "m")


@dataclass(frozen=True)
class LokomatDevice:
    """The orthosis as built and tuned: its hardware, its controller (PD position control of eq. 2 or impedance
    control of eq. 17) with their gains, the controller's model of the patient's legs (``model_rule``: the seed's
    10.6 %/6.4 % rule or the Winter table), the control period [s], the velocity filter's cut-off [Hz] and the
    share of a stride over which a reference update is blended in."""

    hardware: LokomatHardware = field(default_factory=LokomatHardware)
    controller: str = "position"
    position_gains: PositionGains = field(default_factory=PositionGains)
    impedance_gains: ImpedanceGains = field(default_factory=ImpedanceGains)
    model_rule: str = "seed"
    sample_time_s: float = 0.001
    velocity_filter_hz: float = 40.0
    blend_fraction: float = 0.1

    def __post_init__(self):
        check_choice("controller", self.controller, CONTROLLERS)
        check_choice("model_rule", self.model_rule, MODEL_RULES)
        check_range("sample_time_s", self.sample_time_s, 1e-5, 0.01, "s")
        check_range("velocity_filter_hz", self.velocity_filter_hz, 1.0, 500.0, "Hz")
        check_range("blend_fraction", self.blend_fraction, 0.0, 0.5, low_open=True)


@dataclass(frozen=True)
class LokomatConfig:
    """One trial as a scenario file writes it: the device, the simulated world and protocol, and the adaptation.

    The fields are flat (the TOML's tables are named by them); :attr:`device` and :attr:`scenario` give the two
    halves a trial is built from, and the rest is the adaptation's: ``algorithm`` (the law: none, inverse,
    direct or impedance), the ``estimator`` (:mod:`cogait.estimation.active_torque`) and ``adaptation`` (None
    picks the law's default of :func:`default_adaptation`). ``controller`` None pairs the impedance law with
    the impedance controller and the others with PD position control, as the seed does.
    """

    algorithm: str = "impedance"
    controller: str | None = None
    estimator: str = "compensated_baseline"
    estimator_window: int = 5
    estimator_forgetting: float = 0.9
    patient: VirtualPatient = field(default_factory=VirtualPatient)
    strides: int = 100
    stride_period_s: float = 2.0
    sample_time_s: float = 0.001
    substeps: int = 1
    baseline_strides: int = 30
    adaptation: AdaptationSettings | None = None
    position_gains: PositionGains = field(default_factory=PositionGains)
    impedance_gains: ImpedanceGains = field(default_factory=ImpedanceGains)
    hardware: LokomatHardware = field(default_factory=LokomatHardware)
    model_rule: str = "seed"
    noise: SensorNoise = field(default_factory=SensorNoise)
    treadmill: PrescribedStanceLoad = field(default_factory=PrescribedStanceLoad)
    seed: int = 0
    phase_bins: int = 50
    record_every: int = 10
    blend_fraction: float = 0.1
    velocity_filter_hz: float = 40.0

    def __post_init__(self):
        check_choice("algorithm", self.algorithm, ALGORITHMS)
        _ = self.device, self.scenario  # their classes check the device's and the scenario's fields
        check_choice("estimator", self.estimator, ESTIMATORS)
        check_integer("estimator_window", self.estimator_window, 1, 50, "strides")
        check_range("estimator_forgetting", self.estimator_forgetting, 0.0, 1.0)
        if self.estimator in BASELINE_ESTIMATORS and self.baseline_strides > self.patient.onset_stride:
            raise ConfigError("baseline_strides", self.baseline_strides,
                              f"<= patient.onset_stride ({self.patient.onset_stride}): the passive baseline "
                              "must be recorded before the patient acts", "strides")
        check_integer("phase_bins", self.phase_bins, 8, 1000)
        if self.stride_period_s / self.sample_time_s < 4 * self.phase_bins:
            raise ConfigError("phase_bins", self.phase_bins, "at most a quarter of the samples per stride")
        # before any work: a range of motion that cannot hold the nominal gait within the boxes (the laws check
        # it again, for their users outside a trial)
        try:
            check_range_of_motion(self.adaptation_settings().bounds,
                                  angle_extremes(phase_table_of(NominalGait(self.stride_period_s))))
        except ConfigError as e:
            raise ConfigError(f"adaptation.bounds.{e.field}", e.value, e.allowed, e.unit) from None

    @property
    def controller_kind(self) -> str:
        """The controller in force: the one named, or the algorithm's pairing."""
        if self.controller is not None:
            return self.controller
        return "impedance" if self.algorithm == "impedance" else "position"

    @property
    def device(self) -> LokomatDevice:
        """The device half: hardware, controller and gains, the controller's model, the control period."""
        return LokomatDevice(self.hardware, self.controller_kind, self.position_gains, self.impedance_gains,
                             self.model_rule, self.sample_time_s, self.velocity_filter_hz, self.blend_fraction)

    @property
    def scenario(self) -> LokomatScenario:
        """The simulated world and the protocol: patient, sensors, treadmill, seed, strides."""
        return LokomatScenario(self.patient, self.noise, self.treadmill, self.seed, self.strides, self.stride_period_s,
                               self.baseline_strides, self.substeps, self.record_every)

    def to_mapping(self) -> dict:
        """The resolved scenario in the TOML files' structure (:mod:`cogait.cli.scenario` reads it back): the
        controller and adaptation settings in force, every field that applies to them, none that does not (the
        other controller's gains, the other coupling's springs, the settings of another law or optimiser)."""
        config = {"controller": self.controller_kind}
        skip = {"controller", "adaptation", "patient"}
        if self.controller_kind == "position":
            skip.add("impedance_gains")
        else:
            skip.add("position_gains")
        if self.estimator != "double_moving_average":
            skip |= {"estimator_window", "estimator_forgetting"}
        config |= to_mapping(self, frozenset(skip))
        for segment in ("thigh", "shank"):  # adjusted to the patient's: not a setting (LokomatHardware)
            del config["hardware"]["orthosis"][segment]["length_m"]
        config["patient"] = to_mapping(self.patient, self.patient.unused_fields())
        if self.algorithm != "none":
            config["adaptation"] = adaptation_mapping(self.algorithm, self.adaptation_settings())
        return {key: config[key] for key in (f.name for f in fields(self)) if key in config}

    def adaptation_settings(self) -> AdaptationSettings:
        """The adaptation settings in force (the per-algorithm default when none were given)."""
        return self.adaptation if self.adaptation is not None else default_adaptation(self.algorithm, self.estimator)


def default_adaptation(algorithm: str, estimator: str = "compensated_baseline") -> AdaptationSettings:
    """cogait's defaults: Levenberg-Marquardt, and per law the models and extent w that converge.

    inverse: per-joint quasi-static torque model, w = 0.075; direct: closed-loop acceleration model,
    w = 3 for a and c, per-joint quasi-static offsets with w = 0.075; impedance: w = 0.6. Each w keeps
    the stride-to-stride loop gain w K_patient / K_model inside (0, 2) for patients up to three times
    the default stiffness (tests/test_robustness.py).

    With the seed's double moving average the inverse and direct laws get w = 0.04 (direct: 0.75 for
    a and c): that estimator reads a *change* of the measured torque over its window, so the loop runs
    through a delay of several strides and needs less gain (with the other w a2 and d2 swing between
    their bounds).
    """
    delayed = estimator == "double_moving_average"
    if algorithm == "inverse":
        return AdaptationSettings(extent_w=0.04 if delayed else 0.075, torque_model="quasi_static_per_joint")
    if algorithm == "direct":
        return AdaptationSettings(extent_w=0.75 if delayed else 3.0, offset_extent_w=0.04 if delayed else 0.075,
                                  torque_model="quasi_static_per_joint", acceleration_model="closed_loop")
    return AdaptationSettings(extent_w=0.6)


def adaptation_mapping(algorithm: str, settings: AdaptationSettings) -> dict:
    """The settings' mapping with only what ``algorithm`` and its optimiser use (the direct law's offset w
    resolved)."""
    skip = set()
    if algorithm != "direct":
        skip |= {"acceleration_model", "offset_extent_w"}
    if algorithm == "impedance":
        skip.add("torque_model")
    if settings.optimiser == "levenberg_marquardt":
        skip |= {"step_scale", "step_decay"}
    else:
        skip.add("damping0")
    out = to_mapping(settings, frozenset(skip))
    if algorithm == "direct" and settings.offset_extent_w is None:
        out["offset_extent_w"] = settings.extent_w
    return out


SEED_EXTENT_W = {"inverse": 0.1, "direct": 0.08, "impedance": 1.0}


def seed_adaptation(algorithm: str) -> AdaptationSettings:
    """The seed's method: eqs. (7) and (12) as printed, steepest descent K = 10, q = 0.8, first step 0.5.

    The seed prints neither w nor the first step size eta_0 (cogait's steepest descent scales it by the
    cost's curvature, step_scale 0.5). Each law's w is the largest of 0.1, 0.09, 0.08, ... for which,
    closed loop with the seed's double moving average and a patient pushing at its joints, no Table I
    trial's hip or knee error grows by more than 5 % (a stability rule, blind to the paper's numbers):
    0.1 for the inverse law, 0.08 for the direct law (at 0.09 one knee grows by 17 %, at 0.1 by 178 %,
    the estimator's delay loop going unstable); 1 is the impedance law's natural value. With the patient
    at the braces some knees move away at any w from 0.04 to 0.1: that is the braces' cross-coupling
    (README), not the loop's stability.
    """
    return AdaptationSettings(extent_w=SEED_EXTENT_W.get(algorithm, 1.0), optimiser="steepest_descent",
                              iterations=10, step_scale=0.5, step_decay=0.8)


