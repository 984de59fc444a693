"""What the loop process shares with the server process without a lock, in one block of shared memory: a ring of
signal rows, a ring of stride summaries, a status block and two links, one written by each side.

The loop writes, the server reads. The signal ring's rows are the loop's per-cycle signals (:data:`SIGNAL_HEAD` then
the device's sample channels); the stride ring's are each stride's binned profile and reference, for the adaptation
worker (a pipe's write cost the stride's last cycle 0.1 ms, measured; a row here costs a copy). A row is written
before its ring's count moves past it, so a reader that copies the rows up to the count it read first, and checks
afterwards that the writer has not lapped them, never reads a half-written row. The status block is a seqlock: the
writer makes its sequence odd, writes, makes it even; a reader retries while the sequence is odd or changed under
it. The links are single values, each with one writer, read whole (an aligned 8-byte store is atomic on
x86-64): the loop's (:data:`LOOP_LINK`, every cycle) carries its heartbeat and the drive commands it wrote, which the
drives' watchdog watches; the server's (:data:`SERVER_LINK`) carries its heartbeat, the e-stop requests (the e-stop's
own path into the loop, which no pipe, lock or queue can hold up) and the watchdog's trip. All rely on stores
becoming visible in program order, which x86-64 guarantees (its memory model is total store
order); on a weaker one (AArch64) they would need barriers. The loop is the only writer.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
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
#: what the loop writes every cycle: its heartbeat (the cycle), the drive commands written so far, whether the drives
#: are enabled, the e-stop requests it has acted on (the server's, the listener's) and the start of the cycle that
#: acted on the last one
LOOP_LINK = Layout("loop_link", [("heartbeat", "1"), ("commands", "1"), ("drives_on", "1"), ("estops_seen", "1"),
                                 ("estop_safe_s", "s"), ("listener_estops_seen", "1")])
#: what the server's side writes: its heartbeat, the e-stop requests and the last one's source (:data:`ESTOP_SOURCES`),
#: the drives' watchdog: tripped (torque off, brakes on) and how long the commands had stopped [s], and the e-stop
#: listener's own requests (its process is the only writer of that one)
SERVER_LINK = Layout("server_link", [("heartbeat", "1"), ("estop_requests", "1"), ("estop_source", "1"),
                                     ("drive_tripped", "1"), ("drive_silent_s", "s"), ("listener_estops", "1")])
#: who asked the server for an e-stop, by the code in SERVER_LINK's estop_source (the listener has its own counter)
ESTOP_SOURCES = ("api", "dashboard")
#: the session states as numbers in the status block and the rows, and back
STATES = ("stopped", "homing", "running", "compliant", "safe_hold", "braked", "estop", "fault")

#: stride summaries the loop may post before the server reads them (a stride takes about a second)
STRIDE_SLOTS = 8


def signal_layout(samples: Layout) -> Layout:
    """A signal row: the head, then the device's sample channels."""
    return Layout("runtime_signals", [*SIGNAL_HEAD, *zip(samples.names, samples.units, strict=True)])


class Ring:
    """``capacity`` rows of ``width`` values in ``buffer``, after the count of rows written; one writer."""

    def __init__(self, buffer: np.ndarray, capacity: int, width: int):
        self.capacity, self.width = capacity, width
        self._count = buffer[0:1]
        self.rows = buffer[1:1 + capacity * width].reshape(capacity, width)

    @staticmethod
    def size(capacity: int, width: int) -> int:
        """The values a ring of ``capacity`` rows of ``width`` takes."""
        return 1 + capacity * width

    # -- the writer (the loop) ----------------------------------------------------------------------------------
    def row(self) -> np.ndarray:
        """The next row to fill (then :meth:`commit`)."""
        return self.rows[int(self._count[0]) % self.capacity]

    def commit(self) -> None:
        self._count[0] += 1.0

    # -- readers (the server) -----------------------------------------------------------------------------------
    @property
    def count(self) -> int:
        """Rows written since the start."""
        return int(self._count[0])

    def since(self, start: int, limit: int | None = None) -> tuple[np.ndarray, int, int]:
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
        rows = self.rows[index].copy()
        overrun = max(0, self.count - room - start)  # lapped while copying: those rows are not to be trusted
        if overrun:
            rows = rows[overrun:]
            lost += overrun
            start += overrun
        return rows, end, lost


@dataclass(frozen=True)
class StrideSummary:
    """What the adaptation worker gets of a stride: its number, duration [s], binned profile (n_bins, channels)
    and the reference parameters it walked on."""

    stride: int
    duration_s: float
    profile: np.ndarray
    params: np.ndarray


def attach_links(name: str) -> tuple[shared_memory.SharedMemory, np.ndarray, np.ndarray]:
    """The block ``name``'s two links alone (they lead it, whatever the layouts after them): (the block, the loop's
    link, the server's link), for a process that needs nothing else (the e-stop listener)."""
    shm = shared_memory.SharedMemory(name=name, create=False)
    links = np.ndarray((LOOP_LINK.size + SERVER_LINK.size,), dtype=np.float64, buffer=shm.buf)
    return shm, links[:LOOP_LINK.size], links[LOOP_LINK.size:]


class SharedState:
    """The signal ring (``capacity`` rows of ``signals``), the stride ring (:data:`STRIDE_SLOTS` summaries of a
    ``profile_shape`` profile and ``params`` values) and the status block (STATUS, then the ``params``) in one
    shared-memory block, created (``name`` None) or attached (by ``name``)."""

    def __init__(self, signals: Layout, params: int, profile_shape: tuple[int, int], capacity: int = 1 << 15,
                 name: str | None = None):
        self.signals = signals
        self.width = signals.size
        self._status_size = STATUS.size + params
        self.profile_shape = profile_shape
        stride_width = 2 + profile_shape[0] * profile_shape[1] + params
        signal_size = Ring.size(capacity, self.width)
        links = LOOP_LINK.size + SERVER_LINK.size
        size = 8 * (links + self._status_size + signal_size + Ring.size(STRIDE_SLOTS, stride_width))
        self._shm = shared_memory.SharedMemory(name=name, create=name is None, size=size if name is None else 0)
        whole = np.ndarray((size // 8,), dtype=np.float64, buffer=self._shm.buf)
        if name is None:
            whole[:] = 0.0
        self.loop_link = whole[:LOOP_LINK.size]
        self.server_link = whole[LOOP_LINK.size:links]
        buffer = whole[links:]
        self.status = buffer[:self._status_size]
        self.signal_ring = Ring(buffer[self._status_size:], capacity, self.width)
        self.stride_ring = Ring(buffer[self._status_size + signal_size:], STRIDE_SLOTS, stride_width)
        self.name = self._shm.name

    # -- the writer (the loop) ----------------------------------------------------------------------------------
    def row(self) -> np.ndarray:
        """The next signal row to fill (then :meth:`commit`)."""
        return self.signal_ring.row()

    def commit(self) -> None:
        self.signal_ring.commit()

    def post_stride(self, stride: int, duration_s: float, profile: np.ndarray, params: np.ndarray) -> None:
        """A stride's summary for the adaptation worker."""
        row = self.stride_ring.row()
        size = profile.size
        row[0], row[1] = stride, duration_s
        row[2:2 + size] = profile.ravel()
        row[2 + size:] = params
        self.stride_ring.commit()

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
        """Signal rows written since the start."""
        return self.signal_ring.count

    def rows_since(self, start: int, limit: int | None = None) -> tuple[np.ndarray, int, int]:
        """(a copy of the signal rows from ``start`` on, at most ``limit``, the next start, the rows lost because
        the writer lapped them)."""
        return self.signal_ring.since(start, limit)

    def strides_since(self, start: int) -> tuple[list[StrideSummary], int, int]:
        """(the stride summaries posted from ``start`` on, the next start, those lost because the writer lapped
        them)."""
        rows, end, lost = self.stride_ring.since(start)
        size = self.profile_shape[0] * self.profile_shape[1]
        return [StrideSummary(int(row[0]), float(row[1]), row[2:2 + size].reshape(self.profile_shape),
                              row[2 + size:]) for row in rows], end, lost

    def read_status(self) -> tuple[dict, np.ndarray]:
        # a writer descheduled mid-write (a busy host) leaves the sequence odd for a scheduler's quantum or more:
        # retry for a while, yielding, rather than a fixed number of times
        end = time.monotonic() + 0.2
        while True:
            before = self.status[0]
            if before % 2.0 == 0.0:
                values = self.status.copy()
                if self.status[0] == before:
                    return dict(zip(STATUS.names, values[:STATUS.size].tolist(), strict=True)), values[STATUS.size:]
            if time.monotonic() > end:
                raise RuntimeError("the loop's status block stayed inconsistent for 0.2 s (its writer is stopped "
                                   "mid-write)")
            time.sleep(0)

    def close(self, unlink: bool = False) -> None:
        self.status = self.signal_ring = self.stride_ring = self.loop_link = self.server_link = None
        self._shm.close()
        if unlink:
            self._shm.unlink()
