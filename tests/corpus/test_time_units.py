"""Class 12: the unit of a time column, from its name or from its steps; an implausible one is a WARNING."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftlog

RATE = 1353.0  # Hz: the sensor log that came out 7,259 s long "at 1.353 Hz"
N = 9822  # 7.26 s


def _log(path: Path, name: str, per_second: float, rate: float = RATE, n: int = N) -> Path:
    """A sensor log whose time column `name` counts in units of 1/per_second s."""
    t = np.arange(n) / rate * per_second
    rows = (f"{v:.12g},{i % 7},{i % 5},-30,0.1,0.2,0.3" for i, v in enumerate(t))
    path.write_text(f"{name},Fx,Fy,Fz,Mx,My,Mz\n" + "\n".join(rows) + "\n")
    return path


def _notes(trial: ftlog.Trial) -> str:
    return " ".join(trial.meta.source.notes)


def test_a_time_in_milliseconds_with_no_unit_is_told_from_its_steps(tmp_path: Path) -> None:
    (trial,) = ftlog.load(_log(tmp_path / "log.csv", "time", 1000.0))
    assert trial.duration == pytest.approx((N - 1) / RATE, rel=1e-6)
    assert trial.meta.sample_rate == pytest.approx(RATE, rel=1e-3)
    notes = _notes(trial)
    assert "milliseconds" in notes
    assert "steps" in notes  # says why
    assert "WARNING" not in notes


@pytest.mark.parametrize(
    ("name", "per_second"),
    [("t_sec", 1.0), ("time_ms", 1e3), ("timestamp_us", 1e6), ("stamp_ns", 1e9), ("time [s]", 1.0),
     ("Time (ms)", 1e3), ("elapsed_msec", 1e3)],
)  # fmt: skip
def test_a_time_column_named_with_its_unit_is_read_in_it(
    tmp_path: Path, name: str, per_second: float
) -> None:
    (trial,) = ftlog.load(_log(tmp_path / "log.csv", name, per_second, rate=100.0, n=500))
    assert trial.duration == pytest.approx(4.99, rel=1e-6)
    assert "WARNING" not in _notes(trial)


def test_seconds_that_are_plausible_stay_seconds(tmp_path: Path) -> None:
    (trial,) = ftlog.load(_log(tmp_path / "log.csv", "time", 1.0, rate=100.0, n=1000))
    assert trial.duration == pytest.approx(9.99, rel=1e-6)
    assert "seconds" in _notes(trial)


def test_steps_no_unit_makes_a_sensor_rate_are_a_warning_naming_the_option(tmp_path: Path) -> None:
    (trial,) = ftlog.load(_log(tmp_path / "log.csv", "time", 1.0, rate=5e7, n=500))  # 50 MHz in seconds
    warned = [n for n in trial.meta.source.notes if n.startswith("WARNING")]
    assert warned
    assert any("--units time=" in n for n in warned)
