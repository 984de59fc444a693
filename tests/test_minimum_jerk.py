"""The homing's minimum-jerk move (cogait.gait.minimum_jerk) against its closed forms and finite differences."""

from __future__ import annotations

import numpy as np

from cogait.gait.minimum_jerk import MinimumJerkMove

START = np.array([[0.3, -0.1], [0.0, 1.2]])
END = np.array([[-0.2, 0.4], [0.5, 0.1]])


def test_the_move_starts_and_ends_at_rest_with_its_peak_velocity_at_mid_move():
    """At 0 and T on the end points at rest; at T/2 the midpoint at 15/8 (q1 - q0) / T; held outside [0, T]."""
    move = MinimumJerkMove(START, END, 2.0)
    for t, position in ((0.0, START), (2.0, END), (-1.0, START), (3.0, END)):
        q, v = move.at(t)
        np.testing.assert_allclose(q, position, atol=1e-15)
        np.testing.assert_allclose(v, 0.0, atol=1e-15)
    q, v = move.at(1.0)
    np.testing.assert_allclose(q, 0.5 * (START + END), atol=1e-15)
    np.testing.assert_allclose(v, 15.0 / 8.0 * (END - START) / 2.0, atol=1e-15)


def test_the_velocity_is_the_positions_derivative():
    """The velocity equals the central finite difference of the position (h = 1e-6 s) along the move."""
    move = MinimumJerkMove(START, END, 1.5)
    h = 1e-6
    for t in np.linspace(0.05, 1.45, 15):
        finite = (move.at(t + h)[0] - move.at(t - h)[0]) / (2 * h)
        np.testing.assert_allclose(move.at(t)[1], finite, atol=1e-8)


def test_its_squared_jerk_is_the_known_minimum():
    """The integral of the squared jerk, from third finite differences, is Flash and Hogan's minimum 720 d^2 / T^5,
    below that of another move from rest to rest without acceleration at its ends (the minimum-snap one)."""
    duration, span = 1.25, 0.8
    move = MinimumJerkMove(np.zeros(1), np.array([span]), duration)
    t = np.linspace(0.0, duration, 20001)
    dt = t[1] - t[0]
    position = np.array([move.at(x)[0][0] for x in t])
    jerk = np.diff(position, 3) / dt**3
    cost = np.sum(jerk**2) * dt
    np.testing.assert_allclose(cost, 720.0 * span**2 / duration**5, rtol=1e-3)
    tau = t / duration  # the minimum-snap move, also at rest with no acceleration at both ends
    snap = span * tau**4 * (35.0 - 84.0 * tau + 70.0 * tau**2 - 20.0 * tau**3)
    assert cost < np.sum((np.diff(snap, 3) / dt**3) ** 2) * dt


def test_within_takes_the_time_its_peak_velocity_needs_or_the_least():
    """within(): the fastest element peaks at the given velocity, unless the least time is longer (and a move of
    nothing takes the least time)."""
    move = MinimumJerkMove.within(START, END, peak_velocity=0.5, least_s=0.1)
    peak = np.max(np.abs(move.at(0.5 * move.duration_s)[1]))
    np.testing.assert_allclose(peak, 0.5, rtol=1e-12)
    assert MinimumJerkMove.within(START, END, peak_velocity=100.0, least_s=1.0).duration_s == 1.0
    assert MinimumJerkMove.within(START, START, peak_velocity=0.5, least_s=1.0).duration_s == 1.0
