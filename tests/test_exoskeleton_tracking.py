"""The exoskeleton's tracking feedback (seed 001, sections III-IV): the pattern in the chain's joints, the
quasi-LPV error model's scheduling, the H-infinity synthesis's certificate and its L2 gain in simulation, and
`cogait exoskeleton synthesize`."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from cogait.devices.exoskeleton.body import biped_chain, table1_biped
from cogait.devices.exoskeleton.joints import ACTUATED, gait_joints
from cogait.devices.exoskeleton.pattern import plan_step, step_pose
from cogait.models import planar_chain as pc


@pytest.fixture(scope="module")
def biped():
    return table1_biped()


@pytest.fixture(scope="module")
def nominal(biped):
    """The nominal step (0.5 m, 0.9 s) at its optimal pattern."""
    from cogait.devices.exoskeleton.pattern_search import search

    best = search(0.5, 0.9, biped)
    return 0.5, 0.9, best.x_ed, best.x_sd


def test_the_joint_reference_puts_the_chain_on_the_pattern(biped, nominal):
    """The heel-rooted chain at the reference's angles has its hip, knees and ankles where the pattern puts them
    (1e-12 m) at every sample of the step, the front foot's roll on its heel included."""
    links = biped_chain(biped, "heel")
    ref = gait_joints(plan_step(*nominal, biped), biped, 500.0)
    pose = step_pose(plan_step(*nominal, biped), biped, ref.t)
    for k in range(len(ref.t)):
        _, joints = pc.link_frames(ref.q[k], links, ref.root)
        np.testing.assert_allclose(joints[1], pose.ankles[k, 1], atol=1e-12)  # the stance ankle
        np.testing.assert_allclose(joints[2], pose.knees[k, 1], atol=1e-12)
        np.testing.assert_allclose(joints[3], pose.hip[k], atol=1e-12)
        np.testing.assert_allclose(joints[5], pose.knees[k, 0], atol=1e-12)
        np.testing.assert_allclose(joints[6], pose.ankles[k, 0], atol=1e-12)


def test_the_rates_are_the_angles_derivatives(biped, nominal):
    """q_dot and q_ddot of the reference are the central differences of q and q_dot (to 1 % of their range away
    from the double support's end, where the pattern's acceleration has a corner)."""
    ref = gait_joints(plan_step(*nominal, biped), biped, 2000.0)
    h = ref.t[1] - ref.t[0]
    qd = (ref.q[2:] - ref.q[:-2]) / (2 * h)
    assert np.abs(qd - ref.qd[1:-1]).max() < 0.01 * np.ptp(ref.qd)
    qdd = (ref.qd[2:] - ref.qd[:-2]) / (2 * h)
    away = np.abs(ref.t[1:-1] - 0.2 * nominal[1]) > 0.01
    assert np.abs(qdd - ref.qdd[1:-1])[away].max() < 0.01 * np.ptp(ref.qdd)


def test_the_driven_joints_dynamics_do_not_depend_on_the_root_point(biped, nominal):
    """With the stance foot held, rooting the chain at the heel or at the ankle changes nothing for the six driven
    joints: their M and Coriolis matrix blocks agree to 1e-12."""
    heel, ankle = biped_chain(biped, "heel"), biped_chain(biped, "ankle")
    ref = gait_joints(plan_step(*nominal, biped), biped, 100.0)
    for q, qd in zip(ref.q[::7], ref.qd[::7], strict=True):
        qd = qd.copy()
        qd[0] = 0.0  # the foot flat and still
        np.testing.assert_allclose(pc.mass_matrix(q, heel)[ACTUATED, ACTUATED],
                                   pc.mass_matrix(q, ankle)[ACTUATED, ACTUATED], atol=1e-12)
        np.testing.assert_allclose(pc.coriolis_matrix(q, qd, heel)[ACTUATED, ACTUATED],
                                   pc.coriolis_matrix(q, qd, ankle)[ACTUATED, ACTUATED], atol=1e-12)


@pytest.fixture(scope="module")
def report(biped):
    from cogait.devices.exoskeleton.synthesis_report import SynthesisRequest, synthesis_report

    return synthesis_report(SynthesisRequest(), biped)


def test_two_scheduling_parameters_carry_most_of_the_coupling(report):
    """rho_1, rho_2 (principal directions of M^-1 C over the four gaits' steps) carry over 95 % of its variance."""
    controller, numbers = report
    assert numbers["scheduling"]["explained_variance"] > 0.95
    assert controller.sched.directions.shape == (2, 36)


def test_the_default_synthesis_is_certified_between_its_grid_points(report):
    """The affine X(rho) on 5 x 5 solves its 104 LMIs with the margin, eq. (17) as printed holds on the grid six
    times finer (25 x 25, every rate pattern), X positive definite, and the bound between the sample's points
    proves it for every rho of the box (the curvature's lift, +1.1e-1 over the whole box, is 1.9e-4 on a cell)."""
    _, numbers = report
    assert numbers["feasible"] and numbers["lmi_count"] == 104 and numbers["grid_points"] == 25
    assert numbers["fine_grid_per_axis"] == 25 and numbers["region"] == "grid"
    assert numbers["max_lmi_eigenvalue_fine_grid"] < 0.0 < numbers["min_x_eigenvalue_fine_grid"]
    assert numbers["max_lmi_eigenvalue_fine_grid"] < numbers["lmi_bound_box"] < 0.0 and numbers["certified_box"]
    assert numbers["constant_x"]["gamma"] >= numbers["gamma"]


def test_the_simulated_l2_gain_is_within_gamma(report):
    """Along the nominal step, under the seed's normal-plus-sine disturbance, with the masses 10 % off either way,
    and under the worst-case sine, ||z||_2 / ||w||_2 <= gamma with rho inside its box and its rate bounds; the worst
    sine reaches
    80 % of gamma (the bound is not idle), and the seed's disturbance is tracked within 10 mrad RMS."""
    _, numbers = report
    cases = numbers["l2_cases"]
    assert set(cases) == {"seed_disturbance", "mass_minus_10_percent", "mass_plus_10_percent", "worst_sine"}
    for name, case in cases.items():
        assert case["l2_gain"] <= numbers["gamma"], name
        assert case["rho_max"] <= 1.0 and case["rho_rate_max_share"] <= 1.0, name
    assert cases["worst_sine"]["l2_gain"] >= 0.8 * numbers["gamma"]
    assert cases["seed_disturbance"]["tracking_rms_rad"] < 0.01


def test_without_disturbance_the_computed_torque_tracks_the_pattern(biped, report, nominal):
    """With the model exact and no disturbance, the closed loop stays within 1 mrad of the reference (only the
    1 kHz command's hold moves it): the error model's feedforward is the plant's."""
    from cogait.devices.exoskeleton.tracking_check import simulate_step

    controller, _ = report
    ref = gait_joints(plan_step(*nominal, biped), biped, 2000.0)
    check = simulate_step(controller, biped_chain(biped, "heel"), ref)
    assert check.tracking_max_rad < 1e-3


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "cogait.cli.main", "exoskeleton", "synthesize", *args],
                          capture_output=True, text=True, cwd=cwd, timeout=600)


def test_the_synthesize_command_writes_the_contracts_keys(tmp_path):
    """`cogait exoskeleton synthesize --json` writes gamma, feasible, grid_points, lmi_count, solve_s,
    max_lmi_eigenvalue_fine_grid and l2_gain_simulated with cogait's version, commit and config (a small grid on
    one gait, to be quick)."""
    out = tmp_path / "hinf.json"
    done = _cli("--grid", "3", "--set", "design.gaits=[[0.5, 0.9]]", "--set", "compare_constant=false",
                "--json", str(out))
    assert done.returncode == 0, done.stderr
    data = json.loads(out.read_text())
    for key in ("gamma", "feasible", "grid_points", "lmi_count", "solve_s", "max_lmi_eigenvalue_fine_grid",
                "l2_gain_simulated", "cogait_version", "git_commit", "config", "wall_s"):
        assert key in data, key
    assert data["lmi_count"] == 4 * 9 + 4 and data["grid_points"] == 9  # eq. (17)'s, and X's floor at the corners
    assert data["config"]["design"]["grid"] == 3


@pytest.mark.parametrize("args, field", [(("--grid", "1"), "--grid"),
                                         (("--set", "design.solver=FOO"), "design.solver"),
                                         (("--set", "design.bandwidth_rad_s=0"), "design.bandwidth_rad_s"),
                                         (("--set", "design.gaits=[]"), "design.gaits")])
def test_bad_input_is_one_line_and_exit_2(tmp_path, args, field):
    """A bad option or field: one line on stderr naming it, exit 2, no JSON written."""
    out = tmp_path / "hinf.json"
    done = _cli(*args, "--json", str(out))
    assert done.returncode == 2
    assert field in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert not out.exists()
