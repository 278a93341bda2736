"""MCAP files and ROS 1 bags on object storage read by ranges: the index first, then the chunks ftlog can use.

The copy is a sparse local file of the object's size: its header, its summary and every chunk
(with the message indexes after it) that holds a channel other than camera images, point
clouds or laser scans are fetched; chunks of those channels alone stay holes. That pays where
the recorder wrote those channels into chunks of their own; where every chunk mixes them in
(one chunk per size, all channels: the usual layout) the ranges would save little, and the
object is fetched whole, in one request.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

HEAVY = frozenset(
    [f"sensor_msgs/{kind}" for kind in ("Image", "CompressedImage", "PointCloud2", "LaserScan")]
    + [f"sensor_msgs/msg/{kind}" for kind in ("Image", "CompressedImage", "PointCloud2", "LaserScan")]
    + [
        f"foxglove.{kind}"
        for kind in ("RawImage", "CompressedImage", "PointCloud", "CompressedVideo", "LaserScan")
    ]
)
WORTH = 0.75  # ranges are fetched only when they leave out at least a quarter of the object
MERGE_GAP = 1 << 16  # ranges this close are fetched as one
FOOTER = 1 + 8 + 8 + 8 + 4 + 8  # the footer record and the closing magic


@dataclass(frozen=True)
class Sparse:
    """What a ranged copy fetched."""

    fetched: int  # bytes
    size: int  # the object's bytes
    skipped: int  # chunks left out

    def note(self) -> str:
        """Say what was read, for the trial's notes."""
        return (
            f"read {self.fetched / 1e6:.1f} of {self.size / 1e6:.1f} MB by ranged requests: {self.skipped} "
            "chunks holding only image, point cloud or laser scan channels left out"
        )


def _ranges(
    summary: Any,  # noqa: ANN401 - an mcap Summary
    size: int,
    first_chunk: int,
    summary_start: int,
) -> tuple[list[tuple[int, int]], int]:
    heavy = {
        channel_id
        for channel_id, channel in summary.channels.items()
        if (schema := summary.schemas.get(channel.schema_id)) is not None and schema.name in HEAVY
    }
    wanted = [(0, first_chunk)]
    skipped = 0
    for index in summary.chunk_indexes:
        channels = set(index.message_index_offsets)
        if channels and channels <= heavy:
            skipped += 1
            continue
        start = int(index.chunk_start_offset)
        wanted.append((start, start + int(index.chunk_length) + int(index.message_index_length)))
    wanted.append((summary_start, size))  # the summary and the footer
    merged: list[tuple[int, int]] = []
    for start, end in sorted(wanted):
        if merged and start <= merged[-1][1] + MERGE_GAP:
            merged[-1] = (merged[-1][0], max(merged[-1][1], end))
        else:
            merged.append((start, end))
    return merged, skipped


def sparse_mcap(fs: Any, key: str, local: Path) -> Sparse | None:  # noqa: ANN401 - an fsspec filesystem
    """Write a ranged copy of the MCAP object `key` at `local`; None where ranges do not pay (or no index)."""
    from mcap.reader import make_reader  # noqa: PLC0415

    size = int(fs.size(key))
    with fs.open(key, "rb", cache_type="none") as stream:  # each read a ranged request
        try:
            summary = make_reader(stream).get_summary()
        except Exception:  # noqa: BLE001 - a file without a readable summary is fetched whole
            return None
    if summary is None or not summary.chunk_indexes:
        return None
    footer = fs.cat_file(key, start=size - FOOTER, end=size)  # opcode, length, summary start, …, magic
    (summary_start,) = struct.unpack_from("<Q", footer, 9)
    if not 0 < summary_start < size:
        return None
    first_chunk = min(int(index.chunk_start_offset) for index in summary.chunk_indexes)
    ranges, skipped = _ranges(summary, size, first_chunk, summary_start)
    fetched = sum(end - start for start, end in ranges)
    if not skipped or fetched > WORTH * size:
        return None
    blobs = fs.cat_ranges(
        [key] * len(ranges), [s for s, _ in ranges], [e for _, e in ranges], on_error="raise"
    )
    with local.open("wb") as out:
        out.truncate(size)  # holes where nothing was fetched
        for (start, _), blob in zip(ranges, blobs, strict=True):
            out.seek(start)
            out.write(blob)
    return Sparse(fetched=fetched, size=size, skipped=skipped)


HEAD = 4096  # bytes fetched at a ROS 1 chunk left out: its record header, to find its index records


def _write(local: Path, size: int, ranges: list[tuple[int, int]], blobs: list[bytes]) -> None:
    with local.open("wb") as out:
        out.truncate(size)  # holes where nothing was fetched
        for (start, _), blob in zip(ranges, blobs, strict=True):
            out.seek(start)
            out.write(blob)


def _fetch(fs: Any, key: str, ranges: list[tuple[int, int]]) -> list[bytes]:  # noqa: ANN401
    starts, ends = [s for s, _ in ranges], [e for _, e in ranges]
    return list(fs.cat_ranges([key] * len(ranges), starts, ends, on_error="raise"))  # at once, concurrently


def sparse_ros1(fs: Any, key: str, local: Path) -> Sparse | None:  # noqa: ANN401 - an fsspec filesystem
    """Write a ranged copy of the ROS 1 bag object `key` at `local`; None where ranges do not pay.

    Its header and index are fetched, then every chunk holding a connection other than images,
    point clouds and laser scans whole, and of the others only their record header and the
    index records after them (which the reader counts on opening).
    """
    from ftlog.converters.bags.backends.ros1 import MAGIC, OP_CHUNK_INFO, OP_CONNECTION, record_fields  # noqa: PLC0415

    size = int(fs.size(key))
    head = fs.cat_file(key, start=0, end=min(size, HEAD))
    if not head.startswith(MAGIC):
        return None
    try:
        (header_len,) = struct.unpack_from("<I", head, len(MAGIC))
        header = record_fields(head[len(MAGIC) + 4 : len(MAGIC) + 4 + header_len])
        index_pos = struct.unpack("<Q", header["index_pos"])[0]
        conns, chunks = (struct.unpack("<I", header[k])[0] for k in ("conn_count", "chunk_count"))
        if not 0 < index_pos < size:
            return None
        index = fs.cat_file(key, start=index_pos, end=size)
        heavy, positions, pos = set(), [], 0
        for _ in range(conns + chunks):
            (length,) = struct.unpack_from("<I", index, pos)
            fields = record_fields(index[pos + 4 : pos + 4 + length])
            (data_len,) = struct.unpack_from("<I", index, pos + 4 + length)
            data = index[pos + 8 + length : pos + 8 + length + data_len]
            if fields.get("op") == bytes([OP_CONNECTION]):
                kind = record_fields(data).get("type", b"").decode()
                if kind in HEAVY:
                    heavy.add(struct.unpack("<I", fields["conn"])[0])
            elif fields.get("op") == bytes([OP_CHUNK_INFO]):
                held = {conn for conn, _ in struct.iter_unpack("<II", data)}
                positions.append((struct.unpack("<Q", fields["chunk_pos"])[0], bool(held) and held <= heavy))
            pos += 8 + length + data_len
    except (KeyError, struct.error, UnicodeDecodeError):
        return None  # an index ftlog's reader would refuse as well: fetched whole, it says why
    positions.sort()
    if not positions or not any(skip for _, skip in positions):
        return None
    ends = [p for p, _ in positions[1:]] + [index_pos]
    wanted = [(0, positions[0][0])] + [
        (p, e) for (p, skip), e in zip(positions, ends, strict=True) if not skip
    ]
    heads = [(p, min(p + HEAD, e)) for (p, skip), e in zip(positions, ends, strict=True) if skip]
    if sum(e - s for s, e in wanted) + len(heads) * HEAD > WORTH * size:
        return None
    blobs = _fetch(fs, key, wanted + heads)
    tails = []
    for (start, end), blob in zip(heads, blobs[len(wanted) :], strict=True):
        (length,) = struct.unpack_from("<I", blob, 0)
        (data_len,) = struct.unpack_from("<I", blob, 4 + length)
        tail = (min(start + 8 + length + data_len, end), end)
        if tail[1] > tail[0]:  # its index data records, when the chunk has any
            tails.append(tail)
    ranges = [*wanted, *heads, *tails, (index_pos, size)]
    _write(local, size, ranges, [*blobs, *_fetch(fs, key, tails), index])
    return Sparse(fetched=sum(e - s for s, e in ranges) + HEAD, size=size, skipped=len(heads))


__all__ = ["HEAVY", "Sparse", "sparse_mcap", "sparse_ros1"]
