"""The exoskeleton's closed-loop walk: its ZMP from the dynamics, the heel strike's reset map, the reference's blend
between steps, the compiled step's tracking and events, and ``cogait exoskeleton simulate`` / ``animate``."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from cogait.devices.exoskeleton.body import biped_chain, table1_biped
from cogait.devices.exoskeleton.channels import STEP_RECORD
from cogait.devices.exoskeleton.heel_strike import absolute, impact, land
from cogait.devices.exoskeleton.joints import gait_joints
from cogait.devices.exoskeleton.pattern import PatternShape, plan_step, step_pose
from cogait.devices.exoskeleton.plant import foot_heights, zmp_of_motion
from cogait.devices.exoskeleton.step_adaptation import optimal_gait
from cogait.devices.exoskeleton.walk import WalkRequest, blend, plant_parameters, walk
from cogait.devices.exoskeleton.walk_report import tracking_error, walk_summary
from cogait.devices.exoskeleton.zmp import zmp_x
from cogait.models.planar_chain import center_of_mass, mass_matrix, point_jacobian
from cogait.units import GRAVITY_M_S2

BIPED = table1_biped()
LINKS = biped_chain(BIPED, "heel")
_R = STEP_RECORD.ix


@pytest.fixture(scope="module")
def nominal():
    gait, _ = optimal_gait(0.5, 0.9, BIPED, PatternShape())
    step = plan_step(gait.Ds, gait.Tc, gait.x_ed, gait.x_sd, BIPED)
    return step, gait_joints(step, BIPED, 2000.0, samples=1801)


def test_the_zmp_from_the_roots_inverse_dynamics_is_the_link_by_link_zmp_of_the_pattern(nominal):
    """x_heel + tau_0 / F_z (the MuJoCo-checked chain) equals zmp.zmp_x's sum over links to 0.1 mm on 99 % of the
    step (both differentiate samples: they part for a few ms where the swing begins and the ankle's acceleration
    jumps)."""
    step, ref = nominal
    rows = range(10, 1790, 2)
    from_dynamics = np.array([zmp_of_motion(ref.q[i], ref.qd[i], ref.qdd[i], LINKS, ref.root, GRAVITY_M_S2)
                              for i in rows])
    pose = step_pose(step, BIPED, ref.t[:1800:2])
    by_links = zmp_x(pose, BIPED, 0.001)[5:895]
    assert np.median(np.abs(from_dynamics - by_links)) < 2e-5
    assert np.percentile(np.abs(from_dynamics - by_links), 99) < 1e-4


def test_standing_still_the_zmp_is_under_the_centre_of_mass(nominal):
    """With no motion the ZMP is the centre of mass's x (a closed form)."""
    _, ref = nominal
    q, zero = ref.q[400], np.zeros(7)
    assert zmp_of_motion(q, zero, zero, LINKS, ref.root, GRAVITY_M_S2) == pytest.approx(
        center_of_mass(q, LINKS, ref.root)[0], abs=1e-12)


def test_the_steps_last_pose_rerooted_at_the_landed_heel_is_the_next_steps_first(nominal):
    """The reset map of the periodic gait takes the reference's end to its start, angles and rates (1e-9)."""
    _, ref = nominal
    landing = land(ref.q[-1], ref.qd[-1], LINKS, ref.root, BIPED, ref.q[0])
    np.testing.assert_allclose(landing.q, ref.q[0], atol=1e-9)
    np.testing.assert_allclose(landing.qd, ref.qd[0], atol=1e-6)
    assert landing.heel_speed_m_s < 1e-6  # the pattern lands its heel at rest
    assert abs(landing.heel_height_m) < 1e-9


def test_rerooting_keeps_every_links_absolute_angle_and_rate(nominal):
    """The new chain's links are the old ones in reverse order, turned by pi where hanging and climbing swap."""
    _, ref = nominal
    q, qd = ref.q[900], ref.qd[900]
    landing = land(q, qd, LINKS, ref.root, BIPED, ref.q[0])
    phi, omega = absolute(q, impact(q, qd, LINKS, ref.root, BIPED)[0])
    new_phi, new_omega = absolute(landing.q, landing.qd)
    turn = np.array([0.0, np.pi, np.pi, 0.0, -np.pi, -np.pi, 0.0])
    np.testing.assert_allclose(np.angle(np.exp(1j * (new_phi - phi[::-1] - turn))), 0.0, atol=1e-12)
    np.testing.assert_allclose(new_omega, omega[::-1], atol=1e-12)


def test_the_heel_strike_stops_the_heel_and_only_takes_energy(nominal):
    """A heel arriving at speed: after the plastic impact its velocity is zero and the kinetic energy fell."""
    _, ref = nominal
    q = ref.q[-1]
    qd = ref.qd[-1] + np.array([0.0, 0.3, -0.2, 0.1, 0.5, -0.4, 0.2])
    after, impulse = impact(q, qd, LINKS, ref.root, BIPED)
    heel = point_jacobian(q, LINKS, ref.root, 6, BIPED.foot.ankle_height_m, -BIPED.foot.heel_behind_ankle_m)
    assert np.linalg.norm(heel @ qd) > 0.1
    np.testing.assert_allclose(heel @ after, 0.0, atol=1e-12)
    m = mass_matrix(q, LINKS)
    assert after @ m @ after < qd @ m @ qd
    assert after[0] == qd[0]  # the stance foot's roll is the ground's
    assert np.all(np.isfinite(impulse))


def test_the_blend_starts_at_the_offset_and_dies_out_smoothly(nominal):
    """The blended reference starts at ref + offset with rate ref_dot + rate and equals ref from the span on."""
    _, ref = nominal
    offset, rate = np.linspace(-0.05, 0.05, 7), np.linspace(0.2, -0.2, 7)
    out = blend(ref, offset, rate, 0.6)
    np.testing.assert_allclose(out.q[0], ref.q[0] + offset, atol=1e-15)
    np.testing.assert_allclose(out.qd[0], ref.qd[0] + rate, atol=1e-12)
    np.testing.assert_allclose(out.qdd[0], ref.qdd[0], atol=1e-12)
    later = ref.t >= 0.6
    np.testing.assert_allclose(out.q[later], ref.q[later], atol=1e-15)
    # the blend's rate and acceleration are its angle's derivatives (central differences)
    dt = ref.t[1] - ref.t[0]
    np.testing.assert_allclose(np.gradient(out.q - ref.q, dt, axis=0)[5:-5], (out.qd - ref.qd)[5:-5], atol=1e-5)
    np.testing.assert_allclose(np.gradient(out.qd - ref.qd, dt, axis=0)[5:-5], (out.qdd - ref.qdd)[5:-5],
                               atol=1e-3)


@pytest.fixture(scope="module")
def quiet_walk():
    request = WalkRequest(steps=2, controller="computed_torque", disturbance=None, patient=None)
    return walk(request, BIPED)


def test_undisturbed_the_computed_torque_walk_tracks_its_pattern_with_the_zmp_inside_but_as_the_heel_lifts(
        quiet_walk):
    """No patient, no disturbance, the model exact: tracking within 3 mrad RMS (15 at most, where the rear heel
    lets go a little after the pattern lifts it), the ZMP inside at every period but the few after the rear heel
    lifts, where it passes behind the rear toe by under 15 mm (11.7 measured) for under 10 ms: the stance foot's
    roll is prescribed, and its heel's pin gives a moment that no heel could (the plant module docstring)."""
    summary = walk_summary(quiet_walk)
    assert summary["tracking_rms_rad"] < 3e-3
    assert max(np.abs(tracking_error(s.record)).max() for s in quiet_walk["steps"]) < 15e-3
    assert summary["zmp_margin_min_m"] > -0.015
    for step, events in zip(quiet_walk["steps"], summary["events"], strict=True):
        heel_off = step.events.times("rear_heel_off")[0]
        assert len(events["zmp_exit"]) == len(events["zmp_return"]) == 1
        assert heel_off <= events["zmp_exit"][0] < events["zmp_return"][0] < heel_off + 0.01


def test_the_support_polygon_is_the_contacts_the_plant_holds(quiet_walk):
    """The rear heel bounds the support only while the contact holds the rear foot flat: in the periods after it
    lifts, while it is still within the 2 mm a height tolerance would take for the ground, the polygon's back is the
    rear toe; the stance toe bounds it once the foot's roll has ended, not before."""
    step = quiet_walk["steps"][1]
    root = np.array([step.root[0] - step.frame_shift_m, step.root[1]])  # the stance heel in the record's frame
    record, plant = step.record, plant_parameters(BIPED, root)
    dt = record[1, _R.t] - record[0, _R.t]
    heel_off = round((step.events.times("rear_heel_off")[0] - step.start_s) / dt)  # its period: let go at its start
    low_heels = 0
    for row in record[heel_off:heel_off + 8]:
        heel, toe, _ = foot_heights(row[_R.q0:_R.q0 + 7], LINKS, root, plant)
        low_heels += heel[0] < 0.002
        assert row[_R.support_back] == pytest.approx(toe[1], abs=1e-12)
    assert low_heels > 0  # the case a height tolerance got wrong
    flat = step.events.times("foot_flat")[0] - step.start_s
    for row in record:
        toe_counts = row[_R.support_front] > root[0] + 1e-9  # the front is the stance heel or the stance toe
        assert toe_counts == (row[_R.t] >= flat - 1e-9), row[_R.t]


def test_each_step_logs_one_rear_toe_off_inside_its_double_support(quiet_walk):
    """The rear toe clears the ground once a step, within the step's first quarter (double support is 20 %)."""
    for step in quiet_walk["steps"]:
        toe_off = step.events.times("toe_off")
        assert len(toe_off) == 1
        assert 0.1 * step.gait.Tc < toe_off[0] - step.start_s < 0.3 * step.gait.Tc


def test_the_walk_puts_each_step_where_the_last_one_landed(quiet_walk):
    """Step k + 1's stance heel in the walk's frame is step k's landed heel, D_s ahead of its own."""
    first, second = quiet_walk["steps"]
    assert second.root[0] - first.root[0] == pytest.approx(first.gait.Ds, abs=1e-3)
    assert second.start_s == pytest.approx(first.gait.Tc, abs=1e-3)


def test_under_the_seeds_disturbance_the_hinf_walk_tracks_within_5_mrad():
    """The H-infinity walk on the nominal gait with the seed's disturbance: RMS under 5 mrad; the ZMP leaves the
    support in under 2 % of the periods (1.2-1.6 % measured), by under 100 mm (95 mm measured: in double support,
    after the rear heel lifts, the disturbance's held steps kick it behind the rear toe; the prescribed roll's pin
    gives the moment)."""
    result = walk(WalkRequest(steps=3, patient=None), BIPED)
    summary = walk_summary(result)
    assert summary["tracking_rms_rad"] < 5e-3
    assert all(e["zmp_outside_share"] < 0.02 for e in summary["events"])
    assert summary["zmp_margin_min_m"] > -0.1
    assert summary["gamma"] > 0


@pytest.mark.parametrize("patient, disturbed", [((0.54, 0.86), False), ((0.54, 0.86), True),
                                                ((0.5, 0.86), True), ((0.45, 0.9), True), ((0.5, 0.8), True),
                                                ((0.57, 0.8), True), ((0.43, 1.0), True), ((0.5, 1.035), True),
                                                ((0.44, 0.78), True), ((0.425, 0.765), True)])
def test_the_walk_adapts_to_its_patient_within_1_percent_in_three_steps(patient, disturbed):
    """Walked in closed loop from 0.5/0.9 toward the seed's patient (0.54/0.86, without and with the seed's
    disturbance) and others up to 15 % away in T_c, the gait the law chooses after the third step is within 1 % of
    the patient's D_s and T_c (the issue's goal, walked): the law sees the torques the cuffs sensed and the angles
    the encoders measured, and holds them against the gait's steady pattern, not the transition walked into it
    (against the transition the T_c-gap patients were 1.0-1.8 % off). The last patient, 15 % shorter and quicker,
    is at the edge of the stable gaits: a step the ZMP refuses is shortened to its stable part, not halved (halved,
    it was 3.5 % off)."""
    extra = {} if disturbed else {"disturbance": None}
    result = walk(WalkRequest(steps=3, patient=patient, **extra), BIPED)
    assert abs(result["final"].Ds / patient[0] - 1.0) < 0.01
    assert abs(result["final"].Tc / patient[1] - 1.0) < 0.01


def test_the_walk_hands_the_law_the_angles_walked():
    """Each step's StrideData carries the orthosis's angles at the law's points as the walk's record has them (the
    encoders'), which differ from the reference's by the tracking and the blend from the landed state."""
    from cogait.devices.exoskeleton.adaptation_law import StepAdaptation
    from cogait.devices.exoskeleton.channels import STEP_RECORD
    from cogait.devices.exoskeleton.joints import physical_angles

    seen = []

    class Spy(StepAdaptation):
        def adapt(self, data):
            seen.append(data)
            return super().adapt(data)

    import cogait.devices.exoskeleton.walk as walk_module

    original = walk_module.StepAdaptation
    walk_module.StepAdaptation = Spy
    try:
        result = walk(WalkRequest(steps=2, patient=(0.54, 0.86)), BIPED)
    finally:
        walk_module.StepAdaptation = original
    ix = STEP_RECORD.ix
    for data, step in zip(seen, result["steps"], strict=True):
        walked = physical_angles(step.record[:, ix.q0:ix.q0 + 7])
        expected = np.stack([np.interp(data.times_s, step.record[:, ix.t], walked[:, j]) for j in range(6)], axis=1)
        np.testing.assert_allclose(data.angles, expected, atol=1e-12)
        # not the reference's: off it by the tracking and the blend, by more than rounding and less than 0.1 rad
        reference = np.stack([np.interp(data.times_s, step.record[:, ix.t], step.record[:, ix.reference_stance_hip + j])
                              for j in range(6)], axis=1)
        offset = np.abs(np.angle(np.exp(1j * (data.angles - reference))))
        assert 1e-4 < offset.max() < 0.1, offset.max()
    assert len(seen) == 2


def _cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "cogait.cli.main", "exoskeleton", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


def test_simulate_writes_the_contracts_keys(tmp_path):
    """`cogait exoskeleton simulate --steps 2 --patient ... --json` carries every key of the contract, and each
    step's roles."""
    out = tmp_path / "sim.json"
    run = _cli("simulate", "--steps", "2", "--patient", "Ds=0.54,Tc=0.86", "--controller", "computed_torque",
               "--json", str(out), "--figures", str(tmp_path / "fig"), cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    data = json.loads(out.read_text())
    for key in ("zmp_margin_min_m", "tracking_rms_rad", "final", "events", "steps", "simulated_s", "wall_s",
                "compile_s", "cogait_version", "git_commit", "config"):
        assert key in data
    assert set(data["final"]) == {"Ds", "Tc"}
    assert len(data["events"]) == data["steps"] == 2
    # which leg stood and which swung, the right first and swapping each step
    assert [(e["stance_leg"], e["swing_leg"]) for e in data["events"]] == [("right", "left"), ("left", "right")]
    assert data["config"]["patient"] == [0.54, 0.86]
    assert (tmp_path / "fig" / "walk_knee.png").stat().st_size > 0
    assert (tmp_path / "fig" / "walk_zmp.png").stat().st_size > 0
    assert (tmp_path / "fig" / "walk_shin.png").stat().st_size > 0


@pytest.mark.parametrize("args", [
    ["simulate", "--steps", "0"],
    ["simulate", "--patient", "Ds=0.54"],
    ["simulate", "--controller", "pid"],
    ["simulate", "--set", "mass_scale=5"],
    ["animate", "--out", "walk.avi"],
])
def test_bad_input_is_one_line_and_exit_2_with_nothing_written(tmp_path, args):
    """Each bad option: exit 2, one line on stderr, no traceback, no file."""
    run = _cli(*args, "--json", str(tmp_path / "x.json"), cwd=tmp_path) if args[0] == "simulate" else _cli(
        *args, cwd=tmp_path)
    assert run.returncode == 2
    assert "Traceback" not in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_animate_writes_a_gif(tmp_path):
    """`cogait exoskeleton animate --out walk.gif` writes a GIF (its magic bytes), and with --json the walk's JSON
    as simulate's (version, commit, config, the steps), naming the animation."""
    out, summary = tmp_path / "walk.gif", tmp_path / "walk.json"
    run = _cli("animate", "--out", str(out), "--steps", "1", "--controller", "computed_torque", "--fps", "10",
               "--json", str(summary), cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes()[:6] in (b"GIF89a", b"GIF87a")
    data = json.loads(summary.read_text())
    assert {"cogait_version", "git_commit", "config", "zmp_margin_min_m", "events"} <= set(data)
    assert data["animation"] == str(out) and data["steps"] == 1 and data["fps"] == 10.0


def _double_support(nominal):
    """The nominal step's first state, its contacts and the computed-torque law's torque there."""
    from cogait.devices.exoskeleton.channels import CONTACT
    from cogait.devices.exoskeleton.feedback_law import computed_torque
    from cogait.devices.exoskeleton.tracking_lpv import TrackingDesign
    from cogait.devices.exoskeleton.walk import plant_parameters
    from cogait.devices.exoskeleton.walk_kernel import initial_contact, law_torque

    _, ref = nominal
    plant = plant_parameters(BIPED, ref.root)
    k = 40  # 20 ms in: the rear foot flat, the front foot rolling onto its sole
    q, qd = ref.q[k], ref.qd[k]
    contact = initial_contact(ref.q[0], LINKS, ref.root, plant)
    contact[CONTACT.index("root_acc")] = ref.qdd[k, 0]  # the prescribed roll's
    tau = law_torque(q, qd, q, qd, ref.qdd[k], LINKS, GRAVITY_M_S2, ref.root, plant, contact,
                     *computed_torque(TrackingDesign()).arrays())
    return q, qd, tau, plant, contact, ref.root


@pytest.mark.parametrize("held", ["flat", "toe", "free"])
def test_the_constrained_dynamics_hold_their_equations(nominal, held):
    """driven_acceleration's q_ddot and wrench satisfy the driven joints' equations of motion, M q_ddot + C q_dot + G
    = tau + the patient's torque + C^T lambda, and the rear foot's constraints C q_ddot = goal
    (plant.rear_constraints), with the root's acceleration the prescribed roll's, for the foot flat, on its toe and
    free (1e-9 of the terms)."""
    from cogait.devices.exoskeleton.channels import CONTACT
    from cogait.devices.exoskeleton.joints import PHYSICAL_FROM_DRIVEN
    from cogait.devices.exoskeleton.plant import driven_acceleration, patient_torque, rear_constraints
    from cogait.models.planar_chain import mass_and_bias

    q, qd, tau, plant, contact, root = _double_support(nominal)
    ix = CONTACT.ix
    if held != "flat":
        contact[ix.rear_flat] = 0.0
    if held == "free":
        contact[ix.pinned] = 0.0
    rng = np.random.default_rng(3)
    target, stiffness = q[1:] + rng.normal(0.0, 0.1, 6), rng.uniform(10.0, 200.0, 6)
    acc, wrench = driven_acceleration(q, qd, tau, target, stiffness, LINKS, GRAVITY_M_S2, root, plant, contact)
    c, goal = rear_constraints(q, qd, LINKS, root, plant, contact)
    assert c.shape[0] == {"flat": 3, "toe": 2, "free": 0}[held]
    assert acc[0] == contact[ix.root_acc]
    m, bias = mass_and_bias(q, qd, LINKS, GRAVITY_M_S2)
    lam = wrench[:c.shape[0]]
    lhs = (m @ acc + bias)[1:]
    rhs = tau[1:] + PHYSICAL_FROM_DRIVEN.T @ patient_torque(q, target, stiffness) + (c.T @ lam)[1:]
    np.testing.assert_allclose(lhs, rhs, rtol=0, atol=1e-9 * np.abs(rhs).max())
    np.testing.assert_allclose(c @ acc, goal, rtol=0, atol=1e-9 * max([1.0, *np.abs(goal)]))
    assert np.all(wrench[c.shape[0]:] == 0.0)


def test_in_double_support_both_feet_push_and_the_rear_heel_presses(nominal):
    """At the step's start the plant's contact forces are the ones a standing rear foot gives: the rear toe and the
    stance heel both push up, and the flat rear foot's moment about its toe presses its heel down."""
    from cogait.devices.exoskeleton.channels import CONTACT
    from cogait.devices.exoskeleton.plant import driven_acceleration, ground_reaction

    q, qd, tau, plant, contact, root = _double_support(nominal)
    assert contact[CONTACT.index("pinned")] == 1.0 and contact[CONTACT.index("rear_flat")] == 1.0
    acc, wrench = driven_acceleration(q, qd, tau, np.zeros(6), np.zeros(6), LINKS, GRAVITY_M_S2, root, plant,
                                      contact)
    force, _ = ground_reaction(q, qd, acc, LINKS, root, GRAVITY_M_S2)
    assert wrench[1] > 0.0 and force[1] - wrench[1] > 0.0
    assert wrench[2] < 0.0


@pytest.mark.parametrize("request_", [WalkRequest(steps=2, patient=(0.54, 0.86)), WalkRequest(steps=2, mass_scale=1.1),
                                      WalkRequest(steps=3, patient=(0.5, 0.8))],
                         ids=["the seed's patient, disturbed", "masses 10 % heavier", "a patient 11 % faster"])
def test_the_flat_rear_foots_centre_of_pressure_stays_on_its_sole(request_):
    """While the rear foot stands flat (the toe pinned, the foot's angle held) its ground wrench, a force at the toe
    and a moment, has its centre of pressure on the sole: behind the toe (the heel presses; where it would have to
    pull, the heel lets go) and ahead of the heel (the holding moment never needs the toe to pull, which the flat
    contact could not give)."""
    from cogait.devices.exoskeleton.channels import STEP_RECORD

    ix = STEP_RECORD.ix
    length = BIPED.foot.length_m
    checked = 0
    for step in walk(request_, BIPED)["steps"]:
        rec = step.record
        off = step.events.times("rear_heel_off")
        flat = (rec[:, ix.t] < (off[0] if len(off) else np.inf)) & (rec[:, ix.toe_force_z] > 0.0)
        behind_toe = -rec[flat, ix.rear_moment] / rec[flat, ix.toe_force_z]
        assert behind_toe.min() >= -1e-9 and behind_toe.max() <= length, (behind_toe.min(), behind_toe.max())
        checked += flat.sum()
    assert checked > 100


def test_the_walked_zmp_is_the_link_by_link_zmp_of_the_walked_motion(quiet_walk):
    """The kernel's ZMP (the root's inverse dynamics at each period's start) equals zmp.py's sum over the links of
    the walked positions, differenced at 1 ms, to 2 mm over single support (the drives' torque is held over each
    period, so the differenced accelerations lag by half a period)."""
    from cogait.devices.exoskeleton.channels import STEP_RECORD
    from cogait.devices.exoskeleton.zmp import zmp_sums
    from cogait.models.planar_chain import CHAIN_LINK, link_frames, point_position

    ix, lk = STEP_RECORD.ix, CHAIN_LINK.ix
    step = quiet_walk["steps"][0]
    rec = step.record
    root = step.root - np.array([step.frame_shift_m, 0.0])
    centres = np.empty((len(rec), 7, 2))
    angles = np.empty((len(rec), 7))
    for k, row in enumerate(rec):
        q = row[ix.q0:ix.q0 + 7]
        angles[k] = link_frames(q, LINKS, root)[0]
        for i in range(7):
            centres[k, i] = point_position(q, LINKS, root, i, LINKS[i, lk.com_along], LINKS[i, lk.com_forward])
    moment, weight = zmp_sums(LINKS[:, lk.mass], LINKS[:, lk.inertia], centres, angles, 1e-3, GRAVITY_M_S2)
    single = slice(int(0.3 * len(rec)), int(0.9 * len(rec)))
    assert np.abs((moment / weight)[single] - rec[single, ix.zmp_x]).max() < 2e-3
def test_a_contact_impact_stops_the_held_contacts_and_takes_energy(nominal):
    """After contact_impact the rear foot's constrained velocities are zero, the root's rate is kept, and the
    kinetic energy fell."""
    from cogait.devices.exoskeleton.plant import contact_impact, rear_constraints

    q, qd, _, plant, contact, root = _double_support(nominal)
    moving = qd + np.array([0.0, 0.2, -0.3, 0.1, 0.4, -0.2, 0.3])
    moving[0] = 0.0  # the stance foot at rest, as at every strike of the walk (heel_strike's docstring)
    after = contact_impact(q, moving, LINKS, root, plant, contact)
    cons, _ = rear_constraints(q, moving, LINKS, root, plant, contact)
    assert np.abs(cons @ moving).max() > 0.05
    np.testing.assert_allclose(cons @ after, 0.0, atol=1e-12)
    assert after[0] == moving[0]
    m = mass_matrix(q, LINKS)
    assert after @ m @ after < moving @ m @ moving


def test_the_rear_toe_stays_where_it_was_pinned_and_hands_its_load_on(quiet_walk):
    """While the rear toe is on the ground it drifts under 0.1 mm from where it was pinned; it carries most of the
    body's weight as the step begins and none when it lets go, within the pattern's double support, after the
    rear heel."""
    from cogait.devices.exoskeleton.channels import STEP_RECORD
    from cogait.devices.exoskeleton.plant import rear_toe
    from cogait.devices.exoskeleton.walk import plant_parameters

    ix = STEP_RECORD.ix
    weight = LINKS[:, 3].sum() * GRAVITY_M_S2
    for step in quiet_walk["steps"]:
        rec = step.record
        local_root = step.root - np.array([step.frame_shift_m, 0.0])
        plant = plant_parameters(BIPED, local_root)
        pinned = rec[:, ix.toe_force_z] != 0.0
        assert pinned[0] and pinned.sum() > 50
        toes = np.array([rear_toe(row[ix.q0:ix.q0 + 7], LINKS, local_root, plant)[0] for row in rec[pinned]])
        assert np.abs(toes - toes[0]).max() < 1e-4
        loads = rec[pinned, ix.toe_force_z]
        assert loads[0] > 0.8 * weight and loads[-1] < 0.05 * weight
        heel_off, toe_off = step.events.times("rear_heel_off")[0], step.events.times("toe_off")[0]
        assert step.start_s < heel_off < toe_off < step.start_s + 0.25 * step.gait.Tc


def test_a_step_that_diverges_is_an_error_naming_the_step():
    """A step kernel that hands back a non-finite state (the kernels' solves give NaN, not an error): walk raises
    ModelError naming the step, rather than landing and adapting on NaN."""
    from cogait.devices.exoskeleton.walk_kernel import walk_step
    from cogait.errors import ModelError

    calls = []

    def diverging(*args):
        q, qd, periods, fraction, count = walk_step(*args)
        if args[2] > 2:  # a step's call, not the kernels' two-period warm-up
            calls.append(1)
        if len(calls) == 2:
            q = q.copy()
            q[3] = np.nan
        return q, qd, periods, fraction, count

    with pytest.raises(ModelError, match="step 2: the walk diverged"):
        walk(WalkRequest(steps=3, disturbance=None), table1_biped(), diverging)


def test_the_walks_times_are_the_lokomats_the_walk_apart_from_compiling_and_synthesis():
    """wall_s is the walk alone, as the Lokomat's: a kernel whose first, compiling call (the two-period warm-up)
    takes 1 s longer puts that second in compile_s, not in wall_s nor in the loop's time (a margin of 0.5 s for a
    walk of about 0.1 s: a timing, but not a speed, is asserted)."""
    import time

    from cogait.devices.exoskeleton.walk_kernel import walk_step

    def slow_to_compile(*args):
        if args[2] <= 2:
            time.sleep(1.0)
        return walk_step(*args)

    request = WalkRequest(steps=2, disturbance=None, patient=(0.54, 0.86))
    quick = walk(request, BIPED)
    slow = walk(request, BIPED, slow_to_compile)
    assert slow["compile_s"] >= 1.0
    assert slow["wall_s"] < quick["wall_s"] + 0.5 and slow["loop_s"] < quick["loop_s"] + 0.5
    assert 0.0 < slow["loop_s"] < slow["wall_s"]


def test_the_walk_runs_on_the_stride_loop_with_roles_that_swap():
    """The walk's steps are the stride loop's strides: each reports which leg played each role (stance hip, knee,
    ankle, then swing), the right leg standing first and the legs swapping every step, and its events."""
    from cogait.devices.exoskeleton.walk import STANCE_FIRST

    result = walk(WalkRequest(steps=3, disturbance=None, patient=(0.54, 0.86)), table1_biped())
    right, left = STANCE_FIRST, 1 - STANCE_FIRST
    assert result["roles"] == [(right,) * 3 + (left,) * 3, (left,) * 3 + (right,) * 3, (right,) * 3 + (left,) * 3]
    assert all(len(step.events.times("toe_off")) >= 1 for step in result["steps"])
    assert result["final"] != result["steps"][-1].gait  # the law adapted after the last step too


def test_a_toe_let_go_below_the_ground_is_caught_again_coming_down(nominal):
    """A pinned rear toe 0.1 mm into the ground (the contact's drift) that the drives pull up lets go (toe_off) and
    keeps, as the level it is caught at, just below where it let go; coming down in the next period it is caught
    (rear_toe_down, pinned, its pin back on the ground). From below, the ground's own level is never crossed."""
    from cogait.devices.exoskeleton.channels import CONTACT
    from cogait.devices.exoskeleton.plant import (
        CATCH_BAND_M,
        PLANT_EVENTS,
        REAR_TOE_DOWN,
        TOE_OFF,
        guards,
        period,
        rear_toe,
    )

    q, qd, tau, plant, contact, root = _double_support(nominal)
    ix = CONTACT.ix
    _, jac = rear_toe(q, LINKS, root, plant)
    q = q.copy()
    q[6] -= 1e-4 / jac[1, 6]  # the rear ankle turned until its toe is 0.1 mm into the ground
    toe, jac = rear_toe(q, LINKS, root, plant)
    assert -1.1e-4 < toe[1] - root[1] < -0.9e-4
    contact[ix.rear_flat] = 0.0  # on its toe, pinned where it is
    contact[ix.x], contact[ix.z] = toe[0], root[1]
    still = qd - np.linalg.pinv(jac) @ (jac @ qd)  # the toe at rest
    pull = tau + jac.T @ np.array([0.0, 3000.0])  # the drives lift the toe: the ground would have to pull
    zero = np.zeros(6)
    log = PLANT_EVENTS.log(8)
    start = np.empty_like(contact)
    q1, qd1, _, _, count, _ = period(q, still, 1e-4, pull, zero, zero, zero, LINKS, GRAVITY_M_S2, root, plant,
                                     contact, log, 0, 0.0, 0, start)
    assert int(log[0, 0]) == TOE_OFF and contact[ix.pinned] == 0.0
    assert start[ix.pinned] == 0.0  # let go at the period's start: the period began without it
    assert contact[ix.z] == pytest.approx(toe[1] - CATCH_BAND_M, abs=1e-12)
    # the next period: no lift, the toe moving down at 5 cm/s from about where it let go
    _, jac1 = rear_toe(q1, LINKS, root, plant)
    down = qd1 + np.linalg.pinv(jac1) @ (np.array([0.0, -0.05]) - jac1 @ qd1)
    assert guards(q1, LINKS, root, plant, contact)[0] > 0.0
    _, _, _, _, count, struck = period(q1, down, 1e-3, tau, zero, zero, zero, LINKS, GRAVITY_M_S2, root, plant,
                                       contact, log, count, 1e-4, 1, start)
    assert struck < 0.0 and REAR_TOE_DOWN in log[:count, 0].astype(int)
    assert contact[ix.pinned] == 1.0 and contact[ix.z] == root[1]
    assert start[ix.pinned] == 0.0  # made within the period: not the contact it began with
