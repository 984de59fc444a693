"""``cogait session``: what a recorded session holds.

    cogait session summary FILE [--json S.json]   duration, cycles, records, dropped, faults, overruns
    cogait session export FILE --csv DIR           signals.csv, faults.csv, strides.csv
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cogait.cli.parsing import JsonOutput, check_output_paths, say


def register(subparsers) -> None:
    """Add ``session summary`` and ``session export``."""
    s = subparsers.add_parser("session", help="summarise or export a recorded session (MCAP)",
                              description="Read a session recorded by `cogait serve --record`.")
    commands = s.add_subparsers(dest="session_command", metavar="COMMAND", required=True)
    summary = commands.add_parser("summary", help="duration, cycles, records, dropped, faults, overruns")
    summary.add_argument("file", type=Path, metavar="FILE")
    summary.add_argument("--json", type=Path, default=None, metavar="PATH", help="also write the summary as JSON "
                         "('-': to stdout)")
    summary.set_defaults(handler=run_summary)
    export = commands.add_parser("export", help="the signals, faults and strides as CSV files")
    export.add_argument("file", type=Path, metavar="FILE")
    export.add_argument("--csv", type=Path, required=True, metavar="DIR", help="the folder for the CSV files")
    export.set_defaults(handler=run_export)


def run_summary(args: argparse.Namespace) -> int:
    from cogait.runtime.session_file import read_recording, summary

    check_output_paths(args.json)
    recording = read_recording(args.file)
    result = summary(recording)
    out = JsonOutput(args.json)
    out.show(f"{args.file}: {result['duration_s']:.3f} s, {result['cycles']} cycles, {result['records']} records, "
             f"{result['dropped']} dropped, {len(result['faults'])} faults, {result['overruns']} overruns"
             + ("" if result["complete"] else " (cut short: read up to its last flush)"))
    for fault in result["faults"]:
        out.show(f"  {fault['time_s']:.3f} s {fault['code']} ({fault['priority']}): {fault['detail']}")
    out.write(result)
    return 0


def run_export(args: argparse.Namespace) -> int:
    from cogait.runtime.session_file import export_csv, read_recording

    check_output_paths(figures_dir=args.csv, figures_option="--csv")
    for path in export_csv(read_recording(args.file), args.csv):
        say(f"wrote {path}")
    return 0
