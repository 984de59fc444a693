"""The simulated world a Lokomat walks in, and the trial's protocol: the virtual patient, the sensors' noise and
bias, the treadmill load, the random seed, the strides and their period, the plant's integration, the record.

Nothing here is the device's: a real orthosis would meet a real patient, real sensors and a real treadmill.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from cogait.errors import check_integer, check_nonnegative, check_range
from cogait.patient.stance_load import PrescribedStanceLoad
from cogait.patient.virtual_patient import VirtualPatient


@dataclass(frozen=True)
class SensorNoise:
    """1-sigma white noise on potentiometer angles [deg] and drive force sensors [N], and the force
    sensors' bias.

    A load cell's zero is tared before the trial but not exactly, and it wanders (temperature, creep):
    each force sensor starts at an offset drawn with ``force_offset_sd_n`` [N] and random-walks by
    ``force_drift_n_per_sqrt_min`` [N per square root of a minute], one step per stride. Both are off by
    default; they are the "bias torque terms" against which the seed found its double moving average
    the most robust estimator (section II-D).
    """

    angle_sd_deg: float = 0.05
    force_sd_n: float = 5.0
    force_offset_sd_n: float = 0.0
    force_drift_n_per_sqrt_min: float = 0.0

    def __post_init__(self):
        check_nonnegative("angle_sd_deg", self.angle_sd_deg, "deg")
        check_nonnegative("force_sd_n", self.force_sd_n, "N")
        check_range("force_offset_sd_n", self.force_offset_sd_n, 0.0, 1000.0, "N")
        check_range("force_drift_n_per_sqrt_min", self.force_drift_n_per_sqrt_min, 0.0, 1000.0, "N/sqrt(min)")


@dataclass(frozen=True)
class LokomatScenario:
    """The patient, the sensors, the treadmill and the seed of the simulated world; the protocol's ``strides`` of the
    nominal ``stride_period_s`` [s], the first ``baseline_strides`` without adaptation; the plant's ``substeps`` per
    control period; a record row every ``record_every`` samples."""

    patient: VirtualPatient = field(default_factory=VirtualPatient)
    noise: SensorNoise = field(default_factory=SensorNoise)
    treadmill: PrescribedStanceLoad = field(default_factory=PrescribedStanceLoad)
    seed: int = 0
    strides: int = 100
    stride_period_s: float = 2.0
    baseline_strides: int = 30
    substeps: int = 1
    record_every: int = 10

    def __post_init__(self):
        check_integer("seed", self.seed, 0, 2**63 - 1)
        check_integer("strides", self.strides, 1, 100_000)
        check_range("stride_period_s", self.stride_period_s, 0.5, 10.0, "s")
        check_integer("baseline_strides", self.baseline_strides, 1, 10_000)
        check_integer("substeps", self.substeps, 1, 100)
        check_integer("record_every", self.record_every, 1, 100_000)
