"""The loop in its own process (cogait.runtime.process): it ends only through its safe state — on the server's
quit and on the server's loss — a Ctrl-C meant for the server does not stop it, and its strides reach the
adaptation worker and come back."""

from __future__ import annotations

import dataclasses
import os
import signal
import socket
import time

import numpy as np
from loaded_host import tolerant

from cogait.cli.demo import demo_config
from cogait.runtime.process import LoopProcess
from cogait.runtime.shared import STATES


def _walking() -> LoopProcess:
    loop = LoopProcess("lokomat", demo_config(0), tolerant())
    loop.send("start")
    assert loop.wait_for(lambda s: STATES[int(s["state"])] == "running", timeout_s=3.0)
    time.sleep(0.3)
    return loop


def _final_state(loop: LoopProcess, timeout_s: float = 5.0) -> str:
    loop.process.join(timeout_s)
    assert not loop.process.is_alive(), "the loop process did not end"
    status, _ = loop.shared.read_status()
    assert status["alive"] == 0.0
    return STATES[int(status["state"])]


def test_a_quit_while_walking_ends_braked():
    """quit: the compliant hold, then the brakes, then the process ends (exit code 0)."""
    loop = _walking()
    try:
        loop.send("quit")
        assert _final_state(loop) == "braked" and loop.process.exitcode == 0
    finally:
        loop.close()


def test_losing_the_server_stops_the_walk_safely():
    """The server's end of the pipe gone: SERVER_LOST (latched), the hold, the brakes, a clean exit."""
    loop = _walking()
    try:
        # as when the server dies: its end shut, whoever is reading it (the pump thread blocks in a read, and a
        # close() alone leaves the socket open until that read returns)
        socket.socket(fileno=os.dup(loop._conn.fileno())).shutdown(socket.SHUT_RDWR)
        assert _final_state(loop) == "fault" and loop.process.exitcode == 0
    finally:
        loop._closing.set()  # what close() does before it lets the shared block go
        loop._adapter.join(1.0)
        loop.watchdog.close()
        loop.shared.close(unlink=True)


def test_ctrl_c_does_not_reach_the_loop():
    """SIGINT to the loop process (a terminal's Ctrl-C reaches the whole group) leaves it walking."""
    loop = _walking()
    try:
        os.kill(loop.process.pid, signal.SIGINT)
        time.sleep(0.3)
        assert loop.process.is_alive()
        assert loop.wait_for(lambda s: STATES[int(s["state"])] == "running", timeout_s=1.0)
    finally:
        loop.close()




def _walk_until(loop: LoopProcess, predicate, timeout_s: float) -> bool:
    """Wait until the status satisfies ``predicate``, walking again (reset, start) whenever the supervisor stopped
    the walk for a stall of this host and nothing else (LOOP_DEADLINE: 10 cycles in a row late, which a shared
    machine causes now and then in a walk of many seconds): a stride interrupted so is never submitted, and the
    stride numbers go on."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        status, _ = loop.status()
        if predicate(status):
            return True
        if STATES[int(status["state"])] == "fault" and {f["code"] for f in loop.faults} == {"LOOP_DEADLINE"}:
            loop.send("reset")  # refused until the safe state has braked; then the start homes and walks
            loop.send("start")
        time.sleep(0.05)
    return False


def test_each_stride_reaches_the_worker_and_its_result_the_next_strides():
    """Through shared memory and back: every stride is adapted once, in order, and the loop walks on the result."""
    config = dataclasses.replace(demo_config(0), baseline_strides=1)
    adapted = []
    loop = LoopProcess("lokomat", config, tolerant(), on_stride=adapted.append)
    try:
        params0 = loop.device.params0.copy()
        loop.send("start")
        reached = _walk_until(loop, lambda s: len(adapted) >= 4 and s["stride"] >= 5, timeout_s=60.0)
        assert reached, f"{len(adapted)} strides adapted; state {STATES[int(loop.status()[0]['state'])]}, " \
                        f"faults {[fault['code'] for fault in loop.faults]}"
        status, params = loop.status()
        assert [record["stride"] for record in adapted[:4]] == [0, 1, 2, 3]
        assert all(record["error"] is None for record in adapted)
        assert not np.allclose(params, params0)  # the law moved the reference, and the loop took it
        assert loop.strides_lost == 0 and STATES[int(status["state"])] == "running"
        assert not [fault for fault in loop.faults if fault["code"] == "ADAPTATION_LATE"]
    finally:
        loop.close()
