"""Done when: a folder mixing bags, their lab text exports and a bag with a clashing definition converts."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

import ftlog

from ..bags import push, write_ros1
from .test_echo_dumps import _dump
from .test_type_definitions import test_ros1_connections_with_clashing_definitions_of_one_type as _clash


def test_a_lab_folder_converts_every_f_t_stream_and_exits_0(tmp_path: Path, cli) -> None:
    lab = tmp_path / "lab"
    lab.mkdir()
    expected: dict[str, np.ndarray] = {}
    for k in range(2):
        messages, _, values = push(150, ros1=True)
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
