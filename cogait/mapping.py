"""Frozen dataclasses as plain nested mappings, in the structure of the TOML scenario files (tables for nested
dataclasses, arrays for tuples, the desired gait's d in degrees), for JSON provenance and ``--dump-config``."""

from __future__ import annotations

import dataclasses

NONE = "none"  # TOML has no null: an optional field set to None is written as this string


def to_mapping(obj, leave_out: frozenset[str] = frozenset()) -> dict:
    """The mapping of a dataclass: every field, nested dataclasses as mappings; fields named in ``leave_out`` are
    left out. An object with a ``to_degrees`` method (the desired gait) gives that instead."""
    if hasattr(obj, "to_degrees"):
        return obj.to_degrees()
    out = {}
    for f in dataclasses.fields(obj):
        if f.name in leave_out:
            continue
        value = getattr(obj, f.name)
        if value is None:
            out[f.name] = NONE
        elif dataclasses.is_dataclass(value):
            out[f.name] = to_mapping(value)
        elif isinstance(value, tuple):
            out[f.name] = [to_mapping(v) if dataclasses.is_dataclass(v) else v for v in value]
        else:
            out[f.name] = value
    return out
