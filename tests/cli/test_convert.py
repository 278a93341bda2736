"""The command line: exit codes, one-line errors, summaries, --json, --help and python -m."""

import json
import subprocess
import sys

import numpy as np
import pytest

import ftlog
from ftlog.store.dataset import Dataset

from ..conftest import SAMPLES, write_csv

GOOD = "t,Fx,Fy,Fz,Mx,My,Mz\n" + "".join(f"{i / 100},1,2,3,4,5,6\n" for i in range(10))


def test_convert_samples_and_info(cli, tmp_path):
    run = cli("convert", SAMPLES, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    assert "10 trials, 6400 samples" in run.out
    assert "0 of 10 inputs failed" in run.out
    ds = Dataset(tmp_path / "ds")
    assert len(ds) == 10
    peg = ds["peg4_x+1.5_y-3.0_a+0"]
    assert peg.meta.shape_sides == 4
    assert peg.meta.offset.x == pytest.approx(0.0015)
    assert peg.meta.clearance == pytest.approx(0.0005)
    assert peg["Px"][0] == pytest.approx(0.0015)  # mm from the sidecar's units
    assert peg.meta.user == {"synthetic": True}
    info = cli("info", tmp_path / "ds", "--json")
    assert info.code == 0
    data = json.loads(info.out)
    assert data["trials"] == 10
    assert data["shapes"] == {"3": 1, "4": 3, "6": 2, "200": 2, "unknown": 2}
    lowest_fz = min(float(t["Fz"].min()) for t in ds)
    assert data["ranges"]["Fz"][0] == lowest_fz  # from the Parquet footers
    assert data["ranges"]["Px"] == pytest.approx([-0.0045, 0.0075])
    text = cli("info", tmp_path / "ds")
    assert "10 trials, 6400 samples" in text.out


def test_info_on_a_file(cli):
    run = cli("info", SAMPLES / "plotjuggler" / "push_plotjuggler.csv", "--json")
    assert run.code == 0
    data = json.loads(run.out)
    (trial,) = data["list"]
    assert trial["samples"] == 600
    assert trial["ranges"]["Fz"][0] < -25
    assert trial["meta"]["source"]["topics"]["/peg_pose"] == "pose columns (quaternion)"


def test_one_bad_input_does_not_stop_the_others(cli, tmp_path):
    good = write_csv(tmp_path / "good.csv", GOOD)
    bad = write_csv(tmp_path / "bad.csv", "a,b\n1,2\n")
    run = cli("convert", good, bad, "-o", tmp_path / "ds")
    assert run.code == 1
    errors = [line for line in run.err.splitlines() if line.startswith("ftlog: error:")]
    assert errors == [
        (
            f"ftlog: error: {bad}: no force/torque columns found; columns: 'a', 'b'; "
            "name them with --map Fx=COL,Fy=COL,Fz=COL,Mx=COL,My=COL,Mz=COL"
        )
    ]
    assert Dataset(tmp_path / "ds").ids() == ["good"]
    assert "1 of 2 inputs failed" in run.out


def test_usage_errors_exit_2(cli, tmp_path):
    good = write_csv(tmp_path / "good.csv", GOOD)
    assert cli("convert", good).code == 2  # no -o
    assert cli("convert", good, "-o", tmp_path / "o", "--frobnicate").code == 2
    run = cli("convert", good, "-o", tmp_path / "o", "--units", "length=furlong")
    assert run.code == 2
    assert "unknown length unit 'furlong'" in run.err
    assert cli("convert", tmp_path / "missing.csv", "-o", tmp_path / "o").code == 2
    run = cli("convert", good, "-o", tmp_path / "o", "--meta", "shape_sides")
    assert run.code == 2
    assert run.err.strip() == "ftlog: error: --meta item 'shape_sides' is not KEY=VALUE"
    run = cli("convert", good, "-o", tmp_path / "o", "--format", "xls")
    assert run.code == 2
    assert (
        run.err.strip()
        == "ftlog: error: unknown format 'xls'; known: csv, mcap, parquet, rosbag1, rosbag2, rostopic-echo"
    )


def test_errors_are_one_line_and_debug_shows_the_traceback(cli, tmp_path):
    bad = write_csv(tmp_path / "bad.csv", "a,b\n1,2\n")
    run = cli("info", bad)
    assert run.code == 1
    assert run.err.count("\n") == 1
    assert run.err.startswith("ftlog: error: ")
    run = cli("--debug", "info", bad)
    assert "Traceback" in run.err


def test_output_folder_that_is_not_a_dataset(cli, tmp_path):
    good = write_csv(tmp_path / "in" / "good.csv", GOOD) if (tmp_path / "in").mkdir() is None else None
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "thesis.tex").write_text("x")
    run = cli("convert", good, "-o", tmp_path / "out")
    assert run.code == 1
    assert "is not an ftlog dataset (it holds 'thesis.tex'); choose a new or empty folder" in run.err


def test_version_and_help_of_every_command(cli):
    assert cli("--version").out.strip() == f"ftlog, version {ftlog.__version__}"
    for command in ([], ["convert"], ["info"]):
        run = cli(*command, "--help")
        assert run.code == 0
        assert "Usage: ftlog" in run.out


def test_python_dash_m(tmp_path):
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "ftlog",
            "info",
            str(SAMPLES / "rostopic" / "push_rostopic_wrench.csv"),
            "--json",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["samples"] == 600


def test_meta_options_and_name_pattern(cli, tmp_path):
    path = write_csv(tmp_path / "peg6_x2.5_y-1.csv", GOOD)
    run = cli(
        "convert",
        path,
        "-o",
        tmp_path / "ds",
        "--name-pattern",
        "peg{shape_sides}_x{offset_x:mm}_y{offset_y:mm}",
        "--meta",
        "offset_angle=5deg,label.t1=move left,operator=kim",
    )
    assert run.code == 0, run.err
    (trial,) = Dataset(tmp_path / "ds")
    assert trial.meta.shape_sides == 6
    assert trial.meta.offset.x == pytest.approx(0.0025)
    assert trial.meta.offset.y == pytest.approx(-0.001)
    assert trial.meta.offset.angle == pytest.approx(0.0872664626)
    assert trial.meta.labels == {"t1": "move left"}
    assert trial.meta.user == {"operator": "kim"}
    run = cli("convert", path, "-o", tmp_path / "ds2", "--name-pattern", "cyl{shape_sides}")
    assert run.code == 1
    assert "does not match --name-pattern 'cyl{shape_sides}'" in run.err


def test_progress_counts_every_message_and_quiet_silences_the_notes(cli, tmp_path):
    from ftlog.batch.conversion import convert
    from ftlog.core.progress import reporting

    from ..bags import push, write_ros1

    messages, _, _ = push(300, ros1=True)
    bag = write_ros1(tmp_path / "p.bag", messages)
    seen: list[int] = []
    expected: list[int] = []
    with reporting(seen.append, expected.append):
        assert convert([bag], tmp_path / "ds", jobs=1).ok
    assert sum(seen) == len(messages)  # every message of both topics read, reported as it was
    assert sum(expected) == len(messages)  # and the bar's total known from the index before
    loud = cli("convert", bag, "-o", tmp_path / "ds2")
    quiet = cli("convert", bag, "-o", tmp_path / "ds3", "-q")
    assert loud.code == quiet.code == 0
    assert "note:" in loud.err
    assert "note:" not in quiet.err
    assert "ftlog convert ->" in quiet.out
    again = cli("convert", bag, "-o", tmp_path / "ds4")
    assert "note:" in again.err  # -q is not carried to the next run


def test_convert_to_one_rrd_logs_each_trial_in_its_worker(tmp_path, cli):
    """-o X.rrd from several inputs and workers: a recording per trial, every sample, no scratch left."""
    from rerun.chunk import RrdReader

    paper = SAMPLES / "paper"
    inputs = sorted(paper.glob("*.csv"))[:3]
    run = cli("convert", *inputs, "-o", tmp_path / "three.rrd", "-j", "2", "-q")
    assert run.code == 0, run.err
    reader = RrdReader(tmp_path / "three.rrd")
    trials = {t.meta.id: t for t in ftlog.load(paper) if t.meta.id in {p.stem for p in inputs}}
    stores = reader.recordings()
    assert sorted(store.recording_id for store in stores) == sorted(trials)
    for store in stores:
        frame = reader.stream(store=store).collect().reader(index="sample", contents="/ft/force").to_pandas()
        logged = np.stack(frame["/ft/force:Scalars:scalars"].to_numpy())
        trial = trials[store.recording_id]
        assert np.array_equal(logged, trial.wrench[:, :3])  # every sample, as read
    assert not [p for p in tmp_path.iterdir() if p.name != "three.rrd"]  # no scratch, no part file


def test_a_run_that_writes_nothing_never_says_written_to(cli, tmp_path) -> None:
    """'0 trials … written to X' was printed for a folder the run never made."""
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    run = cli("convert", bad, "-o", tmp_path / "ds")
    assert run.code == 1
    assert "written to" not in run.out
    assert "nothing written" in run.out
    assert not (tmp_path / "ds").exists()
