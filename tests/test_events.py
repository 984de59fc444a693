"""Named events (cogait.devices.events): a sign change found inside a compiled loop of fixed steps, its time refined
between samples to the closed form's, a reset map applied at the event, and the log the result keeps."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from cogait.devices.events import (
    EITHER,
    FALLING,
    MAX_ITERATIONS,
    RISING,
    EventLog,
    Events,
    bracket,
    crossed,
    log_event,
    narrow,
    next_fraction,
)

G = 9.81


@numba.njit(cache=True)
def _fly(state, dt, params):
    """A ball under gravity, stepped exactly (the test's integrator): state (height, velocity)."""
    return np.array([state[0] + state[1] * dt - 0.5 * params[0] * dt * dt, state[1] - params[0] * dt])


@numba.njit(cache=True)
def _height(state, params):
    return state[0] - params[1]  # above the floor at params[1]


@numba.njit(cache=True)
def _bounce(state, params, h, t_end, log):
    """Fixed steps of h; each floor contact found by locate, the velocity reversed times the restitution there."""
    count = 0
    steps = int(round(t_end / h))
    for k in range(steps):
        t = k * h
        after = _fly(state, h, params)
        g0, g1 = _height(state, params), _height(after, params)
        if crossed(g0, g1, FALLING):
            b = bracket(g0, g1)
            theta, at = 1.0, after
            for _ in range(MAX_ITERATIONS):
                theta = next_fraction(b)
                at = _fly(state, theta * h, params)
                if narrow(b, theta, _height(at, params)):
                    break
            count = log_event(log, count, 0, t + theta * h, k)
            at[1] = -params[2] * at[1]  # the impact's reset map
            after = _fly(at, (1.0 - theta) * h, params)
        state = after
    return count


def test_bounces_are_found_at_the_closed_forms_times_between_samples():
    """A ball dropped from 1 m onto a floor with restitution 0.8, 1 ms steps: each bounce's time (t1 = sqrt(2h/g),
    then 2 e^k v1 / g apart) within 1e-9 s, though no sample falls on it."""
    params = np.array([G, 0.0, 0.8])
    log = Events(("floor",), (FALLING,)).log(32)
    count = _bounce(np.array([1.0, 0.0]), params, 1e-3, 2.5, log)
    v1 = math.sqrt(2.0 * G * 1.0)
    expected = [math.sqrt(2.0 / G)]
    while len(expected) < count:
        expected.append(expected[-1] + 2.0 * 0.8 ** len(expected) * v1 / G)
    assert count >= 4
    np.testing.assert_allclose(log[:count, 1], expected, atol=1e-9)
    assert all(abs(t / 1e-3 - round(t / 1e-3)) > 1e-6 for t in log[:count, 1])  # between samples


@pytest.mark.parametrize(("before", "after", "direction", "expected"), [
    (-1.0, 0.5, RISING, True), (-1.0, 0.0, RISING, True), (0.5, -1.0, RISING, False), (0.0, 1.0, RISING, False),
    (1.0, -0.5, FALLING, True), (1.0, 0.0, FALLING, True), (-1.0, 1.0, FALLING, False),
    (-1.0, 1.0, EITHER, True), (1.0, -1.0, EITHER, True), (1.0, 2.0, EITHER, False)])
def test_a_crossing_counts_only_in_its_declared_direction(before, after, direction, expected):
    """RISING: negative to non-negative; FALLING: positive to non-positive; EITHER: one of them; once, not twice at
    a guard that rests on zero."""
    assert crossed(before, after, direction) is expected


def test_the_log_names_its_events_and_counts_what_it_lost():
    """EventLog: each name's times in order; a full log keeps counting, and says how many it lost."""
    events = Events(("heel_strike", "toe_off"), (FALLING, RISING))
    log = events.log(3)
    count = 0
    for row in ((0, 0.1, 100), (1, 0.7, 700), (0, 1.1, 1100), (1, 1.7, 1700)):
        count = log_event(log, count, *row)
    kept = EventLog.of(events, log, count)
    assert kept.times("heel_strike").tolist() == [0.1, 1.1] and kept.times("toe_off").tolist() == [0.7]
    assert kept.lost == 1 and kept.as_dict() == {"heel_strike": [0.1, 1.1], "toe_off": [0.7]}
    with pytest.raises(ValueError):
        Events(("a", "a"), (RISING, RISING))
