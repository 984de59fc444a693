"""The loop in its own process (cogait.runtime.process): it ends only through its safe state — on the server's
quit and on the server's loss — and a Ctrl-C meant for the server does not stop it."""

from __future__ import annotations

import os
import signal
import time

from cogait.cli.demo import demo_config
from cogait.runtime.process import LoopProcess
from cogait.runtime.shared import STATES


def _walking() -> LoopProcess:
    loop = LoopProcess("lokomat", demo_config(0))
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
    """The server's end of the pipe gone: an e-stop ('loss of the server'), the hold, the brakes, a clean exit."""
    loop = _walking()
    try:
        loop._conn.close()
        assert _final_state(loop) == "estop" and loop.process.exitcode == 0
    finally:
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


