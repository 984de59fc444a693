"""The exoskeleton's step adaptation (seed 001, section V, eqs. 19-22): the virtual patient's stiffness from its
stated torque, the seed's case with the default law, the sign of eq. (20) that converges, and
`cogait exoskeleton adapt`."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from cogait.adaptation.base import StrideData
from cogait.devices.exoskeleton.adaptation_law import StepAdaptation, StepLaw, adapt_walk
from cogait.devices.exoskeleton.body import table1_biped
from cogait.devices.exoskeleton.joints import PHYSICAL_FROM_DRIVEN
from cogait.devices.exoskeleton.newton_step import STEP_CAP, NewtonStep
from cogait.devices.exoskeleton.pattern import PatternShape
from cogait.devices.exoskeleton.step_adaptation import (
    PATIENT_TORQUE_SHARE,
    AdaptationSettings,
    Gait,
    ReferenceAt,
    VirtualPatient,
    adapt_step,
    optimal_gait,
    patient_stiffness,
    phase_points,
    physical_peak_torques,
)

SHAPE = PatternShape()


@pytest.fixture(scope="module")
def biped():
    return table1_biped()


def _geometric_angles(gait, t, biped):
    """The orthosis's joint angles (k, 6) from the pattern's positions alone: each thigh and shank's line from the
    vertical, the soles' angles (the trunk upright), stance leg first."""
    from cogait.devices.exoskeleton.pattern import plan_step, step_pose

    pose = step_pose(plan_step(gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, biped, SHAPE), biped, t)
    out = []
    for leg in (1, 0):  # step_pose's stance leg is 1
        thigh, shank = (pose.knees[:, leg] - pose.hip), (pose.ankles[:, leg] - pose.knees[:, leg])
        thigh_angle, shank_angle = np.arctan2(thigh[:, 0], -thigh[:, 1]), np.arctan2(shank[:, 0], -shank[:, 1])
        out += [thigh_angle, shank_angle - thigh_angle, pose.soles[:, leg] - shank_angle]
    return np.stack(out, axis=1)


def test_the_orthosis_joints_are_the_patterns_own_angles(biped):
    """joints.physical_angles of the chain's reference equal each leg's hip, knee and ankle angles computed from the
    pattern's positions (1e-9 rad) over the nominal step."""
    from cogait.devices.exoskeleton.joints import gait_joints, physical_angles
    from cogait.devices.exoskeleton.pattern import plan_step

    nominal, _ = optimal_gait(0.5, 0.9, biped, SHAPE)
    ref = gait_joints(plan_step(nominal.Ds, nominal.Tc, nominal.x_ed, nominal.x_sd, biped, SHAPE), biped, 200.0)
    np.testing.assert_allclose(physical_angles(ref.q), _geometric_angles(nominal, ref.t, biped), atol=1e-9)


def test_a_faster_patient_walks_on_into_its_next_step(biped):
    """Past the end of its own step the patient's joint angles continue, the legs' roles swapped: each leg's hip,
    knee and ankle are continuous across the step's end (within 0.02 rad over 2 ms)."""
    wants, _ = optimal_gait(0.54, 0.8, biped, SHAPE)
    angles = VirtualPatient(wants, np.ones(6)).angles(np.array([0.8 - 0.001, 0.8 + 0.001]), biped, SHAPE)
    assert np.abs(angles[1] - angles[0]).max() < 0.02


def test_the_patient_pushes_each_joint_with_its_stated_share(biped):
    """Eq. (22)'s K makes the seed's patient (0.54/0.86) push each of the orthosis's joints, at its largest gap from
    the nominal 0.5/0.9 over the five points compared at the same time since the step began (the walk's
    alignment), with 10 % of that joint's peak torque in the nominal step: the gaps re-derived here from the
    pattern's positions (to 2 %, the law's reference being sampled at 500 Hz)."""
    nominal, _ = optimal_gait(0.5, 0.9, biped, SHAPE)
    wants, _ = optimal_gait(0.54, 0.86, biped, SHAPE)
    k = patient_stiffness(nominal, wants, biped, SHAPE)
    times = phase_points(5) * nominal.Tc
    gap = np.abs(_geometric_angles(wants, times, biped) - _geometric_angles(nominal, times, biped)).max(axis=0)
    peaks = physical_peak_torques(ReferenceAt(nominal, biped, SHAPE), biped)
    np.testing.assert_allclose(k * gap, PATIENT_TORQUE_SHARE * peaks, rtol=0.02)


def test_the_seeds_case_is_reached_within_1_percent_in_three_steps(biped):
    """From 0.5/0.9 toward the seed's patient 0.54/0.86 the default law (eq. 20 as printed, omega = 1, points
    aligned in time, the Newton step) is within 1 % of both after three steps, the ZMP inside the support polygon at
    every step (the seed: 0.46 % and 0.33 % after two optimisation sequences)."""
    result = adapt_walk((0.5, 0.9), (0.54, 0.86), 3, AdaptationSettings(), biped, SHAPE)
    assert abs(result["final"]["Ds"] / 0.54 - 1.0) < 0.01
    assert abs(result["final"]["Tc"] / 0.86 - 1.0) < 0.01
    assert result["zmp_margin_min_m"] > 0.0
    assert len(result["history"]) == 4


#: patients up to 15 % from the nominal 0.5/0.9 in D_s, T_c or both: corners and edges of the 7 x 7 grid the README
#: reports
FAR_PATIENTS = [(0.425, 0.765), (0.575, 0.765), (0.425, 1.035), (0.575, 1.035), (0.5, 0.765), (0.5, 1.035),
                (0.425, 0.9), (0.575, 0.9), (0.45, 0.8), (0.56, 0.95)]


@pytest.mark.parametrize("patient", FAR_PATIENTS)
def test_patients_up_to_15_percent_away_are_reached_within_1_percent_in_three_steps(biped, patient):
    """Patients of the README's grid up to 15 % from the nominal gait in D_s, T_c or both are within 1 % of both
    after three steps with the default law (the issue's goal), the ZMP inside the support throughout."""
    result = adapt_walk((0.5, 0.9), patient, 3, AdaptationSettings(), biped, SHAPE)
    assert abs(result["final"]["Ds"] / patient[0] - 1.0) < 0.01
    assert abs(result["final"]["Tc"] / patient[1] - 1.0) < 0.01
    assert result["zmp_margin_min_m"] > 0.0


def test_the_newton_step_refuses_points_aligned_in_phase():
    """Its model compares the patient at the same time since the step began: with the points in phase, the setting
    is refused, naming the field."""
    from cogait.errors import ConfigError

    with pytest.raises(ConfigError, match="step"):
        AdaptationSettings(alignment="phase")
    AdaptationSettings(alignment="phase", step="broyden")


@pytest.mark.parametrize("step", ["broyden", "plain"])
def test_without_the_newton_step_a_15_percent_period_gap_stays_open(biped, step):
    """The other step rules leave a patient 15 % faster (T_c 0.765 s) more than 3 % away after three steps: the
    law's own update closes a tenth of a T_c gap a step, and Broyden's secant learns only the direction the gait
    moved in."""
    result = adapt_walk((0.5, 0.9), (0.5, 0.765), 3, AdaptationSettings(step=step), biped, SHAPE)
    assert abs(result["final"]["Tc"] / 0.765 - 1.0) > 0.03


def test_the_newton_step_learns_the_patients_stiffness_from_two_steps(biped):
    """After the probe step and one more, the stiffness the Newton step learnt from the change of the torques is
    within 15 % of the virtual patient's at every joint (eq. 22's K, which the law is never told)."""
    settings = AdaptationSettings()
    law = StepAdaptation(settings, biped, SHAPE)
    gait, _ = optimal_gait(0.5, 0.9, biped, SHAPE)
    wants, _ = optimal_gait(0.55, 0.8, biped, SHAPE)
    stiffness = patient_stiffness(gait, wants, biped, SHAPE)
    virtual = VirtualPatient(wants, stiffness)
    phases = phase_points(settings.points)
    for _ in range(2):
        tau = virtual.torque(ReferenceAt(gait, biped, SHAPE), phases, biped, SHAPE)
        params, _ = law.adapt(StrideData(phases * gait.Tc, tau, gait.params(), gait.Tc))
        gait = Gait.of(params)
    np.testing.assert_allclose(law.newton.stiffness, stiffness, rtol=0.15)


def test_the_newton_step_is_zero_where_the_patient_wants_the_reference_and_capped_far_from_it():
    """Where the walked angles are off the reference by just what the patient's pull would close (tau / K =
    reference - walked: the patient wants the reference), the step is zero; a step the
    linear model asks beyond STEP_CAP of a parameter is scaled back to it, its direction kept."""
    rule = NewtonStep()
    rule.stiffness = np.array([2.0, 1.0, 4.0, 1.0, 0.5, 3.0])
    rule.residual = np.zeros(6)
    q = np.zeros((5, 6, 2))
    q[:, :3, 0], q[:, 3:, 1] = 1.0, 2.0
    p, times = np.array([0.5, 0.9]), phase_points(5) * 0.9
    reference = np.full((5, 6), 0.3)
    walked = reference + np.linspace(-0.02, 0.02, 30).reshape(5, 6)
    tau = rule.stiffness * (reference - walked)
    still = rule(p, times, tau @ PHYSICAL_FROM_DRIVEN, walked, reference, np.zeros((5, 6)), q)
    np.testing.assert_allclose(still, 0.0, atol=1e-15)
    rule.stiffness, angles = np.ones(6), reference
    rule._last = None
    far = rule(p, times, np.full((5, 6), 1.0) @ PHYSICAL_FROM_DRIVEN, angles, angles, np.zeros((5, 6)), q)
    assert np.max(np.abs(far) / (STEP_CAP * p)) == pytest.approx(1.0)
    np.testing.assert_allclose(far[1] / far[0], 0.5)  # the unclipped step is (1, 0.5)


def test_the_newton_law_fits_eqs_20_21_only_where_it_uses_their_update(biped, monkeypatch):
    """With the default Newton step, eqs. (20)-(21)'s fit runs at the first step (the probe: its update is the
    step) and not after, once the step has its stiffness (its numbers NaN there, newton_step 1); the gaits are
    those the law reaches with the fit run every step (its update unused)."""
    calls = []
    original = StepLaw.adapt

    def counted(self, data):
        calls.append(1)
        return original(self, data)

    monkeypatch.setattr(StepLaw, "adapt", counted)
    result = adapt_walk((0.5, 0.9), (0.54, 0.86), 3, AdaptationSettings(), biped, SHAPE)
    steps = result["history"][1:]
    assert len(calls) == 1
    assert steps[0]["newton_step"] == 0.0 and np.isfinite(steps[0]["J"])
    assert all(h["newton_step"] == 1.0 and np.isnan(h["J"]) for h in steps[1:])
    assert abs(result["final"]["Ds"] / 0.54 - 1.0) < 0.01 and abs(result["final"]["Tc"] / 0.86 - 1.0) < 0.01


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
                                         (("--patient", "Ds=0.5_4,Tc=0.9"), "--patient"),  # not read as 0.54
                                         (("--patient", "Ds=nan,Tc=0.9"), "--patient"),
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


def test_the_law_is_an_adaptation_law_on_the_step(biped):
    """StepLaw is an AdaptationLaw: from StrideData (the gait walked, the five points' times, the torques) it returns
    adapt_step's fitted gait as (D_s, T_c, x_ed, x_sd), and refuses instants outside the step, naming the field."""
    from cogait.adaptation.base import AdaptationLaw
    from cogait.errors import ConfigError

    settings = AdaptationSettings()
    gait, _ = optimal_gait(0.5, 0.9, biped, SHAPE)
    wants, _ = optimal_gait(0.54, 0.86, biped, SHAPE)
    phases = phase_points(settings.points)
    virtual = VirtualPatient(wants, patient_stiffness(gait, wants, biped, SHAPE))
    tau = virtual.torque(ReferenceAt(gait, biped, SHAPE), phases, biped, SHAPE)
    law = StepLaw(settings, biped, SHAPE)
    assert isinstance(law, AdaptationLaw)
    params, info = law.adapt(StrideData(phases * gait.Tc, tau, gait.params(), gait.Tc))
    fitted, expected_info = adapt_step(gait, tau, settings, biped, SHAPE)
    np.testing.assert_allclose(params, [fitted.Ds, fitted.Tc, fitted.x_ed, fitted.x_sd], rtol=1e-12)
    assert info["J"] == pytest.approx(expected_info["J"]) and info["J"] < info["J_before"]
    assert params[0] > gait.Ds  # toward the patient's longer step
    with pytest.raises(ConfigError, match="times_s"):
        law.adapt(StrideData(phases * 2.0, tau, gait.params(), gait.Tc))  # past the step's end
    # the instants are the ones given (the walk's: its bin times of the step as walked), not the default's
    walked = phases * 0.97 * gait.Tc
    at_walked, _ = law.adapt(StrideData(walked, tau, gait.params(), 0.97 * gait.Tc))
    expected, _ = adapt_step(gait, tau, settings, biped, SHAPE, times=walked)
    np.testing.assert_allclose(at_walked[:2], [expected.Ds, expected.Tc], rtol=1e-12)
    assert abs(at_walked[1] - params[1]) > 1e-6
    # the whole update is one too: its first step is the fit's own (the Newton step's probe), then the ZMP search
    # picks the hip
    walk_law = StepAdaptation(settings, biped, SHAPE)
    assert isinstance(walk_law, AdaptationLaw)
    new, info = walk_law.adapt(StrideData(phases * gait.Tc, tau, gait.params(), gait.Tc))
    np.testing.assert_allclose(new[:2], params[:2], rtol=1e-12)
    assert info["step_share"] == 1.0 and info["zmp_margin_min_m"] > 0.0


@pytest.mark.parametrize("edge, share", [(0.7, 0.6875), (1.0, 1.0), (0.05, 0.0)])
def test_a_step_the_zmp_refuses_is_cut_to_its_longest_stable_share(monkeypatch, edge, share):
    """Where the patterns are stable up to a share ``edge`` of the step from 0.5/0.9 toward 0.4/0.8, stable_step
    takes the longest stable share it can tell in four bisections (11/16 for an edge at 0.7: halving would take
    1/2), the whole step where all of it is stable, and none where not even 1/16 is, keeping the walked gait and
    its margin."""
    from cogait.devices.exoskeleton import adaptation_law as law
    from cogait.devices.exoskeleton.step_adaptation import Gait

    gait, fitted = Gait(0.5, 0.9, 0.1, 0.2), Gait(0.4, 0.8, 0.08, 0.16)

    def pattern(ds, tc, biped, shape, start):
        taken = (gait.Ds - ds) / (gait.Ds - fitted.Ds)
        return Gait(ds, tc, *start), (0.001 if taken <= edge + 1e-12 else -0.001)

    monkeypatch.setattr(law, "optimal_gait", pattern)
    new, margin, taken = law.stable_step(gait, 0.002, fitted, None, None)
    assert taken == share
    if share == 0.0:
        assert new is gait and margin == 0.002
    else:
        assert new.Ds == pytest.approx(gait.Ds - share * 0.1) and new.Tc == pytest.approx(gait.Tc - share * 0.1)
        assert margin == 0.001
