"""The web viewer in a real browser: headless Chromium loads `ftlog view --web` and reaches the trial."""

from __future__ import annotations

import pytest

from ..conftest import SAMPLES
from ..webviewer import ARTIFACTS, shoot

pytestmark = pytest.mark.slow  # headless Chromium: run by make test and .ci/run, not make test-fast

TRIAL = "sim-n4-x+3.0-y+0.0-a+0-s0"


def test_the_web_viewer_shows_the_trial(browser):
    """The viewer's own state (a protobuf its WebHandle hands out) names the recording it has open."""
    bag = SAMPLES / "sim" / f"{TRIAL}.bag"  # converted on the fly by `ftlog view`
    opened, shot = shoot(browser, bag, TRIAL, ARTIFACTS / "view-web.png")
    assert not opened.startswith("PANIC"), opened
    assert "Recording:ftlog\\:sim-n4-" in opened  # its own application (Rerun escapes the ':')
    for timeline in ("time", "sample", "stamp"):
        assert timeline in opened
    assert shot.startswith(b"\x89PNG")
    assert len(shot) > 50_000  # a drawn page, not a blank one
