"""The simulated Lokomat as the real-time session drives it (:class:`cogait.runtime.session.Session`).

One control period at a time: the device (:class:`~cogait.devices.lokomat.device.SimulatedLokomat`) and its
controller (:class:`~cogait.devices.lokomat.device.LokomatController`) as the offline ``DeviceBackend`` steps them,
plus what the session needs around them: the stride's start and end, a compliant version of the command, the safe
state's compliant hold and brake, the gains the operator may change, and the adaptation (estimator and law) that
the session's worker runs between strides.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cogait.adaptation.jezernik2004.bounds import ParameterBounds
from cogait.adaptation.jezernik2004.coupling import angle_extremes, couple
from cogait.adaptation.jezernik2004.parameterisation import (
    A_LIMITS,
    C_INDEX,
    C_LIMITS,
    D_LIMITS_DEG,
    PARAM_NAMES,
    TrajectoryParams,
)
from cogait.devices.lokomat.actuator import torque_to_current
from cogait.devices.lokomat.channels import CONTROLLER, SAMPLES
from cogait.devices.lokomat.config import ALGORITHMS, LokomatConfig
from cogait.devices.lokomat.device import LokomatController, SimulatedLokomat
from cogait.devices.lokomat.simulate import build_law
from cogait.devices.lokomat.trial import CHANNELS, LokomatTrial
from cogait.devices.stride_loop import bin_times
from cogait.estimation.active_torque import make_estimator
from cogait.models.drive import DRIVE
from cogait.models.two_link import inverse_dynamics
from cogait.patient.virtual_patient import PATIENT
from cogait.units import RAD_PER_DEG

#: the safe state's hold: the position PD at its full gains on the posture the fault found, with the controller's
#: model carrying gravity (a fifth of the gains, the earlier hold, let the legs sag 1-9 deg before the brakes)
HOLD_GAIN_SHARE = 1.0
#: compliant mode: the share of the controller's feedback gains the drives still give
COMPLIANT_SHARE = 0.3
#: the simulated patient's wanted offsets d of eq. (5), hip and knee, which a rehearsed spasm moves
_WANTED_OFFSETS = [PATIENT.ix.desired_hip_d, PATIENT.ix.desired_knee_d]
#: the CONTROLLER fields compliant mode scales: the PD's gains (eq. 2), the impedance's stiffness and damping
#: (eq. 17; its model feedforward and force loop kept)
_FEEDBACK = [CONTROLLER.names.index(name) for name in ("kp", "kd", "stiffness", "damping")]
#: the drive command's change per period is rate-limited to SLEW_A_PER_CYCLE [A] (the PD on the noisy
#: potentiometers changes it by up to 9.6 A a period walking, measured, so the limit is loose: it removes jumps
#: across the whole range, such as a gain's step)
SLEW_A_PER_CYCLE = 12.0
#: the simulated drives' watchdog: no fresh command for this long and they take the torque off and brake [s]
#: (a CiA 402 drive's heartbeat consumer time is of this order; the loop's stall limit, 30 ms, comes first)
WATCHDOG_S = 0.05

#: runtime-settable controller gains: key -> (joint, CONTROLLER field, unit, low, high). The ranges are what the
#: drives can hold: an impedance stiffness at which a 10 deg deviation stays inside the torque cap (170 / 110 N m),
#: PD gains from a quarter to twice the defaults (250 / 180 A/rad: at twice, 1.2 deg of error saturates the
#: drive), damping at least a tenth of the default (none lets the impedance ring); within them a change is ramped
#: over the session's GAIN_RAMP_S, never a step
GAIN_KEYS = {
    "gains.hip_kp": (0, "kp", "A/rad", 62.5, 500.0),
    "gains.hip_kd": (0, "kd", "A s/rad", 0.58, 11.6),
    "gains.knee_kp": (1, "kp", "A/rad", 45.0, 360.0),
    "gains.knee_kd": (1, "kd", "A s/rad", 0.4, 8.0),
    "gains.hip_stiffness": (0, "stiffness", "N m/rad", 40.0, 970.0),
    "gains.hip_damping": (0, "damping", "N m s/rad", 2.0, 100.0),
    "gains.knee_stiffness": (1, "stiffness", "N m/rad", 25.0, 630.0),
    "gains.knee_damping": (1, "damping", "N m s/rad", 1.0, 60.0),
}


class LokomatRuntime:
    """The simulated Lokomat of ``config`` for the real-time session (legs x joints = 2 x 2)."""

    name = "lokomat"
    channels = CHANNELS
    samples = SAMPLES
    param_names = PARAM_NAMES
    gain_keys = GAIN_KEYS
    compliant_share = COMPLIANT_SHARE
    algorithms = ALGORITHMS

    @staticmethod
    def param_limits(name: str) -> tuple[float, float, str, float]:
        """What the therapist's range of parameter ``name`` may span: (low, high, unit, the unit in the
        parameter's own: radians per degree for d)."""
        if name[0] == "d":
            return (*D_LIMITS_DEG, "deg", RAD_PER_DEG)
        return (*(A_LIMITS if name[0] == "a" else C_LIMITS), "", 1.0)

    def __init__(self, config: LokomatConfig):
        self.config = config
        self.trial = LokomatTrial(config)
        self.dt = self.trial.dt
        self.n_bins = config.phase_bins
        self.params0 = TrajectoryParams().pack()
        self.device = SimulatedLokomat(self.trial, self.params0)
        self.device.brake()  # standing still until the session starts
        self.controller = LokomatController(self.trial, self.device.controller_start())
        self.max_samples = self.trial.max_samples
        #: what the adaptation worker needs of the device: the controller model's expected torque along a
        #: reference, and the stride from which the law adapts
        self.expected_torque = self.trial.expected_torque
        self.adapt_from = config.baseline_strides
        #: the stride from which the simulated patient acts (its onset): before it, its legs pull on nothing
        self.patient_acts_from = config.patient.onset_stride
        #: after a compliant spell, the feedback gains come back along a ramp over the session's rejoin_s rather than
        #: at once: under PD, whose compliant mode is a share of the whole command, the legs sag 5-8 deg in a spell,
        #: and the whole gains at once pulled them back in a jerk (INTERACTION_PERSISTS at 4 of 8 gait phases after
        #: a spasm; with the ramp none). Not under the impedance: its feedforward keeps the legs on the reference
        #: through the spell (8 of 8 walk on either way), and its force loop, kept whole, would go on yielding the
        #: legs to a torque reading that lies while the stiffness came back (ROM_EXCEEDED, not PERSISTS)
        self.rejoins_gradually = config.controller_kind == "position"
        self._k = 0
        self._hold: np.ndarray | None = None
        #: what the drives follow now, recorded as the reference channels: the controller's reference while it
        #: commands, the homing's target, the safe state's held posture
        self._target = np.zeros((2, 2))
        self._current = np.zeros((2, 2))
        self._hold_feedforward = np.zeros((2, 2))
        self._watchdog = None
        self._wanted_offsets = self.trial.world.patient[_WANTED_OFFSETS].copy()
        drives = self.trial.world.drives
        #: the drives' motor current limits (joints,) [A]
        self.current_limit_a = drives[:, DRIVE.ix.current_limit].copy()
        self._extremes = angle_extremes(self.trial.table)
        #: the session rate-limits every drive command's change per period to this (joints,) [A]
        self.command_slew_a = np.full(2, SLEW_A_PER_CYCLE)
        #: the drives' watchdog: no fresh command for this long and they take the torque off and brake [s]
        self.watchdog_s = WATCHDOG_S

    # -- the stride ---------------------------------------------------------------------------------------
    def start_stride(self, stride: int, previous: np.ndarray, params: np.ndarray) -> None:
        """A right heel strike: the next stride follows ``params``, blended in from ``previous``."""
        n, blend_n, active, bias = self.trial.stride_inputs(stride, params)
        self.device.start_stride(n, active, bias)
        self.controller.start_stride(n, blend_n, previous, params)
        self._k = 0

    def heel_strike(self) -> bool:
        return self.controller.heel_strike() or self._k >= self.max_samples

    # -- one period ---------------------------------------------------------------------------------------
    def read(self) -> dict:
        return self.device.read_sensors()

    def command(self, sensors: dict, share: float = 1.0) -> np.ndarray:
        """The controller's command for ``sensors`` (legs, joints) [A]; the session checks it and :meth:`write` s
        it. Compliant mode (``share`` < 1) gives the feedback gains at that share (the impedance's stiffness and
        damping, the PD's gains) and keeps the impedance's model feedforward whole: the drives still carry the
        legs along the reference and yield to the patient by the lower stiffness (the Lokomat's guidance force
        turned down). Under PD, which has no feedforward, that is the same share of the whole command as before,
        and the session brings it back along a ramp after the spell (:attr:`rejoins_gradually`).
        A share of the impedance's whole command dropped the legs' weight with it: they fell 6-10 deg behind the
        reference in a 1 s spell, and the whole command at its end latched a fault at most gait phases."""
        if share == 1.0:
            current = self.controller.command(sensors)
        else:
            gains = self.trial.controller.gains
            kept = gains[:, _FEEDBACK].copy()
            gains[:, _FEEDBACK] *= share
            try:
                current = self.controller.command(sensors)
            finally:
                gains[:, _FEEDBACK] = kept
        self._target[:] = self.controller.reference
        self._hold = None
        return current

    def hold(self, sensors: dict, velocity: np.ndarray, posture: np.ndarray) -> np.ndarray:
        """The safe state's first part: the command [A] that holds ``posture`` (legs, joints) [rad], the one the
        fault found (``velocity`` [rad/s], the supervisor's estimate), the controller's model carrying the legs'
        weight."""
        if self._hold is None:
            self._hold = posture.copy()
            self._hold_feedforward = self._gravity_current(self._hold)
        command = self._position_control(HOLD_GAIN_SHARE, self._hold, 0.0, sensors["angle"], velocity) \
            + self._hold_feedforward
        return np.clip(command, -self.current_limit_a, self.current_limit_a)

    def _position_control(self, share: float, target, target_velocity, angle, velocity) -> np.ndarray:
        """The PD of eq. (2) at ``share`` of its gains toward ``target`` [rad] moving at ``target_velocity``
        [rad/s], without the model's feedforward [A]."""
        gains = self.trial.controller.gains
        self._target[:] = target
        self._current[:] = share * (gains[:, CONTROLLER.ix.kp] * (target - angle)
                                    + gains[:, CONTROLLER.ix.kd] * (target_velocity - velocity))
        # the amplifier gives no more than its limit: asking more would only trip the session's command check
        np.clip(self._current, -self.current_limit_a, self.current_limit_a, out=self._current)
        return self._current

    def _gravity_current(self, angle: np.ndarray) -> np.ndarray:
        """The currents (legs, joints) [A] whose drive torques carry the controller's model of the legs standing
        still at ``angle`` [rad] (its gravity, eq. 3 at rest)."""
        torque = self.model_torque(angle)
        drives = self.trial.controller.model_drives
        return np.array([[torque_to_current(torque[leg, j], angle[leg, j], 0.0, 0.0, drives[j]) for j in range(2)]
                         for leg in range(2)])

    def model_torque(self, angle: np.ndarray) -> np.ndarray:
        """What the controller's model expects the drives to carry holding the legs still at ``angle`` (legs,
        joints) [rad]: its gravity (eq. 3 at rest) [N m]; the homing's moves are slow enough that their inertia
        is a fraction of a newton-metre."""
        leg = self.trial.model_leg
        return np.array([inverse_dynamics(angle[i, 0], angle[i, 1], 0.0, 0.0, 0.0, 0.0, leg) for i in range(2)])

    def expected_profile(self, params: np.ndarray) -> tuple[np.ndarray, int]:
        """A stride's torque profile (phase bins, joints) [N m] as the controller's model expects it on ``params``,
        and the stride's samples: what the first stride's interaction is measured against, before a stride has
        been walked."""
        n = self.trial.samples_in(params)
        return self.expected_torque(params, bin_times(self.n_bins, n * self.dt)), n

    def hold_in_range(self, params: np.ndarray) -> np.ndarray:
        """``params`` with the reference's extremes held inside the law's range of motion (and the shared
        period), as the law holds its own fits (eq. 5's a, d: :func:`couple`)."""
        return couple(params, self.config.adaptation_settings(), self._extremes)

    def arm_watchdog(self, link) -> None:
        """Arm the drives' watchdog on ``link`` (``fed()`` on each command written, ``tripped`` once it has cut the
        torque): a real driver arms its amplifier's own; the simulated drives' runs outside the loop's process."""
        self._watchdog = link

    def write(self, command: np.ndarray) -> None:
        """Hold ``command`` (legs, joints) [A] over the next period (the session checked it)."""
        self.device.write_command(command)
        if self._watchdog is not None:
            self._watchdog.fed()

    def brake(self) -> None:
        self.device.brake()

    # -- a walk's start -----------------------------------------------------------------------------------
    def start_posture(self, params: np.ndarray) -> np.ndarray:
        """The joint angles (legs, joints) [rad] at which a walk on ``params`` starts."""
        return self.device.start_posture(params)

    def stand(self) -> None:
        """Enable the drives with the patient standing, passive, the harness carrying the weight (the homing)."""
        self._hold = None
        self._target[:] = self.read()["angle"]
        self.device.stand()

    def home(self, sensors: dict, target: np.ndarray, target_velocity: np.ndarray,
             velocity: np.ndarray) -> np.ndarray:
        """One period's command [A] of the homing: the PD of eq. (2) at its full gains along the move's ``target``
        [rad] and ``target_velocity`` [rad/s] (``velocity``: the supervisor's estimate)."""
        return self._position_control(1.0, target, target_velocity, sensors["angle"], velocity)

    def begin(self, params: np.ndarray, placed: bool) -> None:
        """Start a walk on ``params`` from the right heel strike, the drives enabled. ``placed``: the simulated
        patient is put there, walking (as after a run-in, the offline trial's start: the legs stood on the start
        posture already); else the legs start still from where the homing brought them."""
        if placed:
            self.controller = LokomatController(self.trial, self.device.place(params))
        else:
            self.controller = LokomatController.at_rest(self.trial, self.read()["angle"])
        self._hold = None
        self.device.enable()

    @property
    def reference(self) -> np.ndarray:
        """What the drives follow now (legs, joints) [rad]: the controller's reference, the homing's move or the
        safe state's held posture, as of the last command."""
        return self._target

    @property
    def braked(self) -> bool:
        return self.device.braked

    def offset_patient(self, hip_rad: float, knee_rad: float) -> None:
        """A spasm rehearsed on the simulated patient (:mod:`cogait.runtime.injector`'s ``spasm``): both legs
        pull toward a posture this far [rad] from the gait they want (eq. 5's offsets d moved), through the
        patient's own spring-dampers; (0, 0) ends it."""
        patient = self.trial.world.patient
        patient[_WANTED_OFFSETS] = self._wanted_offsets + np.array([hip_rad, knee_rad])

    def step(self, sensors: dict, row: np.ndarray) -> None:
        """One period of the world; the period's SAMPLES row into ``row``. Drives whose watchdog tripped are off
        and braked before the period begins, as the amplifier itself would have done."""
        if self._watchdog is not None and self._watchdog.tripped and not self.device.braked:
            self.device.brake()
        self.device.step()
        self.device.sample_channels(sensors, self._target, row)
        self._k += 1

    # -- what the operator may change ---------------------------------------------------------------------
    def set_gain(self, key: str, value: float) -> None:
        joint, field, _, _, _ = GAIN_KEYS[key]
        self.trial.controller.gains[joint, CONTROLLER.names.index(field)] = value  # read by the next cycle

    def gain(self, key: str) -> float:
        joint, field, _, _, _ = GAIN_KEYS[key]
        return float(self.trial.controller.gains[joint, CONTROLLER.names.index(field)])

    def shortest_stride_cycles(self, bounds) -> int:
        """The fewest cycles a stride can take within ``bounds`` (the session's AdaptationBounds, as the page has
        set them): its period c T at the lowest c the hip may take (the stride's period is the hip's)."""
        return max(1, int(bounds.lower[C_INDEX[0]] * self.trial.gait.stride_period_s / self.dt))

    def default_bounds(self):
        """The therapist's range (the adaptation settings' a/c/d boxes) and a largest change per stride of 0.05
        in a and c and 2 deg in d."""
        from cogait.runtime.session import AdaptationBounds

        lower, upper = self.config.adaptation_settings().bounds.arrays()
        step = np.array([0.05, 0.05, 2.0 * RAD_PER_DEG] * 2)
        return AdaptationBounds(lower.copy(), upper.copy(), step)

    def make_adaptation(self, algorithm: str, extent: float | None = None, bounds=None):
        """(estimator, law) for ``algorithm`` at extent w (None: the config's) within the therapist's ``bounds``
        (an AdaptationBounds; None: the config's); the law None for 'none'. A ConfigError for bounds the law
        cannot hold (ranges of c that do not overlap, a range of motion they would leave)."""
        config = self.config
        if algorithm != config.algorithm:
            config = dataclasses.replace(config, algorithm=algorithm, adaptation=None)
        settings = config.adaptation_settings()
        if extent is not None and algorithm != "none":
            settings = dataclasses.replace(settings, extent_w=extent)
        if bounds is not None:
            settings = dataclasses.replace(settings, bounds=_parameter_bounds(settings.bounds, bounds))
        if settings != config.adaptation_settings():
            config = dataclasses.replace(config, adaptation=settings)
        estimator = make_estimator(config.estimator, config.baseline_strides, config.estimator_window,
                                   config.estimator_forgetting)
        return estimator, build_law(config, self.trial.gait, self.trial.model_leg)


def _parameter_bounds(base: ParameterBounds, bounds) -> ParameterBounds:
    """``base`` (the law's ranges) with the parameter boxes of the session's ``bounds`` (PARAM_NAMES order, d in
    rad), its ranges of motion kept."""
    lo, hi = bounds.lower, bounds.upper
    box = {name: (float(lo[i]), float(hi[i])) for i, name in enumerate(("hip_a", "hip_c", "hip_d_deg", "knee_a",
                                                                         "knee_c", "knee_d_deg"))}
    for name in ("hip_d_deg", "knee_d_deg"):
        box[name] = (box[name][0] / RAD_PER_DEG, box[name][1] / RAD_PER_DEG)
    return dataclasses.replace(base, **box)
