"""Nominal gait (Fourier fit of Winter 2009) and the eq. (5) trajectory parameterisation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.parameterisation import PARAM_NAMES, TrajectoryParams, reference_with_jacobian
from cogait.data import load_table
from cogait.errors import ConfigError
from cogait.gait.nominal import NominalGait, fourier_series

TABLE_2PCT = "winter2009_single_subject_gaitcycle_2pct_DERIVED.csv"
GAIT = NominalGait()
JOINTS = {"hip": 0, "knee": 1}


def _random_coeffs(seed: int, harmonics: int = 6) -> np.ndarray:
    rng = np.random.default_rng(seed)
    c = rng.normal(0.0, 0.3, size=(2, harmonics + 1))
    c[1, 0] = 0.0
    return c


COEFFS = {"hip": GAIT.pack()[0], "knee": GAIT.pack()[1], "random": _random_coeffs(3)}
coeffs_param = pytest.mark.parametrize("coeffs", list(COEFFS.values()), ids=list(COEFFS))


@pytest.mark.parametrize("period", [0.987, 2.0])
@pytest.mark.parametrize("joint, column", [("hip", "hip_flexion_deg"), ("knee", "knee_flexion_deg")])
def test_nominal_gait_reproduces_winter_2pct_table(period, joint, column):
    """NominalGait at phase pct/100 of the stride matches the shipped 2 % Winter table within 0.5 deg."""
    table = load_table(TABLE_2PCT)
    pct = np.array(table.column("pct_gait_cycle"), dtype=float)
    expected = np.array(table.column(column), dtype=float)
    assert pct[0] == 0.0 and pct[-1] == 100.0 and len(pct) == 51
    angles = np.degrees(NominalGait(stride_period_s=period).angles(pct / 100.0 * period)[:, JOINTS[joint]])
    np.testing.assert_allclose(angles, expected, atol=0.5)


def test_nominal_gait_shape_landmarks():
    """The nominal gait keeps Winter's landmarks: knee peak 60-70 deg in swing (60-80 % of the cycle), hip
    extension peak (below -5 deg) near 50 %, hip flexion peak (above 20 deg) in late swing."""
    u = np.linspace(0.0, 1.0, 1001)
    ang = np.degrees(GAIT.angles(u * GAIT.stride_period_s))
    assert 60.0 < ang[:, 1].max() < 70.0
    assert 0.6 < u[np.argmax(ang[:, 1])] < 0.8
    assert ang[:, 0].min() < -5.0
    assert 0.4 < u[np.argmin(ang[:, 0])] < 0.6
    assert ang[:, 0].max() > 20.0
    assert 0.75 < u[np.argmax(ang[:, 0])] < 0.95


@coeffs_param
def test_fourier_series_value_equals_direct_sum(coeffs):
    """fourier_series' recurrence equals the direct sum a_k cos(2 pi k u) + b_k sin(2 pi k u)."""
    k = np.arange(coeffs.shape[1])
    for u in np.linspace(-1.3, 2.7, 41):
        direct = coeffs[0] @ np.cos(2 * np.pi * k * u) + coeffs[1] @ np.sin(2 * np.pi * k * u)
        assert fourier_series(u, coeffs)[0] == pytest.approx(direct, rel=1e-11, abs=1e-12)


@coeffs_param
def test_fourier_series_derivatives_match_finite_differences(coeffs):
    """Each of fourier_series' three phase derivatives is the central difference of the one before."""
    h = 1e-6
    for u in np.linspace(0.0, 1.0, 23):
        lo, hi = np.array(fourier_series(u - h, coeffs)), np.array(fourier_series(u + h, coeffs))
        fd = (hi - lo) / (2 * h)
        exact = np.array(fourier_series(u, coeffs))
        scale = np.abs(exact).max() + 1.0
        np.testing.assert_allclose(exact[1:], fd[:3], rtol=1e-6, atol=1e-7 * scale * 2 * np.pi)


@pytest.mark.parametrize("period", [0.987, 2.0, 3.5])
def test_nominal_derivatives_are_series_scaled_by_period(period):
    """NominalGait.derivatives = fourier_series(t/T) with d/dt = (1/T) d/du and d2/dt2 = (1/T^2) d2/du2."""
    gait = NominalGait(stride_period_s=period)
    t = np.linspace(0.0, 2.0 * period, 37)
    f, df, d2f = gait.derivatives(t)
    for i, ti in enumerate(t):
        for j in range(2):
            s = fourier_series(ti / period, gait.pack()[j])
            np.testing.assert_allclose([f[i, j], df[i, j], d2f[i, j]],
                                       [s[0], s[1] / period, s[2] / period**2], rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(gait.angles(t), f)


def test_nominal_gait_is_periodic():
    """The nominal gait and its derivatives repeat after one stride period."""
    t = np.linspace(0.0, 2.0, 17)
    for a, b in zip(GAIT.derivatives(t), GAIT.derivatives(t + GAIT.stride_period_s), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-9)


# ---- eq. (5) ----------------------------------------------------------------------------------------

CASES = [(1.0, 1.0, 0.0), (1.3, 0.8, 0.1), (0.7, 1.4, -0.2)]
cases = pytest.mark.parametrize("a, c, d", CASES)
joint_param = pytest.mark.parametrize("joint", list(JOINTS), ids=list(JOINTS))


def _ref(t, a, c, d, joint):
    return np.array(reference_with_jacobian(t, a, c, d, GAIT.pack()[JOINTS[joint]], GAIT.stride_period_s))


@cases
@joint_param
def test_reference_equals_eq5(a, c, d, joint):
    """reference_with_jacobian's q is a * phi_gen(t / c) + d, as TrajectoryParams.angles computes."""
    t = np.linspace(0.0, 4.0, 41)
    j = JOINTS[joint]
    values = [a, c, d] * 2
    tp = TrajectoryParams(*values)
    expected = a * GAIT.angles(t / c)[:, j] + d
    got = np.array([_ref(x, a, c, d, joint)[0] for x in t])
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(tp.angles(GAIT, t)[:, j], expected, rtol=1e-12, atol=1e-14)


@cases
@joint_param
def test_reference_jacobian_matches_finite_differences(a, c, d, joint):
    """d(q, qd, qdd)/da and /dc of reference_with_jacobian equal central differences; d shifts q only."""
    h = 1e-6
    for t in np.linspace(0.0, 2.0 * c * GAIT.stride_period_s, 17):
        r = _ref(t, a, c, d, joint)
        fd_a = (_ref(t, a + h, c, d, joint) - _ref(t, a - h, c, d, joint)) / (2 * h)
        fd_c = (_ref(t, a, c + h, d, joint) - _ref(t, a, c - h, d, joint)) / (2 * h)
        fd_d = (_ref(t, a, c, d + h, joint) - _ref(t, a, c, d - h, joint)) / (2 * h)
        scale = np.abs(r[:3]).max() + 1.0
        # r = (q, qd, qdd, dq_da, dq_dc, dqd_da, dqd_dc, dqdd_da, dqdd_dc)
        np.testing.assert_allclose(r[[3, 5, 7]], fd_a[:3], rtol=1e-6, atol=1e-6 * scale)
        np.testing.assert_allclose(r[[4, 6, 8]], fd_c[:3], rtol=1e-6, atol=1e-6 * scale)
        np.testing.assert_allclose(fd_d[:3], [1.0, 0.0, 0.0], atol=1e-6)


@cases
@joint_param
def test_reference_velocity_acceleration_match_time_differences(a, c, d, joint):
    """reference_with_jacobian's qd and qdd equal central time differences of q and of qd."""
    h = 1e-5
    for t in np.linspace(0.0, 2.0 * c * GAIT.stride_period_s, 17):
        r = _ref(t, a, c, d, joint)
        lo, hi = _ref(t - h, a, c, d, joint), _ref(t + h, a, c, d, joint)
        scale = np.abs(r[:3]).max() + 1.0
        assert r[1] == pytest.approx((hi[0] - lo[0]) / (2 * h), rel=1e-6, abs=1e-6 * scale)
        assert r[2] == pytest.approx((hi[1] - lo[1]) / (2 * h), rel=1e-6, abs=1e-6 * scale)
        assert r[2] == pytest.approx((hi[0] - 2 * r[0] + lo[0]) / h**2, rel=1e-3, abs=1e-3 * scale)


def test_time_stretch_slows_the_gait():
    """c stretches time: with c = 2 the reference at 2t equals the nominal at t, and its speed halves."""
    for t in np.linspace(0.0, 2.0, 11):
        r1 = _ref(t, 1.0, 1.0, 0.0, "knee")
        r2 = _ref(2.0 * t, 1.0, 2.0, 0.0, "knee")
        np.testing.assert_allclose(r2[:3], r1[:3] * [1.0, 0.5, 0.25], rtol=1e-10, atol=1e-12)


# ---- TrajectoryParams ---------------------------------------------------------------------------------

def test_from_degrees_converts_and_defaults():
    """from_degrees takes d in degrees and keeps left-out keys nominal (a = c = 1, d = 0)."""
    tp = TrajectoryParams.from_degrees(a1=1.2, d2=-10.0)
    np.testing.assert_allclose(tp.pack(), [1.2, 1.0, 0.0, 1.0, 1.0, math.radians(-10.0)], rtol=1e-15)
    assert tp.to_degrees()["d2"] == pytest.approx(-10.0, rel=1e-14)
    np.testing.assert_allclose(TrajectoryParams.from_degrees(**tp.to_degrees()).pack(), tp.pack(), rtol=1e-15)


@pytest.mark.parametrize("key", ["a3", "c", "d1_rad", "A1", ""])
def test_from_degrees_rejects_unknown_keys(key):
    """from_degrees rejects a key outside a1..d2 with a ConfigError naming that key."""
    with pytest.raises(ConfigError) as err:
        TrajectoryParams.from_degrees(**{key: 1.0})
    assert repr(key) in str(err.value)


@pytest.mark.parametrize("key, value", [
    ("a1", 0.29), ("a2", 2.01), ("c1", 0.49), ("c2", 2.1), ("d1", 30.5), ("d2", -31.0),
    ("a1", float("nan")), ("c2", float("inf")),
])
def test_from_degrees_rejects_out_of_range(key, value):
    """Amplitudes outside [0.3, 2], time scales outside [0.5, 2], offsets outside +-30 deg: ConfigError."""
    with pytest.raises(ConfigError):
        TrajectoryParams.from_degrees(**{key: value})


@pytest.mark.parametrize("key, value", [("a1", 0.3), ("a2", 2.0), ("c1", 0.5), ("c2", 2.0), ("d1", 30.0),
                                        ("d2", -30.0)])
def test_from_degrees_accepts_range_ends(key, value):
    """The ends of the allowed ranges themselves are accepted."""
    tp = TrajectoryParams.from_degrees(**{key: value})
    assert tp.to_degrees()[key] == pytest.approx(value, rel=1e-12)


@pytest.mark.parametrize("w1, w2", [(0.5, 0.5), (0.3, 0.7), (1.0, 0.0)])
def test_coupled_gives_weighted_sum(w1, w2):
    """coupled() sets both time scales to w1 c1 + w2 c2 and leaves amplitudes and offsets alone."""
    tp = TrajectoryParams(1.1, 0.8, 0.05, 0.9, 1.4, -0.1)
    out = tp.coupled(w1, w2)
    c = w1 * 0.8 + w2 * 1.4
    np.testing.assert_allclose(out.pack(), [1.1, c, 0.05, 0.9, c, -0.1], rtol=1e-15)
    assert PARAM_NAMES == ("a1", "c1", "d1", "a2", "c2", "d2")
