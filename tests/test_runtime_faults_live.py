"""Every fault code reached through the real loop process and the server, by the injection route's kinds
(`cogait serve --inject-faults`): the state each one leaves and the cycles it took, asserted."""

from __future__ import annotations

import dataclasses
import time

import pytest
from loaded_host import tolerant

from cogait.cli.demo import demo_config
from cogait.runtime.faults import CODES, Action
from cogait.runtime.host import CommandError, RuntimeHost
from cogait.runtime.process import LoopOptions
from cogait.runtime.shared import STATES
from cogait.runtime.supervisor import SafetyLimits

#: code -> (the injection(s), the state in the cycle of the fault, the most cycles from the injection to the fault)
CASES = {
    "ROM_EXCEEDED": ({"fault": "spike", "joint": 1, "angle_deg": -60.0, "cycles": 1}, "fault", 5),
    "VELOCITY_LIMIT": ({"fault": "spike", "joint": 0, "angle_deg": 8.0, "cycles": 1}, "fault", 5),
    "TORQUE_LIMIT": ({"fault": "spike", "joint": 0, "torque_nm": 250.0, "cycles": 1}, "fault", 5),
    "INTERACTION_TORQUE": ({"fault": "spike", "joint": 0, "torque_nm": 80.0, "cycles": 300}, "compliant", 150),
    # a reading's excess, then another from just before the compliant spell (1 s) ends: persisting at the spell's
    # end. Just over the limit: at the spell's lower stiffness the force loop yields the hip to a reading's 80 N m
    # out of its range within 0.2 s (the demo's patient is passive here, so a rehearsed spasm would pull nothing)
    "INTERACTION_PERSISTS": ([{"fault": "spike", "joint": 0, "torque_nm": 50.0, "cycles": 300},
                              {"fault": "spike", "joint": 0, "torque_nm": 50.0, "cycles": 300, "after": 950}],
                             "fault", 1300),
    "TRACKING_ERROR": ({"fault": "drive_loss", "share": 0.0, "cycles": 3000}, "fault", 1500),
    "SENSOR_STALE": ({"fault": "drop", "cycles": 10}, "fault", 8),
    "SENSOR_FROZEN": ({"fault": "freeze", "quantity": "angle", "leg": 1, "joint": 1, "cycles": 50}, "fault", 8),
    "SENSOR_NAN": ({"fault": "nan", "joint": 1, "cycles": 10}, "fault", 8),
    "SENSOR_RANGE": ({"fault": "spike", "torque_nm": 1000.0, "cycles": 10}, "fault", 8),
    "DEVICE_ERROR": ({"fault": "device_error", "cycles": 1}, "fault", 5),
    "LOOP_DEADLINE": ({"fault": "slow", "ms": 1.6, "cycles": 40}, "fault", 40),
    "LOOP_STALL": ({"fault": "stall", "ms": 400.0}, "fault", 5),
    "DRIVE_WATCHDOG": ({"fault": "drive_trip"}, "fault", 20),
    "SERVER_LOST": ({"fault": "server_silent", "ms": 6000.0}, "fault", 5100),
    "RECORDING_FAILED": ({"fault": "recording_fail"}, "safe_hold", 1500),
    "ADAPTATION_ERROR": ({"fault": "law_error"}, "running", 4000),
    "ADAPTATION_LATE": ({"fault": "law_slow", "s": 3.0}, "running", 8000),
    "ADAPTATION_BOUND": ({"fault": "law_jump", "step": 0.2}, "running", 4000),
    "ADAPTATION_STALLED": ({"fault": "law_hang"}, "running", 8000),
}
#: the injections the server carries out itself (the status block's cycle, up to 5 cycles old, dates them)
SERVER_SIDE = {"drive_trip", "server_silent", "recording_fail", "law_error", "law_hang", "law_slow", "law_jump"}
#: reached in tests of their own, through the same processes: the e-stop (tests/test_estop_listener.py), the
#: loop's death (tests/test_runtime_watchdogs.py), the walk with no dashboard (tests/test_runtime_watchdogs.py)
ELSEWHERE = {"ESTOP", "LOOP_GONE", "NO_OPERATOR"}


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    config = dataclasses.replace(demo_config(0), baseline_strides=1)
    host = RuntimeHost("lokomat", config, tolerant(inject_faults=True), record_dir=tmp_path_factory.mktemp("rec"))
    host.clients = 1  # a dashboard is open (NO_OPERATOR is not the subject here)
    yield host
    host.close()


def _wait(predicate, timeout_s=2.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.002)
    return False


def _state(host) -> str:
    return STATES[int(host.loop.status()[0]["state"])]


def _walking(host) -> None:
    """Walking on a fresh reference, whatever the last case left."""
    if _state(host) == "compliant":  # an earlier case's spell, which ends in the walk
        host.loop.wait_for(lambda s: STATES[int(s["state"])] != "compliant",
                           SafetyLimits().interaction_hold_s + 3.0)
    if _state(host) not in ("running",):
        if not host.loop.wait_for(lambda s: STATES[int(s["state"])] in ("braked", "stopped", "estop", "fault")
                                  and STATES[int(s["state"])] != "safe_hold", 5.0):
            raise AssertionError(_state(host))
        end = time.monotonic() + 3.0
        while _state(host) in ("fault", "estop"):  # a latched fault's hold ends in the brakes, then a reset
            try:
                host.command({"cmd": "reset"})
            except CommandError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.1)
        host.command({"cmd": "start"})
        assert host.loop.wait_for(lambda s: STATES[int(s["state"])] == "running", 15.0), (
            _state(host), host.loop.faults[-3:])
    host.command({"cmd": "adaptation", "enabled": True})  # an earlier case may have turned it off
    time.sleep(0.2)


def _own_law(host) -> None:
    """The device's own law back, taken up by the adaptation thread, and two strides of it answered, adaptation on:
    an earlier case's slow law may still be in its call, and its late answers would stall the next case's law."""
    for _ in range(3):
        host.loop.replace_law(lambda law: law)
        if _wait(lambda: not host.loop.law_pending, 15.0):
            break
        # the thread takes a law up at a stride: a walk that a loaded host's late cycles faulted posts none
        _walking(host)
    else:
        raise AssertionError(f"the adaptation thread never took the law up ({_state(host)}, "
                             f"{host.loop.faults[-3:]})")
    stride = int(host.loop.status()[0]["stride"])
    assert host.loop.wait_for(lambda s: s["stride"] >= stride + 2, 10.0)
    host.command({"cmd": "adaptation", "enabled": True})
    time.sleep(0.2)


#: the cases whose walk's own physics may latch another fault first, at some phases of the stride (the spell's
#: end after a push: tests/test_runtime_session.py has that subject): tried again at another phase
TRIES = {"INTERACTION_PERSISTS": 3}


def _inject_and_wait(host, code, injection, most_cycles):
    """``injection`` on a walk; the fault ``code`` it raised (None: another latched first, or none came) and the
    cycle the loop took the injection in."""
    _walking(host)
    if code.startswith("ADAPTATION"):  # the law runs from the stride after baseline_strides
        _own_law(host)
        assert host.loop.wait_for(lambda s: s["stride"] >= host.device.adapt_from + 1, 10.0)
    before, injected = len(host.loop.faults), len(host.loop.injections)
    cycle = int(host.loop.status()[0]["cycle_count"])
    injections = injection if isinstance(injection, list) else [injection]
    for one in injections:
        host.inject(one)
    if injections[0]["fault"] not in SERVER_SIDE:  # the loop says in which cycle it took the injection
        assert _wait(lambda: len(host.loop.injections) > injected)
        cycle = host.loop.injections[injected][1]
    end = time.monotonic() + most_cycles / 1000 * 3 + 5
    while time.monotonic() < end and not any(f["code"] == code for f in host.loop.faults[before:]):
        if code in TRIES and any(CODES[f["code"]].action is Action.SAFE_STATE for f in host.loop.faults[before:]):
            break  # latched by another: the code cannot come in this walk
        time.sleep(0.005)
    return next((f for f in host.loop.faults[before:] if f["code"] == code), None), cycle


@pytest.mark.parametrize("code", list(CASES))
def test_each_fault_code_through_the_real_loop(host, code):
    """The injection reaches ``code`` in the loop process within its cycles, and the loop's row of that cycle shows
    the state the code's action says."""
    injection, state, most_cycles = CASES[code]
    for attempt in range(TRIES.get(code, 1)):
        fault, cycle = _inject_and_wait(host, code, injection, most_cycles)
        if fault is not None:
            break
        time.sleep(0.37 * (attempt + 1))  # another phase of the stride after the walk's restart
    assert fault is not None, (code, host.loop.faults[-4:])
    injection = injection[0] if isinstance(injection, list) else injection
    assert fault["cycle"] - cycle <= most_cycles + (5 if injection["fault"] in SERVER_SIDE else 0), fault
    time.sleep(0.05)  # the fault's cycle published
    rows, _, _ = host.loop.shared.rows_since(max(0, host.loop.shared.count - 30_000))
    at = rows[rows[:, 0] >= fault["cycle"]]  # a cycle that failed (DEVICE_ERROR) publishes no row: the next one
    assert at.shape[0] >= 1 and STATES[int(at[0, 2])] == state, (STATES[int(at[0, 2])], state)
    assert fault["priority"] == CODES[code].priority.name.lower()


def test_every_code_is_reached_through_the_real_loop():
    """The cases above and the tests named in ELSEWHERE cover the whole fault table."""
    assert set(CASES) | ELSEWHERE == set(CODES)


def test_without_the_flag_there_is_nothing_to_inject():
    """Injection is off unless the session was started for it (cogait serve --inject-faults): 404."""
    host = RuntimeHost("lokomat", demo_config(0), LoopOptions())
    try:
        with pytest.raises(CommandError) as refused:
            host.inject({"fault": "stall", "ms": 100.0})
        assert refused.value.status == 404
    finally:
        host.close()


def test_a_spasm_on_a_passive_patient_is_refused_saying_why():
    """A spasm that ends before the simulated patient's onset stride would pull nothing: 409, naming the onset; one
    whose ``after`` could carry it past the onset, were the strides as short as the page's bounds allow (c_low T),
    is injected, and a wider bound set from the page moves that edge."""
    config = dataclasses.replace(demo_config(0), baseline_strides=1,
                                 patient=dataclasses.replace(demo_config(0).patient, onset_stride=3))
    host = RuntimeHost("lokomat", config, tolerant(inject_faults=True))
    try:
        period_cycles = host.device.trial.gait.stride_period_s / host.device.dt
        c_low = host.loop.bounds.lower[1]  # the hip's c (a1, c1, d1, a2, c2, d2)
        shortest = host.device.shortest_stride_cycles(host.loop.bounds)
        assert shortest == int(c_low * period_cycles) and c_low < 1.0
        with pytest.raises(CommandError, match="passive until stride 3") as refused:
            host.inject({"fault": "spasm", "hip_deg": 28.6, "cycles": 300})
        assert refused.value.status == 409
        # its last cycle could fall in stride 2 at the latest (the walk is at stride 0): still before the onset
        with pytest.raises(CommandError, match="passive until stride 3"):
            host.inject({"fault": "spasm", "hip_deg": 28.6, "cycles": 300, "after": 2 * shortest - 300})
        # the page lets the hip's period go lower: strides may be shorter, and the same spasm could reach stride 3
        host.command({"cmd": "set", "key": "bounds.c1.low", "value": 0.6})
        assert host.device.shortest_stride_cycles(host.loop.bounds) == int(0.6 * period_cycles) < shortest
        late = host.inject({"fault": "spasm", "hip_deg": 28.6, "cycles": 300, "after": 2 * shortest - 300})
        assert late["injected"] == "spasm"
    finally:
        host.close()


def test_an_injection_names_its_fields(host):
    """An unknown kind or field is refused naming what is allowed."""
    with pytest.raises(CommandError, match="allowed: drop, delay"):
        host.inject({"fault": "meteor"})
    with pytest.raises(CommandError, match="unknown field 'speed'"):
        host.inject({"fault": "stall", "speed": 3})
    with pytest.raises(CommandError, match="out of range"):
        host.inject({"fault": "stall", "ms": 1e9})




def test_the_inject_route_reaches_the_loop_and_is_404_without_the_flag(host):
    """POST /api/inject: an injection from the HTTP route reaches the loop (a stall, LOOP_STALL); a session started
    without --inject-faults answers 404; a bad kind is 400 naming the allowed ones."""
    import json

    from fastapi.testclient import TestClient

    from cogait.dashboard.server import create_app

    _walking(host)
    app, token = create_app(host, token="inject-test")
    with TestClient(app) as client:
        before = len(host.loop.faults)
        response = client.post(f"/api/inject?token={token}", content=json.dumps({"fault": "stall", "ms": 400.0}))
        assert response.status_code == 200 and response.json()["injected"] == "stall"
        assert _wait(lambda: any(f["code"] == "LOOP_STALL" for f in host.loop.faults[before:]), 5.0)
        refused = client.post(f"/api/inject?token={token}", content=json.dumps({"fault": "meteor"}))
        assert refused.status_code == 400 and "allowed: drop" in refused.json()["error"]
    plain = RuntimeHost("lokomat", demo_config(0), tolerant())
    try:
        app, token = create_app(plain, token="inject-test")
        with TestClient(app) as client:
            assert client.post(f"/api/inject?token={token}", content=b'{"fault": "stall"}').status_code == 404
    finally:
        plain.close()
