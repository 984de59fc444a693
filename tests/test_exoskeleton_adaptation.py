"""The exoskeleton's step adaptation (seed 001, section V, eqs. 19-22): the virtual patient's stiffness from its
stated torque, the seed's case with the default law, the sign of eq. (20) that converges, and
`cogait exoskeleton adapt`."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from cogait.devices.exoskeleton.body import biped_chain, table1_biped
from cogait.devices.exoskeleton.pattern import PatternShape
from cogait.devices.exoskeleton.step_adaptation import (
    PATIENT_TORQUE_SHARE,
    AdaptationSettings,
    ReferenceAt,
    VirtualPatient,
    adapt_walk,
    optimal_gait,
    patient_stiffness,
    phase_points,
)
from cogait.devices.exoskeleton.tracking_check import peak_torques

SHAPE = PatternShape()


@pytest.fixture(scope="module")
def biped():
    return table1_biped()


def test_the_patient_pushes_each_joint_with_its_stated_share(biped):
    """Eq. (22)'s K makes the seed's patient (0.54/0.86) push each driven joint, at its largest gap from the
    nominal 0.5/0.9 over the five points compared at the same time since the step began (the walk's alignment),
    with 10 % of that joint's peak torque in the nominal step: re-derived here from the two steps' joint angles at
    1 kHz (to 2 %, the law's reference being sampled at 500 Hz)."""
    from cogait.devices.exoskeleton.joints import gait_joints
    from cogait.devices.exoskeleton.pattern import plan_step

    nominal, _ = optimal_gait(0.5, 0.9, biped, SHAPE)
    wants, _ = optimal_gait(0.54, 0.86, biped, SHAPE)
    k = patient_stiffness(nominal, wants, biped, SHAPE)
    steps = [gait_joints(plan_step(g.Ds, g.Tc, g.x_ed, g.x_sd, biped, SHAPE), biped, 1000.0) for g in (nominal, wants)]
    times = phase_points(5) * nominal.Tc
    angles = [np.stack([np.interp(times, j.t, j.q[:, i]) for i in range(1, 7)], axis=1) for j in steps]
    gap = np.abs(angles[1] - angles[0]).max(axis=0)
    peaks = peak_torques(steps[0], biped_chain(biped, "heel"))
    np.testing.assert_allclose(k * gap, PATIENT_TORQUE_SHARE * peaks, rtol=0.02)
    reference = ReferenceAt(nominal, biped, SHAPE)
    tau = VirtualPatient(wants, k).torque(reference, phase_points(5), biped, SHAPE)
    assert tau.shape == (5, 6)


def test_the_seeds_case_is_reached_within_1_percent_in_four_steps(biped):
    """From 0.5/0.9 toward the seed's patient 0.54/0.86 the default law (eq. 20 as printed, omega = 1, points
    aligned in time, Broyden's step) is within 1 % of both after four steps (the issue's goal is three: missed, T_c
    is +2.4 % off then), the ZMP inside the support polygon at every step (the seed: 0.46 % and 0.33 % after two
    optimisation sequences)."""
    result = adapt_walk((0.5, 0.9), (0.54, 0.86), 4, AdaptationSettings(), biped, SHAPE)
    assert abs(result["final"]["Ds"] / 0.54 - 1.0) < 0.01
    assert abs(result["final"]["Tc"] / 0.86 - 1.0) < 0.01
    assert result["zmp_margin_min_m"] > 0.0
    assert len(result["history"]) == 5


def test_the_sign_of_eq_20_as_printed_is_the_one_that_converges(biped):
    """Read as eq. (19)'s acceleration to add (+M^-1 tau), the law moves D_s away from the patient's; as printed
    (-M^-1 delta tau) it closes most of the gap in a step (omega = 0.5, the law's own step: one of each)."""
    errors = {}
    for reading in ("printed", "eq19"):
        settings = AdaptationSettings(omega=0.5, reading=reading, step="plain")
        result = adapt_walk((0.5, 0.9), (0.54, 0.86), 1, settings, biped, SHAPE)
        errors[reading] = result["final"]["Ds"] / 0.54 - 1.0
    start = 0.5 / 0.54 - 1.0
    assert abs(errors["printed"]) < 0.5 * abs(start)
    assert abs(errors["eq19"]) > abs(start)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "cogait.cli.main", "exoskeleton", "adapt", *args],
                          capture_output=True, text=True, timeout=600)


def test_the_adapt_command_writes_the_contracts_keys(tmp_path):
    """`cogait exoskeleton adapt --nominal ... --patient ... --steps N --json` writes final {Ds, Tc}, history (one
    entry per step and the start), zmp_margin_min_m, wall_s, with cogait's version, commit and config; --figures
    the shin's figure."""
    out = tmp_path / "adapt.json"
    done = _cli("--nominal", "Ds=0.5,Tc=0.9", "--patient", "Ds=0.54,Tc=0.86", "--steps", "1", "--json", str(out),
                "--figures", str(tmp_path / "figs"))
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "figs" / "adapt_shin.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(out.read_text())
    assert set(data["final"]) == {"Ds", "Tc"}
    assert [h["step"] for h in data["history"]] == [0, 1]
    for key in ("zmp_margin_min_m", "wall_s", "cogait_version", "git_commit", "config"):
        assert key in data, key
    assert data["config"]["patient"] == [0.54, 0.86]


@pytest.mark.parametrize("args, field", [(("--patient", "Ds=abc,Tc=0.9"), "--patient"),
                                         (("--nominal", "Ds=0.5"), "--nominal"),
                                         (("--steps", "0"), "--steps"),
                                         (("--set", "settings.reading=minus"), "settings.reading")])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, field):
    """A bad option or field: one line on stderr naming it, exit 2, no JSON written."""
    out = tmp_path / "adapt.json"
    done = _cli(*args, "--json", str(out))
    assert done.returncode == 2
    assert field in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not out.exists()
