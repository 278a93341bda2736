"""A long trial read whole in parts (bounded memory) equals the same recording read at once.

The parts are made small here (PART_ROWS = 700 rows, chunks of a few hundred messages), so that
a trial of a few thousand samples crosses many part and chunk boundaries; the large-recording
test checks the memory bound at 4 M messages.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from mcap.writer import Writer as McapWriter
from rerun.chunk import RrdReader

import ftlog
from ftlog.batch.conversion import convert
from ftlog.converters.bags.backends import db3 as db3_files
from ftlog.converters.bags.backends import sqlitepages
from ftlog.converters.bags.split import STALE_PART
from ftlog.core import parts
from ftlog.core.schema import COLUMNS, POSE
from ftlog.inputs.read import read_trials, stream_parts
from ftlog.store.dataset import index_row

from ..bags import pose, ros2_schema, signal, typestore, wrench, write_ros1, write_ros2
from .test_streaming import FT
from .test_streaming import POSE as POSE_TYPE

N = 5000  # F/T samples of the one trial: seven parts of 700


@pytest.fixture(autouse=True)
def small_parts(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(parts, "PART_ROWS", 700)
    monkeypatch.setattr(db3_files, "PAGE", 97)
    monkeypatch.setattr(sqlitepages, "BLOCK_BYTES", 1)  # sqlite3 blocks of a page: they end anywhere


def one_push(*, ros1: bool, late: bool = False, pause: bool = False) -> list[tuple]:
    """F/T at 100 Hz on /ft and pose at 50 Hz on /peg; `late`: one F/T message logged 30 s late."""
    store = typestore(ros1)
    stamps, values = signal(N)
    if pause:
        stamps[N // 2 :] += 4 * 10**9
    messages = []
    for i in range(N):
        s = int(stamps[i])
        log = s + 500_000 + (30 * 10**9 if late and i == 100 else 0)
        messages.append(("/ft", FT, log, wrench(store, s, values[i], seq=i, ros1=ros1)))
        if i % 2 == 0:
            at = s + 2_000_000
            messages.append(
                ("/peg", POSE_TYPE, at, pose(store, at, (0.001 * i, 0.002, 0.01), 0.001 * i, ros1=ros1))
            )
    messages.sort(key=lambda m: m[2])
    return messages


def write(kind: str, folder: Path, messages: list[tuple]) -> Path:
    """Write the messages as a ROS 1 bag, a standalone MCAP or a ROS 2 sqlite3 bag, in small blocks."""
    if kind == "ros1":
        return write_ros1(folder / "long.bag", messages, chunk_bytes=8192)
    if kind == "mcap":  # interleaved in log time, as a recorder writes them
        store = typestore(ros1=False)
        path = folder / "long.mcap"
        with path.open("wb") as stream:
            writer = McapWriter(stream, chunk_size=8192)
            writer.start()
            ids = {}
            for topic, msgtype in (("/ft", FT), ("/peg", POSE_TYPE)):
                schema = writer.register_schema(name=msgtype, encoding="ros2msg", data=ros2_schema(msgtype))
                ids[topic] = writer.register_channel(topic=topic, message_encoding="cdr", schema_id=schema)
            for topic, msgtype, log, message in messages:
                raw = bytes(store.serialize_cdr(message, msgtype))
                writer.add_message(channel_id=ids[topic], log_time=log, data=raw, publish_time=log)
            writer.finish()
        return path
    return write_ros2(folder / "long", messages, storage=kind)


def at_once(path: Path) -> ftlog.Trial:
    """The trial as the readers of every other command make it: the whole recording at once."""
    (trial,) = read_trials(path)
    return trial


def same(got: ftlog.Trial, whole: ftlog.Trial) -> None:
    for column in COLUMNS:
        assert (column in got) == (column in whole), column
        if column in POSE:  # interpolated from offsets to each part's start: equal to 1e-12
            np.testing.assert_allclose(got[column], whole[column], rtol=0, atol=1e-12, err_msg=column)
        elif column in whole:
            np.testing.assert_array_equal(got[column], whole[column], err_msg=column)
    assert got.meta.counts == whole.meta.counts
    assert got.meta.counts.balanced()
    assert got.meta.source.notes == whole.meta.source.notes
    assert got.meta.id == whole.meta.id


@pytest.mark.parametrize("kind", ["ros1", "mcap", "sqlite3"])
def test_a_long_trial_written_in_parts_equals_the_whole_read(tmp_path: Path, kind: str) -> None:
    path = write(kind, tmp_path, one_push(ros1=kind == "ros1"))
    report = convert([path], tmp_path / "ds", jobs=1)
    assert report.ok, report.failed
    dataset = ftlog.Dataset(tmp_path / "ds")
    (got,) = dataset
    whole = at_once(path)
    assert len(got) == N
    assert np.isfinite(got["Px"][1:-1]).all()  # every row between two pose samples, at part boundaries too
    same(got, whole)
    file = tmp_path / "ds" / "long.parquet"
    assert pq.ParquetFile(file).metadata.num_row_groups >= 6  # written part by part
    (row,) = dataset.index().to_pylist()
    expected = index_row(whole, "long.parquet")
    assert {k: v for k, v in row.items() if k != "meta"} == {k: v for k, v in expected.items() if k != "meta"}
    assert json.loads(row["meta"]) == whole.meta.to_dict()


def test_a_long_trial_goes_into_rerun_part_by_part(tmp_path: Path) -> None:
    path = write("ros1", tmp_path, one_push(ros1=True))
    report = convert([path], tmp_path / "rd", jobs=1, sink="rrd")
    assert report.ok, report.failed
    assert report.rows()[0]["samples"] == N
    reader = RrdReader(tmp_path / "rd" / "long.rrd")
    assert [r.recording_id for r in reader.recordings()] == ["long"]
    assert len(reader.blueprints()) == 1  # the layout, sent after the last part
    whole = at_once(path)
    frame = reader.stream().collect().reader(index="time", contents="/ft/force").to_pandas()
    scalars = np.stack(frame["/ft/force:Scalars:scalars"].to_numpy())
    np.testing.assert_array_equal(scalars, whole.wrench[:, :3])  # every sample, once
    assert np.array_equal(
        frame["time"].astype("int64").to_numpy(), np.round(whole["t"] * 1e9).astype(np.int64)
    )
    peg = reader.stream().collect().reader(index="time", contents="/world/peg").to_pandas()
    assert len(peg) == int(np.isfinite(whole["Px"]).sum())  # every row with a pose
    text = reader.stream().collect().reader(index=None, contents="/meta").to_pandas()
    said = str(text.iloc[0].to_dict())
    assert f"**samples**: {N}" in said  # the whole trial's count, not its summary's


def test_a_message_stamped_in_a_part_already_written_is_counted(tmp_path: Path) -> None:
    """Read at once it is put back in order; in parts its part is written: it is counted, never lost."""
    path = write("ros1", tmp_path, one_push(ros1=True, late=True))
    whole = at_once(path)
    assert len(whole) == N
    report = convert([path], tmp_path / "ds", jobs=1)
    assert report.ok, report.failed
    (got,) = ftlog.Dataset(tmp_path / "ds")
    assert len(got) == N - 1
    assert got.meta.counts.dropped == {STALE_PART: 1}
    assert got.meta.counts.balanced()
    assert sum(got.meta.counts.read.values()) == sum(whole.meta.counts.read.values())


def test_a_pause_is_said_of_a_trial_in_parts_as_of_a_whole_one(tmp_path: Path) -> None:
    path = write("ros1", tmp_path, one_push(ros1=True, pause=True))
    convert([path], tmp_path / "ds", jobs=1)
    (got,) = ftlog.Dataset(tmp_path / "ds")
    pauses = [n for n in got.meta.source.notes if "pauses" in n]
    assert pauses == [n for n in at_once(path).meta.source.notes if "pauses" in n]
    assert len(pauses) == 1
    assert "pauses 1 times" in pauses[0]


def test_a_damaged_long_recording_fails_in_one_line_and_leaves_nothing(tmp_path: Path) -> None:
    path = write("ros1", tmp_path, one_push(ros1=True))
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 4000] = b"\xff" * 4000  # a chunk of the middle part overwritten
    path.write_bytes(bytes(data))
    report = convert([path], tmp_path / "ds", jobs=1)
    assert not report.ok
    (failed,) = report.failed
    assert "\n" not in failed.error
    assert "long.bag" in failed.error
    assert "internal error" not in failed.error, failed.error
    assert not list(tmp_path.rglob("*.parquet"))  # no trial, no index: nothing half-written
    assert not list(tmp_path.rglob("*.tmp"))


def test_a_trial_not_longer_than_a_part_is_read_at_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """N samples with parts of N are one trial read at once; with parts of N - 1, a trial in parts."""
    path = write("ros1", tmp_path, one_push(ros1=True))
    monkeypatch.setattr(parts, "PART_ROWS", N)
    (whole,) = stream_parts(path)
    assert isinstance(whole, ftlog.Trial)
    monkeypatch.setattr(parts, "PART_ROWS", N - 1)
    (long,) = stream_parts(path)
    assert isinstance(long, parts.Parts)
    sizes = [len(p) for p in long]
    assert sizes[0] >= N - 1  # a part ends at a chunk's start once it holds enough rows
    assert sum(sizes) == long.samples == N
