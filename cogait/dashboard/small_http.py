"""A small HTTP/1.x server for tiny requests that must never wait on one another: one thread, one selector, sockets
that never block.

Why not the standard library's servers: served one connection at a time (``HTTPServer``), a socket opened and left
silent (a browser's preconnect, a stuck or hostile client) holds every request behind it; a thread per connection
(``ThreadingHTTPServer``) has no bound, and a thousand silent sockets exhausted the process's files while the
threads, at the listener's real-time priority on one CPU, starved one another (found in review). Here a request is
handled only once it is whole in the server's own buffer (its head, and as much of its body as ``body_limit``), so
handling never reads from a client; every connection has one deadline from its accept (a client trickling a byte
a second is dropped as a silent one is); at most ``max_connections`` are open (the oldest unanswered one is dropped
for a new one, one that has sent nothing first); and a handler that must wait for something (the loop's
confirmation of an e-stop) returns a :class:`Waiting`, which the loop polls between the others' events instead of
sleeping on it. A connection is read the moment it is accepted (on the loopback a client's request is there by
then), and reads come before accepts in a round, so a flood of new connections cannot push out a request that has
arrived. A handler that raises is answered 500 and the server goes on.

Each connection carries one request and is closed after its answer (HTTP/1.0's rule; ``Connection: close``).
What no server can help: a flood that fills the kernel's backlog of 128 makes a new client's connect wait for its
SYN's retransmission (about 1 s); the robot's hardware e-stop is the backstop for a hostile local user.
"""

from __future__ import annotations

import errno
import http.client
import io
import json
import os
import re
import selectors
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from http import HTTPStatus

#: how often a waiting request is polled [s] (epoll's resolution: a shorter wait is a millisecond all the same)
POLL_S = 0.001
#: accept() errors that mean the process is out of something, which dropping a connection frees
_OUT_OF = {errno.EMFILE, errno.ENFILE, errno.ENOBUFS, errno.ENOMEM}
_DIGITS = re.compile(rb"[0-9]{1,9}")


@dataclass(frozen=True)
class Request:
    """A whole request: its method, target (path and query), headers, body (at most the server's body limit) and
    when it became whole (``time.perf_counter`` [s])."""

    method: str
    target: str
    headers: http.client.HTTPMessage
    body: bytes
    arrived_s: float


@dataclass(frozen=True)
class Reply:
    """An answer: its status, a JSON payload (None: no body) and extra headers."""

    status: int
    payload: dict | None = None
    headers: dict[str, str] = field(default_factory=dict)

    def encode(self) -> bytes:
        body = b"" if self.payload is None else json.dumps(self.payload).encode()
        try:
            phrase = HTTPStatus(self.status).phrase
        except ValueError:
            phrase = ""
        lines = [f"HTTP/1.0 {self.status} {phrase}", f"Content-Length: {len(body)}", "Connection: close"]
        if self.payload is not None:
            lines.append("Content-Type: application/json")
        lines += [f"{name}: {value}" for name, value in self.headers.items()]
        return ("\r\n".join(lines) + "\r\n\r\n").encode("latin-1") + body


@dataclass(frozen=True)
class Waiting:
    """A request whose answer is not known yet: ``poll()`` gives the reply once it is (else None), and at
    ``deadline_s`` (``time.perf_counter``) ``on_timeout()`` gives it instead."""

    poll: Callable[[], Reply | None]
    deadline_s: float
    on_timeout: Callable[[], Reply]


@dataclass
class _Connection:
    sock: socket.socket
    deadline_s: float
    buffer: bytearray = field(default_factory=bytearray)
    waiting: Waiting | None = None


def parse(buffer: bytes, body_limit: int,
          head_limit: int) -> tuple[str, str, http.client.HTTPMessage, bytes] | Reply | None:
    """(method, target, headers, body) of the request at ``buffer``'s start once it is whole (its head, and its body
    up to ``body_limit``: the rest is never read), None while it is not, or the Reply that refuses it (400, 431)."""
    end = buffer.find(b"\r\n\r\n")
    if end > head_limit or (end < 0 and len(buffer) > head_limit):
        return Reply(431, {"error": f"request head over {head_limit} bytes"})
    if end < 0:
        return None
    line, _, rest = bytes(buffer[:end]).partition(b"\r\n")
    parts = line.split(b" ")
    if len(parts) != 3 or not parts[2].startswith(b"HTTP/1."):
        return Reply(400, {"error": "a request line 'METHOD TARGET HTTP/1.x' is required"})
    try:
        headers = http.client.parse_headers(io.BytesIO(rest + b"\r\n\r\n"))
        method, target = parts[0].decode("ascii"), parts[1].decode("ascii")
    except (http.client.HTTPException, UnicodeDecodeError, ValueError):
        return Reply(400, {"error": "malformed request head"})
    if headers.get("Transfer-Encoding") is not None:
        return Reply(400, {"error": "a body of a stated Content-Length only, no Transfer-Encoding"})
    lengths = headers.get_all("Content-Length") or []
    if len(lengths) > 1 or (lengths and not _DIGITS.fullmatch(lengths[0].strip().encode("latin-1", "replace"))):
        return Reply(400, {"error": "Content-Length must be one decimal number"})
    wanted = min(int(lengths[0]) if lengths else 0, body_limit)
    start = end + 4
    if len(buffer) < start + wanted:
        return None
    return method, target, headers, bytes(buffer[start:start + wanted])


class SmallServer:
    """Serves ``handle(request) -> Reply | Waiting`` on ``address`` (a bound, listening socket is made here; ``port``
    is the one it got), each connection at most ``idle_s`` from its accept to its whole request."""

    def __init__(self, address: tuple[str, int], handle: Callable[[Request], Reply | Waiting], *, idle_s: float,
                 body_limit: int = 1024, head_limit: int = 8192, max_connections: int = 64):
        self.handle, self.idle_s = handle, idle_s
        self.body_limit, self.head_limit, self.max_connections = body_limit, head_limit, max_connections
        self.listener = socket.create_server(address, backlog=128)
        self.listener.setblocking(False)
        self.port = self.listener.getsockname()[1]
        self._selector = selectors.DefaultSelector()
        self._selector.register(self.listener, selectors.EVENT_READ)
        self._open: dict[socket.socket, _Connection] = {}  # in the order accepted
        self._spare = os.open(os.devnull, os.O_RDONLY)  # a descriptor to free when out of them (see _accept)

    def serve_forever(self) -> None:
        while True:
            self.serve_once()

    def serve_once(self, longest_s: float = 0.5) -> None:
        """One round: wait for events (at most ``longest_s``, or :data:`POLL_S` while a request waits), handle them,
        answer what waited, drop what is past its deadline."""
        now = time.perf_counter()
        if any(c.waiting is not None for c in self._open.values()):
            timeout = POLL_S
        else:
            timeout = min([longest_s] + [c.deadline_s - now for c in self._open.values()])
        ready = self._selector.select(max(timeout, 0.0))
        for key, _ in ready:  # what has arrived first, then the new connections
            if key.fileobj is not self.listener:
                self._read(self._open.get(key.fileobj))
        if any(key.fileobj is self.listener for key, _ in ready):
            self._accept()
        now = time.perf_counter()
        for connection in list(self._open.values()):
            if connection.waiting is not None:
                waiting = connection.waiting
                reply = self._guarded(waiting.poll)
                if reply is None and now >= waiting.deadline_s:
                    reply = self._guarded(waiting.on_timeout) or Reply(500, {"error": "no answer"})
                if reply is not None:
                    self._answer(connection, reply)
            elif now >= connection.deadline_s:
                self._close(connection)

    @staticmethod
    def _guarded(call):
        """``call()``, or a 500 Reply where it raises: one request's defect must not end the server."""
        try:
            return call()
        except Exception as error:  # noqa: BLE001 - any defect of a handler, answered and survived
            return Reply(500, {"error": f"the listener failed on this request: {type(error).__name__}"})

    def close(self) -> None:
        for connection in list(self._open.values()):
            self._close(connection)
        self._selector.close()
        self.listener.close()
        os.close(self._spare)

    def _accept(self) -> None:
        for _ in range(self.max_connections):  # a round's share: the reads of the next round come first
            try:
                sock, _ = self.listener.accept()
            except BlockingIOError:
                return
            except OSError as error:
                if error.errno not in _OUT_OF:
                    continue  # the new connection's own error (EPROTO, ECONNABORTED...): the next one
                if not self._drop_oldest():
                    self._refuse_one()
                return
            if len(self._open) >= self.max_connections:
                self._drop_oldest()
            sock.setblocking(False)
            connection = _Connection(sock, time.perf_counter() + self.idle_s)
            self._open[sock] = connection
            self._selector.register(sock, selectors.EVENT_READ)
            self._read(connection)  # on the loopback its request is usually there already

    def _refuse_one(self) -> None:
        """Out of descriptors with none to drop: free the spare, take the connection waiting and close it (else it
        stays in the backlog and the listener wakes for it at once, for ever), and keep the spare again."""
        os.close(self._spare)
        try:
            sock, _ = self.listener.accept()
            sock.close()
        except OSError:
            pass
        self._spare = os.open(os.devnull, os.O_RDONLY)

    def _drop_oldest(self) -> bool:
        """Close the oldest connection that has sent nothing, else the oldest whose request is not yet whole; False
        where there is none (every one waits on an answer)."""
        for quiet_only in (True, False):
            for connection in self._open.values():
                if connection.waiting is None and (not quiet_only or not connection.buffer):
                    self._close(connection)
                    return True
        return False

    def _read(self, connection: _Connection | None) -> None:
        if connection is None or connection.waiting is not None:
            return
        try:
            data = connection.sock.recv(65536)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:
            self._close(connection)
            return
        connection.buffer += data
        parsed = parse(connection.buffer, self.body_limit, self.head_limit)
        if parsed is None:
            return
        if isinstance(parsed, Reply):
            self._answer(connection, parsed)
            return
        method, target, headers, body = parsed
        request = Request(method, target, headers, body, time.perf_counter())
        outcome = self._guarded(lambda: self.handle(request))
        if isinstance(outcome, Waiting):
            connection.waiting = outcome
            self._selector.unregister(connection.sock)  # nothing more is read from it
        else:
            self._answer(connection, outcome)

    def _answer(self, connection: _Connection, reply: Reply) -> None:
        try:  # a few hundred bytes: the socket's buffer takes them at once, or the client is gone
            connection.sock.send(reply.encode())
            connection.sock.shutdown(socket.SHUT_WR)
            for _ in range(16):  # what the client sent beyond the request: unread at close, it would reset the reply
                if not connection.sock.recv(65536):
                    break
        except OSError:  # nothing more to read (BlockingIOError), or the client gone
            pass
        self._close(connection)

    def _close(self, connection: _Connection) -> None:
        self._open.pop(connection.sock, None)
        if connection.waiting is None:
            try:
                self._selector.unregister(connection.sock)
            except (KeyError, ValueError):
                pass
        connection.sock.close()
