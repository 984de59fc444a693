"""A simulated Lokomat trial's packed arrays, built once from its config, and the backends that run its strides.

:class:`LokomatTrial` is the trial's read-only model (MuJoCo's MjModel): the true legs, drives, friction,
patient and treadmill of the simulated world, the controller's gains and model, the sensors' noise, and
the initial state. The backends run one stride each (:class:`cogait.devices.stride_loop.StrideBackend`):

- :class:`FusedBackend`, the fused kernel (:mod:`cogait.devices.lokomat._fast`), the default;
- :class:`CompositionBackend`, the per-sample composition (:mod:`composition`), compiled per stride;
- :class:`DeviceBackend`, the :class:`~cogait.devices.lokomat.device.SimulatedLokomat` device and its
  controller stepped one control period at a time from Python, as the real-time loop drives a device.

All three draw the same noise and bias and give the same trial (tests/test_fast_kernel.py).
"""

from __future__ import annotations

import dataclasses
import math
import os
from fractions import Fraction
from functools import cached_property

import numpy as np

from cogait.adaptation.jezernik2004.parameterisation import A_INDEX, C_INDEX, D_INDEX
from cogait.adaptation.jezernik2004.reference_torque import contact_torque, model_torque
from cogait.body.anthropometry import Person, leg_segments, scattered, seed_rule_leg_segments
from cogait.body.segments import LegSegments
from cogait.control.velocity_filter import filter_pole
from cogait.devices.lokomat.channels import (
    ACTIVE_TORQUE,
    ANGLE,
    CONTROLLER,
    CONTROLLER_STATE,
    MEASURED_TORQUE,
    PLANT_STATE,
    REFERENCE,
    SAMPLES,
    SENSOR_NOISE,
    SENSOR_STATE,
    ControllerModel,
    Sensors,
    World,
)
from cogait.devices.lokomat.config import LokomatConfig, LokomatDevice
from cogait.devices.lokomat.reference import stride_samples
from cogait.devices.stride_loop import Stride, StrideChannels, phase_bins
from cogait.errors import ConfigError
from cogait.gait.nominal import NominalGait, fourier_series
from cogait.gait.phase_table import phase_table_of
from cogait.models import noise
from cogait.patient.stance_load import ground_force
from cogait.units import RAD_PER_DEG


def _physical_memory_bytes() -> int:
    """This machine's physical memory [bytes], 0 where the system does not say."""
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 0


#: the stride loop's view of the samples: both legs share one reference, the left half a stride on
CHANNELS = StrideChannels(SAMPLES, MEASURED_TORQUE, ACTIVE_TORQUE, (Fraction(0), Fraction(1, 2)), angle=ANGLE,
                          reference=REFERENCE)


def fit_orthosis(device: LokomatDevice, patient: LegSegments) -> LegSegments:
    """The orthosis segments adjusted to the patient's segment lengths (as the Lokomat is)."""
    o = device.hardware.orthosis
    return LegSegments(dataclasses.replace(o.thigh, length_m=patient.thigh.length_m),
                       dataclasses.replace(o.shank, length_m=patient.shank.length_m), o.gravity_m_s2)


def controller_model(device: LokomatDevice, person: Person) -> LegSegments:
    """The controller's orthosis + passive patient model (PAT+ORT, section II-B) for the patient's height and
    mass, as a therapist enters them."""
    patient = seed_rule_leg_segments(person) if device.model_rule == "seed" else leg_segments(person)
    return fit_orthosis(device, patient).combined_with(patient)


def controller_gains(device: LokomatDevice) -> np.ndarray:
    """The controller's gains (2 joints, CONTROLLER): PD, impedance, feedforward and the velocity filter."""
    pd, imp = device.position_gains, device.impedance_gains
    alpha = filter_pole(device.velocity_filter_hz, device.sample_time_s)
    rows = [CONTROLLER.pack(kp=kp, kd=kd, stiffness=k, damping=d, force_kp=imp.force_kp, force_ki=imp.force_ki_per_s,
                            feedforward=float(imp.model_feedforward), velocity_alpha=alpha)
            for kp, kd, k, d in ((pd.hip_kp_a_per_rad, pd.hip_kd_a_s_per_rad, imp.hip_stiffness_nm_per_rad,
                                  imp.hip_damping_nm_s_per_rad),
                                 (pd.knee_kp_a_per_rad, pd.knee_kd_a_s_per_rad, imp.knee_stiffness_nm_per_rad,
                                  imp.knee_damping_nm_s_per_rad))]
    return np.stack(rows)


class ForceSensorBias:
    """The four force sensors' bias [N] (legs x hip/knee), stride by stride: a tare residual, then a random
    walk (:class:`~cogait.devices.lokomat.scenario.SensorNoise`), from its own stream of the trial's seed so
    that it leaves every other draw of the trial as it was."""

    def __init__(self, noise_config, seed: int):
        self._drift = noise_config.force_drift_n_per_sqrt_min
        self._rng = np.random.default_rng([seed, 1])
        self._offset = noise_config.force_offset_sd_n * self._rng.standard_normal((2, 2))

    def step(self, duration_s: float) -> np.ndarray:
        """The bias over the next stride, of ``duration_s`` [s]; by the stride after it has walked that long."""
        bias = self._offset
        if self._drift > 0.0:
            self._offset = bias + self._drift * math.sqrt(duration_s / 60.0) * self._rng.standard_normal((2, 2))
        return bias


class LokomatTrial:
    """The packed, read-only arrays of one trial, and the stride bookkeeping every backend shares.

    The world's arrays come from the config's :attr:`~LokomatConfig.scenario` (the true patient legs, the
    treadmill, the noise) and the device's hardware; the controller's from its :attr:`~LokomatConfig.device`
    alone and what a therapist enters (the patient's height and mass, the treadmill's unloading).
    """

    def __init__(self, config: LokomatConfig):
        self.config = config
        device, scenario = config.device, config.scenario
        self.device, self.scenario = device, scenario
        rng = np.random.default_rng(scenario.seed)
        self.gait = NominalGait(scenario.stride_period_s)
        self.table = phase_table_of(self.gait)
        self.dt = device.sample_time_s
        hw, patient = device.hardware, scenario.patient
        nominal = leg_segments(patient.person, patient.segment_table)
        patient_legs = [scattered(nominal, rng, patient.segment_scatter) for _ in range(2)]
        self.model_leg = controller_model(device, patient.person).pack()
        drives = np.stack([hw.hip_drive.pack(), hw.knee_drive.pack()])
        treadmill = scenario.treadmill.pack(patient.person.body_mass_kg, hw.orthosis.gravity_m_s2)
        self.world = World(legs=np.stack([fit_orthosis(device, leg).combined_with(leg).pack() for leg in patient_legs]),
                           drives=drives, friction=np.stack([hw.hip_friction.pack(), hw.knee_friction.pack()]),
                           patient=patient.pack(self.gait.stride_period_s), treadmill=treadmill)
        self.controller = ControllerModel(gains=controller_gains(device), model_leg=self.model_leg,
                                          model_drives=drives.copy(), model_treadmill=treadmill.copy())
        sigma = SENSOR_NOISE.pack(angle=scenario.noise.angle_sd_deg * RAD_PER_DEG, force=scenario.noise.force_sd_n)
        self.sensors = Sensors(sigma=sigma, noise_table=noise.normal_table(), noise_key=noise.trial_key(rng))
        self.impedance = device.controller == "impedance"
        self.force_bias = ForceSensorBias(scenario.noise, scenario.seed)
        c_high = max(1.0, config.adaptation_settings().bounds.shared_period_range()[1])
        #: the most samples a stride can take
        self.max_samples = int(round(c_high * self.gait.stride_period_s / self.dt)) + 2

    def samples_in(self, params: np.ndarray) -> int:
        """The samples of a stride under the parameter set ``params``: its period c T, in whole samples."""
        return stride_samples(params, self.gait.stride_period_s, self.dt)

    def blend_samples(self, n: int) -> int:
        """The samples over which a stride of n samples blends in its parameters' update."""
        return max(1, int(self.device.blend_fraction * n))

    def stride_inputs(self, stride: int, params: np.ndarray) -> tuple[int, int, bool, np.ndarray]:
        """What every backend needs to run stride ``stride`` under ``params``: its samples, the samples its update
        is blended over, whether the patient acts, and the force sensors' bias (legs, joints) [N] over it (which
        walks on: call once per stride)."""
        n = self.samples_in(params)
        return n, self.blend_samples(n), stride >= self.scenario.patient.onset_stride, self.force_bias.step(n * self.dt)

    def max_record_rows(self) -> int:
        """The record's rows over the whole trial, at most."""
        return self.scenario.strides * (self.max_samples // self.scenario.record_every + 2)

    def check_record_memory(self) -> None:
        """Refuse (ConfigError on record_every) a record that would take more than half of this machine's memory."""
        need = self.max_record_rows() * (1 + SAMPLES.size) * 8
        have = _physical_memory_bytes()
        if have and need > have // 2:
            least = math.ceil(self.scenario.record_every * need / (have // 2))
            raise ConfigError("record_every", self.scenario.record_every,
                              f">= {least} for {self.scenario.strides} strides: the record would take "
                              f"{need / 2**30:.1f} GiB of this machine's {have / 2**30:.1f} GiB (or run fewer "
                              "strides, or no record: simulate(..., record=False), as the CLI does)", "samples")

    def initial_state(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(plant, controller, sensor) states with both legs on the reference of eq. (5) ``params`` at their
        heel-strike phases (right 0, left half a stride), the controller's filters settled on it."""
        plant = PLANT_STATE.zeros(2, 2)
        control = CONTROLLER_STATE.zeros(2, 2)
        coefficients = self.gait.pack()
        for leg in range(2):
            t = 0.5 * leg * self.gait.stride_period_s * params[C_INDEX[0]]
            for j in range(2):
                a, c, d = params[A_INDEX[j]], params[C_INDEX[j]], params[D_INDEX[j]]
                period = c * self.gait.stride_period_s
                f, df, _, _ = fourier_series(t / period, coefficients[j])
                plant[leg, j, PLANT_STATE.ix.angle] = control[leg, j, CONTROLLER_STATE.ix.previous_angle] = a * f + d
                plant[leg, j, PLANT_STATE.ix.velocity] = control[leg, j, CONTROLLER_STATE.ix.velocity] = a * df / period
        return plant, control, SENSOR_STATE.zeros(2, 2)

    @cached_property
    def _bin_forces(self) -> np.ndarray | None:
        """The treadmill's ankle force (n_bins, (F_x, F_z)) [N] at each phase bin's centre, as each leg sees it in
        its own phase (the bins are in each leg's phase); None when the treadmill is off."""
        if not self.scenario.treadmill.enabled:
            return None
        n_bins = self.config.phase_bins
        treadmill = self.controller.model_treadmill
        return np.array([ground_force((b + 0.5) / n_bins, treadmill) for b in range(n_bins)])

    def expected_torque(self, params: np.ndarray, times: np.ndarray) -> np.ndarray:
        """What the controller's model expects the drives to carry along the reference at ``times`` [s]: its
        inverse dynamics (eq. 3), less the treadmill load's J^T F (eq. 4: the drives carry it too)."""
        period = self.gait.stride_period_s
        torque = model_torque(times, params, self.table, period, self.model_leg, 1.0)
        if self._bin_forces is not None:
            torque = torque - contact_torque(times, params, self.table, period, self.model_leg, self._bin_forces)
        return torque

    def divergence_advice(self) -> str:
        """What to change when the simulated leg diverges."""
        if self.scenario.treadmill.enabled:
            return "lower the treadmill load (raise treadmill.body_weight_unloading) or stiffen the controller"
        return "check the controller gains and the sample time"


class _SampleBackend:
    """What the sample-producing backends share: the state, the sample count and the stride's buffer."""

    def __init__(self, trial: LokomatTrial, params0: np.ndarray):
        self.trial = trial
        self.plant, self.control_state, self.sensor_state = trial.initial_state(params0)
        self.k0 = 0
        self._samples = SAMPLES.empty(trial.max_samples)
        self._substeps = trial.scenario.substeps

    def _done(self, n: int) -> Stride:
        self.k0 += n
        return Stride(n * self.trial.dt, samples=self._samples[:n])


class FusedBackend(_SampleBackend):
    """Strides by the fused kernel, with each stride length's profile filled once; the kernel bins each stride
    as it runs it (the stride loop records its samples)."""

    def __init__(self, trial: LokomatTrial, params0: np.ndarray):
        from cogait.devices.lokomat._fast.patient import patient_springs
        from cogait.devices.lokomat._fast.profile import StrideProfiles

        super().__init__(trial, params0)
        self._profiles = StrideProfiles(trial.dt, trial.table, trial.world.patient, trial.world.treadmill)
        self._springs = patient_springs(trial.world.patient, trial.world.legs)
        # plain tuples, which numba types in C on each call (the kernel names their fields again)
        self._world, self._controller, self._sensors = tuple(trial.world), tuple(trial.controller), tuple(trial.sensors)
        self._torque_profile = np.empty((trial.config.phase_bins, 2))
        self._active_rms = np.empty(2)
        self._tables: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}  # n -> profile, bins, counts

    def run_stride(self, stride: int, previous: np.ndarray, params: np.ndarray) -> Stride:
        from cogait.devices.lokomat._fast.kernel import run_stride

        t = self.trial
        n, blend_n, active, bias = t.stride_inputs(stride, params)
        tables = self._tables.get(n)
        if tables is None:  # a trial visits few stride lengths
            tables = self._tables[n] = (self._profiles(n), *phase_bins(n, self._torque_profile.shape[0],
                                                                       CHANNELS.limb_phase))
        profile, bins, counts = tables
        run_stride(t.impedance, n, t.dt, self._substeps, blend_n, previous, params, profile, self._world,
                   self._springs, self._controller, self._sensors, bias, active, self.plant, self.control_state,
                   self.sensor_state, self.k0, self._samples, bins, counts, self._torque_profile, self._active_rms)
        stride_out = self._done(n)
        stride_out.profile, stride_out.active_rms = self._torque_profile, self._active_rms
        return stride_out


class CompositionBackend(_SampleBackend):
    """Strides by the compiled per-sample composition, each until the right heel strike."""

    def run_stride(self, stride: int, previous: np.ndarray, params: np.ndarray) -> Stride:
        from cogait.devices.lokomat.composition import run_stride

        t = self.trial
        n, blend_n, active, bias = t.stride_inputs(stride, params)
        ran = run_stride(t.impedance, n, t.max_samples, t.dt, self._substeps, blend_n, previous, params, t.table,
                         t.world, t.controller, t.sensors, bias, active, self.plant, self.control_state,
                         self.sensor_state, self.k0, self._samples)
        return self._done(ran)


class DeviceBackend:
    """Strides of the simulated device and its controller, stepped one control period at a time from Python:
    read the sensors, command, write the command, step (what a real-time loop does with any device)."""

    def __init__(self, trial: LokomatTrial, params0: np.ndarray):
        from cogait.devices.lokomat.device import LokomatController, SimulatedLokomat

        self.trial = trial
        self.device = SimulatedLokomat(trial, params0)
        self.controller = LokomatController(trial, self.device.controller_start())
        self.device.enable()
        self._samples = SAMPLES.empty(trial.max_samples)

    def run_stride(self, stride: int, previous: np.ndarray, params: np.ndarray) -> Stride:
        t = self.trial
        n, blend_n, active, bias = t.stride_inputs(stride, params)
        self.device.start_stride(n, active, bias)
        self.controller.start_stride(n, blend_n, previous, params)
        k = 0
        while not self.controller.heel_strike() and k < t.max_samples:
            sensors = self.device.read_sensors()
            self.device.write_command(self.controller.command(sensors))
            self.device.step()
            self.device.sample_channels(sensors, self.controller.reference, self._samples[k])
            k += 1
        return Stride(k * t.dt, samples=self._samples[:k])
