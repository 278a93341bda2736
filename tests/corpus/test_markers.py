"""Class 4: splitting by marker topic: each trial's own marker, counts per trial, no pose across a split."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import ftlog

from ..bags import pose, signal, typestore, wrench, write_ros1

PER_TRIAL = 100


def _three_trials(path: Path) -> tuple[Path, np.ndarray]:
    """Three pushes 5 s apart, each preceded by its marker; the pose runs on at 50 Hz through the pauses."""
    store = typestore(ros1=True)
    stamps, values = signal(3 * PER_TRIAL)
    for k in range(3):
        stamps[k * PER_TRIAL :] += 5 * 10**9  # a pause before every trial
    messages = [("/ft", "geometry_msgs/msg/WrenchStamped", s + 500_000, wrench(store, s, v, seq=i))
                for i, (s, v) in enumerate(zip(stamps, values, strict=True))]  # fmt: skip
    string = store.types["std_msgs/msg/String"]
    for k in range(3):
        at = stamps[k * PER_TRIAL] - 10**9  # a second before the trial's first F/T message
        messages.append(("/trial", "std_msgs/msg/String", at, string(data=f"trial {k}")))
    poses = np.arange(stamps[0] - 2 * 10**9, stamps[-1] + 10**9, 20_000_000)
    for j, s in enumerate(poses):
        x = 0.001 * (np.searchsorted(stamps, s) // PER_TRIAL)  # each trial at its own x: 0, 1, 2 mm
        messages.append(
            ("/peg", "geometry_msgs/msg/PoseStamped", int(s), pose(store, int(s), (x, 0.0, 0.01), 0.0, seq=j))
        )
    messages.sort(key=lambda m: m[2])
    return write_ros1(path, messages), poses


def test_each_trial_gets_the_marker_before_it(tmp_path: Path) -> None:
    path, _ = _three_trials(tmp_path / "markers.bag")
    trials = ftlog.load(path, split_topic="/trial")
    assert [len(t) for t in trials] == [PER_TRIAL] * 3
    assert [t.meta.user.get("marker") for t in trials] == ["trial 0", "trial 1", "trial 2"]


def test_counts_per_trial_add_up_to_the_file(tmp_path: Path) -> None:
    path, poses = _three_trials(tmp_path / "markers.bag")
    trials = ftlog.load(path, split_topic="/trial")
    assert all(t.meta.counts.balanced() for t in trials)
    pose_read = [t.meta.counts.read.get("/peg", 0) for t in trials]
    assert sum(pose_read) == len(poses)
    assert all(n > 0 for n in pose_read)  # not all on the first trial
    assert sum(t.meta.counts.read["/ft"] for t in trials) == 3 * PER_TRIAL


def test_no_pose_is_interpolated_across_a_split(tmp_path: Path) -> None:
    path, _ = _three_trials(tmp_path / "markers.bag")
    for k, trial in enumerate(ftlog.load(path, split_topic="/trial")):
        px = trial["Px"][np.isfinite(trial["Px"])]
        assert len(px) > 0.9 * len(trial)
        assert np.allclose(px, 0.001 * k), (k, px.min(), px.max())  # only this trial's own poses


def test_no_pose_is_interpolated_across_a_long_pause_of_the_pose(tmp_path: Path) -> None:
    store = typestore(ros1=True)
    stamps, values = signal(300)
    messages = [("/ft", "geometry_msgs/msg/WrenchStamped", s, wrench(store, s, v, seq=i))
                for i, (s, v) in enumerate(zip(stamps, values, strict=True))]  # fmt: skip
    kept = [s for s in stamps[::2] if not stamps[50] < s < stamps[250]]  # the pose stops for 2 s
    for j, s in enumerate(kept):
        x = 0.0 if s <= stamps[50] else 0.01
        messages.append(
            ("/peg", "geometry_msgs/msg/PoseStamped", int(s), pose(store, int(s), (x, 0, 0), 0.0, seq=j))
        )
    (trial,) = ftlog.load(write_ros1(tmp_path / "pause.bag", sorted(messages, key=lambda m: m[2])))
    px = trial["Px"]
    assert np.isnan(px[60:240]).all()  # unknown while the pose was silent, not a line across the pause
    assert np.isfinite(px[:50]).all()
    assert np.isfinite(px[252:-1]).all()  # the last sample comes after the last pose: never extrapolated
