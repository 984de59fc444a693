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
