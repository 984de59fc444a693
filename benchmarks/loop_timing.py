"""The fixed-rate loop's timing on this machine (issue 11: the numbers that choose the process layout).

Run: python benchmarks/loop_timing.py [seconds] [--realtime]   (--realtime: the loop alone as `cogait serve` runs
it, on its own CPU in the FIFO class, for the machine's floor)
At 1 kHz, sleeping then spinning to each deadline, with a step of about 20 us of numpy work: alone, and with one
busy Python thread in the same interpreter (the GIL's switch interval then decides when the loop runs). Prints
period jitter and lateness p50 / p99 / p99.9 / max [us], overruns and skipped cycles.
"""

from __future__ import annotations

import sys
import threading

import numpy as np

from cogait.runtime.loop import FixedRateLoop


def _step_work():
    x = np.arange(256.0)

    def step(cycle):
        np.dot(x, x)

    return step


def measure(seconds: float, busy_thread: bool) -> dict:
    stop = threading.Event()

    def busy():
        total = 0
        while not stop.is_set():
            total += 1

    thread = threading.Thread(target=busy, daemon=True) if busy_thread else None
    if thread:
        thread.start()
    try:
        stats = FixedRateLoop(1000.0, _step_work()).run(int(seconds * 1000))
    finally:
        stop.set()
    return stats.summary()


def realtime(seconds: float) -> dict:
    """The same loop as `cogait serve` runs it: its own CPU, the FIFO class where allowed (spin 0.2 ms), nothing
    else running: the floor this machine puts under the session's figures."""
    import os

    from cogait.runtime.process import REALTIME_SPIN_S, claim_cpu

    cpu, fifo = claim_cpu()
    spin = REALTIME_SPIN_S if fifo else 1e-3
    stats = FixedRateLoop(1000.0, _step_work(), spin_s=spin).run(int(seconds * 1000))
    s = stats.summary()
    j = s["period_jitter_us"]["since_start"]
    print(f"{'alone, own CPU' + (', FIFO' if fifo else ''):28s} jitter p50 {j['p50']:7.1f} p99 {j['p99']:7.1f} "
          f"p99.9 {j['p99.9']:7.1f} max {j['max']:8.1f} us | overruns {s['overruns']} skipped {s['skipped']} of "
          f"{s['cycle_count']} cycles (cpu {cpu}, pid {os.getpid()})")
    return s


def main(seconds: float = 5.0) -> dict:
    if "--realtime" in sys.argv:
        return realtime(seconds)
    out = {}
    for label, busy in (("loop alone", False), ("with a busy Python thread", True)):
        s = measure(seconds, busy)
        out[label] = s
        j, late = s["period_jitter_us"], s["lateness_us"]
        print(f"{label:28s} jitter p50 {j['p50']:7.1f} p99 {j['p99']:7.1f} p99.9 {j['p99.9']:7.1f} max "
              f"{j['max']:8.1f} us | lateness p99 {late['p99']:7.1f} us | overruns {s['overruns']} skipped "
              f"{s['skipped']} of {s['cycle_count']} cycles")
    return out


if __name__ == "__main__":
    main(*(float(a) for a in sys.argv[1:] if not a.startswith("--")))
