"""A live session in the web viewer, in headless Chromium: the F/T drawn while the sensor still streams."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ftlog.sim.synthetic import make_trial

from ..webviewer import ARTIFACTS, free_port, open_viewer, shot_when_drawn
from .servers import RobotiqServer

pytestmark = pytest.mark.slow  # headless Chromium and the viewer's Wasm: run by make test and .ci/run


def test_a_live_session_is_drawn_while_it_streams(browser, tmp_path: Path) -> None:
    trial = make_trial(seed=9, duration=90.0, contact_time=3.0)
    sensor = RobotiqServer(trial.wrench, rate=100)  # real time: 90 s, stopped by the test
    port = free_port()
    source = f"robotiq://127.0.0.1:{sensor.port}"
    out = str(tmp_path / "push.mcap")
    command = [sys.executable, "-m", "ftlog", "record", source, "-o", out, "--rate", "100", "--view", "--web",
               "--port", str(port)]  # fmt: skip
    session = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               start_new_session=True)  # fmt: skip
    errors: list[str] = []
    try:
        page = open_viewer(browser, port, "push-live-", errors, within=120)
        time.sleep(4)  # a few seconds of the stream drawn, the push begun
        streaming = sensor._thread.is_alive()  # the sensor still sends: this is live
        shot = shot_when_drawn(page, ARTIFACTS / "live-web.png", least=60_000)
        page.close()
    finally:
        os.killpg(session.pid, signal.SIGTERM)
        said, _ = session.communicate(timeout=30)
        sensor.close()
    assert not errors, errors
    assert streaming
    assert "serving the Rerun web viewer at" in said
    assert len(shot) > 60_000  # plots drawn, not an empty viewer
