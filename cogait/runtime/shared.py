"""What the loop process shares with the server process without a lock: a ring of signal rows and a status block,
in one block of shared memory.

The loop writes, the server reads. The ring's rows are the loop's per-cycle signals (:data:`SIGNAL_HEAD` then the
device's sample channels); a row is written before the ring's count moves past it, so a reader that copies the rows
up to the count it read first, and checks afterwards that the writer has not lapped them, never reads a half-written
row. The status block is a seqlock: the writer makes its sequence odd, writes, makes it even; a reader retries
while the sequence is odd or changed under it. Both rely on stores becoming visible in program order, which
x86-64 guarantees (its memory model is total store order); on a weaker one (AArch64) they would need barriers.
The loop is the only writer.
"""

from __future__ import annotations

from multiprocessing import shared_memory

import numpy as np

from cogait.layout import Layout

#: what every signal row starts with
#: (``start``: the cycle's start on the monotonic clock; ``previous_execution``: the cycle before this one's work)
SIGNAL_HEAD = [("cycle", "1"), ("time", "s"), ("state", "1"), ("stride", "1"), ("start", "s"), ("lateness", "us"),
               ("previous_execution", "us")]
#: the loop's status, refreshed every few cycles (its timing statistics the server computes from the rows)
STATUS = Layout("runtime_status", [
    ("sequence", "1"), ("state", "1"), ("cycle_count", "1"), ("stride", "1"), ("overruns", "1"), ("skipped", "1"),
    ("adaptation_enabled", "1"), ("faults", "1"), ("rate_hz", "Hz"), ("alive", "1"),
])
#: the session states as numbers in the status block and the rows, and back
STATES = ("stopped", "homing", "running", "compliant", "safe_hold", "braked", "estop", "fault")


def signal_layout(samples: Layout) -> Layout:
    """A signal row: the head, then the device's sample channels."""
    return Layout("runtime_signals", [*SIGNAL_HEAD, *zip(samples.names, samples.units, strict=True)])


class SharedState:
    """The ring (``capacity`` rows of ``signals``) and the status block (STATUS, then ``params`` values) in one
    shared-memory block, created (``name`` None) or attached (by ``name``)."""

    def __init__(self, signals: Layout, params: int, capacity: int = 1 << 15, name: str | None = None):
        self.signals = signals
        self.capacity = capacity
        self.width = signals.size
        self._status_size = STATUS.size + params
        self.n_params = params
        size = 8 * (1 + self._status_size + capacity * self.width)
        self._shm = shared_memory.SharedMemory(name=name, create=name is None, size=size if name is None else 0)
        buffer = np.ndarray((size // 8,), dtype=np.float64, buffer=self._shm.buf)
        self._count = buffer[0:1]
        self.status = buffer[1:1 + self._status_size]
        self.ring = buffer[1 + self._status_size:1 + self._status_size + capacity * self.width].reshape(
            capacity, self.width)
        if name is None:
            buffer[:] = 0.0
        self.name = self._shm.name

    # -- the writer (the loop) ----------------------------------------------------------------------------------
    def row(self) -> np.ndarray:
        """The next row to fill (then :meth:`commit`)."""
        return self.ring[int(self._count[0]) % self.capacity]

    def commit(self) -> None:
        self._count[0] += 1.0

    def write_status(self, values: dict, params: np.ndarray) -> None:
        status = self.status
        status[0] += 1.0  # odd: being written
        for key, value in values.items():
            status[STATUS.names.index(key)] = value
        status[STATUS.size:] = params
        status[0] += 1.0  # even: consistent

    # -- readers (the server) -----------------------------------------------------------------------------------
    @property
    def count(self) -> int:
        """Rows written since the start."""
        return int(self._count[0])

    def rows_since(self, start: int, limit: int | None = None) -> tuple[np.ndarray, int, int]:
        """(a copy of the rows from ``start`` on, at most ``limit``, the next start, the rows lost because the
        writer lapped them)."""
        end = self.count
        room = self.capacity - 1  # the slot after the newest row may be being written
        lost = max(0, end - room - start)
        start += lost
        if limit is not None:
            end = min(end, start + limit)
        if end <= start:
            return np.empty((0, self.width)), start, lost
        index = np.arange(start, end) % self.capacity
        rows = self.ring[index].copy()
        overrun = max(0, self.count - room - start)  # lapped while copying: those rows are not to be trusted
        if overrun:
            rows = rows[overrun:]
            lost += overrun
            start += overrun
        return rows, end, lost

    def read_status(self) -> tuple[dict, np.ndarray]:
        for _ in range(1000):
            before = self.status[0]
            if before % 2.0 == 0.0:
                values = self.status.copy()
                if self.status[0] == before:
                    return dict(zip(STATUS.names, values[:STATUS.size].tolist(), strict=True)), values[STATUS.size:]
        raise RuntimeError("the loop's status block stayed inconsistent")

    def close(self, unlink: bool = False) -> None:
        self.status = self.ring = self._count = None
        self._shm.close()
        if unlink:
            self._shm.unlink()
