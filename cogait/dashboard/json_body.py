"""A request's body as strict JSON. ``json.loads`` lets through what a command must not carry: a key given twice
(the last one won, so ``{"cmd": "estop", "cmd": "start"}`` started the walk), ``NaN`` and ``Infinity`` (not JSON),
a number no float holds (``1e400`` became inf; a 400-digit integer broke the range checks' formatting), and nesting
deep enough to exhaust the parser's recursion. Each is refused here, before anything reads the command, with a
message that names where it is, what it was and what is allowed.
"""

from __future__ import annotations

import json
import math
import re

from cogait.errors import CogaitError

#: a command is one flat object; a little room for a list value, none for a parser-exhausting tower
MAX_DEPTH = 8
#: an integer beyond this is no setting's value (and past 4300 digits Python refuses to parse it at all)
MAX_DIGITS = 20
_SHOWN = 24  # characters of an offending literal quoted back


class BadRequest(CogaitError, ValueError):
    """A request the dashboard refuses: HTTP ``status`` (400 unless said) and a message that names the field, the
    value and what is allowed."""

    def __init__(self, message: str, status: int = 400):
        super().__init__(message)
        self.status = status


class _Rejected:
    """A literal the parser met but a command may not hold, kept until the walk can say which field held it."""

    def __init__(self, literal: str, allowed: str):
        self.literal, self.allowed = literal, allowed


def _short(text: str) -> str:
    return text if len(text) <= _SHOWN else text[:_SHOWN] + "…"


def _int(literal: str):
    digits = len(literal) - literal.startswith("-")
    if digits > MAX_DIGITS:
        return _Rejected(f"an integer of {digits} digits ({_short(literal)})", f"at most {MAX_DIGITS} digits")
    return int(literal)


def _float(literal: str):
    value = float(literal)
    if not math.isfinite(value):
        return _Rejected(f"{_short(literal)}, beyond a float's range", "a finite number (|x| < 1.8e308)")
    return value


def _constant(literal: str):
    return _Rejected(f"{literal}, which is not JSON", "a finite number")


def _unique(pairs: list[tuple[str, object]]) -> dict:
    seen: dict = {}
    for key, value in pairs:
        if key in seen:  # which one the sender meant is unknowable: a reader that takes either may do harm
            raise BadRequest(f"{key!r}: the key appears more than once in one object; allowed: each key once")
        seen[key] = value
    return seen


_SPECIAL = re.compile(rb'["\\\[\]{}]')


def nesting(raw: bytes, stop_above: int = MAX_DEPTH) -> int:
    """How deep arrays and objects nest in ``raw`` (brackets inside strings do not count), up to the first level
    beyond ``stop_above``: a tower of brackets is judged without reading all of it."""
    level = deepest = 0
    in_string = False
    escaped_at = -1
    for match in _SPECIAL.finditer(raw):
        at, char = match.start(), raw[match.start()]
        if at == escaped_at:
            continue
        if in_string:
            if char == 0x5C:  # backslash: the next byte is escaped
                escaped_at = at + 1
            elif char == 0x22:
                in_string = False
        elif char == 0x22:
            in_string = True
        elif char in (0x5B, 0x7B):
            level += 1
            deepest = max(deepest, level)
            if deepest > stop_above:
                break
        elif char in (0x5D, 0x7D):
            level -= 1
    return deepest


def _check(value, path: str) -> None:
    if isinstance(value, _Rejected):
        raise BadRequest(f"{path}: {value.literal}; allowed: {value.allowed}")
    if isinstance(value, dict):
        for key, item in value.items():
            name = key if key.isascii() and key.isidentifier() else repr(key)
            _check(item, name if path == "the body" else f"{path}.{name}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _check(item, f"{path}[{i}]")


def parse(raw: bytes):
    """The JSON value in ``raw``; :class:`BadRequest` (400) for a body that is empty, not UTF-8, not JSON, nested
    deeper than :data:`MAX_DEPTH`, or that holds a repeated key, NaN, an infinity or an integer of more than
    :data:`MAX_DIGITS` digits."""
    if not raw.strip():
        raise BadRequest('the body is empty; allowed: one JSON object, e.g. {"cmd": "estop"}')
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise BadRequest(f"the body is not UTF-8 (byte {error.start}: {raw[error.start:error.start + 1]!r}); "
                         "allowed: JSON in UTF-8") from None
    depth = nesting(raw)
    if depth > MAX_DEPTH:
        raise BadRequest(f"the body nests arrays or objects more than {MAX_DEPTH} deep; allowed: at most {MAX_DEPTH} "
                         '(a command is one flat object, e.g. {"cmd": "estop"})')
    try:
        value = json.loads(text, object_pairs_hook=_unique, parse_int=_int, parse_float=_float,
                           parse_constant=_constant)
    except json.JSONDecodeError as error:
        raise BadRequest(f"the body is not JSON: {error}; allowed: one JSON object, e.g. "
                         '{"cmd": "estop"}') from None
    _check(value, "the body")
    return value
