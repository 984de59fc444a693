"""``cogait session``: what a recorded session holds.

    cogait session summary FILE [--json S.json]   duration, cycles, records, dropped, faults, overruns, commands,
                                                  how the file ends; with --json also S.toml, the scenario
    cogait session export FILE --csv DIR           signals.csv, faults.csv, strides.csv, commands.csv

``--json S.json`` also writes ``S.toml`` beside it: the session's scenario resolved (every field in force, as
``cogait lokomat simulate --dump-config`` prints it), a ``--config`` file for ``cogait serve`` and ``cogait lokomat
simulate`` that runs the same session again. The JSON's ``config`` is the same scenario.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from cogait.cli.parsing import STDOUT, JsonOutput, check_output_paths, note, say
from cogait.errors import ConfigError


def register(subparsers) -> None:
    """Add ``session summary`` and ``session export``."""
    s = subparsers.add_parser("session", help="summarise or export a recorded session (MCAP)",
                              description="Read a session recorded by `cogait serve --record`.")
    commands = s.add_subparsers(dest="session_command", metavar="COMMAND", required=True)
    summary = commands.add_parser("summary", help="duration, cycles, records, dropped, faults, overruns, commands",
                                  description="Summarise a recording, and say how it ends: complete, recording "
                                              "failed at t s (a full disk), cut short at byte N (killed), or "
                                              "corrupt at byte N (what precedes it is read).")
    summary.add_argument("file", type=Path, metavar="FILE")
    summary.add_argument("--json", type=Path, default=None, metavar="PATH",
                         help="also write the summary as JSON ('-': to stdout) and, beside a file S.json, S.toml: "
                              "the session's resolved scenario, a --config file for `cogait serve` and `cogait "
                              "lokomat simulate`")
    summary.set_defaults(handler=run_summary)
    export = commands.add_parser("export", help="the signals, faults, strides and commands as CSV files",
                                 description="Write signals.csv (the state by name), faults.csv, strides.csv (one "
                                             "column a parameter, d in deg) and commands.csv; each header with its "
                                             "unit in brackets.")
    export.add_argument("file", type=Path, metavar="FILE")
    export.add_argument("--csv", type=Path, required=True, metavar="DIR", help="the folder for the CSV files")
    export.set_defaults(handler=run_export)


def scenario_path(json_path: Path) -> Path:
    """Where ``--json S.json`` puts the scenario: S.toml beside it."""
    json_path = Path(json_path)
    return json_path.with_name(json_path.name + ".toml") if json_path.suffix == ".toml" else \
        json_path.with_suffix(".toml")


def resolved_scenario(config) -> dict | None:
    """The recorded configuration as the scenario in force (the Lokomat's, the one device that serves), or None
    when it is not one."""
    from cogait.cli.scenario import lokomat_config

    if not isinstance(config, dict):
        return None
    try:
        return lokomat_config(config).to_mapping()
    except ConfigError as error:
        note(f"the recording's config is not a scenario cogait can run again ({error}); no TOML written")
        return None


def _write_text_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        raise OSError(e.errno, f"cannot write {path}: {e.strerror}") from None


def run_summary(args: argparse.Namespace) -> int:
    from cogait.runtime.session_file import ending_text, read_recording, summary

    toml_path = None if args.json is None or str(args.json) == STDOUT else scenario_path(args.json)
    check_output_paths(args.json)
    check_output_paths(toml_path)
    result = summary(read_recording(args.file))
    scenario = resolved_scenario(result["config"])
    if scenario is not None:
        result["config"] = scenario
    out = JsonOutput(args.json)
    ending = ending_text(result)
    out.show(f"{args.file}: {result['duration_s']:.3f} s, {result['cycles']} cycles, {result['records']} records, "
             f"{result['dropped']} dropped, {len(result['faults'])} faults, {result['overruns']} overruns, "
             f"{result['commands']} commands" + (f" ({ending})" if ending else ""))
    for fault in result["faults"]:
        out.show(f"  {fault['time_s']:.3f} s {fault['code']} ({fault['priority']}): {fault['detail']}")
    out.write(result)
    if toml_path is not None and scenario is not None:
        from cogait.cli.scenario import dump_toml

        _write_text_atomic(toml_path, dump_toml(scenario, f"cogait scenario of the session {args.file}, resolved "
                                                          "(cogait serve --config FILE, cogait lokomat simulate "
                                                          "--config FILE)"))
        out.show(f"wrote {toml_path}")
    return 0


def run_export(args: argparse.Namespace) -> int:
    from cogait.runtime.session_file import ending_text, export_csv, read_recording, summary

    check_output_paths(figures_dir=args.csv, figures_option="--csv")
    recording = read_recording(args.file)
    ending = ending_text(summary(recording))
    if ending:
        note(f"{args.file}: {ending}")
    for path in export_csv(recording, args.csv):
        say(f"wrote {path}")
    return 0
