"""The input layer: folders walked into inputs, each with its ReadOptions whole, the pose file paired."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ftlog.converters.options import ReadOptions
from ftlog.inputs.read import find_inputs, read_all
from ftlog.inputs.spec import ReadSpec


def _ft(path: Path, n: int = 50) -> Path:
    path.write_text("t,Fx,Fy,Fz,Mx,My,Mz\n" + "".join(f"{i / 100},1,2,{-i},4,5,{i}\n" for i in range(n)))
    return path


def _pose(path: Path, n: int = 50) -> Path:
    path.write_text("t,x,y,z\n" + "".join(f"{i / 100},{i / 1000},0.002,0.1\n" for i in range(n)))
    return path


def test_each_input_carries_the_options_whole_with_its_own_pose_file(tmp_path: Path) -> None:
    _ft(tmp_path / "a_wrench.csv")
    _pose(tmp_path / "a_pose.csv")
    _ft(tmp_path / "b.csv")
    spec = ReadSpec(options=ReadOptions(rate=100.0, reorder=True))
    found, skipped = find_inputs([tmp_path], spec)
    assert skipped == []
    by_name = {s.path.name: s for s in found}
    assert sorted(by_name) == ["a_wrench.csv", "b.csv"]  # the pose file is no input of its own
    assert by_name["a_wrench.csv"].options == spec.options.but(pose_file=tmp_path / "a_pose.csv")
    assert by_name["b.csv"].options is spec.options  # nothing to add: the same object, passed on


def test_the_hole_pose_is_applied_by_the_input_layer_to_any_format(tmp_path: Path) -> None:
    _ft(tmp_path / "a_wrench.csv")
    _pose(tmp_path / "a_pose.csv")
    plain, moved = (
        read_all([tmp_path], ReadSpec(options=ReadOptions(hole_pose=hole)))[0]
        for hole in (None, (0.01, 0.0, 0.0, 0.0))
    )
    assert "hole_pose" not in plain.meta.user
    assert moved.meta.user["hole_pose"] == [0.01, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(moved["Px"], plain["Px"] - 0.01, atol=1e-12)
    assert any("relative to the hole" in note for note in moved.meta.source.notes)


def test_keywords_become_read_options() -> None:
    spec = ReadSpec(options={"rate": 50.0, "wrench_topic": "/ft"})  # type: ignore[arg-type]  # as ftlog.load passes
    assert spec.options == ReadOptions(rate=50.0, wrench_topic="/ft")
