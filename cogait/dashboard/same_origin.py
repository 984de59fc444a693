"""Same-origin requests only, for what acts (a POST) or streams (the WebSocket). A browser sends a page's Origin
with both, and neither is held back by CORS: without this check, any site open in the therapist's browser could
open the stream or send a command, and only the token stood in the way. Requests without an Origin (scripts,
curl, the CLI's own clients) are not a browser's cross-site ones, and pass.
"""

from __future__ import annotations

from starlette.datastructures import Headers

_SCHEMES = {"http": "http", "ws": "http", "https": "https", "wss": "https"}
_SHOWN = 80  # characters of a refused Origin quoted back


def own_origin(scope) -> str | None:
    """This server's origin as a browser names it, ``scheme://host[:port]`` from the request's Host header; None
    without one."""
    host = Headers(scope=scope).get("host")
    if not host:
        return None
    return f"{_SCHEMES.get(scope.get('scheme', 'http'), 'http')}://{host}".lower()


def refusal(scope) -> str | None:
    """Why a request with an Origin header from elsewhere is refused (403), or None when it may go on."""
    origins = Headers(scope=scope).getlist("origin")
    if not origins:
        return None
    own = own_origin(scope)
    for origin in origins:
        if own is None or origin.lower() != own:
            shown = origin if len(origin) <= _SHOWN else origin[:_SHOWN] + "…"
            return (f"Origin {shown!r} is not this server's ({own or 'unknown: no Host header'}); allowed: the "
                    "dashboard's own page, or a client that sends no Origin (a script, curl)")
    return None
