"""`make soak`: the runtime's goals measured on this machine (issue 11).

Runs `cogait serve --record` for SOAK_S seconds (default 600) with the dashboard open in headless Chromium and the
patient walking with adaptation; midway, 100 WebSocket clients on the loopback for LOAD_S seconds (a bounded load
test); at the end an e-stop from the API. Then reads the loop's figures from /api/status and the recording, and
prints them beside the goals and the seed's own (a 1 ms loop on xPC Target, Jezernik et al. 2004, II-H):

- period jitter p99 <= 25 us and p99.9 <= 100 us, overruns (a cycle more than half a period late) <= 0.01 %,
  none at a stride's end (the adaptation's hand-over) or caused by the web server's load;
- e-stop from the API to the safe state within 2 cycles;
- the recording: every cycle there, none dropped;
- 100 clients without the loop losing its rate.

A walk the supervisor stops (a stall of the host long enough for LOOP_DEADLINE or LOOP_STALL) is reset and started
again, so that the patient walks throughout; the restarts are counted.

Usage: python benchmarks/soak.py   (SOAK_S=60 LOAD_S=15 for a short run)
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from test_dashboard_e2e import CHROMIUM, FLAGS  # noqa: E402

from cogait.runtime.session_file import read_recording  # noqa: E402
from cogait.runtime.shared import STATES  # noqa: E402

SOAK_S = float(os.environ.get("SOAK_S", 600))
LOAD_S = float(os.environ.get("LOAD_S", 30))
CLIENTS = int(os.environ.get("CLIENTS", 100))
PORT = int(os.environ.get("PORT", 8799))


def call(url: str, path: str, body: dict | None = None) -> dict:
    token = url.split("token=")[1]
    data = None if body is None else json.dumps(body).encode()
    with urllib.request.urlopen(urllib.request.Request(f"http://127.0.0.1:{PORT}{path}?token={token}", data=data),
                                timeout=10) as response:
        return json.loads(response.read())


async def crowd(url: str, clients: int, seconds: float) -> list[int]:
    """``clients`` WebSocket clients, each counting its frames for ``seconds``."""
    import websockets

    token = url.split("token=")[1]

    async def client() -> int:
        frames = 0
        try:
            async with websockets.connect(f"ws://127.0.0.1:{PORT}/ws?token={token}", max_size=None) as ws:
                # one deadline for the whole run: a timeout around each frame cost the clients a sixth of their CPU,
                # which they share with the server
                async with asyncio.timeout(seconds):
                    while True:
                        await ws.recv()
                        frames += 1
        except (TimeoutError, OSError, websockets.ConnectionClosed):
            pass  # the run's end, or a client starved or cut off: it counts the frames it got
        return frames

    return await asyncio.gather(*(client() for _ in range(clients)))


def keep_walking(url: str, seconds: float, restarts: list[float]) -> None:
    """Sleep ``seconds``, checking the session every 0.5 s: a walk the supervisor stopped (on this host, a stall of
    the loop's CPU long enough for LOOP_DEADLINE or LOOP_STALL) is reset once braked and started again, homing first;
    the times of the restarts go to ``restarts``. The soak measures the loop under a walking patient, not a braked
    one."""
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        time.sleep(min(0.5, max(0.0, end - time.monotonic())))
        if call(url, "/api/status")["state"] != "fault":
            continue
        try:
            call(url, "/api/command", {"cmd": "reset"})
            call(url, "/api/command", {"cmd": "start"})
            restarts.append(time.monotonic())
        except urllib.error.HTTPError:  # not braked yet: the safe state's hold is still on
            pass


def steal_ms() -> dict[str, float]:
    """Each CPU's time stolen by the hypervisor since boot [ms] (/proc/stat's 8th field, in clock ticks)."""
    tick_ms = 1000.0 / os.sysconf("SC_CLK_TCK")
    out = {}
    with open("/proc/stat") as f:
        for line in f:
            parts = line.split()
            if parts[0].startswith("cpu") and parts[0] != "cpu":
                out[parts[0]] = float(parts[8]) * tick_ms
    return out


def main() -> int:
    from playwright.sync_api import sync_playwright

    from cogait.runtime.process import leave_cpu

    record = Path(tempfile.mkdtemp(prefix="cogait-soak-"))
    server = subprocess.Popen([sys.executable, "-m", "cogait.cli.main", "serve", "--port", str(PORT), "--record",
                               str(record)], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                              start_new_session=True)
    url = server.stdout.readline().strip()
    # the load generators (this process, its browser and its clients) stay off the loop's CPU, as the server's own
    # threads do (the loop has claimed the last one; the server was started with every CPU)
    leave_cpu(sorted(os.sched_getaffinity(0))[-1])
    print(f"soak: {SOAK_S:.0f} s at 1 kHz, dashboard open, {CLIENTS} WebSocket clients for {LOAD_S:.0f} s midway; "
          f"recording into {record}", flush=True)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            page.goto(url)
            call(url, "/api/command", {"cmd": "start"})
            start = time.monotonic()
            stolen0 = steal_ms()
            restarts: list[float] = []
            keep_walking(url, max(0.0, SOAK_S / 2 - LOAD_S / 2), restarts)
            before = call(url, "/api/status")
            t_load = time.monotonic()
            with ThreadPoolExecutor(1) as pool:  # Playwright's sync API holds this thread's event loop
                frames = pool.submit(asyncio.run, crowd(url, CLIENTS, LOAD_S)).result()
            load_window = (t_load - start, time.monotonic() - start)
            during = call(url, "/api/status")
            keep_walking(url, max(0.0, SOAK_S - (time.monotonic() - start)), restarts)
            walked = call(url, "/api/status")
            stolen = {cpu: v - stolen0[cpu] for cpu, v in steal_ms().items()}
            call(url, "/api/command", {"cmd": "estop"})
            time.sleep(1.0)
            final = call(url, "/api/status")
            browser.close()
    finally:
        server.send_signal(signal.SIGINT)
        server.wait(60)
    (path,) = record.glob("*.mcap")
    recording = read_recording(path)
    rows = np.array(recording.rows)
    names = recording.channels
    col = {n: names.index(n) for n in ("cycle", "time", "state", "stride", "start", "lateness", "previous_execution")}
    cycles = rows[:, col["cycle"]]
    late = rows[:, col["lateness"]] > 500.0
    stride_change = np.flatnonzero(np.diff(rows[:, col["stride"]]) != 0) + 1
    near_stride_end = np.zeros(len(rows), dtype=bool)
    for i in stride_change:
        near_stride_end[max(0, i - 2):i + 3] = True
    session_t = rows[:, col["start"]] - rows[0, col["start"]]
    in_load = (session_t >= load_window[0]) & (session_t <= load_window[1])
    estop_rows = rows[(rows[:, col["state"]] == STATES.index("estop")) & (rows[:, col["start"]]
                                                                       >= final["estop_sent_s"])]
    estop_cycles = (estop_rows[0, col["start"]] - final["estop_sent_s"]) * 1000.0
    jitter = walked["period_jitter_us"]["since_start"]
    n = walked["cycle_count"]
    print(f"{'':34s} {'cogait (this machine)':>24s} {'goal':>12s} {'seed (xPC Target)':>20s}")
    print(f"{'loop period':34s} {'1 ms':>24s} {'1 ms':>12s} {'1 ms':>20s}")
    print(f"{'period jitter p50 / p99 [us]':34s} {jitter['p50']:11.1f} / {jitter['p99']:10.1f} {'- / 25':>12s} "
          f"{'not reported':>20s}")
    print(f"{'period jitter p99.9 / max [us]':34s} {jitter['p99.9']:11.1f} / {jitter['max']:10.1f} {'100 / -':>12s} "
          f"{'not reported':>20s}")
    print(f"{'overruns':34s} {walked['overruns']:>10d} of {n:<11d} {'<= 0.01 %':>12s}")
    print(f"{'  share':34s} {100.0 * walked['overruns'] / max(n, 1):23.4f}%")
    print(f"{'  at a stride end (adaptation)':34s} {int(np.count_nonzero(late & near_stride_end)):>24d} {'0':>12s}")
    # a row carries the execution of the cycle before it: a stride's first row, the last cycle's of the stride before
    execution = rows[1:, col["previous_execution"]]
    at_end = np.zeros(len(execution), dtype=bool)
    at_end[stride_change - 1] = True
    print(f"{'cycle execution p50 / p99 [us]':34s} {np.median(execution[~at_end]):11.1f} / "
          f"{np.percentile(execution[~at_end], 99):<10.1f} {'< 1000':>12s}")
    print(f"{'  the last cycle of a stride':34s} {np.median(execution[at_end]):11.1f} / "
          f"{execution[at_end].max():<10.1f}   (p50 / max: binning, the hand-over, the next stride)")
    print(f"{'  during the 100-client load':34s} {int(np.count_nonzero(late & in_load)):>24d}")
    print(f"{'skipped cycles':34s} {walked['skipped']:>24d}")
    print(f"{'e-stop API -> safe state [cycles]':34s} {estop_cycles:24.2f} {'<= 2':>12s}")
    print(f"{'recording: cycles / records':34s} {len(rows):>11d} / {recording.records:<10d}")
    print(f"{'recording: dropped / gaps':34s} {recording.counts.get('dropped', 0):>11d} / "
          f"{int(np.count_nonzero(np.diff(cycles) != 1)):<10d} {'0 / 0':>12s}")
    print(f"{'WebSocket frames per client [Hz]':34s} {min(frames) / LOAD_S:11.1f} / {np.mean(frames) / LOAD_S:<10.1f}"
          f" {'>= 50':>12s}   (least / mean of {CLIENTS})")
    load_rate = (during["cycle_count"] - before["cycle_count"]) / (load_window[1] - load_window[0])
    print(f"{'loop rate during the load [Hz]':34s} {load_rate:24.1f} {'1000':>12s}")
    print(f"{'strides walked, adapted params':34s} {walked['stride']:>24d}   "
          + ", ".join(f"{k}={v:.3f}" for k, v in walked["params"].items()))
    print(f"{'loop CPU / real-time / spin [ms]':34s} {str(walked['loop']['cpu']):>10s} / "
          f"{str(walked['loop']['realtime']):<6s} / {1e3 * walked['loop']['spin_s']:.2f}")
    print(f"{'time stolen by the hypervisor [ms]':34s} " + ", ".join(f"{cpu} {v:.0f}" for cpu, v in stolen.items())
          + f"   (the loop on cpu{walked['loop']['cpu']})")
    print(f"faults: {[f['code'] for f in final['faults']]}; walks restarted after a fault (reset, homing, walk): "
          f"{len(restarts)}" + (f" at {', '.join(f'{t - start:.0f}' for t in restarts)} s" if restarts else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
