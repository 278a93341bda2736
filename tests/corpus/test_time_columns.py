"""Class 5: time from seconds + nanoseconds columns; a time that does not advance; mass reordering."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftlog
from ftlog.errors import FormatError

N = 300
EPOCH = 1_700_000_000


def _sec_nsec(path: Path, *, header: bool) -> tuple[Path, np.ndarray]:
    """Epoch seconds and a nanoseconds part that wraps each second, at 100 Hz, then six F/T values."""
    ns = EPOCH * 10**9 + np.arange(N, dtype=np.int64) * 10_000_000 + 123
    rng = np.random.default_rng(5)
    wrench = rng.normal(0, 5, (N, 6)).round(4)
    lines = ["secs,nsecs,fx,fy,fz,tx,ty,tz"] if header else []
    lines += [
        f"{s // 10**9},{s % 10**9}," + ",".join(f"{v:g}" for v in w) for s, w in zip(ns, wrench, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")
    return path, ns


def test_seconds_and_nanoseconds_columns_are_found_by_their_names(tmp_path: Path) -> None:
    path, ns = _sec_nsec(tmp_path / "stamped.csv", header=True)
    (trial,) = ftlog.load(path)
    assert np.array_equal(trial["stamp_ns"], ns)
    assert np.allclose(np.diff(trial["t"]), 0.01)


def test_headerless_seconds_and_nanoseconds_by_option(tmp_path: Path) -> None:
    path, ns = _sec_nsec(tmp_path / "bare.csv", header=False)
    names = ["sec", "nsec", "Fx", "Fy", "Fz", "Mx", "My", "Mz"]
    (trial,) = ftlog.load(path, columns=names, time_col="sec+nsec")
    assert np.array_equal(trial["stamp_ns"], ns)
    assert len(trial) == N


def test_a_constant_time_column_is_an_error_naming_it(tmp_path: Path) -> None:
    path, _ = _sec_nsec(tmp_path / "bare.csv", header=False)
    names = ["sec", "nsec", "Fx", "Fy", "Fz", "Mx", "My", "Mz"]
    path.write_text(
        "".join(f"{EPOCH}," + line.split(",", 1)[1] + "\n" for line in path.read_text().splitlines())
    )
    with pytest.raises(FormatError, match=r"time column 'sec' does not advance"):
        ftlog.load(path, columns=names, time_col="sec")


def test_a_wrapping_time_column_is_an_error_not_a_silent_reorder(tmp_path: Path) -> None:
    path, _ = _sec_nsec(tmp_path / "bare.csv", header=False)
    names = ["sec", "nsec", "Fx", "Fy", "Fz", "Mx", "My", "Mz"]
    with pytest.raises(FormatError, match=r"time column 'nsec'.*(does not advance|would move)"):
        ftlog.load(path, columns=names, time_col="nsec")


def test_a_sort_of_a_few_rows_is_counted_exactly_and_cont_keeps_the_file_order(tmp_path: Path) -> None:
    rows = [f"{t / 100:.2f},{t},1,2,3,4,5,6" for t in range(100)]
    rows[10], rows[11] = rows[11], rows[10]  # one swap: two rows out of place
    path = tmp_path / "swapped.csv"
    path.write_text("time,x,Fx,Fy,Fz,Mx,My,Mz\n" + "\n".join(rows) + "\n")
    (trial,) = ftlog.load(path)
    note = next(n for n in trial.meta.source.notes if "time order" in n)
    assert "1 of 100 rows" in note  # one swap: one row out of place
    assert list(trial["cont"][9:13]) == [9, 11, 10, 12]  # each sample keeps its row of the file
    assert np.all(np.diff(trial["t"]) > 0)


def test_a_large_reorder_needs_the_option(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    order = rng.permutation(100)
    rows = [f"{t / 100:.2f},1,2,3,4,5,{t}" for t in order]
    path = tmp_path / "shuffled.csv"
    path.write_text("time,Fx,Fy,Fz,Mx,My,Mz\n" + "\n".join(rows) + "\n")
    with pytest.raises(FormatError, match=r"would move \d+ of 100 rows.*--reorder"):
        ftlog.load(path)
    (trial,) = ftlog.load(path, reorder=True)
    assert np.array_equal(trial["Mz"], np.arange(100))
    assert any("moved" in n for n in trial.meta.source.notes)
