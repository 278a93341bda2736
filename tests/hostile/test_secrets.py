"""A password in an input's URL is used to fetch it and is stored and printed nowhere."""

from __future__ import annotations

import functools
import http.server
import shutil
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from ..conftest import SAMPLES

SECRET = "s3cr3t-pw"  # noqa: S105 - the password the test looks for everywhere


@pytest.fixture
def web(tmp_path: Path) -> Iterator[str]:
    """A real HTTP server on 127.0.0.1 serving one CSV export; yields its base URL with a password in it."""
    folder = tmp_path / "www"
    folder.mkdir()
    shutil.copy(min((SAMPLES / "paper").glob("*.csv")), folder / "push.csv")
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://lab:{SECRET}@127.0.0.1:{server.server_address[1]}"
    finally:
        server.shutdown()
        server.server_close()


def _leaks(folder: Path) -> list[str]:
    return [p.name for p in folder.rglob("*") if p.is_file() and SECRET.encode() in p.read_bytes()]


def test_a_password_in_an_input_url_is_stored_and_printed_nowhere(web: str, tmp_path: Path, cli) -> None:
    out = tmp_path / "ds"
    runs = [
        cli("convert", f"{web}/push.csv", "-o", out, "-v"),
        cli("convert", f"{web}/push.csv", "-o", tmp_path / "one.rrd"),
        cli("info", out, "-v"),
        cli("info", f"{web}/push.csv", "--json"),
        cli("view", f"{web}/push.csv", "--save", tmp_path / "view.rrd"),
        cli("convert", f"{web}/missing.csv", "-o", tmp_path / "none"),  # an error names the URL too
    ]
    assert [r.code for r in runs[:-1]] == [0] * 5, [r.err for r in runs]
    assert runs[-1].code != 0
    for run in runs:
        assert SECRET not in run.out + run.err
    assert "127.0.0.1" in runs[0].out  # the URL is still named, without its password
    assert _leaks(tmp_path) == []
