"""The server process's side of a running session: the loop process, a monitor that files the loop's published
cycles (timing statistics, the recorder, the dashboard's signal feed), and the operator's commands, each checked
(type, unit, range) before it reaches the loop.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np

from cogait.errors import ConfigError
from cogait.mapping import to_mapping
from cogait.runtime.process import LoopGone, LoopOptions, LoopProcess
from cogait.runtime.shared import STATES
from cogait.runtime.timing import LoopStats

MONITOR_EVERY_S = 0.02
#: how long a walk may go on with no dashboard connected before the NO_OPERATOR alarm [s]
NO_OPERATOR_S = 5.0
#: how long the e-stop's caller waits for the loop to confirm its safe state [s]
ESTOP_CONFIRM_S = 0.5
#: the dashboard's signal history: 10 s at 100 Hz
HISTORY_ROWS = 1000
DECIMATE = 10
#: the adapted strides the page can draw after a reload (about 5.5 hours of 2 s strides)
HISTORY_STRIDES = 10_000


_CHANNEL = {"cycles": (1, 60_000, "cycles"), "leg": (0, 1, ""), "joint": (0, 1, ""), "after": (0, 60_000, "cycles")}
#: what a rehearsal may inject (:meth:`RuntimeHost.inject`): kind -> {field: (low, high, unit)}; the README lists
#: them. In the loop: the sensors' and the command's faults (cogait.runtime.injector), ``stall`` (the loop sleeps
#: ``ms``); in the server: the law's hang, the server's silence, the recorder's failure
INJECTABLE = {
    "drop": _CHANNEL, "delay": {**_CHANNEL, "lag": (1, 50, "cycles")}, "freeze": {**_CHANNEL, "quantity": (None,) * 3},
    "nan": _CHANNEL, "spike": {**_CHANNEL, "angle_deg": (-180.0, 180.0, "deg"), "torque_nm": (-2000.0, 2000.0, "N m")},
    "drift": {**_CHANNEL, "rate_deg_s": (-1000.0, 1000.0, "deg/s")},
    "spasm": {"cycles": _CHANNEL["cycles"], "after": _CHANNEL["after"], "hip_deg": (-60.0, 60.0, "deg"),
              "knee_deg": (-60.0, 60.0, "deg")}, "device_error": _CHANNEL,
    "drive_loss": {**_CHANNEL, "share": (0.0, 1.0, "")}, "command_nan": _CHANNEL,
    "command_scale": {**_CHANNEL, "scale": (-100.0, 100.0, "")}, "stall": {"ms": (1.0, 5000.0, "ms")},
    "slow": {"cycles": (1, 1000, "cycles"), "ms": (0.1, 5.0, "ms")}, "drive_trip": {},
    "law_error": {}, "law_hang": {}, "law_slow": {"s": (0.1, 30.0, "s")}, "law_jump": {"step": (-1.0, 1.0, "")},
    "server_silent": {"ms": (1.0, 10_000.0, "ms")}, "recording_fail": {},
}


def json_options(options: dict) -> str:
    import json

    return json.dumps(options, sort_keys=True)


class CommandError(ValueError):
    """An operator's command that is not allowed: ``message`` says what is, HTTP ``status`` 400, 404, 409 or 429."""

    def __init__(self, message: str, status: int = 400):
        super().__init__(message)
        self.status = status


class RateLimit:
    """A token bucket: ``rate`` commands per second on average, bursts of ``burst``."""

    def __init__(self, rate: float = 10.0, burst: int = 20):
        self.rate, self.burst = rate, burst
        self._tokens = float(burst)
        self._last = time.monotonic()
        self._lock = threading.Lock()

    def take(self) -> bool:
        with self._lock:
            now = time.monotonic()
            self._tokens = min(self.burst, self._tokens + (now - self._last) * self.rate)
            self._last = now
            if self._tokens < 1.0:
                return False
            self._tokens -= 1.0
            return True


def _number(key: str, value, low: float, high: float, unit: str) -> float:
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 1e15:  # float() would overflow
        raise CommandError(f"{key}: an integer of {len(str(abs(value)))} digits is out of range; allowed: "
                           f"[{low:g}, {high:g}] {unit}".strip())
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CommandError(f"{key}: {value!r} is not a number; allowed: a number in [{low:g}, {high:g}] {unit}".strip())
    if not low <= value <= high:
        raise CommandError(f"{key}: {value:g} is out of range; allowed: [{low:g}, {high:g}] {unit}".strip())
    return float(value)


class RuntimeHost:
    """A session of ``device`` under ``config`` in its loop process, recorded into ``record_dir`` when given."""

    def __init__(self, device: str, config, options: LoopOptions | None = None, record_dir: Path | None = None,
                 deadman_s: float | None = None):
        self.config = config
        self.options = options if options is not None else LoopOptions()
        self.recorder = None
        self.deadman_s = deadman_s  # with no dashboard for this long while walking: a controlled stop
        self.clients = 0  # dashboards connected (the server counts its WebSockets)
        self.strides: deque = deque(maxlen=HISTORY_STRIDES)  # the adaptation's records, for a page opened late
        self._alone_since: float | None = None  # when the last dashboard left while walking (monotonic)
        self._no_operator_raised = False
        self._faults_at_reset = 0  # the faults before the operator's last reset: later ones are the alarms
        self.loop = LoopProcess(device, config, self.options, on_fault=self._on_fault, on_stride=self._on_stride,
                                on_loop_gone=self._on_loop_gone)
        self.device = self.loop.device
        self.signals = self.loop.shared.signals
        self.period_ns = round(1e9 / self.options.rate_hz)
        self.stats = LoopStats(self.period_ns)
        self.commands = RateLimit()
        self.history: deque = deque(maxlen=HISTORY_ROWS)  # every DECIMATE-th row
        self.history_count = 0
        self._next_history = 0
        self.lost = 0
        self._next = 0
        self._held: np.ndarray | None = None  # the last row's timing, filed with the next batch
        self._lock = threading.Lock()
        self._status_cache: tuple[float, dict] | None = None
        self.estop_sent_s: float | None = None
        #: the e-stop listener's port on 127.0.0.1 (cogait serve sets it), which the page's button calls first
        self.estop_port: int | None = None
        self.last_time_s = 0.0  # the session time of the last cycle the monitor filed
        self._stop = threading.Event()
        if record_dir is not None:
            from cogait.runtime.recorder import Recorder

            stride_params = [(name, "rad" if self.device.param_limits(name)[2] == "deg" else "1")
                             for name in self.device.param_names]
            self.recorder = Recorder(record_dir, self.signals, to_mapping(config), config.seed,
                                     on_failure=self._on_recording_failed, stride_params=stride_params)
        self._monitor = threading.Thread(target=self._watch, daemon=True, name="cogait-monitor")
        self._monitor.start()

    # -- the monitor ------------------------------------------------------------------------------------------
    def _watch(self) -> None:
        start_col = self.signals.names.index("start")
        late_col = self.signals.names.index("lateness")
        exec_col = self.signals.names.index("previous_execution")
        while not self._stop.wait(MONITOR_EVERY_S):
            rows, self._next, lost = self.loop.shared.rows_since(self._next)
            self.lost += lost
            if rows.shape[0] == 0:
                continue
            # each row carries the previous cycle's execution: a cycle is filed with the next row, so the last
            # row waits for the next batch
            timing = rows[:, [start_col, late_col, exec_col]]
            if self._held is not None and not lost:
                timing = np.vstack([self._held, timing])
            self._held = timing[-1:]
            start = np.round(timing[:, 0] * 1e9).astype(np.int64)
            late = np.round(timing[:, 1] * 1e3).astype(np.int64)
            execution = np.round(timing[:, 2] * 1e3).astype(np.int64)
            with self._lock:
                if lost:
                    self.stats.gap()
                self.stats.add_many(start[:-1], (start - late)[:-1], start[:-1] + execution[1:])
                if self.recorder is not None:
                    self.recorder.overruns = self.stats.overruns
                    self.recorder.put(rows)
                self.last_time_s = float(rows[-1, 1])
                for row in rows[(-self._next_history) % DECIMATE::DECIMATE]:
                    self.history.append(row)
                    self.history_count += 1
                self._next_history = self._next
            self._watch_operator(STATES[int(rows[-1, 2])])

    def _watch_operator(self, state: str) -> None:
        """NO_OPERATOR: a walk with no dashboard connected for NO_OPERATOR_S (with ``deadman_s``, a controlled
        stop after that long)."""
        walking = state in ("homing", "running", "compliant")
        if not walking or self.clients > 0:
            self._alone_since, self._no_operator_raised = None, False
            return
        now = time.monotonic()
        if self._alone_since is None:
            self._alone_since = now
        alone = now - self._alone_since
        if alone >= NO_OPERATOR_S and not self._no_operator_raised:
            self._no_operator_raised = True
            self._server_fault("NO_OPERATOR", f"no dashboard connected for {NO_OPERATOR_S:g} s while walking")
        if self.deadman_s is not None and alone >= self.deadman_s:
            try:
                self.loop.send("stop")
            except LoopGone:
                pass
            self._alone_since = None
            self._record_command("stop", "accepted", "deadman", value=f"no dashboard for {self.deadman_s:g} s")

    def _server_fault(self, code: str, detail: str) -> dict:
        """A fault the server found and the loop cannot raise (it is gone) or need not act on (an alarm)."""
        from cogait.runtime.faults import CODES

        kind = CODES[code]
        fault = {"code": code, "time_s": self.last_time_s, "cycle": int(self.loop.status()[0]["cycle_count"]),
                 "detail": detail, "priority": kind.priority.name.lower(), "action": kind.action.value}
        self.loop.faults.append(fault)
        self._on_fault(fault)
        return fault

    def _on_loop_gone(self, exit_code) -> None:
        self._server_fault("LOOP_GONE", f"the loop process ended (exit code {exit_code}); the drives' watchdog "
                                        "took the torque off and braked")

    def _on_recording_failed(self, text: str) -> None:
        try:
            self.loop.send("raise", "RECORDING_FAILED", text)
        except LoopGone:
            pass

    def _record_command(self, cmd: str, outcome: str, source: str, key=None, value=None) -> None:
        if self.recorder is None:
            return
        from cogait.runtime.recorder import command_payload

        self.recorder.event("/commands", command_payload(self.last_time_s, cmd, outcome, source, key, value))

    def _on_fault(self, fault: dict) -> None:
        if self.recorder is not None:
            self.recorder.event("/faults", fault)

    def stride_history(self) -> list[dict]:
        """Every stride adapted so far (the newest HISTORY_STRIDES): number, duration [s], the parameters from the
        next stride on (d in degrees), the law's error; what a page opened mid-session draws."""
        scale = [self.device.param_limits(name)[3] for name in self.device.param_names]
        return [{"stride": r["stride"], "duration_s": r["duration_s"], "error": r["error"],
                 "params": {name: value / s for name, value, s in zip(self.device.param_names, r["params"], scale,
                                                                      strict=True)}}
                for r in list(self.strides)]

    def _on_stride(self, record: dict) -> None:
        self.strides.append(record)
        if self.recorder is not None:  # stamped with the session time of the last cycle filed
            self.recorder.event("/strides", record | {"time_s": self.last_time_s})

    # -- what the API reads -------------------------------------------------------------------------------------
    def status(self, max_age_s: float = 0.05) -> dict:
        """The session's status, at most ``max_age_s`` old (many dashboards ask many times a second)."""
        with self._lock:
            cached = self._status_cache
        read_at = time.monotonic()
        if cached is not None and read_at - cached[0] < max_age_s:
            return cached[1]
        status = self._status()
        with self._lock:  # a slower reader that started earlier must not put back an older status
            if self._status_cache is None or self._status_cache[0] < read_at:
                self._status_cache = (read_at, status)
        return status

    def _status(self) -> dict:
        status, params = self.loop.status()
        alive = bool(status["alive"]) and not self.loop.gone
        with self._lock:
            summary = self.stats.summary()
        jitter = summary["period_jitter_us"]
        return {
            "state": STATES[int(status["state"])] if alive else "loop_gone",
            "alive": alive,
            "cycle_count": int(status["cycle_count"]),
            "stride": int(status["stride"]),
            "rate_hz": self.options.rate_hz,
            "period_jitter_us": {"p50": jitter["p50"], "p99": jitter["p99"], "p99.9": jitter["p99.9"],
                                 "max": jitter["max"], "since_start": jitter["since_start"]},
            "execution_us": {k: summary["execution_us"][k] for k in ("p50", "p99", "max")},
            "overruns": int(status["overruns"]),
            "skipped": int(status["skipped"]),
            "faults": list(self.loop.faults),
            "params": self._params_dict(params),
            # the loop's own flag: it turns adaptation off itself on an ADAPTATION_ERROR
            "adaptation": {"enabled": bool(status["adaptation_enabled"]), "algorithm": self.loop.algorithm,
                           "w": self.loop.extent, "strides_lost": self.loop.strides_lost},
            "gains": {key: self.device.gain(key) for key in self.device.gain_keys},
            "gain_limits": {key: {"low": low, "high": high, "unit": unit}
                            for key, (_, _, unit, low, high) in self.device.gain_keys.items()},
            "bounds": self._bounds_dict(),
            "recording": None if self.recorder is None else {
                "path": str(self.recorder.path), "records": self.recorder.records, "dropped": self.recorder.dropped,
                "flushed_records": self.recorder.flushed_records, "error": self.recorder.error},
            "lost_rows": self.lost,
            "loop": {"cpu": self.loop.cpu, "realtime": self.loop.realtime, "spin_s": self.loop.spin_s},
            "estop_sent_s": self.estop_sent_s,
            "estop_port": self.estop_port,
            # the start of the loop's cycle that acted on the last e-stop (the monotonic clock, as estop_sent_s)
            "estop_safe_s": float(self.loop.estop_seen()[1]) or None,
            "heartbeat_age_ms": round(self.loop.watchdog.heartbeat_age_s * 1e3, 1),
            "drives_tripped": self.loop.watchdog.tripped,
            "alarms": self._alarms(alive, STATES[int(status["state"])]),
        }

    def _params_dict(self, params: np.ndarray) -> dict:
        """The reference's parameters, d in degrees (DESIGN.md: degrees at the edges)."""
        return {name: float(params[i]) / self.device.param_limits(name)[3]
                for i, name in enumerate(self.device.param_names)}

    def _alarms(self, alive: bool, state: str) -> list[dict]:
        """What the page must show now, highest priority first: each with its code, priority and text (IEC
        60601-1-8: an alarm lasts while its condition does; a latched fault's until the operator's reset)."""
        from cogait.runtime.faults import CODES, Action, Priority

        alarms = []

        def alarm(code: str, text: str, since_s: float | None = None) -> None:
            alarms.append({"code": code, "priority": CODES[code].priority.name.lower(), "text": text,
                           "since_s": since_s})

        age_ms = self.loop.watchdog.heartbeat_age_s * 1e3
        if not alive:
            alarm("LOOP_GONE", "the loop process has ended: the drives' watchdog braked them; every command but the "
                               "status is refused. Restart cogait serve.")
        elif age_ms > self.options.stall_ms:
            alarm("LOOP_STALL", f"the loop has been silent for {age_ms:.0f} ms")
        if self.loop.watchdog.tripped and alive:
            alarm("DRIVE_WATCHDOG", "the drives' watchdog has taken the torque off and braked (reset to release)")
        recent = self.loop.faults[self._faults_at_reset:]
        latched = state in ("fault", "estop")
        seen = set()
        for fault in reversed(recent):
            kind = CODES[fault["code"]]
            if fault["code"] in seen or fault["code"] in ("LOOP_GONE",):
                continue
            if kind.action in (Action.SAFE_STATE, Action.BRAKE) and latched:
                seen.add(fault["code"])
                alarm(fault["code"], fault["detail"], fault["time_s"])
        if self.recorder is not None and self.recorder.error is not None:
            alarm("RECORDING_FAILED", f"the recording failed: {self.recorder.error}")
        adaptation_off = not bool(self.loop.status()[0]["adaptation_enabled"])
        for fault in reversed(recent):
            if fault["code"] in ("ADAPTATION_STALLED", "ADAPTATION_ERROR") and adaptation_off:
                alarm(fault["code"], fault["detail"], fault["time_s"])
                break
        if self._no_operator_raised:
            alarm("NO_OPERATOR", f"no dashboard connected while walking (for over {NO_OPERATOR_S:g} s)")
        order = {Priority.HIGH.name.lower(): 0, Priority.MEDIUM.name.lower(): 1, Priority.LOW.name.lower(): 2}
        return sorted(alarms, key=lambda a: order[a["priority"]])

    def _bounds_dict(self) -> dict:
        b = self.loop.bounds
        out = {}
        for i, name in enumerate(self.device.param_names):
            scale = self.device.param_limits(name)[3]
            out[name] = [float(b.lower[i]) / scale, float(b.upper[i]) / scale]
        return out

    def signal_frame(self, since: int) -> tuple[list[list[float]], int]:
        """The dashboard's signal rows (every DECIMATE-th cycle's) after history position ``since`` (at most
        HISTORY_ROWS), and the next position."""
        with self._lock:
            total = self.history_count
            fresh = min(total - since, len(self.history))
            rows = [self.history[i].tolist() for i in range(len(self.history) - fresh, len(self.history))] \
                if fresh > 0 else []
        return rows, total

    # -- the operator's commands --------------------------------------------------------------------------------
    def command(self, body, source: str = "operator") -> dict:
        """Check and carry out one command; returns the new status (CommandError when not allowed). Once the loop
        is gone every command is refused (503); stop and e-stop are never rate-limited."""
        cmd = body.get("cmd") if isinstance(body, dict) else None
        if self.loop.gone:
            raise CommandError(f"{cmd or 'command'}: the loop process has ended; the drives' watchdog braked them. "
                               "Only the status answers: restart cogait serve", status=503)
        if cmd == "estop":
            if not body.get("sent"):
                try:
                    self.emergency_stop()  # before anything else, and never rate-limited
                except LoopGone as error:
                    raise CommandError(f"estop: {error}", status=503) from None
        elif cmd != "stop" and not self.commands.take():
            raise CommandError("too many commands; allowed: 10 per second on average (stop and estop are never "
                               "limited)", status=429)
        if not isinstance(body, dict) or not isinstance(cmd, str):
            raise CommandError('a command is a JSON object with a string "cmd"; allowed: start, stop, estop, '
                               'reset, set, adaptation')
        try:
            self._carry_out(cmd, body)
        except CommandError as error:
            self._record_command(cmd, f"{error.status} {error}", source, body.get("key"), body.get("value"))
            raise
        except LoopGone as error:
            self._record_command(cmd, f"503 {error}", source, body.get("key"), body.get("value"))
            raise CommandError(f"{cmd}: {error}", status=503) from None
        self._record_command(cmd, "accepted", source, body.get("key"),
                             body.get("value", body.get("enabled")))
        return self.status(max_age_s=0.0)

    def _carry_out(self, cmd: str, body: dict) -> None:
        if cmd in ("start", "stop", "reset"):
            self.loop.send(cmd)
            # the status shows the command's effect within a few cycles; a refusal is said
            wanted = {"start": ("homing", "running"), "stop": ("safe_hold", "braked", "stopped"),
                      "reset": ("stopped",)}[cmd]
            if not self.loop.wait_for(lambda s: STATES[int(s["state"])] in wanted, timeout_s=0.5):
                state = STATES[int(self.loop.status()[0]["state"])]
                latched = ", ".join(sorted({f["code"] for f in self.loop.faults[-20:]})) or "none"
                why = {"start": f"refused in state {state!r}: a latched fault needs a reset first (recent faults: "
                                f"{latched})",
                       "reset": f"refused in state {state!r}: the safe state must reach the brakes first "
                                f"(about {self.loop.device_hold_s:g} s)",
                       "stop": f"nothing to stop in state {state!r}"}[cmd]
                raise CommandError(f"{cmd}: {why}", status=409)
            if cmd == "reset":
                self.loop.watchdog.release()
                self._faults_at_reset = len(self.loop.faults)
        elif cmd == "estop":
            if not self.wait_for_estop(ESTOP_CONFIRM_S):
                raise CommandError("estop: sent, but the loop did not confirm its safe state within 0.5 s", 503)
            self.loop.wait_for(lambda s: STATES[int(s["state"])] == "estop", timeout_s=0.05)  # the status, too
        elif cmd == "adaptation":
            enabled = body.get("enabled")
            if not isinstance(enabled, bool):
                raise CommandError(f"adaptation: enabled {enabled!r}; allowed: true or false")
            self.loop.set_adaptation(enabled)
            self.loop.wait_for(lambda s: bool(s["adaptation_enabled"]) == enabled, timeout_s=0.2)
        elif cmd == "set":
            self._set(body.get("key"), body.get("value"))
        else:
            raise CommandError(f"unknown command {cmd!r}; allowed: start, stop, estop, reset, set, adaptation")

    def emergency_stop(self, source: str = "api") -> None:
        """The e-stop, at once and never refused while there is a loop: written straight into shared memory, which
        the loop reads every cycle. Stamps when (:attr:`estop_sent_s`, the monotonic clock the loop's rows use)."""
        self.estop_sent_s = time.perf_counter()
        self.loop.emergency_stop(source)

    def wait_for_estop(self, timeout_s: float) -> bool:
        """Wait until the loop has acted on every e-stop request so far; whether it did within ``timeout_s``."""
        requests = self.loop.estop_requests()
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if self.loop.estop_seen()[0] >= requests:
                return True
            time.sleep(0.0005)
        return False

    def inject(self, body) -> dict:
        """A fault injected for a rehearsal (``cogait serve --inject-faults`` only): ``{"fault": KIND, ...}`` with
        KIND one of :data:`INJECTABLE` and that kind's fields. CommandError (404) when injection is off."""
        from cogait.runtime.injector import KINDS

        if not self.options.inject_faults:
            raise CommandError("fault injection is off: start cogait serve --inject-faults", status=404)
        if not isinstance(body, dict) or body.get("fault") not in INJECTABLE:
            raise CommandError(f"inject: fault {body.get('fault') if isinstance(body, dict) else body!r}; allowed: "
                               f"{', '.join(INJECTABLE)}")
        kind = body["fault"]
        options = {k: v for k, v in body.items() if k != "fault"}
        allowed = INJECTABLE[kind]
        unknown = sorted(set(options) - set(allowed))
        if unknown:
            raise CommandError(f"inject {kind}: unknown field {unknown[0]!r}; allowed: {', '.join(allowed) or 'none'}")
        for key, value in options.items():
            low, high, unit = allowed[key]
            options[key] = _number(f"inject {kind}.{key}", value, low, high, unit) if low is not None else value
        for key in ("cycles", "leg", "joint", "lag", "after"):
            if key in options:
                options[key] = int(options[key])
        if kind == "spasm":
            stride, acts_from = int(self.loop.status()[0]["stride"]), self.device.patient_acts_from
            # the furthest stride the spasm's last cycle can fall in, were every stride from now as short as the
            # adaptation's bounds (the page's) allow: one that ends before the onset pulls on a passive patient's
            # legs, i.e. on nothing
            last = options.get("after", 0) + options.get("cycles", 1) - 1
            reach = stride + last // self.device.shortest_stride_cycles(self.loop.bounds) + 1
            if reach < acts_from:  # said, not rehearsed: a spasm pulls through the patient's own muscles
                raise CommandError(f"inject spasm: the simulated patient is passive until stride {acts_from} (the "
                                   f"walk is at stride {stride}, and the spasm would end by stride {reach} at the "
                                   f"latest), so it would pull nothing; set patient.onset_stride lower in --config "
                                   f"to rehearse one sooner, or start it later with 'after' [cycles]", status=409)
        if kind == "law_hang":
            self.loop.hang_law()
        elif kind in ("law_error", "law_slow", "law_jump"):
            from cogait.runtime.injector import JumpingLaw, RaisingLaw, SlowLaw

            step = options.get("step", 0.2) * np.ones(len(self.device.param_names))
            self.loop.replace_law({"law_error": lambda: RaisingLaw,  # once, then the law itself
                                   "law_slow": lambda: SlowLaw(options.get("s", 3.0)),
                                   "law_jump": lambda: JumpingLaw(step)}[kind]())
        elif kind == "drive_trip":
            self.loop.trip_drives()
        elif kind == "server_silent":
            self.loop.watchdog.silence(options.get("ms", 1500.0) / 1e3)
        elif kind == "recording_fail":
            if self.recorder is None:
                raise CommandError("inject recording_fail: this session is not recorded (start with --record DIR)")
            self.recorder.fail("injected recording failure")
        elif kind in KINDS or kind in ("stall", "slow"):
            self.loop.send("inject", kind, options)
        self._record_command("inject", "accepted", "operator", kind, json_options(options))
        return {"injected": kind, **options}

    def set_keys(self) -> list[str]:
        return (["adaptation.w", "adaptation.algorithm"] + list(self.device.gain_keys)
                + [f"bounds.{p}.{end}" for p in self.device.param_names for end in ("low", "high")])

    def _set(self, key, value) -> None:
        if not isinstance(key, str):
            raise CommandError(f"set: key {key!r}; allowed: {', '.join(self.set_keys())}")
        if key == "adaptation.w":
            self.loop.set_law(extent=_number(key, value, 0.0, 10.0, ""))
            self.loop.send("adaptation", self.loop.adaptation_enabled)  # a refusal if the loop is gone
        elif key == "adaptation.algorithm":
            if value not in self.device.algorithms:
                raise CommandError(f"{key}: {value!r}; allowed: {', '.join(self.device.algorithms)}")
            self.loop.set_law(algorithm=value)
        elif key in self.device.gain_keys:
            _, _, unit, low, high = self.device.gain_keys[key]
            self.loop.send("gain", key, _number(key, value, low, high, unit))
            self.device.set_gain(key, float(value))  # the server's copy, for the status (the loop ramps to it)
        elif key.startswith("bounds.") and key.count(".") == 2:
            self._set_bound(key, value)
        else:
            raise CommandError(f"set: unknown key {key!r}; allowed: {', '.join(self.set_keys())}")

    def _set_bound(self, key: str, value) -> None:
        _, name, end = key.split(".")
        if name not in self.device.param_names or end not in ("low", "high"):
            raise CommandError(f"set: unknown key {key!r}; allowed: bounds.<{'|'.join(self.device.param_names)}>"
                               ".<low|high>")
        low, high, unit, scale = self.device.param_limits(name)
        x = _number(key, value, low, high, unit)
        i = self.device.param_names.index(name)
        b = self.loop.bounds
        lower, upper = b.lower.copy(), b.upper.copy()
        (lower if end == "low" else upper)[i] = x * scale
        if lower[i] > upper[i]:
            raise CommandError(f"{key}: {x:g} would put low above high; allowed: low <= high")
        nominal = self.device.params0[i]
        if not lower[i] <= nominal <= upper[i]:
            raise CommandError(f"{key}: {x:g} would exclude the nominal {nominal / scale:g} {unit}".strip())
        current = float(self.loop.status()[1][i])
        if not lower[i] <= current <= upper[i]:  # the reference would jump into the range at once
            raise CommandError(f"{key}: {x:g} would exclude the current {current / scale:.4g} {unit}; allowed: a "
                               "range that contains it".strip())
        try:  # the law adapts inside the range the page shows, not the config's
            self.loop.set_bounds(dataclasses.replace(b, lower=lower, upper=upper))
        except ConfigError as error:
            raise CommandError(f"{key}: {x:g}: {error}") from None

    def close(self) -> None:
        self._stop.set()
        self._monitor.join()
        self.loop.close()
        if self.recorder is not None:
            # the loop's last faults (the safe stop of a quit or a lost server) come over the pipe before it closes
            self.recorder.close()
