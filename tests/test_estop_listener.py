"""The e-stop's own listener (cogait.dashboard.estop_listener): a request reaches the loop's safe state through
shared memory alone, within a few cycles, and nothing but a valid token from no or the page's own Origin stops it."""

from __future__ import annotations

import http.client
import json
import time

import pytest
from loaded_host import tolerant

from cogait.cli.demo import demo_config
from cogait.dashboard.access import Access
from cogait.dashboard.estop_listener import EstopListener
from cogait.runtime.host import CommandError, RuntimeHost
from cogait.runtime.shared import STATES

PAGE = "http://127.0.0.1:8765"


@pytest.fixture(scope="module")
def served():
    host = RuntimeHost("lokomat", demo_config(0), tolerant())
    listener = EstopListener(host, "tok", 0, origins=(PAGE,))
    yield host, listener
    listener.close()
    host.close()


def _post(listener, path, headers=None):
    connection = http.client.HTTPConnection("127.0.0.1", listener.port, timeout=5)
    connection.request("POST", path, headers=headers or {})
    response = connection.getresponse()
    return response.status, json.loads(response.read() or b"null")


def _walking(host):
    if STATES[int(host.loop.status()[0]["state"])] != "running":
        end = time.monotonic() + 5.0
        while STATES[int(host.loop.status()[0]["state"])] in ("estop", "fault"):  # the hold, the brakes, a reset
            try:
                host.command({"cmd": "reset"})
            except CommandError:
                if time.monotonic() > end:
                    raise
                time.sleep(0.1)
        host.command({"cmd": "start"})
        assert host.loop.wait_for(lambda s: STATES[int(s["state"])] == "running", 15.0)


def test_an_estop_from_the_listener_reaches_the_safe_state_within_a_few_cycles(served):
    """POST /estop: confirmed, the cycle that acted starting within 25 ms of the request's arrival (this host's
    stalls reach 23 ms; the latency's distribution is benchmarks/estop_latency.py's to measure), each of 10 times."""
    host, listener = served
    latencies = []
    for _ in range(10):
        _walking(host)
        status, body = _post(listener, "/estop?token=tok")
        assert status == 200 and body["confirmed"], body
        latencies.append(body["safe_after_ms"])
        assert host.loop.wait_for(lambda s: STATES[int(s["state"])] == "estop", 0.1)
    assert max(latencies) <= 25.0, latencies
    assert any(f["code"] == "ESTOP" and "e-stop listener" in f["detail"] for f in host.loop.faults)


@pytest.mark.parametrize(("path", "headers", "code"), [
    ("/estop?token=wrong", {}, 401),
    ("/estop?token=t%C3%B6k", {}, 401),
    ("/estop", {}, 401),
    ("/estop?token=tok", {"Origin": "http://evil.example"}, 403),
    ("/other?token=tok", {}, 404),
    # the cookie stands for the token (the page's button), but not an observer's, nor a wrong token's value, and a
    # wrong ?token= is refused whatever the cookie says
    ("/estop", {"Cookie": f"{Access('tok').cookie_names['operator']}=wrong"}, 401),
    ("/estop", {"Cookie": f"{Access('tok', 'obs').cookie_names['observer']}=obs"}, 401),
    ("/estop?token=wrong", {"Cookie": f"{Access('tok').cookie_names['operator']}=tok"}, 401),
    ("/estop", {"Cookie": 'a="unterminated'}, 401),
])
def test_only_a_valid_token_from_the_page_or_a_script_stops(served, path, headers, code):
    """A wrong, non-ASCII or missing token is 401, a foreign Origin 403, another path 404; none stops the walk."""
    host, listener = served
    _walking(host)
    before = host.loop.estop_requests()
    status, _ = _post(listener, path, headers)
    assert status == code
    assert host.loop.estop_requests() == before


def test_the_operator_s_cookie_stops_as_the_token_does(served):
    """The page's button sends no token but the operator's cookie, from the page's Origin: confirmed, and the
    answer is readable by that page (CORS with credentials)."""
    host, listener = served
    _walking(host)
    name, value = Access("tok").cookie("operator")
    connection = http.client.HTTPConnection("127.0.0.1", listener.port, timeout=5)
    connection.request("POST", "/estop", headers={"Cookie": f"other=1; {name}={value}", "Origin": PAGE})
    response = connection.getresponse()
    assert response.status == 200 and json.loads(response.read())["confirmed"]
    assert response.getheader("Access-Control-Allow-Origin") == PAGE
    assert response.getheader("Access-Control-Allow-Credentials") == "true"


def test_the_listener_waits_for_its_confirmation_as_long_as_the_loop_may_be_silent():
    """The listener's window for the loop's confirmation is 50 ms, or the loop's stall limit and two cycles where that
    is longer: a loop that confirms before LOOP_STALL would fault it is not reported unconfirmed."""
    from cogait.dashboard.estop_listener import confirm_window_s

    assert confirm_window_s(30.0) == pytest.approx(0.05)
    assert confirm_window_s(250.0) == pytest.approx(0.252)
    assert all(confirm_window_s(ms) >= ms / 1e3 for ms in (5.0, 30.0, 48.0, 250.0, 10_000.0))


def test_a_connection_that_sends_nothing_does_not_hold_back_an_estop(served):
    """Sockets opened and left silent (a browser's preconnect, a stuck client, a hostile one), one that sends half a
    request and one that states a body it never sends: the next e-stop is still confirmed within 1 s, and the
    silent ones are closed by the listener once their 2 s are up (the e-stop they hold is never filed)."""
    import socket

    from cogait.dashboard.estop_listener import IDLE_S

    host, listener = served
    _walking(host)
    quiet = [socket.create_connection(("127.0.0.1", listener.port), timeout=5) for _ in range(4)]
    quiet[-2].sendall(b"POST /estop?token=tok HTTP/1.1\r\nContent-Len")
    quiet[-1].sendall(b"POST /estop?token=tok HTTP/1.0\r\nContent-Length: 500\r\n\r\n")  # the body never comes
    try:
        start = time.monotonic()
        status, body = _post(listener, "/estop?token=tok")
        assert status == 200 and body["confirmed"]
        assert time.monotonic() - start < 1.0
        filed = host.loop.estop_requests()
        for s in quiet:  # each closed by the listener, unanswered: its stream ends
            s.settimeout(IDLE_S + 3.0)
            assert s.recv(1024) == b""
        assert time.monotonic() - start >= IDLE_S - 0.1
        assert host.loop.estop_requests() == filed
    finally:
        for s in quiet:
            s.close()


def test_a_flood_of_connections_and_a_trickle_do_not_hold_back_an_estop(served):
    """300 silent connections (more than the listener keeps: it drops the oldest for each new one) and a client
    trickling a byte every 0.3 s: an e-stop is confirmed within 1 s all the same, and the trickle is dropped at its 2
    s deadline however busy it keeps its socket."""
    import socket

    from cogait.dashboard.estop_listener import IDLE_S, MAX_CONNECTIONS

    host, listener = served
    _walking(host)
    flood = [socket.create_connection(("127.0.0.1", listener.port), timeout=5) for _ in range(300)]
    trickle = socket.create_connection(("127.0.0.1", listener.port), timeout=5)
    try:
        start = time.monotonic()
        status, body = _post(listener, "/estop?token=tok")
        assert status == 200 and body["confirmed"] and time.monotonic() - start < 1.0
        dropped = 0
        for s in flood:
            s.setblocking(False)
            try:
                dropped += s.recv(16) == b""
            except BlockingIOError:
                pass
        assert dropped >= 300 - MAX_CONNECTIONS
        began = time.monotonic()
        with pytest.raises(OSError):  # its close reaches the trickle as a reset or a broken pipe
            while time.monotonic() - began < IDLE_S + 3.0:
                trickle.sendall(b"X")
                time.sleep(0.3)
        assert time.monotonic() - began < IDLE_S + 1.5
    finally:
        for s in (*flood, trickle):
            s.close()


@pytest.mark.parametrize("sent, whole", [
    (b"", None),
    (b"POST /estop?token=tok HTTP/1.1\r\nHost: x\r\n", None),
    (b"POST /estop?token=tok HTTP/1.1\r\nHost: x\r\n\r\n", b""),
    (b"POST /estop HTTP/1.1\r\nContent-Length: 5\r\n\r\nab", None),
    (b"POST /estop HTTP/1.1\r\ncontent-length: 5\r\n\r\nabcde", b"abcde"),
    (b"POST /estop HTTP/1.1\r\nContent-Length: 99999\r\n\r\n" + b"x" * 1024, b"x" * 1024),  # read no further
    (b"POST /estop HTTP/1.1\r\nContent-Length: +5\r\n\r\nabcde", 400),
    (b"POST /estop HTTP/1.1\r\nContent-Length: 5_0\r\n\r\n", 400),
    (b"POST /estop HTTP/1.1\r\nContent-Length: 1\r\nContent-Length: 2\r\n\r\nab", 400),
    (b"POST /estop HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n", 400),
    (b"GARBAGE\r\n\r\n", 400),
    (b"POST /estop HTTP/1.1\r\nX: " + b"y" * 9000, 431),
])
def test_a_request_is_handled_only_once_it_is_whole_and_its_length_is_plain(sent, whole):
    """small_http.parse: None while the head, or the part of the body the server reads (1 kB at most), is still to
    come; the body once whole; 400 for a Content-Length that is not one plain decimal number, a Transfer-Encoding or
    a malformed request line, 431 for a head over 8 kB. Nothing is ever read from a client before this says whole."""
    from cogait.dashboard.small_http import Reply, parse

    parsed = parse(bytearray(sent), 1024, 8192)
    if whole is None:
        assert parsed is None
    elif isinstance(whole, int):
        assert isinstance(parsed, Reply) and parsed.status == whole
    else:
        assert parsed[0] == "POST" and parsed[1].startswith("/estop") and parsed[3] == whole


def test_a_target_that_does_not_parse_is_refused_and_the_listener_goes_on(served):
    """A target urlsplit cannot read ("//[", which raised in the listener and ended its process) and raw bytes
    outside ASCII are 400; the next e-stop is confirmed."""
    import socket

    host, listener = served
    _walking(host)
    for sent in (b"GET //[ HTTP/1.0\r\n\r\n", b"POST /estop?token=t\xf6k HTTP/1.0\r\nCookie: \xff\r\n\r\n"):
        s = socket.create_connection(("127.0.0.1", listener.port), timeout=5)
        s.sendall(sent)
        assert s.recv(1024).startswith(b"HTTP/1.0 400 ")
        s.close()
    status, body = _post(listener, "/estop?token=tok")
    assert status == 200 and body["confirmed"]


def test_the_page_s_preflight_is_allowed_and_a_foreign_one_refused(served):
    """OPTIONS from the dashboard's Origin: 204 with the Origin, POST and credentials allowed (a fetch with a JSON
    Content-Type may ask); from another Origin: 403 without them."""
    _, listener = served
    for origin, code in ((PAGE, 204), ("http://evil.example", 403)):
        connection = http.client.HTTPConnection("127.0.0.1", listener.port, timeout=5)
        connection.request("OPTIONS", "/estop", headers={"Origin": origin,
                                                         "Access-Control-Request-Method": "POST"})
        response = connection.getresponse()
        assert response.status == code
        assert (response.getheader("Access-Control-Allow-Origin") == PAGE) == (code == 204)
        if code == 204:
            assert response.getheader("Access-Control-Allow-Methods") == "POST"
            assert response.getheader("Access-Control-Allow-Credentials") == "true"
