"""The fixed-rate loop and its statistics (cogait.runtime), on a simulated clock: the schedule, overruns, skipped
deadlines and the percentiles (no timed test: the machines are shared)."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.errors import ConfigError
from cogait.runtime.loop import FixedRateLoop
from cogait.runtime.timing import LoopStats


class SimulatedClock:
    """A clock [ns] that advances only when slept on, spun on (``tick_ns`` per read) or worked on; a sleep wakes
    ``wake_late_ns`` late, as an operating system's does."""

    def __init__(self, tick_ns: int = 50, wake_late_ns: int = 0):
        self.now = 1_000_000
        self.tick_ns = tick_ns
        self.wake_late_ns = wake_late_ns

    def __call__(self) -> int:
        self.now += self.tick_ns
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += round(seconds * 1e9) + self.wake_late_ns

    def work(self, ns: int) -> None:
        self.now += ns


def _loop(clock: SimulatedClock, work_ns, rate_hz=1000.0, spin_s=2e-4) -> tuple[FixedRateLoop, list]:
    starts = []

    def step(cycle):
        starts.append(clock.now)
        clock.work(work_ns(cycle))

    return FixedRateLoop(rate_hz, step, spin_s=spin_s, clock=clock, sleep=clock.sleep), starts


def test_cycles_start_on_the_grid_without_drift():
    """With work well inside the period every cycle starts at its deadline t0 + k T (within the clock's reading
    granularity), and after 5000 cycles the schedule has not drifted."""
    clock = SimulatedClock(tick_ns=50, wake_late_ns=80_000)
    loop, starts = _loop(clock, lambda k: 300_000)
    stats = loop.run(5000)
    starts = np.array(starts)
    lateness = starts - (starts[0] + 1_000_000 * np.arange(starts.size))
    assert np.abs(lateness).max() <= 200  # the clock reads 50 ns apart: a few reads of the spin
    assert stats.cycles == 5000 and stats.overruns == 0 and stats.skipped == 0
    assert stats.summary()["period_jitter_us"]["max"] <= 0.2


def test_a_late_cycle_is_an_overrun_and_a_lost_period_is_skipped():
    """A cycle whose work runs 0.7 periods over makes the next start late by more than half a period (an overrun);
    work of 2.5 periods skips the two deadlines it covered instead of bursting through them."""
    clock = SimulatedClock()
    loop, starts = _loop(clock, lambda k: {10: 1_700_000, 20: 3_500_000}.get(k, 100_000))
    stats = loop.run(30)
    assert stats.overruns == 2 and stats.skipped == 2
    gaps = np.diff(starts)
    assert gaps[10] == pytest.approx(1_700_000, abs=1_000)  # started at once, late
    assert gaps[20] == pytest.approx(3_500_000, abs=1_000)
    assert gaps[21] < 1_000_000  # back on the grid at the next deadline, not one period after the late start


def test_a_loop_that_skips_periods_says_each_cycle_is_late():
    """Work of 3 periods every cycle: each start lands on a moved deadline, yet every cycle after the first is
    flagged late (what the supervisor's missed-deadline check counts), not only those over half a period."""
    clock = SimulatedClock()
    flags = []

    def step(cycle):
        flags.append(loop.late)
        clock.work(3_000_000)

    loop = FixedRateLoop(1000.0, step, spin_s=2e-4, clock=clock, sleep=clock.sleep)
    stats = loop.run(12)
    assert stats.skipped >= 20 and all(flags[1:]) and not flags[0]


def test_stop_ends_the_loop_after_the_current_cycle():
    """stop() from inside a step returns after that cycle."""
    clock = SimulatedClock()
    loop = None

    def step(cycle):
        clock.work(10_000)
        if cycle == 6:
            loop.stop()

    loop = FixedRateLoop(500.0, step, clock=clock, sleep=clock.sleep)
    assert loop.run().cycles == 7


def test_window_percentiles_are_numpys_and_the_history_bounds_them():
    """Over the window p50/p99/p99.9/max are sample values (numpy's 'higher' percentile); since the start the
    histogram's percentile is the upper edge of its bin: at or above the exact one, by at most a bin (2.3 %)."""
    rng = np.random.default_rng(4)
    values = rng.lognormal(np.log(5_000.0), 0.8, size=20_000).astype(np.int64)
    stats = LoopStats(1_000_000, window=5_000)
    deadline = 0
    for v in values:
        stats.add(deadline, deadline, deadline + int(v))
        deadline += 1_000_000
    summary = stats.summary()["execution_us"]
    window = values[-5_000:]
    for p in (50, 99, 99.9):
        assert summary[f"p{p:g}"] == pytest.approx(np.percentile(window, p, method="higher") / 1e3)
        exact = np.percentile(values, p, method="higher") / 1e3
        assert exact <= summary["since_start"][f"p{p:g}"] <= exact * 1.024
    assert summary["max"] == window.max() / 1e3 and summary["since_start"]["max"] == values.max() / 1e3


def test_rates_out_of_range_are_refused():
    """A rate outside 1 Hz .. 20 kHz is a ConfigError naming rate_hz."""
    with pytest.raises(ConfigError) as info:
        FixedRateLoop(0.5, lambda k: None)
    assert info.value.field == "rate_hz"
