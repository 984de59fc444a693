"""A fixed-rate loop on a monotonic clock: sleep toward each deadline, then spin to it.

Deadlines lie on a grid, t_k = t_0 + k T in integer nanoseconds, never accumulated, so the loop does not drift.
Before each deadline it sleeps until ``spin_s`` before it (the operating system wakes a sleeper late by tens to
hundreds of microseconds) and spins on the clock for the rest. A cycle that starts more than half a period late
is an overrun (:class:`cogait.runtime.timing.LoopStats`). When the loop falls more than a whole period behind it
does not run the missed cycles in a burst: it counts them as skipped and goes on from the next deadline, so a
device stepped in lock-step with the clock sees one step per cycle it runs.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from cogait.errors import check_range
from cogait.runtime.timing import LoopStats


class FixedRateLoop:
    """Calls ``step(cycle)`` at ``rate_hz``; ``clock()`` [ns] and ``sleep(seconds)`` default to the process's
    monotonic clock and ``time.sleep`` (tests give a simulated clock). During a step, :attr:`lateness_ns` and
    :attr:`late` say how late it started."""

    def __init__(self, rate_hz: float, step: Callable[[int], object], spin_s: float = 3e-4,
                 clock: Callable[[], int] = time.perf_counter_ns, sleep: Callable[[float], None] = time.sleep,
                 window: int = 10_000, detailed_stats: bool = True):
        check_range("rate_hz", rate_hz, 1.0, 20_000.0, "Hz")
        check_range("spin_s", spin_s, 0.0, 1.0, "s")
        self.period_ns = round(1e9 / rate_hz)
        self.step = step
        self.spin_ns = round(spin_s * 1e9)
        self.clock = clock
        self.sleep = sleep
        self.stats = LoopStats(self.period_ns, window, detailed=detailed_stats)
        self.cycle = 0
        self.start_ns = 0  # when the cycle in progress started (the clock's time)
        self.lateness_ns = 0  # how late it started
        self.late = False  # whether that is more than half a period (an overrun)
        self.silent_ns = 0  # how long since the previous cycle started (a stall shows here, however it is skipped)
        self._stop = False

    def stop(self) -> None:
        """Ask the loop to return after the cycle it is in."""
        self._stop = True

    def run(self, cycles: int | None = None) -> LoopStats:
        """Run ``cycles`` cycles (or until :meth:`stop`); returns the statistics."""
        self._stop = False
        t0 = self.clock()
        tick = 0  # deadlines since t0, run or skipped
        ran = 0
        previous = None
        while not self._stop and (cycles is None or ran < cycles):
            deadline = t0 + tick * self.period_ns
            self._wait_until(deadline)
            start = self.clock()
            behind = (start - deadline) // self.period_ns
            if behind >= 1:  # a whole period or more behind: skip to the latest deadline already passed
                self.stats.skip(int(behind))
                tick += int(behind)
                deadline = t0 + tick * self.period_ns
            self.start_ns = start
            self.silent_ns = 0 if previous is None else start - previous
            previous = start
            self.lateness_ns = start - deadline
            # periods skipped are late too, whatever the moved deadline says
            self.late = behind >= 1 or 2 * self.lateness_ns > self.period_ns
            self.step(self.cycle)
            end = self.clock()
            self.stats.add(start, deadline, end)
            self.cycle += 1
            ran += 1
            tick += 1
        return self.stats

    def _wait_until(self, deadline_ns: int) -> None:
        now = self.clock()
        if deadline_ns - now > self.spin_ns:
            self.sleep((deadline_ns - now - self.spin_ns) / 1e9)
        while self.clock() < deadline_ns:
            pass
