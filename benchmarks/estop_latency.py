"""The e-stop from the client's request to the safe state, under load (issue 18's goal: p99 <= 3 ms, max <= 25 ms
over 200 tries, under 100 dashboard clients plus a 20 MB-body attack).

Starts `cogait serve` with its default limits, 100 WebSocket clients on the loopback and a client that POSTs 20 MB
bodies to /api/command in a loop, then TRIES times: start the walk, and while the drives are on, stamp the time
(time.perf_counter, the machine's monotonic clock, which the loop's rows share) and send an e-stop, alternately by
the e-stop listener and by the dashboard's /api/command. The latency is the start of the loop's cycle that acted
on it (`safe_at_s` from the listener, `estop_safe_s` from the status) less the client's stamp. Then a reset once
braked, and the next try. Prints each path's p50 / p99 / max beside the goal and the attack's and clients' counts.

The client here shares this machine's cores with the 100 clients it runs beside; a therapist's e-stop comes from a
machine of its own. PROBER_FIFO=P (1-39) runs the e-stop client alone at real-time priority P (SCHED_FIFO, below
the listener's 40 and the loop's 50), a client that does not wait for a core, though still on the loopback with no
network between: the difference between the two runs is the client's own wait for a core.

Usage: python benchmarks/estop_latency.py   (TRIES=40 CLIENTS=20 for a short run; PROBER_FIFO=30)
"""

from __future__ import annotations

import asyncio
import http.client
import json
import multiprocessing as mp
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from cogait.dashboard.estop_listener import LISTENER_PRIORITY

ROOT = Path(__file__).resolve().parents[1]
TRIES = int(os.environ.get("TRIES", 200))
CLIENTS = int(os.environ.get("CLIENTS", 100))
PORT = int(os.environ.get("PORT", 8797))
BODY_BYTES = 20 * 1024 * 1024
PROBER_FIFO = int(os.environ.get("PROBER_FIFO", 0))


def request(port: int, method: str, path: str, body: bytes | None = None, timeout: float = 10.0):
    connection = http.client.HTTPConnection("127.0.0.1", port, timeout=timeout)
    connection.request(method, path, body=body, headers={"Content-Type": "application/json"})
    response = connection.getresponse()
    data = response.read()
    connection.close()
    return response.status, (json.loads(data) if data else None)


def attack(token: str, stop, report) -> None:
    """20 MB bodies, one after another, streamed to /api/command (a process of its own: the e-stop client's clock
    must not wait on it); the answers' counts to ``report``."""
    counts: dict = {}
    chunk = b" " * (1 << 20)
    while not stop.is_set():
        try:
            connection = http.client.HTTPConnection("127.0.0.1", PORT, timeout=10)
            connection.putrequest("POST", f"/api/command?token={token}")
            connection.putheader("Content-Type", "application/json")
            connection.putheader("Content-Length", str(BODY_BYTES))
            connection.endheaders()
            for _ in range(BODY_BYTES // len(chunk)):
                connection.send(chunk)
            status = connection.getresponse().status
            counts[status] = counts.get(status, 0) + 1
            connection.close()
        except OSError:
            counts["reset"] = counts.get("reset", 0) + 1
    report.put(("attack", counts))


def crowd(token: str, stop, report) -> None:
    """CLIENTS WebSocket clients reading frames until ``stop`` (a process of its own); their frame counts to
    ``report``."""
    import websockets

    frames = [0] * CLIENTS

    async def one(i: int) -> None:
        async with websockets.connect(f"ws://127.0.0.1:{PORT}/ws?token={token}", compression=None,
                                      max_size=None) as ws:
            while not stop.is_set():
                try:
                    await asyncio.wait_for(ws.recv(), 0.5)
                    frames[i] += 1
                except TimeoutError:
                    pass

    async def main() -> None:
        await asyncio.gather(*(one(i) for i in range(CLIENTS)), return_exceptions=True)

    asyncio.run(main())
    report.put(("frames", frames))


def state(token: str) -> str:
    return request(PORT, "GET", f"/api/status?token={token}")[1]["state"]


def main() -> int:
    if not 0 <= PROBER_FIFO < LISTENER_PRIORITY:
        raise SystemExit(f"PROBER_FIFO: got {PROBER_FIFO}; allowed: 0 (normal priority) or 1-{LISTENER_PRIORITY - 1}, "
                         "below the e-stop listener's")
    server = subprocess.Popen([sys.executable, "-m", "cogait.cli.main", "serve", "--port", str(PORT)],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=ROOT)
    try:
        url = server.stdout.readline().strip()
        estop_line = server.stdout.readline().strip()
        token = url.split("token=")[1]
        estop_port = int(estop_line.split("127.0.0.1:")[1].split("/")[0])
        context = mp.get_context("spawn")
        stop, report = context.Event(), context.Queue()
        loads = [context.Process(target=crowd, args=(token, stop, report), daemon=True),
                 context.Process(target=attack, args=(token, stop, report), daemon=True)]
        for load in loads:
            load.start()
        if PROBER_FIFO:  # this process alone, after the loads and the server have started at normal priority
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PROBER_FIFO))
            except PermissionError:
                raise SystemExit("PROBER_FIFO: this user may not set a real-time priority (needs CAP_SYS_NICE or "
                                 "an RLIMIT_RTPRIO)") from None
        time.sleep(2.0)
        latencies: dict[str, list[float]] = {"listener": [], "api": []}
        arrival: list[float] = []  # the listener's own part: from the request's arrival to the loop's cycle
        unconfirmed = 0
        started = time.monotonic()
        for k in range(TRIES):
            path = "listener" if k % 2 == 0 else "api"
            request(PORT, "POST", f"/api/command?token={token}", json.dumps({"cmd": "start"}).encode())
            time.sleep(0.15)  # homing or walking: the drives are on
            sent = time.perf_counter()
            if path == "listener":
                status, body = request(estop_port, "POST", f"/estop?token={token}")
                safe_at = body["safe_at_s"] if status == 200 and body["confirmed"] else None
                if safe_at is not None:
                    arrival.append(body["safe_after_ms"])
            else:
                status, body = request(PORT, "POST", f"/api/command?token={token}",
                                       json.dumps({"cmd": "estop"}).encode())
                safe_at = body.get("estop_safe_s") if status == 200 else None
            if safe_at is None:
                unconfirmed += 1
            else:
                latencies[path].append((safe_at - sent) * 1e3)
            end = time.monotonic() + 3.0
            while time.monotonic() < end:
                time.sleep(0.1)
                if request(PORT, "POST", f"/api/command?token={token}",
                           json.dumps({"cmd": "reset"}).encode())[0] == 200:
                    break
        elapsed = time.monotonic() - started
        stop.set()
        reports = dict(report.get(timeout=30) for _ in loads)
        frames, counts = reports["frames"], reports["attack"]
        prober = f"the client at SCHED_FIFO {PROBER_FIFO}" if PROBER_FIFO else "the client at normal priority"
        print(f"e-stop from the client's request to the loop's safe state ({prober}), {TRIES} tries in "
              f"{elapsed:.0f} s, under "
              f"{CLIENTS} WebSocket clients ({np.mean(frames) / elapsed:.1f} frames/s each) and 20 MB bodies "
              f"({counts})")
        for path, values in latencies.items():
            v = np.array(values)
            print(f"  {path:8s}: n={v.size}  p50 {np.percentile(v, 50):.2f} ms  p99 {np.percentile(v, 99):.2f} ms  "
                  f"max {v.max():.2f} ms   (goal: p99 <= 3 ms, max <= 25 ms)")
        a = np.array(arrival)
        print(f"  of which from the listener's arrival: p50 {np.percentile(a, 50):.2f} ms  p99 "
              f"{np.percentile(a, 99):.2f} ms  max {a.max():.2f} ms (the rest: the client's send and the kernel)")
        print(f"  unconfirmed: {unconfirmed}")
        return 0
    finally:
        server.terminate()
        server.wait(10)


if __name__ == "__main__":
    sys.exit(main())
