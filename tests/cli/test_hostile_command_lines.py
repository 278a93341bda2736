"""Hostile command lines and inputs: one line on stderr, a non-zero exit, never a traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import ftlog
from ftlog.sim.synthetic import make_trial
from ftlog.store.dataset import INDEX

from ..conftest import SAMPLES

CSV = SAMPLES / "rostopic" / "push_rostopic_wrench.csv"


SLOW = pytest.mark.slow  # cases that start several ftlog processes: one of a kind stays in the edit loop


def _run(*args: str | Path, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run([sys.executable, "-m", "ftlog", *map(str, args)], capture_output=True, check=False,
                          timeout=120, env=env)  # fmt: skip


def _one_line(done: subprocess.CompletedProcess[bytes]) -> str:
    err = done.stderr.decode("utf-8", "replace")
    assert done.returncode != 0, err
    assert "Traceback" not in err, err
    assert "internal error" not in err, err
    lines = [line for line in err.splitlines() if line.strip() and not line.startswith("note:")]
    assert lines, err
    assert lines[-1].startswith(("ftlog: error:", "Error:")), err
    return lines[-1]


def _dataset(tmp_path: Path) -> Path:
    ftlog.save([make_trial(seed=1, duration=0.5)], tmp_path / "ds")
    return tmp_path / "ds"


def test_a_fifo_and_a_device_as_input(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    assert "FIFO or device" in _one_line(_run("convert", fifo, "-o", tmp_path / "ds"))
    assert "FIFO or device" in _one_line(_run("info", "/dev/zero"))


@SLOW
def test_rrd_outputs_in_missing_folders_or_on_folders(tmp_path: Path) -> None:
    assert "does not exist" in _one_line(_run("convert", CSV, "-o", tmp_path / "no" / "x.rrd"))
    (tmp_path / "d.rrd").mkdir()
    assert "is a folder" in _one_line(_run("convert", CSV, "-o", tmp_path / "d.rrd"))
    assert "does not exist" in _one_line(_run("view", CSV, "--save", tmp_path / "no" / "x.rrd"))
    assert "is a file, not a folder" in _one_line(_run("export", CSV, "-o", CSV, "--to", "csv"))


@pytest.mark.parametrize(
    "damage",
    [
        "bad json",
        *(pytest.param(d, marks=SLOW) for d in ("invalid utf-8", "duplicate", "outside", "not parquet")),
    ],
)
def test_a_damaged_index(tmp_path: Path, damage: str) -> None:
    ds = _dataset(tmp_path)
    table = pq.read_table(ds / "index.parquet")
    rows = table.to_pylist()
    if damage == "bad json":
        rows[0]["meta"] = "{not json"
    elif damage == "duplicate":
        rows = rows * 2
    elif damage == "outside":
        rows[0]["file"] = "../../etc/passwd"
    if damage == "not parquet":
        (ds / "index.parquet").write_bytes(b"PAR1 nonsense")
    elif damage == "invalid utf-8":
        damaged = pa.Table.from_pylist([{**rows[0], "id": "caf\u00e9"}], schema=table.schema)
        pq.write_table(damaged, ds / "index.parquet", compression="none", write_statistics=False)
        data = (ds / "index.parquet").read_bytes().replace("caf\u00e9".encode(), b"caf\xff\xfe")
        (ds / "index.parquet").write_bytes(data)
    else:
        pq.write_table(pa.Table.from_pylist(rows, schema=table.schema), ds / "index.parquet")
    if damage != "bad json":  # the samples do not need the index's metadata column
        for command in (("segment", ds), ("export", ds, "-o", tmp_path / "out", "--to", "csv")):
            _one_line(_run(*command))
    assert "ftlog repair" in _one_line(_run("info", ds))  # a read command says it, and writes nothing
    fixed = _run("repair", ds)
    assert fixed.returncode == 0, fixed.stdout
    assert f"rebuilt {INDEX}" in fixed.stdout.decode()
    assert ftlog.Dataset(ds).ids() == ["synthetic-n4-s1"]


@pytest.mark.parametrize(
    "content",
    [
        b"1,2\n",
        b"t,Fx,Fy,Fz,Mx,My,Mz\n0,1\x1b[31m,2,3,4,5,6\n0.01,1,2,3,4,5,6\n",
        pytest.param(b"\xff\xfe\x00\x00garbage", marks=SLOW),
        pytest.param(
            b"t,Fx,Fy,Fz,Mx,My,Mz\n0,1,2,3,4,5,6\n0.01,1,2\n0.02,1\x01,2,3,4,5,6\n0.03,1,2,3,4,5,6\n",
            marks=SLOW,
        ),
        pytest.param(
            b"t;Fx;Fy;Fz;Mx;My;Mz\n0;1;2;3;4;5;6\n0.01;1\x00;2;3;4;5;6\n0.02;1;2\n0.03;1;2;3;4;5;6\n",
            marks=SLOW,
        ),
    ],
)
def test_odd_csv_content(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "odd.csv"
    path.write_bytes(content)
    done = _run("convert", path, "-o", tmp_path / "ds")
    err = done.stderr.decode("utf-8", "replace")
    assert "Traceback" not in err
    assert "internal error" not in err
    assert "\x1b" not in err  # control bytes are escaped before they reach the terminal
    if done.returncode == 0:  # rows dropped: said, not silent
        (trial,) = ftlog.load(tmp_path / "ds")
        assert "WARNING" in err or sum(trial.meta.counts.dropped.values()) > 0
    else:
        _one_line(done)


def test_nan_in_meta_is_refused(tmp_path: Path) -> None:
    assert "label.t1" in _one_line(_run("convert", CSV, "-o", tmp_path / "ds", "--meta", "label.t1=NaN"))


def test_names_with_control_bytes_and_invalid_utf8(tmp_path: Path) -> None:
    odd = tmp_path / "a\x1b[2Jb.csv"
    odd.write_bytes(b"not,a,recording\n1,2\n")
    line = _one_line(_run("convert", odd, "-o", tmp_path / "ds"))
    assert "\x1b" not in line
    odd_name = Path(os.fsdecode(os.fsencode(tmp_path) + b"/caf\xe9.csv"))
    odd_name.write_bytes(b"1,2\n")
    line = _one_line(_run("convert", odd_name, "-o", tmp_path / "ds2"))
    assert "\udce9" not in line


def test_a_file_name_that_is_no_utf8_converts(tmp_path: Path) -> None:
    """A name of Latin-1 bytes: pyarrow took it as a str path and failed ('internal error')."""
    folder = tmp_path / "lab"
    folder.mkdir()
    name = os.fsdecode(b"caf\xe9.csv")
    (folder / name).write_bytes(CSV.read_bytes())
    done = _run("convert", folder / name, "-o", tmp_path / "ds")
    assert done.returncode == 0, done.stderr
    (trial,) = ftlog.load(tmp_path / "ds")
    assert len(trial) > 0
    assert trial.meta.id.startswith("caf")
    again = _run("convert", folder, "-o", tmp_path / "ds2")  # the same file found in its folder
    assert again.returncode == 0, again.stderr


@pytest.mark.parametrize("odd", ["#", "?", "%", "%41", " "])
def test_a_sqlite3_bag_folder_with_uri_characters_in_its_name_converts(tmp_path: Path, odd: str) -> None:
    """sqlite3 was opened by a URI built from the name unescaped: a valid bag was refused."""
    from .. import bags

    written = tmp_path / "run1"
    bags.write_ros2(written, bags.push(ros1=False)[0])
    bag = written.rename(tmp_path / f"run{odd}1")  # renamed by a user (rosbags cannot write it)
    done = _run("convert", bag, "-o", tmp_path / "ds")
    assert done.returncode == 0, done.stderr.decode()
    (trial,) = ftlog.load(tmp_path / "ds")
    assert len(trial) == 300


def test_an_unreadable_subfolder_is_passed_over_with_its_reason(tmp_path: Path, cli, monkeypatch) -> None:
    """The OS refusing a folder (as it does another user's): listed as passed over, not a traceback."""
    lab = tmp_path / "lab"
    (lab / "locked").mkdir(parents=True)
    (lab / "ok").mkdir()
    (lab / "ok" / "push.csv").write_bytes(CSV.read_bytes())
    (lab / "locked" / "push.csv").write_bytes(CSV.read_bytes())
    real_stat = Path.stat

    def refuse(self: Path, *args: object, **kwargs: object) -> os.stat_result:
        if "locked" in self.parts[-2:] and self.name != "locked":
            raise PermissionError(13, "Permission denied", str(self))
        return real_stat(self, *args, **kwargs)

    real_iterdir = Path.iterdir

    def refuse_listing(self: Path):
        if self.name == "locked":
            raise PermissionError(13, "Permission denied", str(self))
        return real_iterdir(self)

    monkeypatch.setattr(Path, "stat", refuse)
    monkeypatch.setattr(Path, "iterdir", refuse_listing)
    run = cli("convert", lab, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    assert "Traceback" not in run.err
    assert "locked (unreadable: Permission denied)" in run.err


def test_a_newline_in_a_file_name_gives_a_one_line_error(tmp_path: Path) -> None:
    bad = tmp_path / "two\nlines.csv"
    bad.write_text("not,a\nrecording\n")
    done = _run("convert", bad, "-o", tmp_path / "ds")
    assert done.returncode != 0
    lines = [line for line in done.stderr.decode().splitlines() if line.strip()]
    assert len([line for line in lines if line.startswith("ftlog: error:")]) == 1
    assert lines[-1].startswith("ftlog: error:"), lines
    assert "two\\nlines.csv" in lines[-1]
