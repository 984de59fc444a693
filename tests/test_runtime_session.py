"""The real-time session (cogait.runtime.session) stepped in-process: the offline trial reproduced, and one test per
fault code that injects the fault and checks the safe state (or the action) and the time to reach it."""

from __future__ import annotations

import numpy as np
import pytest

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams
from cogait.devices.lokomat import LokomatConfig, simulate
from cogait.devices.lokomat.channels import PLANT_STATE
from cogait.devices.lokomat.runtime import LokomatRuntime
from cogait.devices.lokomat.trial import CHANNELS, DeviceBackend
from cogait.gait.minimum_jerk import MinimumJerkMove
from cogait.patient.virtual_patient import VirtualPatient
from cogait.runtime.faults import CODES, Action
from cogait.runtime.injector import FaultInjector, FaultyWorker
from cogait.runtime.session import HOMING, AdaptationBounds, InlineAdaptation, Session, State, StrideResult
from cogait.runtime.supervisor import DEADLINE_CYCLES, SENSOR_CYCLES, SafetyLimits
from cogait.units import RAD_PER_DEG

FIG5 = TrajectoryParams.from_degrees(a1=1.05, c1=1.0, d1=-4.0, a2=0.95, c2=1.0, d2=-4.0)
BASELINE = 2


def _config(algorithm="impedance", strides=12):
    return LokomatConfig(algorithm=algorithm, strides=strides, baseline_strides=BASELINE,
                         patient=VirtualPatient(desired=FIG5, onset_stride=BASELINE))


def _session(algorithm="impedance", bounds=None, limits=None):
    runtime = LokomatRuntime(_config(algorithm))
    injector = FaultInjector(runtime)
    worker = FaultyWorker(InlineAdaptation.for_device(runtime, algorithm), injector)
    session = Session(injector, worker, limits=limits, bounds=bounds)
    session.start()
    return session, injector


def _walk(session, strides):
    while session.stride < strides:
        session.cycle()
        assert session.state is State.RUNNING, [f.to_dict() for f in session.log.faults]


def _cycles_until(session, state, limit=5000):
    """Cycles run until the session is in ``state`` (counting the one that got it there)."""
    for k in range(1, limit + 1):
        session.cycle()
        if session.state is state:
            return k
    raise AssertionError(f"not {state} after {limit} cycles: {session.state}")


def _codes(session):
    return [f.code for f in session.log.faults]


def test_session_with_an_inline_worker_is_the_offline_trial():
    """Stepped cycle by cycle with the law answering at once, the session's references are the offline trial's."""
    config = _config("impedance", strides=8)
    offline = simulate(config, backend=DeviceBackend)
    session, _ = _session("impedance")
    _walk(session, 7)
    np.testing.assert_allclose(session.params, offline.params[7], rtol=1e-12, atol=0)
    assert not np.array_equal(session.params, offline.params[0])  # it adapted
    assert session.log.faults == []


def _walking_session(algorithm="impedance", **kwargs):
    session, injector = _session(algorithm, **kwargs)
    _walk(session, BASELINE + 1)
    return session, injector


def _assert_safe_state(session, code, cycles_to_hold, expected_cycles):
    """``code`` raised and latched; the hold reached within ``expected_cycles``; then braked after the compliant
    hold, with the status saying 'fault' (or 'estop')."""
    assert code in _codes(session)
    assert cycles_to_hold <= expected_cycles, (code, cycles_to_hold)
    hold_cycles = round(session.limits.compliant_hold_s / session.dt)
    assert _cycles_until(session, State.BRAKED) <= hold_cycles + 1
    assert session.device.braked
    assert session.status_state() == ("estop" if code == "ESTOP" else "fault")
    fault = next(f for f in session.log.faults if f.code == code)
    assert fault.kind.action is Action.SAFE_STATE and fault.to_dict()["priority"] == "high"


def test_estop_reaches_the_safe_state_within_two_cycles_and_latches():
    """ESTOP: the next cycle holds compliantly, then the drives brake; start is refused until reset."""
    session, _ = _walking_session()
    for _ in range(700):  # mid-stride
        session.cycle()
    session.emergency_stop("test")
    k = _cycles_until(session, State.SAFE_HOLD) if session.state is not State.SAFE_HOLD else 0
    _assert_safe_state(session, "ESTOP", k, 2)
    session.start()
    assert session.state is State.BRAKED  # latched
    assert session.reset() and session.state is State.STOPPED and session.status_state() == "stopped"
    session.start()  # the brakes held the legs mid-stride: homing first
    assert session.state is State.HOMING
    _cycles_until(session, State.RUNNING)


@pytest.mark.parametrize(("code", "kind", "options"), [
    ("SENSOR_STALE", "drop", {}),
    ("SENSOR_STALE", "delay", {"lag": 5}),
    ("SENSOR_FROZEN", "freeze", {}),
    ("SENSOR_NAN", "nan", {"joint": 1}),
    ("SENSOR_RANGE", "spike", {"torque_nm": 1000.0}),
])
def test_a_sensor_fault_for_three_cycles_reaches_the_safe_state(code, kind, options):
    """A sensor stale, frozen, non-finite or out of range: the safe state on its third bad cycle."""
    session, injector = _walking_session()
    injector.inject(kind, cycles=50, **options)
    _assert_safe_state(session, code, _cycles_until(session, State.SAFE_HOLD), SENSOR_CYCLES)


def test_a_sensor_fault_for_two_cycles_is_ridden_out():
    """Two bad cycles in a row do not stop the session (the watchdog wants three)."""
    session, injector = _walking_session()
    injector.inject("nan", cycles=SENSOR_CYCLES - 1)
    for _ in range(200):
        session.cycle()
    assert session.state is State.RUNNING and session.log.faults == []


@pytest.mark.parametrize(("code", "options"), [
    ("ROM_EXCEEDED", {"joint": 1, "angle_deg": -60.0}),
    ("VELOCITY_LIMIT", {"joint": 0, "angle_deg": 8.0}),
    ("TORQUE_LIMIT", {"joint": 0, "torque_nm": 250.0}),
])
def test_a_limit_breached_reaches_the_safe_state_at_once(code, options):
    """Range of motion, velocity cap, torque cap: the safe state on the cycle that sees the breach."""
    session, injector = _walking_session()
    injector.inject("spike", cycles=1, **options)
    _assert_safe_state(session, code, _cycles_until(session, State.SAFE_HOLD), 1)


def test_a_short_spasm_makes_the_session_compliant_then_it_walks_on():
    """INTERACTION_TORQUE: a push of about 75 N m for 0.3 s -> compliant within 0.2 s (the patient's pull rises
    as the legs give way), running again after the spell."""
    session, injector = _walking_session()
    injector.inject("spasm", cycles=300, hip_deg=28.6)
    assert _cycles_until(session, State.COMPLIANT) <= 200
    assert "INTERACTION_TORQUE" in _codes(session)
    assert CODES["INTERACTION_TORQUE"].priority.name == "MEDIUM"
    assert _cycles_until(session, State.RUNNING) <= round(2 * session.limits.interaction_hold_s / session.dt)
    assert not session.supervisor.latched


@pytest.mark.parametrize(("algorithm", "phase"), [("impedance", 0.0), ("impedance", 0.25), ("impedance", 0.5),
                                                   ("impedance", 0.75), ("direct", 0.25), ("direct", 0.75)])
def test_after_a_spasm_the_walk_goes_on_at_each_phase(algorithm, phase):
    """A real push (the patient's hips pulling 0.5 rad off their gait for 0.3 s, about 75 N m) at any phase of the
    stride, under the impedance or PD: compliant, then the walk runs on for three more seconds with no other fault.
    Compliant mode lowers the feedback gains and keeps the model's feedforward, the gains ramp back over rejoin_s,
    and the tracking check waits as long (a share of the whole command, at once back to all of it, latched PERSISTS
    or a tracking error at 8 of 8 phases; the PD's gains back at once, PERSISTS at these two and two more)."""
    session, injector = _walking_session(algorithm)
    for _ in range(round(phase * session._last_n)):  # the last stride's samples
        session.cycle()
    injector.inject("spasm", cycles=300, hip_deg=28.6)
    _cycles_until(session, State.COMPLIANT)
    _cycles_until(session, State.RUNNING)
    for _ in range(3000):
        session.cycle()
    assert session.state is State.RUNNING and _codes(session) == ["INTERACTION_TORQUE"], _codes(session)


def test_under_pd_the_feedback_comes_back_along_a_ramp_over_rejoin_s():
    """After a spell under PD the drives' feedback share rises from the spell's to whole, smoothly and without a
    step, over rejoin_s; then the whole command again. Under the impedance the gains are whole at once."""
    assert not _walking_session()[0].device.rejoins_gradually
    assert _walking_session("direct")[0].device.rejoins_gradually
    session, injector = _walking_session("direct")
    shares = []
    own = session.device.command

    def command(sensors, share=1.0):
        shares.append(share)
        return own(sensors, share=share)

    session.device.command = command
    injector.inject("spasm", cycles=300, hip_deg=28.6)
    _cycles_until(session, State.COMPLIANT)
    _cycles_until(session, State.RUNNING)
    shares.clear()
    rejoin = round(session.limits.rejoin_s / session.dt)
    for _ in range(rejoin + 5):
        session.cycle()
    ramp = np.array(shares[:rejoin - 1])
    assert session.device.compliant_share < ramp[0] < 0.31 and np.all(np.diff(ramp) > 0.0)
    assert np.max(np.diff(ramp)) < 2.0 * (1.0 - session.device.compliant_share) / rejoin  # 15/8 at mid-ramp
    assert ramp[-1] > 0.99 and shares[-5:] == [1.0] * 5


@pytest.mark.parametrize(("algorithm", "most_cycles"), [("impedance", 5), ("direct", 200)])
def test_a_push_that_outlasts_the_spell_persists_at_the_spell_s_end(algorithm, most_cycles):
    """INTERACTION_PERSISTS within a few cycles of the spell's end (under PD, whose gains ramp back, within 0.2 s,
    as the drives stiffen against the push): the interaction is measured through the spell (its excess ignored while
    compliant), so it does not rise from zero again after it (it took ~20 cycles, and a tracking error came first)."""
    session, injector = _walking_session(algorithm)
    injector.inject("spasm", cycles=3000, hip_deg=28.6)
    _cycles_until(session, State.COMPLIANT)
    _cycles_until(session, State.RUNNING)
    assert _cycles_until(session, State.SAFE_HOLD) <= most_cycles
    assert _codes(session) == ["INTERACTION_TORQUE", "INTERACTION_PERSISTS"]


def test_a_stride_with_a_spell_is_not_the_usual_one():
    """A stride in which the drives gave way, or which began while they did, neither becomes the torque the next
    stride's interaction is measured against nor goes to the law (the usual torque and the reference stay as they
    were); the first stride walked whole after the spell does both again."""
    session, injector = _walking_session()
    for _ in range(round(0.8 * session._last_n)):  # the stride's heel strike falls in the spell
        session.cycle()
    usual = session._last_profile
    injector.inject("spasm", cycles=300, hip_deg=28.6)
    _cycles_until(session, State.COMPLIANT)
    params, stride = session.params.copy(), session.stride

    def walk_to(end_of: int) -> None:
        for _ in range(6000):
            if session.stride > end_of:
                return
            session.cycle()
        raise AssertionError(f"stride {end_of} did not end: {session.state}, {_codes(session)}")

    walk_to(stride)
    assert session.state is State.COMPLIANT  # the next stride begins in the spell
    assert session._last_profile is usual and np.array_equal(session.params, params)
    walk_to(stride + 1)
    assert session._last_profile is usual and np.array_equal(session.params, params)
    walk_to(stride + 2)
    assert session._last_profile is not usual and not np.array_equal(session.params, params)
    assert _codes(session) == ["INTERACTION_TORQUE"]


def test_a_lasting_spasm_goes_from_compliant_to_the_safe_state():
    """INTERACTION_PERSISTS: still above the limit when the compliant spell ends -> the safe state within 0.1 s (the
    tracking limit widened: the impedance yields 11 deg to this push, which is otherwise a TRACKING_ERROR first)."""
    session, injector = _walking_session(limits=SafetyLimits(tracking_limit_deg=(30.0, 30.0)))
    injector.inject("spike", cycles=5000, joint=0, torque_nm=80.0)
    _cycles_until(session, State.COMPLIANT)
    _cycles_until(session, State.RUNNING)
    _assert_safe_state(session, "INTERACTION_PERSISTS", _cycles_until(session, State.SAFE_HOLD), 100)


def test_a_device_error_brakes_at_once():
    """DEVICE_ERROR: an exception from the device's sensors -> braked in the same cycle, latched."""
    session, injector = _walking_session()
    injector.inject("device_error", cycles=1)
    session.cycle()
    assert session.state is State.BRAKED and "DEVICE_ERROR" in _codes(session)
    assert session.status_state() == "fault"


def test_missed_deadlines_in_a_row_reach_the_safe_state():
    """LOOP_DEADLINE: 10 late cycles in a row -> safe state on the tenth; fewer are counted, not acted on."""
    session, _ = _walking_session()
    for _ in range(DEADLINE_CYCLES - 1):
        session.cycle(late=True)
    session.cycle(late=False)
    assert session.state is State.RUNNING
    k = 0
    for k in range(1, DEADLINE_CYCLES + 1):  # noqa: B007 - k is the count
        session.cycle(late=True)
        if session.state is State.SAFE_HOLD:
            break
    _assert_safe_state(session, "LOOP_DEADLINE", k, DEADLINE_CYCLES)


def test_an_error_in_the_law_stops_the_adaptation_and_the_walk_goes_on():
    """ADAPTATION_ERROR: the law raises -> adaptation off, the reference kept, the session still running."""
    session, injector = _walking_session()
    injector.inject("law_error")
    before = session.params.copy()
    stride = session.stride
    _walk(session, stride + 2)
    assert "ADAPTATION_ERROR" in _codes(session) and not session.adaptation_enabled
    np.testing.assert_array_equal(session.params, before)
    assert session.status_state() == "running"


def test_adaptation_is_clipped_to_the_therapists_step():
    """ADAPTATION_BOUND: a step larger than allowed per stride is clipped to it, and said."""
    runtime_bounds = LokomatRuntime(_config()).default_bounds()
    tiny = AdaptationBounds(runtime_bounds.lower, runtime_bounds.upper, np.full(6, 1e-5))
    session, _ = _session(bounds=tiny)
    before = session.params.copy()
    _walk(session, BASELINE + 2)
    assert "ADAPTATION_BOUND" in _codes(session)
    assert np.max(np.abs(session.params - before)) <= 2e-5 + 1e-15


def test_a_result_two_strides_late_is_said_and_still_bounded():
    """ADAPTATION_LATE: a result for a stride two or more back is applied from the next stride, with a low fault."""

    class SlowWorker:
        def __init__(self):
            self.held = []

        def submit(self, stride, duration_s, profile, params):
            self.held.append(StrideResult(stride, params * np.array([1.001, 1, 1, 1, 1, 1])))

        def result(self):
            return self.held.pop(0) if len(self.held) > 2 else None

    runtime = LokomatRuntime(_config())
    session = Session(runtime, SlowWorker())
    session.start()
    _walk(session, 5)
    assert "ADAPTATION_LATE" in _codes(session)
    assert CODES["ADAPTATION_LATE"].priority.name == "LOW"


def test_every_fault_code_is_tested():
    """Each fault code of the table is asserted (or parametrized into an assertion) in the runtime's tests: its
    string stands in an assert statement, an _assert helper's call or a parametrize list, not merely anywhere."""
    import ast
    from pathlib import Path

    asserted = set()
    for name in ("test_runtime_session.py", "test_runtime_safety.py", "test_runtime_watchdogs.py",
                 "test_recorder.py"):
        tree = ast.parse((Path(__file__).parent / name).read_text())
        for node in ast.walk(tree):
            called = getattr(node.func, "attr", getattr(node.func, "id", "")) if isinstance(node, ast.Call) else ""
            if isinstance(node, ast.Assert) or called == "parametrize" or called.startswith("_assert"):
                asserted |= {n.value for n in ast.walk(node) if isinstance(n, ast.Constant)
                             and isinstance(n.value, str)}
    assert sorted(code for code in CODES if code not in asserted) == []


def test_a_controlled_stop_holds_brakes_and_walks_again():
    """stop: the compliant hold, then the brakes, no fault; start walks again without a reset."""
    session, _ = _walking_session()
    session.stop()
    assert session.state is State.SAFE_HOLD
    assert _cycles_until(session, State.BRAKED) <= round(session.limits.compliant_hold_s / session.dt) + 1
    assert session.log.faults == [] and session.status_state() == "braked"
    session.start()
    _cycles_until(session, State.RUNNING)  # after the homing
    _walk(session, session.stride + 2)


def test_the_readme_shows_the_fault_table():
    """The README's fault table is the one the code declares (codes, priorities, actions, meanings)."""
    from pathlib import Path

    from cogait.runtime.faults import fault_table_markdown

    assert fault_table_markdown() in (Path(__file__).parents[1] / "README.md").read_text()


def test_limits_are_validated():
    """A patient's range outside the device's is refused, naming the field and the allowed range."""
    from cogait.errors import ConfigError

    with pytest.raises(ConfigError, match="knee_rom_deg"):
        SafetyLimits(knee_rom_deg=(-30.0, 95.0))


def _braked_mid_stride():
    """A session stopped 0.7 s into a stride and braked there, with the legs' angles at the brakes (legs, joints)."""
    session, _ = _walking_session()
    for _ in range(700):
        session.cycle()
    session.stop()
    _cycles_until(session, State.BRAKED)
    return session, session.device.device._plant[:, :, PLANT_STATE.ix.angle].copy()


def test_a_walk_from_where_the_brakes_held_the_legs_starts_with_a_minimum_jerk_homing():
    """start from a braked posture: the legs follow a minimum-jerk move to the walk's first posture (within 0.5 deg,
    no joint faster than 1.2 x its 30 deg/s peak; recorded as the reference), settle, and walk from still without
    a fault."""
    session, braked = _braked_mid_stride()
    target = session.device.start_posture(session.params)
    assert np.max(np.abs(target - braked)) > 10 * RAD_PER_DEG  # far enough to need the move
    session.start()
    assert session.state is State.HOMING and session.status_state() == "homing"
    move = MinimumJerkMove.within(braked, target, HOMING.peak_velocity_rad_s, HOMING.least_s)
    plant = session.device.device._plant
    rows = []
    session.publish = lambda cycle, t, state, row: rows.append(row.copy())
    reference_columns = np.array(CHANNELS.reference)
    error = speed = 0.0
    cycles = 0
    while session.state is State.HOMING:
        planned, _ = move.at(cycles * session.dt)
        session.cycle()
        cycles += 1
        error = max(error, np.max(np.abs(plant[:, :, PLANT_STATE.ix.angle] - planned)))
        speed = max(speed, np.max(np.abs(plant[:, :, PLANT_STATE.ix.velocity])))
        # the recorded reference is the move the session follows (from the measured, noisy posture)
        np.testing.assert_array_equal(rows[-1][reference_columns], session._homing.at((cycles - 1) * session.dt)[0])
    assert abs(cycles * session.dt - (move.duration_s + HOMING.settle_s)) <= 2 * session.dt
    assert error < 0.5 * RAD_PER_DEG and speed < 1.2 * HOMING.peak_velocity_rad_s
    assert np.max(np.abs(plant[:, :, PLANT_STATE.ix.velocity])) < 2 * RAD_PER_DEG  # settled: still
    _walk(session, session.stride + 3)
    assert session.log.faults == []


def test_the_safe_state_interrupts_a_homing():
    """stop and estop during the homing: the compliant hold, then the brakes, as in a walk."""
    for command in ("stop", "emergency_stop"):
        session, _ = _braked_mid_stride()
        session.start()
        for _ in range(300):
            session.cycle()
        assert session.state is State.HOMING
        getattr(session, command)()
        assert session.state is State.SAFE_HOLD
        assert _cycles_until(session, State.BRAKED) <= round(session.limits.compliant_hold_s / session.dt) + 1


def test_a_homing_starts_only_away_from_the_first_posture():
    """start on legs within HOMING.tolerance_rad of the walk's first posture walks at once (the offline trial's
    start), and the walk's first posture is the reference's at heel strike."""
    runtime = LokomatRuntime(_config())
    session = Session(runtime, InlineAdaptation.for_device(runtime, "impedance"))
    target = runtime.start_posture(session.params)
    assert np.max(np.abs(runtime.read()["angle"] - target)) <= HOMING.tolerance_rad
    session.start()
    assert session.state is State.RUNNING
    session.cycle()
    np.testing.assert_allclose(runtime.controller.reference, target, atol=1e-12)


def test_the_warm_up_runs_a_strides_result_through_the_real_sessions_bounds(monkeypatch):
    """process.warm_up rehearses a stride's end as the loop's session has it, with the device's default bounds,
    so that the range-of-motion hold a result goes through (the coupling kernel) is compiled before the walk:
    compiled at a walk's first result instead, it stalled the loop for 0.4 s (LOOP_STALL) on cold caches."""
    from cogait.runtime import process

    held = []
    original = LokomatRuntime.hold_in_range

    def hold(self, params):
        held.append(params.copy())
        return original(self, params)

    monkeypatch.setattr(LokomatRuntime, "hold_in_range", hold)
    process.warm_up("lokomat", _config())
    assert held, "the warm-up never took a stride's result through the range-of-motion hold"
