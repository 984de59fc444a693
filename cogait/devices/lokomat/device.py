"""The simulated Lokomat as a :class:`~cogait.devices.base.Device`, and its controller as a
:class:`~cogait.control.base.Controller`, each stepped one control period at a time.

They call the same compiled steps as the composition (:mod:`composition`): the device senses the angles,
holds the command and lets the world move on for one period; the controller follows its reference and
commands the drives. A real-time loop drives them as it would drive the real orthosis:

    sensors = device.read_sensors()
    device.write_command(controller.command(sensors))
    device.step()

The simulation's world also needs to know what the real one would do by itself: where the stride is
(the patient walks in time with the orthosis and re-synchronises at heel strike), whether the patient
acts yet, and the force sensors' bias; :meth:`SimulatedLokomat.start_stride` tells it at each heel strike.
"""

from __future__ import annotations

import numba
import numpy as np

from cogait.devices.base import DriveSwitch
from cogait.devices.lokomat.channels import (
    ACTIVE_TORQUE,
    ANGLE,
    CONTROLLER_STATE,
    MEASURED_TORQUE,
    PLANT_STATE,
    REFERENCE,
    SENSOR_STATE,
)
from cogait.devices.lokomat.composition import advance, control, sense_angles
from cogait.devices.lokomat.reference import heel_strike

_TAU = SENSOR_STATE.ix.drive_torque


class SimulatedLokomat(DriveSwitch):
    """The trial's simulated orthosis, patient and treadmill (:class:`~cogait.devices.lokomat.trial.LokomatTrial`),
    from both legs on the reference ``params0`` at their heel-strike phases.

    ``read_sensors()`` gives {"angle": (legs, joints) [rad], "drive_torque": (legs, joints) [N m], "sequence":
    the reading's number}: the potentiometers now and the force sensors' last reading; ``write_command`` takes
    the motor currents (legs, joints) [A]. Disabled, the drives get no current; braked (:meth:`brake`, the
    safe state's last step), the joints are also held still until the drives are enabled again.
    """

    def __init__(self, trial, params0: np.ndarray):
        self.trial = trial
        self.control_period_s = trial.dt
        self._plant, self._controller_start, self._sensor_state = trial.initial_state(params0)
        self._current = np.zeros((2, 2))
        self._active_torque = np.zeros((2, 2))
        self._sample = 0  # the global sample index: the noise's counter
        self._k = 0
        self._n = 1
        self._active = 0.0
        self._bias = np.zeros((2, 2))
        self._standing = False
        self._no_load = np.zeros_like(trial.world.treadmill)

    def place(self, params: np.ndarray) -> np.ndarray:
        """Put the simulated legs where a trial on ``params`` starts (both at their heel-strike phases, settled):
        what the therapist does before a walk. Returns the controller's initial state for it."""
        self._plant, controller_start, self._sensor_state = self.trial.initial_state(params)
        return controller_start

    def start_posture(self, params: np.ndarray) -> np.ndarray:
        """The joint angles (legs, joints) [rad] at which a walk on ``params`` starts (both legs at their
        heel-strike phases)."""
        return self.trial.initial_state(params)[0][:, :, PLANT_STATE.ix.angle]

    def controller_start(self) -> np.ndarray:
        """The controller's initial state (legs, joints, CONTROLLER_STATE): its filters settled on the legs'
        initial motion, as after a run-in."""
        return self._controller_start.copy()

    def stand(self) -> None:
        """The patient stands in the orthosis, passive, the harness carrying the body's weight (no belt load),
        until the next :meth:`start_stride`; the drives are enabled (a walk's homing)."""
        self._standing = True
        self._active = 0.0
        self.enable()

    def start_stride(self, n: int, patient_active: bool, force_bias: np.ndarray) -> None:
        """A right heel strike: the next stride takes n samples, the patient acts in it or not, and the force
        sensors carry ``force_bias`` (legs, joints) [N]."""
        self._standing = False
        self._k, self._n = 0, n
        self._active = 1.0 if patient_active else 0.0
        self._bias = np.asarray(force_bias, dtype=np.float64)

    def read_sensors(self) -> dict[str, np.ndarray]:
        """The measured angles of this period and the force sensors' last torques."""
        t = self.trial
        s = t.sensors
        angles = np.empty((2, 2))
        sense_angles(self._plant, s.sigma, s.noise_table, s.noise_key[0], self._sample, angles)
        return {"angle": angles, "drive_torque": self._sensor_state[:, :, _TAU].copy(), "sequence": self._sample}

    def write_command(self, command: np.ndarray) -> None:
        """Hold the motor currents (legs, joints) [A] over the next period (zero while disabled)."""
        self._current[:] = command if self._enabled else 0.0

    def step(self) -> None:
        """One control period of the world: patient, treadmill, plant and force sensors."""
        t = self.trial
        w, s = t.world, t.sensors
        if self._braked:  # the brakes hold the joints where they stopped; the clock and the stride go on
            self._plant[:, :, PLANT_STATE.ix.velocity] = 0.0
            self._k += 1
            self._sample += 1
            return
        treadmill = self._no_load if self._standing else w.treadmill
        advance(self._k, self._n, t.dt, t.scenario.substeps, self._active, w.legs, w.drives, w.friction, w.patient,
                treadmill, t.table, s.sigma, s.noise_table, s.noise_key[0], self._bias, self._sample, self._current,
                self._plant, self._sensor_state, self._active_torque)
        self._k += 1
        self._sample += 1

    def _hold_nothing(self) -> None:
        """No current from the next period on (braked, the joints also stop and stay where they are)."""
        self._current[:] = 0.0

    def sample_channels(self, sensors: dict[str, np.ndarray], reference: np.ndarray, row: np.ndarray) -> None:
        """The period's SAMPLES row: the angles read, the controller's reference, the patient's true active
        torque and the force sensors' new reading."""
        _sample_row(sensors["angle"], reference, self._active_torque, self._sensor_state, _CHANNEL_COLUMNS, row)


#: SAMPLES' columns (quantity: angle, reference, active, measured; leg; joint)
_CHANNEL_COLUMNS = np.array([ANGLE, REFERENCE, ACTIVE_TORQUE, MEASURED_TORQUE], dtype=np.int64)


@numba.njit(cache=True, nogil=True)
def _sample_row(angle, reference, active, sensor_state, columns, row):
    for leg in range(2):
        for j in range(2):
            row[columns[0, leg, j]] = angle[leg, j]
            row[columns[1, leg, j]] = reference[leg, j]
            row[columns[2, leg, j]] = active[leg, j]
            row[columns[3, leg, j]] = sensor_state[leg, j, _TAU]


class LokomatController:
    """The Lokomat's controller (PD or impedance, :mod:`controller`) following the eq.-(5) reference stride by
    stride, with its own model of the legs, drives and treadmill load (the trial's ``controller`` arrays)."""

    @classmethod
    def at_rest(cls, trial, angles: np.ndarray) -> LokomatController:
        """The controller starting on legs standing still at the measured ``angles`` (legs, joints) [rad]."""
        state = CONTROLLER_STATE.zeros(2, 2)
        state[:, :, CONTROLLER_STATE.ix.previous_angle] = angles
        return cls(trial, state)

    def __init__(self, trial, state: np.ndarray):
        self.trial = trial
        self._state = state
        self._current = np.empty((2, 2))
        self._torques = SENSOR_STATE.empty(2, 2)
        self.reference = np.zeros((2, 2))  # the last command's reference angles [rad]
        self._k = 0
        self._n = 1
        self._blend_n = 1
        self._old = self._new = None

    def start_stride(self, n: int, blend_n: int, previous: np.ndarray, params: np.ndarray) -> None:
        """Follow the reference ``params`` for a stride of n samples from this heel strike, blending in the update
        from ``previous`` over ``blend_n`` samples."""
        self._k, self._n, self._blend_n = 0, n, blend_n
        self._old, self._new = previous, params

    def heel_strike(self) -> bool:
        """Whether the reference has reached the next right heel strike."""
        return heel_strike(self._k, self._n)

    def command(self, sensors: dict[str, np.ndarray]) -> np.ndarray:
        """The motor currents (legs, joints) [A] for this period's measured angles and last torques."""
        t = self.trial
        c = t.controller
        # the force sensors' readings as the SENSOR_STATE array the compiled step takes
        torques = self._torques
        torques[:, :, SENSOR_STATE.ix.drive_torque] = sensors["drive_torque"]
        control(t.impedance, c.gains, c.model_leg, c.model_drives, c.model_treadmill, self._k, self._n, self._blend_n,
                t.dt, self._old, self._new, t.table, sensors["angle"], torques, self._state, self._current,
                self.reference)
        self._k += 1
        return self._current.copy()
