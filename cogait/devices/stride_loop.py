"""One stride loop for every device and backend: phase binning -> estimator -> adaptation law -> next reference.

A backend runs one stride of a device, from heel strike to heel strike, under a reference parameter set
and hands its samples back (:class:`Stride`): the compiled composition or a fused kernel, MuJoCo as the
plant, a device stepped sample by sample, or, for the seed's open-loop protocol, which has no samples, the
stride's torque profile itself. The loop bins the samples by each limb's phase, estimates the active
torque, lets the law adapt the reference from the next stride on, and keeps what the result needs. It
knows no device: the channels (:class:`StrideChannels`), the backend, the estimator and the law say it all.

Limbs at fixed phase offsets are the Lokomat's model (one reference for both legs). A device whose legs swap
roles every step (the exoskeleton: stance and swing) has its backend bin by role and report each stride's roles
and events (:class:`Stride`), which the loop keeps; its strides are steps.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache
from typing import Protocol

import numba
import numpy as np

from cogait.adaptation.base import AdaptationLaw, StrideData
from cogait.errors import ModelError
from cogait.estimation.base import Estimator
from cogait.layout import Layout


@dataclass(frozen=True)
class StrideChannels:
    """Which per-sample channels (``layout``) hold, per limb and joint, the measured torque (binned for the
    estimator) and the true active torque (simulation truth, for metrics only), and each limb's phase at the
    stride's start as a fraction of a stride (the limbs share one reference, so their bins are averaged).
    ``angle`` and ``reference`` (optional, same shape) give the tracking error the loop watches per stride."""

    layout: Layout
    measured: tuple[tuple[int, ...], ...]
    truth: tuple[tuple[int, ...], ...]
    limb_phase: tuple[Fraction, ...]
    angle: tuple[tuple[int, ...], ...] | None = None
    reference: tuple[tuple[int, ...], ...] | None = None

    def __post_init__(self):
        if not (len(self.measured) == len(self.truth) == len(self.limb_phase)):
            raise ValueError("StrideChannels: one row of measured and truth columns and one phase per limb")
        if (self.angle is None) != (self.reference is None) or (
                self.angle is not None and not (len(self.angle) == len(self.reference) == len(self.measured))):
            raise ValueError("StrideChannels: angle and reference columns together, one row per limb")


@dataclass
class Stride:
    """What a backend hands back for one stride of ``duration_s`` [s]: its ``samples`` (n, channels) for the loop
    to bin, or the stride's ``profile`` (n_bins, joints) and ``active_rms`` (joints,) as the loop would bin them
    (:func:`summarise_samples`), with the ``samples`` to record (a backend that bins as it runs) or without
    (a backend without samples). A backend whose strides end at events, and whose limbs swap roles, reports
    them: ``events`` (a cogait.devices.events.EventLog) and ``roles`` (for each of the profile's joints, the limb
    that played it), kept in the result as they come; its profile's joints are then roles, not limbs. ``angles``
    (n_bins, joints) [rad]: the joint angles measured at the bins' times, for a law that compares its reference
    with the motion walked (handed to it as StrideData.angles)."""

    duration_s: float
    samples: np.ndarray | None = None
    profile: np.ndarray | None = None
    active_rms: np.ndarray | None = None
    events: object = None
    roles: tuple[int, ...] | None = None
    angles: np.ndarray | None = None


class StrideBackend(Protocol):
    """Runs strides of a device under reference parameter sets."""

    def run_stride(self, stride: int, previous: np.ndarray, params: np.ndarray) -> Stride:
        """Run stride ``stride`` from heel strike to the next, the reference moving from ``previous`` to
        ``params`` (the parameter sets of eq. 5 or the device's own)."""
        ...


@dataclass
class StrideLoopResult:
    """Per stride: ``params`` (strides + 1, P) in force (the last row the final set), the law's
    ``diagnostics`` {name: (strides,)} (NaN where it did not adapt), the RMS true active torque and the RMS
    estimate (strides, joints); the decimated ``record`` (rows, 1 + channels: time [s], then the channels),
    the simulated and the adaptation time [s]; per stride and joint the RMS tracking error (angle - reference)
    and the largest measured torque's magnitude, over the limbs and every ``record_every``-th sample (NaN
    without such channels or samples); each stride's ``events`` and ``roles`` as its backend reported them (None
    where it reports none)."""

    params: np.ndarray
    diagnostics: dict
    active_torque_rms: np.ndarray
    estimate_rms: np.ndarray
    record: np.ndarray
    simulated_s: float
    adaptation_s: float
    tracking_rms: np.ndarray
    peak_measured: np.ndarray
    events: list = None
    roles: list = None


@lru_cache(maxsize=64)
def bin_times(n_bins: int, duration_s: float) -> np.ndarray:
    """The phase bins' centre times over a stride of ``duration_s`` [s] (read-only)."""
    times = (np.arange(n_bins) + 0.5) * (duration_s / n_bins)
    times.setflags(write=False)
    return times


def phase_bins(n: int, n_bins: int, limb_phase: tuple[Fraction, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Each sample's phase bin per limb (limbs, n) and each bin's sample count (limbs, n_bins) for a stride of n
    samples (read-only; a trial visits few stride lengths).

    Sample k of limb l falls in bin floor(((k / n + phase_l) mod 1) n_bins), in exact rational arithmetic, so a
    bin holds exactly n / n_bins samples when n_bins divides n."""
    return _phase_bins(n, n_bins, tuple((f.numerator, f.denominator) for f in limb_phase))


@lru_cache(maxsize=64)
def _phase_bins(n: int, n_bins: int, limb_phase: tuple[tuple[int, int], ...]) -> tuple[np.ndarray, np.ndarray]:
    k = np.arange(n, dtype=np.int64)
    bins = np.empty((len(limb_phase), n), dtype=np.int64)
    counts = np.empty((len(limb_phase), n_bins))
    for limb, (num, den) in enumerate(limb_phase):
        bins[limb] = ((den * k + num * n) * n_bins // (den * n)) % n_bins
        counts[limb] = np.bincount(bins[limb], minlength=n_bins)
    for a in (bins, counts):
        a.setflags(write=False)
    return bins, counts


@numba.njit(cache=True, nogil=True, inline="always")
def _bin_block(samples, n, measured, truth, bins, la, lb, ja, jb, sums, squares):
    """The bin sums and sums of squares of limbs (la, lb) x joints (ja, jb) in one pass over the samples' rows: a
    stride's samples outgrow the L2 cache beside the kernel's own data, so a pass per channel would fetch each row
    again, and four independent sums keep the adder busy. A bin's samples are consecutive, so each channel's run is
    summed in a register and filed when its limb's bin changes. A block at the edge repeats its last limb or joint
    (lb == la, jb == ja), whose copies are not filed."""
    two_limbs, two_joints = lb != la, jb != ja
    maa, mab, mba, mbb = measured[la, ja], measured[la, jb], measured[lb, ja], measured[lb, jb]
    taa, tab, tba, tbb = truth[la, ja], truth[la, jb], truth[lb, ja], truth[lb, jb]
    ba, bb = bins[la, 0], bins[lb, 0]
    raa = rab = rba = rbb = qaa = qab = qba = qbb = 0.0
    for k in range(n):
        if bins[la, k] != ba:
            sums[la, ba, ja] += raa
            if two_joints:
                sums[la, ba, jb] += rab
            raa = rab = 0.0
            ba = bins[la, k]
        if bins[lb, k] != bb:
            if two_limbs:
                sums[lb, bb, ja] += rba
                if two_joints:
                    sums[lb, bb, jb] += rbb
            rba = rbb = 0.0
            bb = bins[lb, k]
        raa += samples[k, maa]
        rab += samples[k, mab]
        rba += samples[k, mba]
        rbb += samples[k, mbb]
        x = samples[k, taa]
        qaa += x * x
        x = samples[k, tab]
        qab += x * x
        x = samples[k, tba]
        qba += x * x
        x = samples[k, tbb]
        qbb += x * x
    sums[la, ba, ja] += raa
    squares[la, ja] = qaa
    if two_joints:
        sums[la, ba, jb] += rab
        squares[la, jb] = qab
    if two_limbs:
        sums[lb, bb, ja] += rba
        squares[lb, ja] = qba
        if two_joints:
            sums[lb, bb, jb] += rbb
            squares[lb, jb] = qbb


@numba.njit(cache=True, nogil=True, inline="always")
def bin_means(sums, counts, profile):
    """Each limb's mean per phase bin (``sums`` (limbs, n_bins, joints) over ``counts`` (limbs, n_bins)), averaged
    over the limbs, into ``profile`` (n_bins, joints)."""
    limbs, n_bins, joints = sums.shape
    for b in range(n_bins):
        for j in range(joints):
            total = 0.0
            for limb in range(limbs):
                total += sums[limb, b, j] / counts[limb, b]
            profile[b, j] = total / limbs


@numba.njit(cache=True, nogil=True)
def summarise_samples(samples, n, measured, truth, bins, counts, profile, active_rms, k0, dt, record_every, record,
                      row0, angle, reference, tracking_rms, peak):
    """One pass over a stride's n samples: the mean measured torque per phase bin of each limb (``bins`` and
    ``counts`` of :func:`phase_bins`), averaged over the limbs, into ``profile`` (n_bins, joints); the RMS true
    active torque per joint over limbs and samples into ``active_rms``; then :func:`record_samples`. Returns
    its rows, or -1 when a measured torque is not finite (the simulated leg diverged)."""
    limbs, joints = measured.shape
    n_bins = profile.shape[0]
    sums = np.zeros((limbs, n_bins, joints))
    squares = np.zeros((limbs, joints))
    for la in range(0, limbs, 2):
        for ja in range(0, joints, 2):
            _bin_block(samples, n, measured, truth, bins, la, min(la + 1, limbs - 1), ja, min(ja + 1, joints - 1),
                       sums, squares)
    bin_means(sums, counts, profile)
    for j in range(joints):
        total = 0.0
        for limb in range(limbs):
            total += squares[limb, j]
        active_rms[j] = math.sqrt(total / (limbs * n))
    return record_samples(samples, n, measured, profile, k0, dt, record_every, record, row0, angle, reference,
                          tracking_rms, peak)


@numba.njit(cache=True, nogil=True)
def record_samples(samples, n, measured, profile, k0, dt, record_every, record, row0, angle, reference, tracking_rms,
                   peak):
    """Every sample of a stride's n whose global index k0 + k is a multiple of ``record_every`` into ``record``
    from row ``row0`` (time, then the channels) while rows remain; over those samples and the limbs (the
    record's look, whether or not it has room) each joint's RMS of ``angle`` - ``reference`` into
    ``tracking_rms`` and largest |measured| into ``peak``, unless ``angle`` has no rows. Returns the rows
    written, or -1 when the stride's binned ``profile`` is not finite (a NaN or an infinity in a bin's samples
    stays in its mean: the simulated leg diverged)."""
    limbs, joints = measured.shape
    finite = True
    for b in range(profile.shape[0]):
        for j in range(joints):
            finite = finite and math.isfinite(profile[b, j])
    rows = 0
    first = (record_every - k0 % record_every) % record_every
    for k in range(first, n, record_every):
        if row0 + rows >= record.shape[0]:
            break
        record[row0 + rows, 0] = (k0 + k) * dt
        for c in range(samples.shape[1]):
            record[row0 + rows, 1 + c] = samples[k, c]
        rows += 1
    if angle.shape[0] > 0 and first < n:
        for j in range(joints):
            error_sq = 0.0
            largest = 0.0
            for limb in range(limbs):
                a, r, m = angle[limb, j], reference[limb, j], measured[limb, j]
                for k in range(first, n, record_every):
                    e = samples[k, a] - samples[k, r]
                    error_sq += e * e
                    largest = max(largest, abs(samples[k, m]))
            tracking_rms[j] = math.sqrt(error_sq / (limbs * ((n - 1 - first) // record_every + 1)))
            peak[j] = largest
    return rows if finite else -1


@numba.njit(cache=True, nogil=True)
def _column_rms(x, out):
    """The RMS of each column of x (m, k) into out (k,)."""
    for j in range(x.shape[1]):
        total = 0.0
        for i in range(x.shape[0]):
            total += x[i, j] * x[i, j]
        out[j] = math.sqrt(total / x.shape[0])


def run_stride_loop(backend: StrideBackend, channels: StrideChannels, estimator: Estimator,
                    law: AdaptationLaw | None, params0: np.ndarray, *, strides: int, adapt_from: int, n_bins: int,
                    dt: float, record_every: int, max_record_rows: int, expected_torque=None,
                    divergence_advice: str = "", adapt_after_last: bool = False) -> StrideLoopResult:
    """Run ``strides`` strides: after each, bin, estimate and (from stride ``adapt_from`` on, but not after the
    last unless ``adapt_after_last``: the gait the next stride would walk) adapt; the law's parameters apply from
    the next stride.

    ``expected_torque(params, times)`` (n_bins, joints) [N m] is what the device's model expects the drives
    to carry along the reference at the bin times ``times`` [s], for estimators that follow the reference;
    it is computed again only when the parameters or the bins moved. A stride whose measured torque is not
    finite raises ModelError with ``divergence_advice``.
    """
    joints = len(channels.measured[0])
    measured_cols = np.array(channels.measured, dtype=np.int64)
    limb_phase = tuple((f.numerator, f.denominator) for f in channels.limb_phase)
    truth_cols = np.array(channels.truth, dtype=np.int64)
    params = np.array(params0, dtype=np.float64)
    params_hist = np.empty((strides + 1, params.size))
    diagnostics: dict[str, np.ndarray] = {}
    act_rms = np.empty((strides, joints))
    est_rms = np.empty((strides, joints))
    tracking = np.full((strides, joints), np.nan)
    peak = np.full((strides, joints), np.nan)
    no_columns = np.empty((0, joints), dtype=np.int64)  # nothing to watch
    angle_cols = no_columns if channels.angle is None else np.array(channels.angle, dtype=np.int64)
    reference_cols = no_columns if channels.reference is None else np.array(channels.reference, dtype=np.int64)
    record = np.empty((max_record_rows, 1 + channels.layout.size))
    profile = np.empty((n_bins, joints))
    est_state = estimator.init_state((n_bins, joints))
    reference_torque = torque_params = torque_times = None
    rows_total = 0
    k0 = 0
    simulated = 0.0
    adapt_time = 0.0
    events, roles = [], []
    prev = params
    for stride in range(strides):
        params_hist[stride] = params
        out = backend.run_stride(stride, prev, params)
        if out.samples is not None:
            n = out.samples.shape[0]
            if out.profile is None:
                bins, counts = _phase_bins(n, n_bins, limb_phase)
                rows = summarise_samples(out.samples, n, measured_cols, truth_cols, bins, counts, profile,
                                         act_rms[stride], k0, dt, record_every, record, rows_total, angle_cols,
                                         reference_cols, tracking[stride], peak[stride])
                measured = profile
            else:
                rows = record_samples(out.samples, n, measured_cols, out.profile, k0, dt, record_every, record,
                                      rows_total, angle_cols, reference_cols, tracking[stride], peak[stride])
                measured = out.profile
                act_rms[stride] = out.active_rms
            if rows < 0:
                raise ModelError(f"stride {stride}: the simulated leg diverged (its measured torques are no longer "
                                 f"finite); {divergence_advice}")
            rows_total += rows
            k0 += n
        else:
            measured = out.profile
            act_rms[stride] = out.active_rms
        simulated += out.duration_s
        events.append(out.events)
        roles.append(out.roles)
        t_adapt = time.perf_counter()
        times = bin_times(n_bins, out.duration_s)
        if estimator.uses_reference_torque and (params is not torque_params or times is not torque_times):
            reference_torque = expected_torque(params, times)
            torque_params, torque_times = params, times
        tau_hat, est_state = estimator.update(measured, reference_torque, est_state)
        _column_rms(tau_hat, est_rms[stride])
        prev = params
        if law is not None and stride >= adapt_from and (stride + 1 < strides or adapt_after_last):
            params, diag = law.adapt(StrideData(times, tau_hat, params, out.duration_s, out.angles))
            for key, value in diag.items():
                if key not in diagnostics:
                    diagnostics[key] = np.full(strides, np.nan)
                diagnostics[key][stride] = value
        adapt_time += time.perf_counter() - t_adapt
    params_hist[strides] = params
    # the record is the filled part of its buffer, not a copy: a copy of megabytes costs a fresh allocation's page
    # faults and a memory pass, about a tenth of a 100-stride trial
    return StrideLoopResult(params=params_hist, diagnostics=diagnostics, active_torque_rms=act_rms,
                            estimate_rms=est_rms, record=record[:rows_total], simulated_s=simulated,
                            adaptation_s=adapt_time, tracking_rms=tracking, peak_measured=peak, events=events,
                            roles=roles)
