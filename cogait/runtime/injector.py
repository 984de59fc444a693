"""A fault injector around a simulated device's runtime adapter and its adaptation worker, for the tests of every
fault code and for rehearsing faults from the dashboard.

Each injected fault starts at a cycle (the adapter's own count of reads) and lasts ``cycles`` reads:

- ``drop``: the readings are lost; the device hands back its last one again (sequence and values);
- ``delay``: the readings arrive ``lag`` cycles late (each with its own, older sequence number);
- ``freeze``: the values repeat exactly while the sequence goes on (a sensor stuck behind a live bus): every
  channel, or one (``quantity`` "angle" or "torque" at ``leg``, ``joint``);
- ``nan``: one channel reads NaN;
- ``spike``: ``angle_deg`` [deg] and/or ``torque_nm`` [N m] added to one joint's reading;
- ``drift``: one joint's angle reading slips at ``rate_deg_s`` [deg/s] (a potentiometer loose on its shaft);
- ``spasm``: a real push, not a reading's: the simulated patient's legs pull toward a posture ``hip_deg``,
  ``knee_deg`` [deg] away from the gait they want, through the patient's own spring-dampers (both legs; the
  patient acts only from its onset stride on, so a spasm that ends before it pulls nothing: the server refuses it);
- ``device_error``: reading the sensors raises;
- ``drive_loss``: the drives give ``share`` of the command (0: an amplifier that stopped, the leg left to gravity);
- ``command_nan``: the controller's command reads NaN at ``leg``, ``joint``;
- ``command_scale``: the controller's command multiplied by ``scale`` (a gain gone wrong);
- ``law_error``: the adaptation law raises (on the worker, at the next stride it adapts);
- ``law_hang``: the adaptation law never returns (on the worker, from the next stride it adapts).

The real loop process adds what only it can do (:mod:`cogait.runtime.process`, :meth:`cogait.runtime.host.
RuntimeHost.inject`): ``stall`` (the loop sleeps ``ms`` once), ``slow`` (the loop sleeps ``ms`` in each of ``cycles``
cycles), ``server_silent`` (the server's heartbeat stops for ``ms``), ``drive_trip`` (the drives' watchdog cuts them
by itself), the server worker's laws (``law_error``, ``law_hang``, ``law_slow`` answering after ``s``,
``law_jump`` asking a step beyond the therapist's) and the recorder's ``recording_fail``.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from cogait.units import RAD_PER_DEG

KINDS = ("drop", "delay", "freeze", "nan", "spike", "drift", "spasm", "device_error", "drive_loss", "command_nan",
         "command_scale", "law_error", "law_hang")


class InjectedError(RuntimeError):
    """The error an injected device or law fault raises."""


@dataclass
class Injection:
    kind: str
    start: int
    cycles: int
    leg: int = 0
    joint: int = 0
    angle_deg: float = 0.0
    torque_nm: float = 0.0
    lag: int = 5
    quantity: str = "all"
    share: float = 0.0
    scale: float = 3.0
    rate_deg_s: float = 100.0
    hip_deg: float = 0.0
    knee_deg: float = 0.0

    def active(self, k: int) -> bool:
        return self.start <= k < self.start + self.cycles


class FaultInjector:
    """``device`` (a runtime adapter) with faults injected into what it reads; everything else passes through."""

    def __init__(self, device):
        self._device = device
        self._injections: list[Injection] = []
        self._reads = 0
        self._last: dict | None = None
        self._history: deque = deque(maxlen=64)

    def __getattr__(self, name):
        return getattr(self._device, name)

    def inject(self, kind: str, start: int | None = None, cycles: int = 1, **options) -> Injection:
        """Schedule a fault of ``kind`` from read ``start`` (None: the next) for ``cycles`` reads."""
        if kind not in KINDS:
            raise ValueError(f"injected fault {kind!r}; allowed: {', '.join(KINDS)}")
        if kind == "freeze" and options.get("quantity", "all") not in ("all", "angle", "torque"):
            raise ValueError(f"freeze quantity {options['quantity']!r}; allowed: all, angle, torque")
        injection = Injection(kind, self._reads if start is None else start, cycles, **options)
        self._injections.append(injection)
        return injection

    def clear(self) -> None:
        self._injections.clear()

    def _now(self, kind: str) -> Injection | None:
        for injection in self._injections:
            if injection.kind == kind and injection.active(self._reads):
                return injection
        return None

    def read(self) -> dict:
        k = self._reads
        try:
            if self._now("device_error"):
                raise InjectedError(f"injected device error at read {k}")
            fresh = self._device.read()
            fresh = {"angle": fresh["angle"].copy(), "drive_torque": fresh["drive_torque"].copy(),
                     "sequence": fresh["sequence"]}
            self._history.append(fresh)
            out = fresh
            if self._now("drop") and self._last is not None:
                out = self._last
            delay = self._now("delay")
            if delay is not None and len(self._history) > delay.lag:
                out = self._history[-1 - delay.lag]
            freeze = self._now("freeze")
            if freeze is not None and self._last is not None:
                if freeze.quantity == "all":
                    out = {"angle": self._last["angle"].copy(), "drive_torque": self._last["drive_torque"].copy(),
                           "sequence": out["sequence"]}
                else:
                    key = {"angle": "angle", "torque": "drive_torque"}[freeze.quantity]
                    out = {"angle": out["angle"].copy(), "drive_torque": out["drive_torque"].copy(),
                           "sequence": out["sequence"]}
                    out[key][freeze.leg, freeze.joint] = self._last[key][freeze.leg, freeze.joint]
            nan = self._now("nan")
            spike = self._now("spike")
            drift = self._now("drift")
            if drift is not None:
                out = {"angle": out["angle"].copy(), "drive_torque": out["drive_torque"], "sequence": out["sequence"]}
                slipped = drift.rate_deg_s * (k - drift.start + 1) * self._device.dt
                out["angle"][drift.leg, drift.joint] += slipped * RAD_PER_DEG
            if nan is not None or spike is not None:
                out = {"angle": out["angle"].copy(), "drive_torque": out["drive_torque"].copy(),
                       "sequence": out["sequence"]}
                if nan is not None:
                    out["angle"][nan.leg, nan.joint] = np.nan
                if spike is not None:
                    out["angle"][spike.leg, spike.joint] += spike.angle_deg * RAD_PER_DEG
                    out["drive_torque"][spike.leg, spike.joint] += spike.torque_nm
            self._last = out
            return out
        finally:
            self._reads += 1


    def command(self, sensors: dict, share: float = 1.0) -> np.ndarray:
        command = self._device.command(sensors, share)
        nan = self._active_since_read("command_nan")
        if nan is not None:
            command = command.copy()
            command[nan.leg, nan.joint] = np.nan
        scale = self._active_since_read("command_scale")
        return command * scale.scale if scale is not None else command

    def step(self, sensors: dict, row: np.ndarray) -> None:
        spasm = self._active_since_read("spasm")
        if spasm is not None:
            self._device.offset_patient(spasm.hip_deg * RAD_PER_DEG, spasm.knee_deg * RAD_PER_DEG)
        try:
            self._device.step(sensors, row)
        finally:
            if spasm is not None:
                self._device.offset_patient(0.0, 0.0)

    def write(self, command: np.ndarray) -> None:
        loss = self._active_since_read("drive_loss")
        self._device.write(command * loss.share if loss is not None else command)

    def _active_since_read(self, kind: str) -> Injection | None:
        """An injection of ``kind`` active for the cycle whose reading was the last one (its read counted)."""
        for injection in self._injections:
            if injection.kind == kind and injection.active(self._reads - 1):
                return injection
        return None


class FaultyWorker:
    """An adaptation worker whose law raises while the injector says so (``law_error``)."""

    def __init__(self, worker, injector: FaultInjector):
        self._worker = worker
        self._injector = injector

    def __getattr__(self, name):
        return getattr(self._worker, name)

    def submit(self, stride, duration_s, profile, params) -> None:
        injections = self._injector._injections
        if any(i.kind == "law_hang" and i.start <= self._injector._reads for i in injections):
            return  # an inline worker cannot hang without hanging the loop: it never answers instead
        due = [i for i in injections if i.kind == "law_error" and i.start <= self._injector._reads]
        if not due:
            self._worker.submit(stride, duration_s, profile, params)
            return
        injections.remove(due[0])  # one stride's law raises
        law = self._worker.law
        self._worker.law = RaisingLaw()
        try:
            self._worker.submit(stride, duration_s, profile, params)
        finally:
            self._worker.law = law


class RaisingLaw:
    """A law that raises (``law_error``): once, then ``then`` adapts (None: it raises every time)."""

    def __init__(self, then=None):
        self.then = then
        self.raised = False

    def adapt(self, data):
        if self.then is not None and self.raised:
            return self.then.adapt(data)
        self.raised = True
        raise InjectedError("injected error in the adaptation law")


class SlowLaw:
    """A law that answers after ``seconds`` (``law_slow``): a result that comes more than a stride late."""

    def __init__(self, seconds: float):
        self.seconds = seconds

    def adapt(self, data):
        import time

        time.sleep(self.seconds)
        return np.asarray(data.params, dtype=np.float64).copy(), {}


class JumpingLaw:
    """A law that asks for ``step`` more than the parameters in force (``law_jump``): clipped by the session."""

    def __init__(self, step: np.ndarray):
        self.step = np.asarray(step, dtype=np.float64)

    def adapt(self, data):
        return np.asarray(data.params, dtype=np.float64) + self.step, {}


class HangingLaw:
    """A law that never returns (``law_hang``) until ``release`` is set: a thread worker's law stuck in a solver."""

    def __init__(self, release):
        self.release = release

    def adapt(self, data):
        self.release.wait()
        raise InjectedError("the hanging law was released")
