"""The web viewer in headless Chromium, for the tests that look at what a user sees."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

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


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    with socket.socket() as s:  # the viewer also takes the next port for its data
        if s.connect_ex(("127.0.0.1", port + 1)) == 0:
            return free_port()
    return port


def wait_http(url: str, seconds: float) -> None:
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


STATE = """() => {
    const h = window._handle;
    if (!h || h.has_panicked()) return h ? 'PANIC ' + h.panic_message() : '';
    return new TextDecoder('latin1').decode(h.viewer_state());
}"""


DRAWN = 50_000  # bytes: a PNG of a drawn viewer is past this; the empty page or a loading one is not


def shot_when_drawn(page, png: Path, *, least: int = DRAWN, within: float = 90.0) -> bytes:
    """Screenshot `page` to `png` once it is drawn (its PNG past `least` bytes), trying until `within` s.

    A loaded machine draws the viewer's first frames late: the shot waits for them, not a fixed time.
    """
    png.parent.mkdir(parents=True, exist_ok=True)
    deadline = time.monotonic() + within
    while True:
        shot = page.screenshot(path=str(png))
        if len(shot) > least or time.monotonic() > deadline:
            return shot
        time.sleep(1.0)


def open_viewer(browser, port: int, recording: str, errors: list[str], *, within: float = 150.0):
    """Open the web viewer served on `port` in a new page, its data on the next port; return the page
    once the viewer's own state names a recording id starting with `recording` (quoted)."""
    wait_http(f"http://127.0.0.1:{port}/", 60)
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    page.on("pageerror", lambda exc: errors.append(str(exc)))
    proxy = f"rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port + 1}%2Fproxy"
    page.goto(f"http://127.0.0.1:{port}/?url={proxy}&renderer=webgl")
    page.wait_for_function(f"() => ({STATE})().includes('recording_id={recording}')",
                           timeout=within * 1000, polling=250)  # fmt: skip
    return page


@contextmanager
def served(path: Path) -> Iterator[int]:
    """Serve `path` (an .rrd or any input) with `ftlog view --web`; yield its port, end it after."""
    port = free_port()
    command = [sys.executable, "-m", "ftlog", "view", str(path), "--web", "--port", str(port)]
    server = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)  # fmt: skip
    try:
        yield port
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.communicate(timeout=20)


def shoot(browser, path: Path, recording_id: str, png: Path, *, settle: float = 3.0) -> tuple[str, bytes]:
    """Serve `path` (an .rrd or any input) with `ftlog view --web`, wait until the viewer has the
    recording open (its own state names it), screenshot it to `png`; return (viewer state, PNG)."""
    errors: list[str] = []
    with served(path) as port:
        page = open_viewer(browser, port, urllib.parse.quote(recording_id, safe=""), errors)
        state = page.evaluate(STATE)
        time.sleep(settle)  # let the first frames draw before the screenshot
        shot = shot_when_drawn(page, png)
        page.close()
    assert not errors, errors
    assert not state.startswith("PANIC"), state
    return state, shot


ACTIVE = r"^\n.about:recording\?app_id=[^&]*&recording_id=([^\x12\"(]+)"


def active_recording(page) -> str | None:
    """Return the recording id the viewer shows (the first location of its state), if a recording."""
    import re

    found = re.match(ACTIVE, page.evaluate(STATE), flags=re.DOTALL)
    return urllib.parse.unquote(found.group(1)) if found else None


def shoot_each(browser, path: Path, wanted: set[str], prefix: str) -> dict[str, bytes]:
    """Serve a file of several recordings, switch to each one as a user does (a click on it in the
    recordings' list, scrolled a row at a time), and screenshot it; return the PNG of each."""
    shots: dict[str, bytes] = {}
    with served(path) as port:
        wait_http(f"http://127.0.0.1:{port}/", 60)
        page = browser.new_page(viewport={"width": 1400, "height": 900})
        proxy = f"rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{port + 1}%2Fproxy"
        page.goto(f"http://127.0.0.1:{port}/?url={proxy}&renderer=webgl")
        loaded = " && ".join(f"s.includes('recording_id={urllib.parse.quote(r, safe='')}')" for r in wanted)
        page.wait_for_function(f"() => {{ const s = ({STATE})(); return {loaded}; }}", timeout=150_000,
                               polling=500)  # fmt: skip
        time.sleep(3.0)
        page.mouse.move(100, 150)
        page.mouse.wheel(0, -2000)  # the list's top
        for _ in range(4 * len(wanted) + 4):  # a row a step: each recording passes under the clicks
            for y in range(100, 200, 12):
                page.mouse.click(110, y)
                time.sleep(0.8)
                shown = active_recording(page)
                if shown in wanted and shown not in shots:
                    time.sleep(2.0)  # its first frames
                    shots[shown] = shot_when_drawn(page, ARTIFACTS / f"{prefix}-{len(shots) + 1}.png")
            if set(shots) == wanted:
                break
            page.mouse.move(100, 150)
            page.mouse.wheel(0, 30)
            time.sleep(0.4)
        page.close()
    assert set(shots) == wanted, sorted(shots)
    return shots
