"""Hostile and damaged files: bounded decompression, CRCs checked, indexes cross-checked, paths kept in."""

from __future__ import annotations

import bz2
import struct
import time
from pathlib import Path

import lz4.frame
import numpy as np
import pytest
import zstandard

import ftlog
from ftlog.converters.bags.backends.inflate import inflate
from ftlog.converters.bags.backends.ros1 import record_fields
from ftlog.errors import FormatError

from ..bags import push, ros2_schema, signal, typestore, wrench, write_mcap, write_ros1, write_ros2

BOMB = b"\0" * (64 << 20)


PACK = {"bz2": lambda b: bz2.compress(b, 9), "lz4": lz4.frame.compress,
        "zstd": zstandard.ZstdCompressor().compress}  # fmt: skip


@pytest.mark.parametrize("kind", sorted(PACK))
def test_a_decompression_bomb_stops_at_its_bound(kind: str) -> None:
    data = PACK[kind](BOMB)
    assert len(data) < 300_000  # 64 MiB of zeros
    began = time.perf_counter()
    with pytest.raises(ValueError, match="unpacks to more than"):
        inflate(kind, data, 1 << 20, "the chunk at offset 0")  # it declares 1 MiB
    assert time.perf_counter() - began < 5
    assert inflate(kind, PACK[kind](b"abc" * 100), 300, "x") == b"abc" * 100


def test_a_declared_size_past_the_ratio_bound_is_refused() -> None:
    data = bz2.compress(BOMB, 9)  # a few hundred bytes claiming 1 GiB, as the hostile bag did
    with pytest.raises(ValueError, match="unpacks to more than"):
        inflate("bz2", data, 1 << 30, "the chunk at offset 0")


def _records(data: bytes, pos: int):
    """Yield (position, header fields, data start, data length) of ROS 1 records from `pos`."""
    while pos < len(data):
        (header_len,) = struct.unpack_from("<I", data, pos)
        fields = record_fields(data[pos + 4 : pos + 4 + header_len])
        (data_len,) = struct.unpack_from("<I", data, pos + 4 + header_len)
        yield pos, fields, pos + 8 + header_len, data_len
        pos += 8 + header_len + data_len


def test_a_damaged_chunk_info_loses_nothing_and_says_so(tmp_path: Path) -> None:
    messages, _, values = push(300, ros1=True)
    path = write_ros1(tmp_path / "ft.bag", messages)
    raw = bytearray(path.read_bytes())
    header = next(_records(bytes(raw), 13))
    index_pos = struct.unpack("<Q", header[1]["index_pos"])[0]
    damaged = 0
    for _, fields, start, length in _records(bytes(raw), index_pos):
        if fields.get("op") == b"\x06":  # a chunk info: (conn, count) pairs
            for k in range(0, length, 8):
                conn = struct.unpack_from("<I", raw, start + k)[0]
                if conn == 0:
                    struct.pack_into("<I", raw, start + k, 77)  # the F/T connection is no longer listed
                    damaged += 1
    assert damaged
    path.write_bytes(bytes(raw))
    (trial,) = ftlog.load(path)
    assert np.array_equal(trial.wrench, values)  # every F/T message read, from the chunks' own indexes
    assert any(n.startswith("WARNING: the chunk infos") for n in trial.meta.source.notes)


def test_an_mcap_chunk_that_fails_its_crc_is_damage(tmp_path: Path) -> None:
    store = typestore(ros1=False)
    stamps, values = signal(50)
    kind = "geometry_msgs/msg/WrenchStamped"
    rows = [(int(s), bytes(store.serialize_cdr(wrench(store, int(s), v, ros1=False), kind)))
            for s, v in zip(stamps, values, strict=True)]  # fmt: skip
    path = write_mcap(tmp_path / "ft.mcap", [("/ft", "cdr", kind, "ros2msg", ros2_schema(kind), rows)])
    (clean,) = ftlog.load(path)
    assert np.array_equal(clean.wrench, values)
    raw = bytearray(path.read_bytes())
    at = raw.index(rows[20][1][-8:])  # inside a message's payload, in an uncompressed chunk
    raw[at] ^= 0x40
    path.write_bytes(bytes(raw))
    with pytest.raises(FormatError, match="fails its CRC check"):
        ftlog.load(path)


def test_yaml_aliases_in_metadata_are_refused_quickly(tmp_path: Path) -> None:
    messages, _, _ = push(20, ros1=False)
    bag = write_ros2(tmp_path / "bag", messages)
    laughs = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [{', '.join(['*' + p] * 9)}]\n" for p, c in zip("abcdefgh", "bcdefghi", strict=True)
    )
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information:\n  version: 8\n" + laughs)
    began = time.perf_counter()
    with pytest.raises(FormatError, match="YAML aliases"):
        ftlog.load(bag)
    assert time.perf_counter() - began < 5


def test_metadata_naming_a_file_outside_the_bag_is_refused(tmp_path: Path) -> None:
    messages, _, _ = push(20, ros1=False)
    bag = write_ros2(tmp_path / "bag", messages)
    (db3,) = bag.glob("*.db3")
    outside = tmp_path / "secret.db3"
    db3.rename(outside)
    text = (bag / "metadata.yaml").read_text().replace(db3.name, "../secret.db3")
    (bag / "metadata.yaml").write_text(text)
    with pytest.raises(FormatError, match="outside the bag folder"):
        ftlog.load(bag)
