"""Class 14: recordings cut off by a crash: an MCAP without summary or footer, a bag without its index."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

import ftlog
from ftlog.errors import FormatError

from ..bags import push, ros2_schema, signal, typestore, wrench, write_mcap, write_ros1, write_ros2

WRENCH = "geometry_msgs/msg/WrenchStamped"


def _mcap(path: Path, n: int = 2000, *, chunk_size: int = 4096) -> tuple[Path, np.ndarray, np.ndarray]:
    """F/T at 100 Hz in an MCAP written by mcap's own writer, in small chunks (log time = stamp)."""
    store = typestore(ros1=False)
    stamps, values = signal(n)
    raw = [(int(s), bytes(store.serialize_cdr(wrench(store, int(s), v, ros1=False), WRENCH)))
           for s, v in zip(stamps, values, strict=True)]  # fmt: skip
    channels = [("/ft", "cdr", WRENCH, "ros2msg", ros2_schema(WRENCH), raw)]
    return write_mcap(path, channels, chunk_size=chunk_size), stamps, values


def _cut(path: Path, share: float) -> tuple[Path, int]:
    """Cut an MCAP off at `share` of its bytes, as a crash would; return it and the last log time whole."""
    data = path.read_bytes()
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    cut = int(len(data) * share)
    whole = [c for c in summary.chunk_indexes if c.chunk_start_offset + c.chunk_length <= cut]
    assert whole
    assert len(whole) < len(summary.chunk_indexes)  # a chunk is cut through, or lost after the cut
    cut_off = path.with_name("cut-" + path.name)
    cut_off.write_bytes(data[:cut])
    return cut_off, max(c.message_end_time for c in whole)


def test_a_truncated_mcap_gives_every_message_of_its_whole_chunks_with_a_warning(tmp_path: Path) -> None:
    path, stamps, values = _mcap(tmp_path / "crash.mcap")
    cut, last = _cut(path, 0.6)
    with pytest.warns(ftlog.TrialWarning, match="truncated"):
        (trial,) = ftlog.load(cut)
    n = int(np.sum(stamps <= last))
    assert 0 < n < len(stamps)
    assert len(trial) == n
    assert np.array_equal(trial["stamp_ns"], stamps[:n])
    assert np.array_equal(trial.wrench, values[:n].astype(np.float64))
    notes = " ".join(trial.meta.source.notes)
    assert f"{n} messages in" in notes
    assert "could not be" in notes  # what was lost is said too
    assert trial.meta.counts.balanced()


def test_a_truncated_mcap_converts_with_exit_0_and_the_warning(tmp_path: Path, cli) -> None:
    path, _, _ = _mcap(tmp_path / "crash.mcap")
    cut, _ = _cut(path, 0.5)
    run = cli("convert", cut, "-o", tmp_path / "ds", "-q")
    assert run.code == 0, run.err
    assert "WARNING: the MCAP file is truncated" in run.err


def test_an_mcap_cut_inside_its_first_chunk_says_nothing_could_be_read(tmp_path: Path) -> None:
    path, _, _ = _mcap(tmp_path / "crash.mcap", chunk_size=1 << 20)  # one chunk for everything
    data = path.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match=r"truncated .* no whole chunk"):
        ftlog.load(tmp_path / "cut.mcap")


def test_an_mcap_closed_without_a_summary_is_read_whole_without_a_warning(tmp_path: Path) -> None:
    store = typestore(ros1=False)
    stamps, values = signal(500)
    from mcap.writer import IndexType, Writer

    path = tmp_path / "nosummary.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream, chunk_size=4096, use_summary_offsets=False, use_statistics=False,
                        repeat_channels=False, repeat_schemas=False, index_types=IndexType.NONE)  # fmt: skip
        writer.start()
        schema = writer.register_schema(name=WRENCH, encoding="ros2msg", data=ros2_schema(WRENCH))
        channel = writer.register_channel(topic="/ft", message_encoding="cdr", schema_id=schema)
        for s, v in zip(stamps, values, strict=True):
            raw = bytes(store.serialize_cdr(wrench(store, int(s), v, ros1=False), WRENCH))
            writer.add_message(channel_id=channel, log_time=int(s), data=raw, publish_time=int(s))
        writer.finish()
    (trial,) = ftlog.load(path)
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert np.array_equal(trial.wrench, values)
    assert "WARNING" not in " ".join(trial.meta.source.notes)
    assert any("no chunk index" in n and "500 messages" in n for n in trial.meta.source.notes)


def _unindexed(bag: Path) -> Path:
    """Cut a ROS 1 bag back to what a recorder that crashed leaves: its chunks, no index after them."""
    data = bytearray(bag.read_bytes())
    head = data[:4096]
    at = head.index(b"index_pos=") + len(b"index_pos=")
    index_pos = int.from_bytes(head[at : at + 8], "little")
    data[at : at + 8] = bytes(8)  # index_pos 0: never closed
    for name in (b"conn_count=", b"chunk_count="):
        k = head.index(name) + len(name)
        data[k : k + 4] = bytes(4)
    out = bag.with_name("unindexed.bag")
    out.write_bytes(bytes(data[:index_pos]))
    return out


def test_a_ros1_bag_without_its_index_is_read_with_a_warning(tmp_path: Path) -> None:
    messages, stamps, values = push(600, ros1=True)
    bag = _unindexed(write_ros1(tmp_path / "push.bag", messages, chunk_bytes=8192))
    with pytest.warns(ftlog.TrialWarning, match="index"):
        (trial,) = ftlog.load(bag)
    assert np.array_equal(trial["stamp_ns"], stamps)
    assert np.array_equal(trial.wrench, values)
    assert trial.meta.has_pose if hasattr(trial.meta, "has_pose") else np.isfinite(trial["Px"]).any()


def test_a_ros2_bag_folder_without_metadata_is_read_from_its_storage(tmp_path: Path) -> None:
    for storage in ("sqlite3", "mcap"):
        messages, stamps, values = push(300, ros1=False)
        bag = write_ros2(tmp_path / storage, messages, storage=storage)
        (bag / "metadata.yaml").unlink()  # the recorder writes it when it closes the bag
        (trial,) = ftlog.load(bag)
        assert np.array_equal(trial["stamp_ns"], stamps), storage
        assert np.array_equal(trial.wrench, values), storage


def test_a_ros1_bag_cut_inside_a_chunk_keeps_the_whole_chunks_before(tmp_path: Path) -> None:
    messages, stamps, values = push(600, ros1=True)
    bag = _unindexed(write_ros1(tmp_path / "push.bag", messages, chunk_bytes=8192))
    data = bag.read_bytes()
    bag.write_bytes(data[: int(len(data) * 0.7)])
    with pytest.warns(ftlog.TrialWarning, match="could not be"):
        (trial,) = ftlog.load(bag)
    n = len(trial)
    assert 0 < n < len(stamps)
    assert np.array_equal(trial["stamp_ns"], stamps[:n])
    assert np.array_equal(trial.wrench, values[:n])


def test_a_scan_inflates_only_the_chunks_whose_channels_it_does_not_know(tmp_path: Path, monkeypatch) -> None:
    """Each whole chunk is inflated once, by the reader: the scan counts from the message indexes."""
    from ftlog.converters.bags.backends.mcapfile import McapFile

    path, stamps, _ = _mcap(tmp_path / "crash.mcap")
    cut, last = _cut(path, 0.6)
    inflated: list[int] = []
    chunk = McapFile.chunk

    def counted(self, index):
        inflated.append(int(index.chunk_start_offset))
        return chunk(self, index)

    monkeypatch.setattr(McapFile, "chunk", counted)
    with pytest.warns(ftlog.TrialWarning, match="truncated"):
        (trial,) = ftlog.load(cut)
    assert len(trial) == int(np.sum(stamps <= last))
    whole = len(set(inflated))
    assert whole > 3
    assert len(inflated) == whole + 1  # the reader's once each, and the scan's of the first (its channel)
    assert trial.meta.counts.read == {"/ft": len(trial)}  # counted from the message indexes
