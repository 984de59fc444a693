"""The loop in its own process behind the dashboard's API (cogait.runtime.host, cogait.dashboard.server): the contract's
routes and keys, the token, every command checked, e-stop to the safe state within 2 cycles, the signal stream."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from fastapi.testclient import TestClient
from loaded_host import tolerant
from starlette.testclient import WebSocketDenialResponse

from cogait.cli.demo import demo_config
from cogait.dashboard.server import create_app
from cogait.runtime.host import RuntimeHost
from cogait.runtime.shared import STATES

TOKEN = "test-token"


@pytest.fixture(scope="module")
def served():
    """One loop process (demo scenario, 1 kHz) and its app for the module's tests."""
    host = RuntimeHost("lokomat", demo_config(0), tolerant())
    app, token = create_app(host, TOKEN)
    with TestClient(app) as client:
        yield host, client
    host.close()


def _post(client, body, token=TOKEN):
    return client.post(f"/api/command?token={token}", content=json.dumps(body))


def _status(client):
    response = client.get(f"/api/status?token={TOKEN}")
    assert response.status_code == 200
    return response.json()


def _wait_state(client, state, timeout_s=3.0):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        status = _status(client)
        if status["state"] == state:
            return status
        time.sleep(0.02)
    raise AssertionError(f"not {state}: {_status(client)['state']}")


def _ensure_running(host, client):
    status = _status(client)
    if status["state"] in ("estop", "fault", "safe_hold", "braked"):
        _wait_state(client, "estop" if status["state"] == "estop" else status["state"], 3.0)
        time.sleep(0.6)  # the compliant hold, then the brake
        assert _post(client, {"cmd": "reset"}).status_code == 200
    host.commands._tokens = host.commands.burst  # the tests' own commands must not hit the rate limit
    assert _post(client, {"cmd": "start"}).status_code == 200
    return _wait_state(client, "running")


def test_status_has_the_contract_keys(served):
    """GET /api/status: state, cycle_count, period_jitter_us {p50, p99, max}, overruns, faults, params a1..d2."""
    _, client = served
    status = _status(client)
    assert {"state", "cycle_count", "period_jitter_us", "overruns", "faults", "params"} <= set(status)
    assert {"p50", "p99", "max"} <= set(status["period_jitter_us"])
    assert list(status["params"]) == ["a1", "c1", "d1", "a2", "c2", "d2"]
    assert status["state"] in STATES and isinstance(status["faults"], list)
    time.sleep(0.06)  # past the status cache (50 ms)
    assert _status(client)["cycle_count"] > status["cycle_count"]  # the loop runs


@pytest.mark.parametrize("token", [None, "wrong"])
def test_no_or_a_wrong_token_is_refused(served, token):
    """Without the start-up token every route answers 401 and the WebSocket closes."""
    _, client = served
    query = "" if token is None else f"?token={token}"
    assert client.get(f"/api/status{query}").status_code == 401
    assert client.post(f"/api/command{query}", content='{"cmd": "estop"}').status_code == 401
    assert client.get(f"/{query}").status_code == 401
    with pytest.raises(Exception), client.websocket_connect(f"/ws{query}") as ws:  # noqa: B017 - closed: 1008
        ws.receive_text()
    assert _status(client)["state"] != "estop"  # the refused e-stop did nothing


@pytest.mark.parametrize(("body", "message"), [
    ({"cmd": "fly"}, "unknown command 'fly'"),
    ({"cmd": "set", "key": "adaptation.speed", "value": 1.0}, "unknown key 'adaptation.speed'"),
    ({"cmd": "set", "key": "adaptation.w", "value": "fast"}, "is not a number"),
    ({"cmd": "set", "key": "adaptation.w", "value": 50}, "out of range; allowed: [0, 10]"),
    ({"cmd": "set", "key": "gains.hip_stiffness", "value": -3}, "out of range"),
    ({"cmd": "set", "key": "bounds.a1.low", "value": 1.2}, "exclude the nominal"),
    ({"cmd": "set", "key": "adaptation.algorithm", "value": "magic"}, "allowed: none, inverse, direct, impedance"),
    ({"cmd": "adaptation", "enabled": "yes"}, "allowed: true or false"),
    (["estop"], 'a JSON object with a string "cmd"'),
])
def test_an_invalid_command_is_refused_with_a_message_and_the_loop_goes_on(served, body, message):
    """Unknown command or key, wrong type, out of range: 400 with what is allowed; the loop keeps running."""
    host, client = served
    host.commands._tokens = host.commands.burst
    before = _status(client)
    response = _post(client, body)
    assert response.status_code == 400 and message in response.json()["error"]
    time.sleep(0.06)  # past the status cache (50 ms)
    after = _status(client)
    assert after["cycle_count"] > before["cycle_count"] and after["state"] == before["state"]


def test_a_body_that_is_not_json_is_refused(served):
    """A body that is not JSON: 400."""
    _, client = served
    response = client.post(f"/api/command?token={TOKEN}", content=b"{not json")
    assert response.status_code == 400 and "not JSON" in response.json()["error"]


def test_settings_apply_and_show_in_the_status(served):
    """adaptation.w, a gain, a range and adaptation on/off each answer 200 with the new status."""
    host, client = served
    host.commands._tokens = host.commands.burst
    assert _post(client, {"cmd": "set", "key": "adaptation.w", "value": 0.5}).json()["adaptation"]["w"] == 0.5
    status = _post(client, {"cmd": "set", "key": "gains.hip_stiffness", "value": 450.0}).json()
    assert status["gains"]["gains.hip_stiffness"] == 450.0
    status = _post(client, {"cmd": "set", "key": "bounds.d1.high", "value": 10.0}).json()
    assert status["bounds"]["d1"][1] == pytest.approx(10.0)
    assert _post(client, {"cmd": "adaptation", "enabled": False}).json()["adaptation"]["enabled"] is False
    assert _post(client, {"cmd": "adaptation", "enabled": True}).json()["adaptation"]["enabled"] is True


def test_estop_reaches_the_safe_state_within_two_cycles(served):
    """POST estop while walking: the first cycle in the e-stop state is at most the second cycle to start after the
    server wrote the e-stop (the loop's rows carry the same monotonic clock as the server's); reset needs the brake
    first. Counted in cycles, not periods: a loaded host may hold the loop itself for longer than a period."""
    host, client = served
    _ensure_running(host, client)
    time.sleep(0.2)
    sent = time.perf_counter()
    response = _post(client, {"cmd": "estop"})
    assert response.status_code == 200 and response.json()["state"] == "estop"
    rows, _, _ = host.loop.shared.rows_since(max(0, host.loop.shared.count - 2000))
    names = host.signals.names
    assert sent <= host.estop_sent_s
    after = rows[rows[:, names.index("start")] >= host.estop_sent_s]
    in_estop = np.flatnonzero(after[:, names.index("state")] == STATES.index("estop"))
    assert in_estop.size and in_estop[0] <= 1, f"the e-stop's first cycle is cycle {in_estop[:1]} after it was sent"
    # the fault comes from the loop's process by its pipe, which a loaded host may hold for a while
    end = time.monotonic() + 5.0
    while not any(f["code"] == "ESTOP" and f["priority"] == "high" for f in _status(client)["faults"]):
        assert time.monotonic() < end, _status(client)["faults"]
        time.sleep(0.02)
    refused = _post(client, {"cmd": "reset"})  # during the compliant hold: not yet
    assert refused.status_code == 409 and "brakes first" in refused.json()["error"]
    time.sleep(0.7)
    refused = _post(client, {"cmd": "start"})  # latched
    assert refused.status_code == 409 and "reset first" in refused.json()["error"]
    assert _post(client, {"cmd": "reset"}).json()["state"] == "stopped"


def test_the_websocket_streams_signals_at_50_hz(served):
    """/ws: a header with the channel names, then frames of signal rows at >= 50 Hz with the status in some."""
    host, client = served
    with client.websocket_connect(f"/ws?token={TOKEN}") as ws:
        header = json.loads(ws.receive_text())
        assert header["channels"][:2] == ["cycle", "time"] and "right_hip_angle" in header["channels"]
        start = time.monotonic()
        frames, rows, statuses = 0, 0, 0
        while time.monotonic() - start < 1.0:
            frame = json.loads(ws.receive_text())
            frames += 1
            rows += len(frame["rows"])
            statuses += "status" in frame
    assert frames >= 45 and rows >= 80 and statuses >= 5  # 50 frames, 100 rows, 10 statuses a second


def test_commands_faster_than_the_limit_get_429(served):
    """More commands than the bucket holds, at once: 429 with a message, and the loop goes on."""
    host, client = served
    rate, host.commands.rate = host.commands.rate, 0.0  # no refill while the burst goes out, however slow the host
    host.commands._tokens = host.commands.burst
    try:
        responses = [_post(client, {"cmd": "adaptation", "enabled": True}) for _ in range(host.commands.burst + 5)]
    finally:
        host.commands.rate, host.commands._tokens = rate, host.commands.burst
    codes = [r.status_code for r in responses]
    assert codes == [200] * host.commands.burst + [429] * 5
    assert "too many commands" in responses[-1].json()["error"]


def test_the_page_and_its_chart_package_are_served(served):
    """The page (through the cookie its URL sets, the token no longer written into it), and uPlot from the npm
    package (installed by make setup) under /static."""
    _, client = served
    try:
        page = client.get(f"/?token={TOKEN}")
        assert page.status_code == 200 and "EMERGENCY STOP" in page.text and TOKEN not in page.text
    finally:
        client.cookies.clear()  # the module's other tests say their token themselves
    script = client.get(f"/static/uPlot.iife.min.js?token={TOKEN}")
    assert script.status_code == 200 and "uPlot" in script.text


def test_the_loop_keeps_its_rate_under_status_polling(served):
    """Polling the status 200 times as fast as possible does not slow the loop: the cycles' median period during the
    polling is the period, and in at least two of three rounds their 90th percentile is within half a period of the
    deadline, or no worse than in as many cycles just after without polling (the host's own load, which a full test
    run puts on this 2-core host, is no slowing, and a burst of it spoils one round, not three; a status that cost
    the loop time would lengthen 200 of the cycles in every round)."""
    host, client = served
    first = _status(client)
    period = 1.0 / host.options.rate_hz

    def periods_since(start):
        rows, _, _ = host.loop.shared.rows_since(start)
        return np.diff(rows[:, host.signals.names.index("start")]) / period

    polled_all, rounds = [], []
    for _ in range(3):
        start = host.loop.shared.count
        for _ in range(200):
            _status(client)
        polled = periods_since(start)
        start = host.loop.shared.count
        time.sleep(len(polled) * period)
        quiet = periods_since(start)
        assert len(polled) > 100
        polled_all.append(polled)
        rounds.append((np.quantile(polled, 0.9), np.quantile(quiet, 0.9)))
    assert np.median(np.concatenate(polled_all)) == pytest.approx(1.0, abs=0.05)
    kept = [p90 < max(1.5, quiet_p90 + 0.5) for p90, quiet_p90 in rounds]
    assert sum(kept) >= 2, rounds
    assert np.isfinite(first["period_jitter_us"]["p99"])


@pytest.mark.parametrize("token", [None, "wrong"])
def test_the_websocket_refuses_a_bad_token_with_401(served, token):
    """/ws without the token or with a wrong one: the handshake is refused with 401 and the message, as the README
    says (it was closed with 1008, which servers answer with 403)."""
    _, client = served
    query = "" if token is None else f"?token={token}"
    with pytest.raises(WebSocketDenialResponse) as refused, client.websocket_connect(f"/ws{query}"):
        pass
    assert refused.value.status_code == 401 and "valid token" in refused.value.json()["error"]


def test_a_post_from_another_sites_page_is_refused_with_403(served):
    """A POST with the right token but another site's Origin: 403 naming it, and nothing done (an e-stop not sent);
    from the server's own origin, or with no Origin (a script), the command goes through."""
    host, client = served
    _ensure_running(host, client)  # not in the e-stop, whatever the tests before left
    estop_sent = host.estop_sent_s
    for origin in ("http://evil.example", "null", "http://testserver:8080", "https://testserver"):
        refused = client.post(f"/api/command?token={TOKEN}", content='{"cmd": "estop"}', headers={"Origin": origin})
        assert refused.status_code == 403 and repr(origin) in refused.json()["error"]
    assert host.estop_sent_s == estop_sent and _status(client)["state"] != "estop"
    body = '{"cmd": "adaptation", "enabled": true}'
    assert client.post(f"/api/command?token={TOKEN}", content=body,
                       headers={"Origin": "http://testserver"}).status_code == 200
    assert client.post(f"/api/command?token={TOKEN}", content=body).status_code == 200


def test_the_start_up_url_trades_the_token_for_a_cookie_that_opens_every_route(served):
    """/?token=T answers 303 to ./ with the token as an HttpOnly, SameSite=Strict cookie (the page carried the token in
    its URL and its HTML); with that cookie alone the page, its files, the status, the stream and commands work;
    a wrong cookie opens nothing."""
    host, _ = served
    app, _ = create_app(host, TOKEN)
    with TestClient(app) as browser:
        first = browser.get(f"/?token={TOKEN}", follow_redirects=False)
        assert first.status_code == 303 and first.headers["location"] == "./"
        cookie = first.headers["set-cookie"].lower()
        assert "httponly" in cookie and "samesite=strict" in cookie and "path=/" in cookie
        assert TOKEN in first.headers["set-cookie"]
        browser.cookies = first.cookies
        page = browser.get("/")
        assert page.status_code == 200 and TOKEN not in page.text and 'data-role="operator"' in page.text
        assert browser.get("/static/dashboard.js").status_code == 200
        assert browser.get("/api/status").json()["state"] in STATES
        assert browser.get("/api/whoami").json() == {"role": "operator"}
        with browser.websocket_connect("/ws") as ws:
            assert "channels" in json.loads(ws.receive_text())
        host.commands._tokens = host.commands.burst
        reply = browser.post("/api/command", json={"cmd": "adaptation", "enabled": True},
                             headers={"Origin": "http://testserver"})
        assert reply.status_code == 200 and reply.json()["adaptation"]["enabled"] is True
        name = next(iter(first.cookies))
        browser.cookies = {name: "not-the-token"}
        assert browser.get("/api/status").status_code == 401 and browser.get("/").status_code == 401


OBSERVER = "observer-token"


def test_an_observer_link_shows_the_session_and_every_post_gets_403(served):
    """create_app(observer=...): with the observer's token the page (controls hidden), status, whoami and stream
    work; every command, the e-stop among them, gets 403 "read-only observer link" and does nothing; the operator's
    token is unchanged, and observer=True makes a fresh token of its own."""
    host, operator_client = served
    app, token = create_app(host, TOKEN, observer=OBSERVER)
    assert token == TOKEN and app.state.observer_token == OBSERVER
    before = _status(operator_client)
    estop_sent = host.estop_sent_s
    with TestClient(app) as observer:
        page = observer.get(f"/?token={OBSERVER}")  # through the cookie
        assert page.status_code == 200 and 'data-role="observer"' in page.text and OBSERVER not in page.text
        assert observer.get("/api/whoami").json() == {"role": "observer"}
        assert observer.get("/api/status").json()["state"] == before["state"]
        with observer.websocket_connect("/ws") as ws:
            assert "channels" in json.loads(ws.receive_text()) and "rows" in json.loads(ws.receive_text())
        observer.cookies.clear()
        for body in ({"cmd": "estop"}, {"cmd": "start"}, {"cmd": "stop"}, {"cmd": "reset"},
                     {"cmd": "adaptation", "enabled": False}, {"cmd": "set", "key": "adaptation.w", "value": 0.1}):
            for query in (f"?token={OBSERVER}", ""):
                if not query:
                    observer.get(f"/?token={OBSERVER}")  # the cookie
                refused = observer.post(f"/api/command{query}", json=body)
                assert refused.status_code == 403 and "read-only observer link" in refused.json()["error"]
        assert observer.get(f"/api/whoami?token={TOKEN}").json() == {"role": "operator"}
    time.sleep(0.06)  # past the status cache (50 ms)
    after = _status(operator_client)
    assert host.estop_sent_s == estop_sent and after["state"] == before["state"]
    assert after["adaptation"]["w"] == before["adaptation"]["w"]
    fresh, _ = create_app(host, TOKEN, observer=True)
    assert fresh.state.observer_token not in (None, TOKEN, OBSERVER) and len(fresh.state.observer_token) >= 24
