"""Named events of a device's state: guard functions whose sign change is the event, found inside the compiled
per-sample step, with the crossing's time refined between samples (Drake's witness functions are the model).

A device declares its events once (:class:`Events`: names and each one's direction), evaluates each guard after
every step, and where one has changed sign in the way declared, finds the crossing within the step by the Illinois
method on the step's fraction (:func:`bracket`, :func:`next_fraction`, :func:`narrow`): the device's own step
re-run from the step's start over a part of the step, so the state at the event is the integrator's, not an
interpolation's. A reset map (an impact, the contact point handed from heel to toe) then applies at that instant
and the rest of the step runs from it.

The events found go to an :class:`EventLog` (a preallocated array the kernel appends to: the event's index, its
time, the sample it fell in), which the result keeps, so that phases, strides and metrics hang off events, never
off sample counters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from cogait.layout import Layout

#: a guard's sign change that counts: from negative to non-negative, the reverse, or either
RISING, FALLING, EITHER = 1, -1, 0
#: one row of the event log
EVENT_ROW = Layout("event", [("event", "1"), ("time", "s"), ("sample", "1")])
#: the Illinois iteration's budget and tolerance on the step's fraction (1e-12 of a 1 ms step is a femtosecond)
MAX_ITERATIONS = 60
FRACTION_TOL = 1e-12


@numba.njit(cache=True, nogil=True)
def crossed(before, after, direction):
    """Whether a guard that went from ``before`` to ``after`` over a step crossed zero the way ``direction`` says
    (RISING: from < 0 to >= 0; FALLING: from > 0 to <= 0; EITHER: one of the two)."""
    rising = before < 0.0 <= after
    falling = before > 0.0 >= after
    if direction > 0:
        return rising
    if direction < 0:
        return falling
    return rising or falling


@numba.njit(cache=True, nogil=True)
def bracket(g_before, g_after):
    """The Illinois iteration's state for a guard that went from ``g_before`` to ``g_after`` over a step: the step's
    fractions at both ends, the guard there and the side last moved, packed for :func:`next_fraction` and
    :func:`narrow`.

    The device's kernel runs the iteration itself, re-running its own integrator from the step's start over
    ``theta`` of the step::

        b = bracket(g0, g1)
        for _ in range(MAX_ITERATIONS):
            theta = next_fraction(b)
            at = advance(state, theta * h, params)
            if narrow(b, theta, guard(at, params)):
                break

    (a kernel that took its integrator and guard as arguments instead could not be cached by numba)."""
    return np.array([0.0, 1.0, g_before, g_after, 0.0])


@numba.njit(cache=True, nogil=True)
def next_fraction(b):
    """The next fraction of the step to try: the secant through the bracket's ends (Illinois: a regula falsi that
    halves a stale end's weight, so it converges superlinearly where plain regula falsi stalls)."""
    lo, hi, g_lo, g_hi = b[0], b[1], b[2], b[3]
    if g_hi == 0.0:
        return hi
    return (lo * g_hi - hi * g_lo) / (g_hi - g_lo)


@numba.njit(cache=True, nogil=True)
def narrow(b, theta, g):
    """Narrow the bracket by the guard ``g`` found at ``theta``; True once the crossing is found (the guard zero,
    or the bracket narrower than FRACTION_TOL)."""
    if g == 0.0 or b[1] - b[0] < FRACTION_TOL:
        return True
    if (g < 0.0) == (b[2] < 0.0):
        b[0], b[2] = theta, g
        if b[4] == -1.0:
            b[3] *= 0.5
        b[4] = -1.0
    else:
        b[1], b[3] = theta, g
        if b[4] == 1.0:
            b[2] *= 0.5
        b[4] = 1.0
    return b[1] - b[0] < FRACTION_TOL


@numba.njit(cache=True, nogil=True)
def log_event(log, count, event, time, sample):
    """Append (event, time, sample) to ``log`` at row ``count`` (dropped when full); the new count, which keeps
    counting past the log's end so that the caller can tell how many were lost."""
    if count < log.shape[0]:
        log[count, 0] = event
        log[count, 1] = time
        log[count, 2] = sample
    return count + 1


@dataclass(frozen=True)
class Events:
    """A device's events: their names (the log's event index is the position here) and each one's direction."""

    names: tuple[str, ...]
    directions: tuple[int, ...]

    def __post_init__(self):
        if len(self.names) != len(self.directions) or len(set(self.names)) != len(self.names):
            raise ValueError(f"events {self.names}: one direction per name, no name twice")

    def index(self, name: str) -> int:
        """The log's index of the event ``name``."""
        return self.names.index(name)

    def log(self, capacity: int) -> np.ndarray:
        """An empty log of ``capacity`` rows for the kernel to fill (:func:`log_event`)."""
        return EVENT_ROW.zeros(capacity)


@dataclass(frozen=True)
class EventLog:
    """The events of a run: each row of ``rows`` (:data:`EVENT_ROW`) one event, in time order, named by ``events``;
    ``lost`` counts those that did not fit the log."""

    events: Events
    rows: np.ndarray
    lost: int = 0

    @classmethod
    def of(cls, events: Events, log: np.ndarray, count: int) -> EventLog:
        """The first ``count`` rows of a kernel's ``log``."""
        kept = min(count, log.shape[0])
        return cls(events, log[:kept].copy(), count - kept)

    def times(self, name: str) -> np.ndarray:
        """The times [s] of every ``name`` event."""
        return self.rows[self.rows[:, 0] == self.events.index(name), 1]

    def as_dict(self) -> dict[str, list[float]]:
        """{event name: [its times in s]} (JSON)."""
        return {name: [float(t) for t in self.times(name)] for name in self.events.names}
