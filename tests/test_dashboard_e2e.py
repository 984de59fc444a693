"""The dashboard end to end: headless Debian Chromium, driven by Playwright's Python client, against `cogait serve`;
clicks the controls, checks that the loop reacts and that the page says what the status says, in the units it
names, and saves a screenshot."""

from __future__ import annotations

import json
import os
import shutil
import signal
import time
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from loaded_host import TOLERANT_SERVER_TIMEOUT_S, TOLERANT_STALL_MS, TOLERANT_WATCHDOG_S
from test_cli_serve import Served

CHROMIUM = "/usr/bin/chromium"
# what this machine's closed network needs: no background connections, no GPU, a fresh profile
FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         # the tests keep two pages open at once: neither may be throttled as a background or hidden one
         "--disable-background-timer-throttling", "--disable-renderer-backgrounding",
         "--disable-backgrounding-occluded-windows"]

# how often a wait evaluates its condition [ms]: Playwright's default polls at each animation frame, which a loaded
# host's renderer stops producing for a page at times (a CI run timed out on a page that had shown 714 frames)
POLL_MS = 100

# the page's colours (dashboard.css): IEC 60601-1-8's high red, medium amber, low blue; grey for a neutral state
RED, AMBER, BLUE, GREY = "rgb(198, 40, 40)", "rgb(240, 160, 0)", "rgb(21, 101, 192)", "rgb(107, 114, 128)"
# each chart (its element, its uPlot instance on window.cogait.charts) and its axes' labels
CHARTS = {"chart-hip": ("hip", ["time [s]", "angle [deg]"]), "chart-knee": ("knee", ["time [s]", "angle [deg]"]),
          "chart-torque": ("torque", ["time [s]", "torque [N m]"]),
          "chart-timing": ("timing", ["time [s]", "time [µs]"]),
          "chart-params-ac": ("paramsAC", ["stride", "a, c [1]"]), "chart-params-d": ("paramsD", ["stride", "d [deg]"])}


@pytest.fixture(scope="module")
def debian_chromium():
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make setup` (or `make test`) installs Debian's chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        instance = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        yield instance
        instance.close()


# a loop silence that this shared 2-core host's load makes (LOOP_STALL above 30 ms) is the runtime's subject
# (test_runtime_watchdogs), not the page's: these sessions allow 250 ms (the drives' own 50 ms watchdog stays)
# a loaded host's limits (tests/loaded_host.py): the browser and the suite share 2 cores with the loop
SERVE = ("--stall-ms", str(TOLERANT_STALL_MS), "--drive-watchdog-s", str(TOLERANT_WATCHDOG_S), "--server-timeout",
         str(TOLERANT_SERVER_TIMEOUT_S))


#: the pages a test opened, closed after it: a page left open reconnects to its dead server every second and
#: keeps its timers and charts running beside the next test's pages on this 2-core host
_PAGES: list = []


@pytest.fixture(autouse=True)
def _close_pages():
    yield
    while _PAGES:
        try:
            _PAGES.pop().close()
        except Exception:  # noqa: S110 - a page already gone with its browser
            pass


def _open(browser, url: str, width: int = 1400, height: int = 1000):
    page = browser.new_page(viewport={"width": width, "height": height})
    _PAGES.append(page)
    _watch(page)
    page.goto(url)
    _streams(page)
    return page


def _watch(page) -> None:
    """Keep the page's console errors and uncaught exceptions, for a failure's message."""
    page.cogait_errors = []
    page.on("console", lambda m: m.type == "error" and page.cogait_errors.append(m.text))
    page.on("pageerror", lambda e: page.cogait_errors.append(str(e)))


def _streams(page, frames: int = 10, timeout: float = 30000) -> None:
    """Wait until the page has handled more than ``frames`` WebSocket frames; say what the page had if not."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        _until(page, f"window.COGAIT_FRAMES > {frames}", timeout=timeout)
    except PlaywrightTimeout:
        seen = page.evaluate("({frames: window.COGAIT_FRAMES, state: document.getElementById('state').dataset.state,"
                             " alarms: document.getElementById('alarms').textContent})")
        raise AssertionError(f"the page streamed no {frames} frames in {timeout / 1000:.0f} s: {seen}; "
                             f"its errors: {page.cogait_errors}") from None


def _until(page, expression: str, timeout: float = 30000) -> None:
    """Wait until ``expression`` is true in ``page``, evaluated every POLL_MS. Where Playwright's wait times out,
    the expression is evaluated once more before the timeout counts: in a CI run the page had streamed 353 frames
    when its wait for 10 timed out, its polling starved on the loaded host while the page itself was well."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        page.wait_for_function(expression, timeout=timeout, polling=POLL_MS)
    except PlaywrightTimeout:
        if not page.evaluate(f"Boolean({expression})"):
            raise


def _state_is(page, state: str, timeout: float = 30000) -> None:
    """Wait until the page shows ``state``; say what the page showed and said if not."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        _until(page, f"document.getElementById('state').dataset.state === {state!r}", timeout=timeout)
    except PlaywrightTimeout:
        seen = page.evaluate("({state: document.getElementById('state').dataset.state, frames: window.COGAIT_FRAMES,"
                             " message: document.getElementById('message').textContent,"
                             " alarms: document.getElementById('alarms').textContent})")
        raise AssertionError(f"the page never showed {state!r} in {timeout / 1000:.0f} s: {seen}; "
                             f"its errors: {page.cogait_errors}") from None


def _style(page, selector: str, prop: str = "background-color") -> str:
    return page.eval_on_selector(selector, f"e => getComputedStyle(e).getPropertyValue({prop!r})")


def _style_is(page, selector: str, value: str, prop: str = "background-color") -> None:
    """Wait until the first element of ``selector`` has that computed style (the page redraws as statuses arrive)."""
    _until(page, f"(document.querySelector({selector!r}) && getComputedStyle(document.querySelector("
                 f"{selector!r})).getPropertyValue({prop!r})) === {value!r}", timeout=30000)


def _present(page, selector: str, present: bool = True, timeout: float = 30000) -> None:
    """Wait until an element matches ``selector`` (or, ``present`` False, none does), polled as _until polls:
    Playwright's wait_for_selector checks at animation frames, which a page behind another stops getting (a CI run
    timed out with the element found and visible)."""
    test = "!==" if present else "==="
    _until(page, f"document.querySelector({selector!r}) {test} null", timeout=timeout)


def _press_estop(page) -> None:
    """The e-stop button's click as the page's own DOM event: what the page does with a press is the claim here, and
    a real mouse click waits for the renderer to acknowledge it, which a loaded host held past 30 s in a CI run
    (the test of the drives above keeps real clicks and counts their requests)."""
    page.dispatch_event("#estop", "click")


def _message_has(page, text: str) -> None:
    """Wait until the page's message line says ``text`` (a command's answer may come after the stream's status; on
    a loaded host, over 10 s after it in a CI run)."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    try:
        _until(page, f"document.getElementById('message').textContent.includes({text!r})", timeout=30000)
    except PlaywrightTimeout:
        said = page.text_content("#message")
        raise AssertionError(f"the page's message never said {text!r} in 30 s; it says {said!r}") from None


def _reset_when_braked(served) -> None:
    """Reset the session once the e-stop's compliant hold has ended in the brakes (409 before)."""
    def reset() -> bool:
        try:
            return served.call("/api/command", {"cmd": "reset"})["state"] == "stopped"
        except urllib.error.HTTPError as refused:
            assert refused.code == 409
            return False

    assert _wait(reset, 10.0, 0.3)


def _wait(predicate, timeout_s: float, step_s: float = 0.1) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step_s)
    return predicate()


def test_the_dashboard_drives_the_loop(debian_chromium, tmp_path):
    """Start, extent w, adaptation off, a refused gain (its error beside the field, the field back to the value in
    force), stop (a grey 'braked'), e-stop (one click, one request, no dialog; a red badge and a red alarm), reset
    (the e-stop's fault greyed as cleared): each reaches the loop, whose status the page and the API agree on; the
    signals stream; a screenshot is saved."""
    served = Served(*SERVE)
    try:
        page = _open(debian_chromium, served.url)
        dialogs, estops = [], []
        page.on("dialog", lambda dialog: (dialogs.append(dialog.message), dialog.dismiss()))
        # an e-stop request: to the e-stop listener (the button's first path), or an estop command to the server
        page.on("request", lambda r: estops.append(r.url) if r.method == "POST" and (
            r.url.endswith("/estop") or r.url.endswith("api/command")
            and json.loads(r.post_data or "{}") == {"cmd": "estop"}) else None)
        page.click("#start")
        _state_is(page, "running")
        assert served.call("/api/status")["state"] == "running"
        assert _style(page, "#state") == "rgb(42, 138, 62)"  # green

        page.fill("#w", "0.4")
        page.click("#apply-adaptation")
        _until(page, "document.getElementById('message').textContent.includes('adaptation.w')")
        assert served.call("/api/status")["adaptation"]["w"] == 0.4

        page.uncheck("#adaptation")
        _until(page, "document.getElementById('message').textContent.startsWith('adaptation')")
        assert served.call("/api/status")["adaptation"]["enabled"] is False

        # finding 8: a refused value is said beside its field, which goes back to the value in force
        field = "input[data-key='gains.hip_stiffness']"
        page.fill(field, "-5")
        page.click("#apply-gains")
        _until(page, "document.getElementById('message').textContent.includes('out of range')")
        in_force = served.call("/api/status")["gains"]["gains.hip_stiffness"]
        assert in_force > 0  # refused, not applied
        beside = page.text_content(".field-error[data-for='gains.hip_stiffness']")
        assert "out of range" in beside and "gains.hip_stiffness" in beside
        _until(page, f"document.querySelector({field!r}).value === {str(int(in_force))!r}", timeout=10000)

        # finding 6: a plain stop brakes, and braked is neutral (grey), not red
        page.click("#stop")
        _state_is(page, "braked")
        assert _style(page, "#state") == GREY
        page.click("#start")  # homing back to the walk's posture, then walking
        _state_is(page, "running", timeout=20000)

        page.wait_for_timeout(2500)  # a few seconds of walking on the charts
        before = served.call("/api/status")["cycle_count"]
        page.click("#estop")
        _state_is(page, "estop")
        status = served.call("/api/status")
        assert status["state"] == "estop" and status["faults"][-1]["code"] == "ESTOP"
        assert status["cycle_count"] > before  # the loop runs on in its safe state
        assert len(estops) == 1 and estops[0].endswith("/estop") and dialogs == []  # one click, one request (the
        # listener's: it confirmed), no confirmation asked
        assert _style(page, "#state") == RED
        _until(page, "document.querySelector('#alarms .alarm.high[data-code=ESTOP]') !== null")
        assert _style(page, "#alarms .alarm[data-code=ESTOP]") == RED  # finding 4: the banner, in red
        assert page.eval_on_selector("#alarms .alarm", "e => e.dataset.code") == "ESTOP"  # first: highest priority
        _until(page, "document.getElementById('faults').textContent.includes('ESTOP')")
        assert page.get_attribute("#faults li[data-code=ESTOP]", "class") == "active high"
        assert _style(page, "#faults li[data-code=ESTOP]", "color") == RED
        shot = tmp_path / "dashboard.png"
        page.screenshot(path=str(shot), full_page=True)
        assert shot.stat().st_size > 20_000
        if os.environ.get("COGAIT_SCREENSHOT"):  # the README's picture: COGAIT_SCREENSHOT=docs/figures/...
            shutil.copy(shot, os.environ["COGAIT_SCREENSHOT"])

        # finding 3: after a reset the e-stop's fault is greyed as cleared, and nothing on the page is red: on the
        # page that reset, on one open beside it (which sees the state go back to "stopped"), on one opened after
        beside = _open(debian_chromium, served.url, 1024, 900)
        assert beside.get_attribute("#faults li[data-code=ESTOP]", "class") == "active high"

        def reset() -> bool:
            page.click("#reset")  # refused (409) until the safe state has reached the brakes
            page.wait_for_timeout(300)
            return page.get_attribute("#state", "data-state") == "stopped"

        assert _wait(reset, 8.0, 0.2), page.text_content("#message")
        assert served.call("/api/status")["alarms"] == []
        for p in (page, beside, _open(debian_chromium, served.url, 1024, 900)):
            _until(p, "document.querySelector('#faults li[data-code=ESTOP]').className === 'cleared'")
            assert _style(p, "#faults li[data-code=ESTOP]", "color") != RED
            assert p.query_selector_all("#faults li.active") == []
            # a page's own alarm (no frame for 2 s, an e-stop unanswered for 1 s) may stand while this loaded host
            # starves the page, and ends with it: wait for it to end, and say which it was if not
            try:
                _present(p, "#alarms .alarm", present=False, timeout=15000)
            except Exception:
                raise AssertionError(f"alarms after the reset: {p.text_content('#alarms')}") from None
    finally:
        served.stop()


def _walk(served: Served, strides: int, tries: int = 3) -> None:
    """Start walking until api/strides holds ``strides``; a stall of this shared host's scheduler (LOOP_STALL, the
    drives' watchdog: the loop's subject, not the page's) is reset and the walk started again."""
    for _ in range(tries):
        served.call("/api/command", {"cmd": "start"})
        if _wait(lambda: len(served.call("/api/strides")["strides"]) >= strides
                 or served.call("/api/status")["state"] in ("fault", "braked"), 10.0 + 2.5 * strides, 0.3):
            if len(served.call("/api/strides")["strides"]) >= strides:
                return
        _wait(lambda: _command(served, {"cmd": "reset"}), 3.0, 0.3)
    raise AssertionError(f"no {strides} strides walked: {served.call('/api/status')['faults']}")


def _command(served: Served, body: dict) -> bool:
    try:
        served.call("/api/command", body)
        return True
    except urllib.error.HTTPError:
        return False


def test_the_page_labels_its_units_and_fits_the_window(debian_chromium):
    """At 1024 px: every chart's axes are labelled with quantity and unit, angles in degrees; the adapted
    parameters are two charts (a, c unitless; d in degrees) with integer stride ticks, and a reloaded page has every
    stride of api/strides; the gains are named with their unit and range; the parameters' now and ranges in degrees;
    every legend is whole and nothing overflows the window; wider, the charts follow."""
    served = Served(*SERVE)
    try:
        _walk(served, strides=3)
        page = _open(debian_chromium, served.url, 1024, 900)
        _until(page, "window.COGAIT_STRIDES >= 3")
        page.reload()  # what a page opened mid-session draws: the history so far, not only what came since
        _until(page, "window.COGAIT_FRAMES > 5 && window.COGAIT_STRIDES >= 3")

        # finding 1: every axis says its quantity and unit
        for element, (chart, labels) in CHARTS.items():  # uPlot draws its axes on the canvas, from these
            assert page.evaluate(f"cogait.charts.{chart}.axes.map(a => a.show && a.label)") == labels
            assert page.evaluate(f"cogait.charts.{chart}.root.parentElement.id") == element
        _until(page, "cogait.charts.hip.data[0].length > 100")  # a second of the stream
        hip = page.evaluate("cogait.charts.hip.data[1].filter(Number.isFinite)")
        assert len(hip) > 100 and 5 < max(abs(v) for v in hip) < 90  # degrees: in radians it would stay under 1.6

        # finding 2: two charts, the history from api/strides at load, d in degrees, integer stride ticks
        x, d1 = page.evaluate("[cogait.charts.paramsD.data[0], cogait.charts.paramsD.data[1]]")
        history = served.call("/api/strides")["strides"]  # the page's strides are its first ones
        assert len(x) >= 3 and x == [s["stride"] for s in history][:len(x)] and x[0] == history[0]["stride"]
        assert d1 == pytest.approx([s["params"]["d1"] for s in history][:len(x)])
        assert page.evaluate("cogait.charts.paramsAC.series.slice(1).map(s => s.label)") == \
            ["a1 hip", "c1 hip", "a2 knee", "c2 knee"]
        for chart in ("paramsAC", "paramsD"):
            ticks = page.evaluate(f"cogait.charts.{chart}.axes[0]._values")  # uPlot's drawn tick labels
            assert ticks and all(t.isdigit() for t in ticks), ticks
            # read at once: a stride's end between two reads moves both
            c = f"cogait.charts.{chart}"
            low_x, high_x, last = page.evaluate(f"[{c}.scales.x.min, {c}.scales.x.max, {c}.data[0].at(-1)]")
            assert low_x <= x[0] and last <= high_x <= last + 1  # the strides walked, not a padded 0-100

        # finding 5: a gain's name, unit and range; finding 9: the parameters and ranges in degrees, units said
        status = served.call("/api/status")
        label = page.eval_on_selector("input[data-key='gains.hip_stiffness']", "e => e.labels[0].textContent")
        assert label == "hip stiffness [N m/rad]"
        for key, limit in status["gain_limits"].items():
            field = page.query_selector(f"input[data-key='{key}']")
            assert float(field.get_attribute("min")) == limit["low"]
            assert float(field.get_attribute("max")) == limit["high"]
        # the page's d1 and the status's are a few frames apart, across a stride's end at worst (2 deg a stride), and
        # a loaded host delays the page's frames further: within 2 deg of the status's at some moment in 20 s (in
        # radians it would read -0.07 where the status says -4)
        def d1_agrees() -> bool:
            shown = float(page.text_content("#bounds td.now[data-param=d1]"))
            return abs(shown - served.call("/api/status")["params"]["d1"]) <= 2.0

        assert _wait(d1_agrees, 20.0, 0.2)
        row = page.eval_on_selector("#bounds td.now[data-param=d1]",
                                    "e => e.parentElement.lastElementChild.textContent")
        assert row == "deg"
        low = page.input_value("input[data-key='bounds.d1.low']")
        assert float(low) == pytest.approx(status["bounds"]["d1"][0], abs=1e-4) and abs(float(low)) > 1

        # finding 7: at 1024 px every legend is whole, inside its chart and the window; no sideways scrolling
        assert page.evaluate("document.documentElement.scrollWidth") <= 1024
        for chart in CHARTS:
            box = page.eval_on_selector(f"#{chart}", "e => e.getBoundingClientRect().toJSON()")
            for item in page.eval_on_selector_all(f"#{chart} .u-legend .u-series",
                                                  "es => es.map(e => e.getBoundingClientRect().toJSON())"):
                assert box["left"] - 1 <= item["left"] and item["right"] <= min(box["right"], 1024) + 1, (chart, item)
        narrow = page.evaluate("cogait.charts.hip.width")
        page.set_viewport_size({"width": 1600, "height": 900})
        _until(page, f"cogait.charts.hip.width > {narrow + 100}")
        assert abs(page.evaluate("cogait.charts.hip.width - document.getElementById('chart-hip').clientWidth")) <= 2
        page.set_viewport_size({"width": 1024, "height": 900})
        _until(page, f"cogait.charts.hip.width <= {narrow + 2}")
    finally:
        served.stop()


def _loop_pid(server_pid: int) -> int:
    """The loop's process: the server's child that multiprocessing spawned (not its resource tracker)."""
    children = Path(f"/proc/{server_pid}/task/{server_pid}/children").read_text().split()
    for pid in children:
        if "spawn_main" in Path(f"/proc/{pid}/cmdline").read_text():
            return int(pid)
    raise AssertionError(f"no loop process among {children}")


def test_alarms_are_shown_by_priority_and_the_loop_s_end_disables_the_page(debian_chromium, tmp_path):
    """Alarms are a banner at the top in IEC 60601-1-8's colours (a failed recording amber with its text, a low one
    blue), on the observer's page too, which has no control; a refused or unanswered e-stop is a red alarm; the
    heartbeat's age is shown; when the loop process dies the page says the loop has ended and disables every
    control."""
    served = Served(*SERVE, "--record", str(tmp_path), "--inject-faults", "--observer")
    served.process.stdout.readline()  # the e-stop listener's line
    observer_url = served.process.stdout.readline().strip().removeprefix("observer: ")
    try:
        page = _open(debian_chromium, served.url)
        assert float(page.text_content("#heartbeat")) >= 0  # beside the loop's timing

        # an observer's page whose every status also carries a low-priority alarm (no fault raises one yet): the
        # page's own showStatus wrapped in the page (routing the WebSocket through this process made every frame
        # cross it, which a loaded host could not keep up with)
        low = {"code": "ADAPTATION_LATE", "priority": "low", "text": "a test's low alarm", "since_s": None}
        observer = debian_chromium.new_page(viewport={"width": 1024, "height": 900})
        _PAGES.append(observer)
        _watch(observer)
        observer.goto(observer_url)
        observer.evaluate("low => { const shown = showStatus; "
                          "showStatus = (s) => shown({...s, alarms: [...(s.alarms || []), low]}); }", low)
        _streams(observer)
        assert observer.get_attribute("body", "data-role") == "observer"
        assert not observer.is_visible("#start") and not observer.is_visible("#estop")
        assert not observer.is_visible("#apply-gains")
        _style_is(observer, "#alarms .alarm.low[data-code=ADAPTATION_LATE]", BLUE)

        token = served.url.split("token=")[1]
        request = urllib.request.Request(f"http://127.0.0.1:{served.port}/api/inject?token={token}",
                                         data=json.dumps({"fault": "recording_fail"}).encode())
        urllib.request.urlopen(request, timeout=10).read()
        for p in (page, observer):
            # the writer finds the failure at its next write, which a busy disk's fsync can hold for seconds
            _present(p, "#alarms .alarm.medium[data-code=RECORDING_FAILED]", timeout=45000)
            _style_is(p, "#alarms .alarm[data-code=RECORDING_FAILED]", AMBER)
            assert "injected recording failure" in p.text_content("#alarms .alarm[data-code=RECORDING_FAILED]")
        assert "FAILED" in page.text_content("#recording")
        _until(observer, "[...document.querySelectorAll('#alarms .alarm')].pop().className === 'alarm low'")

        # the button's e-stop goes by the listener (a process of its own) with the page's cookie: the loop files
        # it as the listener's, and /api/command (failing here) is not needed
        page.route("**/api/command", lambda route: route.fulfill(status=503, json={"error": "a test's refusal"}))
        _press_estop(page)
        _state_is(page, "estop")
        assert "e-stop listener" in [f for f in served.call("/api/status")["faults"] if f["code"] == "ESTOP"][-1][
            "detail"]
        _message_has(page, "the loop confirmed its safe state")
        assert "by the server" not in page.text_content("#message")
        page.unroute("**/api/command")
        _reset_when_braked(served)

        # a listener that fails leaves the dashboard's route; a refused e-stop on both, then one the network lost
        # on both: each a red alarm at the top, loud; the next one that the loop confirms clears it
        listener = "**/estop"
        page.route(listener, lambda route: route.abort())
        _press_estop(page)
        _state_is(page, "estop")
        _message_has(page, "by the server")
        _reset_when_braked(served)
        for fail in (lambda route: route.fulfill(status=503, json={"error": "estop: a test's refusal"}),
                     lambda route: route.abort()):
            page.route("**/api/command", fail)
            page.route(listener, fail)
            _press_estop(page)
            _present(page, "#alarms .alarm.high[data-code=ESTOP_FAILED]")
            assert _style(page, "#alarms .alarm[data-code=ESTOP_FAILED]") == RED
            assert "NOT CONFIRMED" in page.text_content("#alarms .alarm[data-code=ESTOP_FAILED]")
            assert "NOT confirmed" in page.text_content("#message")
            page.unroute("**/api/command")
            page.unroute(listener)
        _press_estop(page)
        _state_is(page, "estop")
        _present(page, "#alarms .alarm[data-code=ESTOP_FAILED]", present=False)

        # the loop's end: said at the top, every control disabled
        os.kill(_loop_pid(served.process.pid), signal.SIGKILL)
        _state_is(page, "loop_gone", timeout=10000)
        _present(page, "#alarms .alarm.high[data-code=LOOP_GONE]")
        assert "loop has ended" in page.text_content("#alarms .alarm[data-code=LOOP_GONE]")
        assert _style(page, "#state") == RED
        enabled = page.eval_on_selector_all("button, input, select", "es => es.filter(e => !e.disabled).map(e => e.id)")
        assert enabled == []
        assert served.call("/api/status")["state"] == "loop_gone"
    finally:
        served.stop()
