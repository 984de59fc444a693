"""The dashboard end to end: headless Debian Chromium, driven by Playwright's Python client, against `cogait serve`;
clicks the controls, checks that the loop reacts, and saves a screenshot."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
from test_cli_serve import Served

CHROMIUM = "/usr/bin/chromium"
# what this machine's closed network needs: no background connections, no GPU, a fresh profile
FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def debian_chromium():
    if not Path(CHROMIUM).exists():
        pytest.fail(f"{CHROMIUM} is missing: `make setup` (or `make test`) installs Debian's chromium")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        instance = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS, headless=True)
        yield instance
        instance.close()


def test_the_dashboard_drives_the_loop(debian_chromium, tmp_path):
    """Start, extent w, adaptation off, a refused gain (its error shown), e-stop: each reaches the loop, whose
    status the page and the API agree on; the signals stream; a screenshot is saved."""
    served = Served()
    try:
        page = debian_chromium.new_page(viewport={"width": 1400, "height": 1000})
        page.goto(served.url)
        page.wait_for_function("window.COGAIT_FRAMES > 10", timeout=15000)  # the WebSocket streams
        page.click("#start")
        page.wait_for_function("document.getElementById('state').textContent === 'running'", timeout=5000)
        assert served.call("/api/status")["state"] == "running"

        page.fill("#w", "0.4")
        page.click("#apply-adaptation")
        page.wait_for_function("document.getElementById('message').textContent.includes('adaptation.w')")
        assert served.call("/api/status")["adaptation"]["w"] == 0.4

        page.uncheck("#adaptation")
        page.wait_for_function("document.getElementById('message').textContent.startsWith('adaptation')")
        assert served.call("/api/status")["adaptation"]["enabled"] is False

        page.fill("input[data-key='gains.hip_stiffness']", "-5")
        page.click("#apply-gains")
        page.wait_for_function("document.getElementById('message').textContent.includes('out of range')")
        assert served.call("/api/status")["gains"]["gains.hip_stiffness"] > 0  # refused, not applied

        page.wait_for_timeout(2500)  # a few seconds of walking on the charts
        before = served.call("/api/status")["cycle_count"]
        page.click("#estop")
        page.wait_for_function("document.getElementById('state').textContent === 'estop'", timeout=3000)
        status = served.call("/api/status")
        assert status["state"] == "estop" and status["faults"][-1]["code"] == "ESTOP"
        assert status["cycle_count"] > before  # the loop runs on in its safe state
        page.wait_for_function("document.getElementById('faults').textContent.includes('ESTOP')")
        shot = tmp_path / "dashboard.png"
        page.screenshot(path=str(shot), full_page=True)
        assert shot.stat().st_size > 20_000
        if os.environ.get("COGAIT_SCREENSHOT"):  # the README's picture: COGAIT_SCREENSHOT=docs/figures/...
            shutil.copy(shot, os.environ["COGAIT_SCREENSHOT"])
    finally:
        served.stop()
