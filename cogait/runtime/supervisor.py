"""The safety supervisor: checks every cycle's sensors and every stride's adaptation, and acts.

Per cycle it watches, per joint (legs x joints): the angle inside the patient's range of motion (itself inside the
device's), the angular velocity (the angle's finite difference, low-passed) and the drive torque under their
caps, the interaction torque (measured minus what the controller's model expects along the reference) under its
limit, and each sensor for a stale sequence number, an exactly repeated reading, a non-finite value or one outside
its physical range, 3 cycles in a row. Per stride it bounds the adaptation: each parameter inside the therapist's
range and within a largest change per stride. An emergency stop latches. What each fault does is in
:mod:`cogait.runtime.faults`; the session (:mod:`cogait.runtime.session`) carries it out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from cogait.errors import ConfigError, check_positive
from cogait.runtime.faults import CODES, Action, Fault, FaultLog
from cogait.units import RAD_PER_DEG

#: readings in a row before a sensor is called stale, frozen, non-finite or out of range
SENSOR_CYCLES = 3
#: cycles in a row more than half a period late before the loop is called unable to keep its deadline
DEADLINE_CYCLES = 10
#: cycles in a row a joint may stay beyond its tracking limit (a spasm's first moments, a fast reference)
TRACKING_CYCLES = 20


def _check_range(name: str, value: tuple[float, float], outer: tuple[float, float] | None, unit: str) -> None:
    lo, hi = value
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ConfigError(name, value, "finite low < high", unit)
    if outer is not None and not (outer[0] <= lo and hi <= outer[1]):
        raise ConfigError(name, value, f"inside the device's range [{outer[0]:g}, {outer[1]:g}]", unit)


@dataclass(frozen=True)
class SafetyLimits:
    """What the supervisor holds the session to, per joint (hip, knee) where two values are given.

    The device's range of motion bounds the patient's, which the therapist sets. The interaction torque (the drive
    torque's departure from the last stride's at the same phase, low-passed at ``interaction_filter_hz``) above its
    limit makes the session compliant for ``interaction_hold_s``; above it again within as long after, the session
    goes to its safe state (compliant, the drives' torque profile is not the last stride's, so the check waits for
    the walk to resume). After a spell the tracking check waits ``rejoin_s`` more: the legs yielded to the patient
    and come back to the reference as the gains do (a push of the Fig. 5 patient's hips: 5-8 deg behind at the
    spell's end, back under the limit within 0.4 s, measured). The defaults are cogait's: the torque caps just under
    the simulated drives' least capacity (178 and 116 N m), and limits about three times what a simulated FIG5
    patient reaches walking under either controller (interaction 14 / 12 N m, velocity 146 / 250 deg/s, hip / knee,
    measured). A joint further than ``tracking_limit_deg`` from the reference the drives follow for
    :data:`TRACKING_CYCLES` cycles is a tracking error (the same patient: at most 1.5 / 2.2 deg under impedance
    control, 0.6 / 0.9 deg under PD, measured; with dead drives the legs fall 5 deg behind in about 0.2 s). A loop
    silent for longer than ``stall_ms`` (one long stall, a SIGSTOP, a swapped-out page) has left the drives
    unattended: this host's harmless stalls reach 13-23 ms.
    """

    device_hip_rom_deg: tuple[float, float] = (-30.0, 55.0)
    device_knee_rom_deg: tuple[float, float] = (-20.0, 100.0)
    hip_rom_deg: tuple[float, float] = (-25.0, 50.0)
    knee_rom_deg: tuple[float, float] = (-15.0, 95.0)
    velocity_cap_deg_s: tuple[float, float] = (300.0, 500.0)
    torque_cap_nm: tuple[float, float] = (170.0, 110.0)
    interaction_limit_nm: tuple[float, float] = (40.0, 30.0)
    interaction_hold_s: float = 1.0
    rejoin_s: float = 0.5
    velocity_filter_hz: float = 20.0
    interaction_filter_hz: float = 5.0
    sensor_angle_range_deg: tuple[float, float] = (-90.0, 180.0)
    sensor_torque_range_nm: tuple[float, float] = (-400.0, 400.0)
    compliant_hold_s: float = 0.5
    tracking_limit_deg: tuple[float, float] = (5.0, 6.0)
    stall_ms: float = 30.0

    def __post_init__(self):
        _check_range("device_hip_rom_deg", self.device_hip_rom_deg, None, "deg")
        _check_range("device_knee_rom_deg", self.device_knee_rom_deg, None, "deg")
        _check_range("hip_rom_deg", self.hip_rom_deg, self.device_hip_rom_deg, "deg")
        _check_range("knee_rom_deg", self.knee_rom_deg, self.device_knee_rom_deg, "deg")
        _check_range("sensor_angle_range_deg", self.sensor_angle_range_deg, None, "deg")
        _check_range("sensor_torque_range_nm", self.sensor_torque_range_nm, None, "N m")
        for name, unit in (("velocity_cap_deg_s", "deg/s"), ("torque_cap_nm", "N m"),
                           ("interaction_limit_nm", "N m"), ("tracking_limit_deg", "deg")):
            for value in getattr(self, name):
                check_positive(name, value, unit)
        for name in ("interaction_hold_s", "rejoin_s", "velocity_filter_hz", "interaction_filter_hz",
                     "compliant_hold_s"):
            check_positive(name, getattr(self, name), "s" if name.endswith("_s") else "Hz")
        check_positive("stall_ms", self.stall_ms, "ms")

    def rom_rad(self) -> np.ndarray:
        """(joints, 2): the patient's [low, high] per joint [rad]."""
        return np.array([self.hip_rom_deg, self.knee_rom_deg]) * RAD_PER_DEG


class Supervisor:
    """Checks a session of period ``dt`` [s] against ``limits``; faults go to ``log``.

    :meth:`check_cycle` returns the new faults of one cycle; the session acts on them by their action."""

    def __init__(self, limits: SafetyLimits, dt: float, log: FaultLog, legs: int = 2, joints: int = 2):
        self.limits = limits
        self.dt = dt
        self.log = log
        shape = (legs, joints)
        rom = limits.rom_rad()
        self._rom_low, self._rom_high = np.tile(rom[:, 0], (legs, 1)), np.tile(rom[:, 1], (legs, 1))
        self._low, self._high = self._rom_low.copy(), self._rom_high.copy()  # (legs, joints) in force now
        device = np.array([limits.device_hip_rom_deg, limits.device_knee_rom_deg]) * RAD_PER_DEG
        self._device_low, self._device_high = device[:, 0], device[:, 1]
        self._velocity_cap = np.array(limits.velocity_cap_deg_s) * RAD_PER_DEG
        self._torque_cap = np.array(limits.torque_cap_nm)
        self._interaction_limit = np.array(limits.interaction_limit_nm)
        self._angle_range = np.array(limits.sensor_angle_range_deg) * RAD_PER_DEG
        self._torque_range = np.array(limits.sensor_torque_range_nm)
        self._tracking_limit = np.array(limits.tracking_limit_deg) * RAD_PER_DEG
        self._stall_s = limits.stall_ms / 1e3
        self._alpha = math.exp(-2.0 * math.pi * limits.velocity_filter_hz * dt)
        self._beta = math.exp(-2.0 * math.pi * limits.interaction_filter_hz * dt)
        self._previous_angle: np.ndarray | None = None
        self._previous_torque: np.ndarray | None = None
        self._previous_reference = np.zeros(shape)
        self._frozen_runs = np.zeros((2, *shape), dtype=np.int64)  # per channel: angle, torque
        self._tracking_runs = np.zeros(shape, dtype=np.int64)
        self.velocity = np.zeros(shape)
        self._no_expectation = np.zeros(shape)
        self.interaction = np.zeros(shape)  # low-passed [N m]
        self._counts = {code: 0 for code in ("SENSOR_STALE", "SENSOR_FROZEN", "SENSOR_NAN", "SENSOR_RANGE")}
        self._late = 0
        self._recovered_at: float | None = None
        self._active = 0  # the limit flags of the last cycle: a limit's fault is raised at its onset, once
        self._raised = 0  # the limits raised since the walk began
        self.sound = True  # whether the last reading was finite and in range (else the session keeps the last sound)
        self.latched: list[Fault] = []  # the high-priority faults that hold the safe state until a reset

    def _fault(self, code: str, t: float, cycle: int, detail: str) -> Fault:
        fault = self.log.raise_fault(code, t, cycle, detail)
        if CODES[code].action in (Action.SAFE_STATE, Action.BRAKE):  # held until the operator's reset
            self.latched.append(fault)
        return fault

    def emergency_stop(self, t: float, cycle: int, source: str) -> Fault:
        """Latch an emergency stop (from the dashboard or the API)."""
        return self._fault("ESTOP", t, cycle, f"emergency stop from {source}")

    def device_error(self, t: float, cycle: int, error: BaseException) -> Fault:
        """The device (or its controller) raised ``error``."""
        return self._fault("DEVICE_ERROR", t, cycle, f"{type(error).__name__}: {error}")

    def external(self, code: str, t: float, cycle: int, detail: str) -> Fault:
        """A fault found outside the cycle's readings (the server's loss, the drives' watchdog, the recorder):
        raised, and latched by its action, as any other."""
        return self._fault(code, t, cycle, detail)

    def rejoining(self, t: float) -> bool:
        """Whether the legs are still on their way back to the reference after the last compliant spell."""
        return self._recovered_at is not None and t - self._recovered_at < self.limits.rejoin_s

    def recovered(self, t: float) -> None:
        """The session left compliant mode at ``t`` [s]: an excess within ``interaction_hold_s`` persists."""
        self._recovered_at = t

    def new_walk(self, homing_from: np.ndarray | None = None) -> None:
        """The device was placed for a new walk: its last readings, the velocity and interaction from them, the
        last compliant spell and the late cycles no longer apply. ``homing_from`` (legs, joints) [rad]: the walk
        starts with a homing from there, and a joint the brakes held outside the patient's range may be brought back
        into it (the range widened to that posture, 1 deg beyond, never past the device's) until :meth:`walking`."""
        self._low, self._high = self._rom_low.copy(), self._rom_high.copy()
        if homing_from is not None:
            margin = 1.0 * RAD_PER_DEG
            np.minimum(self._low, np.maximum(homing_from - margin, self._device_low), out=self._low)
            np.maximum(self._high, np.minimum(homing_from + margin, self._device_high), out=self._high)
        self._previous_angle = self._previous_torque = None
        self.velocity[:] = 0.0
        self.interaction[:] = 0.0
        self._counts = dict.fromkeys(self._counts, 0)
        self._recovered_at = None
        self._late = 0
        self._active = self._raised = 0
        self._frozen_runs[:] = 0
        self._tracking_runs[:] = 0

    @property
    def range_of_motion(self) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) (legs, joints) [rad] in force now: the patient's, or a homing's widened one."""
        return self._low, self._high

    def walking(self) -> None:
        """The homing has ended: the patient's range of motion holds again."""
        self._low[:], self._high[:] = self._rom_low, self._rom_high

    def reset(self) -> bool:
        """Clear the latch (the operator's explicit reset); returns whether something was latched."""
        was = bool(self.latched)
        self.latched.clear()
        self._counts = dict.fromkeys(self._counts, 0)
        self._late = 0
        self._recovered_at = None
        self._active = self._raised = 0
        self._previous_angle = self._previous_torque = None
        self._frozen_runs[:] = 0
        self._tracking_runs[:] = 0
        return was

    def check_deadline(self, late: bool, silent_s: float, t: float, cycle: int, drives_on: bool) -> list[Fault]:
        """The loop's cycle started more than half a period late (``late``) or not, ``silent_s`` [s] after the
        previous one started. One silence longer than the stall limit is a stall (the drives went unattended
        for it), however the cycles around it kept their deadlines; it matters only while the drives are on."""
        self._late = self._late + 1 if late else 0
        if drives_on and silent_s > self._stall_s:
            return [self._fault("LOOP_STALL", t, cycle, f"the loop was silent for {silent_s * 1e3:.0f} ms, limit "
                                f"{self._stall_s * 1e3:g} ms")]
        if self._late == DEADLINE_CYCLES:
            return [self._fault("LOOP_DEADLINE", t, cycle, f"{DEADLINE_CYCLES} cycles in a row late")]
        return []

    def _sensor_check(self, code: str, bad: bool, t: float, cycle: int, detail: str) -> list[Fault]:
        self._counts[code] = self._counts[code] + 1 if bad else 0
        if self._counts[code] == SENSOR_CYCLES:
            return [self._fault(code, t, cycle, detail)]
        return []

    def check_cycle(self, t: float, cycle: int, angle: np.ndarray, torque: np.ndarray, sequence: int,
                    newest: int, expected_torque: np.ndarray | None, compliant: bool,
                    reference: np.ndarray) -> list[Fault]:
        """One cycle's sensors: ``angle`` [rad] and ``torque`` [N m] (legs, joints), the reading's ``sequence``
        number against the ``newest`` the device should have given by now (a reading behind it, lost or late,
        is stale), the torque the controller's model expects now (legs, joints) [N m] (None: no interaction
        check) and the ``reference`` angles the drives follow (legs, joints) [rad]. ``compliant`` says the
        session is already compliant (the drives yield at a share of their gains: no tracking check). A
        channel that repeats exactly while its joint's reference moves is frozen, one channel alone. Returns the
        new faults."""
        stale = sequence < newest
        has_previous = self._previous_angle is not None
        if not has_previous:
            self._previous_angle, self._previous_torque = np.empty_like(angle), np.empty_like(torque)
        expected = self._no_expectation if expected_torque is None else expected_torque
        flags = _screen(angle, torque, expected, expected_torque is not None, self._previous_angle,
                        self._previous_torque, has_previous and not stale, self.velocity, self._alpha,
                        self.interaction, self._beta, self.dt,
                        self._low, self._high, self._velocity_cap, self._torque_cap, self._interaction_limit,
                        self._angle_range, self._torque_range, reference, self._previous_reference,
                        self._frozen_runs, self._tracking_limit, self._tracking_runs,
                        not compliant and not self.rejoining(t))
        self.sound = not flags & (_NAN | _RANGE)
        new: list[Fault] = []
        new += self._sensor_check("SENSOR_NAN", bool(flags & _NAN), t, cycle, "angle or torque not finite")
        new += self._sensor_check("SENSOR_STALE", stale, t, cycle, f"reading {sequence}, {newest - sequence} behind")
        frozen_detail = ""
        if flags & _FROZEN and self._counts["SENSOR_FROZEN"] == SENSOR_CYCLES - 1:  # it is about to be raised
            kind, leg, joint = np.unravel_index(np.argmax(self._frozen_runs), self._frozen_runs.shape)
            frozen_detail = (f"{_joint(leg, joint)} {('angle', 'torque')[kind]} repeated exactly for "
                             f"{self._frozen_runs[kind, leg, joint]} readings in a row")
        new += self._sensor_check("SENSOR_FROZEN", bool(flags & _FROZEN) and not stale, t, cycle, frozen_detail)
        new += self._sensor_check("SENSOR_RANGE", bool(flags & _RANGE), t, cycle,
                                  "a reading outside its physical range")
        if flags & (_NAN | _RANGE):
            return new
        limits = flags & (_ROM | _VELOCITY | _TORQUE | _TRACKING)
        # once per walk: a joint that oscillates about its bound in the safe state's hold would raise again and
        # again, burying the fault that came first
        onset = limits & ~self._active & ~self._raised
        self._active = limits
        self._raised |= onset
        if onset & _TRACKING:
            error = np.abs(reference - angle) / RAD_PER_DEG
            leg, joint = np.argwhere(self._tracking_runs >= TRACKING_CYCLES)[0]
            limit = self._tracking_limit[joint] / RAD_PER_DEG
            new.append(self._fault("TRACKING_ERROR", t, cycle, f"{_joint(leg, joint)} {error[leg, joint]:.1f} deg "
                                   f"from its reference for {TRACKING_CYCLES} cycles, limit {limit:g} deg"))
        if onset & _ROM:
            leg, joint = np.argwhere((angle < self._low) | (angle > self._high))[0]
            new.append(self._fault("ROM_EXCEEDED", t, cycle, f"{_joint(leg, joint)} at "
                                   f"{angle[leg, joint] / RAD_PER_DEG:.1f} deg outside "
                                   f"[{self._low[leg, joint] / RAD_PER_DEG:.3g}, "
                                   f"{self._high[leg, joint] / RAD_PER_DEG:.3g}] deg"))
        if onset & _VELOCITY:
            leg, joint = np.argwhere(np.abs(self.velocity) > self._velocity_cap)[0]
            new.append(self._fault("VELOCITY_LIMIT", t, cycle, f"{_joint(leg, joint)} at "
                                   f"{self.velocity[leg, joint] / RAD_PER_DEG:.0f} deg/s, cap "
                                   f"{self._velocity_cap[joint] / RAD_PER_DEG:g} deg/s"))
        if onset & _TORQUE:
            leg, joint = np.argwhere(np.abs(torque) > self._torque_cap)[0]
            new.append(self._fault("TORQUE_LIMIT", t, cycle, f"{_joint(leg, joint)} at {torque[leg, joint]:.1f} N m, "
                                   f"cap {self._torque_cap[joint]:g} N m"))
        if flags & _INTERACTION and not compliant:
            interaction = np.abs(self.interaction)
            leg, joint = np.argwhere(interaction > self._interaction_limit)[0]
            detail = (f"{_joint(leg, joint)} at {interaction[leg, joint]:.1f} N m, limit "
                      f"{self._interaction_limit[joint]:g} N m")
            again = self._recovered_at is not None and t - self._recovered_at < self.limits.interaction_hold_s
            if again:
                new.append(self._fault("INTERACTION_PERSISTS", t, cycle, detail + f", again within "
                                       f"{self.limits.interaction_hold_s:g} s of the last compliant spell"))
            else:
                new.append(self._fault("INTERACTION_TORQUE", t, cycle, detail))
        return new


_NAN, _FROZEN, _RANGE, _ROM, _VELOCITY, _TORQUE, _INTERACTION, _TRACKING = (1 << i for i in range(8))


@numba.njit(cache=True, nogil=True)
def _screen(angle, torque, expected, has_expected, previous_angle, previous_torque, has_previous, velocity, alpha,
            interaction, beta, dt, low, high, velocity_cap, torque_cap, interaction_limit, angle_range, torque_range,
            reference, previous_reference, frozen_runs, tracking_limit, tracking_runs, tracking):
    """One cycle's readings (legs, joints) screened at once: the flags of what is wrong. Updates the low-passed
    finite-difference ``velocity`` (when the readings are sound and there is a previous one), the low-passed
    ``interaction`` torque (the reading less the ``expected``), each channel's run of exact repeats while its
    joint's reference moved (``frozen_runs`` (angle and torque, legs, joints); every channel of a kind repeated at
    once counts whether or not the reference moved), and each joint's run beyond ``tracking_limit`` of its
    ``reference`` (``tracking_runs``, counted when ``tracking``); stores the readings and the reference as the
    previous ones."""
    flags = 0
    legs, joints = angle.shape
    same_angle = same_torque = has_previous
    for leg in range(legs):
        for j in range(joints):
            q, tau = angle[leg, j], torque[leg, j]
            if not (np.isfinite(q) and np.isfinite(tau)):
                flags |= _NAN
            elif q < angle_range[0] or q > angle_range[1] or tau < torque_range[0] or tau > torque_range[1]:
                flags |= _RANGE
            same_angle = same_angle and q == previous_angle[leg, j]
            same_torque = same_torque and tau == previous_torque[leg, j]
    if has_previous:
        for leg in range(legs):
            for j in range(joints):
                moved = reference[leg, j] != previous_reference[leg, j]
                for kind in range(2):
                    value = angle[leg, j] if kind == 0 else torque[leg, j]
                    before = previous_angle[leg, j] if kind == 0 else previous_torque[leg, j]
                    if value != before:
                        frozen_runs[kind, leg, j] = 0
                    elif moved or (same_angle if kind == 0 else same_torque):
                        frozen_runs[kind, leg, j] += 1
                        flags |= _FROZEN
    if flags & (_NAN | _RANGE) == 0:
        for leg in range(legs):
            for j in range(joints):
                q, tau = angle[leg, j], torque[leg, j]
                if has_previous:
                    velocity[leg, j] = alpha * velocity[leg, j] + (1.0 - alpha) * (q - previous_angle[leg, j]) / dt
                if q < low[leg, j] or q > high[leg, j]:
                    flags |= _ROM
                if abs(velocity[leg, j]) > velocity_cap[j]:
                    flags |= _VELOCITY
                if abs(tau) > torque_cap[j]:
                    flags |= _TORQUE
                if has_expected:
                    interaction[leg, j] = beta * interaction[leg, j] + (1.0 - beta) * (tau - expected[leg, j])
                    if abs(interaction[leg, j]) > interaction_limit[j]:
                        flags |= _INTERACTION
                else:
                    interaction[leg, j] = 0.0
                if tracking and abs(reference[leg, j] - q) > tracking_limit[j]:
                    tracking_runs[leg, j] += 1
                    if tracking_runs[leg, j] >= TRACKING_CYCLES:
                        flags |= _TRACKING
                else:
                    tracking_runs[leg, j] = 0
    previous_angle[:] = angle
    previous_torque[:] = torque
    previous_reference[:] = reference
    return flags


def _joint(leg: int, joint: int) -> str:
    return f"{('right', 'left')[leg]} {('hip', 'knee')[joint]}"
