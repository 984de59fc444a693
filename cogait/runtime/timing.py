"""Per-cycle timing statistics of a fixed-rate loop: period jitter, execution time and overruns.

For cycle k started at s_k against its deadline t_k = t_0 + k T (T the period):

- period jitter |(s_k - s_{k-1}) - T|: how far one period strayed from the nominal;
- lateness s_k - t_k, and an overrun when a cycle starts more than half a period late;
- execution time, from the cycle's start to the end of its work.

Each is summarised as p50 / p99 / p99.9 / max over a sliding window of the last ``window`` cycles (exact, from a
ring buffer) and since the start (max and counts exact; percentiles from a histogram with 2.3 % wide bins, so
memory stays bounded over a session of any length). Times are in integer nanoseconds inside, microseconds in
the summary.
"""

from __future__ import annotations

import numpy as np

PERCENTILES = (50.0, 99.0, 99.9)
_BINS_PER_DECADE = 100  # 10^(1/100): bins 2.3 % wide
_LOW_NS, _HIGH_NS = 10, 10**10  # 10 ns .. 10 s; below and above land in the end bins


def _bin_edges() -> np.ndarray:
    decades = int(np.log10(_HIGH_NS / _LOW_NS))
    return _LOW_NS * np.logspace(0.0, decades, decades * _BINS_PER_DECADE + 1)


_EDGES = _bin_edges()


class _Quantity:
    """One timed quantity [ns]: a ring buffer over the window, a histogram and the max since the start."""

    def __init__(self, window: int):
        self.ring = np.zeros(window, dtype=np.int64)
        self.histogram = np.zeros(_EDGES.size + 1, dtype=np.int64)
        self.count = 0
        self.max_ns = 0

    def add(self, value_ns: int) -> None:
        self.ring[self.count % self.ring.size] = value_ns
        self.count += 1
        self.max_ns = max(self.max_ns, value_ns)
        self.histogram[np.searchsorted(_EDGES, value_ns, side="right")] += 1

    def add_many(self, values_ns: np.ndarray) -> None:
        """:meth:`add` for each of ``values_ns`` in order, at once."""
        values_ns = np.asarray(values_ns, dtype=np.int64)
        if values_ns.size == 0:
            return
        keep = values_ns[-self.ring.size:]
        index = (self.count + values_ns.size - keep.size + np.arange(keep.size)) % self.ring.size
        self.ring[index] = keep
        self.count += values_ns.size
        self.max_ns = max(self.max_ns, int(values_ns.max()))
        self.histogram += np.bincount(np.searchsorted(_EDGES, values_ns, side="right"),
                                      minlength=self.histogram.size)

    def window_values(self) -> np.ndarray:
        return self.ring[:min(self.count, self.ring.size)]

    def summary(self) -> dict:
        """{"p50", "p99", "p99.9", "max"} [us] over the window, and "since_start" the same from the histogram."""
        values = self.window_values()
        if values.size == 0:
            empty = dict.fromkeys(("p50", "p99", "p99.9", "max"), 0.0)
            return empty | {"since_start": dict(empty)}
        window = {_name(p): float(np.percentile(values, p, method="higher")) / 1e3 for p in PERCENTILES}
        window["max"] = float(values.max()) / 1e3
        cumulative = np.cumsum(self.histogram)
        since = {}
        for p in PERCENTILES:
            rank = np.ceil(p / 100.0 * (self.count - 1)) + 1  # numpy's "higher" percentile's rank
            index = int(np.searchsorted(cumulative, rank))
            since[_name(p)] = float(_EDGES[min(index, _EDGES.size - 1)]) / 1e3  # the bin's upper edge
        since["max"] = self.max_ns / 1e3
        return window | {"since_start": since}


def _name(p: float) -> str:
    return f"p{p:g}"


class LoopStats:
    """Timing statistics of a loop of period ``period_ns``, over the last ``window`` cycles and since the start."""

    def __init__(self, period_ns: int, window: int = 10_000, detailed: bool = True):
        if period_ns <= 0 or window <= 0:
            raise ValueError("LoopStats: the period and the window must be positive")
        self.period_ns = int(period_ns)
        self.jitter = _Quantity(window)
        self.lateness = _Quantity(window)
        self.execution = _Quantity(window)
        self.cycles = 0
        self.overruns = 0
        self.skipped = 0
        self._last_start: int | None = None
        self.last_execution_ns = 0
        self.detailed = detailed  # False: count cycles and overruns only (a loop that publishes its timings)

    def add(self, start_ns: int, deadline_ns: int, end_ns: int) -> None:
        """File one cycle: when it started, when it should have, and when its work ended [ns]."""
        late = start_ns - deadline_ns
        if not self.detailed:
            self.last_execution_ns = end_ns - start_ns
            self.cycles += 1
            if 2 * late > self.period_ns:
                self.overruns += 1
            return
        if self._last_start is not None:
            self.jitter.add(abs(start_ns - self._last_start - self.period_ns))
        self._last_start = start_ns
        self.lateness.add(max(late, 0))
        self.execution.add(end_ns - start_ns)
        self.last_execution_ns = end_ns - start_ns
        self.cycles += 1
        if 2 * late > self.period_ns:
            self.overruns += 1

    def add_many(self, start_ns: np.ndarray, deadline_ns: np.ndarray, end_ns: np.ndarray) -> None:
        """:meth:`add` for each cycle of the arrays, in order, at once (the server files the loop's published
        cycles so)."""
        start_ns, deadline_ns, end_ns = (np.asarray(a, dtype=np.int64) for a in (start_ns, deadline_ns, end_ns))
        if start_ns.size == 0:
            return
        previous = np.concatenate([[start_ns[0] if self._last_start is None else self._last_start], start_ns[:-1]])
        jitter = np.abs(start_ns - previous - self.period_ns)
        self.jitter.add_many(jitter if self._last_start is not None else jitter[1:])
        self._last_start = int(start_ns[-1])
        late = start_ns - deadline_ns
        self.lateness.add_many(np.maximum(late, 0))
        self.execution.add_many(end_ns - start_ns)
        self.last_execution_ns = int(end_ns[-1] - start_ns[-1])
        self.cycles += start_ns.size
        self.overruns += int(np.count_nonzero(2 * late > self.period_ns))

    def gap(self) -> None:
        """Cycles went unfiled (a reader lost them): the next cycle's period is not measured."""
        self._last_start = None

    def skip(self, ticks: int) -> None:
        """Count ``ticks`` deadlines the loop let pass without a cycle (it fell more than a period behind)."""
        self.skipped += ticks

    def summary(self) -> dict:
        """The statistics as a JSON-ready dict [us]."""
        return {"cycle_count": self.cycles, "overruns": self.overruns, "skipped": self.skipped,
                "period_jitter_us": self.jitter.summary(), "lateness_us": self.lateness.summary(),
                "execution_us": self.execution.summary()}
