"""Class 6: hints built from the file, and every input that can be named can be named on the command line."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import ftlog
from ftlog.errors import FormatError


def _bare(path: Path, width: int, *, epoch: bool = False) -> Path:
    rows = []
    for k in range(50):
        time = [f"{1_700_000_000 + k // 100}", f"{(k % 100) * 10_000_000}"] if epoch else [f"{k / 100:.2f}"]
        rows.append(",".join(time + [f"{k + c}" for c in range(width - len(time))]))
    path.write_text("\n".join(rows) + "\n")
    return path


@pytest.mark.parametrize(("width", "epoch"), [(6, False), (7, False), (8, True), (10, False)])
def test_the_hint_names_every_column_and_can_be_followed(tmp_path: Path, width: int, epoch: bool) -> None:
    path = _bare(tmp_path / "bare.csv", width, epoch=epoch)
    with pytest.raises(FormatError) as caught:
        ftlog.load(path)
    match = re.search(r"--columns (\S+)", str(caught.value))
    assert match is not None, caught.value
    names = match.group(1).split(",")
    assert len(names) == width
    options: dict[str, object] = {"columns": names}
    if "--time-col sec+nsec" in str(caught.value):
        options["time_col"] = "sec+nsec"
    if "--rate" in str(caught.value):
        options["rate"] = 100.0
    (trial,) = ftlog.load(path, **options)  # the hint, followed, converts
    assert len(trial) == 50
    assert np.allclose(np.diff(trial["t"]), 0.01)


def test_a_headerless_pose_file_can_be_named(tmp_path: Path) -> None:
    wrench = tmp_path / "x_wrench.csv"
    wrench.write_text("t,Fx,Fy,Fz,Mx,My,Mz\n" + "".join(f"{k / 100},1,2,3,4,5,6\n" for k in range(50)))
    pose = tmp_path / "poses.csv"
    pose.write_text("".join(f"{k / 50},{k / 1000},0.002,0.01,0,0,0,1\n" for k in range(25)))
    with pytest.raises(FormatError, match=r"--pose-columns t,x,y,z,qx,qy,qz,qw"):
        ftlog.load(wrench, pose_file=pose)
    names = ["t", "x", "y", "z", "qx", "qy", "qz", "qw"]
    (trial,) = ftlog.load(wrench, pose_file=pose, pose_columns=names)
    assert np.nanmax(trial["Px"]) == pytest.approx(0.024, abs=1e-3)
    assert np.isfinite(trial["Az"]).sum() > 40
