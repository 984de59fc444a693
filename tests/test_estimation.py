"""Stride-synchronous active-torque estimators (cogait.estimation.active_torque)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from cogait.errors import ConfigError
from cogait.estimation.active_torque import (
    ESTIMATORS,
    DoubleMovingAverage,
    ModelBaseline,
    PassiveBaseline,
    make_estimator,
)

SHAPE = (12, 2)  # phase bins x (hip, knee)


def _run(estimator, measured, reference=None):
    """Feed the strides in order; return the estimates, shape (strides, *SHAPE)."""
    if reference is None:
        reference = np.zeros_like(measured)
    state = estimator.init_state(measured.shape[1:])
    out = []
    for x, r in zip(measured, reference, strict=True):
        est, state = estimator.update(x, r, state)
        out.append(est)
    return np.array(out)


def _direct_double_moving_average(measured, n, lam):
    """Non-recursive: -(sum_j lam^j x[s-j] - sum_j lam^j x[s-n-j]) / sum_j lam^j, j < n; 0 before 2n."""
    w = lam ** np.arange(n)
    out = np.zeros_like(measured)
    for s in range(2 * n - 1, len(measured)):
        recent = np.tensordot(w, measured[s - np.arange(n)], axes=1)
        old = np.tensordot(w, measured[s - n - np.arange(n)], axes=1)
        out[s] = -(recent - old) / w.sum()
    return out


windows = pytest.mark.parametrize("n", [1, 3, 5])
forgettings = pytest.mark.parametrize("lam", [0.9, 0.5, 1.0, 0.0])


@windows
@forgettings
def test_dma_step_response(n, lam):
    """A step c in the measured torque at stride s0 gives -c at stride s0 + N - 1 and 0 from s0 + 2N - 1."""
    rng = np.random.default_rng(n)
    base = rng.normal(0.0, 20.0, SHAPE)
    c = rng.normal(0.0, 5.0, SHAPE)
    s0, strides = 3 * n + 2, 8 * n + 6
    measured = np.array([base + (c if s >= s0 else 0.0) for s in range(strides)])
    est = _run(DoubleMovingAverage(n, lam), measured)
    np.testing.assert_allclose(est[:s0], 0.0, atol=1e-10)
    np.testing.assert_allclose(est[s0 + n - 1], -c, rtol=1e-9, atol=1e-10)
    np.testing.assert_allclose(est[s0 + 2 * n - 1:], 0.0, atol=1e-10)


@windows
@forgettings
def test_dma_constant_input_gives_zero(n, lam):
    """A constant measured profile gives a zero estimate at every stride."""
    x = np.random.default_rng(7).normal(0.0, 50.0, SHAPE)
    est = _run(DoubleMovingAverage(n, lam), np.array([x] * (6 * n + 3)))
    np.testing.assert_allclose(est, 0.0, atol=1e-10)


@windows
@forgettings
def test_dma_equals_direct_window_averages(n, lam):
    """The recursive estimate equals the direct difference of the two exponentially weighted windows."""
    measured = np.random.default_rng(11).normal(0.0, 10.0, (10 * n + 7, *SHAPE))
    est = _run(DoubleMovingAverage(n, lam), measured)
    np.testing.assert_allclose(est, _direct_double_moving_average(measured, n, lam), rtol=1e-9, atol=1e-9)


def test_dma_zero_until_two_windows_seen():
    """The double moving average is zero for the first 2N - 1 strides and non-zero at stride 2N."""
    n = 4
    measured = np.random.default_rng(2).normal(0.0, 10.0, (3 * n, *SHAPE))
    est = _run(DoubleMovingAverage(n, 0.9), measured)
    np.testing.assert_array_equal(est[:2 * n - 1], 0.0)
    assert np.abs(est[2 * n - 1]).max() > 0.0


def test_dma_sign_is_minus_measured_change():
    """A patient pushing toward flexion lowers the measured torque; the estimate is then positive."""
    measured = np.array([np.full(SHAPE, 10.0)] * 10 + [np.full(SHAPE, 7.0)] * 10)
    est = _run(DoubleMovingAverage(3, 0.9), measured)
    assert np.all(est[10:15] > 0.0)
    np.testing.assert_allclose(est[12], 3.0, rtol=1e-12)


@pytest.mark.parametrize("kwargs", [{"window": 0}, {"window": 51}, {"forgetting": -0.1}, {"forgetting": 1.1}])
def test_dma_rejects_bad_settings(kwargs):
    """DoubleMovingAverage rejects a window outside 1..50 and a forgetting factor outside [0, 1]."""
    with pytest.raises(ConfigError):
        DoubleMovingAverage(**kwargs)


# ---- baselines --------------------------------------------------------------------------------------

@pytest.mark.parametrize("baseline, skip", [(30, 5), (10, 0), (4, 3)])
def test_passive_baseline_uncompensated(baseline, skip):
    """Uncompensated: the estimate is -(measured - mean of passive strides skip..baseline-1); 0 before."""
    rng = np.random.default_rng(baseline)
    strides = baseline + 15
    measured = rng.normal(0.0, 10.0, (strides, *SHAPE))
    reference = rng.normal(0.0, 10.0, (strides, *SHAPE))
    est = _run(PassiveBaseline(baseline, skip, compensate_reference=False), measured, reference)
    np.testing.assert_array_equal(est[:baseline], 0.0)
    mean = measured[skip:baseline].mean(axis=0)
    np.testing.assert_allclose(est[baseline:], -(measured[baseline:] - mean), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("baseline, skip", [(30, 5), (10, 0), (4, 3)])
def test_passive_baseline_compensated(baseline, skip):
    """With compensation the baseline also moves by the change of reference torque since the passive phase."""
    rng = np.random.default_rng(100 + baseline)
    strides = baseline + 15
    measured = rng.normal(0.0, 10.0, (strides, *SHAPE))
    reference = rng.normal(0.0, 10.0, (strides, *SHAPE))
    est = _run(PassiveBaseline(baseline, skip, compensate_reference=True), measured, reference)
    np.testing.assert_array_equal(est[:baseline], 0.0)
    base = measured[skip:baseline].mean(axis=0) + reference[baseline:] - reference[skip:baseline].mean(axis=0)
    np.testing.assert_allclose(est[baseline:], -(measured[baseline:] - base), rtol=1e-12, atol=1e-11)


def test_compensated_baseline_sees_no_torque_from_modelled_reference_change():
    """A measured change equal to the reference's model-torque change gives a compensated estimate of 0."""
    rng = np.random.default_rng(3)
    passive = rng.normal(0.0, 10.0, SHAPE)
    reference = np.array([np.full(SHAPE, 2.0)] * 10 + [np.full(SHAPE, 5.0)] * 10)
    measured = passive + reference
    est = _run(PassiveBaseline(8, 2, compensate_reference=True), measured, reference)
    np.testing.assert_allclose(est, 0.0, atol=1e-12)
    plain = _run(PassiveBaseline(8, 2, compensate_reference=False), measured, reference)
    np.testing.assert_allclose(plain[10:], -3.0, rtol=1e-12)


@pytest.mark.parametrize("kwargs", [{"baseline_strides": 0}, {"baseline_strides": 10, "skip_strides": 10},
                                    {"skip_strides": -1}])
def test_passive_baseline_rejects_bad_settings(kwargs):
    """PassiveBaseline rejects a non-positive baseline and a skip outside 0..baseline-1."""
    with pytest.raises(ConfigError):
        PassiveBaseline(**kwargs)


def test_model_baseline():
    """ModelBaseline returns -(measured - reference_torque) at every stride."""
    rng = np.random.default_rng(4)
    measured = rng.normal(0.0, 10.0, (7, *SHAPE))
    reference = rng.normal(0.0, 10.0, (7, *SHAPE))
    est = _run(ModelBaseline(), measured, reference)
    np.testing.assert_array_equal(est, -(measured - reference))


@pytest.mark.parametrize("estimator", [DoubleMovingAverage(3, 0.8), PassiveBaseline(4, 1), ModelBaseline()],
                         ids=["dma", "passive", "model"])
def test_update_does_not_mutate_state(estimator):
    """update returns a new state and leaves the one passed in untouched (a stride can be re-evaluated)."""
    rng = np.random.default_rng(6)
    state = estimator.init_state(SHAPE)
    for _ in range(9):
        _, state = estimator.update(rng.normal(size=SHAPE), rng.normal(size=SHAPE), state)
    frozen = copy.deepcopy(state)
    x, r = rng.normal(size=SHAPE), rng.normal(size=SHAPE)
    first, _ = estimator.update(x, r, state)
    for key, value in frozen.items():
        np.testing.assert_array_equal(state[key], value)
    again, _ = estimator.update(x, r, state)
    np.testing.assert_array_equal(first, again)


@pytest.mark.parametrize("name, kind, compensate", [
    ("double_moving_average", DoubleMovingAverage, None), ("passive_baseline", PassiveBaseline, False),
    ("compensated_baseline", PassiveBaseline, True), ("model_baseline", ModelBaseline, None),
])
def test_make_estimator(name, kind, compensate):
    """make_estimator maps each name in ESTIMATORS to its class and compensation setting."""
    est = make_estimator(name, baseline_strides=12)
    assert name in ESTIMATORS and isinstance(est, kind)
    if compensate is not None:
        assert est.compensate_reference is compensate
        assert est.baseline_strides == 12
    with pytest.raises(ConfigError):
        make_estimator("kalman")
