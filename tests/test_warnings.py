"""A WARNING is never lost: not with -q on the command line, not in Python (an FtlogWarning per trial)."""

from __future__ import annotations

import warnings
from pathlib import Path

import pytest

import ftlog
from ftlog.errors import FtlogWarning, TrialWarning

HEADER = "t,Fx,Fy,Fz,Mx,My,Mz\n"


def _huge_force(path: Path) -> Path:
    """A CSV whose forces are in mN but read as N: 30,000 N, past any F/T sensor (a WARNING)."""
    path.write_text(HEADER + "".join(f"{i / 100},0,0,{-30000 if i > 50 else 0},0,0,0\n" for i in range(300)))
    return path


def test_quiet_keeps_every_warning(tmp_path: Path, cli) -> None:
    source = _huge_force(tmp_path / "push.csv")
    loud = cli("convert", source, "-o", tmp_path / "a")
    quiet = cli("convert", source, "-o", tmp_path / "b", "-q")
    assert loud.code == quiet.code == 0
    warned = [line for line in loud.err.splitlines() if "WARNING" in line]
    assert warned
    assert [line for line in quiet.err.splitlines() if "WARNING" in line] == warned


def test_load_warns_once_per_trial_that_carries_a_warning(tmp_path: Path) -> None:
    source = _huge_force(tmp_path / "push.csv")
    clean = tmp_path / "clean.csv"
    clean.write_text(HEADER + "".join(f"{i / 100},0,0,{-30 if i > 50 else 0},0,0,0\n" for i in range(300)))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        trials = ftlog.load([source, clean])
    assert len(trials) == 2
    ours = [w for w in caught if issubclass(w.category, FtlogWarning)]
    assert len(ours) == 1
    assert issubclass(ours[0].category, TrialWarning)
    assert "push" in str(ours[0].message)
    assert "N" in str(ours[0].message)
    ftlog.convert([source], tmp_path / "ds")
    with pytest.warns(TrialWarning, match="push"):  # a dataset's stored trial warns as well
        ftlog.load(tmp_path / "ds")
