"""The simulated Skywalker (cogait.devices.skywalker): its plant's physics, the stance under the seed's law, the
events, the paper geometry's failure, and `cogait skywalker simulate`'s contract."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from cogait.cli.main import main
from cogait.devices.skywalker.channels import CHANNELS, HEEL_STRIKE, PLANT, PLANT_STATE, STANCE
from cogait.devices.skywalker.config import Disturbance, SkywalkerConfig, pack
from cogait.devices.skywalker.metrics import contact_error, pulse_order, recovery_from_undisturbed, trial_metrics
from cogait.devices.skywalker.plant import substep
from cogait.devices.skywalker.simulate import simulate
from cogait.models import offset_link as ol
from cogait.models.link_point import point_position

R = CHANNELS.ix
QUIET = {"marker_noise_m": 0.0, "marker_rate_noise_m_s": 0.0}


@pytest.fixture(scope="module")
def on_plan():
    """One stance that starts on its plan (the heel at a heel-strike point 0.34 m ahead, the knee bent 25 deg,
    moving with the belt), no noise."""
    return simulate(SkywalkerConfig(strides=1, start_below_m=0.0, start_x_m=0.34, **QUIET))


def test_a_stance_that_starts_on_its_plan_tracks_it_within_a_millimetre(on_plan):
    """The heel's part of the stance (heel strike and stance phases) stays within 1 mm RMS of eq. (10)'s plan (the
    issue's goal), under the tuned gains."""
    rows = on_plan.rows
    heel = (rows[:, R.phase] == HEEL_STRIKE) | (rows[:, R.phase] == STANCE)
    error = contact_error(rows)[heel]
    assert heel.sum() > 300 and np.sqrt(np.mean(error ** 2)) <= 0.001


def test_the_substeps_shared_trig_is_the_models_points_and_dynamics():
    """The plant's substep and the controller build the heel's and the toe's positions and Jacobians, the leg's
    accelerations and eq. (9)'s Cartesian terms from the sines and cosines of q1 and q2 alone (angle addition,
    cogait.devices.skywalker.leg_trig): they equal link_point's, offset_link's and cartesian's, computed from the
    angles, at random states."""
    from cogait.devices.skywalker.leg_trig import cartesian_at, fixed_angles, kinematics
    from cogait.devices.skywalker.plant import _advance, _forces
    from cogait.models.cartesian import cartesian_dynamics
    from cogait.models.link_point import point_jacobian

    packed = pack(SkywalkerConfig())
    leg, heel, toe = packed.leg, packed.heel, packed.toe
    fixed = fixed_angles(leg, heel, toe)
    rng = np.random.default_rng(11)
    plant = packed.plant.copy()
    plant[PLANT.ix.knee_stop_stiffness] = 0.0  # the stop's torque apart: the dynamics alone
    for _ in range(50):
        q1, q2 = rng.uniform(-1.0, 1.0), rng.uniform(0.0, 1.5)
        qd1, qd2 = rng.normal(0.0, 3.0, 2)
        kin = kinematics(q1, q2, heel, toe, fixed)
        for point, pt in ((kin[4], heel), (kin[5], toe)):
            np.testing.assert_allclose(point[:2], point_position(q1, q2, pt), rtol=0, atol=1e-12)
            np.testing.assert_allclose(point[2:], point_jacobian(q1, q2, pt), rtol=0, atol=1e-12)
            # the controller's eq. (9) terms there (damped where the point nears its singularity, as from the angles)
            expected = np.array(cartesian_dynamics(q1, q2, qd1, qd2, leg, pt, 0.03, 0.03))
            got = np.array(cartesian_at(kin, point, pt, qd1, qd2, leg, fixed, 0.03, 0.03))
            np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9 * (np.abs(expected).max() + 1.0))
        state = PLANT_STATE.pack(hip=q1, knee=q2, hip_rate=qd1, knee_rate=qd2, cam=0.3, cam_rate=0.0,
                                 belt_position=0.0, belt_speed=1.0, cam_torque=0.0)
        at = _forces(state, kin, packed.contact, packed.profile, plant)
        hn, ht, tn, tt = rng.uniform(-200.0, 400.0, 4)  # made-up contact forces, mapped through J^T
        at = (at[0], hn, ht, at[3], tn, tt, *at[6:])
        out = np.empty_like(state)
        h, tau = 1e-3, np.array([2.0, -1.0])
        _advance(state, kin, at, fixed, h, 0.0, 1.0, tau[0], tau[1], leg, plant, out)
        jh, jt = np.reshape(point_jacobian(q1, q2, heel), (2, 2)), np.reshape(point_jacobian(q1, q2, toe), (2, 2))
        pushed = tau + jh.T @ [ht, hn] + jt.T @ [tt, tn]  # the level treadmill's forces: x tangential, z normal
        qdd = ol.forward_dynamics(q1, q2, qd1, qd2, pushed[0], pushed[1], leg)
        rates = out[[PLANT_STATE.ix.hip_rate, PLANT_STATE.ix.knee_rate]]
        np.testing.assert_allclose((rates - [qd1, qd2]) / h, qdd, rtol=1e-9, atol=1e-9)


def test_the_free_legs_energy_is_kept_by_the_plants_step():
    """With the treadmill far below (no contact) and the knee's stop taken away, the plant's semi-implicit Euler
    keeps the free leg's energy (offset_link.total_energy, an independent formula) within 0.2 % of its swing over
    2 s at the 0.25 ms substep: it is symplectic, so the error oscillates instead of drifting."""
    config = SkywalkerConfig(strides=1, **QUIET)
    packed = pack(config)
    plant = packed.plant.copy()
    plant[PLANT.ix.top_z] = -5.0  # the treadmill out of reach
    plant[PLANT.ix.knee_stop_stiffness] = plant[PLANT.ix.knee_stop_damping] = 0.0
    state = PLANT_STATE.pack(hip=-0.4, knee=0.6, hip_rate=0.0, knee_rate=0.0, cam=0.3, cam_rate=0.0,
                             belt_position=0.0, belt_speed=0.0, cam_torque=0.0)
    s = PLANT_STATE.ix
    energy = []
    for _ in range(8000):
        state = substep(state, 2.5e-4, 0.0, 0.0, 0.0, 0.0, packed.leg, packed.heel, packed.toe, packed.contact,
                        packed.profile, plant)
        energy.append(ol.total_energy(state[[s.hip, s.knee]], state[[s.hip_rate, s.knee_rate]], packed.leg))
    energy = np.array(energy)
    swing = np.ptp(energy) / (energy.max() - ol.total_energy(np.zeros(2), np.zeros(2), packed.leg))
    assert swing < 0.002


def test_the_heel_strikes_impact_converges_with_the_substep():
    """A heel landing 10 mm below its point (Fig. 9a's start): the heel's path with 4 substeps per period agrees
    with 32 substeps' within 0.5 mm, and the peak contact force within 10 %, without blowing up."""
    coarse = simulate(SkywalkerConfig(strides=1, start_below_m=0.01, **QUIET))
    fine = simulate(dataclasses.replace(SkywalkerConfig(strides=1, start_below_m=0.01, **QUIET), substeps=32))
    n = min(len(coarse.rows), len(fine.rows), 400)  # the heel's part of the stance
    a, b = coarse.rows[:n], fine.rows[:n]
    path = np.hypot(a[:, R.heel_x] - b[:, R.heel_x], a[:, R.heel_z] - b[:, R.heel_z])
    assert np.all(np.isfinite(coarse.rows[:n])) and path.max() < 5e-4
    assert coarse.rows[:n, R.heel_normal].max() == pytest.approx(fine.rows[:n, R.heel_normal].max(), rel=0.1)


def test_contact_events_fall_where_the_penetration_changes_sign(on_plan):
    """Each heel-strike (heel-lift) event lies in a period at whose start the heel was above (on) the belt and at
    whose end it was on (above) it: the heel's penetration below the treadmill changed sign that way."""
    rows = on_plan.rows
    depth = rows[:, R.surface_z] - rows[:, R.heel_z]
    t = rows[:, R.time]
    checked = 0
    for name, sign in (("heel_strike", 1.0), ("heel_lift", -1.0)):
        for when in on_plan.events.times(name):
            k = int(np.searchsorted(t, when))  # the row at the end of the event's period
            if 1 <= k < len(t):
                assert sign * depth[k - 1] <= 0.0 < sign * depth[k] or sign * depth[k] >= 0.0, (name, when)
                assert t[k - 1] <= when <= t[k]
                checked += 1
    assert checked >= 1


def test_the_recovery_after_a_pulse_is_measured_from_its_end():
    """A hip and knee pulse in stance: its recovery is the time from the pulse's end until the error stays under
    2 mm (or None when it never does); the error during the pulse exceeds 2 mm."""
    config = SkywalkerConfig(strides=1, start_below_m=0.0, disturbances=(Disturbance(1, 0.15, 8.0, 8.0, 0.05),),
                             **QUIET)
    run = simulate(config)
    metrics = trial_metrics(run)
    t = run.rows[:, R.time]
    during = (t > 0.15) & (t < 0.25)
    assert np.nanmax(contact_error(run.rows)[during]) > 0.002
    recovery = metrics["recoveries_s"][0]
    error = contact_error(run.rows)
    if recovery is None:  # then the error is over 2 mm somewhere after the pulse, until the stance's end
        after = (t > 0.2) & (run.rows[:, R.phase] != 0)
        assert np.nanmax(error[after]) > 0.002
    else:  # from the pulse's end plus the recovery to the stance's end the error stays under 2 mm (each row's
        # error is of the point at its period's start, a period before the row's time)
        start = t - config.period_s
        later = ((start >= 0.2 + recovery) & (run.rows[:, R.phase] != 0)
                 & (start < run.events.times("stance_end")[0]))
        assert np.nanmax(error[later]) <= 0.002


def test_the_recovery_from_the_undisturbed_trial_is_the_pulses_own():
    """Against the same trial without its pulses: a pulse of 0 N m has recovered at its end, and an 8 N m hip and
    4 N m knee pulse ending 0.45 s into the closed gait's second stance, which moves the foot more than 2 mm from
    the undisturbed one, is back within 2 mm of it in under 0.1 s and stays there, while its recovery against the
    plan waits more than 0.3 s, for the end of the stance's own transients (the toe's landing's, 6-9 mm, and the
    toe's at the treadmill's top, 2-3 mm), which the undisturbed trial has too."""
    def twins(hip, knee):
        config = SkywalkerConfig(strides=3, disturbances=(Disturbance(2, 0.4, hip, knee, 0.05),))
        run = simulate(config)
        return run, recovery_from_undisturbed(run, simulate(dataclasses.replace(config, disturbances=())), 0)

    _, nothing = twins(0.0, 0.0)
    assert nothing == 0.0
    run, own = twins(8.0, 4.0)
    assert own is not None and 0.0 < own < 0.1, own
    assert trial_metrics(run)["recoveries_s"][0] > 0.3


def test_a_later_pulse_is_measured_against_the_trial_with_the_earlier_ones():
    """Two such pulses in consecutive strides (given latest first): each is back within 0.1 s against the trial
    with only the pulses before it, which the CLI writes; against the trial with none, the second stride's pulse has
    moved the third stride's heel strike, and the third's pulse seems to take twice as long, or never to recover."""
    pulses = (Disturbance(3, 0.4, 8.0, 4.0, 0.05), Disturbance(2, 0.4, 8.0, 4.0, 0.05))
    config = SkywalkerConfig(strides=4, disturbances=pulses)
    run = simulate(config)
    assert pulse_order(run) == [1, 0]
    first_only = simulate(dataclasses.replace(config, disturbances=(pulses[1],)))
    none = simulate(dataclasses.replace(config, disturbances=()))
    assert recovery_from_undisturbed(run, none, 1) < 0.1
    assert recovery_from_undisturbed(run, first_only, 0) < 0.1
    against_none = recovery_from_undisturbed(run, none, 0)
    assert against_none is None or against_none > 2.0 * recovery_from_undisturbed(run, first_only, 0)


def test_the_paper_geometry_asks_the_treadmill_to_pull():
    """Table 2's numbers as printed: the least vertical force the law asks for is a pull (SEED-NOTES 002), and the
    stance misses its plan by centimetres."""
    run = simulate(SkywalkerConfig(strides=1, geometry="paper", gains="paper", **QUIET))
    metrics = trial_metrics(run)
    assert metrics["min_commanded_normal_force_n"] < 0.0 and metrics["stance_rms_error_m"] > 0.01


def test_the_cli_writes_the_contracts_keys(tmp_path):
    """`cogait skywalker simulate --json`: every key of the issue's contract and, with a disturbance, the recovery
    from the undisturbed trial; the events per stride with their names, cogait_version, git_commit and config."""
    out = tmp_path / "sim.json"
    assert main(["skywalker", "simulate", "--strides", "1", "--disturbance", "stride=1,t=0.2,hip=5,knee=5,dur=0.05",
                 "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    for key in ("stance_rms_error_m", "stance_max_error_m", "recovery_s", "heel_strike_peak_force_n",
                "min_swing_clearance_m", "min_commanded_normal_force_n", "events", "strides", "simulated_s",
                "wall_s", "compile_s", "cogait_version", "git_commit", "config", "recoveries_from_undisturbed_s",
                "recovery_from_undisturbed_s"):
        assert key in data, key
    assert {"heel_strike", "toe_off", "stance_end", "cam_raised"} <= set(data["events"][0])
    assert data["config"]["disturbances"][0]["hip_nm"] == 5.0


def test_each_stride_starts_at_its_own_heel_strike():
    """A stride starts at the refined time of the heel strike that ends the one before, so each stride's events
    open with that strike; its stance's planned end falls inside it, and a cam raise, where one completes before
    the heel lands, after that."""
    run = simulate(SkywalkerConfig(strides=3, **QUIET))
    events = trial_metrics(run)["events"]
    assert run.completed and len(events) == 3
    for stride in events[1:]:
        assert stride["heel_strike"][0] == stride["start_s"]
    for stride in events:
        assert len(stride["stance_end"]) == 1
        assert all(raised > stride["stance_end"][0] for raised in stride["cam_raised"])


def test_dump_config_runs_again_as_the_same_config(tmp_path, capsys):
    """--dump-config's TOML, given back with --config, resolves to the same SkywalkerConfig."""
    from cogait.cli.skywalker_simulate import build_config, register  # noqa: F401
    assert main(["skywalker", "simulate", "--strides", "3", "--gains", "paper", "--dump-config"]) == 0
    toml = tmp_path / "s.toml"
    toml.write_text(capsys.readouterr().out)
    out = tmp_path / "again.json"
    assert main(["skywalker", "simulate", "--config", str(toml), "--strides", "1", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["config"]["gains"] == "paper"


@pytest.mark.parametrize("argv", [
    ["--disturbance", "stride=1,t=0.2,hip=5"], ["--disturbance", "stride=one,t=0.2,hip=5,knee=5,dur=0.05"],
    ["--disturbance", "stride=1,t=0.2,hip=500,knee=5,dur=0.05"], ["--gains", "stiff"], ["--legs", "3"],
    ["--strides", "0"], ["--set", "hardware.treadmill_mass_kg=-1"], ["--set", "camera.fps_hz=0"]])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, argv):
    """A malformed or out-of-range option: exit 2, one line on stderr naming it, no JSON written."""
    out = tmp_path / "sim.json"
    assert main(["skywalker", "simulate", *argv, "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and not out.exists()


def test_the_heel_and_toe_channels_are_the_models_points(on_plan):
    """The recorded heel and toe are the model's points at the recorded angles (link_point, independently)."""
    rows = on_plan.rows[::50]
    for row in rows:
        assert point_position(row[R.hip], row[R.knee], on_plan.packed.heel) == pytest.approx(
            (row[R.heel_x], row[R.heel_z]), abs=1e-12)


def test_the_device_reports_the_torque_its_cam_drive_gave():
    """The Device's cam_torque sensor is what its drive gave over the last period: the trial's holding torque at
    the start, 0 while disabled (whatever was commanded) and while braked, the command once enabled. The load
    observer reading it sees no push on a disabled drive's treadmill, where taking the command for the drive's
    torque would read a push of hundreds of newtons that is not there."""
    from cogait.devices.skywalker.cam import drop
    from cogait.devices.skywalker.channels import COMMAND, CONTROLLER_STATE
    from cogait.devices.skywalker.controller import observe_load
    from cogait.devices.skywalker.device import SimulatedSkywalker

    device = SimulatedSkywalker(SkywalkerConfig(**QUIET))
    packed = device.packed
    assert device.read_sensors()["cam_torque"][0] < 0.0  # holding the 40 kg treadmill on its flank
    before = device.read_sensors()
    command = COMMAND.zeros(1)
    command[0, COMMAND.ix.cam_torque] = -400.0
    device.write_command(command)
    device.step()
    readings = device.read_sensors()
    assert readings["cam_torque"][0] == 0.0
    _, f1, f2 = drop(readings["cam"][0], packed.profile)

    def seen(torque):
        cs = CONTROLLER_STATE.zeros()
        cs[CONTROLLER_STATE.ix.last_cam_rate] = before["cam_rate"][0]
        return observe_load(cs, readings["cam"][0], readings["cam_rate"][0], f1, f2, packed.controller, torque)

    assert seen(readings["cam_torque"][0]) < 5.0 and seen(-400.0) > 300.0
    device.enable()
    device.write_command(command)
    device.step()
    assert device.read_sensors()["cam_torque"][0] == -400.0
    device.brake()
    device.step()
    assert device.read_sensors()["cam_torque"][0] == 0.0


@pytest.mark.parametrize("seed, strides", [(0, 3), (7, 5)])
def test_the_device_driven_period_by_period_is_the_compiled_loop(seed, strides):
    """SimulatedSkywalker (the Device a runtime drives) under the same controller, read -> control -> write ->
    step, is the compiled loop to the last bit with the marker's noise on and a torque pulse in the second stride:
    the marker it reads (noise included), the treadmill's encoders and the strides' starts, also in the draw that
    stumbles (seed 7: a toe bounce and a heel re-strike late in a stance, where a rule that armed on the controller's
    stance end in the loop and on the toe's leaving in the Device cut a stride apart). It satisfies the Device
    protocol and names every sensor field."""
    from cogait.devices.base import Device
    from cogait.devices.skywalker.channels import COMMAND, SENSORS
    from cogait.devices.skywalker.controller import control
    from cogait.devices.skywalker.device import SimulatedSkywalker
    from cogait.devices.skywalker.simulate import initial_state

    config = SkywalkerConfig(strides=strides, seed=seed, disturbances=(
        Disturbance(stride=2, t_s=0.2, hip_nm=8.0, knee_nm=4.0, duration_s=0.05),))
    run = simulate(config)
    device = SimulatedSkywalker(config)
    assert isinstance(device, Device)
    p = device.packed
    _, cs = initial_state(config, p)
    device.enable()
    seen, encoders = [], []
    for k in range(len(run.rows)):
        reading = device.read_sensors()
        assert set(SENSORS.names) <= set(reading)
        sensors = np.array([reading[name][0] for name in SENSORS.names])
        seen.append(sensors[[SENSORS.ix.heel_x, SENSORS.ix.heel_z]])
        out = control(k * config.period_s, sensors, cs, p.controller, p.leg, p.heel, p.toe, p.profile)
        device.write_command(COMMAND.pack(cam_torque=out[0], belt_speed=out[1])[None, :])
        device.step()
        after = device.read_sensors()
        encoders.append((after["cam"][0], after["belt_speed"][0]))
    np.testing.assert_array_equal(np.array(seen), run.rows[:, [R.heel_x_seen, R.heel_z_seen]])
    np.testing.assert_array_equal(np.array(encoders), run.rows[:, [R.cam, R.belt_speed]])
    np.testing.assert_array_equal(device.stride_starts[0][:strides], run.stride_starts)
    assert np.any(run.rows[:, R.hip_disturbance] != 0.0)  # the pulse pushed (its rows', so the Device's too)
    noise = np.array(seen)[1:] - run.rows[:-1, [R.heel_x, R.heel_z]]  # read at a period's start: the last's end
    assert 0.5 * config.marker_noise_m < noise.std() < 2.0 * config.marker_noise_m  # the stated noise, not none
    assert device.events()[0].times("heel_lift").size == run.events.times("heel_lift").size


@pytest.mark.parametrize("left_start_s", [None, 0.334, 1.1])
def test_the_devices_left_side_walks_its_own_trial_half_a_stride_later(left_start_s):
    """With two legs, the Device's left side holds still (at rest, its commands ignored) until its start, half a
    planned stride by default, and then walks the trial of seed + 1 on its own clock: started there
    (initial_state's start_s), its controller drives it along the compiled loop's trial shifted by its start, to
    rounding (the clocks' sums differ in their last bits; the controller's deadlines allow for that), its first
    stride with a torque pulse and its first camera frame at its start, and the second stride's start; the right
    side is the loop's seed to the last bit."""
    from cogait.devices.skywalker.channels import COMMAND, SENSORS
    from cogait.devices.skywalker.controller import control
    from cogait.devices.skywalker.device import SimulatedSkywalker
    from cogait.devices.skywalker.simulate import initial_state

    config = SkywalkerConfig(strides=2, seed=3, disturbances=(
        Disturbance(stride=1, t_s=0.3, hip_nm=8.0, knee_nm=4.0, duration_s=0.05),))
    right, left = simulate(config), simulate(dataclasses.replace(config, seed=4))
    device = SimulatedSkywalker(config, legs=2, left_start_s=left_start_s)
    dt, p = config.period_s, device.packed
    start = device.start_s[1]
    wanted = 0.5 * config.planned_stride_s if left_start_s is None else left_start_s
    assert device.start_s[0] == 0.0 and start == pytest.approx(wanted, abs=0.5 * dt)
    wait = int(round(start / dt))
    cs = [initial_state(config, p, s)[1] for s in device.start_s]
    device.enable()
    seen = [[], []]
    first = device.read_sensors()
    for name in ("heel_vx", "cam_rate", "belt_speed", "cam_torque"):
        assert first[name][1] == 0.0, name  # held: at rest, its drive giving nothing
    for k in range(wait + len(left.rows)):
        reading = device.read_sensors()
        command = COMMAND.zeros(2)
        for side in (0, 1):
            if not device.started()[side]:
                command[side] = 1e3  # ignored: the leg is held
                continue
            sensors = np.array([reading[name][side] for name in SENSORS.names])
            seen[side].append(sensors[[SENSORS.ix.heel_x, SENSORS.ix.heel_z]])
            out = control(k * dt, sensors, cs[side], p.controller, p.leg, p.heel, p.toe, p.profile)
            command[side] = COMMAND.pack(cam_torque=out[0], belt_speed=out[1])
        device.write_command(command)
        device.step()
        if k == wait - 1:
            held = device.read_sensors()
            for name in ("heel_x", "heel_z", "cam"):
                assert held[name][1] == first[name][1], name  # the left leg held where it started
            assert np.isnan(held["camera_t"][1])  # its camera not yet started
        if k == wait + 60:  # the camera's latency (50 ms) after its first frame, before its second's
            assert device.read_sensors()["camera_t"][1] == pytest.approx(start)  # its first frame, at its start
    n = min(len(right.rows), len(seen[0]))
    np.testing.assert_array_equal(np.array(seen[0])[:n], right.rows[:n, [R.heel_x_seen, R.heel_z_seen]])
    # to the second stride's start: a landing's heel chatter after it turns the clocks' last bits into
    # milliseconds of a bounce, as any difference in rounding would
    m = int(np.searchsorted(left.rows[:, R.time], left.stride_starts[1]))
    np.testing.assert_allclose(np.array(seen[1])[:m], left.rows[:m, [R.heel_x_seen, R.heel_z_seen]], atol=1e-9)
    np.testing.assert_allclose(device.stride_starts[1][:2], left.stride_starts + start, atol=1e-9)
    assert np.any(left.rows[:m, R.hip_disturbance] != 0.0)  # the pulse fell in the compared stride


def test_a_held_sides_command_is_not_kept_for_its_start():
    """A command written to the Device's left side while it is held is dropped, not kept: a runtime that writes no
    new command at the side's first period drives it with nothing (its cam drive reads 0 after that period)."""
    from cogait.devices.skywalker.channels import COMMAND
    from cogait.devices.skywalker.device import SimulatedSkywalker

    device = SimulatedSkywalker(SkywalkerConfig(**QUIET), legs=2, left_start_s=0.005)
    device.enable()
    for _ in range(5):
        device.write_command(np.full((2, COMMAND.size), -300.0))
        device.step()
    assert device.started()[1]
    device.step()  # the left's first period, no new command written
    assert device.read_sensors()["cam_torque"][1] == 0.0


def test_the_cli_writes_the_trials_figures(tmp_path):
    """`--figures DIR` writes the path (Fig. 9-like), the time series, the stick figures and the seed's Fig. 9 pair
    (no disturbance / three pulses) as PNGs."""
    folder = tmp_path / "figs"
    assert main(["skywalker", "simulate", "--strides", "1", "--figures", str(folder)]) == 0
    names = sorted(p.name for p in folder.glob("*.png"))
    assert names == ["skywalker_fig9.png", "skywalker_path.png", "skywalker_stick.png", "skywalker_time_series.png"]
    assert all((folder / n).stat().st_size > 20_000 for n in names)


def test_fig9s_pair_is_the_first_stance_quiet_and_the_second_pushed_three_times():
    """Fig. 9's trials: (a) the config's first stride with none of its disturbances, (b) its second stride (from
    that heel strike on) with the three pulses inside the stance (each ending at least 0.15 s before the planned
    toe-off), which push only (b)."""
    from cogait.devices.skywalker.config import STANCES
    from cogait.devices.skywalker.fig9 import PULSE_S, PULSE_TIMES_S, fig9_runs

    config = SkywalkerConfig(disturbances=(Disturbance(stride=1, t_s=0.1, hip_nm=20.0, knee_nm=0.0,
                                                       duration_s=0.1),))
    quiet, pushed = fig9_runs(config)
    assert quiet.config.strides == 1 and quiet.config.disturbances == ()
    assert [(d.stride, d.t_s) for d in pushed.config.disturbances] == [(2, t) for t in PULSE_TIMES_S]
    start = pushed.stride_starts[0]
    assert start > 1.0 and pushed.rows[0, R.time] > start and np.all(pushed.events.rows[:, 1] >= start)
    assert max(PULSE_TIMES_S) + PULSE_S + 0.15 <= STANCES["default"].stance_s
    assert not quiet.rows[:, R.hip_disturbance].any()
    assert (pushed.rows[:, R.hip_disturbance] != 0.0).sum() == pytest.approx(
        len(PULSE_TIMES_S) * PULSE_S / config.period_s, abs=3)


def test_the_run_saves_its_named_channels_and_events(on_plan, tmp_path):
    """Run.save writes the rows with each channel's name and unit and the events; loaded back they are equal."""
    path = tmp_path / "run.npz"
    on_plan.save(path)
    data = np.load(path)
    assert list(data["channels"]) == list(CHANNELS.names) and list(data["units"]) == list(CHANNELS.units)
    np.testing.assert_array_equal(data["rows"], on_plan.rows)
    np.testing.assert_array_equal(data["events"], on_plan.events.rows)
    assert on_plan.to_json()["stance_rms_error_m"] == trial_metrics(on_plan)["stance_rms_error_m"]


def test_two_legs_walk_the_same_trial_half_a_stride_apart(tmp_path):
    """--legs 2: both sides in `legs`, the left's events the right's clock plus half a planned stride."""
    out = tmp_path / "two.json"
    assert main(["skywalker", "simulate", "--strides", "1", "--legs", "2", "--json", str(out)]) == 0
    right, left = json.loads(out.read_text())["legs"]
    offset = left["time_offset_s"]
    assert (right["side"], left["side"]) == ("right", "left") and offset > 0
    assert left["events"][0]["start_s"] == pytest.approx(offset)
    assert left["events"][0]["stance_end"][0] == pytest.approx(right["events"][0]["stance_end"][0] + offset)
