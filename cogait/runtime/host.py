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

from cogait.mapping import to_mapping
from cogait.runtime.process import LoopGone, LoopOptions, LoopProcess
from cogait.runtime.shared import STATES
from cogait.runtime.timing import LoopStats

MONITOR_EVERY_S = 0.02
#: the dashboard's signal history: 10 s at 100 Hz
HISTORY_ROWS = 1000
DECIMATE = 10


class CommandError(ValueError):
    """An operator's command that is not allowed: ``message`` says what is, HTTP ``status`` 400 or 429."""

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
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CommandError(f"{key}: {value!r} is not a number; allowed: a number in [{low:g}, {high:g}] {unit}".strip())
    if not low <= value <= high:
        raise CommandError(f"{key}: {value:g} is out of range; allowed: [{low:g}, {high:g}] {unit}".strip())
    return float(value)


class RuntimeHost:
    """A session of ``device`` under ``config`` in its loop process, recorded into ``record_dir`` when given."""

    def __init__(self, device: str, config, options: LoopOptions | None = None, record_dir: Path | None = None):
        self.config = config
        self.options = options if options is not None else LoopOptions()
        self.recorder = None
        self.loop = LoopProcess(device, config, self.options, on_fault=self._on_fault, on_stride=self._on_stride)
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
        self.last_time_s = 0.0  # the session time of the last cycle the monitor filed
        self._stop = threading.Event()
        if record_dir is not None:
            from cogait.runtime.recorder import Recorder

            self.recorder = Recorder(record_dir, self.signals, to_mapping(config), config.seed)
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

    def _on_fault(self, fault: dict) -> None:
        if self.recorder is not None:
            self.recorder.event("/faults", fault)

    def _on_stride(self, record: dict) -> None:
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
        alive = bool(status["alive"]) and self.loop.process.is_alive()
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
            "params": dict(zip(self.device.param_names, params.tolist(), strict=True)),
            # the loop's own flag: it turns adaptation off itself on an ADAPTATION_ERROR
            "adaptation": {"enabled": bool(status["adaptation_enabled"]), "algorithm": self.loop.algorithm,
                           "w": self.loop.extent, "strides_lost": self.loop.strides_lost},
            "gains": {key: self.device.gain(key) for key in self.device.gain_keys},
            "bounds": self._bounds_dict(),
            "recording": None if self.recorder is None else {
                "path": str(self.recorder.path), "records": self.recorder.records, "dropped": self.recorder.dropped,
                "flushed_records": self.recorder.flushed_records, "error": self.recorder.error},
            "lost_rows": self.lost,
            "loop": {"cpu": self.loop.cpu, "realtime": self.loop.realtime, "spin_s": self.loop.spin_s},
            "estop_sent_s": self.estop_sent_s,
        }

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
    def command(self, body) -> dict:
        """Check and carry out one command; returns the new status (CommandError when not allowed)."""
        if isinstance(body, dict) and body.get("cmd") == "estop":
            if not body.get("sent"):
                try:
                    self.emergency_stop()  # before anything else, and never rate-limited
                except LoopGone as error:
                    raise CommandError(f"estop: {error}", status=503) from None
        elif not self.commands.take():
            raise CommandError("too many commands; allowed: 10 per second on average", status=429)
        if not isinstance(body, dict) or not isinstance(body.get("cmd"), str):
            raise CommandError('a command is a JSON object with a string "cmd"; allowed: start, stop, estop, '
                               'reset, set, adaptation')
        cmd = body["cmd"]
        try:
            self._carry_out(cmd, body)
        except LoopGone as error:
            raise CommandError(f"{cmd}: {error}", status=503) from None
        return self.status(max_age_s=0.0)

    def _carry_out(self, cmd: str, body: dict) -> None:
        if cmd in ("start", "stop", "reset"):
            self.loop.send(cmd)
            # the status shows the command's effect within a few cycles; a refusal is said
            wanted = {"start": ("homing", "running"), "stop": ("safe_hold", "braked", "stopped"),
                      "reset": ("stopped",)}[cmd]
            if not self.loop.wait_for(lambda s: STATES[int(s["state"])] in wanted, timeout_s=0.2):
                state = STATES[int(self.loop.status()[0]["state"])]
                latched = ", ".join(sorted({f["code"] for f in self.loop.faults[-20:]})) or "none"
                why = {"start": f"refused in state {state!r}: a latched fault needs a reset first (recent faults: "
                                f"{latched})",
                       "reset": f"refused in state {state!r}: the safe state must reach the brakes first "
                                f"(about {self.loop.device_hold_s:g} s)",
                       "stop": f"nothing to stop in state {state!r}"}[cmd]
                raise CommandError(f"{cmd}: {why}", status=409)
        elif cmd == "estop":
            if not self.loop.wait_for(lambda s: STATES[int(s["state"])] == "estop"):
                raise CommandError("estop: sent, but the loop did not confirm its safe state within 0.5 s", 503)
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

    def emergency_stop(self) -> None:
        """Send the e-stop to the loop at once (no rate limit: it is never refused); stamps when
        (:attr:`estop_sent_s`, the monotonic clock the loop's rows use)."""
        self.estop_sent_s = time.perf_counter()
        self.loop.send("estop", "api")

    def set_keys(self) -> list[str]:
        return (["adaptation.w", "adaptation.algorithm"] + list(self.device.gain_keys)
                + [f"bounds.{p}.{end}" for p in self.device.param_names for end in ("low", "high")])

    def _set(self, key, value) -> None:
        if not isinstance(key, str):
            raise CommandError(f"set: key {key!r}; allowed: {', '.join(self.set_keys())}")
        if key == "adaptation.w":
            self.loop.set_law(extent=_number(key, value, 0.0, 10.0, ""))
        elif key == "adaptation.algorithm":
            if value not in self.device.algorithms:
                raise CommandError(f"{key}: {value!r}; allowed: {', '.join(self.device.algorithms)}")
            self.loop.set_law(algorithm=value)
        elif key in self.device.gain_keys:
            _, _, unit, low, high = self.device.gain_keys[key]
            self.loop.send("gain", key, _number(key, value, low, high, unit))
            self.device.set_gain(key, float(value))  # the server's copy, for the status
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
        self.loop.set_bounds(dataclasses.replace(b, lower=lower, upper=upper))

    def close(self) -> None:
        self._stop.set()
        self._monitor.join()
        self.loop.close()
        if self.recorder is not None:
            self.recorder.close()
