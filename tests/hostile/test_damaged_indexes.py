"""Indexes that lie: trust the records the CRC covers; memory stays bounded whatever a chunk declares."""

from __future__ import annotations

import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

import ftlog

from ..bags import push, ros2_schema, signal, typestore, wrench, write_mcap, write_ros1

OP_CHUNK_INDEX = 0x08
WRENCH = "geometry_msgs/msg/WrenchStamped"


def _two_topic_mcap(path: Path, n: int = 300) -> tuple[Path, np.ndarray]:
    """An MCAP of /ft (WrenchStamped) and /other (the same type) in small chunks that hold both."""
    store = typestore(ros1=False)
    stamps, values = signal(n)
    ft = [(int(s), store.serialize_cdr(wrench(store, int(s), v, seq=i, ros1=False), WRENCH))
          for i, (s, v) in enumerate(zip(stamps, values, strict=True))]  # fmt: skip
    other = [(int(s) + 1, store.serialize_cdr(wrench(store, int(s), v * 0, seq=i, ros1=False), WRENCH))
             for i, (s, v) in enumerate(zip(stamps, values, strict=True))]  # fmt: skip
    schema = ros2_schema(WRENCH)
    write_mcap(path, [("/ft", "cdr", WRENCH, "ros2msg", schema, ft),
                      ("/other", "cdr", WRENCH, "ros2msg", schema, other)], chunk_size=4096)  # fmt: skip
    return path, values


def _misname_chunk_indexes(path: Path, every: int = 4) -> int:
    """Rename channel ids in the summary's chunk indexes (every `every`-th chunk): /ft's id becomes 99.

    The chunk indexes lie outside every CRC; the footer's summary CRC is zeroed (none).
    """
    data = bytearray(path.read_bytes())
    with path.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        ft = next(c.id for c in summary.channels.values() if c.topic == "/ft")
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 8 - 8 - 4)
    at, seen, changed = summary_start, 0, 0
    while at < len(data) - 8 and data[at] != 0x02:  # up to the footer record
        opcode = data[at]
        (length,) = struct.unpack_from("<Q", data, at + 1)
        if opcode == OP_CHUNK_INDEX:
            seen += 1
            body = at + 9 + 32
            (size,) = struct.unpack_from("<I", data, body)
            if seen % every == 0:
                for entry in range(body + 4, body + 4 + size, 10):
                    if struct.unpack_from("<H", data, entry)[0] == ft:
                        struct.pack_into("<H", data, entry, 99)
                        changed += 1
        at += 9 + length
    struct.pack_into("<I", data, len(data) - 8 - 4, 0)  # the footer's summary CRC: none
    path.write_bytes(bytes(data))
    return changed


def test_an_mcap_chunk_index_that_misnames_a_chunks_channels_loses_no_sample(tmp_path: Path) -> None:
    """230 of 300 samples came out with exit 0: the chunks the index did not list for /ft were skipped."""
    path, values = _two_topic_mcap(tmp_path / "lab.mcap")
    assert _misname_chunk_indexes(path) > 0
    (trial,) = ftlog.load(path, wrench_topic="/ft")
    assert len(trial) == 300
    assert np.allclose(trial.wrench, values)
    notes = " ".join(trial.meta.source.notes)
    assert "chunk index" in notes  # said, not silently mended


def _records(data: bytes, at: int) -> list[tuple[int, dict[str, bytes], int, int]]:
    """Return (offset, header fields, data offset, data length) of each ROS 1 bag record from `at`."""
    out = []
    while at + 4 <= len(data):
        (size,) = struct.unpack_from("<I", data, at)
        fields, pos = {}, at + 4
        while pos < at + 4 + size:
            (length,) = struct.unpack_from("<I", data, pos)
            name, _, value = data[pos + 4 : pos + 4 + length].partition(b"=")
            fields[name.decode()] = value
            pos += 4 + length
        (length,) = struct.unpack_from("<I", data, pos)
        out.append((at, fields, pos + 4, length))
        at = pos + 4 + length
    return out


def _lz4_bomb_bag(path: Path, unpacked: int = 1 << 30) -> Path:
    """A ROS 1 bag whose one lz4 chunk unpacks to `unpacked` bytes of zeros (4.4 MB on disk for 1 GiB)."""
    import lz4.frame

    write_ros1(path, push()[0], compression="lz4", chunk_bytes=1 << 30)  # one chunk
    data = path.read_bytes()
    records = _records(data, 13)
    (chunk,) = [r for r in records if r[1].get("op") == b"\x05"]
    at, _, start, length = chunk
    compressor = lz4.frame.LZ4FrameCompressor()
    zeros = bytes(64 << 20)
    bomb = compressor.begin() + b"".join(compressor.compress(zeros) for _ in range(unpacked // len(zeros)))
    bomb += compressor.flush()
    header_end = start - 4
    size_field = data.index(b"size=", at, header_end) + 5
    patched = bytearray(data[:size_field]) + struct.pack("<I", unpacked) + data[size_field + 4 : header_end]
    patched += struct.pack("<I", len(bomb)) + bomb + data[start + length :]
    moved = len(bomb) - length
    header = records[0][1]
    index_pos = struct.unpack("<Q", header["index_pos"])[0]
    offset = data.index(b"index_pos=", 13) + len(b"index_pos=")
    struct.pack_into("<Q", patched, offset, index_pos + moved)  # the records after the chunk moved
    path.write_bytes(bytes(patched))
    return path


def test_a_ros1_chunk_that_unpacks_to_a_gibibyte_is_refused_in_bounded_memory(tmp_path: Path) -> None:
    """A 4.4 MB bag with one lz4 chunk of 1 GiB of zeros peaked at 2.2 GB before it was refused."""
    bag = _lz4_bomb_bag(tmp_path / "bomb.bag")
    assert bag.stat().st_size < 8 << 20
    probe = (
        "import resource, subprocess, sys; "
        "done = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
        "print(done.returncode); print(done.stderr.strip().splitlines()[-1]); "
        "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
    )
    command = [
        sys.executable,
        "-c",
        probe,
        sys.executable,
        "-m",
        "ftlog",
        "convert",
        bag,
        "-o",
        tmp_path / "ds",
    ]
    done = subprocess.run(command, capture_output=True, text=True, check=True, timeout=300)
    code, line, peak_kb = done.stdout.strip().splitlines()
    assert code == "1"
    assert "refused as damaged or hostile" in line, line
    assert int(peak_kb) < 600 * 1024  # MB: one bounded chunk and the interpreter, not the GiB it claims
