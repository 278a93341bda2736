"""Recordings of 4 M messages convert, every sample checked, under the issue's memory bounds."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_typestore

import ftlog

from ..conftest import ROOT

pytestmark = pytest.mark.slow  # 20 s to write the bag with rosbags, 5 s to convert it

N = 4_000_000
MEASURE = (
    "import sys, json; from ftlog.batch.conversion import convert; "
    "r = convert([sys.argv[1]], sys.argv[2], jobs=1, options=json.loads(sys.argv[3])); "
    "assert r.ok, r.failed[0].error; "
    "print([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])"
)


def test_four_million_messages_under_the_memory_bound(tmp_path: Path) -> None:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_bags import MSGTYPE, ros1_records

    stamps = 1_700_000_000_000_000_000 + np.arange(N, dtype=np.int64) * 10_000_000
    bag = tmp_path / "long.bag"
    with Writer(bag) as writer:
        connection = writer.add_connection("/ft", MSGTYPE, typestore=get_typestore(Stores.ROS1_NOETIC))
        for stamp, raw in zip(stamps.tolist(), ros1_records(N), strict=True):
            writer.write(connection, stamp + 500_000, raw)
    done = subprocess.run([sys.executable, "-c", MEASURE, str(bag), str(tmp_path / "ds"), "{}"],
                          capture_output=True, text=True, check=False, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr
    peak_mb = int(done.stdout.split()[-1]) / 1024
    trial_mb = N * 13 * 8 / 2**20  # the trial's columns: t, cont, stamp, six F/T, four pose
    assert peak_mb <= 300 + 1.5 * trial_mb, (peak_mb, 300 + 1.5 * trial_mb)
    (trial,) = ftlog.Dataset(tmp_path / "ds")
    assert len(trial) == N
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert np.array_equal(trial.wrench, np.random.default_rng(0).normal(0, 10, (N, 6)))  # every sample
    assert trial.meta.counts.balanced()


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
    command = [sys.executable, "-c", MEASURE, str(bag), str(tmp_path / "ds"), '{"split_gap": 1.0}']
    done = subprocess.run(command, capture_output=True, text=True, check=False, timeout=600)
    assert done.returncode == 0, done.stderr
    peak_mb = int(done.stdout.split()[-1]) / 1024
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
