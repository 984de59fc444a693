"""The Skywalker's closed loop against MuJoCo as the plant under cogait's controller (benchmarks/skywalker_mujoco.py,
issue 19): MuJoCo's kinematics and rigid-body dynamics of the same leg, cogait's contact law, cam and controller."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.devices.skywalker.channels import CHANNELS
from cogait.devices.skywalker.simulate import Disturbance, simulate

_R = CHANNELS.ix


@pytest.fixture(scope="module")
def sky(benchmark_module):
    """The benchmark's module."""
    return benchmark_module("skywalker_mujoco")


def test_heel_path_matches_mujoco_over_the_first_stance(sky):
    """Over the first stance (0.8 s) MuJoCo as plant keeps the heel within 1e-9 m of the compiled loop (goal: 1 mm)."""
    config = sky.default_config()
    reference = simulate(config).rows[:sky.STANCE_PERIODS]
    rows = sky.MujocoSkywalker(config).run(sky.STANCE_PERIODS)
    np.testing.assert_allclose(rows[:, _R.time], reference[:, _R.time], rtol=0.0, atol=1e-12)
    gap = sky.heel_difference(reference, rows)
    assert gap <= sky.GOAL_HEEL_M
    assert gap < 1e-9, gap  # the same semi-implicit Euler: agreement to rounding, not just to the goal
    np.testing.assert_array_equal(rows[:, _R.phase], reference[:, _R.phase])
    np.testing.assert_allclose(rows[:, _R.heel_normal], reference[:, _R.heel_normal], rtol=0.0, atol=1e-6)
    np.testing.assert_allclose(rows[:, _R.cam], reference[:, _R.cam], rtol=0.0, atol=1e-12)


def test_disturbed_trial_matches_mujoco_over_the_whole_stride_limit(sky):
    """With hip and knee pulses, over the stride's whole 4 s limit (stance and swing), the heel agrees within 1e-9 m."""
    config = sky.default_config()
    pulses = (Disturbance(stride=1, t_s=0.3, hip_nm=8.0, knee_nm=-5.0, duration_s=0.1),
              Disturbance(stride=1, t_s=1.2, hip_nm=-6.0, knee_nm=4.0, duration_s=0.2))
    reference = simulate(config, pulses).rows
    table = np.array([[d.t_s, d.t_s + d.duration_s, d.hip_nm, d.knee_nm] for d in pulses])
    rows = sky.MujocoSkywalker(config).run(len(reference), pulses=table)
    assert np.abs(rows[:, _R.hip_disturbance]).max() == 8.0
    np.testing.assert_array_equal(rows[:, _R.knee_disturbance], reference[:, _R.knee_disturbance])
    assert sky.heel_difference(reference, rows) < 1e-9


def test_plant_step_is_within_1mm_of_a_finer_mujoco_step(sky):
    """The plant's 0.25 ms step puts the heel within 1 mm of MuJoCo's at a 16x finer step over the first stance."""
    config = sky.default_config()
    reference = simulate(config).rows[:sky.STANCE_PERIODS]
    finer = sky.MujocoSkywalker(config, substeps=64).run(sky.STANCE_PERIODS)
    assert sky.heel_difference(reference, finer) < sky.GOAL_HEEL_M
