"""The web viewer in a real browser: headless Chromium loads `ftlog view --web` and reaches the trial."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

from .conftest import SAMPLES
from .webviewer import ARTIFACTS, free_port, wait_http

pytestmark = pytest.mark.slow  # headless Chromium: run by make test and .ci/run, not make test-fast

TRIAL = "sim-n4-x+3.0-y+0.0-a+0-s0"


def test_the_web_viewer_shows_the_trial(browser, tmp_path):
    port = free_port()
    bag = SAMPLES / "sim" / f"{TRIAL}.bag"
    command = [sys.executable, "-m", "ftlog", "view", str(bag), "--web", "--port", str(port)]
    server = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)  # fmt: skip
    errors: list[str] = []
    try:
        wait_http(f"http://127.0.0.1:{port}/", 60)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        proxy = f"rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port + 1}%2Fproxy"
        page.goto(f"http://127.0.0.1:{port}/?url={proxy}&renderer=webgl")
        # The viewer's own state (a protobuf the page's WebHandle hands out) names the recording
        # it has open once the data arrived: wait for it, not for a fixed time.
        state = """() => {
            const h = window._handle;
            if (!h || h.has_panicked()) return h ? 'PANIC ' + h.panic_message() : '';
            return new TextDecoder('latin1').decode(h.viewer_state());
        }"""
        page.wait_for_function(f"() => ({state})().includes('recording_id={TRIAL.replace('+', '%2B')}')",
                               timeout=150_000, polling=500)  # fmt: skip
        opened = page.evaluate(state)
        time.sleep(3)  # let the first frames draw before the screenshot
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        shot = page.screenshot(path=str(ARTIFACTS / "view-web.png"))
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.communicate(timeout=20)
    assert not opened.startswith("PANIC"), opened
    assert "Recording:ftlog:" in opened
    for timeline in ("time", "sample", "stamp"):
        assert timeline in opened
    assert shot.startswith(b"\x89PNG")
    assert len(shot) > 50_000  # a drawn page, not a blank one
    assert not errors, errors
