"""The exoskeleton's H-infinity synthesis as its grid grows (issue 20): for X(rho) affine and constant on L x L
grids of the two scheduling parameters, and on the box's corners with convexity between them (region "box"), the
LMIs solved, the solve's time (cvxpy's compilation and Clarabel's interior-point iterations, this machine), gamma,
eq. (17)'s largest eigenvalue on the report's sample (25 x 25, or six times finer than a larger grid), the bound
over the whole box from that sample and X's curvature, and whether the bound proves the design (below zero).

    python benchmarks/exoskeleton_lmi.py [--grids 2,3,4,5]

The goal: the affine X(rho) on 5 x 5 in at most 10 s. The scheduling (the gaits' M^-1 C sampled, their principal
directions) is computed once, outside the times.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from cogait.control.lpv_hinf import certify, synthesize
from cogait.devices.exoskeleton.body import table1_biped
from cogait.devices.exoskeleton.synthesis_report import certify_sample
from cogait.devices.exoskeleton.tracking_lpv import TrackingDesign, error_plant, gait_couplings, scheduling

GOAL_S = 10.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--grids", default="2,3,4,5", help="grid points per parameter, comma-separated")
    args = parser.parse_args()
    design = TrackingDesign()
    started = time.perf_counter()
    sched = scheduling(gait_couplings(design, table1_biped()), design)
    plant = error_plant(sched, design)
    print(f"scheduling: {len(design.gaits)} gaits sampled, {sched.explained:.1%} of M^-1 C's variance on 2 "
          f"parameters, in {time.perf_counter() - started:.1f} s (outside the times below)")
    print(f"{'basis':>8} {'region':>6} {'grid':>6} {'LMIs':>5} {'solve s':>8} {'gamma':>8} {'max eig sample':>14} "
          f"{'bound, box':>11} {'proven':>6}")
    cases = [(basis, "grid", int(g)) for basis in ("constant", "affine") for g in args.grids.split(",")]
    cases += [("constant", "box", 2), ("affine", "box", 2)]
    for basis, region, grid in cases:
        result = synthesize(plant, replace(design.options, grid=grid, basis=basis, region=region))
        certificate = certify(plant, result, per_axis=certify_sample(result.grid))
        print(f"{basis:>8} {region:>6} {f'{grid}x{grid}':>6} {result.lmi_count:>5} {result.solve_s:>8.2f} "
              f"{result.gamma:>8.4f} {certificate.max_lmi_eigenvalue:>14.2e} {certificate.box_bound:>11.2e} "
              f"{'yes' if certificate.proven else 'no':>6}")
        if basis == "affine" and region == "grid" and grid == 5:
            print(f"{'':>8} goal <= {GOAL_S:.0f} s: {result.solve_s / GOAL_S:.2f} of it "
                  f"({'met' if result.solve_s <= GOAL_S else 'missed'})")


if __name__ == "__main__":
    main()
