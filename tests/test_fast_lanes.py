"""SIMD pairs and quads of the fused kernel (cogait.devices.lokomat._fast.lanes): each lane computes what the scalar
code does."""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from cogait.devices.lokomat._fast.drive import linkage_angle_trig, transmission_terms_psi
from cogait.devices.lokomat._fast.lanes import (
    halves,
    join,
    lane,
    load_quad,
    pair,
    quad,
    splat,
    splat_quad,
    store_quad3,
    swap_halves,
    zip_joints,
)
from cogait.models.drive import smooth_sign, transmission_gain_and_slope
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
    cos_psi, sin_psi = linkage_angle_trig(c, s, drive)
    k_t, _, k_t_slope, _ = transmission_terms_psi(cos_psi, sin_psi, drive)
    slope = k_t_slope / k_t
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
    k_t, slope = transmission_gain_and_slope(q, drive)
    qdd1, qdd2 = forward_dynamics_constants(s, c, s, s * c, qd, -qd, k_t, slope, lc, 0.1, 0.2)
    rs, rc = rotate_small(s, c, qd * 1e-3)
    return np.array([k_t, slope, qdd1, qdd2, rs, rc, smooth_sign(qd, 2.0)])


@pytest.mark.parametrize("q0,q1,qd0,qd1", [(0.1, 0.9, 1.2, -0.3), (-0.4, 0.3, 0.0, 0.2)])
def test_model_kernels_run_unchanged_on_pairs(q0, q1, qd0, qd1):
    """The fused kernel's drive forms (K_T and its slope), the leg's forward dynamics, the rotation and the friction
    sign on pairs equal their
    scalar results leg by leg (to rounding: multiply-adds may fuse differently)."""
    from cogait.devices.lokomat.config import LokomatConfig

    drive = tuple(LokomatConfig().hardware.knee_drive.pack())
    lc0 = (1.2, 0.3, 0.25, 40.0, 12.0)
    lc1 = (1.1, 0.28, 0.22, 38.0, 11.0)
    got = _models_on_pairs(q0, q1, qd0, qd1, drive, lc0, lc1)
    np.testing.assert_allclose(got[:, 0], _models_on_scalars(q0, qd0, drive, lc0), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(got[:, 1], _models_on_scalars(q1, qd1, drive, lc1), rtol=1e-13, atol=1e-15)


@numba.njit
def _operations_quad(a, b, s):
    qa = quad(a[0], a[1], a[2], a[3])
    qb = quad(b[0], b[1], b[2], b[3])
    out = (qa + qb, qa - qb, qa * qb, qa / qb, -qa, math.sqrt(qa * qa + s), min(qa, qb), max(qa, qb), qa + s, s - qa,
           s * qa, s / qa, min(qa, s), max(s, qa), 2 * qa, splat_quad(s) + qa)
    got = np.empty((len(out), 4))
    for i in numba.literal_unroll(range(len(out))):
        for j in range(4):
            got[i, j] = lane(out[i], j)
    return got


def test_every_quad_operation_matches_the_scalar_one_in_each_lane():
    """The same operations on quads equal the scalar results in each of the four lanes."""
    rng = np.random.default_rng(2)
    for _ in range(50):
        a, b = rng.normal(size=4), rng.normal(size=4)
        s = float(rng.uniform(0.1, 2.0))
        got = _operations_quad(a, b, s)
        for j in range(4):
            np.testing.assert_allclose(got[:, j], _operations_scalar(a[j], b[j], s), rtol=1e-15, atol=0)


@numba.njit
def _shuffles(x, array):
    q = quad(x[0], x[1], x[2], x[3])
    hips, knees = halves(q)
    swapped = join(knees, hips)
    exchanged = swap_halves(q)
    loaded = load_quad(array, 1, 2)
    store_quad3(array, 2, 3, q)
    params = zip_joints((x[0], x[1]), (x[2], x[3]))
    out = np.empty((6, 4))
    for j in range(4):
        out[5, j] = lane(exchanged, j)
        out[0, j] = lane(swapped, j)
        out[1, j] = lane(loaded, j)
        out[2, j] = lane(params[0], j)
        out[3, j] = lane(params[1], j)
    out[4, :2] = lane(hips, 0), lane(hips, 1)
    out[4, 2:] = lane(knees, 0), lane(knees, 1)
    return out


def test_halves_join_load_and_zip_place_every_lane():
    """halves/join/swap_halves move pairs, load_quad/store_quad3 touch one row only, zip_joints gives (h, h, k, k)."""
    x = np.array([1.0, 2.0, 3.0, 4.0])
    array = np.arange(48.0).reshape(3, 4, 4)
    got = _shuffles(x, array)
    np.testing.assert_array_equal(got[0], [3.0, 4.0, 1.0, 2.0])
    np.testing.assert_array_equal(got[5], [3.0, 4.0, 1.0, 2.0])
    np.testing.assert_array_equal(got[1], array[1, 2])
    np.testing.assert_array_equal(got[2], [1.0, 1.0, 3.0, 3.0])
    np.testing.assert_array_equal(got[3], [2.0, 2.0, 4.0, 4.0])
    np.testing.assert_array_equal(got[4], x)
    np.testing.assert_array_equal(array[2, 3], x)
    untouched = np.ones(array.shape, dtype=bool)
    untouched[2, 3] = False
    np.testing.assert_array_equal(array[untouched], np.arange(48.0).reshape(3, 4, 4)[untouched])


@numba.njit
def _drive_on_quads(q, qd, hip, knee):
    c = quad(math.cos(q[0]), math.cos(q[1]), math.cos(q[2]), math.cos(q[3]))
    s = quad(math.sin(q[0]), math.sin(q[1]), math.sin(q[2]), math.sin(q[3]))
    drive = zip_joints(hip, knee)
    cos_psi, sin_psi = linkage_angle_trig(c, s, drive)
    k_t, _, k_t_slope, _ = transmission_terms_psi(cos_psi, sin_psi, drive)
    slope = k_t_slope / k_t
    f = smooth_sign(quad(qd[0], qd[1], qd[2], qd[3]), 2.0)
    out = np.empty((3, 4))
    for j in range(4):
        out[0, j], out[1, j], out[2, j] = lane(k_t, j), lane(slope, j), lane(f, j)
    return out


def test_drive_kernels_on_quads_use_each_joints_parameters():
    """The fused kernel's K_T and slope on a quad equal the plain scalar forms, the hip's drive in lanes 0-1, the
    knee's in 2-3."""
    from cogait.devices.lokomat.config import LokomatConfig

    hw = LokomatConfig().hardware
    hip, knee = tuple(hw.hip_drive.pack()), tuple(hw.knee_drive.pack())
    q = np.array([0.3, -0.1, 0.6, 1.0])
    qd = np.array([0.5, -2.5, 0.0, 1.5])
    got = _drive_on_quads(q, qd, hip, knee)
    for j, drive in enumerate((hip, hip, knee, knee)):
        np.testing.assert_allclose(got[:2, j], transmission_gain_and_slope(q[j], np.array(drive)), rtol=1e-13)
        np.testing.assert_allclose(got[2, j], smooth_sign(qd[j], 2.0), rtol=1e-15, atol=1e-300)
