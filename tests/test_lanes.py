"""Two-lane SIMD pairs (cogait.models.lanes): each lane computes exactly what the scalar code does."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from cogait.models.drive import smooth_sign, transmission_gain_slope_trig
from cogait.models.lanes import lane, pair, splat
from cogait.models.rotation import rotate_small
from cogait.models.two_link import forward_dynamics_constants


@numba.njit
def _lanes(values):
    """A tuple of pairs as an array (len, 2)."""
    out = np.empty((len(values), 2))
    for i in numba.literal_unroll(range(len(values))):
        out[i, 0] = lane(values[i], 0)
        out[i, 1] = lane(values[i], 1)
    return out


@numba.njit
def _operations_pair(a0, a1, b0, b1, s):
    a = pair(a0, a1)
    b = pair(b0, b1)
    out = (a + b, a - b, a * b, a / b, -a, math.sqrt(a * a + s), min(a, b), max(a, b), a + s, s - a, s * a, s / a,
           min(a, s), max(s, a), 2 * a, splat(s) + a)
    return _lanes(out)


@numba.njit
def _operations_scalar(a, b, s):
    return np.array([a + b, a - b, a * b, a / b, -a, math.sqrt(a * a + s), min(a, b), max(a, b), a + s, s - a, s * a,
                     s / a, min(a, s), max(s, a), 2 * a, s + a])


def test_every_operation_matches_the_scalar_one_in_each_lane():
    """+, -, *, /, unary -, sqrt, min, max, with pairs and floats mixed, equal the scalar results per lane."""
    rng = np.random.default_rng(1)
    for _ in range(50):
        a0, a1, b0, b1 = rng.normal(size=4)
        s = float(rng.uniform(0.1, 2.0))
        got = _operations_pair(a0, a1, b0, b1, s)
        np.testing.assert_allclose(got[:, 0], _operations_scalar(a0, b0, s), rtol=1e-15, atol=0)
        np.testing.assert_allclose(got[:, 1], _operations_scalar(a1, b1, s), rtol=1e-15, atol=0)


@numba.njit
def _negate_zero(x):
    v = -pair(x, -x)
    return lane(v, 0), lane(v, 1)


def test_negation_flips_the_sign_of_zero():
    """-pair(0, -0) is (-0, 0), as scalar negation gives."""
    right, left = _negate_zero(0.0)
    assert math.copysign(1.0, right) == -1.0 and math.copysign(1.0, left) == 1.0


@numba.njit
def _min_max_nan(x):
    a = pair(x, 1.0)
    b = pair(1.0, x)
    lo = min(a, b)
    return lane(lo, 0), lane(lo, 1), min(x, 1.0), min(1.0, x)


def test_min_keeps_pythons_choice_of_operand_with_nan():
    """min(a, b) per lane is b if b < a else a, so NaN propagates from the first operand only, as in Python."""
    got = _min_max_nan(float("nan"))
    assert math.isnan(got[0]) and got[1] == 1.0
    assert math.isnan(got[2]) == math.isnan(got[0]) and got[3] == got[1]


@numba.njit
def _models_on_pairs(q0, q1, qd0, qd1, drive, lc0, lc1):
    c = pair(math.cos(q0), math.cos(q1))
    s = pair(math.sin(q0), math.sin(q1))
    k_t, slope = transmission_gain_slope_trig(c, s, drive)
    lc = (pair(lc0[0], lc1[0]), pair(lc0[1], lc1[1]), pair(lc0[2], lc1[2]), pair(lc0[3], lc1[3]),
          pair(lc0[4], lc1[4]))
    qd = pair(qd0, qd1)
    qdd1, qdd2 = forward_dynamics_constants(s, c, s, s * c, qd, -qd, k_t, slope, lc, 0.1, 0.2)
    rs, rc = rotate_small(s, c, qd * 1e-3)
    f = smooth_sign(qd, 2.0)
    return _lanes((k_t, slope, qdd1, qdd2, rs, rc, f))


@numba.njit
def _models_on_scalars(q, qd, drive, lc):
    c = math.cos(q)
    s = math.sin(q)
    k_t, slope = transmission_gain_slope_trig(c, s, drive)
    qdd1, qdd2 = forward_dynamics_constants(s, c, s, s * c, qd, -qd, k_t, slope, lc, 0.1, 0.2)
    rs, rc = rotate_small(s, c, qd * 1e-3)
    return np.array([k_t, slope, qdd1, qdd2, rs, rc, smooth_sign(qd, 2.0)])


@pytest.mark.parametrize("q0,q1,qd0,qd1", [(0.1, 0.9, 1.2, -0.3), (-0.4, 0.3, 0.0, 0.2)])
def test_model_kernels_run_unchanged_on_pairs(q0, q1, qd0, qd1):
    """The drive's K_T, the leg's forward dynamics, the rotation and the friction sign on pairs equal their
    scalar results leg by leg (to rounding: multiply-adds may fuse differently)."""
    from cogait.devices.lokomat.config import LokomatConfig

    drive = tuple(LokomatConfig().hardware.knee_drive.pack())
    lc0 = (1.2, 0.3, 0.25, 40.0, 12.0)
    lc1 = (1.1, 0.28, 0.22, 38.0, 11.0)
    got = _models_on_pairs(q0, q1, qd0, qd1, drive, lc0, lc1)
    np.testing.assert_allclose(got[:, 0], _models_on_scalars(q0, qd0, drive, lc0), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(got[:, 1], _models_on_scalars(q1, qd1, drive, lc1), rtol=1e-13, atol=1e-15)
