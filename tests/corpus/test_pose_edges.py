"""The pose at a trial's first and last rows: interpolated from the pose samples that bracket them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import ftlog

from ..bags import START, pose, signal, typestore, wrench, write_ros1


def _bag(path: Path, *, lead_ns: int, pause_at: int | None = None) -> Path:
    """F/T at 100 Hz; pose at 50 Hz starting `lead_ns` before the first F/T message, x = t / 10 (m)."""
    store = typestore(ros1=True)
    stamps, values = signal(400)
    if pause_at is not None:  # a pause of 3 s in the recording: two trials with --split-gap
        stamps = np.where(np.arange(400) >= pause_at, stamps + 3_000_000_000, stamps)
    messages = [("/ft", "geometry_msgs/msg/WrenchStamped", int(s), wrench(store, int(s), v, seq=i))
                for i, (s, v) in enumerate(zip(stamps, values, strict=True))]  # fmt: skip
    first, last = int(stamps[0]) - lead_ns, int(stamps[-1]) + 20_000_000
    for k, at in enumerate(range(first, last, 20_000_000)):
        here = pose(store, at, ((at - START) / 1e10, 0.0, 0.01), 0.0, seq=k)
        messages.append(("/peg", "geometry_msgs/msg/PoseStamped", at, here))
    messages.sort(key=lambda m: m[2])
    return write_ros1(path, messages)


def test_the_first_row_takes_the_pose_the_samples_around_it_give(tmp_path: Path) -> None:
    (trial,) = ftlog.load(_bag(tmp_path / "lead.bag", lead_ns=5_000_000))
    assert np.isfinite(trial["Px"][0])  # pose samples at -5 ms and +15 ms bracket it
    assert trial["Px"][0] == pytest.approx(0.0, abs=1e-9)
    assert np.isfinite(trial["Px"][:-2]).all()  # (the last rows: no pose sample after them)


def test_each_split_trial_starts_with_its_pose(tmp_path: Path) -> None:
    bag = _bag(tmp_path / "split.bag", lead_ns=5_000_000, pause_at=200)
    first, second = ftlog.load(bag, split_gap=1.0)
    for trial in (first, second):
        assert np.isfinite(trial["Px"][0]), trial.meta.id
        t0 = (int(trial["stamp_ns"][0]) - START) / 1e10
        assert trial["Px"][0] == pytest.approx(t0, abs=1e-7)  # x = t / 10 along the whole recording
    poses = len(range(START - 5_000_000, int(second["stamp_ns"][-1]) + 20_000_000, 20_000_000))
    assert first.meta.counts.read["/peg"] + second.meta.counts.read["/peg"] == poses  # each counted once


def test_no_pose_is_made_up_before_the_first_pose_sample(tmp_path: Path) -> None:
    (trial,) = ftlog.load(_bag(tmp_path / "late.bag", lead_ns=-15_000_000))  # pose starts 15 ms late
    assert np.isnan(trial["Px"][:2]).all()
    assert np.isfinite(trial["Px"][2])
