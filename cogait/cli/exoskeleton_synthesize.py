"""``cogait exoskeleton synthesize``: the H-infinity tracking feedback of seed 001 (sections III-IV) from quasi-LPV
LMIs, certified between the grid's points and checked by simulation.

    cogait exoskeleton synthesize --json hinf.json
    cogait exoskeleton synthesize --grid 3 --basis constant

prints a summary; ``--json`` writes ``gamma``, ``feasible``, ``grid_points``, ``lmi_count``, ``solve_s``,
``max_lmi_eigenvalue_fine_grid`` (< 0 where the LMIs hold between grid points), ``lmi_bound_box`` and
``certified_box`` (a bound of eq. 17 over the whole parameter box, and whether it proves it), ``l2_gain_simulated``
and the cases behind it, the constant-X design beside it, ``wall_s`` (cogait_version, git_commit and config first).
"""

from __future__ import annotations

import argparse

from cogait.cli import scenario
from cogait.cli.parsing import JsonOutput, check_output_paths, choice, int_at_least
from cogait.cli.scenario import dump_toml
from cogait.mapping import to_mapping


def register(verbs) -> None:
    """Adds the ``synthesize`` verb to ``cogait exoskeleton``."""
    from cogait.control.lpv_hinf import BASES

    p = verbs.add_parser("synthesize", help="the H-infinity tracking feedback from quasi-LPV LMIs",
                         description="Solve seed 001's eq. (17) on a grid of the scheduling parameters (cvxpy, "
                                     "Clarabel), minimising gamma; re-check the LMIs between the grid's points; "
                                     "simulate the closed loop's L2 gain along a step.")
    p.add_argument("--grid", type=int_at_least("--grid", 2), default=None, metavar="L",
                   help="grid points per scheduling parameter (default 5: 5 x 5)")
    p.add_argument("--basis", type=choice("--basis", BASES), default=None, metavar="{" + ",".join(BASES) + "}",
                   help="X(rho) affine in rho (default) or constant")
    scenario.add_request_options(p, "SynthesisRequest", "design.bandwidth_rad_s=15")
    p.set_defaults(handler=run_synthesize)


def build_request(args: argparse.Namespace):
    """The SynthesisRequest the options describe: the --config file, then the explicit options, then --set."""
    from cogait.devices.exoskeleton.synthesis_report import SynthesisRequest

    data = scenario.layered(args.config, {"design.grid": args.grid, "design.basis": args.basis}, args.overrides)
    return scenario.build(SynthesisRequest, data, "")


def run_synthesize(args: argparse.Namespace) -> int:
    from cogait.devices.exoskeleton.body import table1_biped
    from cogait.devices.exoskeleton.synthesis_report import synthesis_report
    from cogait.provenance import stamp

    request = build_request(args)
    if args.dump_config:
        print(dump_toml(to_mapping(request), "cogait exoskeleton synthesize request, resolved (cogait exoskeleton "
                                             "synthesize --config FILE)"))
        return 0
    check_output_paths(args.json)
    output = JsonOutput(args.json)
    _, report = synthesis_report(request, table1_biped())
    d = request.design
    if report["feasible"]:
        where = "the box's corners" if report["region"] == "box" else f"{d.grid}^{report['scheduling']['parameters']}"
        output.show(f"H-infinity, X(rho) {d.basis} on {where}: gamma "
                    f"{report['gamma']:.4f} ({report['lmi_count']} LMIs in {report['solve_s']:.1f} s); on "
                    f"{report['fine_grid_per_axis']}^{report['scheduling']['parameters']} points the largest "
                    f"eigenvalue is {report['max_lmi_eigenvalue_fine_grid']:.2e} "
                    f"({'certified' if report['certified'] else 'NOT certified'}; over the whole box at most "
                    f"{report['lmi_bound_box']:.2e}: {'proven' if report['certified_box'] else 'NOT proven'}); "
                    f"simulated L2 gain "
                    f"{report['l2_gain_simulated']:.4f}, tracking {report['tracking_rms_rad'] * 1e3:.1f} mrad RMS")
    else:
        output.show(f"H-infinity, X(rho) {d.basis} on {d.grid} points per axis: no solution ({report['status']})")
    if "constant_x" in report:
        c = report["constant_x"]
        output.show(f"constant X beside it: gamma {c['gamma']:.4f} ({c['lmi_count']} LMIs in {c['solve_s']:.1f} s)")
    output.write({**stamp(to_mapping(request)), **report})
    return 0 if report["feasible"] else 1
