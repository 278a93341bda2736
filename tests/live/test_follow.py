"""Recordings followed while a real writer (another process) writes them: the dataset is the finished file's.

The writers are the real libraries (mcap's writer, sqlite3 in WAL mode as rosbag2 uses it, a
text file flushed line by line); `ftlog convert --follow` starts while they write.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

import ftlog
from ftlog.analysis.segment import segment

ROOT = Path(__file__).resolve().parents[2]
KINDS = {
    "mcap": "rec.mcap",
    "mcap-unchunked": "rec.mcap",
    "bag-mcap": "rec",
    "rosbag1": "rec.bag.active",
    "bag-sqlite3": "rec",
    "csv": "rec.csv",
}


def start_writer(
    kind: str, tmp_path: Path, *, speed: float = 400.0, seconds: float = 4.0
) -> tuple[Path, subprocess.Popen]:
    """Start writing a 100 Hz push of `seconds`, `speed` samples a second; return its path once made."""
    path = tmp_path / KINDS[kind]
    command = [sys.executable, "-m", "tests.live.writer", kind, str(path), "--speed", str(speed),
               "--seconds", str(seconds)]  # fmt: skip
    writer = subprocess.Popen(command, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)})
    deadline = time.monotonic() + 60
    while not path.exists():
        assert writer.poll() is None, "the writer ended before making its file"
        assert time.monotonic() < deadline
        time.sleep(0.01)
    return path, writer


@pytest.mark.parametrize("kind", list(KINDS))
def test_convert_follow_gives_the_dataset_of_the_finished_file(cli, tmp_path: Path, kind: str) -> None:
    path, writer = start_writer(kind, tmp_path)
    idle = ["--idle", "1.5"] if kind == "csv" else []  # a CSV has no end mark: its writer stops writing
    followed = cli("convert", "--follow", path, *idle, "-o", tmp_path / "followed")
    assert writer.wait(timeout=60) == 0
    assert followed.code == 0, followed.err
    assert "following" in followed.out
    if kind == "rosbag1":
        assert not path.exists()  # renamed to rec.bag when the recorder closed it
        path = path.with_name("rec.bag")
    finished = cli("convert", path, "-o", tmp_path / "finished")
    assert finished.code == 0, finished.err
    (a,), (b,) = ftlog.load(tmp_path / "followed"), ftlog.load(tmp_path / "finished")
    assert len(a) == len(b) == 400
    for column in ("t", "Fx", "Fy", "Fz", "Mx", "My", "Mz"):
        np.testing.assert_array_equal(a[column], b[column])  # sample for sample
    # The phases said while it was written are the offline segmentation's, to the sample.
    offline = segment(b)
    said = dict(re.findall(r"^\s+(transient|steady) from ([\d.]+) s", followed.out, re.MULTILINE))
    assert float(said["transient"]) == pytest.approx(offline.contact, abs=1e-3)
    assert float(said["steady"]) == pytest.approx(offline.settled, abs=1e-3)
    assert "read 400" in followed.out


def test_view_follow_streams_the_recording_as_it_grows(cli, tmp_path: Path) -> None:
    path, writer = start_writer("mcap", tmp_path, speed=200.0)
    live = tmp_path / "live.rrd"
    run = cli("view", "--follow", path, "--save", live, "--report", tmp_path / "r.json")
    assert writer.wait(timeout=60) == 0
    assert run.code == 0, run.err
    report = json.loads((tmp_path / "r.json").read_text())
    (trial,) = ftlog.load(path)
    frame = RrdReader(live).stream().collect().reader(index="time", contents="/**").to_pandas()
    force = np.stack(frame["/ft/force:Scalars:scalars"].dropna().to_numpy())
    np.testing.assert_array_equal(force, trial.wrench[:, :3])  # every sample, in the Rerun stream
    times = frame.dropna(subset=["/ft/force:Scalars:scalars"])["time"].dt.total_seconds().to_numpy()
    np.testing.assert_allclose(times, trial["t"], atol=1e-9)
    states = frame["/phase:StateChange:state"].dropna()
    assert [s[0] for s in states] == ["1", "2"]  # transient, then steady, on the live timeline
    offline = segment(trial)
    at = {c["phase"]: c for c in report["changes"]}
    assert at["transient"]["at"] == pytest.approx(offline.contact, abs=1e-3)
    # Latency: onset said within hold_on (30 ms) + a look (20 ms; more on a loaded machine); settling
    # within settle_window + settle_hold (0.6 s) + a look, after the boundary (stream time).
    assert at["transient"]["decided"] - at["transient"]["at"] <= 0.03 + 0.1
    assert at["steady"]["decided"] - at["steady"]["at"] <= 0.6 + 0.1


def test_follow_refuses_what_it_cannot_follow(cli, tmp_path: Path) -> None:
    (tmp_path / "x.hdf5").write_bytes(b"\x89HDF\r\n")
    run = cli("view", "--follow", tmp_path / "x.hdf5", "--save", tmp_path / "x.rrd")
    assert run.code == 2
    assert "follows an .mcap file, a ROS 2 bag folder" in run.err
    assert not (tmp_path / "x.rrd").exists()
    two = cli("convert", "--follow", tmp_path / "x.hdf5", tmp_path / "x.hdf5", "-o", tmp_path / "d")
    assert two.code == 2
    assert "one local recording" in two.err
