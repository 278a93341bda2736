"""Recordings of 4 M messages convert, every sample checked, under the issues' memory bounds."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_typestore

import ftlog

from ..conftest import ROOT

pytestmark = pytest.mark.slow  # 20 s to write each bag with rosbags, 5 s to convert it

N = 4_000_000
BOUND_MB = 400  # the bound on a conversion's peak memory, whatever one trial's length
MEASURE = (
    "import sys, json; from ftlog.batch.conversion import convert; "
    "r = convert([sys.argv[1]], sys.argv[2], jobs=1, options=json.loads(sys.argv[3]), sink=sys.argv[4]); "
    "assert r.ok, r.failed[0].error; "
    "print([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])"
)


@pytest.fixture(scope="module")
def long_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, np.ndarray]:
    """One trial of 4 M WrenchStamped messages at 100 Hz, no pause: a ROS 1 bag, and its stamps."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_bags import MSGTYPE, ros1_records

    stamps = 1_700_000_000_000_000_000 + np.arange(N, dtype=np.int64) * 10_000_000
    bag = tmp_path_factory.mktemp("long") / "long.bag"
    with Writer(bag) as writer:
        connection = writer.add_connection("/ft", MSGTYPE, typestore=get_typestore(Stores.ROS1_NOETIC))
        for stamp, raw in zip(stamps.tolist(), ros1_records(N), strict=True):
            writer.write(connection, stamp + 500_000, raw)
    return bag, stamps


def peak_mb_of(bag: Path, out: Path, options: str = "{}", sink: str = "parquet") -> float:
    """Convert in a process of its own; return its peak resident memory in MB."""
    command = [sys.executable, "-c", MEASURE, str(bag), str(out), options, sink]
    done = subprocess.run(command, capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr
    return int(done.stdout.split()[-1]) / 1024


def test_four_million_messages_read_whole_under_the_memory_bound(tmp_path: Path, long_bag) -> None:
    """One trial of 4 M samples is written part by part: peak <= 400 MB (it was 900 MB read at once)."""
    bag, stamps = long_bag
    peak_mb = peak_mb_of(bag, tmp_path / "ds")
    assert peak_mb <= BOUND_MB, peak_mb
    (trial,) = ftlog.Dataset(tmp_path / "ds")
    assert len(trial) == N
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert np.array_equal(trial["t"], (stamps - stamps[0]).astype(np.float64) / 1e9)
    assert np.array_equal(trial["cont"], np.arange(N))  # the counter runs on across parts
    assert np.array_equal(trial.wrench, np.random.default_rng(0).normal(0, 10, (N, 6)))  # every sample
    assert trial.meta.counts.balanced()
    assert trial.meta.counts.read == {"/ft": N}


def test_four_million_messages_into_one_rrd_under_the_memory_bound(tmp_path: Path, long_bag) -> None:
    """`-o x.rrd` of the same trial: peak <= 400 MB (1.98 GB before), every sample in the recording."""
    bag, stamps = long_bag
    peak_mb = peak_mb_of(bag, tmp_path / "rd", sink="rrd")
    assert peak_mb <= BOUND_MB, peak_mb
    reader = RrdReader(tmp_path / "rd" / "long.rrd")
    wrench = np.random.default_rng(0).normal(0, 10, (N, 6))
    seen = 0
    for entity, channels in (("/ft/force", slice(0, 3)), ("/ft/torque", slice(3, 6))):
        rows = reader.stream().collect().reader(index="time", contents=entity)
        got, times = [], []
        for found in rows:
            batch = found.to_pyarrow()
            column = batch.column(f"{entity}:Scalars:scalars")
            got.append(column.flatten().to_numpy().reshape(-1, 3))
            times.append(batch.column("time").cast("int64").to_numpy())
        values, at = np.concatenate(got), np.concatenate(times)
        order = np.argsort(at, kind="stable")
        assert np.array_equal(at[order], stamps - stamps[0])
        assert np.array_equal(values[order], wrench[:, channels])
        seen += len(values)
    assert seen == 2 * N


def test_a_split_recording_streams_in_flat_memory(tmp_path: Path) -> None:
    """4 M messages in trials of 500 k (2 s pauses), --split-gap 1: peak <= 300 MB, every sample kept."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_bags import MSGTYPE, ros1_records, stamps_of

    trial = 500_000
    stamps = stamps_of(N, trial)
    bag = tmp_path / "day.bag"
    with Writer(bag) as writer:
        connection = writer.add_connection("/ft", MSGTYPE, typestore=get_typestore(Stores.ROS1_NOETIC))
        for stamp, raw in zip(stamps.tolist(), ros1_records(N, trial), strict=True):
            writer.write(connection, stamp + 500_000, raw)
    peak_mb = peak_mb_of(bag, tmp_path / "ds", '{"split_gap": 1.0}')
    assert peak_mb <= 300, peak_mb
    trials = sorted(ftlog.Dataset(tmp_path / "ds"), key=lambda t: t.meta.id)
    assert [t.meta.id for t in trials] == [f"day-{k:03d}" for k in range(N // trial)]
    wrench = np.random.default_rng(0).normal(0, 10, (N, 6))
    for k, got in enumerate(trials):
        rows = slice(k * trial, (k + 1) * trial)
        assert np.array_equal(got["stamp_ns"], stamps[rows])
        assert np.array_equal(got.wrench, wrench[rows])  # every sample, in its own trial
        assert got.meta.counts.balanced()
        assert got.meta.counts.read == {"/ft": trial}
