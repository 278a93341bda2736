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
