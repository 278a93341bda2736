"""Class 8: folders as labs publish them: bare .db3 files, text exports beside bags, empty files."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

import ftlog

from ..bags import push, write_ros1, write_ros2


def test_a_bare_db3_is_read_from_its_own_tables(tmp_path: Path) -> None:
    messages, stamps, values = push(150, ros1=False)
    bag = write_ros2(tmp_path / "bag", messages)
    (db3,) = bag.glob("*.db3")
    bare = tmp_path / "lab" / "run1.db3"
    bare.parent.mkdir()
    shutil.copy(db3, bare)  # no metadata.yaml beside it
    (trial,) = ftlog.load(bare)
    assert np.array_equal(trial.wrench, values)
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert trial.meta.counts.balanced()


def test_a_db3_inside_its_bag_folder_is_read_as_the_bag(tmp_path: Path) -> None:
    messages, _, values = push(150, ros1=False)
    bag = write_ros2(tmp_path / "bag", messages)
    (db3,) = bag.glob("*.db3")
    (trial,) = ftlog.load(db3)
    assert np.array_equal(trial.wrench, values)
    assert any("one file of the ROS 2 bag" in n for n in trial.meta.source.notes)


def test_a_folder_of_bags_and_their_text_exports_converts_every_bag(tmp_path: Path, cli) -> None:
    lab = tmp_path / "lab"
    lab.mkdir()
    for k in range(2):
        messages, _, _ = push(120, ros1=True)
        write_ros1(lab / f"push{k}.bag", messages)
        (lab / f"push{k}_notes.txt").write_text(f"operator: A\nsurface: steel {k}\nresult: ok\n")
        (lab / f"push{k}_summary.txt").write_text("trial,peak\n1,30.5\n2,31.0\n")  # a table, but no F/T
    (lab / "empty.txt").write_bytes(b"")
    run = cli("convert", lab, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    assert ftlog.Dataset(tmp_path / "ds").ids() == ["push0", "push1"]
    assert "passed over" in run.err
    named = cli("convert", lab / "push0_summary.txt", "-o", tmp_path / "ds2")
    assert named.code == 1  # named on the command line, it fails the run
    assert "no force/torque" in named.err or "F/T" in named.err


def _headerless(path: Path, sep: str) -> Path:
    """A sensor's text log without a header row: t, Fx, Fy, Fz, Mx, My, Mz at 100 Hz."""
    rows = (
        sep.join(f"{v:.4f}" for v in (i / 100, 0.1 * i, 0.2, -0.06 * i, 0.01, 0.02, 0.03)) for i in range(400)
    )
    path.write_text("\n".join(rows) + "\n")
    return path


def test_a_headerless_text_recording_in_a_folder_fails_with_a_hint_that_works(tmp_path: Path, cli) -> None:
    lab = tmp_path / "lab"
    lab.mkdir()
    _headerless(lab / "run1.txt", " ")
    _headerless(lab / "run2.txt", "\t")
    (lab / "notes.txt").write_text("We pushed the peg.\nSensor FT-150, tared.\n")
    run = cli("convert", lab, "-o", tmp_path / "ds")
    assert run.code == 1  # two recordings ftlog could not read: not "no recording", never exit 0
    assert "written to" not in run.out + run.err
    assert not (tmp_path / "ds").exists()
    hint = run.err.split("--columns ")[1].split()[0]
    assert hint == "t,Fx,Fy,Fz,Mx,My,Mz"
    again = cli("convert", lab, "--columns", hint, "-o", tmp_path / "ds")
    assert again.code == 0, again.err
    trials = ftlog.load(tmp_path / "ds")
    assert [t.meta.id for t in trials] == ["run1", "run2"]
    assert np.allclose(trials[0]["Fz"], -0.06 * np.arange(400))
    assert "notes.txt" in again.err  # the prose is passed over, and said
