"""Shared fixtures: the real recordings beside the project, synthetic trials, the CLI."""

from __future__ import annotations

import os
import signal
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pytest

from ftlog.cli import main
from ftlog.sim.synthetic import make_trial

from .s3server import s3  # noqa: F401 - the SeaweedFS fixture of the object storage tests
from .webviewer import browser  # noqa: F401 - the headless Chromium fixture of the browser tests

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "samples"


def _realdata() -> Path | None:
    env = os.environ.get("FTLOG_REALDATA")
    candidates = [Path(env)] if env else []
    candidates.append(ROOT.parent / "shared" / "data")
    return next((c for c in candidates if (c / "README.md").is_file()), None)


@pytest.fixture(scope="session", autouse=True)
def _ctrl_c_as_from_a_terminal() -> None:
    """Let SIGINT reach the processes the tests start, as Ctrl-C in a terminal does.

    A background launch (`nohup make test &`) inherits an ignored SIGINT, and an ignored signal
    stays ignored across exec: the Ctrl-C tests would then test nothing but the launch. A handler
    here resets to the default in every child.
    """
    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(scope="session")
def realdata() -> Path:
    """The folder of real recordings; in CI it must be there (a missing one fails, never skips)."""
    found = _realdata()
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("../shared/data (or $FTLOG_REALDATA) is missing in CI")
        pytest.skip("no real recordings at ../shared/data or $FTLOG_REALDATA")
    return found


@dataclass
class Run:
    code: int
    out: str
    err: str


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., Run]:
    """Run the ftlog command line in-process; return exit code, stdout and stderr."""

    def run(*args: str | Path) -> Run:
        code = main([str(a) for a in args])
        captured = capsys.readouterr()
        return Run(code, captured.out, captured.err)

    return run


@pytest.fixture
def trial():
    """One synthetic trial with pose and absolute stamps."""
    return make_trial(shape_sides=4, offset=(0.0015, -0.003, 0.05), seed=3)


def write_csv(path: Path, text: str) -> Path:
    path.write_text(text)
    return path
