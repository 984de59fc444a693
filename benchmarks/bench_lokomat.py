"""`make bench`: a 100-stride bilateral closed-loop trial with adaptation, cogait's fused kernel against the
per-sample composition it fuses and against the same plant stepped by MuJoCo from a Python loop with the
same controller and sensor steps, in one process.

Prints wall time, real-time factor, adaptation time per stride, the ratio to the MuJoCo baseline and the
fused kernel's speed-up over the composition (the fused kernel is kept only while that is >= 1.3x).
Goals: >= 10,000x real time for one trial on one core, >= 40x the MuJoCo-loop baseline.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from mujoco_baseline import MujocoBackend, bare_stepping_s  # noqa: E402

from cogait.adaptation.jezernik2004.parameterisation import TrajectoryParams  # noqa: E402
from cogait.devices.lokomat import LokomatConfig, simulate  # noqa: E402
from cogait.devices.lokomat.trial import CompositionBackend  # noqa: E402
from cogait.patient.virtual_patient import VirtualPatient  # noqa: E402

FIG5 = TrajectoryParams.from_degrees(a1=1.05, c1=1.0, d1=-4.0, a2=0.95, c2=1.0, d2=-4.0)


def main(repeats: int = 7, baseline_strides: int = 100) -> int:
    rows = []
    composed = []
    for algorithm in ("impedance", "inverse", "direct"):
        config = LokomatConfig(algorithm=algorithm, patient=VirtualPatient(desired=FIG5), strides=100)
        first = simulate(config)
        walls = [first.metrics["wall_s"]] + [simulate(config).metrics["wall_s"] for _ in range(repeats - 1)]
        wall = statistics.median(walls)
        m = first.metrics
        rows.append((algorithm, m, wall, min(walls)))
    for algorithm in ("impedance", "inverse", "direct"):  # after the fused trials, so as not to disturb them
        config = LokomatConfig(algorithm=algorithm, patient=VirtualPatient(desired=FIG5), strides=100)
        simulate(config, backend=CompositionBackend)  # compiled (or loaded) outside the timing
        composed.append(statistics.median(simulate(config, backend=CompositionBackend).metrics["wall_s"]
                                          for _ in range(repeats)))
    base_config = LokomatConfig(algorithm="impedance", patient=VirtualPatient(desired=FIG5),
                                strides=baseline_strides)
    t = time.perf_counter()
    base = simulate(base_config, backend=MujocoBackend)
    base_wall = time.perf_counter() - t
    base_rtf = base.metrics["simulated_s"] / base_wall
    print(f"compile (first call, numba cache): {rows[0][1]['compile_s']:.2f} s")
    print(f"{'trial (100 strides)':28s} {'wall ms':>9s} {'best ms':>9s} {'x real time':>12s} "
          f"{'adapt ms/stride':>16s} {'x MuJoCo loop':>14s}")
    for algorithm, m, wall, best in rows:
        rtf = m["simulated_s"] / wall
        print(f"{'cogait ' + algorithm:28s} {1e3 * wall:9.1f} {1e3 * best:9.1f} {rtf:12.0f} "
              f"{m['adaptation_ms_per_stride']:16.3f} {rtf / base_rtf:14.1f}")
    for (algorithm, m, _, _), comp in zip(rows, composed, strict=True):
        print(f"{'composition ' + algorithm:28s} {1e3 * comp:9.1f} {'':>9s} {m['simulated_s'] / comp:12.0f} "
              f"{'':>16s} {m['simulated_s'] / comp / base_rtf:14.1f}")
    print(f"{'MuJoCo Python loop impedance':28s} {1e3 * base_wall:9.0f} {'':>9s} {base_rtf:12.0f} "
          f"{base.metrics['adaptation_ms_per_stride']:16.3f} {1.0:14.1f}")
    # the floor under any MuJoCo Python loop: the same steps with no controller, drive or patient at all
    floor_s = bare_stepping_s(base.metrics["simulated_s"], base_config.sample_time_s)
    floor_rtf = base.metrics["simulated_s"] / floor_s
    print(f"{'MuJoCo mj_step alone':28s} {1e3 * floor_s:9.0f} {'':>9s} {floor_rtf:12.0f} {'':>16s} "
          f"{floor_rtf / base_rtf:14.1f}")
    print("cogait vs MuJoCo's bare stepping from Python (no controller: a floor, not the baseline): "
          + ", ".join(f"{algorithm} {m['simulated_s'] / wall / floor_rtf:.0f}x" for algorithm, m, wall, _ in rows))
    print("fused kernel vs the per-sample composition (whole trial): "
          + ", ".join(f"{algorithm} {comp / wall:.2f}x" for (algorithm, _, wall, _), comp in zip(rows, composed,
                                                                                                strict=True)))
    agree = abs(base.metrics["hip_error_change"] - rows[0][1]["hip_error_change"])
    print(f"baseline vs cogait hip error change: {base.metrics['hip_error_change']:+.3f} vs "
          f"{rows[0][1]['hip_error_change']:+.3f} (|diff| {agree:.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
