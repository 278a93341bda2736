"""Class 15: an input at a URL takes from beside it what a local one takes: sidecars and pose files."""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
import pytest

import ftlog

s3fs = pytest.importorskip("s3fs")
pytestmark = pytest.mark.slow  # a SeaweedFS server: make test and .ci/run

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def _upload(folder: Path) -> str:
    url = f"s3://ftlog/{uuid.uuid4().hex[:10]}"
    s3fs.S3FileSystem(skip_instance_cache=True).put(
        f"{folder}/", url.removeprefix("s3://") + "/", recursive=True
    )
    return url


def _same(local: list[ftlog.Trial], remote: list[ftlog.Trial]) -> None:
    assert [t.meta.id for t in remote] == [t.meta.id for t in local]
    for here, there in zip(local, remote, strict=True):
        assert there.columns == here.columns
        for column in here.columns:
            np.testing.assert_array_equal(there[column], here[column], err_msg=f"{here.meta.id} {column}")
        assert there.meta.shape_sides == here.meta.shape_sides
        assert there.meta.offset == here.meta.offset
        assert there.meta.source.units == here.meta.source.units


@pytest.mark.usefixtures("s3")
def test_the_paper_samples_at_a_url_keep_their_sidecars(tmp_path: Path) -> None:
    url = _upload(SAMPLES / "paper")
    local = ftlog.load(SAMPLES / "paper")
    assert all(t.meta.shape_sides is not None for t in local)  # the sidecars give them
    _same(local, ftlog.load(url))
    (one,) = ftlog.load(f"{url}/peg4_x+1.5_y-3.0_a+0.csv")  # one file named: its sidecar still comes
    assert one.meta.shape_sides == 4


@pytest.mark.usefixtures("s3")
def test_a_wrench_file_at_a_url_takes_its_pose_file_beside_it(tmp_path: Path) -> None:
    lab = tmp_path / "lab"
    lab.mkdir()
    t = np.arange(300) / 100
    rows = "\n".join(f"{v},{0.1 * i},0,{-0.1 * i},0,0,0" for i, v in enumerate(t))
    (lab / "push_wrench.csv").write_text("t,Fx,Fy,Fz,Mx,My,Mz\n" + rows + "\n")
    pose = "\n".join(f"{v},{0.001 * i},0.002,0.01,{0.01 * i}" for i, v in enumerate(t[::2]))
    (lab / "push_pose.csv").write_text("t,x,y,z,yaw\n" + pose + "\n")
    local = ftlog.load(lab)
    assert np.isfinite(local[0]["Px"][:-1]).all()  # (the last row is after the last pose sample)
    _same(local, ftlog.load(_upload(lab)))
