"""``cogait reproduce <paper>``: re-run a seed paper's experiments and print its table.

    cogait reproduce jezernik2004 [--json table1.json] [--figures DIR] [--seed 0]

For jezernik2004 (Jezernik, Colombo, Morari 2004): Table I and Figs. 5-7, via
:func:`cogait.sim.reproduce.reproduce_jezernik2004`. A progress bar shows on a terminal only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cogait.cli.parsing import check_output_paths, int_at_least
from cogait.devices.lokomat.result import write_json_atomic

PAPERS = ("jezernik2004",)


def register(subparsers) -> None:
    """Add ``reproduce`` with one sub-command per paper."""
    rep = subparsers.add_parser("reproduce", help="reproduce a seed paper's results",
                                description="Re-run a seed paper's experiments in simulation.")
    papers = rep.add_subparsers(dest="paper", metavar="PAPER", required=True)
    j = papers.add_parser("jezernik2004", help="Jezernik, Colombo, Morari 2004: Table I, Figs. 5-7",
                          description="Table I (trajectory-error and torque changes of the three "
                                      "adaptation algorithms) and Figs. 5-7 of Jezernik et al. 2004.")
    j.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the table as JSON")
    j.add_argument("--figures", type=Path, default=Path("out/jezernik2004"), metavar="DIR",
                   help="where the figures go (default: out/jezernik2004)")
    j.add_argument("--seed", type=int_at_least("--seed", 0), default=0, metavar="N",
                   help="random seed (default: 0)")
    j.set_defaults(handler=run_jezernik2004)


def run_jezernik2004(args: argparse.Namespace) -> int:
    """Run the reproduction, print the table, then write the JSON and the figures."""
    check_output_paths(args.json, args.figures)
    from cogait.sim.reproduce import reproduce_jezernik2004

    report = reproduce_jezernik2004(seed=args.seed, progress=sys.stderr.isatty())
    print(report.format_table())
    if args.json is not None:
        write_json_atomic(args.json, report.to_dict())
        print(f"wrote {args.json}")
    if args.figures is not None:
        for path in report.plot(args.figures):
            print(f"wrote {path}")
    return 0
