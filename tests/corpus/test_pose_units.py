"""Class 1: a custom pose message in mm with a w-first quaternion, and plausibility on every channel."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer
from rosbags.typesys import get_types_from_msg

import ftlog
from ftlog.core.plausible import warnings_of
from ftlog.sim.synthetic import make_trial

from ..bags import push, typestore

ROBOT_POSE = "float64 x\nfloat64 y\nfloat64 z\nfloat64 q0\nfloat64 qx\nfloat64 qy\nfloat64 qz\n"
ROBOT_TYPE = "robot_comm/msg/robot_CartesianLog"


def _write(path: Path, *, standard_pose: bool = False) -> Path:
    messages, _, _ = push(200, ros1=True)
    store = typestore(ros1=True)
    store.register(get_types_from_msg(ROBOT_POSE, ROBOT_TYPE))
    yaw = np.linspace(-0.5, 0.5, 100)
    xyz_mm = np.column_stack([302.0 + np.arange(100), np.full(100, -12.5), np.full(100, 558.0)])
    with Writer(path) as writer:
        ft = writer.add_connection("/ft", "geometry_msgs/msg/WrenchStamped", typestore=store)
        robot = writer.add_connection("/robot_CartesianLog", ROBOT_TYPE, typestore=store)
        peg = (
            writer.add_connection("/peg", "geometry_msgs/msg/PoseStamped", typestore=store)
            if standard_pose
            else None
        )
        logs = [m[2] for m in messages if m[0] == "/ft"]
        for topic, msgtype, log, message in messages:
            if topic == "/ft":
                writer.write(ft, int(log), store.serialize_ros1(message, msgtype))
            elif peg is not None:
                writer.write(peg, int(log), store.serialize_ros1(message, msgtype))
        for k in range(100):
            half = yaw[k] / 2
            x, y, z = xyz_mm[k]
            message = store.types[ROBOT_TYPE](
                x=x, y=y, z=z, q0=math.cos(half), qx=0.0, qy=0.0, qz=math.sin(half)
            )
            writer.write(robot, int(logs[2 * k]), store.serialize_ros1(message, ROBOT_TYPE))
    return path


def test_a_custom_pose_in_mm_is_read_with_its_quaternion_and_warned_about(tmp_path: Path) -> None:
    path = _write(tmp_path / "robot.bag")
    (trial,) = ftlog.load(path)
    assert trial.meta.user["pose_topic"] == "/robot_CartesianLog"
    notes = trial.meta.source.notes
    assert any("custom message type" in n and "assumed SI" in n for n in notes)
    warning = next(n for n in notes if n.startswith("WARNING") and "--units length=mm" in n)
    assert "Pz" in warning or "Px" in warning
    az = trial["Az"][np.isfinite(trial["Az"])]
    assert len(az) > 150  # q0 is read as w: the yaw is there
    assert az.min() == pytest.approx(-0.5, abs=0.02)
    assert az.max() == pytest.approx(0.5, abs=0.02)
    (fixed,) = ftlog.load(path, units={"length": "mm"})
    assert np.nanmax(fixed["Pz"]) == pytest.approx(0.558)
    assert not [n for n in fixed.meta.source.notes if n.startswith("WARNING")]


def test_a_standard_pose_is_preferred_to_a_custom_one(tmp_path: Path) -> None:
    path = _write(tmp_path / "both.bag", standard_pose=True)
    (trial,) = ftlog.load(path)
    assert trial.meta.user["pose_topic"] == "/peg"
    assert not [n for n in trial.meta.source.notes if n.startswith("WARNING")]


def test_the_command_line_prints_the_warning_and_the_assumption(tmp_path: Path, cli) -> None:
    path = _write(tmp_path / "robot.bag")
    run = cli("convert", path, "-o", tmp_path / "ds")
    assert run.code == 0, run.err
    assert "WARNING: the pose reaches" in run.err
    assert "assumed SI" in run.err


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"Fz": 1e5}, "past any F/T sensor"),
        ({"Mx": 2e3}, "--units torque"),
        ({"t": 0.0}, "does not advance"),
        ({"t": 1e8}, "days"),
        ({"t": 10.0}, "samples a second"),  # ms read as s: 0.1 Hz
        ({"t": 1e-7}, "samples a second"),  # ns read as us: 10 MHz
    ],
)
def test_implausible_channels_are_warned(change, words) -> None:
    trial = make_trial(seed=1, duration=1.0)
    columns = trial.to_dict()
    for name, value in change.items():
        if name == "t":
            columns["t"] = np.zeros(len(trial)) if value == 0 else np.arange(len(trial)) * value
        else:
            columns[name] = np.full(len(trial), value)
    odd = type(trial)(columns, trial.meta)
    assert any(words in w for w in warnings_of(odd)), warnings_of(odd)
    assert not warnings_of(trial)


def test_constant_channels_are_warned() -> None:
    trial = make_trial(seed=1, duration=1.0)
    columns = {
        **trial.to_dict(),
        **{c: np.full(len(trial), 1.0) for c in ("Fx", "Fy", "Fz", "Mx", "My", "Mz")},
    }
    assert any("constant" in w for w in warnings_of(type(trial)(columns, trial.meta)))
