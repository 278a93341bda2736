"""Datasets that never lose a trial: eight converts at once, kill -9 at random points, then re-runs."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

import ftlog
from ftlog.store.dataset import INDEX

pytestmark = pytest.mark.slow  # whole processes, killed and raced: run by make test and .ci/run

HEADER = "t,Fx,Fy,Fz,Mx,My,Mz\n"


def _inputs(folder: Path, n: int, rows: int = 400) -> list[Path]:
    folder.mkdir(parents=True)
    paths = []
    for k in range(n):
        path = folder / f"{folder.name}-{k:03d}.csv"
        path.write_text(HEADER + "".join(f"{i / 100},{k},{i},-30,0,0,0\n" for i in range(rows)))
        paths.append(path)
    return paths


def _ftlog(*args: str | Path) -> list[str]:
    return [sys.executable, "-m", "ftlog", *map(str, args)]


def _check(dataset: Path) -> set[str]:
    """Return the ids of a dataset after checking that every index row reads back as its trial."""
    ds = ftlog.Dataset(dataset)
    ids = ds.ids()
    assert len(ids) == len(set(ids))
    for trial in ds:  # each row's file holds its own trial
        assert trial.meta.id in ids
    return set(ids)


def _wait_for_group_to_end(pgid: int, timeout: float = 10.0) -> None:
    """Wait until no process of the group is left (the killed convert's workers end with it)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    os.killpg(pgid, signal.SIGKILL)
    pytest.fail("pool workers outlived the killed convert")


def test_eight_converts_into_one_dataset_lose_nothing(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    folders = [tmp_path / f"lab{k}" for k in range(8)]
    expected = {p.stem for f in folders for p in _inputs(f, 4)}
    runs = [subprocess.Popen(_ftlog("convert", f, "-o", out, "-j", "1"), stdout=subprocess.DEVNULL,
                             stderr=subprocess.PIPE) for f in folders]  # fmt: skip
    for run in runs:
        _, err = run.communicate(timeout=300)
        assert run.returncode == 0, err.decode()
    assert _check(out) == expected
    assert pq.read_table(out / INDEX).num_rows == len(expected)
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # no scratch left


def test_kill_9_at_random_points_then_every_rerun_succeeds(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    inputs = _inputs(tmp_path / "lab", 500)
    rng = random.Random(13)  # noqa: S311 - seeded kill times, not secrets
    kills = 0
    for _ in range(12):
        command = _ftlog("convert", tmp_path / "lab", "-o", out, "-j", "2")
        run = subprocess.Popen(
            command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        time.sleep(rng.uniform(0.4, 1.8))
        if run.poll() is None:
            os.kill(run.pid, signal.SIGKILL)  # the convert alone: its pool workers must die with it
            kills += 1
        run.wait(timeout=60)
        _wait_for_group_to_end(run.pid)
        if out.exists() and any(out.iterdir()):  # (an empty folder is no dataset: nothing to check)
            info = subprocess.run(
                _ftlog("info", out), capture_output=True, text=True, check=False, timeout=120
            )
            assert info.returncode == 0, info.stderr  # the interrupted dataset opens (and is repaired)
            _check(out)
    assert kills >= 10
    final = subprocess.run(_ftlog("convert", tmp_path / "lab", "-o", out), capture_output=True, text=True,
                           check=False, timeout=300)  # fmt: skip
    assert final.returncode == 0, final.stderr
    assert _check(out) == {p.stem for p in inputs}
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]


def test_a_dataset_that_lost_its_index_is_written_to_not_refused_and_repair_lists_the_rest(
    tmp_path: Path,
) -> None:
    out = tmp_path / "ds"
    ftlog.convert(_inputs(tmp_path / "lab", 3), out)
    (out / INDEX).unlink()  # the index lost (deleted by hand, a disk error)
    (out / ".stage-999999-0").mkdir()  # and a stage folder of a process long gone
    (out / ".index.parquet.999999.abc.tmp").write_bytes(b"half")
    again = ftlog.convert(_inputs(tmp_path / "more", 1), out)
    assert again.ok
    assert _check(out) == {"more-000"}  # no file adopted that no journal names
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]  # a writer cleans dead scratch
    fixed = subprocess.run(_ftlog("repair", out), capture_output=True, text=True, check=False, timeout=120)
    assert fixed.returncode == 0, fixed.stderr
    assert len(_check(out)) == 4


def test_info_on_a_dataset_killed_before_its_first_commit_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    (out / ".stage-999999-0").mkdir(parents=True)  # all a convert killed at once leaves
    info = subprocess.run(_ftlog("info", out), capture_output=True, text=True, check=False, timeout=120)
    assert info.returncode == 0, info.stderr
    assert "0 trials" in info.stdout
    assert ".stage-999999-0" in info.stderr  # said, and left for a writer or `ftlog repair`
    assert (out / ".stage-999999-0").is_dir()
    fixed = subprocess.run(_ftlog("repair", out), capture_output=True, text=True, check=False, timeout=120)
    assert fixed.returncode == 0, fixed.stderr
    assert "removed .stage-999999-0" in fixed.stdout
    assert not list(out.iterdir())


def test_ctrl_c_stops_a_conversion_within_a_second_and_leaves_no_partial_file(tmp_path: Path) -> None:
    out = tmp_path / "ds"
    _inputs(tmp_path / "lab", 500)
    command = _ftlog("convert", tmp_path / "lab", "-o", out, "-j", "2")
    run = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    time.sleep(1.0)
    assert run.poll() is None  # still converting
    asked = time.monotonic()
    os.killpg(run.pid, signal.SIGINT)  # what Ctrl-C sends to the terminal's foreground group
    _, err = run.communicate(timeout=30)
    assert time.monotonic() - asked < 2.0, "the conversion did not stop within a second or so"
    assert run.returncode != 0
    assert "Traceback" not in err.decode()
    _wait_for_group_to_end(run.pid)
    if out.exists():  # what was committed reads back whole; no scratch of the run is left
        _check(out)
        assert not [p.name for p in out.iterdir() if p.name.startswith(".")]


def test_kill_9_while_writing_an_rrd_leaves_scratch_the_next_run_removes(tmp_path: Path) -> None:
    """A kill -9 during `-o X.rrd` left its scratch dataset (up to 73 MB) in the user's folder for good."""
    lab = tmp_path / "lab"
    _inputs(lab, 40, rows=3000)
    folder = tmp_path / "out"
    folder.mkdir()
    (folder / ".notes.123.txt").write_text("the user's own hidden file")  # not ftlog's: never touched
    target = folder / "trials.rrd"
    run = subprocess.Popen(_ftlog("convert", lab, "-o", target, "-j", "1"), stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL, start_new_session=True)  # fmt: skip
    deadline = time.monotonic() + 120
    while not [p for p in folder.iterdir() if p.name.startswith(".ftlog-")] and time.monotonic() < deadline:
        time.sleep(0.02)
    time.sleep(1.0)  # well into the conversion
    os.killpg(run.pid, signal.SIGKILL)
    run.wait(timeout=60)
    left = [p.name for p in folder.iterdir() if p.name.startswith(".ftlog-")]
    assert left  # what the kill left behind
    again = subprocess.run(_ftlog("convert", lab, "-o", target, "-q"), capture_output=True, text=True,
                           check=False, timeout=300)  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert sorted(p.name for p in folder.iterdir()) == [".notes.123.txt", "trials.rrd"]
