"""The e-stop listener's HTTP (cogait.dashboard.small_http), served in this process one round at a time: a request
that has arrived is answered however many connections follow it, a handler's defect is a 500 and the server goes
on, a waiting request is answered when its poll says so or at its deadline, and silent connections are closed at
their deadline, not before."""

from __future__ import annotations

import socket
import time

import pytest

from cogait.dashboard.small_http import Reply, SmallServer, Waiting

ESTOP = b"POST /estop HTTP/1.1\r\nHost: x\r\n\r\n"


def _handle(request):
    if request.target == "/boom":
        raise RuntimeError("a defect")
    if request.target == "/later":
        due = request.arrived_s + 0.05
        return Waiting(lambda: Reply(200, {"late": True}) if time.perf_counter() >= due else None,
                       request.arrived_s + 1.0, lambda: Reply(503, {}))
    if request.target == "/never":
        return Waiting(lambda: None, request.arrived_s + 0.1, lambda: Reply(503, {"timed_out": True}))
    return Reply(200, {"path": request.target})


@pytest.fixture
def server():
    s = SmallServer(("127.0.0.1", 0), _handle, idle_s=0.5, max_connections=8)
    yield s
    s.close()


def _client(server, data: bytes = b"") -> socket.socket:
    c = socket.create_connection(("127.0.0.1", server.port), timeout=2)
    if data:
        c.sendall(data)
    return c


def _rounds(server, until, longest_s: float = 3.0) -> None:
    end = time.monotonic() + longest_s
    while not until() and time.monotonic() < end:
        server.serve_once(longest_s=0.01)


def _reply(server, c: socket.socket, longest_s: float = 3.0) -> bytes:
    c.setblocking(False)
    got = bytearray()

    def done():
        try:
            chunk = c.recv(4096)
        except BlockingIOError:
            return False
        got.extend(chunk)
        return not chunk
    _rounds(server, done, longest_s)
    return bytes(got)


def test_a_request_that_has_arrived_is_answered_though_a_flood_of_connections_follows(server):
    """An e-stop sent whole, then 20 connections (more than the 8 kept) before the server's first round: the e-stop
    is answered 200, and the silent ones are the ones dropped."""
    estop = _client(server, ESTOP)
    time.sleep(0.01)
    flood = [_client(server) for _ in range(20)]
    try:
        assert _reply(server, estop).startswith(b"HTTP/1.0 200 ")
    finally:
        for c in (estop, *flood):
            c.close()


def test_a_handler_s_defect_is_a_500_and_the_server_goes_on(server):
    """A request whose handler raises is answered 500 naming the error's type; the next request is answered."""
    boom, ok = _client(server, b"POST /boom HTTP/1.1\r\n\r\n"), _client(server, ESTOP)
    try:
        assert _reply(server, boom).startswith(b"HTTP/1.0 500 ") and _reply(server, ok).startswith(b"HTTP/1.0 200")
    finally:
        boom.close()
        ok.close()


def test_a_waiting_request_is_answered_when_its_poll_says_so_or_at_its_deadline(server):
    """A Waiting's reply comes once its poll gives one (50 ms here), and at its deadline (100 ms) where it never
    does; other requests are answered meanwhile."""
    later, never = _client(server, b"POST /later HTTP/1.1\r\n\r\n"), _client(server, b"POST /never HTTP/1.1\r\n\r\n")
    ok = _client(server, ESTOP)
    try:
        start = time.monotonic()
        assert _reply(server, ok).startswith(b"HTTP/1.0 200") and time.monotonic() - start < 0.05
        assert b'"late": true' in _reply(server, later)
        assert b'"timed_out": true' in _reply(server, never) and time.monotonic() - start >= 0.1
    finally:
        for c in (later, never, ok):
            c.close()


def test_silent_and_unfinished_connections_are_closed_at_their_deadline_not_before(server):
    """A silent connection, one with half a head and one whose stated body never comes: each closed by the server
    between 0.5 s (its deadline from the accept) and 0.8 s, and none before."""
    clients = [_client(server), _client(server, b"POST /estop HTTP/1.1\r\nHo"),
               _client(server, b"POST /estop HTTP/1.1\r\nContent-Length: 500\r\n\r\nab")]
    try:
        start = time.monotonic()
        for c in clients:
            assert _reply(server, c) == b""
        assert 0.5 <= time.monotonic() - start <= 0.8
    finally:
        for c in clients:
            c.close()


def test_the_reply_is_http_1_0_with_its_length_and_a_close(server):
    """The status line, Content-Length, Connection: close and the JSON body, as a browser's fetch reads them."""
    c = _client(server, b"POST /estop?x=1 HTTP/1.1\r\n\r\n")
    try:
        head, _, body = _reply(server, c).partition(b"\r\n\r\n")
        lines = head.split(b"\r\n")
        assert lines[0] == b"HTTP/1.0 200 OK" and b"Connection: close" in lines
        assert f"Content-Length: {len(body)}".encode() in lines and body == b'{"path": "/estop?x=1"}'
    finally:
        c.close()
