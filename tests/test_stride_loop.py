"""The device-independent stride loop (cogait.devices.stride_loop): phase bins, the record, estimation, adaptation."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest

from cogait.devices.stride_loop import Stride, StrideChannels, phase_bins, run_stride_loop, summarise_samples
from cogait.errors import ModelError
from cogait.estimation.base import GivenTorque
from cogait.layout import Layout

# two limbs, one joint each: measured and true torque per limb
LAYOUT = Layout("test_samples", [("a_measured", "N m"), ("b_measured", "N m"), ("a_true", "N m"),
                                 ("b_true", "N m")])
CHANNELS = StrideChannels(LAYOUT, ((0,), (1,)), ((2,), (3,)), (Fraction(0), Fraction(1, 2)))


def _summary(samples, n_bins=10, k0=0, record_every=7, rows=1000, angle=None, reference=None):
    profile = np.empty((n_bins, 1))
    rms = np.empty(1)
    record = np.empty((rows, 1 + LAYOUT.size))
    tracking, peak = np.full(1, np.nan), np.full(1, np.nan)
    unwatched = np.empty((0, 1), dtype=np.int64)
    bins, counts = phase_bins(samples.shape[0], n_bins, CHANNELS.limb_phase)
    written = summarise_samples(samples, samples.shape[0], np.array(CHANNELS.measured), np.array(CHANNELS.truth),
                                bins, counts, profile, rms, k0, 0.001, record_every, record, 0,
                                unwatched if angle is None else np.array(angle),
                                unwatched if reference is None else np.array(reference), tracking, peak)
    return profile, rms, record[:max(written, 0)], written, tracking, peak


@pytest.mark.parametrize("n", [200, 199, 213])
def test_bins_average_each_limb_in_its_own_phase(n):
    """Each limb's measured torque binned in its own phase (the second limb half a stride on; phases in exact rational
    arithmetic), then the limbs averaged: the bin index b and 10 + b give 5 + b in bin b, however n falls on the
    bins."""
    samples = np.zeros((n, LAYOUT.size))
    samples[:, 0] = [math.floor(Fraction(k, n) * 10) for k in range(n)]
    samples[:, 1] = [10 + math.floor(((Fraction(k, n) + Fraction(1, 2)) % 1) * 10) for k in range(n)]
    profile, *_ = _summary(samples)
    np.testing.assert_allclose(profile[:, 0], 5 + np.arange(10), atol=1e-12)


@pytest.mark.parametrize("n", [2000, 1950])
def test_bins_are_even_when_they_divide_the_stride(n):
    """With n a multiple of n_bins every bin of every limb holds exactly n / n_bins samples."""
    _, counts = phase_bins(n, 50, CHANNELS.limb_phase)
    np.testing.assert_array_equal(counts, n // 50)


def test_active_rms_and_record_rows():
    """The true torque's RMS is over both limbs and all samples; record rows are the samples at global indices that
    are multiples of record_every, stamped k dt."""
    rng = np.random.default_rng(1)
    samples = rng.standard_normal((120, LAYOUT.size))
    _, rms, record, written, *_ = _summary(samples, k0=5, record_every=7)
    assert rms[0] == pytest.approx(np.sqrt(np.mean(samples[:, 2:4] ** 2)), rel=1e-12)
    picked = [k for k in range(120) if (5 + k) % 7 == 0]
    assert written == len(picked)
    np.testing.assert_array_equal(record[:, 1:], samples[picked])
    np.testing.assert_allclose(record[:, 0], (5 + np.array(picked)) * 0.001)


@pytest.mark.parametrize("rows", [1000, 3])
def test_tracking_and_peak_look_at_the_recorded_samples(rows):
    """Tracking RMS (angle - reference) and the largest |measured| are over both limbs at the samples the record keeps
    (global index a multiple of record_every), whether or not the record has room for them."""
    rng = np.random.default_rng(2)
    samples = rng.standard_normal((120, LAYOUT.size))
    # channel 2 as angle and 3 as reference for limb a, the reverse for limb b
    *_, tracking, peak = _summary(samples, k0=5, record_every=7, rows=rows, angle=((2,), (3,)),
                                  reference=((3,), (2,)))
    picked = [k for k in range(120) if (5 + k) % 7 == 0]
    error = samples[picked, 2] - samples[picked, 3]
    assert tracking[0] == pytest.approx(np.sqrt(np.mean(error ** 2)), rel=1e-12)
    assert peak[0] == np.max(np.abs(samples[picked, 0:2]))


def test_a_non_finite_measurement_is_reported():
    """A NaN measured torque makes the summary return -1 (the stride loop's divergence error)."""
    samples = np.zeros((50, LAYOUT.size))
    samples[17, 1] = np.nan
    assert _summary(samples)[3] == -1


class _ProfileBackend:
    """A backend without samples: the torque profile (bins, 1) the test asks for."""

    def __init__(self, profile):
        self.profile = profile
        self.seen = []

    def run_stride(self, stride, previous, params):
        self.seen.append((stride, previous.copy(), params.copy()))
        return Stride(2.0, profile=self.profile, active_rms=np.sqrt(np.mean(self.profile**2, axis=0)))


class _HalfwayLaw:
    """Moves the parameter half-way to the stride's mean estimated torque."""

    def adapt(self, data):
        new = data.params + 0.5 * (np.mean(data.tau_hat) - data.params)
        return new, {"gap": float(np.mean(data.tau_hat) - data.params[0])}


def test_the_laws_parameters_apply_from_the_next_stride():
    """Adaptation starts at adapt_from, skips the last stride, and each new set is the next stride's reference."""
    backend = _ProfileBackend(np.full((4, 1), 8.0))
    loop = run_stride_loop(backend, CHANNELS, GivenTorque(), _HalfwayLaw(), np.array([0.0]), strides=5, adapt_from=2,
                           n_bins=4, dt=0.001, record_every=10, max_record_rows=0)
    np.testing.assert_allclose(loop.params[:, 0], [0.0, 0.0, 0.0, 4.0, 6.0, 6.0])
    assert [s[2][0] for s in backend.seen] == [0.0, 0.0, 0.0, 4.0, 6.0]
    assert [s[1][0] for s in backend.seen] == [0.0, 0.0, 0.0, 0.0, 4.0]  # the set each stride blends from
    np.testing.assert_allclose(loop.diagnostics["gap"], [np.nan, np.nan, 8.0, 4.0, np.nan])
    np.testing.assert_allclose(loop.estimate_rms[:, 0], 8.0)
    assert loop.simulated_s == pytest.approx(10.0)


def test_diverging_samples_raise_model_error():
    """A backend whose samples stop being finite ends the trial with a ModelError naming the stride and the advice."""

    class Diverging:
        def run_stride(self, stride, previous, params):
            samples = np.zeros((40, LAYOUT.size))
            if stride == 2:
                samples[30, 0] = np.inf
            return Stride(0.04, samples=samples)

    with pytest.raises(ModelError, match="stride 2.*lower the gains"):
        run_stride_loop(Diverging(), CHANNELS, GivenTorque(), None, np.zeros(1), strides=4, adapt_from=1, n_bins=4,
                        dt=0.001, record_every=10, max_record_rows=100, divergence_advice="lower the gains")


def test_a_stepping_backends_roles_and_events_are_kept_and_the_law_may_adapt_after_the_last():
    """A backend whose strides are steps reports each one's roles and events; the loop keeps them in order (None
    where a backend reports none), and with adapt_after_last the law also adapts after the last stride: the final
    set is the one the next stride would walk."""

    class Stepping(_ProfileBackend):
        def run_stride(self, stride, previous, params):
            out = super().run_stride(stride, previous, params)
            out.roles = (stride % 2, 1 - stride % 2)
            out.events = f"events of step {stride}"
            return out

    backend = Stepping(np.full((4, 1), 8.0))
    loop = run_stride_loop(backend, CHANNELS, GivenTorque(), _HalfwayLaw(), np.array([0.0]), strides=3, adapt_from=0,
                           n_bins=4, dt=0.001, record_every=10, max_record_rows=0, adapt_after_last=True)
    assert loop.roles == [(0, 1), (1, 0), (0, 1)]
    assert loop.events == ["events of step 0", "events of step 1", "events of step 2"]
    np.testing.assert_allclose(loop.params[:, 0], [0.0, 4.0, 6.0, 7.0])  # adapted after the third stride too
    plain = run_stride_loop(_ProfileBackend(np.full((4, 1), 8.0)), CHANNELS, GivenTorque(), _HalfwayLaw(),
                            np.array([0.0]), strides=3, adapt_from=0, n_bins=4, dt=0.001, record_every=10,
                            max_record_rows=0)
    assert plain.roles == [None] * 3 and plain.params[-1, 0] == plain.params[-2, 0] == 6.0  # not after the last
