"""``cogait reproduce <paper>``: re-run a seed paper's experiments and print its table.

    cogait reproduce jezernik2004 [--json table1.json] [--figures DIR] [--seed 0]

For jezernik2004 (Jezernik, Colombo, Morari 2004): Table I and Figs. 5-7, via
:func:`cogait.sim.reproduce.reproduce_jezernik2004`. A progress bar shows on a terminal only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cogait.cli.parsing import JsonOutput, check_output_paths, int_at_least, say
from cogait.cli.scenario import dump_toml
from cogait.provenance import stamp

PAPERS = ("jezernik2004",)


def register(subparsers) -> None:
    """Add ``reproduce`` with one sub-command per paper."""
    rep = subparsers.add_parser("reproduce", help="reproduce a seed paper's results",
                                description="Re-run a seed paper's experiments in simulation.")
    papers = rep.add_subparsers(dest="paper", metavar="PAPER", required=True)
    j = papers.add_parser("jezernik2004", help="Jezernik, Colombo, Morari 2004: Table I, Figs. 5-7",
                          description="Table I (trajectory-error and torque changes of the three "
                                      "adaptation algorithms) and Figs. 5-7 of Jezernik et al. 2004.")
    j.add_argument("--json", type=Path, default=None, metavar="PATH",
                   help="write the table as JSON, with cogait's version, the git commit and every trial's "
                        "config ('-': to standard output)")
    j.add_argument("--figures", type=Path, default=Path("out/jezernik2004"), metavar="DIR",
                   help="where the figures go (default: out/jezernik2004)")
    j.add_argument("--seed", type=int_at_least("--seed", 0), default=0, metavar="N",
                   help="random seed (default: 0)")
    j.add_argument("--dump-config", action="store_true",
                   help="print every configuration's trial scenario as TOML and exit")
    j.set_defaults(handler=run_jezernik2004)


def run_jezernik2004(args: argparse.Namespace) -> int:
    """Run the reproduction, print the table, then write the figures and the JSON."""
    from cogait.sim.reproduce import reproduce_config, reproduce_jezernik2004

    if args.dump_config:
        say(dump_toml(reproduce_config(args.seed), "cogait reproduce jezernik2004: each configuration's first "
                                                   "trial scenario (under trials, each a --config scenario)"))
        return 0
    check_output_paths(args.json, args.figures)
    report = reproduce_jezernik2004(seed=args.seed, progress=sys.stderr.isatty())
    output = JsonOutput(args.json)
    output.show(report.format_table())
    if args.figures is not None:
        for path in report.plot(args.figures):
            output.show(f"wrote {path}")
    output.write(stamp(reproduce_config(args.seed)) | report.to_dict())
    return 0
