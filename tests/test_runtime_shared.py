"""The loop's shared memory (cogait.runtime.shared): what the server reads is what the loop wrote, a lapped row is
counted lost and never read half-written, and a second process's view by name sees the same block."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.layout import Layout
from cogait.runtime.shared import STRIDE_SLOTS, SharedState

SIGNALS = Layout("test_signals", [("cycle", "1"), ("angle", "rad")])
PROFILE = (5, 3)


@pytest.fixture
def shared():
    block = SharedState(SIGNALS, params=4, profile_shape=PROFILE, capacity=16)
    yield block
    block.close(unlink=True)


def _post(block: SharedState, stride: int) -> tuple[np.ndarray, np.ndarray]:
    profile = stride + np.arange(PROFILE[0] * PROFILE[1], dtype=float).reshape(PROFILE) / 100
    params = stride + np.array([0.1, 0.2, 0.3, 0.4])
    block.post_stride(stride, 1.0 + stride / 10, profile, params)
    return profile, params


def test_a_posted_stride_reads_back_exactly_through_a_second_view(shared):
    """Stride number, duration, profile (shape and values) and parameters come back bit for bit, by name."""
    profile, params = _post(shared, 7)
    other = SharedState(SIGNALS, params=4, profile_shape=PROFILE, capacity=16, name=shared.name)
    try:
        strides, next_start, lost = other.strides_since(0)
        assert (next_start, lost, len(strides)) == (1, 0, 1)
        (summary,) = strides
        assert summary.stride == 7 and summary.duration_s == 1.7
        assert summary.profile.shape == PROFILE and np.array_equal(summary.profile, profile)
        assert np.array_equal(summary.params, params)
        assert other.strides_since(next_start)[0] == []  # nothing new
    finally:
        other.close()


def test_strides_the_reader_fell_behind_on_are_counted_lost_not_misread(shared):
    """Posting STRIDE_SLOTS + 3 strides unread: the oldest are lost (counted), the newest read intact, in order."""
    posted = STRIDE_SLOTS + 3
    for stride in range(posted):
        _post(shared, stride)
    strides, next_start, lost = shared.strides_since(0)
    # the slot after the newest may be being written: a reader trusts capacity - 1 of them
    assert lost == posted - (STRIDE_SLOTS - 1) and next_start == posted
    assert [s.stride for s in strides] == list(range(lost, posted))
    for summary in strides:
        assert np.array_equal(summary.params, summary.stride + np.array([0.1, 0.2, 0.3, 0.4]))


def test_signal_rows_lapped_by_the_writer_are_counted_lost(shared):
    """40 rows into a 16-row ring: the reader gets the newest 15 in order and counts 25 lost."""
    for cycle in range(40):
        row = shared.row()
        row[:] = (cycle, cycle / 1000)
        shared.commit()
    rows, next_start, lost = shared.rows_since(0)
    assert (next_start, lost) == (40, 25)
    assert np.array_equal(rows[:, 0], np.arange(25, 40))


def test_the_status_block_reads_back_what_was_written(shared):
    """write_status, then read_status: the values and the parameters, the sequence even (consistent)."""
    shared.write_status({"state": 2.0, "cycle_count": 1234.0, "alive": 1.0}, np.array([1.0, 2.0, 3.0, 4.0]))
    status, params = shared.read_status()
    assert status["state"] == 2.0 and status["cycle_count"] == 1234.0 and status["alive"] == 1.0
    assert status["sequence"] % 2 == 0 and np.array_equal(params, [1.0, 2.0, 3.0, 4.0])


def test_the_stride_ring_holds_a_profile_of_bins_by_joints_not_by_limbs():
    """A device of 2 limbs x 3 joints: the shared block's profile is (phase bins, 3), the limbs averaged."""
    from types import SimpleNamespace

    from cogait.runtime.process import LoopOptions, shared_state

    device = SimpleNamespace(samples=Layout("test_samples", [("angle", "rad")]), param_names=("a", "b"), n_bins=4,
                             channels=SimpleNamespace(measured=((0, 1, 2), (3, 4, 5))))
    block = shared_state(device, LoopOptions(capacity=8))
    try:
        assert block.profile_shape == (4, 3)
    finally:
        block.close(unlink=True)
