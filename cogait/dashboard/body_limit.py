"""A bound on a request body, before any route reads it. Commands are a few dozen bytes; a 20 MB body, buffered
and then parsed on the event loop, held every other client for about 1.5 s (an e-stop among them) and stalled
every stream.

A body over the bound is read and thrown away (up to :data:`DRAIN_BYTES` or :data:`DRAIN_S`) before the 413 goes
out: a client still sending when the server closes gets a connection reset instead of the answer, and tells its
user nothing. Past those bounds the server answers and closes anyway.
"""

from __future__ import annotations

import asyncio
import json

from starlette.datastructures import Headers

LIMIT_BYTES = 16 * 1024
DRAIN_BYTES = 64 * 1024 * 1024
DRAIN_S = 10.0


class BodyLimit:
    """ASGI middleware: an HTTP request's body reaches the app whole and at most ``limit_bytes`` long; a longer
    one gets 413 with a message."""

    def __init__(self, app, limit_bytes: int = LIMIT_BYTES, drain_bytes: int = DRAIN_BYTES,
                 drain_s: float = DRAIN_S):
        self.app = app
        self.limit_bytes, self.drain_bytes, self.drain_s = limit_bytes, drain_bytes, drain_s

    async def __call__(self, scope, receive, send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = _content_length(scope)
        if declared is not None and declared > self.limit_bytes:  # refused unread: no byte of it is kept
            if declared <= self.drain_bytes:
                await self._drain(receive, 0)
            await self._refuse(send, f"{declared} bytes (Content-Length)")
            return
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away: nobody to answer
                return
            chunk = message.get("body", b"")
            size += len(chunk)
            if size > self.limit_bytes:
                total, whole = (await self._drain(receive, size)) if message.get("more_body", False) else (size, True)
                await self._refuse(send, f"{total} bytes" if whole else f"more than {total} bytes")
                return
            chunks.append(chunk)
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        replayed = False

        async def replay():
            nonlocal replayed
            if replayed:  # after the body, the server's own messages (a disconnect)
                return await receive()
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}

        await self.app(scope, replay, send)

    async def _drain(self, receive, size: int) -> tuple[int, bool]:
        """Read and drop the rest of the body: the bytes seen, and whether that was all of it."""
        try:
            async with asyncio.timeout(self.drain_s):
                while size <= self.drain_bytes:
                    message = await receive()
                    if message["type"] != "http.request":
                        return size, False
                    size += len(message.get("body", b""))
                    if not message.get("more_body", False):
                        return size, True
        except TimeoutError:
            pass
        return size, False

    async def _refuse(self, send, what: str) -> None:
        body = json.dumps({"error": f"the body is {what}; allowed: at most {self.limit_bytes} bytes (a command is "
                                    'a small JSON object, e.g. {"cmd": "estop"})'}).encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()),
                                (b"connection", b"close")]})
        await send({"type": "http.response.body", "body": body})


def _content_length(scope) -> int | None:
    value = Headers(scope=scope).get("content-length")
    try:
        return int(value) if value is not None else None
    except ValueError:  # the HTTP server refuses a malformed one before the app sees it; a test client may not
        return None
