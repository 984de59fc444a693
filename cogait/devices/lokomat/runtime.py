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

from cogait.adaptation.jezernik2004.parameterisation import (
    A_LIMITS,
    C_LIMITS,
    D_LIMITS_DEG,
    PARAM_NAMES,
    TrajectoryParams,
)
from cogait.devices.lokomat.channels import CONTROLLER, SAMPLES
from cogait.devices.lokomat.config import ALGORITHMS, LokomatConfig
from cogait.devices.lokomat.device import LokomatController, SimulatedLokomat
from cogait.devices.lokomat.simulate import build_law
from cogait.devices.lokomat.trial import CHANNELS, LokomatTrial
from cogait.estimation.active_torque import make_estimator
from cogait.units import RAD_PER_DEG

#: the safe state's compliant hold: a fraction of the position gains, toward the posture the fault found
HOLD_GAIN_SHARE = 0.2
#: compliant mode: the share of the controller's command the drives still give
COMPLIANT_SHARE = 0.3

#: runtime-settable controller gains: key -> (joint, CONTROLLER field, unit, low, high)
GAIN_KEYS = {
    "gains.hip_kp": (0, "kp", "A/rad", 0.0, 1000.0),
    "gains.hip_kd": (0, "kd", "A s/rad", 0.0, 50.0),
    "gains.knee_kp": (1, "kp", "A/rad", 0.0, 1000.0),
    "gains.knee_kd": (1, "kd", "A s/rad", 0.0, 50.0),
    "gains.hip_stiffness": (0, "stiffness", "N m/rad", 1.0, 5000.0),
    "gains.hip_damping": (0, "damping", "N m s/rad", 0.0, 200.0),
    "gains.knee_stiffness": (1, "stiffness", "N m/rad", 1.0, 5000.0),
    "gains.knee_damping": (1, "damping", "N m s/rad", 0.0, 200.0),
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
        self._k = 0
        self._hold: np.ndarray | None = None
        #: what the drives follow now, recorded as the reference channels: the controller's reference while it
        #: commands, the homing's target, the safe state's held posture
        self._target = np.zeros((2, 2))
        self._current = np.zeros((2, 2))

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

    def command(self, sensors: dict, share: float = 1.0) -> None:
        """The controller's command for ``sensors``, the drives giving ``share`` of it (compliant mode < 1)."""
        current = self.controller.command(sensors)
        self.device.write_command(current if share == 1.0 else share * current)
        self._target[:] = self.controller.reference
        self._hold = None

    def hold(self, sensors: dict, velocity: np.ndarray) -> None:
        """The safe state's first part: a soft PD toward the posture at its start (``velocity`` [rad/s], the
        supervisor's estimate)."""
        if self._hold is None:
            self._hold = sensors["angle"].copy()
        self._position_control(HOLD_GAIN_SHARE, self._hold, 0.0, sensors["angle"], velocity)

    def _position_control(self, share: float, target, target_velocity, angle, velocity) -> None:
        """The PD of eq. (2) at ``share`` of its gains toward ``target`` [rad] moving at ``target_velocity``
        [rad/s], without the model's feedforward."""
        gains = self.trial.controller.gains
        self._target[:] = target
        self._current[:] = share * (gains[:, CONTROLLER.ix.kp] * (target - angle)
                                    + gains[:, CONTROLLER.ix.kd] * (target_velocity - velocity))
        self.device.write_command(self._current)

    def brake(self) -> None:
        self.device.brake()

    # -- a walk's start -----------------------------------------------------------------------------------
    def start_posture(self, params: np.ndarray) -> np.ndarray:
        """The joint angles (legs, joints) [rad] at which a walk on ``params`` starts."""
        return self.device.start_posture(params)

    def stand(self) -> None:
        """Enable the drives with the patient standing, passive, the harness carrying the weight (the homing)."""
        self._hold = None
        self.device.stand()

    def home(self, sensors: dict, target: np.ndarray, target_velocity: np.ndarray, velocity: np.ndarray) -> None:
        """One period of the homing: the PD of eq. (2) at its full gains along the move's ``target`` [rad] and
        ``target_velocity`` [rad/s] (``velocity``: the supervisor's estimate)."""
        self._position_control(1.0, target, target_velocity, sensors["angle"], velocity)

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
    def braked(self) -> bool:
        return self.device.braked

    def step(self, sensors: dict, row: np.ndarray) -> None:
        """One period of the world; the period's SAMPLES row into ``row``."""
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

    def default_bounds(self):
        """The therapist's range (the adaptation settings' a/c/d boxes) and a largest change per stride of 0.05
        in a and c and 2 deg in d."""
        from cogait.runtime.session import AdaptationBounds

        lower, upper = self.config.adaptation_settings().bounds.arrays()
        step = np.array([0.05, 0.05, 2.0 * RAD_PER_DEG] * 2)
        return AdaptationBounds(lower.copy(), upper.copy(), step)

    def make_adaptation(self, algorithm: str, extent: float | None = None):
        """(estimator, law) for ``algorithm`` at extent w (None: the config's); the law None for 'none'."""
        config = self.config
        if algorithm != config.algorithm:
            config = dataclasses.replace(config, algorithm=algorithm, adaptation=None)
        if extent is not None and algorithm != "none":
            config = dataclasses.replace(config, adaptation=dataclasses.replace(config.adaptation_settings(),
                                                                                extent_w=extent))
        estimator = make_estimator(config.estimator, config.baseline_strides, config.estimator_window,
                                   config.estimator_forgetting)
        return estimator, build_law(config, self.trial.gait, self.trial.model_leg)

