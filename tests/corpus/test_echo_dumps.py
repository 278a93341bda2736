"""Class 10: text dumps of `rostopic echo` and `ros2 topic echo`; an empty file is said to be empty."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

import ftlog
from ftlog.errors import FormatError

from ..bags import signal


def _dump(path: Path, n: int, *, ros2: bool = False) -> tuple[Path, np.ndarray, np.ndarray]:
    stamps, values = signal(n)
    sec, nsec = ("sec", "nanosec") if ros2 else ("secs", "nsecs")
    blocks = []
    for k, (s, v) in enumerate(zip(stamps, values, strict=True)):
        seq = "" if ros2 else f"  seq: {k}\n"
        blocks.append(
            f"header:\n{seq}  stamp:\n    {sec}: {s // 10**9}\n    {nsec}: {s % 10**9}\n"
            '  frame_id: "ft_link"\n'
            f"wrench:\n  force:\n    x: {float(v[0])!r}\n    y: {float(v[1])!r}\n    z: {float(v[2])!r}\n"
            f"  torque:\n    x: {float(v[3])!r}\n    y: {float(v[4])!r}\n    z: {float(v[5])!r}\n---\n"
        )
    path.write_text("".join(blocks))
    return path, stamps, values


@pytest.mark.parametrize("ros2", [False, True])
def test_an_echo_dump_is_read_with_its_stamps(tmp_path: Path, ros2: bool) -> None:
    path, stamps, values = _dump(tmp_path / "wrench.txt", 300, ros2=ros2)
    (trial,) = ftlog.load(path)
    assert trial.meta.source.format == "rostopic-echo"
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert np.array_equal(trial.wrench, values)
    assert trial.meta.sensor_frame == "ft_link"
    assert trial.meta.counts.balanced()


def test_tens_of_megabytes_in_seconds(tmp_path: Path) -> None:
    path, _, values = _dump(tmp_path / "big.txt", 60_000)
    assert path.stat().st_size > 10e6
    began = time.perf_counter()
    (trial,) = ftlog.load(path)
    assert time.perf_counter() - began < 30  # a bound that only a hang breaks; speed is benchmarked
    assert len(trial) == len(values)


def test_an_empty_file_is_said_to_be_empty(tmp_path: Path) -> None:
    (tmp_path / "empty.txt").write_bytes(b"")
    with pytest.raises(FormatError, match=r"the file is empty \(0 bytes\)"):
        ftlog.load(tmp_path / "empty.txt")
