"""One real-time session: a device stepped one control period per cycle, guarded by the supervisor, with its
reference adapted stride by stride by a worker that never holds up a cycle.

Each cycle (:meth:`Session.cycle`):

    commands queued by the operator take effect   (a gain from this cycle on, the law from the next stride)
    sensors = device.read()                        (an error here is a DEVICE_ERROR)
    faults = supervisor.check_cycle(...)           (each acts, by its action)
    homing:    device.home(...) along a minimum-jerk move to the walk's first posture, then the walk from still
    running:   device.command(sensors)             compliant: the same at a share of the feedback gains, and
                                                   back to whole along a ramp after (device.rejoins_gradually)
    safe state: device.hold(...) for compliant_hold_s, then device.brake()
    device.step(sensors, row)                      (the period's samples row; the signals' publisher gets it)
    at the right heel strike: the stride's samples binned -> worker.submit; the newest result, bounded, is the
    reference of the next stride

The worker (:class:`InlineAdaptation` in tests and benchmarks, a thread of the parent process in
:mod:`cogait.runtime.process`) runs the estimator and the law; its result applies from the stride after it
arrives. The session knows the device only through the runtime adapter's methods (for the Lokomat,
:class:`cogait.devices.lokomat.runtime.LokomatRuntime`).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numba
import numpy as np

from cogait.devices.stride_loop import bin_times, phase_bins, summarise_samples
from cogait.gait.minimum_jerk import MinimumJerkMove
from cogait.runtime.faults import CODES, Action, FaultLog
from cogait.runtime.supervisor import SafetyLimits, Supervisor
from cogait.units import RAD_PER_DEG


@dataclass(frozen=True)
class Homing:
    """How a walk's start takes the legs to its first posture: a minimum-jerk move whose fastest joint peaks at
    ``peak_velocity_rad_s`` (30 deg/s), taking at least ``least_s``, then ``settle_s`` still there; none when every
    joint is within ``tolerance_rad`` (1 deg) of it already."""

    peak_velocity_rad_s: float = 30.0 * RAD_PER_DEG
    least_s: float = 1.0
    settle_s: float = 0.3
    tolerance_rad: float = 1.0 * RAD_PER_DEG


HOMING = Homing()

#: a gain the operator changes moves to its new value along a ramp this long [s], never in a step
GAIN_RAMP_S = 0.5
#: strides the worker may leave unanswered before the adaptation is called stalled (a worker in parallel answers
#: within the next stride)
STALLED_STRIDES = 2
#: how long a drive command may stay at the drives' limit while walking or homing [s] (walking, cogait's
#: controllers ask at most 0.71 of it, measured)
SATURATED_S = 0.3


class State(enum.Enum):
    """What the session is doing; ``value`` is what /api/status reports."""

    STOPPED = "stopped"
    HOMING = "homing"
    RUNNING = "running"
    COMPLIANT = "compliant"
    SAFE_HOLD = "safe_hold"
    BRAKED = "braked"


class CommandRefused(RuntimeError):
    """A drive command the session's check refused before it reached the drives."""


@dataclass
class StrideResult:
    """What the worker hands back: the reference for the strides after ``stride`` and the law's diagnostics."""

    stride: int
    params: np.ndarray
    error: str | None = None
    diagnostics: dict = field(default_factory=dict)


class InlineAdaptation:
    """The estimator and law run at once on submit (a worker for tests and benchmarks: no concurrency)."""

    def __init__(self, estimator, law, expected_torque, n_bins: int, joints: int, adapt_from: int = 0):
        self.estimator, self.law = estimator, law
        self.adapt_from = adapt_from
        self.expected_torque = expected_torque
        self._state = estimator.init_state((n_bins, joints))
        self._result: StrideResult | None = None
        self.enabled = True

    @classmethod
    def for_device(cls, device, algorithm: str, extent: float | None = None, bounds=None) -> InlineAdaptation:
        """The worker of a runtime adapter ``device`` for ``algorithm`` at extent w (None: the config's) within the
        therapist's ``bounds`` (None: the config's), adapting from the device's first stride after its baseline."""
        estimator, law = device.make_adaptation(algorithm, extent, bounds)
        return cls(estimator, law, device.expected_torque, *profile_shape(device), adapt_from=device.adapt_from)

    def submit(self, stride: int, duration_s: float, profile: np.ndarray, params: np.ndarray) -> None:
        self._result = adapt_stride(self, stride, duration_s, profile, params)

    def result(self) -> StrideResult | None:
        out, self._result = self._result, None
        return out


def profile_shape(device) -> tuple[int, int]:
    """A stride's binned profile on runtime adapter ``device``: (phase bins, joints), the limbs averaged."""
    return device.n_bins, len(device.channels.measured[0])


def adapt_stride(worker, stride: int, duration_s: float, profile: np.ndarray, params: np.ndarray) -> StrideResult:
    """The estimator and (when enabled, from stride ``worker.adapt_from`` on) the law on one stride's binned torque:
    what every worker computes.
    An exception in either becomes the result's ``error`` (the session's ADAPTATION_ERROR)."""
    from cogait.adaptation.base import StrideData

    try:
        times = bin_times(profile.shape[0], duration_s)
        reference = worker.expected_torque(params, times) if worker.estimator.uses_reference_torque else None
        tau_hat, worker._state = worker.estimator.update(profile, reference, worker._state)
        if worker.law is None or not worker.enabled or stride < worker.adapt_from:
            return StrideResult(stride, params)
        new, diagnostics = worker.law.adapt(StrideData(times, tau_hat, params, duration_s))
        return StrideResult(stride, np.array(new, dtype=np.float64), diagnostics=dict(diagnostics))
    except Exception as error:  # a law's failure must not reach the loop: the session turns it into a fault
        return StrideResult(stride, params, error=f"{type(error).__name__}: {error}")


@numba.njit(cache=True, nogil=True)
def usual_torque(profile, k, n, limb_phase, out):
    """A stride's binned torque ``profile`` (n_bins, joints) at sample k of a stride of n samples, for each limb
    at its phase (``limb_phase`` (limbs,), a fraction of a stride), interpolated between the bins' centres into
    ``out`` (limbs, joints)."""
    n_bins = profile.shape[0]
    for limb in range(limb_phase.shape[0]):
        x = ((k / n + limb_phase[limb]) % 1.0) * n_bins - 0.5  # in bin centres
        i = int(np.floor(x))
        w = x - i
        lo, hi = i % n_bins, (i + 1) % n_bins
        for j in range(profile.shape[1]):
            out[limb, j] = (1.0 - w) * profile[lo, j] + w * profile[hi, j]


@dataclass(frozen=True)
class AdaptationBounds:
    """The therapist's range per parameter (lower, upper) and the largest change per stride (both (P,))."""

    lower: np.ndarray
    upper: np.ndarray
    max_step: np.ndarray

    def apply(self, previous: np.ndarray, proposed: np.ndarray) -> tuple[np.ndarray, bool]:
        """The proposed parameters moved at most ``max_step`` from ``previous`` and kept in range; whether
        anything had to be clipped."""
        stepped = np.clip(proposed, previous - self.max_step, previous + self.max_step)
        bounded = np.clip(stepped, self.lower, self.upper)
        return bounded, not np.array_equal(bounded, proposed)


class Session:
    """The session of ``device`` (a runtime adapter) under ``limits``, its adaptation by ``worker``."""

    def __init__(self, device, worker, limits: SafetyLimits | None = None, bounds: AdaptationBounds | None = None,
                 publish=None):
        self.device = device
        self.worker = worker
        self.limits = limits if limits is not None else SafetyLimits()
        self.dt = device.dt
        self.log = FaultLog()
        self.supervisor = Supervisor(self.limits, self.dt, self.log)
        self.publish = publish  # publish(cycle, time_s, state, row): the recorder's and the dashboard's feed
        self.state = State.STOPPED
        self.cycle_count = 0
        self.stride = 0
        self.params = device.params0.copy()
        self._previous = self.params
        self.bounds = bounds
        self._adaptation_enabled = True
        self._adapting_since = 0  # the stride adaptation was last turned on at: older results are stale
        self._channels = device.channels
        self._measured = np.array(self._channels.measured, dtype=np.int64)
        self._truth = np.array(self._channels.truth, dtype=np.int64)
        self._samples = device.samples.empty(device.max_samples)
        self._k = 0
        # each spell's first cycle: spells are timed in whole cycles (t_k = k dt), not by subtracting times
        self._safe_from = self._compliant_from = self._homing_from = self._rejoin_from = 0
        self._homing: MinimumJerkMove | None = None
        # the feedback's share back to whole after a compliant spell, from the spell's last cycle
        self._rejoin = MinimumJerkMove(np.array(device.compliant_share), np.array(1.0), self.limits.rejoin_s)
        self._pending_gains: list[tuple[str, float]] = []
        self._ramps: dict[str, tuple[float, float, int]] = {}  # key: (from, to, first cycle)
        self._last_command: np.ndarray | None = None
        self._posture = np.zeros((2, 2))  # the last reading the supervisor passed (legs, joints) [rad]
        self._hold_posture = self._posture
        self._saturated = 0  # cycles in a row the drive command was held to the drives' limit
        self.commands_written = 0  # what the drives' watchdog watches
        self._unanswered: list[int] = []  # strides submitted to the worker and not answered yet
        self._sequence0 = self._cycle0 = 0
        self._last_profile: np.ndarray | None = None
        # the stride so far had a compliant spell or its rejoin: its torques are no walk's usual ones
        self._yielded = False
        self._last_sound: dict | None = None
        self._last_n = 1
        self._limb_phase = np.array([float(p) for p in self._channels.limb_phase])
        self._usual = np.empty((len(self._limb_phase), self._measured.shape[1]))
        self.time_s = 0.0

    # -- operator commands (applied by the next cycle) -----------------------------------------------------
    def start(self) -> None:
        """Enable the drives and walk from a heel strike (refused while a fault is latched: reset first). Legs
        away from the walk's first posture are taken there first (homing, :data:`HOMING`), then walk from still."""
        if self.supervisor.latched or self.state not in (State.STOPPED, State.BRAKED):
            return
        reading = self.device.read()
        self.supervisor.new_walk(homing_from=reading["angle"])
        self._posture = reading["angle"].copy()
        # the device's reading numbers from here on advance one per cycle: the supervisor's staleness reference
        self._sequence0, self._cycle0 = reading["sequence"], self.cycle_count
        target = self.device.start_posture(self.params)
        if np.max(np.abs(target - reading["angle"])) <= HOMING.tolerance_rad:
            self._walk(placed=True)
            return
        self._homing = MinimumJerkMove.within(reading["angle"], target, HOMING.peak_velocity_rad_s,
                                              HOMING.least_s)
        self._homing_from = self.cycle_count
        self.device.stand()
        self.state = State.HOMING

    def _walk(self, placed: bool) -> None:
        self.supervisor.walking()
        if self._last_profile is None:  # the first stride's interaction is measured against the model's
            self._last_profile, self._last_n = self.device.expected_profile(self.params)
        self.device.begin(self.params, placed)
        self._previous = self.params
        self.device.start_stride(self.stride, self._previous, self.params)
        self._k = 0
        self._yielded = False
        self.state = State.RUNNING

    def stop(self) -> None:
        """A controlled stop: the safe state without a fault (compliant hold, then brake)."""
        if self.state in (State.HOMING, State.RUNNING, State.COMPLIANT):
            self._enter_safe_state()

    def emergency_stop(self, source: str = "api") -> None:
        """Latch an emergency stop: the safe state from this cycle on, until :meth:`reset`."""
        self.supervisor.emergency_stop(self.time_s, self.cycle_count, source)
        self._enter_safe_state()

    def reset(self) -> bool:
        """Clear the latched faults once the device is braked (or stopped); returns whether it did."""
        if self.state not in (State.BRAKED, State.STOPPED):
            return False
        self.supervisor.reset()
        self.state = State.STOPPED
        return True

    def set_gain(self, key: str, value: float) -> None:
        """A controller gain, ramped to ``value`` over :data:`GAIN_RAMP_S` from the next cycle on."""
        self._pending_gains.append((key, value))

    def raise_fault(self, code: str, detail: str) -> None:
        """A fault found outside the cycle (the server's loss, the recorder's failure, a dead worker), acted on by
        its code's action from this cycle on."""
        if code == "SERVER_LOST" and not self.drives_on:
            return  # nothing walks unattended
        self.supervisor.external(code, self.time_s, self.cycle_count, detail)
        self._act(code)

    @property
    def adaptation_enabled(self) -> bool:
        """Whether strides go to the worker and its results apply (the operator's switch; the session turns it off
        on an ADAPTATION_ERROR or ADAPTATION_STALLED)."""
        return self._adaptation_enabled

    @adaptation_enabled.setter
    def adaptation_enabled(self, enabled: bool) -> None:
        if enabled and not self._adaptation_enabled:
            self._adapting_since = self.stride  # a result in flight from before the switch is stale
        self._adaptation_enabled = enabled

    @property
    def drives_on(self) -> bool:
        """Whether the drives are enabled (homing, walking, compliant or in the safe state's hold)."""
        return self.state not in (State.STOPPED, State.BRAKED)

    # -- the cycle -----------------------------------------------------------------------------------------
    def cycle(self, late: bool = False, silent_s: float = 0.0, drives_tripped: bool = False) -> None:
        """One control period; ``late``: the loop started it more than half a period late (or skipped periods),
        ``silent_s`` [s] after the previous cycle started; ``drives_tripped``: the drives' watchdog has cut their
        torque. Nothing raised in it ends the loop: an error anywhere in the cycle is a DEVICE_ERROR and the
        brakes."""
        t = self.time_s
        row = None
        try:
            self._ramp_gains()
            for fault in self.supervisor.check_deadline(late, silent_s, t, self.cycle_count, self.drives_on):
                self._act(fault.code)
            if drives_tripped and self.drives_on:  # no stall explains it (that brakes first): say it
                self.raise_fault("DRIVE_WATCHDOG", "the drives' watchdog cut the torque: no fresh command came in time")
            sensors = self.device.read()
            if self.drives_on:  # braked or stopped: the drives are off
                faults = self.supervisor.check_cycle(
                    t, self.cycle_count, sensors["angle"], sensors["drive_torque"], sensors["sequence"],
                    self._sequence0 + self.cycle_count - self._cycle0, self._expected_torque(),
                    self.state is State.COMPLIANT, self.device.reference)
                for fault in faults:
                    self._act(fault.code)
                if not faults and self.supervisor.sound:
                    self._posture = sensors["angle"].copy()
                if self.supervisor.sound:
                    self._last_sound = sensors
                elif self._last_sound is not None:  # a NaN or an impossible value must not reach the controller
                    sensors = self._last_sound
            self._drive(sensors, t)
            row = self._samples[min(self._k, self._samples.shape[0] - 1)]
            self.device.step(sensors, row)
            if self.publish is not None:
                self.publish(self.cycle_count, t, self.state, row)
            if self.state in (State.RUNNING, State.COMPLIANT):
                self._k += 1
                if self.device.heel_strike():
                    self._end_stride()
            elif self.state is State.HOMING and self._spell(self._homing_from) >= self._cycles(
                    self._homing.duration_s + HOMING.settle_s):
                self._walk(placed=False)  # from the next cycle on
        except Exception as error:  # the device, its controller or the session failed: brake, latch, go on
            self._fail(t, error)
        self.cycle_count += 1
        self.time_s = self.cycle_count * self.dt

    def _fail(self, t: float, error: BaseException) -> None:
        if not any(f.code == "DEVICE_ERROR" for f in self.supervisor.latched):  # once, not every cycle
            try:
                self.supervisor.device_error(t, self.cycle_count, error)
            except Exception:  # noqa: S110 - even the fault's report failed; the brakes still come first
                pass
        try:
            self.device.brake()
        except Exception:  # noqa: S110 - nothing more can be done from software; the fault is latched
            pass
        self._last_command = None
        self.state = State.BRAKED

    def _ramp_gains(self) -> None:
        for key, value in self._pending_gains:
            self._ramps[key] = (self.device.gain(key), value, self.cycle_count)
        self._pending_gains.clear()
        done = []
        for key, (start, end, first) in self._ramps.items():
            share = min(1.0, (self.cycle_count - first + 1) / self._cycles(GAIN_RAMP_S))
            self.device.set_gain(key, start + share * (end - start))
            if share == 1.0:
                done.append(key)
        for key in done:
            del self._ramps[key]

    def _expected_torque(self) -> np.ndarray | None:
        """The drive torque (legs, joints) [N m] the interaction is measured against: walking, the last stride's
        at this phase (the controller's model's for the walk's first stride); homing, the model's holding the
        legs on the move's posture; else none. A compliant spell keeps measuring it (its excess acts only once
        the spell is over), so that a push that outlasts the spell is a persisting one at the spell's first
        cycle after (where the gains ramp back, as soon as they stiffen against it), not ~20 cycles later as the
        low-passed estimate rises from zero again."""
        if self.state in (State.RUNNING, State.COMPLIANT):
            return self._usual_torque()
        if self.state is State.HOMING:
            target, _ = self._homing.at(self._spell(self._homing_from) * self.dt)
            return self.device.model_torque(target)
        return None

    def _write(self, command: np.ndarray) -> None:
        """Check a drive command before it reaches the drives: a non-finite one is a DEVICE_ERROR (it never reaches
        them); its change per period is rate-limited to the device's slew and its size held to the drives' limit
        (the amplifier's own saturation, made explicit); one held at the limit for :data:`SATURATED_S` while
        walking or homing is a DEVICE_ERROR too: the controller can no longer hold the legs."""
        if not np.all(np.isfinite(command)):
            raise CommandRefused(f"drive command {np.array2string(np.asarray(command), precision=2)} A: allowed "
                                 "finite values")
        if self._last_command is not None:
            slew = self.device.command_slew_a
            command = np.clip(command, self._last_command - slew, self._last_command + slew)
        limit = self.device.current_limit_a
        saturated = np.any(np.abs(command) > limit)
        command = np.clip(command, -limit, limit)
        self._saturated = self._saturated + 1 if saturated and self.state in (State.RUNNING, State.HOMING) else 0
        if self._saturated >= self._cycles(SATURATED_S):
            raise CommandRefused(f"the drive command stayed at the drives' limit (+-"
                                 f"{np.array2string(limit, precision=1)} A) for {SATURATED_S * 1e3:g} ms")
        self.device.write(command)
        self._last_command = command
        self.commands_written += 1

    def _usual_torque(self) -> np.ndarray | None:
        """What the drives carried at this phase over the last stride (legs, joints) [N m] (:func:`usual_torque`):
        the interaction torque is the reading's departure from it, a spasm or a sudden resistance, not the
        model's errors, which recur stride after stride."""
        if self._last_profile is None:
            return None
        usual_torque(self._last_profile, self._k, self._last_n, self._limb_phase, self._usual)
        return self._usual

    def _spell(self, first_cycle: int) -> int:
        """The cycles of a spell that began at ``first_cycle``, before this one."""
        return self.cycle_count - first_cycle

    def _cycles(self, duration_s: float) -> int:
        return round(duration_s / self.dt)

    def _drive(self, sensors: dict, t: float) -> None:
        if self.state is State.HOMING:
            target, target_velocity = self._homing.at(self._spell(self._homing_from) * self.dt)
            self._write(self.device.home(sensors, target, target_velocity, self.supervisor.velocity))
        elif self.state is State.RUNNING:
            rejoining = self.supervisor.rejoining(t)  # the legs on their way back
            if rejoining and self.device.rejoins_gradually:
                self._write(self.device.command(sensors, share=self._rejoin_share()))
            else:
                self._write(self.device.command(sensors))
            self._yielded = self._yielded or rejoining
        elif self.state is State.COMPLIANT:
            self._write(self.device.command(sensors, share=self.device.compliant_share))
            self._yielded = True
            if self._spell(self._compliant_from) >= self._cycles(self.limits.interaction_hold_s):
                self.state = State.RUNNING  # the walk resumes; an excess soon again is a persisting one
                self.supervisor.recovered(t)
                self._rejoin_from = self.cycle_count
        elif self.state is State.SAFE_HOLD:
            if self._spell(self._safe_from) < self._cycles(self.limits.compliant_hold_s):
                if self._hold_posture is None:
                    # the posture the fault found: the last reading the supervisor passed (this cycle's, unless it
                    # raised the fault: a spike, a sensor out of its place), inside the patient's range
                    low, high = self.supervisor.range_of_motion
                    self._hold_posture = np.clip(self._posture, low, high)
                self._write(self.device.hold(sensors, self.supervisor.velocity, self._hold_posture))
            else:
                self._brake()

    def _rejoin_share(self) -> float:
        """The drives' feedback share while the legs rejoin the reference after a compliant spell, where the device
        ``rejoins_gradually``: from the spell's share back to whole along a minimum-jerk ramp over ``rejoin_s``."""
        share, _ = self._rejoin.at(self._spell(self._rejoin_from) * self.dt)
        return float(share)

    def _brake(self) -> None:
        self.device.brake()
        self._last_command = None
        self.state = State.BRAKED

    def _act(self, code: str) -> None:
        action = CODES[code].action
        if action is Action.SAFE_STATE:
            self._enter_safe_state()
        elif action is Action.BRAKE:
            self._brake()
        elif action is Action.CONTROLLED_STOP:
            self.stop()
        elif action is Action.COMPLIANT and self.state is State.RUNNING:
            self.state = State.COMPLIANT
            self._compliant_from = self.cycle_count
        elif action is Action.COMPLIANT and self.state is State.HOMING:  # no walk to yield within: stop the move
            self._enter_safe_state()
        elif action is Action.STOP_ADAPTATION:
            self.adaptation_enabled = False

    def _enter_safe_state(self) -> None:
        if self.state in (State.HOMING, State.RUNNING, State.COMPLIANT):
            self.state = State.SAFE_HOLD
            self._safe_from = self.cycle_count
            self._hold_posture = None  # taken by the hold's first cycle
        elif self.state is State.STOPPED:
            self._brake()

    def _end_stride(self) -> None:
        n = self._k
        profile = np.empty((self.device.n_bins, self._measured.shape[1]))
        active_rms = np.empty(self._measured.shape[1])
        bins, counts = phase_bins(n, self.device.n_bins, self._channels.limb_phase)
        joints = self._measured.shape[1]
        no_record = np.empty((0, 1 + self._samples.shape[1]))  # the session's recorder has the rows already
        unwatched = np.empty((0, joints), dtype=np.int64)
        finite = summarise_samples(self._samples, n, self._measured, self._truth, bins, counts, profile, active_rms,
                                   0, self.dt, 1, no_record, 0, unwatched, unwatched, np.empty(joints),
                                   np.empty(joints)) >= 0
        # a stride with a compliant spell is no walk's usual one: neither the next stride's interaction is measured
        # against it, nor does the law adapt to the drives' giving way (the estimator takes the whole command)
        if finite and not self._yielded:
            self._last_profile, self._last_n = profile, n
            if self.adaptation_enabled:
                self.worker.submit(self.stride, n * self.dt, profile, self.params)
                self._unanswered.append(self.stride)
        # the newest result in: this stride's from a worker that answers at once, else an earlier stride's
        result = self.worker.result()
        self._previous = self.params
        if not self.adaptation_enabled:
            self._unanswered.clear()
        if result is not None:
            self._unanswered = [s for s in self._unanswered if s > result.stride]
            self._apply(result)
        elif self.adaptation_enabled and self._unanswered and self.stride - self._unanswered[0] >= STALLED_STRIDES:
            self.raise_fault("ADAPTATION_STALLED", f"no answer for stride {self._unanswered[0]} after "
                             f"{self.stride - self._unanswered[0]} more strides: adaptation off, the reference kept")
            self._unanswered.clear()
        self._yielded = self.state is State.COMPLIANT  # a spell across the heel strike marks the next stride too
        self.stride += 1
        self._k = 0
        self.device.start_stride(self.stride, self._previous, self.params)

    def _apply(self, result: StrideResult) -> None:
        t, cycle = self.time_s, self.cycle_count
        if not self.adaptation_enabled or result.stride < self._adapting_since:
            return  # from a stride before adaptation was (re-)enabled: stale
        if result.error is not None or not np.all(np.isfinite(result.params)):
            self.log.raise_fault("ADAPTATION_ERROR", t, cycle, result.error or "non-finite reference parameters")
            self.adaptation_enabled = False
            return
        if result.stride < self.stride - 1:  # a worker in parallel answers during the next stride, not later
            self.log.raise_fault("ADAPTATION_LATE", t, cycle, f"the result for stride {result.stride} came at the end "
                                 f"of stride {self.stride}")
        params = result.params
        if self.bounds is not None:
            params, clipped = self.bounds.apply(self.params, params)
            held = self.device.hold_in_range(params)  # a step clipped alone could leave the range of motion
            clipped = clipped or not np.array_equal(held, params)
            params = held
            if clipped:
                self.log.raise_fault("ADAPTATION_BOUND", t, cycle, "clipped to the therapist's range and step: "
                                     + ", ".join(f"{v:.4g}" for v in params))
        self.params = params

    # -- what the dashboard shows --------------------------------------------------------------------------
    def status_state(self) -> str:
        """``state`` for /api/status: 'estop' while an emergency stop is latched, 'fault' while another
        high-priority fault is, else the session's state."""
        codes = {f.code for f in self.supervisor.latched}
        if "ESTOP" in codes:
            return "estop"
        if codes:
            return "fault"
        return self.state.value

