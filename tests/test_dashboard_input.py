"""What a client may send the dashboard (cogait.dashboard.server and its guards): a bounded body, strict JSON, only
each command's own fields, tokens of any bytes, a WebSocket handshake refused with the README's statuses; and no
request, however malformed, answered with a 500."""

from __future__ import annotations

import json
import os
import threading
import time
from collections import Counter
from urllib.parse import urlencode

import httpx
import pytest
import uvicorn
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from loaded_host import tolerant
from starlette.testclient import WebSocketDenialResponse
from test_cli_serve import free_port
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from cogait.cli.demo import demo_config
from cogait.dashboard.body_limit import LIMIT_BYTES
from cogait.dashboard.server import create_app
from cogait.runtime.host import RuntimeHost

TOKEN = "input-token"
OBSERVER = "input-observer-token"
#: `make test` runs this many fuzzed requests; COGAIT_FUZZ_EXAMPLES=10000 for the long run
FUZZ_EXAMPLES = int(os.environ.get("COGAIT_FUZZ_EXAMPLES", "2000"))


@pytest.fixture(scope="module")
def host():
    """One loop process (demo scenario, 1 kHz) for the module's tests."""
    host = RuntimeHost("lokomat", demo_config(0), tolerant())
    yield host
    host.close()


@pytest.fixture(scope="module")
def client(host):
    """The app in-process, a 500 answered as a 500 (not raised), so that a test can count them."""
    app, _ = create_app(host, TOKEN)
    with TestClient(app, raise_server_exceptions=False) as client:
        yield client


class Live:
    """The app under uvicorn on a free port, in a thread: streaming uploads and real WebSocket handshakes."""

    def __init__(self, app):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=self.port, log_level="warning",
                                                    lifespan="off", ws_per_message_deflate=False))
        self.thread = threading.Thread(target=self.server.run, daemon=True)
        self.thread.start()
        end = time.monotonic() + 20
        while not self.server.started:
            assert time.monotonic() < end and self.thread.is_alive(), "uvicorn did not start"
            time.sleep(0.02)

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(10)


@pytest.fixture(scope="module")
def live(host):
    app, _ = create_app(host, TOKEN)
    served = Live(app)
    yield served
    served.stop()


def _post(client, body: bytes | str, token=TOKEN, headers=None):
    return client.post("/api/command", params={"token": token}, content=body, headers=headers)


def _state(client) -> str:
    return client.get("/api/status", params={"token": TOKEN}).json()["state"]


def _settled(host, client) -> str:
    """The loop out of any e-stop or fault (reset after the brake), stopped, and the rate limit's bucket full."""
    host.commands._tokens = host.commands.burst
    state = _state(client)
    if state in ("homing", "running", "compliant"):
        client.post("/api/command", params={"token": TOKEN}, json={"cmd": "stop"})
    end = time.monotonic() + 5
    while _state(client) != "stopped" and time.monotonic() < end:
        if _state(client) in ("estop", "fault", "braked"):
            host.commands._tokens = host.commands.burst
            client.post("/api/command", params={"token": TOKEN}, json={"cmd": "reset"})
        time.sleep(0.1)
    host.commands._tokens = host.commands.burst
    return _state(client)


# -- the body's size --------------------------------------------------------------------------------------------

def test_a_20_mb_upload_gets_413_while_other_clients_are_answered(live):
    """A 20 MB command body streamed over ~0.5 s (no Content-Length): 413 with a message within 1 s of its last byte,
    and another client's status requests meanwhile each answered within 0.4 s (it was held 1.4 s)."""
    sent = {}

    def chunks():
        yield b'{"cmd": "set", "key": "adaptation.w", "value": ['
        piece = b"0," * (512 * 1024)
        for _ in range(20):
            yield piece
            time.sleep(0.025)
        yield b"0]}"
        sent["end"] = time.monotonic()

    latencies, codes, stop = [], [], threading.Event()

    def poll():
        with httpx.Client(base_url=live.url, timeout=30) as other:
            while not stop.is_set():
                t0 = time.monotonic()
                codes.append(other.get("/api/status", params={"token": TOKEN}).status_code)
                latencies.append(time.monotonic() - t0)
                time.sleep(0.01)

    poller = threading.Thread(target=poll)
    poller.start()
    try:
        time.sleep(0.1)
        with httpx.Client(base_url=live.url, timeout=60) as uploader:
            response = uploader.post("/api/command", params={"token": TOKEN}, content=chunks())
        answered = time.monotonic()
        time.sleep(0.1)
    finally:
        stop.set()
        poller.join(30)
    assert response.status_code == 413, response.text[:200]
    assert f"at most {LIMIT_BYTES} bytes" in response.json()["error"]
    assert answered - sent["end"] < 1.0
    assert len(latencies) >= 10 and set(codes) == {200} and max(latencies) < 0.4, max(latencies)


def test_a_declared_20_mb_body_gets_a_413_that_the_client_reads(live):
    """A 20 MB body with its Content-Length: a 413 naming its size that the client reads (no connection reset),
    within 3 s."""
    body = b'{"cmd": "set", "key": "adaptation.w", "value": "' + b"x" * 20_000_000 + b'"}'
    t0 = time.monotonic()
    response = httpx.post(f"{live.url}/api/command", params={"token": TOKEN}, content=body, timeout=60)
    assert response.status_code == 413 and f"{len(body)} bytes" in response.json()["error"]
    assert time.monotonic() - t0 < 3.0


def test_a_streamed_body_whose_last_chunk_crosses_the_limit_gets_413_at_once(live):
    """Two streamed chunks of 10 kB, the last one over the limit: 413 naming the 20 kB within 1 s (the server must
    not wait for more of a body that has ended)."""
    def chunks():
        yield b'{"cmd": "stop", "pad": "' + b"x" * 10_000
        time.sleep(0.05)
        yield b"x" * 9_974 + b'"}'

    t0 = time.monotonic()
    response = httpx.post(f"{live.url}/api/command", params={"token": TOKEN}, content=chunks(), timeout=30)
    assert response.status_code == 413 and "the body is 20000 bytes" in response.json()["error"]
    assert time.monotonic() - t0 < 1.0


def test_the_body_limit_is_16_kib_exactly(host, client):
    """A body of 16 KiB + 1 byte gets 413 (it started the walk, its padding field ignored); one of 16 KiB is read,
    and its unknown field refused."""
    _settled(host, client)

    def body(size: int) -> bytes:
        head = b'{"cmd": "start", "pad": "'
        return head + b"x" * (size - len(head) - 2) + b'"}'

    over = _post(client, body(LIMIT_BYTES + 1))
    assert over.status_code == 413 and f"{LIMIT_BYTES + 1} bytes" in over.json()["error"]
    at = _post(client, body(LIMIT_BYTES))
    assert at.status_code == 400 and "unknown field 'pad'" in at.json()["error"]
    assert _state(client) == "stopped"


# -- strict JSON ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("raw", ['{"cmd": "estop", "cmd": "start"}', '{"cmd": "start", "cmd": "estop"}',
                                 '{"cmd": "set", "key": "adaptation.w", "value": 1, "value": 2}'])
def test_a_repeated_key_is_refused_and_nothing_happens(host, client, raw):
    """A key given twice: 400 naming it, and neither value acted on (the last one won: an e-stop then start walked)."""
    _settled(host, client)
    estop_sent = host.estop_sent_s
    response = _post(client, raw)
    assert response.status_code == 400
    assert "appears more than once" in response.json()["error"] and "allowed: each key once" in response.json()["error"]
    time.sleep(0.05)
    assert _state(client) == "stopped" and host.estop_sent_s == estop_sent


@pytest.mark.parametrize(("body", "field", "allowed"), [
    ({"cmd": "start", "speed": 3}, "'speed'", "allowed: cmd"),
    ({"cmd": "stop", "now": True}, "'now'", "allowed: cmd"),
    ({"cmd": "reset", "hard": True}, "'hard'", "allowed: cmd"),
    ({"cmd": "set", "key": "adaptation.w", "valeu": 0.4, "value": 0.3}, "'valeu'", "allowed: cmd, key, value"),
    ({"cmd": "set", "key": "adaptation.w", "value": 0.3, "unit": "1"}, "'unit'", "allowed: cmd, key, value"),
    ({"cmd": "adaptation", "enabled": False, "w": 1}, "'w'", "allowed: cmd, enabled"),
])
def test_an_unknown_field_is_refused_naming_it_and_the_allowed_ones(host, client, body, field, allowed):
    """A field the command does not have: 400 naming it and the command's fields, and the command not carried out
    (it was ignored, and the command carried out)."""
    _settled(host, client)
    before = client.get("/api/status", params={"token": TOKEN}).json()["adaptation"]
    response = _post(client, json.dumps(body))
    assert response.status_code == 400, response.text
    assert f"unknown field {field}" in response.json()["error"] and allowed in response.json()["error"]
    time.sleep(0.06)
    after = client.get("/api/status", params={"token": TOKEN}).json()
    assert after["state"] == "stopped"
    assert (after["adaptation"]["enabled"], after["adaptation"]["w"]) == (before["enabled"], before["w"])


def test_an_estop_with_a_stray_field_still_stops_and_says_which_field(host, client):
    """{"cmd": "estop", "reason": ...}: the robot is e-stopped all the same (an e-stop is never refused), and the
    answer is 400 naming the stray field (it was ignored without a word)."""
    _settled(host, client)
    assert _post(client, json.dumps({"cmd": "start"})).status_code == 200
    response = _post(client, json.dumps({"cmd": "estop", "reason": "patient fell"}))
    assert response.status_code == 400
    error = response.json()["error"]
    assert "unknown field 'reason'" in error and "allowed: cmd" in error and "e-stop was sent" in error
    end = time.monotonic() + 1
    while _state(client) != "estop" and time.monotonic() < end:
        time.sleep(0.01)
    assert _state(client) == "estop"
    time.sleep(0.7)  # the compliant hold, then the brake
    _settled(host, client)


@pytest.mark.parametrize(("literal", "said"), [
    ("1" + "0" * 400, "value: an integer of 401 digits"),
    ("-" + "9" * 21, "value: an integer of 21 digits"),
    ("NaN", "value: NaN, which is not JSON"),
    ("Infinity", "value: Infinity, which is not JSON"),
    ("-Infinity", "value: -Infinity, which is not JSON"),
    ("1e400", "value: 1e400, beyond a float's range"),
])
def test_a_number_json_or_a_float_cannot_hold_is_refused_naming_its_field(host, client, literal, said):
    """A 400-digit integer (a 500), NaN, Infinity, 1e400 (read as nan or inf): 400 naming the field, the literal and
    what is allowed."""
    host.commands._tokens = host.commands.burst
    response = _post(client, '{"cmd": "set", "key": "adaptation.w", "value": ' + literal + "}")
    assert response.status_code == 400, response.text
    assert said in response.json()["error"] and "allowed:" in response.json()["error"]


@pytest.mark.parametrize("depth", [9, 5000])
def test_deep_nesting_is_refused_before_it_is_parsed(host, client, depth):
    """Arrays nested 5000 deep (the parser's recursion ran out: a 500) or past the bound of 8: 400 saying how deep
    a body may nest."""
    host.commands._tokens = host.commands.burst
    body = '{"cmd": "set", "key": "adaptation.w", "value": ' + "[" * (depth - 1) + "]" * (depth - 1) + "}"
    response = _post(client, body)
    assert response.status_code == 400 and "more than 8 deep" in response.json()["error"]


# -- tokens and handshakes ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("token", ["é", "tëst-token", "\u2603" * 300, TOKEN + "\u00e9"])
def test_a_token_that_is_not_ascii_gets_401(client, token):
    """A non-ASCII token (compare_digest raised on it: a 500), short or oversized, on every route: 401."""
    assert client.get("/api/status", params={"token": token}).status_code == 401
    assert client.get("/", params={"token": token}, follow_redirects=False).status_code == 401
    assert _post(client, '{"cmd": "estop"}', token=token).status_code == 401
    with pytest.raises(WebSocketDenialResponse) as refused, client.websocket_connect(f"/ws?token={token}"):
        pass
    assert refused.value.status_code == 401


@pytest.mark.parametrize("token", [None, "wrong", "é", "x" * 1000])
def test_uvicorn_refuses_the_websocket_with_401_for_a_bad_token(live, token):
    """Over uvicorn, a WebSocket without the token, with a wrong, non-ASCII or oversized one: the handshake is
    refused with 401 and the message (it was 403, or a 500), as the README says."""
    query = "" if token is None else "?" + urlencode({"token": token})
    with pytest.raises(InvalidStatus) as refused:
        connect(f"ws://127.0.0.1:{live.port}/ws{query}", open_timeout=10).close()
    assert refused.value.response.status_code == 401
    assert b"a valid token is required" in refused.value.response.body


def test_uvicorn_refuses_a_cross_site_websocket_with_403(live):
    """Over uvicorn, a WebSocket with the right token from another site's page (its Origin): refused with 403
    (it streamed); from the server's own origin it streams."""
    url = f"ws://127.0.0.1:{live.port}/ws?token={TOKEN}"
    with pytest.raises(InvalidStatus) as refused:
        connect(url, origin="http://evil.example", open_timeout=10).close()
    assert refused.value.response.status_code == 403 and b"http://evil.example" in refused.value.response.body
    with connect(url, origin=f"http://127.0.0.1:{live.port}", open_timeout=10) as ws:
        assert "channels" in json.loads(ws.recv(10))


# -- fuzzing -------------------------------------------------------------------------------------------------------

_leaf = st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=12)
_json = st.recursive(_leaf, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                                            max_size=4), max_leaves=10)
_keys = st.sampled_from(["adaptation.w", "adaptation.algorithm", "gains.hip_kp", "gains.hip_stiffness",
                         "bounds.a1.low", "bounds.d2.high", "bounds.x.low", "bounds.a1", "nope"]) | st.text(max_size=12)
_commands = st.tuples(
    st.fixed_dictionaries({"cmd": st.sampled_from(["start", "stop", "reset", "estop", "set", "set", "adaptation",
                                                    "fly"]) | st.sampled_from(["set", "adaptation"]) | _json},
                          optional={"key": _keys, "value": st.floats(-1e3, 1e3) | _json,
                                    "enabled": st.booleans() | _json, "sent": st.booleans()}),
    st.dictionaries(st.text(max_size=6), _json, max_size=2),
    st.integers(0, 3),
).map(lambda parts: parts[0] | parts[1] if parts[2] == 0 else parts[0])


def _inserted(parts) -> bytes:
    raw, at, junk = parts
    at = min(at, len(raw))
    return raw[:at] + junk + raw[at:]


_bodies = st.one_of(
    _commands.map(lambda c: json.dumps(c).encode()),  # allow_nan: NaN and Infinity literals too
    _commands.map(lambda c: json.dumps(c).encode()),
    _commands.map(lambda c: json.dumps(c).encode()),
    _json.map(lambda v: json.dumps(v).encode()),
    st.binary(max_size=64),
    st.tuples(_commands.map(lambda c: json.dumps(c).encode()), st.integers(0, 80), st.binary(min_size=1, max_size=3))
    .map(_inserted),
    st.tuples(_json, _json).map(lambda ab: f'{{"cmd": {json.dumps(ab[0])}, "cmd": {json.dumps(ab[1])}}}'.encode()),
    st.integers(15, 600).map(lambda n: b'{"cmd": "set", "key": "adaptation.w", "value": ' + b"9" * n + b"}"),
    st.integers(1, 3000).map(lambda n: b"[" * n + b"]" * n),
    st.integers(1, 3000).map(lambda n: b'{"a":' * n),
    st.integers(LIMIT_BYTES - 40, LIMIT_BYTES + 40).map(lambda n: b'{"cmd": "stop", "pad": "' + b"x" * n + b'"}'),
    _commands.map(lambda c: json.dumps(c).encode("utf-16")),
)
_header = st.binary(max_size=40).map(lambda b: b.replace(b"\r", b"").replace(b"\n", b""))
# weighted to the operator from the page's own origin, so that most bodies get past the guards to the checks
_tokens = st.one_of(st.just(TOKEN), st.just(TOKEN), st.just(TOKEN), st.just(TOKEN), st.none(), st.just(OBSERVER),
                    st.just(""), st.text(max_size=30), st.integers(250, 300).map(lambda n: "t" * n),
                    st.just(TOKEN + "é"))
_origins = st.one_of(st.none(), st.none(), st.none(), st.just(b"http://testserver"), st.just(b"http://testserver"),
                     st.just(b"http://evil.example"), st.just(b"null"), _header)
_content_types = st.one_of(st.none(), st.just(b"application/json"), st.just(b"text/plain"), _header)
_cookies = st.one_of(st.none(), st.none(), st.none(), st.sampled_from(["operator", "observer"]), _header)
_REACHED: Counter = Counter()  # what the fuzzing reached, printed with its run time
_routes = st.sampled_from(["command"] * 6 + ["status", "whoami", "ws"])


@settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])
@given(route=_routes, body=_bodies, token=_tokens, origin=_origins, content_type=_content_types,
       cookie=_cookies)
def _fuzz(client, cookies, route, body, token, origin, content_type, cookie):
    headers = {}
    if origin is not None:
        headers["origin"] = origin
    if content_type is not None:
        headers["content-type"] = content_type
    if isinstance(cookie, str):
        headers["cookie"] = f"{cookies[cookie][0]}={cookies[cookie][1]}".encode()
    elif cookie is not None:
        headers["cookie"] = cookie
    params = {} if token is None else {"token": token}
    client.cookies.clear()
    if route == "ws":
        try:
            with client.websocket_connect("/ws?" + str(httpx.QueryParams(params)), headers=headers) as ws:
                assert "channels" in json.loads(ws.receive_text())
            _REACHED["ws 101"] += 1
            assert origin in (None, b"http://testserver") and token in (None, TOKEN, OBSERVER)
            return
        except WebSocketDenialResponse as refused:
            _REACHED[f"ws {refused.status_code}"] += 1
            assert refused.status_code in (401, 403)
            return
    if route == "command":
        response = client.post("/api/command", params=params, content=body, headers=headers)
    else:
        response = client.get(f"/api/{route}", params=params, headers=headers)
    _REACHED[f"{route} {response.status_code}"] += 1
    assert response.status_code in (200, 400, 401, 403, 409, 413, 429, 503), (response.status_code, response.text)
    if response.status_code != 200:
        assert isinstance(response.json()["error"], str)
    operator = token == TOKEN or (token is None and cookie == "operator")
    foreign = origin not in (None, b"http://testserver")
    if route == "command" and response.status_code == 200:
        assert operator and not foreign


def test_fuzzed_requests_never_get_a_500(host):
    """COGAIT_FUZZ_EXAMPLES (2000 in `make test`) fuzzed requests to /api/command, /api/status, /api/whoami and /ws:
    bodies of arbitrary JSON, raw bytes, repeated keys, huge numbers, deep nesting, sizes about the limit; any
    token, Origin, Content-Type and Cookie. None gets a 500; each refusal is JSON with its message; only the
    operator, from no other site, gets a command through."""
    app, _ = create_app(host, TOKEN, observer=OBSERVER)
    with TestClient(app, raise_server_exceptions=False) as client:
        access_cookies = {}
        for role, token in (("operator", TOKEN), ("observer", OBSERVER)):
            page = client.get("/", params={"token": token}, follow_redirects=False)
            access_cookies[role] = next(iter(page.cookies.items()))
        t0 = time.monotonic()
        try:
            _fuzz(client, access_cookies)
        finally:
            print(f"\n{FUZZ_EXAMPLES} fuzzed requests in {time.monotonic() - t0:.1f} s:",
                  ", ".join(f"{k}: {n}" for k, n in sorted(_REACHED.items())))
            _settled(host, client)
