"""The grid of trials: its points, parallel runs, and resuming an interrupted grid."""

import numpy as np
import pytest
from rerun.chunk import RrdReader

from ftlog.converters import read
from ftlog.sim import Protocol
from ftlog.sim.grid import grid, offsets, run_grid
from ftlog.store.dataset import Dataset


def test_offsets_are_the_papers_grid():
    values = offsets()
    assert len(values) == 11
    assert values[0] == pytest.approx(-0.0075)
    assert values[-1] == pytest.approx(0.0075)
    assert len(grid()) == 5 * 11 * 11
    assert len({p.trial_id for p in grid(angles=(0.0, 0.1))}) == 5 * 121 * 2


def test_grid_runs_in_parallel_and_resumes(tmp_path):
    points = grid(shapes=(4, 6), step=0.003, limit=0.003)  # 2 shapes x 3 x 3
    protocol = Protocol(duration=0.4)
    first = points[:5]
    assert run_grid(first, tmp_path / "ds", protocol=protocol, jobs=2) == (5, 0)
    assert run_grid(points, tmp_path / "ds", protocol=protocol, jobs=2) == (13, 5)
    ds = Dataset(tmp_path / "ds")
    assert len(ds) == 18
    assert sorted(ds.ids()) == sorted(p.trial_id for p in points)
    assert run_grid(points, tmp_path / "ds", protocol=protocol) == (0, 18)


def test_simulate_command(cli, tmp_path):
    run = cli("simulate", "--shape", "6", "--offset", "1.5,-3", "--angle", "5", "--duration", "0.5",
              "--noslip", "3", "-o", tmp_path / "ds", "--to", "rosbag1", "--to", "rrd")  # fmt: skip
    assert run.code == 0, run.err
    assert "1 trials simulated" in run.out
    (trial,) = Dataset(tmp_path / "ds")
    assert trial.meta.id == "sim-n6-x+1.5-y-3.0-a+5-s0"
    assert trial.meta.offset.y == pytest.approx(-0.003)
    (bag,) = read(tmp_path / "ds" / "rosbag1" / "sim-n6-x+1.5-y-3.0-a+5-s0.bag")
    assert np.array_equal(bag.wrench, trial.wrench)
    assert trial.meta.user["scene"]["noslip"] == 3
    rrd = tmp_path / "ds" / "rrd" / "sim-n6-x+1.5-y-3.0-a+5-s0.rrd"
    df = RrdReader(rrd).stream().collect().reader(index="sample", contents="/ft/**").to_pandas()
    forces = np.stack(df["/ft/force:Scalars:scalars"].dropna().to_numpy())
    assert np.array_equal(forces, trial.wrench[:, :3].astype(forces.dtype))
    assert cli("simulate", "--offset", "1.5", "-o", tmp_path / "x").code == 2


def test_simulate_to_an_rrd_writes_one_file_not_a_folder(cli, tmp_path):
    run = cli("simulate", "-o", tmp_path / "one.rrd", "--offset", "3,0", "--duration", "2")
    assert run.code == 0, run.err
    assert (tmp_path / "one.rrd").is_file()
    (recording,) = RrdReader(tmp_path / "one.rrd").recordings()
    assert recording.recording_id == "sim-n4-x+3.0-y+0.0-a+0-s0"
    frame = RrdReader(tmp_path / "one.rrd").stream().collect().reader(index="sample", contents="/ft/**")
    assert len(frame.to_pandas()) == 200  # 2 s at 100 Hz
    assert [p.name for p in tmp_path.iterdir()] == ["one.rrd"]  # its scratch dataset is gone
    refused = cli("simulate", "-o", tmp_path / "two.rrd", "--to", "csv")
    assert refused.code == 2
    assert "makes none" in refused.err


def test_a_grid_of_sessions_seats_the_peg_once_per_shape_and_angle(cli, tmp_path):
    """--sessions: the trials of one shape and angle share the peg's seat; other sessions do not."""
    run = cli("simulate", "--grid", "--shapes", "4", "--angles=-3,3", "--step", "3", "--limit", "3",
              "--duration", "0.3", "--grasp-tilt", "0.05", "--sessions", "-o", tmp_path / "ds")  # fmt: skip
    assert run.code == 0, run.err
    seats: dict[float, set[tuple[float, ...]]] = {}
    for trial in Dataset(tmp_path / "ds"):
        seats.setdefault(round(trial.meta.offset.angle, 4), set()).add(tuple(trial.meta.user["grasp_tilt"]))
    assert len(seats) == 2
    assert all(len(s) == 1 for s in seats.values())  # 9 trials, one seat per session
    (left,), (right,) = seats.values()
    assert left != right
    assert 0 < max(map(abs, left + right)) < np.radians(0.05) * 5
    apart = grid(shapes=(4,), angles=(0.0,), step=0.003, limit=0.003)  # without sessions: a pick per trial
    assert {p.pick for p in apart} == {None}
    run = cli("simulate", "--sessions", "-o", tmp_path / "one")
    assert run.code == 2
    assert "--sessions groups the trials of a --grid" in run.err
