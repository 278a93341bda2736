"""Done when: a folder mixing bags, their lab text exports and a bag with a clashing definition converts."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import ftlog

from ..bags import push, write_ros1
from .test_echo_dumps import _dump
from .test_type_definitions import test_ros1_connections_with_clashing_definitions_of_one_type as _clash


def test_a_lab_folder_converts_every_f_t_stream_and_exits_0(tmp_path: Path, cli) -> None:
    lab = tmp_path / "lab"
    lab.mkdir()
    expected: dict[str, np.ndarray] = {}
    for k in range(2):
        messages, _, values = push(150 + k, ros1=True)
        write_ros1(lab / f"push{k}.bag", messages)
        expected[f"push{k}"] = values
        (lab / f"push{k}_notes.txt").write_text("operator: A\nsurface: steel\n")
        (lab / f"push{k}_peaks.txt").write_text("trial,peak\n1,30.5\n")
    _, _, values = _dump(lab / "echo_wrench.txt", 120)
    expected["echo_wrench"] = values
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    _clash(scratch)  # writes clash.bag there and checks it reads
    shutil.copy(scratch / "clash.bag", lab / "clash.bag")
    run = cli("convert", lab, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    dataset = ftlog.Dataset(tmp_path / "ds")
    assert set(dataset.ids()) == {*expected, "clash"}
    for trial_id, values in expected.items():
        assert np.array_equal(dataset[trial_id].wrench, values), trial_id
    assert all(t.meta.counts.balanced() for t in dataset)
    assert "damaged" not in run.err


def _export(path: Path, stamps: np.ndarray, values: np.ndarray, digits: int = 9) -> Path:
    """The lab's own CSV export of a bag's F/T topic (rostopic echo -p), printed to `digits` digits."""
    head = "%time,field.header.stamp," + ",".join(
        f"field.wrench.{q}.{a}" for q in ("force", "torque") for a in "xyz"
    )
    rows = (
        f"{s},{s}," + ",".join(f"{v:.{digits}g}" for v in row) for s, row in zip(stamps, values, strict=True)
    )
    path.write_text(head + "\n" + "\n".join(rows) + "\n")
    return path


def test_a_bag_and_the_labs_export_of_it_are_converted_once(tmp_path: Path, cli) -> None:
    lab = tmp_path / "lab"
    lab.mkdir()
    messages, stamps, values = push(300, ros1=True)
    write_ros1(lab / "push0.bag", messages)
    _export(lab / "push0.csv", stamps, values, digits=6)
    run = cli("convert", lab, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    dataset = ftlog.Dataset(tmp_path / "ds")
    assert dataset.ids() == ["push0"]
    assert dataset["push0"].meta.source.format != "csv"  # the recording kept, its export said once
    assert np.array_equal(dataset["push0"].wrench, values)
    said = [line for line in run.err.splitlines() if "same 300 samples" in line]
    assert len(said) == 1
    assert "push0.csv" in said[0]
    assert "push0.bag" in said[0]
    with pytest.warns(
        ftlog.DuplicateInputWarning, match=r"push0\.csv holds the same 300 samples as push0\.bag"
    ):
        (trial,) = ftlog.load(lab)  # the API keeps one too, with a warning that says which
    assert trial.meta.source.format != "csv"


def test_a_bag_and_a_different_csv_of_one_name_are_both_kept(tmp_path: Path, cli) -> None:
    lab = tmp_path / "lab"
    lab.mkdir()
    messages, _, values = push(300, ros1=True)
    write_ros1(lab / "push0.bag", messages)
    _, stamps, other = push(200, ros1=True)
    _export(lab / "push0.csv", stamps, other)
    run = cli("convert", lab, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    dataset = ftlog.Dataset(tmp_path / "ds")
    assert sorted(dataset.ids()) == ["push0", "push0-csv"]
    assert np.array_equal(dataset["push0"].wrench, values)
    assert len(dataset["push0-csv"]) == 200


def test_an_id_clash_within_a_run_gives_a_hint_that_works(tmp_path: Path, cli) -> None:
    for k in range(2):
        (tmp_path / f"lab{k}").mkdir()
        messages, _, _ = push(120 + k, ros1=True)
        write_ros1(tmp_path / f"lab{k}" / "push.bag", messages)
    run = cli("convert", tmp_path / "lab0", tmp_path / "lab1", "--meta", "id=push", "-o", tmp_path / "ds")
    assert run.code == 1
    hint = run.err.strip().splitlines()[-1]
    assert "--meta id=" in hint
    assert "on its own" in hint  # --meta id= again on both inputs would clash again
    again = cli("convert", tmp_path / "lab1", "--meta", "id=push-b", "-o", tmp_path / "ds")
    assert again.code == 0, again.err
    assert sorted(ftlog.Dataset(tmp_path / "ds").ids()) == ["push", "push-b"]
