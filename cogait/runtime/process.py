"""The loop in a process of its own, and the server-side handle that starts, commands and watches it.

Why a process: on a 2-core machine a 1 kHz Python loop alone keeps its period to a few microseconds, but one busy
Python thread beside it in the same interpreter makes it wait for the GIL (5 ms switch interval: measured p50
4.9 ms, most cycles skipped; README). So the loop process runs nothing but the loop: the session, the device and
the supervisor, no thread of its own. It publishes each cycle's signals and its status through shared memory
(:mod:`shared`), each stride's summary too (a pipe's write cost the stride's last cycle 0.1 ms, measured; the
server's adaptation thread polls for it every few milliseconds, well inside the stride it has), and exchanges the
few discrete messages (operator commands, the adaptation's results, faults) over a pipe it polls once per cycle,
which costs microseconds and never blocks. The server process holds the web server, the adaptation worker (a
thread: the law's ~0.1 ms per stride cannot delay a cycle from there) and the recorder.
"""

from __future__ import annotations

import gc
import multiprocessing as mp
import os
import signal
import threading
import time
from dataclasses import dataclass

import numpy as np

from cogait.runtime.shared import ESTOP_SOURCES, LOOP_LINK, SERVER_LINK, SIGNAL_HEAD, STATES, SharedState, signal_layout
from cogait.runtime.supervisor import SafetyLimits
from cogait.runtime.timing import LoopStats
from cogait.runtime.watchdog import DriveLink, DriveWatchdog

#: cycles between status refreshes (5 ms at 1 kHz)
STATUS_EVERY = 5
#: the loop's real-time priority (SCHED_FIFO 1..99) and its spin before each deadline when it has it
REALTIME_PRIORITY = 50
REALTIME_SPIN_S = 2e-4
#: how often the server's adaptation thread looks for a stride's summary [s]
STRIDE_POLL_S = 0.002


@dataclass(frozen=True)
class LoopOptions:
    """The loop's rate [Hz], how long before each deadline it spins [s], the signal ring's rows, its stall limit, the
    server's timeout and whether faults may be injected.

    The spin by default: a real-time loop sleeps until ``REALTIME_SPIN_S`` before each deadline (a FIFO task that
    spins its whole period is throttled by the kernel, 50 ms of every second); otherwise it spins the whole period,
    which measured best on a 2-core machine without real-time rights (README)."""

    rate_hz: float = 1000.0
    spin_s: float | None = None
    capacity: int = 1 << 15
    #: a loop silent for longer than this is a stall (LOOP_STALL) [ms]
    stall_ms: float = 30.0
    #: a server silent for longer than this while walking is lost (SERVER_LOST) [s]
    server_timeout_s: float = 1.0
    #: whether faults may be injected (``cogait serve --inject-faults``): the loop's device behind the injector
    inject_faults: bool = False
    #: the simulated drives' watchdog time [s] (None: the device's own, ``watchdog_s``)
    drive_watchdog_s: float | None = None

    def spin(self, realtime: bool) -> float:
        if self.spin_s is not None:
            return self.spin_s
        return min(REALTIME_SPIN_S, 1.0 / self.rate_hz) if realtime else 1.0 / self.rate_hz


class LoopStartError(RuntimeError):
    """The loop process died or hung while starting."""


class LoopGone(RuntimeError):
    """The loop process has ended or its pipe is broken."""


class SharedWorker:
    """The loop's side of the adaptation worker: strides out through the shared stride ring, results in from the
    loop's message pump."""

    def __init__(self, shared: SharedState):
        self.shared = shared
        self.inbox = None

    def submit(self, stride, duration_s, profile, params) -> None:
        self.shared.post_stride(stride, duration_s, profile, params)

    def result(self):
        result, self.inbox = self.inbox, None
        return result


def shared_state(device, options: LoopOptions, name: str | None = None) -> SharedState:
    """The shared block of ``device``'s session: created (``name`` None) or attached."""
    from cogait.runtime.session import profile_shape

    return SharedState(signal_layout(device.samples), len(device.param_names), profile_shape(device),
                       options.capacity, name=name)


def make_device(device: str, config):
    """The runtime adapter of ``device`` for ``config``."""
    if device == "lokomat":
        from cogait.devices.lokomat.runtime import LokomatRuntime

        return LokomatRuntime(config)
    raise ValueError(f"device {device!r}; allowed: lokomat")


def warm_up(device_name: str, config) -> None:
    """Compile (or load) every kernel a session calls, on a throwaway session, so that no cycle of the real one
    waits for the compiler: a stride's end, a fault, the safe state, the timing summary."""
    from cogait.runtime.faults import LOG
    from cogait.runtime.session import InlineAdaptation, Session

    LOG.disabled = True  # the rehearsal's faults are not the session's
    device = make_device(device_name, config)
    # with the bounds the real session has: a stride's result goes through them and the device's range-of-motion
    # hold (a coupling kernel that, compiled at the first result of a walk, stalled the loop for 0.4 s)
    session = Session(device, InlineAdaptation.for_device(device, config.algorithm), bounds=device.default_bounds())
    session.start()
    for _ in range(4 * device.n_bins):  # a stride's end needs a sample in every phase bin
        session.cycle()
    session._end_stride()
    for _ in range(20):
        session.cycle()
    session.emergency_stop("warm-up")
    while session.state.value != "braked":
        session.cycle()
    stats = LoopStats(1_000_000)
    for k in range(3):
        stats.add(k * 1_000_000, k * 1_000_000, k * 1_000_000 + 10)
    stats.summary()
    LOG.disabled = False


def claim_cpu() -> tuple[int | None, bool]:
    """Pin the calling process to the last CPU it may use and give it the real-time FIFO class where allowed (else
    a raised nice level); returns (the CPU or None on one CPU, whether it runs real-time). With the server's
    threads kept off that CPU (:func:`leave_cpu`), only the kernel competes with the loop for it, and a real-time
    loop preempts any other program (a browser, a compiler) the moment its sleep ends."""
    cpus = sorted(os.sched_getaffinity(0))
    cpu = None
    if len(cpus) >= 2:
        cpu = cpus[-1]
        os.sched_setaffinity(0, {cpu})
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(REALTIME_PRIORITY))
        return cpu, True
    except (OSError, AttributeError):  # not allowed without privileges, or not Linux
        pass
    try:
        os.setpriority(os.PRIO_PROCESS, 0, -10)
    except OSError:
        pass
    return cpu, False


def leave_cpu(cpu: int | None) -> None:
    """Keep the calling thread, and the threads it starts from now on, off ``cpu``."""
    cpus = os.sched_getaffinity(0)
    if cpu is not None and len(cpus) > 1:
        os.sched_setaffinity(0, cpus - {cpu})


def loop_main(conn, device_name: str, config, shm_name: str, options: LoopOptions) -> None:  # the loop process
    from cogait.runtime.loop import FixedRateLoop
    from cogait.runtime.session import Session, StrideResult

    warm_up(device_name, config)
    cpu, realtime = claim_cpu()
    device = make_device(device_name, config)
    injector = None
    if options.inject_faults:
        from cogait.runtime.injector import FaultInjector

        device = injector = FaultInjector(device)
    shared = shared_state(device, options, shm_name)
    drive_link = DriveLink(shared)
    device.arm_watchdog(drive_link)
    # the server stops the loop with "quit"; Ctrl-C in the terminal reaches this process too, and must not cut a
    # walk short without its safe state
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    link = {"open": True}

    def send(message) -> None:
        """To the server, if it is still there (losing it is handled by the next poll)."""
        if link["open"]:
            try:
                conn.send(message)
            except OSError:
                link["open"] = False

    worker = SharedWorker(shared)
    session = Session(device, worker, limits=SafetyLimits(stall_ms=options.stall_ms),
                      bounds=device.default_bounds())
    session.log.on_fault = lambda fault: send(("fault", fault.to_dict()))
    loop: FixedRateLoop | None = None
    stopping = {"since": None}  # the cycle a quit or the server's loss began the safe stop
    width = shared.width
    head = len(SIGNAL_HEAD)
    ours, theirs = shared.loop_link, shared.server_link
    # the server's heartbeat as last seen and when it last moved (timed on the loop's clock, not in cycles: cycles
    # a loaded host skips are time the server had too), and each e-stop counter as last seen
    seen = {"heartbeat": theirs[SERVER_LINK.ix.heartbeat], "since_ns": None, "lost": False}
    server_timeout_ns = round(options.server_timeout_s * 1e9)
    # the two e-stop counters, each with one writer: (its field, the field acknowledging it, its source (None: the
    # server's, which says who asked))
    estop_counters = ((SERVER_LINK.ix.estop_requests, LOOP_LINK.ix.estops_seen, None),
                      (SERVER_LINK.ix.listener_estops, LOOP_LINK.ix.listener_estops_seen, "e-stop listener"))
    for counter, _, _ in estop_counters:
        seen[counter] = theirs[counter]

    def publish(cycle, t, state, row):
        out = shared.row()
        out[0], out[1], out[2], out[3] = cycle, t, STATES.index(session.status_state()), session.stride
        out[4] = loop.start_ns / 1e9
        out[5] = loop.lateness_ns / 1e3
        out[6] = loop.stats.last_execution_ns / 1e3
        out[head:width] = row
        shared.commit()

    session.publish = publish

    def handle(message):
        kind = message[0]
        if kind == "result":  # plain values: unpickling a StrideResult with its diagnostics costs more
            _, stride, params, error = message
            worker.inbox = StrideResult(stride, np.frombuffer(params).copy(), error)  # writable, as inline results are
        elif kind == "start":
            session.start()
        elif kind == "stop":
            session.stop()
        elif kind == "reset":
            if session.reset() and injector is not None:
                injector.clear()  # a rehearsal's faults end with the operator's reset
        elif kind == "gain":
            session.set_gain(message[1], message[2])
        elif kind == "bounds":
            session.bounds = message[1]
        elif kind == "adaptation":
            session.adaptation_enabled = message[1]
        elif kind == "raise":  # a fault the server found: the recorder's failure, the worker's death
            session.raise_fault(message[1], message[2])
        elif kind == "inject" and injector is not None:
            _, fault, options_ = message
            send(("injected", fault, session.cycle_count))
            if fault == "stall":  # the loop goes silent after this cycle, as a SIGSTOP or a page fault would make it
                slow["stall_s"] = options_.get("ms", 100.0) / 1e3
            elif fault == "slow":  # every cycle late, none stalled: a loop that cannot keep its deadline
                slow["cycles"], slow["s"] = options_.get("cycles", 20), options_.get("ms", 0.8) / 1e3
            else:  # from the next reading, or ``after`` readings later
                after = options_.pop("after", 0)
                injector.inject(fault, start=injector._reads + after, **options_)
        elif kind == "quit":
            session.stop()
            stopping["since"] = cycle_now[0]

    cycle_now = [0]
    # an injected slowness: cycles left and the extra time each takes [s]; a stall after this cycle [s]
    slow = {"cycles": 0, "s": 0.0, "stall_s": 0.0}
    # a quit or the server's loss lets the safe state finish (the hold, then the brakes) before the loop ends
    hold_cycles = round(session.limits.compliant_hold_s * options.rate_hz) + 10

    def watch_server(cycle):
        """The server's heartbeat (silent for longer than ``server_timeout_s`` while walking: SERVER_LOST) and the
        e-stop requests, which reach the loop through shared memory alone."""
        heartbeat = theirs[SERVER_LINK.ix.heartbeat]
        if heartbeat != seen["heartbeat"] or seen["since_ns"] is None:
            seen["heartbeat"], seen["since_ns"], seen["lost"] = heartbeat, loop.start_ns, False
        elif not seen["lost"] and loop.start_ns - seen["since_ns"] > server_timeout_ns:
            seen["lost"] = True  # once per silence
            session.raise_fault("SERVER_LOST", f"no heartbeat from the server for {options.server_timeout_s:g} s")
        for counter, acknowledged, source in estop_counters:
            requests = theirs[counter]
            if requests != seen[counter]:
                seen[counter] = requests
                session.emergency_stop(source or ESTOP_SOURCES[int(theirs[SERVER_LINK.ix.estop_source])])
                ours[LOOP_LINK.ix.estop_safe_s] = loop.start_ns / 1e9
                ours[acknowledged] = requests

    def step(cycle):
        cycle_now[0] = cycle
        watch_server(cycle)
        if link["open"]:
            try:
                while conn.poll():
                    handle(conn.recv())
            except (EOFError, OSError):  # the server is gone: nothing may walk unattended
                link["open"] = False
                session.raise_fault("SERVER_LOST", "the server's pipe closed")
                stopping["since"] = cycle
        session.cycle(loop.late, loop.silent_ns / 1e9, drive_link.tripped)
        ours[LOOP_LINK.ix.heartbeat] = cycle
        ours[LOOP_LINK.ix.commands] = session.commands_written
        ours[LOOP_LINK.ix.drives_on] = float(session.drives_on)
        if slow["cycles"] > 0:
            slow["cycles"] -= 1
            end = time.perf_counter() + slow["s"]
            while time.perf_counter() < end:
                pass
        if slow["stall_s"] > 0.0:
            time.sleep(slow["stall_s"])
            slow["stall_s"] = 0.0
        if stopping["since"] is not None and (session.state.value in ("braked", "stopped")
                                              or cycle - stopping["since"] > hold_cycles):
            loop.stop()
        if cycle % STATUS_EVERY == 0:
            stats = loop.stats
            shared.write_status({
                "state": STATES.index(session.status_state()), "cycle_count": stats.cycles, "stride": session.stride,
                "overruns": stats.overruns, "skipped": stats.skipped,
                "adaptation_enabled": float(session.adaptation_enabled), "faults": len(session.log.faults),
                "rate_hz": options.rate_hz, "alive": 1.0}, session.params)

    # the loop only counts its overruns; the server files each cycle's timing from the rows
    loop = FixedRateLoop(options.rate_hz, step, spin_s=options.spin(realtime), detailed_stats=False)
    # the collector's full passes over numba's and numpy's objects take milliseconds; the loop makes no reference
    # cycles of its own, so it runs without one (what is alive now is frozen out of any later pass)
    gc.collect()
    gc.freeze()
    gc.disable()
    conn.send(("ready", cpu, realtime, loop.spin_ns / 1e9))
    try:
        loop.run()
    finally:
        try:
            device.brake()  # whatever ended the loop, the drives end braked
        finally:
            ours[LOOP_LINK.ix.drives_on] = 0.0
            shared.write_status({"alive": 0.0, "state": STATES.index(session.status_state())}, session.params)
            shared.close()
            conn.close()


class LoopProcess:
    """Starts the loop process for ``device`` and ``config`` and talks to it: commands out, the adaptation worker
    (a thread here), faults in; ``shared`` gives its signals and status. The drives' watchdog and the two
    heartbeats run in a thread of their own (:class:`~cogait.runtime.watchdog.DriveWatchdog`); ``on_loop_gone``
    is called once if the loop's process ends by itself."""

    def __init__(self, device: str, config, options: LoopOptions | None = None, on_fault=None, on_stride=None,
                 on_loop_gone=None):
        self.options = options if options is not None else LoopOptions()
        self.device = make_device(device, config)  # the server's copy: the adaptation's models, the names
        self.shared = shared_state(self.device, self.options)
        self.faults: list[dict] = []
        self.injections: list[tuple[str, int]] = []  # what a rehearsal injected in the loop, and when (its cycle)
        self.on_fault, self.on_stride = on_fault, on_stride
        self.algorithm = config.algorithm
        self.extent = config.adaptation_settings().extent_w
        self.adaptation_enabled = True
        self.bounds = self.device.default_bounds()
        self.device_hold_s = SafetyLimits().compliant_hold_s  # the safe state's hold before the brakes
        self._send_lock = threading.Lock()  # only the pipe's writers share it: each send takes microseconds
        # no handler ever waits on the worker: a new law is built by the caller and handed over, taken up by the
        # adaptation thread before its next stride
        self.worker = self._make_worker()
        self._next_worker = None
        self.worker_error: str | None = None  # why the adaptation thread died, if it did
        self._release_hung = threading.Event()  # lets a hanging law injected for a rehearsal end at close
        context = mp.get_context("spawn")  # a fresh interpreter: no server threads forked into the loop
        self._conn, child = context.Pipe()
        self.process = context.Process(target=loop_main, args=(child, device, config, self.shared.name, self.options),
                                       daemon=True, name="cogait-loop")
        self.process.start()
        child.close()
        try:
            message = self._conn.recv() if self._conn.poll(120.0) else None
        except (EOFError, OSError):
            message = None
        if message is None or message[0] != "ready":
            self.process.kill()
            self.shared.close(unlink=True)
            raise LoopStartError(f"the {device} loop process did not start (exit code {self.process.exitcode})")
        _, self.cpu, self.realtime, self.spin_s = message
        leave_cpu(self.cpu)  # this thread and those it starts: the server, the pump, the monitor, the recorder
        watchdog_s = self.options.drive_watchdog_s or self.device.watchdog_s
        self.watchdog = DriveWatchdog(self.shared, self.process, watchdog_s, on_loop_gone=on_loop_gone)
        self._pump = threading.Thread(target=self._receive, daemon=True, name="cogait-pump")
        self._pump.start()
        self._closing = threading.Event()
        self._next_stride = 0
        self.strides_lost = 0
        self._adapter = threading.Thread(target=self._adapt, daemon=True, name="cogait-adaptation")
        self._adapter.start()

    def _make_worker(self):
        from cogait.runtime.session import InlineAdaptation

        worker = InlineAdaptation.for_device(self.device, self.algorithm,
                                             self.extent if self.algorithm != "none" else None, self.bounds)
        worker.enabled = self.adaptation_enabled
        return worker

    @property
    def gone(self) -> bool:
        """Whether the loop's process has ended."""
        return self.watchdog.loop_gone or not self.process.is_alive()

    def send(self, *message) -> None:
        """To the loop (LoopGone when it is not there any more)."""
        if self.gone:
            raise LoopGone(f"the loop process has ended (exit code {self.process.exitcode}); only the status answers")
        try:
            with self._send_lock:
                self._conn.send(message)
        except OSError as error:
            raise LoopGone(f"the loop process does not answer ({error})") from None

    def emergency_stop(self, source: str = "api") -> None:
        """The e-stop's own path: a request written straight into shared memory, which the loop reads every cycle
        (no pipe, lock or queue that anything else could hold). LoopGone when there is no loop to stop."""
        if self.gone:
            raise LoopGone(f"the loop process has ended (exit code {self.process.exitcode}); the drives' watchdog "
                           "has braked")
        server = self.shared.server_link
        server[SERVER_LINK.ix.estop_source] = ESTOP_SOURCES.index(source)
        server[SERVER_LINK.ix.estop_requests] += 1.0

    def estop_seen(self) -> tuple[float, float]:
        """(the e-stop requests the loop has acted on, the start of the cycle that acted on the last one [s, the
        monotonic clock])."""
        link = self.shared.loop_link
        return link[LOOP_LINK.ix.estops_seen], link[LOOP_LINK.ix.estop_safe_s]

    def estop_requests(self) -> float:
        return self.shared.server_link[SERVER_LINK.ix.estop_requests]

    def _receive(self) -> None:
        while True:
            try:
                message = self._conn.recv()
            except (EOFError, OSError, TypeError):  # TypeError: our end closed under the read (its handle is None)
                return
            if message[0] == "fault":
                self.faults.append(message[1])
                if self.on_fault is not None:
                    self.on_fault(message[1])
            elif message[0] == "injected":  # (kind, the loop's cycle it took effect in)
                self.injections.append(message[1:])

    def _adapt(self) -> None:
        """The adaptation worker: each stride the loop posts, adapted, its result sent back. Its death is a fault
        (ADAPTATION_STALLED, raised in the loop); a law that hangs is found by the loop's deadline per stride."""
        try:
            self._adapt_strides()
        except Exception as error:
            self.worker_error = f"{type(error).__name__}: {error}"
            try:
                self.send("raise", "ADAPTATION_STALLED", f"the adaptation worker died ({self.worker_error})")
            except LoopGone:
                pass

    def _adapt_strides(self) -> None:
        from cogait.runtime.session import adapt_stride

        while not self._closing.wait(STRIDE_POLL_S):
            strides, self._next_stride, lost = self.shared.strides_since(self._next_stride)
            self.strides_lost += lost  # only if this thread stalled for STRIDE_SLOTS strides; /api/status shows it
            for summary in strides:
                if self._next_worker is not None:
                    self.worker, self._next_worker = self._next_worker, None
                self.worker.enabled = self.adaptation_enabled
                result = adapt_stride(self.worker, summary.stride, summary.duration_s, summary.profile,
                                      summary.params)
                try:
                    self.send("result", result.stride, np.asarray(result.params, dtype=np.float64).tobytes(),
                              result.error)
                except LoopGone:
                    return
                if self.on_stride is not None:
                    self.on_stride({"stride": summary.stride, "duration_s": summary.duration_s,
                                    "params": result.params.tolist(), "error": result.error})

    # -- what the server changes ------------------------------------------------------------------------------
    def set_adaptation(self, enabled: bool) -> None:
        self.send("adaptation", enabled)
        self.adaptation_enabled = enabled  # the adaptation thread reads it before its next stride

    def set_law(self, algorithm: str | None = None, extent: float | None = None, bounds=None) -> None:
        """A new law, extent w or range from the next stride on (the estimator starts again); a ConfigError for a
        range the law cannot hold. Built here, in the caller's thread, and handed to the adaptation thread."""
        previous = self.algorithm, self.extent, self.bounds
        self.algorithm = algorithm if algorithm is not None else self.algorithm
        self.extent = extent if extent is not None else self.extent
        self.bounds = bounds if bounds is not None else self.bounds
        try:
            self._next_worker = self._make_worker()
        except Exception:
            self.algorithm, self.extent, self.bounds = previous
            raise

    def set_bounds(self, bounds) -> None:
        """The therapist's range: the session's clip and the law's own box, from the next stride."""
        self.set_law(bounds=bounds)
        self.send("bounds", bounds)

    def hang_law(self) -> None:
        """Fault injection: the law never returns from the next stride on (until close)."""
        from cogait.runtime.injector import HangingLaw

        self.replace_law(lambda law: HangingLaw(self._release_hung))

    def replace_law(self, law) -> None:
        """Fault injection: ``law`` adapts from the next stride on (the worker's estimator afresh); a callable of
        one argument is given the worker's own law to wrap."""
        self._release_hung.set()  # a law hung by an earlier rehearsal lets go of the adaptation thread
        self._release_hung = threading.Event()
        worker = self._make_worker()
        worker.law = law(worker.law) if callable(law) else law
        self._next_worker = worker

    @property
    def law_pending(self) -> bool:
        """Whether a law handed over by :meth:`set_law` or :meth:`replace_law` still waits for the adaptation thread
        (which takes it up before its next stride, after the call in progress)."""
        return self._next_worker is not None

    def trip_drives(self) -> None:
        """Fault injection: the drives' watchdog cuts them by itself (a bus fault, say)."""
        self.watchdog.trip_now()

    def status(self) -> tuple[dict, np.ndarray]:
        return self.shared.read_status()

    def wait_for(self, predicate, timeout_s: float = 0.5) -> bool:
        """Wait until the status satisfies ``predicate`` (refreshed every few cycles)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if predicate(self.status()[0]):
                return True
            time.sleep(0.002)
        return False

    def close(self, timeout_s: float = 5.0) -> None:
        self.watchdog.expect_exit()  # the loop's end from here on is the server's own doing, not LOOP_GONE
        if self.process.is_alive():
            try:
                self.send("quit")
            except (OSError, LoopGone):
                pass
            self.process.join(timeout_s)
            if self.process.is_alive():
                self.process.kill()
                self.process.join(timeout_s)
        self._closing.set()
        self._release_hung.set()
        self._adapter.join(timeout_s)
        # the pump reads to the end of the pipe, which the loop's exit closed: closing our end under a blocked
        # read would fail inside it instead
        self._pump.join(timeout_s)
        self.watchdog.close()
        self._conn.close()
        self.shared.close(unlink=True)

