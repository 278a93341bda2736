"""Hostile trial ids: every writer keeps its files inside -o and never removes what it did not make."""

from __future__ import annotations

from pathlib import Path

import pytest

import ftlog
from ftlog.core.names import MAX_STEM, NameBook, safe_name
from ftlog.export.writers import FORMATS, export
from ftlog.sim.synthetic import make_trial

HOSTILE = [".", "..", "../../x", "/etc/passwd", "a/b", "a_b", "a\x1b[31mb", "x" * 500, "index", "INDEX",
           "", " ", "é", "a\x00b", ".hidden", "-", "con"]  # fmt: skip


@pytest.mark.parametrize("trial_id", HOSTILE)
def test_a_safe_name_never_leaves_its_folder(trial_id: str) -> None:
    name = safe_name(trial_id)
    assert name not in {"", ".", ".."}
    assert not name.startswith(".")
    assert "/" not in name
    assert "\\" not in name
    assert all(c.isprintable() and c.isascii() for c in name)
    assert len(name) <= MAX_STEM
    assert name.lower() != "index"


def test_names_are_unique_within_a_run() -> None:
    book = NameBook()
    names = [book.name(i) for i in HOSTILE]
    assert len({n.lower() for n in names}) == len(HOSTILE)
    assert book.name("a/b") == names[HOSTILE.index("a/b")]  # the same id, the same name
    assert safe_name("sim-n4-x+3.0-y+0.0-a+0-s0") == "sim-n4-x+3.0-y+0.0-a+0-s0"  # readable ids kept


def _trial(trial_id: str):
    trial = make_trial(seed=1, duration=0.5)
    return trial.with_meta(trial.meta.replaced(id=trial_id))


@pytest.mark.parametrize("fmt", FORMATS)
def test_export_of_a_dot_id_keeps_the_output_folder(tmp_path: Path, fmt: str) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "precious.txt").write_text("keep me\n")
    written = export([_trial("."), _trial(".."), _trial("../../escape")], out, fmt)
    assert (out / "precious.txt").read_text() == "keep me\n"
    assert len(written) == 3
    for path in written:
        assert path.parent == out
        assert path.exists()
    assert not (tmp_path / "escape").exists()
    assert not list(tmp_path.parent.glob("escape*"))


def test_export_refuses_to_replace_a_folder_it_did_not_write(tmp_path: Path) -> None:
    out = tmp_path / "out"
    (out / "t").mkdir(parents=True)
    (out / "t" / "notes.txt").write_text("mine\n")
    with pytest.raises(ftlog.FtlogError, match="not a ROS 2 bag"):
        export([_trial("t")], out, "rosbag2")
    assert (out / "t" / "notes.txt").read_text() == "mine\n"
    first = export([_trial("u")], out, "rosbag2")
    again = export([_trial("u")], out, "rosbag2")  # a bag it wrote before is replaced whole
    assert first == again
    assert (again[0] / "metadata.yaml").is_file()


def test_export_command_with_a_dot_id(cli, tmp_path: Path) -> None:
    ftlog.save([make_trial(seed=0, duration=0.5)], tmp_path / "ds")
    out = tmp_path / "bags"
    out.mkdir()
    (out / "precious.txt").write_text("keep me\n")
    src = tmp_path / "in.csv"
    export([make_trial(seed=0, duration=0.5)], tmp_path / "csv", "csv")[0].rename(src)
    run = cli("convert", src, "-o", tmp_path / "ds2", "--meta", "id=.")
    assert run.code == 0, run.err
    run = cli("export", tmp_path / "ds2", "-o", out, "--to", "rosbag2")
    assert run.code == 0, run.err
    assert (out / "precious.txt").read_text() == "keep me\n"
    assert len([p for p in out.iterdir() if p.is_dir()]) == 1


def test_replay_of_an_escaping_id_writes_inside_out(cli, tmp_path: Path) -> None:
    from ftlog.sim import Protocol, simulate

    recorded = simulate((0.003, 0.0, 0.0), protocol=Protocol(duration=1.0, seed=2))
    ftlog.save([recorded.with_meta(recorded.meta.replaced(id="../../escape"))], tmp_path / "ds")
    out = tmp_path / "a" / "b" / "replays"
    run = cli("replay", tmp_path / "ds", "-o", out)
    assert run.code == 0, run.err
    (made,) = out.iterdir()
    assert made.suffix == ".rrd"
    assert not list(tmp_path.rglob("escape-replay.rrd"))
