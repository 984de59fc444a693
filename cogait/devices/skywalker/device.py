"""The simulated Skywalker as a :class:`cogait.devices.base.Device`: what a runtime drives, one control period at a
time, without knowing that it is simulated.

Both sides of the split treadmill are declared (:data:`SIDES`: two belts, two cams, two heel cameras); each side's
leg is independent under the fixed hip (the seed simulates one), and the left starts half a planned stride after the
right (held until then), so that the legs do not walk in phase. Per side, ``read_sensors`` gives every field of
:data:`~cogait.devices.skywalker.channels.SENSORS` (the idealised 1 kHz heel marker, the encoders, the heel
camera's last delivered frame, and the torque the cam's drive gave over the last period: 0 while disabled or
braked, which the controller's load observer reads) and ``write_command`` takes
:data:`~cogait.devices.skywalker.channels.COMMAND` (the cam's torque, the belt's speed). :data:`sensor_rates_hz`
says how often each field is new. The plant's events are kept per side (:meth:`events`).

It is the compiled loop's trial (cogait.devices.skywalker.simulate) taken apart: each side's marker and camera
noise is drawn as the loop draws it (a block of STRIDE_LIMIT_S of periods at each stride's start, from the seed, the
left side's from the seed + 1 as ``--legs 2`` runs it), and the config's torque pulses (the patient's, or a
disturbance) push the leg from their stride's heel strike. A stride starts at the first heel strike after the toe
has left the treadmill (the swing), at least STRIDE_MIN_S after the last (composition.stride_boundary, the
loop's own rule): driven by the same controller, the Device is the loop to the last bit.
"""

from __future__ import annotations

import numpy as np

from cogait.devices.base import DriveSwitch
from cogait.devices.events import EventLog
from cogait.devices.skywalker.channels import COMMAND, PLANT_STATE, SENSORS
from cogait.devices.skywalker.composition import EVENTS, STRIDE_MIN_S, disturbance, sense, stride_boundary
from cogait.devices.skywalker.config import SkywalkerConfig, pack
from cogait.devices.skywalker.heel_camera import camera_step, initial_camera
from cogait.devices.skywalker.plant import period
from cogait.devices.skywalker.simulate import initial_state, stride_noise, stride_pulses
from cogait.errors import ConfigError, ModelError, check_range
from cogait.models.link_point import point_position

#: the split treadmill's sides, in the order of every per-side array
SIDES = ("right", "left")


def sensor_rates_hz(config: SkywalkerConfig) -> dict[str, float]:
    """How often each sensor field is new [Hz]: every control period, but the camera's at its frame rate."""
    return {name: (config.camera.fps_hz if name.startswith("camera_") else 1.0 / config.period_s)
            for name in SENSORS.names}


_C = COMMAND.ix
_S = PLANT_STATE.ix
_M = SENSORS.ix
#: what a side held before its start reads as 0: its rates, belt speed and cam drive's torque
_AT_REST = [_M.heel_vx, _M.heel_vz, _M.cam_rate, _M.belt_speed, _M.cam_torque]
#: each side's event log's rows (about a thousand strides)
LOG_ROWS = 16384


class SimulatedSkywalker(DriveSwitch):
    """``legs`` sides of the simulated Skywalker of ``config`` (1: the right one), each starting at its first heel
    strike (:func:`cogait.devices.skywalker.simulate.initial_state`); the drives start disabled.

    The left side's first heel strike is ``left_start_s`` [s] after the right's, rounded to a period (None: half a
    planned stride, ``config.planned_stride_s``: 0.9 s by default, about 40 % of a walked stride of 2.27 s, as a
    Device cannot know its strides before they are walked; ``--legs 2``, which can, shifts the left's times by
    half the walked mean), so that the two legs do not walk in phase. Until then the left leg is held where it
    starts (as the therapist holds it before its side starts): its plant is not stepped, it reads its starting
    pose at rest (its rates, belt speed and cam torque 0), and its commands are ignored. :attr:`start_s` has
    each side's start, the time its controller's clock starts from (``initial_state(config, packed,
    start_s)``)."""

    def __init__(self, config: SkywalkerConfig, legs: int = 1, left_start_s: float | None = None):
        if legs not in (1, 2):
            raise ConfigError("legs", legs, "1 or 2")
        self.config = config
        self.sides = SIDES[:legs]
        self.packed = pack(config)
        self.control_period_s = dt = config.period_s
        left = 0.5 * config.planned_stride_s if left_start_s is None else left_start_s
        check_range("left_start_s", left, 0.0, 60.0, "s")
        #: each side's first period, and its time [s]
        self._start_periods = [0, int(round(left / dt))][:legs]
        self.start_s = [k * dt for k in self._start_periods]
        self._states = [initial_state(config, self.packed, start)[0] for start in self.start_s]
        self._command = COMMAND.zeros(legs)
        self._cameras = [initial_camera(start) for start in self.start_s]
        self._camera_readings = SENSORS.zeros(legs)
        # each side's sensor noise, a stride at a time (simulate.stride_noise), and its row for this period
        self._rngs = [np.random.default_rng(config.seed + i) for i in range(legs)]
        self._noise = [stride_noise(rng, config) for rng in self._rngs]
        self._row = [0] * legs
        #: each side's strides' starts (their heel strikes) [s], the first at its start, and whether its toe left
        self.stride_starts = [[start] for start in self.start_s]
        self._swung = [False] * legs
        self._pulses = [stride_pulses(config.disturbances, 1, start) for start in self.start_s]
        self._logs = [EVENTS.log(LOG_ROWS) for _ in self.sides]
        self._counts = [0] * legs
        self._sample = 0
        self._take_frames()

    def read_sensors(self) -> dict[str, np.ndarray]:
        """Every SENSORS field as an array over the sides, and the reading's ``sequence`` number."""
        readings = SENSORS.zeros(len(self.sides))
        started = self.started()
        for i, state in enumerate(self._states):
            sense(state, self.packed.heel, self._noise[i][self._row[i], :4], readings[i])
            if not started[i]:  # held where it starts: at rest, its drives giving nothing
                readings[i, _AT_REST] = 0.0
        camera = slice(_M.camera_x, _M.camera_t + 1)
        readings[:, camera] = self._camera_readings[:, camera]
        return {**{name: readings[:, k].copy() for k, name in enumerate(SENSORS.names)}, "sequence": self._sample}

    def write_command(self, command: np.ndarray) -> None:
        """Hold ``command`` (sides, COMMAND) over the next period: the cam's torque [N m at the cam] and the belt's
        speed [m/s]; nothing while disabled."""
        command = np.asarray(command, dtype=np.float64).reshape(len(self.sides), COMMAND.size)
        self._command[:] = command if self._enabled else 0.0
        self._command[~self.started()] = 0.0

    def step(self) -> None:
        """One control period of each side's plant (braked: the cam and belt held still, the leg free)."""
        p = self.packed
        t = self._sample * self.control_period_s
        started = self.started()
        for i, state in enumerate(self._states):
            if not started[i]:
                continue  # held where it starts
            if self._braked:
                state[_S.cam_rate] = 0.0
                state[_S.belt_speed] = 0.0
            hip, knee = disturbance(t, self._pulses[i])
            before = self._counts[i]
            new, self._counts[i], _, _ = period(state, t, self.control_period_s, self._command[i, _C.cam_torque],
                                                self._command[i, _C.belt_speed], hip, knee, p.leg, p.heel, p.toe,
                                                p.contact, p.profile, p.plant, self._logs[i], self._counts[i],
                                                self._sample)
            if self._braked:  # the cam's brake holds it where it stopped
                new[_S.cam], new[_S.cam_rate] = state[_S.cam], 0.0
            self._states[i] = new
            self._next_row(i, before)
        self._sample += 1
        self._take_frames()

    def started(self) -> np.ndarray:
        """Whether each side has started (its first period begun): a side not yet started ignores its command,
        and its controller has nothing to do."""
        return np.array([self._sample >= k for k in self._start_periods])

    def _next_row(self, side: int, before: int) -> None:
        """After a period: a stride begins where the heel struck after a swing (its noise drawn, its pulses
        added); otherwise the stride's next period's noise (a new block past its end, where the loop stops)."""
        log, starts = self._logs[side], self.stride_starts[side]
        if self._counts[side] > log.shape[0]:
            raise ModelError(f"the Skywalker's {self.sides[side]} side logged more than {log.shape[0]} events: its "
                             "strides can no longer be told apart; start a new device for a longer session")
        for event, when in log[before:self._counts[side], :2]:
            ends, self._swung[side] = stride_boundary(int(event), float(when), self._swung[side],
                                                      starts[-1] + STRIDE_MIN_S)
            if ends:
                starts.append(float(when))
                self._pulses[side] = np.vstack([self._pulses[side],
                                                stride_pulses(self.config.disturbances, len(starts), float(when))])
                self._noise[side], self._row[side] = stride_noise(self._rngs[side], self.config), 0
                return
        self._row[side] += 1
        if self._row[side] == self._noise[side].shape[0]:
            self._noise[side], self._row[side] = stride_noise(self._rngs[side], self.config), 0

    def _take_frames(self) -> None:
        """Each camera at the period now beginning: a frame of the heel where it is now if one is due (with the
        tracker's noise), and the frames whose latency has passed delivered (the compiled loop's order)."""
        t = self._sample * self.control_period_s
        for i, state in enumerate(self._states):
            x, z = point_position(state[_S.hip], state[_S.knee], self.packed.heel)
            camera_step(t, x, z, self._noise[i][self._row[i], 4:6], self._cameras[i], self.packed.camera,
                        self._camera_readings[i])

    def events(self) -> list[EventLog]:
        """Each side's events so far."""
        return [EventLog.of(EVENTS, log, count) for log, count in zip(self._logs, self._counts, strict=True)]

    def _hold_nothing(self) -> None:
        """No cam torque, the belt's loop commanded to a stop (braked, the cam also held where it is and the belt
        stopped)."""
        self._command[:] = 0.0
