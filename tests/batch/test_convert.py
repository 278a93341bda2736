"""Batch conversion: executors, re-conversion, id clashes, staging, nothing half-written."""

from concurrent.futures import ThreadPoolExecutor

import pytest

import ftlog
from ftlog.batch.conversion import convert
from ftlog.inputs.folders import pair_pose_files, trial_ids
from ftlog.store.dataset import INDEX, Dataset, file_name
from ftlog.store.recovery import STAGE as STAGE_PREFIX

from ..conftest import write_csv

ROW = "{t},{fx},2,3,4,5,6\n"


def ft_csv(path, fx=1.0, n=10):
    return write_csv(path, "t,Fx,Fy,Fz,Mx,My,Mz\n" + "".join(ROW.format(t=i / 100, fx=fx) for i in range(n)))


def test_any_executor_can_run_the_batch(tmp_path):
    paths = [ft_csv(tmp_path / f"t{i}.csv", fx=i) for i in range(4)]
    seen = []
    with ThreadPoolExecutor(max_workers=2) as pool:
        report = convert(paths, tmp_path / "ds", executor=pool, on_result=seen.append)
    assert report.ok
    assert [r.path for r in seen] == [str(p) for p in paths]  # input order
    ds = Dataset(tmp_path / "ds")
    assert [ds[f"t{i}"]["Fx"][0] for i in range(4)] == [0.0, 1.0, 2.0, 3.0]


def test_process_pool_by_default(tmp_path):
    paths = [ft_csv(tmp_path / f"t{i}.csv", fx=i) for i in range(3)]
    report = convert(paths, tmp_path / "ds", jobs=2)
    assert report.ok
    assert len(Dataset(tmp_path / "ds")) == 3
    assert not [p for p in (tmp_path / "ds").iterdir() if p.name.startswith(STAGE_PREFIX)]


def test_reconverting_replaces_that_trial_only(tmp_path):
    a, b = ft_csv(tmp_path / "a.csv", fx=1), ft_csv(tmp_path / "b.csv", fx=1)
    convert([a, b], tmp_path / "ds", jobs=1)
    before_b = (tmp_path / "ds" / "b.parquet").stat().st_mtime_ns
    ft_csv(a, fx=7)
    report = convert([a], tmp_path / "ds")
    assert report.ok
    ds = Dataset(tmp_path / "ds")
    assert ds.ids() == ["a", "b"]
    assert ds["a"]["Fx"][0] == 7.0
    assert (tmp_path / "ds" / "b.parquet").stat().st_mtime_ns == before_b


def test_a_failing_input_writes_nothing(tmp_path):
    good = ft_csv(tmp_path / "good.csv")
    lines = ["trial,t,Fx,Fy,Fz,Mx,My,Mz", "a,0,1,1,1,1,1,1", "b,0,,,,,,"]  # trial b has no F/T rows
    bad = write_csv(tmp_path / "bad.csv", "\n".join(lines) + "\n")
    report = convert([good, bad], tmp_path / "ds", jobs=1)
    assert [r.ok for r in report.results] == [True, False]
    assert "no complete F/T rows for trial 'b'" in report.failed[0].error
    names = sorted(p.name for p in (tmp_path / "ds").iterdir())
    assert names == ["good.parquet", INDEX]  # not bad-a: the whole input failed


def test_id_clash_with_another_source_is_refused(tmp_path):
    ft_csv(tmp_path / "x" / "t.csv") if (tmp_path / "x").mkdir() is None else None
    convert([tmp_path / "x" / "t.csv"], tmp_path / "ds")
    (tmp_path / "y").mkdir()
    other = ft_csv(tmp_path / "y" / "t.csv", fx=9)
    report = convert([other], tmp_path / "ds")
    assert not report.ok
    assert "trial id 't' is already in" in report.failed[0].error
    assert Dataset(tmp_path / "ds")["t"]["Fx"][0] == 1.0
    renamed = convert([other], tmp_path / "ds", meta=ftlog.MetaSpec(values={"id": "t-y"}))
    assert renamed.ok
    assert Dataset(tmp_path / "ds").ids() == ["t", "t-y"]


def test_same_stems_in_one_run_get_folder_qualified_ids(tmp_path):
    (tmp_path / "day1").mkdir()
    (tmp_path / "day2").mkdir()
    paths = [ft_csv(tmp_path / "day1" / "push.csv"), ft_csv(tmp_path / "day2" / "push.csv")]
    assert trial_ids(paths)[0].endswith("day1-push")
    report = convert([tmp_path], tmp_path / "ds")
    assert report.ok
    assert [i.rsplit("-", 2)[-2:] for i in Dataset(tmp_path / "ds").ids()] == [
        ["day1", "push"],
        ["day2", "push"],
    ]


def test_clash_inside_one_run_is_reported_not_overwritten(tmp_path):
    lines = ["trial,t,Fx,Fy,Fz,Mx,My,Mz", "1,0,1,1,1,1,1,1"]
    split = write_csv(tmp_path / "a.csv", "\n".join(lines) + "\n")  # makes trial 'a-1'
    plain = ft_csv(tmp_path / "a-1.csv", fx=5)  # also 'a-1'
    report = convert([split, plain], tmp_path / "ds", jobs=1)
    assert [r.ok for r in report.results] == [True, False]
    assert "was also made from" in report.failed[0].error
    assert Dataset(tmp_path / "ds")["a-1"]["Fx"][0] == 1.0
    assert (tmp_path / "ds" / file_name("a-1")).is_file()


def test_pose_files_are_paired_by_name(tmp_path):
    paths = [tmp_path / n for n in ("1_wrench.csv", "1_orientations.csv", "2_wrench.csv", "x_pose.csv")]
    for path in paths:
        path.write_text("t\n")
    inputs, pairs = pair_pose_files(paths)
    assert inputs == [paths[0], paths[2], paths[3]]
    assert pairs == {paths[0]: paths[1]}


def test_sidecar_beside_the_input(tmp_path):
    path = ft_csv(tmp_path / "peg.csv")
    (tmp_path / "peg.yaml").write_text("shape_sides: 5\noffset: {x: 1.5mm, y: -2mm}\nlabels: {t1: up}\n")
    report = convert([path], tmp_path / "ds", meta=ftlog.MetaSpec(values={"shape_sides": "6"}))
    assert report.ok
    trial = Dataset(tmp_path / "ds")["peg"]
    assert trial.meta.shape_sides == 6  # the command line wins over the sidecar
    assert trial.meta.offset.x == pytest.approx(0.0015)
    assert trial.meta.offset.y == pytest.approx(-0.002)
    assert trial.meta.labels == {"t1": "up"}


def test_public_api_load_and_save(tmp_path, trial):
    ftlog.save(trial, tmp_path / "ds")
    assert ftlog.load(tmp_path / "ds") == [trial]
    assert ftlog.load(tmp_path / "ds" / file_name(trial.meta.id)) == [trial]
    (loaded,) = ftlog.load(ft_csv(tmp_path / "t.csv"), rate=None)
    assert len(loaded) == 10


def test_output_inside_the_input_folder_is_not_read_back(tmp_path):
    ft_csv(tmp_path / "a.csv")
    assert convert([tmp_path], tmp_path / "ds").ok
    again = convert([tmp_path], tmp_path / "ds")
    assert [r.path for r in again.results] == [str(tmp_path / "a.csv")]
