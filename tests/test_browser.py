"""The web viewer in a real browser: headless Chromium loads `ftlog view --web` and reaches the trial."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from .conftest import ROOT, SAMPLES

pytestmark = pytest.mark.slow  # headless Chromium: run by make test and .ci/run, not make test-fast

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
ARTIFACTS = Path(os.environ.get("FTLOG_ARTIFACTS", ROOT / "build" / "artifacts"))
# Software WebGL: CI machines have no GPU.
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-first-run",
    "--disable-background-networking",
]
TRIAL = "sim-n4-x+3.0-y+0.0-a+0-s0"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    with socket.socket() as s:  # the viewer also takes the next port for its data
        if s.connect_ex(("127.0.0.1", port + 1)) == 0:
            return _free_port()
    return port


def _wait_http(url: str, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        try:
            with urllib.request.urlopen(url, timeout=2):  # noqa: S310 - loopback
                return
        except OSError:
            time.sleep(0.3)
    pytest.fail(f"the web viewer never answered at {url}")


@pytest.fixture
def browser():
    if not Path(CHROMIUM).exists():
        if os.environ.get("CI"):
            pytest.fail("chromium is missing in CI (.ci/run installs it: apt-get install -y chromium)")
        pytest.skip("no chromium here (apt-get install -y chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield browser
        browser.close()


def test_the_web_viewer_shows_the_trial(browser, tmp_path):
    port = _free_port()
    bag = SAMPLES / "sim" / f"{TRIAL}.bag"
    command = [sys.executable, "-m", "ftlog", "view", str(bag), "--web", "--port", str(port)]
    server = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)  # fmt: skip
    errors: list[str] = []
    try:
        _wait_http(f"http://127.0.0.1:{port}/", 60)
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
