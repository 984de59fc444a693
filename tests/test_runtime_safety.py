"""The safety round's checks on the session stepped in-process: stalls, the drives' watchdog, per-channel frozen
sensors, tracking, the drive command's check, gains ramped, interaction from the first cycle, the safe state's
hold, the adaptation's deadline and range of motion, each against what it must stop."""

from __future__ import annotations

import numpy as np
import pytest
from test_runtime_session import _codes, _config, _cycles_until, _session, _walk, _walking_session

from cogait.adaptation.jezernik2004.coupling import angle_extremes
from cogait.devices.lokomat.runtime import GAIN_KEYS, LokomatRuntime
from cogait.runtime.session import (
    GAIN_RAMP_S,
    SATURATED_S,
    STALLED_STRIDES,
    AdaptationBounds,
    Session,
    State,
    StrideResult,
)
from cogait.runtime.supervisor import SENSOR_CYCLES, TRACKING_CYCLES
from cogait.units import RAD_PER_DEG


def _mid_stride(session, cycles=700):
    for _ in range(cycles):
        session.cycle()
    assert session.state is State.RUNNING


@pytest.mark.parametrize("silent_s", [0.05, 3.0])
def test_one_long_silence_brakes_in_the_cycle_after_it(silent_s):
    """LOOP_STALL: a single silence beyond 30 ms (a SIGSTOP) brakes in the first cycle after it, its length said."""
    session, _ = _walking_session()
    session.cycle(silent_s=0.025)  # this host's harmless stalls
    assert session.state is State.RUNNING
    session.cycle(silent_s=silent_s)
    assert session.state is State.BRAKED and session.device.braked
    fault = session.log.faults[-1]
    assert fault.code == "LOOP_STALL" and f"{silent_s * 1e3:.0f} ms" in fault.detail
    assert session.status_state() == "fault"


def test_a_stall_while_braked_is_no_fault():
    """LOOP_STALL matters only while the drives are on: a stalled loop with the brakes on has left nothing."""
    runtime = LokomatRuntime(_config())
    session = Session(runtime, None)
    session.cycle(silent_s=3.0)
    assert session.log.faults == []


def test_the_drives_watchdog_brakes_and_latches():
    """DRIVE_WATCHDOG: the drives' watchdog cut the torque -> braked in that cycle, latched until a reset."""
    session, _ = _walking_session()
    session.cycle(drives_tripped=True)
    assert session.state is State.BRAKED and _codes(session) == ["DRIVE_WATCHDOG"]
    session.start()
    assert session.state is State.BRAKED


@pytest.mark.parametrize(("quantity", "leg", "joint"), [("angle", 0, 1), ("angle", 1, 0), ("torque", 0, 1)])
def test_one_stuck_channel_is_frozen_within_three_cycles(quantity, leg, joint):
    """SENSOR_FROZEN: one channel repeating exactly while its reference moves -> the safe state in 3 cycles."""
    session, injector = _walking_session()
    _mid_stride(session)
    injector.inject("freeze", cycles=10_000, quantity=quantity, leg=leg, joint=joint)
    assert _cycles_until(session, State.SAFE_HOLD) <= SENSOR_CYCLES + 1
    fault = session.log.faults[0]
    assert fault.code == "SENSOR_FROZEN" and quantity in fault.detail
    assert ("right", "left")[leg] in fault.detail and ("hip", "knee")[joint] in fault.detail


def _screened(supervisor, cycles, offset_deg, joint=0):
    """Codes raised over ``cycles`` readings that sit ``offset_deg`` off a moving reference at ``joint``."""
    codes = []
    for k in range(cycles):
        reference = np.full((2, 2), 0.2) + 1e-3 * k
        angle = reference.copy()
        angle[1, joint] += offset_deg * RAD_PER_DEG
        torque = np.full((2, 2), 10.0) + 1e-3 * np.sin(k)
        codes += [f.code for f in supervisor.check_cycle(k * 1e-3, k, angle, torque, k, k, None, False, reference)]
    return codes


def test_a_dead_drive_is_a_tracking_error():
    """TRACKING_ERROR: the drives giving no current, the legs fall behind their reference beyond the limit and the
    walk reaches the safe state on it, before any other check."""
    session, injector = _walking_session("impedance")
    _mid_stride(session, 300)
    injector.inject("drive_loss", cycles=10_000, share=0.0)
    _cycles_until(session, State.SAFE_HOLD, limit=1000)
    assert _codes(session) == ["TRACKING_ERROR"]


def test_a_joint_off_its_reference_for_20_cycles_is_a_tracking_error():
    """TRACKING_ERROR: a joint 5.5 deg from the reference the drives follow for 20 cycles (hip limit 5 deg); 19 are
    ridden out, 4.5 deg are none, and the knee's limit is its own (6 deg)."""
    from cogait.runtime.faults import FaultLog
    from cogait.runtime.supervisor import SafetyLimits, Supervisor

    def supervisor():
        return Supervisor(SafetyLimits(), 1e-3, FaultLog())

    assert _screened(supervisor(), TRACKING_CYCLES - 1, 5.5) == []
    assert _screened(supervisor(), TRACKING_CYCLES, 5.5) == ["TRACKING_ERROR"]
    assert _screened(supervisor(), 200, 4.5) == []
    assert _screened(supervisor(), 200, 5.5, joint=1) == []
    assert _screened(supervisor(), 200, 6.5, joint=1) == ["TRACKING_ERROR"]


def _recording_writes(session):
    written = []
    write = session.device._device.write
    session.device._device.write = lambda command: (written.append(np.array(command)), write(command))
    return written


def test_a_nan_drive_command_never_reaches_the_drives():
    """DEVICE_ERROR: a NaN in the controller's command is refused before the drives and brakes in that cycle."""
    session, injector = _walking_session()
    written = _recording_writes(session)
    injector.inject("command_nan", cycles=1, leg=1, joint=0)
    session.cycle()
    assert session.state is State.BRAKED and _codes(session) == ["DEVICE_ERROR"]
    assert written == []


def test_an_oversized_drive_command_reaches_the_drives_at_their_limit_and_stops_the_walk():
    """A command 50 times too large reaches the drives at their limit only, and the walk stops on a high fault
    within 100 ms (the torque cap, or the command held at the limit)."""
    session, injector = _walking_session("direct")
    written = _recording_writes(session)
    injector.inject("command_scale", cycles=10_000, scale=50.0)
    k = _cycles_until(session, State.SAFE_HOLD, limit=200) if session.state is State.RUNNING else 0
    assert k <= round(SATURATED_S / session.dt)
    assert session.log.faults[0].kind.priority.name == "HIGH"
    assert np.max(np.abs(written)) <= session.device.current_limit_a.max()


def test_a_gain_moves_along_a_ramp_never_a_step():
    """A changed gain starts moving on the next cycle and reaches its value after GAIN_RAMP_S, linearly."""
    session, _ = _walking_session()
    runtime = session.device
    start = runtime.gain("gains.hip_stiffness")
    session.set_gain("gains.hip_stiffness", 321.0)
    cycles = round(GAIN_RAMP_S / session.dt)
    values = []
    for _ in range(cycles + 2):
        session.cycle()
        values.append(runtime.gain("gains.hip_stiffness"))
    steps = np.abs(np.diff([start, *values]))
    assert values[cycles - 2] != 321.0 and values[cycles - 1] == 321.0 and values[-1] == 321.0
    assert np.max(steps) <= abs(321.0 - start) / cycles * (1 + 1e-9)


def test_gains_the_drives_cannot_hold_are_outside_the_settable_range():
    """The settable ranges exclude the probe's hip stiffness 5000 and damping 0, and include every default."""
    runtime = LokomatRuntime(_config())
    _, _, _, low, high = GAIN_KEYS["gains.hip_stiffness"]
    assert high < 5000.0
    assert all(GAIN_KEYS[k][3] > 0.0 for k in GAIN_KEYS if "damping" in k or "kd" in k)
    for key, (_, _, _, low, high) in GAIN_KEYS.items():
        assert low <= runtime.gain(key) <= high, key


def test_the_first_stride_is_checked_for_interaction():
    """INTERACTION_TORQUE in the walk's first stride: measured against the controller model's torque."""
    session, injector = _session()
    assert session.stride == 0
    _mid_stride(session, 300)
    injector.inject("spike", cycles=300, joint=0, torque_nm=80.0)
    assert _cycles_until(session, State.COMPLIANT) <= 100
    assert "INTERACTION_TORQUE" in _codes(session)


def _braked_mid_stride():
    session, _ = _walking_session()
    _mid_stride(session)
    session.stop()
    _cycles_until(session, State.BRAKED)
    return session


def test_the_homing_is_checked_for_interaction_and_stops_on_it():
    """INTERACTION_TORQUE during the homing: measured against the model's gravity, it ends the move safely."""
    session = _braked_mid_stride()
    injector = session.device
    session.start()
    assert session.state is State.HOMING
    for _ in range(200):
        session.cycle()
    assert session.state is State.HOMING and session.log.faults == []
    injector.inject("spike", cycles=500, joint=0, torque_nm=80.0)
    assert _cycles_until(session, State.SAFE_HOLD) <= 100
    assert "INTERACTION_TORQUE" in _codes(session)


@pytest.mark.parametrize("cycles", [150, 700, 1300, 1800])
def test_the_safe_state_holds_the_posture_within_2_degrees(cycles):
    """The safe state's hold brings every joint to rest within 2 deg of where the stop found it, and keeps it there
    until the brakes; a knee swinging at full speed overshoots by at most 3 deg on its way to rest (the drives at
    their current limit: momentum, which no hold within the drives' reach removes)."""
    session, _ = _walking_session("direct")
    _mid_stride(session, cycles)
    session.emergency_stop("test")
    held = session.device.read()["angle"].copy()
    drift = []
    while session.state is not State.BRAKED:
        session.cycle()
        drift.append(np.max(np.abs(session.device.read()["angle"] - held)))
    drift = np.array(drift) / RAD_PER_DEG
    assert drift.max() <= 3.0
    assert drift[100:].max() <= 2.0, drift[100:].max()


def _overshoot_after_estop(cycles: int, against_the_motion: bool) -> np.ndarray:
    """Each joint's largest distance [deg] from where an e-stop after ``cycles`` found it, until the brakes; with
    ``against_the_motion`` the hold's command is replaced by the drives' full current against each joint's motion
    until that joint's velocity turns (the shortest stop the drives allow), the hold's own after."""
    session, _ = _walking_session("direct")
    _mid_stride(session, cycles)
    session.emergency_stop("test")
    device = session.device
    held = device.read()["angle"].copy()
    direction = np.sign(session.supervisor.velocity)
    turned = np.zeros(direction.shape, dtype=bool)
    own = device.hold

    def fastest(sensors, velocity, posture):
        command = own(sensors, velocity, posture)
        turned[:] |= np.sign(velocity) != direction
        return np.where(turned, command, -direction * device.current_limit_a)

    if against_the_motion:
        device.hold = fastest
    drift = []
    while session.state is not State.BRAKED:
        session.cycle()
        drift.append(np.abs(device.read()["angle"] - held))
    return np.max(drift, axis=0) / RAD_PER_DEG


def test_the_fast_knees_overshoot_is_the_shortest_stop_the_drives_allow():
    """The hold's 2.95 deg for a knee caught at 194 deg/s is no more than the drives' full current against the motion
    gives (within 0.05 deg): no hold within the drives' 10 A meets 2 deg there; only a brake acting at once could."""
    hold = _overshoot_after_estop(700, against_the_motion=False)
    fastest = _overshoot_after_estop(700, against_the_motion=True)
    assert hold.max() > 2.0  # the case the safety round's goal misses
    assert hold.max() <= fastest.max() + 0.05, (hold, fastest)


def test_a_worker_that_never_answers_stalls_the_adaptation_within_three_strides():
    """ADAPTATION_STALLED: no answer for 2 strides -> adaptation off (the reference kept), the walk goes on."""
    session, injector = _walking_session()
    injector.inject("law_hang")
    stride, before = session.stride, session.params.copy()
    _walk(session, stride + 3)
    assert "ADAPTATION_STALLED" in _codes(session) and not session.adaptation_enabled
    assert session.log.faults[-1].cycle <= session.cycle_count
    stalled = next(f for f in session.log.faults if f.code == "ADAPTATION_STALLED")
    assert f"after {STALLED_STRIDES} more strides" in stalled.detail
    np.testing.assert_array_equal(session.params, before)
    assert session.state is State.RUNNING


def test_the_step_clip_keeps_the_reference_inside_the_range_of_motion():
    """A result beyond the law's range of motion, stepped and clipped, still leaves the reference inside it."""
    runtime = LokomatRuntime(_config())
    bounds = runtime.default_bounds()
    wide = AdaptationBounds(bounds.lower, bounds.upper, np.array([0.3, 0.3, 15 * RAD_PER_DEG] * 2))
    session = Session(runtime, None, bounds=wide)
    reaching = session.params + np.array([0.3, 0.0, -15 * RAD_PER_DEG, 0.0, 0.0, 0.0])  # a1 1.3, d1 -15 deg
    session._apply(StrideResult(0, reaching))
    hip_low, _, _, _ = runtime.config.adaptation_settings().bounds.range_of_motion_rad()
    extremes = angle_extremes(runtime.trial.table)
    assert reaching[0] * extremes[0] + reaching[2] < hip_low - 1 * RAD_PER_DEG
    assert session.params[0] * extremes[0] + session.params[2] >= hip_low - 1e-9
    assert "ADAPTATION_BOUND" in _codes(session)


def test_the_law_adapts_inside_the_bounds_the_page_shows():
    """Bounds set in the session reach the law: its fits stay inside a narrowed box (the config's box is wider)."""
    runtime = LokomatRuntime(_config("inverse"))
    bounds = runtime.default_bounds()
    narrow_upper = bounds.upper.copy()
    narrow_upper[0] = 1.01  # a1 at most 1.01 where the config allows 1.3
    narrowed = AdaptationBounds(bounds.lower, narrow_upper, bounds.max_step)
    _, law = runtime.make_adaptation("inverse", bounds=narrowed)
    assert law.settings.bounds.hip_a == (bounds.lower[0], 1.01)


def test_a_limit_is_raised_once_a_walk_however_often_the_joint_crosses_it():
    """ROM_EXCEEDED once: a knee that crosses its bound three times in the safe state's hold is one fault."""
    session, injector = _walking_session()
    for k in range(3):
        injector.inject("spike", start=injector._reads + 2 * k, cycles=1, joint=1, angle_deg=-60.0)
    for _ in range(10):
        session.cycle()
    assert _codes(session).count("ROM_EXCEEDED") == 1


def test_server_lost_is_a_latched_safe_state():
    """SERVER_LOST (raised by the loop from the server's heartbeat): the safe state, latched until a reset."""
    session, _ = _walking_session()
    session.raise_fault("SERVER_LOST", "no heartbeat for 1.0 s")
    assert session.state is State.SAFE_HOLD
    _cycles_until(session, State.BRAKED)
    session.start()
    assert session.state is State.BRAKED and session.status_state() == "fault"


def test_a_failed_recording_stops_the_walk_without_a_latch():
    """RECORDING_FAILED: a controlled stop (the hold, then the brakes), which a start may follow."""
    session, _ = _walking_session()
    session.raise_fault("RECORDING_FAILED", "OSError: [Errno 28] No space left on device")
    assert session.state is State.SAFE_HOLD
    _cycles_until(session, State.BRAKED)
    assert session.status_state() == "braked"
    session.start()
    assert session.state in (State.HOMING, State.RUNNING)


def test_tracking_is_not_checked_while_compliant():
    """The tracking check waits while the drives yield at a share of their gains (compliant mode)."""
    session, injector = _walking_session()
    injector.inject("spike", cycles=300, joint=0, torque_nm=80.0)
    _cycles_until(session, State.COMPLIANT)
    runs = session.supervisor._tracking_runs
    for _ in range(TRACKING_CYCLES * 3):
        session.cycle()
        assert not runs.any()


def test_tracking_waits_rejoin_s_after_a_spell_then_counts_again():
    """After a compliant spell the tracking check waits ``rejoin_s`` (the legs on their way back to the reference),
    then counts again: dead drives from the spell's end leave the legs behind, and the tracking error comes only
    once rejoin_s is over."""
    session, injector = _walking_session()
    injector.inject("spasm", cycles=300, hip_deg=28.6)
    _cycles_until(session, State.COMPLIANT)
    _cycles_until(session, State.RUNNING)
    rejoin = round(session.limits.rejoin_s / session.dt)
    for k in range(rejoin - 2):
        if k == rejoin - 200:  # the legs left behind in the window's last 0.2 s (5 deg in about 0.2 s)
            injector.inject("drive_loss", cycles=3000, share=0.0)
        session.cycle()
        assert not session.supervisor._tracking_runs.any()
    assert session.state is State.RUNNING, _codes(session)
    _cycles_until(session, State.SAFE_HOLD, limit=300)
    assert _codes(session)[1:] == ["TRACKING_ERROR"], _codes(session)


def test_a_compliant_command_gives_the_gains_back_exactly():
    """Compliant mode lowers the feedback gains for its own command only: the controller's gains after it are the
    same numbers as before (no drift over a spell's thousand cycles)."""
    session, _ = _walking_session()
    device = session.device._device
    gains = device.trial.controller.gains
    before = gains.copy()
    sensors = device.read()
    for _ in range(1000):
        device.command(sensors, share=0.3)
    assert np.array_equal(gains, before)


def test_a_homing_brings_back_a_joint_the_brakes_held_outside_the_range():
    """A knee braked 2 deg beyond the patient's range homes back into it without a fault; once walking, the range
    is the patient's again."""
    from cogait.devices.lokomat.channels import PLANT_STATE

    session = _braked_mid_stride()
    plant = session.device._device.device._plant
    low = session.limits.rom_rad()[1, 0]
    plant[1, 1, PLANT_STATE.ix.angle] = low - 2.0 * RAD_PER_DEG  # the left knee, hyperextended
    session.start()
    assert session.state is State.HOMING
    _cycles_until(session, State.RUNNING, limit=6000)
    assert session.log.faults == []
    np.testing.assert_array_equal(session.supervisor.range_of_motion[0][:, 1], low)
