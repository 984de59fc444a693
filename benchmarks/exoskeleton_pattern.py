"""The exoskeleton's per-step pattern optimisation (issue 20): the search for the hip's (x_ed, x_sd) that
minimises eq. (6)'s J, cold (from the box's centre) and warm (from the nominal step's optimum, as the walk and the
adaptation start it). The baseline is the implementation before: the projected steepest descent, each J from a
fresh plan; then the same descent on the step family (the hip's x linear in x_ed, x_sd); then the default, the
Gauss-Newton direction on the family. In the same run on this machine.

    python benchmarks/exoskeleton_pattern.py [--repeats 5]

The goal: a warm search within 10 ms, off the 1 kHz tick.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from cogait.devices.exoskeleton import pattern_search
from cogait.devices.exoskeleton.body import table1_biped
from cogait.devices.exoskeleton.pattern import plan_step, step_pose
from cogait.devices.exoskeleton.zmp import Criterion, trace

GOAL_S = 0.010
#: the gaits searched, and the one each warm search starts from (its optimum)
GAITS = ((0.5, 0.9), (0.54, 0.86), (0.45, 0.9), (0.58, 0.8))


class FreshPlans:
    """The baseline: each J from its own plan_step and step_pose, as before the step family."""

    def __init__(self, ds, tc, biped, shape=None, samples=90):
        self.ds, self.tc, self.biped, self.samples = ds, tc, biped, samples

    def criterion(self, x_ed, x_sd) -> Criterion:
        dt = self.tc / self.samples
        pose = step_pose(plan_step(self.ds, self.tc, x_ed, x_sd, self.biped), self.biped,
                         np.arange(self.samples) * dt)
        if not pose.reachable.all():
            return Criterion(0.0, False, -np.inf)
        z = trace(pose, self.biped, dt)
        return Criterion(float(np.mean(z.distance ** 2)), True, float(np.min(z.margin)))


def _time(ds, tc, biped, start, repeats, optimiser) -> tuple[float, int, float]:
    walls, result = [], None
    for _ in range(repeats):
        started = time.perf_counter()
        result = pattern_search.search(ds, tc, biped, start, optimiser=optimiser,
                                       rate=10.0 if optimiser == "projected" else 1.0)
        walls.append(time.perf_counter() - started)
    return statistics.median(walls), result.evaluations, result.criterion.J


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    biped = table1_biped()
    optimum = pattern_search.search(0.5, 0.9, biped)
    warm_start = (optimum.x_ed, optimum.x_sd)
    print(f"{'gait':>10} {'start':>6} | {'baseline evals':>14} {'ms':>7} | {'family evals':>12} {'ms':>6} | "
          f"{'default evals':>13} {'ms':>6} | {'ratio':>6} {'J change':>9}")
    warm = []
    for ds, tc in GAITS:
        for name, start in (("cold", None), ("warm", warm_start)):
            real = pattern_search.StepFamily
            pattern_search.StepFamily = FreshPlans
            try:
                base_s, base_n, base_j = _time(ds, tc, biped, start, 1, "projected")
            finally:
                pattern_search.StepFamily = real
            family_s, family_n, _ = _time(ds, tc, biped, start, args.repeats, "projected")
            new_s, new_n, new_j = _time(ds, tc, biped, start, args.repeats, "gauss_newton")
            if name == "warm":
                warm.append(new_s)
            print(f"{f'{ds:g}/{tc:g}':>10} {name:>6} | {base_n:>14} {base_s * 1e3:>7.1f} | {family_n:>12} "
                  f"{family_s * 1e3:>6.1f} | {new_n:>13} {new_s * 1e3:>6.1f} | {base_s / new_s:>6.1f} "
                  f"{new_j / base_j - 1:>+9.1e}")
    worst = max(warm)
    print(f"warm search (default), worst of the gaits: {worst * 1e3:.1f} ms; goal <= {GOAL_S * 1e3:.0f} ms: "
          f"{'met' if worst <= GOAL_S else 'missed'} ({worst / GOAL_S:.2f} of it)")


if __name__ == "__main__":
    main()
