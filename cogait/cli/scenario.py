"""Scenario files: a trial's configuration as TOML, with ``--set key=value`` overrides.

Every field of :class:`cogait.devices.lokomat.config.LokomatConfig` can be written in a TOML file;
nested dataclasses are tables, named by their field (``[patient]``, ``[patient.desired]``,
``[adaptation.bounds]``, ``[noise]`` ...). Units are those in the field names; the one exception is
the patient's desired gait, written as at the command line: a1..d2 with d in degrees. An
``[adaptation]`` table starts from the algorithm's default settings and changes only what it names.

    algorithm = "inverse"
    strides = 100
    [patient]
    hip_stiffness_nm_per_rad = 200.0
    [patient.desired]
    a1 = 1.05
    d1 = -4.0
    [adaptation]
    extent_w = 0.1
    [adaptation.bounds]
    hip_d_deg = [-10.0, 10.0]

An optional field is set to None by the string "none" (TOML has no null), e.g.
``offset_extent_w = "none"`` (the direct law's offsets then use extent_w); ``adaptation = "none"`` is the
algorithm's default settings, as a table left out.

``--set patient.desired.d1=-4`` overrides one field (the value is read as a TOML value, or taken as a
string when it is not one). Unknown keys and values of the wrong type are ConfigErrors naming the
dotted field.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from pathlib import Path

from cogait import mapping
from cogait.adaptation.jezernik2004.parameterisation import PARAM_NAMES, TrajectoryParams
from cogait.devices.lokomat.config import LokomatConfig
from cogait.errors import ConfigError, UnknownFieldError
from cogait.mapping import NONE

#: fields that moved, old dotted path -> new one, so that an old scenario file is told where
MOVED = {"noise.velocity_filter_hz": "velocity_filter_hz (the controller's, at the top level)"}


def read_toml(path: Path) -> dict:
    """The TOML file as a dict; unreadable or malformed files are ConfigErrors."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except OSError as e:
        raise ConfigError("--config", str(path), f"a readable TOML file ({e.strerror})") from None
    except tomllib.TOMLDecodeError as e:
        raise ConfigError("--config", str(path), f"valid TOML ({e})") from None


def dump_toml(mapping: dict, header: str = "cogait scenario, resolved: every field in force (cogait lokomat "
                                              "simulate --config FILE)") -> str:
    """``mapping`` as TOML text under a ``header`` comment saying what it is."""
    import tomli_w

    return f"# {header}\n" + tomli_w.dumps(mapping)


def add_request_options(parser, request: str, example: str) -> None:
    """The options every command with a resolved request takes: ``--config`` (a TOML file of ``request``'s fields),
    ``--set KEY=VALUE`` (``example`` shows one), ``--json PATH`` and ``--dump-config``."""
    parser.add_argument("--config", type=Path, default=None, metavar="TOML",
                        help=f"request file (TOML) with any {request} fields (--dump-config writes one)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help=f"override one field, e.g. --set {example} (repeatable)")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH",
                        help="write the result as JSON, with cogait's version, the git commit and the config "
                             "('-': to standard output, the summary then on stderr)")
    parser.add_argument("--dump-config", action="store_true",
                        help="print the resolved request as TOML (a --config file for it) and exit")


def parse_override(text: str) -> tuple[list[str], object]:
    """``"a.b.c=value"`` -> (["a", "b", "c"], value)."""
    key, sep, raw = text.partition("=")
    path = [part.strip() for part in key.split(".")]
    if not sep or not all(path):
        raise ConfigError("--set", text, "key=value with a dotted key, e.g. patient.desired.d1=-4")
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return path, value


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """A copy of ``data`` with each ``--set`` override written into its nested table."""
    out = _deep_copy(data)
    for text in overrides:
        path, value = parse_override(text)
        _put(out, path, value, "--set", text)
    return out


def layered(config: Path | None, options: dict, overrides: list[str]) -> dict:
    """The scenario a command's options describe, in their order of precedence: the ``--config`` file (none when
    ``config`` is None), then the explicit ``options`` ({dotted key: value}; None is an option not given), then
    each ``--set``."""
    data = read_toml(config) if config is not None else {}
    for key, value in options.items():
        if value is not None:
            _put(data, key.split("."), value, key, value)
    return apply_overrides(data, overrides)


def _put(data: dict, path: list[str], value, field: str, shown) -> None:
    """Write ``value`` at ``path`` in the nested tables of ``data`` (made where missing)."""
    node = data
    for part in path[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(field, shown, f"'{part}' is a value, not a table")
        node = child
    node[path[-1]] = value


def _deep_copy(data):
    return {k: _deep_copy(v) for k, v in data.items()} if isinstance(data, dict) else data


def lokomat_config(data: dict) -> LokomatConfig:
    """A LokomatConfig from a scenario mapping (TOML tables as dicts)."""
    data = dict(data)
    adaptation = data.pop("adaptation", None)
    if adaptation == NONE:  # the algorithm's defaults, as a config's mapping writes a None adaptation
        adaptation = None
    config = build(LokomatConfig, data, "")
    if adaptation is not None:
        if not isinstance(adaptation, dict):
            raise ConfigError("adaptation", adaptation, "a table")
        base = config.adaptation_settings()
        settings = build(type(base), adaptation, "adaptation.", base)
        config = dataclasses.replace(config, adaptation=settings)
    return config


def build(cls, data: dict, prefix: str, base=None):
    """An instance of the dataclass ``cls`` from ``data``; fields left out keep ``base``'s or the default."""
    if cls is TrajectoryParams:
        return _trajectory(data, prefix)
    if not isinstance(data, dict):
        raise ConfigError(prefix.rstrip(".") or "scenario", data, "a table")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values = {}
    for key, value in data.items():
        if key not in fields:
            moved = MOVED.get(f"{prefix}{key}")
            raise UnknownFieldError(f"{prefix}{key}", f"{moved} (the field moved there)" if moved
                                    else "one of " + ", ".join(fields))
        current = getattr(base, key) if base is not None else _default(fields[key])
        values[key] = _convert(hints[key], value, f"{prefix}{key}", current)
    try:
        return dataclasses.replace(base, **values) if base is not None else cls(**values)
    except ConfigError as e:  # a dataclass's own check: name the field by its scenario path
        if not prefix or e.field.startswith(prefix):
            raise
        raise ConfigError(prefix + e.field, e.value, e.allowed, e.unit) from None


def _default(field: dataclasses.Field):
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return None


def _trajectory(data, prefix: str) -> TrajectoryParams:
    if not isinstance(data, dict):
        raise ConfigError(prefix.rstrip("."), data, "a table of a1, c1, d1, a2, c2, d2 (d in deg)")
    for key in data:
        if key not in PARAM_NAMES:
            raise UnknownFieldError(f"{prefix}{key}", "one of " + ", ".join(PARAM_NAMES) + " (d in deg)")
    try:
        return TrajectoryParams.from_degrees(**{k: _number(v, f"{prefix}{k}") for k, v in data.items()})
    except ConfigError as e:
        field = e.field if e.field.startswith(prefix) else f"{prefix}{e.field}"
        raise ConfigError(field, e.value, e.allowed, e.unit) from None


def _number(value, field: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(field, value, "a finite number")
    return float(value)


def _convert(hint, value, field: str, current=None):
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if type(None) in args and value == NONE:
            return None
        options = [a for a in args if a is not type(None)]
        return _convert(options[0], value, field, current)
    if dataclasses.is_dataclass(hint):
        return build(hint, value, field + ".", current if dataclasses.is_dataclass(current) else None)
    if origin is tuple and len(args) == 2 and args[1] is Ellipsis:  # tuple[X, ...]: an array of any length
        if not isinstance(value, list | tuple):
            raise ConfigError(field, value, "an array")
        return tuple(_convert(args[0], v, f"{field}[{i}]") for i, v in enumerate(value))
    if origin is tuple:
        if not isinstance(value, list | tuple) or len(value) != len(args):
            raise ConfigError(field, value, f"an array of {len(args)} values")
        return tuple(_convert(a, v, f"{field}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(field, value, "true or false")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(field, value, "an integer")
        return value
    if hint is float:
        return _number(value, field)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(field, value, "a string")
        return value
    raise ConfigError(field, value, f"a value of type {hint}")


def to_mapping(obj) -> dict:
    """The scenario mapping of a config as given, every field (the inverse of :func:`lokomat_config`; d in degrees).
    A None adaptation, the algorithm's defaults, is left out; :meth:`LokomatConfig.to_mapping` resolves them."""
    return mapping.to_mapping(obj, frozenset({"adaptation"}) if getattr(obj, "adaptation", ()) is None
                              else frozenset())
