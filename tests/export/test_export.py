"""Trials exported to CSV, ROS 1, ROS 2 and MCAP, and read back by ftlog's own converters."""

import numpy as np
import pytest

import ftlog
from ftlog.converters import detect
from ftlog.errors import OptionsError
from ftlog.export.writers import FORMATS, export
from ftlog.sim.synthetic import make_trial


@pytest.mark.parametrize("fmt", [f for f in FORMATS if f != "rrd"])  # .rrd: read back in test_recording
def test_round_trip_through_every_format(tmp_path, fmt):
    trial = make_trial(shape_sides=5, offset=(0.003, -0.0015, 0.2), seed=4, duration=2.0)
    (path,) = export([trial], tmp_path / "out", fmt)
    expected = {
        "csv": "csv",
        "rosbag1": "rosbag1",
        "rosbag2": "rosbag2",
        "rosbag2-sqlite3": "rosbag2",
        "mcap": "mcap",
    }
    assert detect(path).name == expected[fmt]
    (back,) = ftlog.load(path)
    assert len(back) == len(trial)
    assert np.array_equal(back.wrench, trial.wrench)
    assert np.allclose(back["t"], trial["t"], atol=1e-9)
    for name in ("Px", "Py", "Pz", "Az"):
        assert np.allclose(back[name], trial[name], atol=1e-12), name
    assert back.meta.counts.balanced()
    if fmt != "csv":
        assert np.array_equal(back["stamp_ns"], trial["stamp_ns"])
        assert back.meta.sensor_frame == "ft150"
        assert back.meta.user["wrench_topic"] == "/ft_sensor/wrench"
        assert back.meta.user["pose_topic"] == "/peg_pose"


def test_export_command(cli, tmp_path):
    ftlog.save([make_trial(seed=s, duration=1.0) for s in range(2)], tmp_path / "ds")
    run = cli("export", tmp_path / "ds", "-o", tmp_path / "bags", "--to", "rosbag1")
    assert run.code == 0, run.err
    assert sorted(p.name for p in (tmp_path / "bags").iterdir()) == [
        "synthetic-n4-s0.bag",
        "synthetic-n4-s1.bag",
    ]
    (back,) = ftlog.load(tmp_path / "bags" / "synthetic-n4-s1.bag")
    assert np.array_equal(back.wrench, make_trial(seed=1, duration=1.0).wrench)
    assert "2 trials written as rosbag1" in run.out
    run = cli("export", tmp_path / "ds", "-o", tmp_path / "x", "--to", "xls")
    assert run.code == 2
    with pytest.raises(OptionsError, match="unknown export format 'xls'"):
        export([], tmp_path / "y", "xls")


def test_every_format_asked_for_is_written(cli, tmp_path):
    """`--to csv --to mcap` wrote only the MCAP: click kept the last --to."""
    ftlog.save([make_trial(seed=1, duration=1.0)], tmp_path / "ds")
    run = cli("export", tmp_path / "ds", "-o", tmp_path / "out", "--to", "csv", "--to", "mcap")
    assert run.code == 0, run.err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "synthetic-n4-s1.csv",
        "synthetic-n4-s1.mcap",
    ]
    for path in (tmp_path / "out").iterdir():
        (back,) = ftlog.load(path)
        assert np.array_equal(back.wrench, make_trial(seed=1, duration=1.0).wrench)
    assert "1 trial written as csv" in run.out
    assert "1 trial written as mcap" in run.out


def test_two_formats_that_write_the_same_bag_folder_are_refused_before_any_is_written(cli, tmp_path):
    """`--to rosbag2 --to rosbag2-sqlite3` in one -o: the second bag folder replaced the first."""
    ftlog.save([make_trial(seed=1, duration=1.0)], tmp_path / "ds")
    run = cli("export", tmp_path / "ds", "-o", tmp_path / "out", "--to", "rosbag2", "--to", "rosbag2-sqlite3")
    assert run.code == 2
    (line,) = [line for line in run.err.splitlines() if line.strip()]
    assert "--to rosbag2 and --to rosbag2-sqlite3 both write a bag folder per trial" in line
    assert not (tmp_path / "out").exists()
