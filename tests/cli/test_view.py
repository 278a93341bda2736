"""`ftlog view --connect`: recordings sent to a viewer already running, read back where they arrived."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

import ftlog
from ftlog.blueprints import get
from ftlog.view.viewer import rerun_binary

from ..conftest import SAMPLES
from ..view.test_views import blueprint_of


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait_port(port: int, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.1)
    raise AssertionError(f"nothing listens on 127.0.0.1:{port}")


def test_view_connect_sends_every_trial_to_a_running_viewer(cli, tmp_path: Path) -> None:
    """A headless Rerun server on loopback saves what it receives: every trial arrives, its F/T intact."""
    port = _free_port()
    arrived = tmp_path / "arrived.rrd"
    server = subprocess.Popen(
        [rerun_binary(), "--bind", "127.0.0.1", "--port", str(port), "--save", str(arrived)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    try:
        _wait_port(port, 30)
        inputs = sorted((SAMPLES / "paper").glob("*.csv"))[:2]
        run = cli("view", *inputs, "--connect", f"rerun+http://127.0.0.1:{port}/proxy")
        assert run.code == 0, run.err
        assert "2 recordings sent" in run.out
        time.sleep(1.0)  # the server writes what came in
    finally:
        os.killpg(server.pid, signal.SIGINT)
        server.wait(timeout=20)
    reader = RrdReader(arrived)
    stores = {store.recording_id: store for store in reader.recordings()}
    assert sorted(stores) == sorted(p.stem for p in inputs)
    for path in inputs:
        (trial,) = ftlog.load(path)
        frame = reader.stream(store=stores[path.stem]).collect()
        force = frame.reader(index="sample", contents="/ft/force").to_pandas()
        assert np.array_equal(np.stack(force["/ft/force:Scalars:scalars"].to_numpy()), trial.wrench[:, :3])


def test_view_connect_with_no_viewer_there_fails_in_one_line(cli) -> None:
    port = _free_port()  # nothing listens on it
    run = cli("view", SAMPLES / "paper", "--connect", f"rerun+http://127.0.0.1:{port}/proxy")
    assert run.code != 0
    (line,) = [line for line in run.err.splitlines() if line.strip()]
    assert "no Rerun viewer listens there" in line
    assert "start one with `rerun`" in line


def test_view_web_on_a_busy_port_fails_in_one_line_before_serving(cli) -> None:
    """Another server on the port: one line naming it, not a URL that points at that other server."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        run = cli("view", SAMPLES / "paper", "--web", "--port", str(port))
    assert run.code != 0
    assert "serving the Rerun web viewer" not in run.out  # no address printed for a server it is not
    (line,) = [line for line in run.err.splitlines() if line.strip()]
    assert f"127.0.0.1:{port} is in use" in line
    assert "pass another --port" in line


def test_view_rrd_with_blueprint_hands_the_chosen_layout_to_the_viewer(cli, tmp_path, monkeypatch) -> None:
    """`ftlog view X.rrd --blueprint sim` without --connect: the viewer is given the sim layout too.

    The layout was built only on the --connect path (after its return), so the viewer opened the
    file with its own layout and the option did nothing.
    """
    import ftlog.view.viewer

    saved = tmp_path / "one.rrd"
    assert cli("view", min((SAMPLES / "paper").glob("*.csv")), "--save", saved).code == 0
    seen: dict[str, list[str]] = {}

    def fake_run(command: list[str]) -> int:  # the viewer sees the files while they exist
        seen["command"] = command
        layouts = [Path(c) for c in command if c.endswith(".rbl")]
        seen["layouts"] = [str(p) for p in layouts]
        seen["apps"] = [s.application_id for p in layouts for s in RrdReader(p).blueprints()]
        seen["names"] = sorted(
            str(v.get("ViewBlueprint:display_name")) for p in layouts for v in blueprint_of(p).values()
        )
        return 0

    monkeypatch.setattr(ftlog.view.viewer, "has_display", lambda: True)
    monkeypatch.setattr(ftlog.view.viewer, "run_viewer", fake_run)
    run = cli("view", saved, "--blueprint", "sim")
    assert run.code == 0, run.err
    assert str(saved) in seen["command"]
    assert len(seen["layouts"]) == 1, seen["command"]
    (recording,) = RrdReader(saved).recordings()
    assert seen["apps"] == [recording.application_id]  # the chosen layout, for the recording the file holds
    get("sim").save("ftlog", tmp_path / "sim.rbl")
    get("trial").save("ftlog", tmp_path / "trial.rbl")
    names = {
        k: sorted(
            str(v.get("ViewBlueprint:display_name")) for v in blueprint_of(tmp_path / f"{k}.rbl").values()
        )
        for k in ("sim", "trial")
    }
    assert names["sim"] != names["trial"]
    assert seen["names"] == names["sim"]
    run = cli("view", saved)  # no --blueprint: the file keeps its own layout, nothing added
    assert run.code == 0, run.err
    assert not [c for c in seen["command"] if c.endswith(".rbl")]


@pytest.mark.slow  # two ftlog processes, for what the user sees on stderr
def test_view_connect_to_a_page_url_or_a_port_that_is_no_viewer_is_one_line(tmp_path: Path) -> None:
    """A plain http:// URL, or the web viewer's page port, gave a traceback from rerun's gRPC client."""
    import http.server
    import threading

    csv = str(min((SAMPLES / "paper").glob("*.csv")))
    page = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    threading.Thread(target=page.serve_forever, daemon=True).start()
    port = page.server_address[1]
    try:
        for url, said in (
            (f"http://127.0.0.1:{port}", f"give its gRPC URL, like rerun+http://127.0.0.1:{port}/proxy"),
            (f"rerun+http://127.0.0.1:{port}/proxy", "is no Rerun viewer's gRPC port"),
        ):
            done = subprocess.run([sys.executable, "-m", "ftlog", "view", csv, "--connect", url],
                                  capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
            assert done.returncode == 2, done.stderr
            (line,) = [line for line in done.stderr.splitlines() if line.strip()]
            assert line.startswith("ftlog: error: --connect"), line
            assert said in line, line
    finally:
        page.shutdown()


def test_the_viewer_runs_with_its_info_lines_left_out(monkeypatch) -> None:
    """The web viewer's ~150 INFO lines buried the URL ftlog prints; RUST_LOG given is kept."""
    from ftlog.view.viewer import run_viewer

    said = "import os, sys; sys.exit(0 if os.environ.get('RUST_LOG') == sys.argv[1] else 3)"
    monkeypatch.delenv("RUST_LOG", raising=False)
    assert run_viewer([sys.executable, "-c", said, "warn"]) == 0
    monkeypatch.setenv("RUST_LOG", "debug")
    assert run_viewer([sys.executable, "-c", said, "debug"]) == 0
