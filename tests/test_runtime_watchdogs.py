"""The loop's process and the server watching each other, through the real processes: a stopped loop brakes on
its resume, a killed loop is braked by the drives' watchdog and recorded, a silent server stops the walk, a hung or
dead adaptation worker is a fault while every e-stop is answered."""

from __future__ import annotations

import dataclasses
import os
import signal
import time

import numpy as np
import pytest
from loaded_host import tolerant

from cogait.cli.demo import demo_config
from cogait.runtime.host import CommandError, RuntimeHost
from cogait.runtime.process import LoopOptions
from cogait.runtime.shared import STATES


@pytest.fixture
def host():
    host = RuntimeHost("lokomat", demo_config(0), LoopOptions())
    yield host
    host.close()


def _walk(host, timeout_s=15.0):
    host.command({"cmd": "start"})
    assert host.loop.wait_for(lambda s: STATES[int(s["state"])] == "running", timeout_s)
    time.sleep(0.3)


def _codes(host):
    return [f["code"] for f in host.loop.faults]


def _wait(predicate, timeout_s=5.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.002)
    return False


@pytest.mark.parametrize("stopped_s", [0.05, 3.0])
def test_a_stopped_loop_brakes_on_the_first_cycle_after_it_resumes(host, stopped_s):
    """LOOP_STALL: SIGSTOP the loop for 50 ms or 3 s while walking -> on SIGCONT, the first cycle is braked with the
    stall's length recorded; in the longer stop the drives' own watchdog (50 ms) had cut them meanwhile."""
    _walk(host)
    pid = host.loop.process.pid
    os.kill(pid, signal.SIGSTOP)
    time.sleep(stopped_s)
    resumed = time.perf_counter()
    os.kill(pid, signal.SIGCONT)
    assert _wait(lambda: "LOOP_STALL" in _codes(host))
    stall = next(f for f in host.loop.faults if f["code"] == "LOOP_STALL")
    silent_ms = float(stall["detail"].split("silent for ")[1].split(" ms")[0])
    assert stopped_s * 1e3 <= silent_ms <= stopped_s * 1e3 + 500
    rows, _, _ = host.loop.shared.rows_since(max(0, host.loop.shared.count - 4000))
    names = host.signals.names
    after = rows[rows[:, names.index("start")] >= resumed - 0.001]
    first = after[0]
    assert STATES[int(first[names.index("state")])] == "fault", [  # braked in the very first cycle
        (int(r[0]), STATES[int(r[2])], round((r[names.index("start")] - resumed) * 1e3, 2)) for r in after[:4]]
    assert first[names.index("start")] - resumed <= 0.010
    if stopped_s > 2 * host.device.watchdog_s:
        assert host.loop.watchdog.tripped  # the drives cut themselves while the loop was stopped
    assert host.loop.wait_for(lambda s: STATES[int(s["state"])] == "fault", 0.1)


def test_a_killed_loop_is_braked_by_the_drives_watchdog_recorded_and_refuses_commands(host):
    """LOOP_GONE: SIGKILL the loop while walking -> the drives' watchdog brakes and the server records LOOP_GONE
    within 50 ms; every command but the status is then refused (503), and the status says why."""
    _walk(host)
    os.kill(host.loop.process.pid, signal.SIGKILL)
    killed = time.monotonic()
    assert _wait(lambda: "LOOP_GONE" in _codes(host), 1.0)
    assert time.monotonic() - killed <= 0.05 + 0.02  # the test's own polling
    assert host.loop.watchdog.tripped
    for body in ({"cmd": "start"}, {"cmd": "set", "key": "adaptation.w", "value": 0.5},
                 {"cmd": "adaptation", "enabled": False}, {"cmd": "estop"}):
        with pytest.raises(CommandError) as refused:
            host.command(body)
        assert refused.value.status == 503
    status = host.status(0.0)
    assert status["state"] == "loop_gone" and status["alarms"][0]["code"] == "LOOP_GONE"


def test_a_silent_server_stops_the_walk_with_a_latched_fault(host):
    """SERVER_LOST: the server's heartbeat silent for longer than its timeout (1 s) while walking -> the safe
    state, latched, recorded when the server is back."""
    _walk(host)
    host.loop.watchdog.silence(1.5)
    assert _wait(lambda: "SERVER_LOST" in _codes(host), 3.0)
    assert host.loop.wait_for(lambda s: STATES[int(s["state"])] == "fault", 2.0)
    with pytest.raises(CommandError) as refused:
        host.command({"cmd": "start"})
    assert refused.value.status == 409


def test_a_hung_law_stalls_the_adaptation_within_three_strides_and_nothing_waits_on_it():
    """ADAPTATION_STALLED: a law that never returns -> the fault within 3 strides and adaptation off; meanwhile
    every setting answers at once and the e-stop is confirmed."""
    host = RuntimeHost("lokomat", dataclasses.replace(demo_config(0), baseline_strides=1), tolerant())
    try:
        _hung_law(host)
    finally:
        host.close()


def _hung_law(host):
    _walk(host)
    host.loop.hang_law()
    stride = int(host.loop.status()[0]["stride"])
    assert _wait(lambda: "ADAPTATION_STALLED" in _codes(host), 12.0)
    assert int(host.loop.status()[0]["stride"]) <= max(stride, host.device.adapt_from) + 3  # from the law's first
    for body in ({"cmd": "adaptation", "enabled": False}, {"cmd": "set", "key": "adaptation.w", "value": 0.4}):
        started = time.monotonic()
        host.command(body)
        assert time.monotonic() - started < 0.5
    started = time.monotonic()
    assert host.command({"cmd": "estop"})["state"] == "estop"
    assert time.monotonic() - started < 0.1


def test_a_dead_adaptation_worker_is_a_fault(host):
    """ADAPTATION_STALLED: the worker's thread dying (an error outside the law) is said at once, not found later."""
    _walk(host)

    def broken(*args):
        raise MemoryError("injected")

    host.loop.shared.strides_since = broken
    assert _wait(lambda: "ADAPTATION_STALLED" in _codes(host), 5.0)
    fault = next(f for f in host.loop.faults if f["code"] == "ADAPTATION_STALLED")
    assert "died" in fault["detail"] and "MemoryError" in fault["detail"]
    assert not host.loop._adapter.is_alive()
    assert np.isfinite(host.status(0.0)["heartbeat_age_ms"])


def test_a_walk_with_no_dashboard_raises_the_no_operator_alarm_and_the_deadman_stops_it(monkeypatch):
    """NO_OPERATOR: walking with no dashboard connected -> the medium alarm; with a deadman time, a controlled
    stop (no latch) after it."""
    import cogait.runtime.host as host_module

    monkeypatch.setattr(host_module, "NO_OPERATOR_S", 0.3)
    host = RuntimeHost("lokomat", demo_config(0), tolerant(), deadman_s=1.0)
    try:
        _walk(host)
        assert _wait(lambda: "NO_OPERATOR" in _codes(host), 2.0)
        assert any(a["code"] == "NO_OPERATOR" and a["priority"] == "medium" for a in host.status(0.0)["alarms"])
        assert host.loop.wait_for(lambda s: STATES[int(s["state"])] in ("safe_hold", "braked"), 3.0)
        assert host.loop.wait_for(lambda s: STATES[int(s["state"])] == "braked", 2.0)  # not 'fault': no latch
    finally:
        host.close()
