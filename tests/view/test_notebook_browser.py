"""The notebook in a real JupyterLab: headless Chromium runs `ftlog.show` and the viewer comes up, offline."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import pytest

from ..conftest import SAMPLES
from ..webviewer import ARTIFACTS, free_port, shot_when_drawn, wait_http

pytestmark = pytest.mark.slow  # JupyterLab, a kernel and the viewer's Wasm in software WebGL: ~1 min

TRIAL = SAMPLES / "paper" / "peg4_x+1.5_y-3.0_a+0.csv"
CELLS = [
    f"import ftlog\n(trial,) = ftlog.load({str(TRIAL)!r})\nviewers = ftlog.show(trial, height=560)",
    # The canvas is up before the viewer's Wasm has loaded and said "ready" (slow in software WebGL on a
    # busy machine): wait for that message, as rerun-notebook's own block_until_ready does, then ask.
    (
        "for v in viewers:\n    v._viewer.block_until_ready(timeout=300)\n"
        'print("viewer ready:", [v._viewer._ready for v in viewers])'  # the widget told the kernel it is up
    ),
]


def test_show_in_jupyterlab_brings_up_the_viewer(browser, tmp_path: Path) -> None:
    notebook = nbformat.v4.new_notebook()
    notebook.cells = [nbformat.v4.new_code_cell(source) for source in CELLS]
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(notebook, tmp_path / "show.ipynb")
    port = free_port()
    own = {"JUPYTER_CONFIG_DIR": str(tmp_path / "config"), "JUPYTER_RUNTIME_DIR": str(tmp_path / "run")}
    lab = subprocess.Popen(  # loopback only, no token: the test's own throwaway server
        [sys.executable, "-m", "jupyterlab", "--no-browser", "--allow-root", "--ServerApp.ip=127.0.0.1",
         f"--ServerApp.port={port}", "--IdentityProvider.token=", f"--ServerApp.root_dir={tmp_path}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        env={**os.environ, **own},
    )  # fmt: skip
    errors: list[str] = []
    try:
        wait_http(f"http://127.0.0.1:{port}/lab", 90)
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(f"http://127.0.0.1:{port}/lab/tree/show.ipynb")
        page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=90_000)
        page.wait_for_function("() => document.body.innerText.includes('Idle')", timeout=90_000)  # a kernel
        page.click(".jp-Cell .jp-InputArea-editor")
        page.keyboard.press("Shift+Enter")  # the show cell …
        page.wait_for_selector(".jp-OutputArea-output canvas", timeout=150_000)
        page.locator(".jp-Cell").nth(1).locator(".jp-InputArea-editor").click()  # not the viewer's canvas
        page.keyboard.press("Shift+Enter")  # … then the one that asks the viewer
        answer = page.locator(".jp-OutputArea-output", has_text="viewer ready: [")  # the output, not the code
        answer.first.wait_for(timeout=360_000)
        said = answer.first.inner_text()
        time.sleep(10)  # let the viewer draw the trial before the screenshot
        shot = shot_when_drawn(page, ARTIFACTS / "notebook-jupyterlab.png", least=80_000)
    finally:
        os.killpg(lab.pid, signal.SIGTERM)
        lab.wait(timeout=30)
    assert "viewer ready: [True]" in said
    assert not [e for e in errors if "rerun" in e.lower() or "wasm" in e.lower()], errors
    assert len(shot) > 80_000  # a drawn viewer, not an empty output
