"""The exoskeleton's walk with MuJoCo as the plant under cogait's controller (benchmarks/exoskeleton_mujoco.py, issue
20): MuJoCo's rigid-body dynamics and kinematics of the same seven-link chain, the plant's contacts."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.devices.exoskeleton.body import table1_biped
from cogait.devices.exoskeleton.channels import STEP_RECORD
from cogait.devices.exoskeleton.walk import WalkRequest, walk

_R = STEP_RECORD.ix


@pytest.fixture(scope="module")
def exo(benchmark_module):
    """The benchmark's module."""
    return benchmark_module("exoskeleton_mujoco")


def _knee_kicked(kernel):
    """``kernel`` with each step's swing knee started 0.1 rad more bent and 3 rad/s faster than the walk left it:
    the rear foot lifts and comes down again (a touch-down and its impact)."""
    def kicked(q0, qd0, *rest):
        q0, qd0 = q0.copy(), qd0.copy()
        q0[5] += 0.1
        qd0[5] += 3.0
        return kernel(q0, qd0, *rest)
    return kicked


@pytest.mark.parametrize("case, request_, wraps, must_see", [
    ("the seed's walk", WalkRequest(steps=2, patient=(0.54, 0.86)), None, "toe_off"),
    ("a plant 20 % heavier: heel strikes", WalkRequest(steps=2, patient=(0.54, 0.86), mass_scale=1.2), None,
     "heel_strike"),
    ("a kicked swing knee: the rear toe touches down", WalkRequest(steps=1, patient=(0.54, 0.86)), _knee_kicked,
     "rear_toe_down"),
])
def test_the_walk_on_mujoco_is_the_compiled_walk(exo, case, request_, wraps, must_see):
    """MuJoCo's walk has the compiled walk's joint angles (1e-8 rad) and rates (1e-6 rad/s: the second step's
    differences grow to 5e-8) at every period, the same events (among
    them the case's own: a crossing refined, a contact made, an impact) within 1e-9 s, and the same adapted gait
    (1e-7)."""
    from cogait.devices.exoskeleton.walk_kernel import walk_step

    wrap = wraps or (lambda kernel: kernel)
    biped = table1_biped()
    ours, theirs = walk(request_, biped, wrap(walk_step)), walk(request_, biped, wrap(exo.MujocoStep()))
    seen = set()
    for a, b in zip(ours["steps"], theirs["steps"], strict=True):
        assert len(a.record) == len(b.record)
        np.testing.assert_allclose(b.record[:, _R.q0:_R.q0 + 7], a.record[:, _R.q0:_R.q0 + 7], atol=1e-8)
        np.testing.assert_allclose(b.record[:, _R.qd0:_R.qd0 + 7], a.record[:, _R.qd0:_R.qd0 + 7], atol=1e-6)
        np.testing.assert_array_equal(b.events.rows[:, 0], a.events.rows[:, 0])  # the same events, in order
        np.testing.assert_allclose(b.events.rows[:, 1], a.events.rows[:, 1], atol=1e-9)
        seen |= {a.events.events.names[int(i)] for i in a.events.rows[:, 0]}
    assert must_see in seen, case
    # the adapted gait to 1e-7: the Newton step's learnt stiffness is a ratio of the two steps' torque differences,
    # which magnifies the plants' 1e-9 differences (to 3e-8 m in the heavier plant's case)
    assert theirs["final"].Ds == pytest.approx(ours["final"].Ds, abs=1e-7)
    assert theirs["final"].Tc == pytest.approx(ours["final"].Tc, abs=1e-7)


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
