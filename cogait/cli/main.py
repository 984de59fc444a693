"""Entry point of the ``cogait`` command.

    cogait lokomat simulate [options]      one Lokomat trial (see ``cogait lokomat simulate --help``)
    cogait skywalker cam|simulate|track    the MIT-Skywalker's cam design, offline trial, heel-marker tracking
    cogait exoskeleton pattern [options]   the ZMP exoskeleton's walking pattern (seed 001, section II)
    cogait reproduce jezernik2004          Table I and Figs. 5-7 of Jezernik et al. 2004
    cogait demo                            the default trial; summary, JSON and figures under out/
    cogait serve --device lokomat          the real-time loop and the therapist's dashboard
    cogait session summary|export FILE     a recorded session

Exit codes: 0 success, 2 bad input (one line on stderr naming the field, the value and what is
allowed; nothing written), 1 a file could not be written, 130 interrupted.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from cogait import __version__
from cogait.cli import demo, exoskeleton, lokomat, reproduce, serve, session, skywalker
from cogait.cli.parsing import EXIT_USAGE, PROG, CliParser, print_error
from cogait.errors import CogaitError


def build_parser() -> CliParser:
    """The full argument parser (every sub-parser shares CliParser's one-line errors)."""
    parser = CliParser(prog=PROG, description="Patient-cooperative control of gait-rehabilitation robots.")
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    lokomat.register(commands)
    skywalker.register(commands)
    exoskeleton.register(commands)
    reproduce.register(commands)
    demo.register(commands)
    serve.register(commands)
    session.register(commands)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    os.environ.setdefault("MPLBACKEND", "Agg")  # figures are files; never open a window
    parser = build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except SystemExit as stop:  # --help, --version, or a usage error already reported
        return stop.code if isinstance(stop.code, int) else (0 if stop.code is None else EXIT_USAGE)
    try:
        return int(args.handler(args))
    except CogaitError as e:
        print_error(e)
        return EXIT_USAGE
    except OSError as e:
        print_error(e)
        return 1
    except KeyboardInterrupt:
        print_error("interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
