"""The kernel's small-angle rotation of (sin, cos) pairs (cogait.models.rotation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogait.models.rotation import SMALL_ANGLE_RAD, rotate_small


@pytest.mark.parametrize("a", np.linspace(-3.0, 3.0, 13))
def test_rotation_matches_sin_cos(a):
    """rotate_small(sin a, cos a, delta) equals sin/cos(a + delta) within 2e-11 for |delta| up to the limit."""
    for delta in np.linspace(-SMALL_ANGLE_RAD, SMALL_ANGLE_RAD, 41):
        s, c = rotate_small(math.sin(a), math.cos(a), delta)
        assert s == pytest.approx(math.sin(a + delta), abs=2e-11)
        assert c == pytest.approx(math.cos(a + delta), abs=2e-11)


def test_many_small_steps_stay_on_the_unit_circle():
    """A stride of 2000 rotations by 1-kHz steps drifts from sin/cos of the summed angle by < 1e-13."""
    a = 0.2
    s, c = math.sin(a), math.cos(a)
    rng = np.random.default_rng(0)
    for delta in rng.uniform(-0.005, 0.005, 2000):
        s, c = rotate_small(s, c, delta)
        a += delta
    assert abs(s - math.sin(a)) < 1e-13 and abs(c - math.cos(a)) < 1e-13


def test_rotating_two_angles_by_one_step_equals_two_rotations():
    """rotate_small_both(a, b, delta) equals rotate_small of a and of b by delta (the series is shared)."""
    from cogait.models.rotation import rotate_small_both

    for a, b, delta in ((0.3, 1.9, 0.004), (-1.2, 0.1, -0.2)):
        got = rotate_small_both(math.sin(a), math.cos(a), math.sin(b), math.cos(b), delta)
        want = rotate_small(math.sin(a), math.cos(a), delta) + rotate_small(math.sin(b), math.cos(b), delta)
        assert got == pytest.approx(want, abs=1e-16)
