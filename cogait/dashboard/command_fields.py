"""The fields each command may carry. A field no command reads was taken silently, so a typo (``{"cmd": "set",
"key": "adaptation.w", "valeu": 0.4}``) or a field the sender thought meant something (``{"cmd": "start",
"speed": 3}``) went unnoticed; each is refused, naming it and the command's fields. What a field's value may be is
the host's to check (:meth:`cogait.runtime.host.RuntimeHost.command`), as is a command this table does not know.
"""

from __future__ import annotations

from cogait.dashboard.json_body import BadRequest

#: each command's fields, the required ones first (every one of them is required)
FIELDS: dict[str, tuple[str, ...]] = {
    "start": ("cmd",), "stop": ("cmd",), "reset": ("cmd",), "estop": ("cmd",),
    "set": ("cmd", "key", "value"),
    "adaptation": ("cmd", "enabled"),
}
SHAPE = ('a command is a JSON object with a string "cmd"; allowed: ' + ", ".join(FIELDS)
         + ', e.g. {"cmd": "estop"}')


def check(body) -> dict:
    """``body`` when it is an object whose ``cmd`` is a string and, for a command in :data:`FIELDS`, whose fields
    are exactly that command's; else :class:`BadRequest` (400) naming the field and the ones allowed."""
    if not isinstance(body, dict) or not isinstance(body.get("cmd"), str):
        raise BadRequest(SHAPE)
    cmd = body["cmd"]
    allowed = FIELDS.get(cmd)
    if allowed is None:
        return body  # the host names the commands it knows
    for name in body:
        if name not in allowed:
            raise BadRequest(f"{cmd}: unknown field {name!r} = {_shown(body[name])}; allowed: "
                             + ", ".join(allowed))
    for name in allowed:
        if name not in body:
            raise BadRequest(f"{cmd}: field {name!r} is missing; required: " + ", ".join(allowed))
    return body


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:40] + "…"
