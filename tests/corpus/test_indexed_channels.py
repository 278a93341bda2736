"""Class 13: channels named with a sensor's index or prefix (Fx_1, force_x_0, ft_0.fx, wrench.force.x)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftlog
from ftlog.errors import FtlogError

N = 300
AXES = ("x", "y", "z")


def _values(sensor: int) -> np.ndarray:
    """Six F/T columns, sensor 1 pushing to 30 N, the others to (index) N."""
    peak = 30.0 if sensor == 1 else float(sensor)
    ramp = np.linspace(0.0, peak, N)
    return np.stack([ramp * 0.1, ramp * 0.2, -ramp, ramp * 0.01, ramp * 0.02, ramp * 0.03 + sensor], axis=1)


def _csv(path: Path, names: list[str], sensors: list[int], time: str = "t_sec") -> Path:
    """A logger's table: `time` at 100 Hz, then six columns per sensor named by `names` (a format)."""
    header = [time] + [n.format(i=s) for s in sensors for n in names]
    t = np.arange(N) / 100.0
    block = np.column_stack([t] + [_values(s) for s in sensors])
    lines = [",".join(f"{v:.9g}" for v in row) for row in block]
    path.write_text(",".join(header) + "\n" + "\n".join(lines) + "\n")
    return path


SCHEMES = {
    "Fx_1": ["Fx_{i}", "Fy_{i}", "Fz_{i}", "Mx_{i}", "My_{i}", "Mz_{i}"],
    "Fx1": ["Fx{i}", "Fy{i}", "Fz{i}", "Tx{i}", "Ty{i}", "Tz{i}"],
    "force_x_0": [f"{q}_{a}_{{i}}" for q in ("force", "torque") for a in AXES],
    "ft_0.fx": [f"ft_{{i}}.{q}{a}" for q in ("f", "t") for a in AXES],
    "wrench.force.x": [f"wrench{{i}}.{q}.{a}" for q in ("force", "torque") for a in AXES],
}


@pytest.mark.parametrize("scheme", SCHEMES)
def test_one_indexed_sensor_is_read_exactly(tmp_path: Path, scheme: str) -> None:
    (trial,) = ftlog.load(_csv(tmp_path / "log.csv", SCHEMES[scheme], [1]))
    for k, channel in enumerate(("Fx", "Fy", "Fz", "Mx", "My", "Mz")):
        np.testing.assert_allclose(trial[channel], _values(1)[:, k], rtol=1e-8)
    assert trial.meta.sample_rate == pytest.approx(100.0)
    assert "WARNING" not in " ".join(trial.meta.source.notes)


@pytest.mark.parametrize("scheme", ["Fx_1", "force_x_0", "ft_0.fx"])
def test_several_sensors_take_the_pushing_one_and_say_how_to_choose(tmp_path: Path, scheme: str) -> None:
    path = _csv(tmp_path / "log.csv", SCHEMES[scheme], [2, 1, 3])
    (trial,) = ftlog.load(path)
    np.testing.assert_allclose(trial["Fz"], _values(1)[:, 2], rtol=1e-8)  # the 30 N push
    notes = " ".join(trial.meta.source.notes)
    assert "--group" in notes
    assert "3 F/T groups" in notes
    other = next(n for n in notes.split("'") if n.endswith("3") and n != "3 F/T groups")
    (chosen,) = ftlog.load(path, group=other)  # the name the note gives picks that sensor
    np.testing.assert_allclose(chosen["Mz"], _values(3)[:, 5], rtol=1e-8)


def test_a_group_that_is_not_there_names_the_groups_that_are(tmp_path: Path) -> None:
    path = _csv(tmp_path / "log.csv", SCHEMES["Fx_1"], [1, 2])
    with pytest.raises(FtlogError, match=r"no column group '7'.*'1', '2'"):
        ftlog.load(path, group="7")


def test_joint_angles_and_quaternion_indices_stay_what_they_were(tmp_path: Path) -> None:
    path = tmp_path / "log.csv"
    t = np.arange(N) / 100.0
    rows = (f"{v},1,2,{-v},0.1,0.2,0.3,0.5,0.5,0.5,0.5" for v in t)
    path.write_text("time,Fx,Fy,Fz,Mx,My,Mz,q0,q1,q2,q3\n" + "\n".join(rows) + "\n")
    (trial,) = ftlog.load(path)
    assert "Az" in trial.columns  # q0..q3 still a quaternion, scalar first
