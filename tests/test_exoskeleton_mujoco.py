"""The exoskeleton's walk with MuJoCo as the plant under cogait's controller (benchmarks/exoskeleton_mujoco.py, issue
20): MuJoCo's rigid-body dynamics and kinematics of the same seven-link chain, the plant's contacts."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from cogait.devices.exoskeleton.body import table1_biped
from cogait.devices.exoskeleton.channels import STEP_RECORD
from cogait.devices.exoskeleton.walk import WalkRequest, walk

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
_R = STEP_RECORD.ix


@pytest.fixture(scope="module")
def exo():
    """The benchmark's module (MuJoCo is a test dependency: skipped only where it is missing)."""
    pytest.importorskip("mujoco")
    if str(BENCHMARKS) not in sys.path:
        sys.path.insert(0, str(BENCHMARKS))
    import exoskeleton_mujoco

    return exoskeleton_mujoco


def test_the_walk_on_mujoco_is_the_compiled_walk(exo):
    """Two steps under the seed's patient and disturbance: MuJoCo's walk has the compiled walk's joint angles to
    1e-8 rad at every period, the same events within 1e-9 s, and the same adapted gait to 1e-8."""
    biped, request = table1_biped(), WalkRequest(steps=2, patient=(0.54, 0.86))
    ours, theirs = walk(request, biped), walk(request, biped, exo.MujocoStep())
    for a, b in zip(ours["steps"], theirs["steps"], strict=True):
        assert len(a.record) == len(b.record)
        np.testing.assert_allclose(b.record[:, _R.q0:_R.q0 + 7], a.record[:, _R.q0:_R.q0 + 7], atol=1e-8)
        np.testing.assert_array_equal(b.events.rows[:, 0], a.events.rows[:, 0])  # the same events, in order
        np.testing.assert_allclose(b.events.rows[:, 1], a.events.rows[:, 1], atol=1e-9)
    assert theirs["final"].Ds == pytest.approx(ours["final"].Ds, abs=1e-8)
    assert theirs["final"].Tc == pytest.approx(ours["final"].Tc, abs=1e-8)


def test_a_heavier_link_in_mujoco_shows_in_the_walk(exo):
    """The comparison can fail: a MuJoCo chain whose stance thigh is 0.1 % heavier walks more than 1e-7 rad away."""

    class Heavier(exo.MujocoStep):
        def _build(self, links, plant):
            super()._build(links, plant)
            self.model.body_mass[3] *= 1.001

    biped, request = table1_biped(), WalkRequest(steps=1, patient=(0.54, 0.86))
    a = walk(request, biped)["steps"][0].record
    b = walk(request, biped, Heavier())["steps"][0].record
    assert np.abs(b[:, _R.q0:_R.q0 + 7] - a[:, _R.q0:_R.q0 + 7]).max() > 1e-7
