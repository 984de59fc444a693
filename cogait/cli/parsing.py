"""Argument types and the one-line error policy of the cogait command line.

Every bad value is reported as ``cogait: error: <field>: got <value>; allowed: <what> [unit]`` on one
stderr line with exit code 2 (the format of :class:`cogait.errors.ConfigError`). The argparse types
here raise :class:`argparse.ArgumentTypeError` carrying such a message, and :class:`CliParser` prints
argparse's own errors (unknown options, missing arguments) as one line too, without the usage block.
Degrees are converted to radians here, at the edge, and nowhere else in the CLI.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

from cogait.adaptation.jezernik2004.parameterisation import PARAM_NAMES, TrajectoryParams
from cogait.errors import ConfigError

PROG = "cogait"
EXIT_USAGE = 2


def one_line(text: object) -> str:
    """``text`` as a single line (newlines and runs of spaces collapsed)."""
    return " ".join(str(text).split())


def print_error(message: object) -> None:
    """Write ``cogait: error: <message>`` as exactly one line on stderr."""
    print(f"{PROG}: error: {one_line(message)}", file=sys.stderr)


_ARGUMENT_PREFIX = re.compile(r"^argument [^:]+: (?=.*; allowed: )")
_INVALID_CHOICE = re.compile(r"^argument ([^:]+): invalid choice: (.+?) \(choose from (.+)\)$")


def _tidy(message: str) -> str:
    message = one_line(message)
    # Our types already name the option: drop argparse's "argument --x: " in front of them.
    message = _ARGUMENT_PREFIX.sub("", message, count=1)
    m = _INVALID_CHOICE.match(message)
    if m:  # subcommand names: argparse's own choices check
        field, value, allowed = m.groups()
        allowed = ", ".join(part.strip(" '\"") for part in allowed.split(","))
        message = f"{field}: got {value}; allowed: one of {allowed}"
    return message


class CliParser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one stderr line and exit code 2 (no usage block)."""

    def error(self, message: str):  # noqa: D401 - argparse API
        text = _tidy(message)
        if text.startswith("the following arguments are required"):
            text += f" (see {self.prog} --help)"
        print_error(text)
        self.exit(EXIT_USAGE)


def _fail(error: ConfigError):
    raise argparse.ArgumentTypeError(str(error)) from None


def choice(option: str, choices: tuple[str, ...]) -> Callable[[str], str]:
    """Type: one of ``choices``, reported as ``<option>: got 'x'; allowed: one of ...``."""

    def convert(text: str) -> str:
        if text not in choices:
            _fail(ConfigError(option, text, "one of " + ", ".join(choices)))
        return text

    convert.__name__ = option.lstrip("-").replace("-", "_")
    return convert


# numbers as people write them: Python's int() and float() also take "1_000" (a digit group) and "infinity"
_INTEGER = re.compile(r"[+-]?\d+")
_DECIMAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")


def strict_float(text: str) -> float:
    """The decimal number ``text`` (e.g. -4, 0.5, 1e-3); ValueError for anything else ("1_0", "nan", "inf")."""
    if not _DECIMAL.fullmatch(text.strip()):
        raise ValueError(text)
    return float(text)


def int_at_least(option: str, low: int, unit: str = "") -> Callable[[str], int]:
    """Type: an integer >= ``low`` (no fractions, no NaN, no digit groups)."""

    def convert(text: str) -> int:
        value = int(text) if _INTEGER.fullmatch(text.strip()) else None
        if value is None or value < low:
            _fail(ConfigError(option, text, f"an integer >= {low}", unit))
        return value

    convert.__name__ = option.lstrip("-").replace("-", "_")
    return convert


def finite_float(option: str, unit: str = "", positive: bool = False,
                 nonnegative: bool = False) -> Callable[[str], float]:
    """Type: a finite float; with ``positive`` (> 0) or ``nonnegative`` (>= 0)."""
    if positive:
        allowed = "a finite number > 0"
    elif nonnegative:
        allowed = "a finite number >= 0"
    else:
        allowed = "a finite number"

    def convert(text: str) -> float:
        try:
            value = strict_float(text)
        except ValueError:
            value = math.nan
        bad = not math.isfinite(value) or (positive and value <= 0.0) or (nonnegative and value < 0.0)
        if bad:
            _fail(ConfigError(option, text, allowed, unit))
        return value

    convert.__name__ = option.lstrip("-").replace("-", "_")
    return convert


def parse_patient(text: str, option: str = "--patient") -> TrajectoryParams:
    """``"a1=1.05,c1=1,d1=-4,a2=0.95,c2=1,d2=-4"`` -> the patient's desired TrajectoryParams.

    d is in degrees; keys left out stay nominal (a = c = 1, d = 0). Raises ConfigError naming the key,
    the value received and what is allowed for a malformed pair, an unknown or repeated key, a value
    that is not a finite number, or a value outside TrajectoryParams' limits.
    """
    keys = ", ".join(PARAM_NAMES)
    values: dict[str, float] = {}
    for item in str(text).split(","):
        item = item.strip()
        parts = item.split("=")
        # an empty item (",," or a trailing comma) is as malformed as a pair without "=": a value the user
        # meant to type may be missing
        if len(parts) != 2 or not parts[0].strip():
            raise ConfigError(option, item or text, f"comma-separated key=value pairs, keys {keys} (d in deg)")
        key, raw = parts[0].strip(), parts[1].strip()
        if key not in PARAM_NAMES:
            raise ConfigError(f"{option} key", key, f"one of {keys}")
        if key in values:
            raise ConfigError(f"{option} {key}", raw, "each key at most once")
        unit = "deg" if key.startswith("d") else ""
        try:
            value = strict_float(raw)
        except ValueError:
            raise ConfigError(f"{option} {key}", raw, "a finite number", unit) from None
        if not math.isfinite(value):
            raise ConfigError(f"{option} {key}", raw, "a finite number", unit)
        values[key] = value
    try:
        return TrajectoryParams.from_degrees(**values)
    except ConfigError as e:
        raise ConfigError(f"{option} {e.field}", e.value, e.allowed, e.unit) from None


def patient_type(text: str) -> TrajectoryParams:
    """argparse type for ``--patient`` (see :func:`parse_patient`)."""
    try:
        return parse_patient(text)
    except ConfigError as e:
        _fail(e)


patient_type.__name__ = "patient"


STDOUT = "-"  # --json - writes the JSON to standard output


def _nearest_existing(path: Path) -> Path:
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path.cwd()


def _check_writable_folder(option: str, shown: Path, folder: Path) -> None:
    """Refuse ``folder`` unless it, or its nearest existing ancestor, is a folder a file can be created in (probed
    with a file that is removed at once: permissions alone do not tell, e.g. for root or a read-only mount)."""
    existing = _nearest_existing(folder)
    if not existing.is_dir():
        raise ConfigError(option, str(shown), f"a path whose folders can be made ({existing} is a file)")
    try:
        fd, probe = tempfile.mkstemp(dir=existing, prefix=".cogait-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise ConfigError(option, str(shown), f"a writable location (no file can be created in {existing}: "
                                              f"{e.strerror})") from None


def check_output_paths(json_path=None, figures_dir=None, json_option: str = "--json",
                       figures_option: str = "--figures") -> None:
    """Refuse, before any work and writing nothing, output paths that cannot be written: a JSON path that is a
    folder or lies under a file or an unwritable folder, a figures folder that is a file or cannot be made.
    ``json_path`` "-" is standard output."""
    if json_path is not None and str(json_path) != STDOUT:
        path = Path(json_path)
        if path.is_dir():
            raise ConfigError(json_option, str(path), "a file path, not a folder")
        _check_writable_folder(json_option, path, path.parent)
    if figures_dir is not None:
        folder = Path(figures_dir)
        if folder.exists() and not folder.is_dir():
            raise ConfigError(figures_option, str(folder), "a folder (this is a file)")
        _check_writable_folder(figures_option, folder, folder)


def say(*lines: str) -> None:
    """Print to standard output; once its reader has gone (``cogait demo | head -1``), print nothing more and go on
    with the work (the figures and the JSON still get written)."""
    if getattr(say, "closed", False):
        return
    try:
        for line in lines:
            print(line)
        sys.stdout.flush()
    except BrokenPipeError:
        say.closed = True
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # Python's flush at exit must not fail on the closed pipe again
        os.close(devnull)


class JsonOutput:
    """Where a ``--json PATH`` goes: a file, standard output ("-"), or nowhere (None). While the JSON takes
    standard output, the human report (:meth:`show`) goes to stderr."""

    def __init__(self, path):
        self.path = path
        self.to_stdout = path is not None and str(path) == STDOUT

    def show(self, text: str) -> None:
        """Print a line of the report for people."""
        if self.to_stdout:
            print(text, file=sys.stderr)
        else:
            say(text)

    def write(self, payload: dict) -> None:
        """Write ``payload`` where the JSON goes (a file atomically, then a 'wrote' line)."""
        from cogait.devices.lokomat.result import json_text, write_json_atomic

        if self.to_stdout:
            say(json_text(payload))
        elif self.path is not None:
            write_json_atomic(self.path, payload)
            self.show(f"wrote {self.path}")


def note(text: str) -> None:
    """``cogait: note: <text>`` on stderr: a valid run that may not do what its user expects."""
    print(f"{PROG}: note: {one_line(text)}", file=sys.stderr)
