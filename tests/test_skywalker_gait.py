"""The Skywalker's closed gait (cogait.devices.skywalker): a limit cycle of the passive leg from the fixed toe-off
point, its stance error against the issue's goal, the swing's clearance, and the paper's numbers beside it."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.devices.skywalker.channels import CHANNELS
from cogait.devices.skywalker.config import SkywalkerConfig
from cogait.devices.skywalker.metrics import contact_error
from cogait.devices.skywalker.simulate import simulate

R = CHANNELS.ix
SEEDS = range(5)


@pytest.fixture(scope="module")
def gaits():
    """Ten strides of the default trial under five draws of the marker's noise."""
    return [simulate(SkywalkerConfig(strides=10, seed=seed)) for seed in SEEDS]


def _landings(run) -> np.ndarray:
    """Where each stride's heel strike put the heel, ahead of the hip [m]."""
    t = run.rows[:, R.time]
    return np.array([run.rows[min(np.searchsorted(t, s), len(t) - 1), R.heel_x] for s in run.stride_starts])


def test_the_gait_is_a_limit_cycle_landing_where_the_last_stride_did(gaits):
    """Every trial walks its ten strides, and from the third stride on the heel lands within 25 mm of where it
    landed the stride before: the fixed toe-off point (eq. 2 with P_t fixed) hands each swing the same start."""
    for run in gaits:
        assert run.completed and len(run.stride_starts) == 10
        assert np.max(np.abs(np.diff(_landings(run)[2:]))) < 0.025, _landings(run)


def test_the_closed_gaits_stance_error_meets_the_goal_and_every_swing_clears(gaits):
    """The stance RMS from the second stride is at most 5 mm in every draw (the issue's goal; an independent study
    reached 10 mm); the sole clears the lowered treadmill in every swing until it is raised again."""
    metrics = [run.to_json() for run in gaits]
    rms = np.array([m["stance_rms_error_m"] for m in metrics])
    assert rms.max() <= 0.005, rms
    assert min(m["min_swing_clearance_m"] for m in metrics) > 0.0


def test_no_target_lies_above_the_treadmills_reach_and_the_toe_holds_the_one_at_its_top(gaits):
    """No stance target is above the raised treadmill's top (the toe-off plan climbs past it, where the cam's dwell
    holds the surface), and where the target sits at the top the toe that rides the surface is within 2 mm RMS of it
    (it was 7-10 mm below a target that went on climbing)."""
    for run in gaits:
        rows = run.rows
        top = -run.config.the_geometry.top_depth_m
        target = rows[:, R.target_z]
        moving = np.isfinite(target)
        assert np.all(target[moving] <= top + 1e-12)
        at_top = moving & (target == top) & (rows[:, R.time] > run.stride_starts[1])
        assert at_top.sum() > 50
        assert np.sqrt(np.mean(contact_error(rows)[at_top] ** 2)) < 0.002


def test_a_landings_error_shrinks_in_the_next_stride():
    """Two trials whose first heel strikes are 0.10 m apart land their second within 0.05 m of each other: the
    stride map from one landing to the next contracts (its slope is about 0.3 in size), so the cycle is stable;
    with the toe-off point fixed the next swing does not inherit where the last heel landed."""
    near = simulate(SkywalkerConfig(strides=2, start_x_m=0.40))
    far = simulate(SkywalkerConfig(strides=2, start_x_m=0.30))
    assert abs(_landings(near)[1] - _landings(far)[1]) < 0.05


def test_the_paper_gains_and_geometry_fail_as_the_issue_reports():
    """With the seed's gains the default geometry still walks but its stance error is several times the tuned
    gains' (no recovery within a stance); with the seed's geometry the first stride never ends in a heel strike."""
    tuned = simulate(SkywalkerConfig(strides=5)).to_json()
    paper_gains = simulate(SkywalkerConfig(strides=5, gains="paper")).to_json()
    assert paper_gains["completed"] and paper_gains["stance_rms_error_m"] > 4 * tuned["stance_rms_error_m"]
    assert not simulate(SkywalkerConfig(strides=2, geometry="paper")).completed
