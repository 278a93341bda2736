"""ROS 1 bag v2.0 read in bulk: the chunk indexes give every message's offset, numpy gathers them."""

from __future__ import annotations

import mmap
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Self

import numpy as np
from rosbags.typesys import Stores
from rosbags.typesys.msg import normalize_msgtype

from ftlog.converters.bags.layout import Messages
from ftlog.converters.bags.typebook import TypeBook

from .gathers import gather, strided
from .inflate import inflate, release, release_all

MAGIC = b"#ROSBAG V2.0\n"
OP_BAG_HEADER, OP_INDEX_DATA, OP_CHUNK, OP_CHUNK_INFO, OP_CONNECTION = 3, 4, 5, 6, 7
INDEX_ENTRY = np.dtype([("sec", "<u4"), ("nsec", "<u4"), ("offset", "<u4")])
Array = np.ndarray[Any, Any]


class BulkUnavailable(Exception):  # noqa: N818 - a signal to take the general path, not an error
    """The file is valid but not in a shape the bulk reader handles (unindexed, unknown op)."""


@dataclass
class BagConnection:
    """A connection record: its id, topic, message type and definition."""

    id: int
    topic: str
    msgtype: str
    msgdef: str


def record_fields(raw: bytes) -> dict[str, bytes]:
    """Parse a record header: a sequence of length-prefixed 'name=value' fields."""
    fields: dict[str, bytes] = {}
    pos = 0
    while pos < len(raw):
        (size,) = struct.unpack_from("<I", raw, pos)
        name, _, value = raw[pos + 4 : pos + 4 + size].partition(b"=")
        fields[name.decode()] = value
        pos += 4 + size
    return fields


class Bag1:
    """An indexed ROS 1 bag opened for bulk reading; `messages` returns one topic at a time."""

    def __init__(self, path: Path) -> None:
        try:
            self._open(path)
        except (KeyError, IndexError, struct.error, UnicodeDecodeError) as exc:  # a record lacks a field
            self.close()
            msg = f"a damaged record in the bag's header or index ({type(exc).__name__}: {exc})"
            raise ValueError(msg) from exc

    def _open(self, path: Path) -> None:
        self.path = path
        with path.open("rb") as stream:
            self._map = mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ)
        if self._map[: len(MAGIC)] != MAGIC:
            self.close()
            raise BulkUnavailable("not a ROS bag v2.0")
        header, _, _ = self._record(len(MAGIC))
        if header.get("op") != bytes([OP_BAG_HEADER]):
            raise BulkUnavailable("no bag header record")
        index_pos = struct.unpack("<Q", header["index_pos"])[0]
        conn_count = struct.unpack("<I", header["conn_count"])[0]
        chunk_count = struct.unpack("<I", header["chunk_count"])[0]
        self.connections: dict[int, BagConnection] = {}
        self.chunks: list[tuple[int, dict[int, int]]] = []
        self.spans: list[tuple[int, int] | None] = []  # each chunk's [first, last] log time, its chunk info's
        self.mismatches: list[tuple[int, dict[int, int], dict[int, int]]] = []  # chunk, listed, held
        self.scanned_note: str | None = None  # said when the index was missing and the records were walked
        if index_pos == 0 or index_pos >= len(self._map):  # never closed (the recorder crashed)
            self.scanned_note = self._scan(self._header(len(MAGIC))[1])
            self._types()
            return
        pos = index_pos
        for _ in range(conn_count):
            fields, data, pos = self._record(pos)
            if fields.get("op") != bytes([OP_CONNECTION]):
                raise BulkUnavailable("unexpected record among the connections")
            self.add_connection(fields, data)
        for _ in range(chunk_count):
            fields, data, pos = self._record(pos)
            if fields.get("op") != bytes([OP_CHUNK_INFO]):
                raise BulkUnavailable("unexpected record among the chunk infos")
            listed = dict(struct.iter_unpack("<II", data))
            chunk_pos = struct.unpack("<Q", fields["chunk_pos"])[0]
            counts = self._index_counts(chunk_pos)  # what the chunk's own index holds, not its chunk info
            release_all(self._map)  # the pages the scan touched, and those the kernel read around them
            if counts != listed:
                self.mismatches.append((chunk_pos, listed, counts))
            self.chunks.append((chunk_pos, counts))
            self.spans.append(_span(fields))
        self._types()

    def _types(self) -> None:
        self.types = TypeBook(Stores.ROS1_NOETIC)  # each connection's own definitions
        for connection in self.connections.values():
            self.types.add(connection.msgtype, connection.msgdef)

    def add_connection(self, fields: dict[str, bytes], data: bytes) -> None:
        """Take a connection record (the first of each id)."""
        conn = struct.unpack("<I", fields["conn"])[0]
        if conn in self.connections:
            return
        info = record_fields(data)
        msgtype = normalize_msgtype(info["type"].decode())
        self.connections[conn] = BagConnection(
            conn, fields["topic"].decode(), msgtype, info.get("message_definition", b"").decode()
        )

    def _scan(self, pos: int) -> str:
        """Walk the records of a bag without an index (as `rosbag reindex` does); return what to say.

        Each chunk is followed by its index data records (the writer's own); connection records
        are inside the chunks. A chunk without its index records, or cut off, is not read: said.
        """
        size, unindexed = len(self._map), 0
        while pos + 8 <= size:
            try:
                fields, end = self._header(pos)
            except (ValueError, struct.error):
                break  # a record cut off: the end of what the recorder wrote
            op = fields.get("op")
            if op == bytes([OP_CHUNK]):
                try:
                    counts = self._index_counts(pos)
                except (ValueError, struct.error):
                    break  # its index records cut off: the chunk is not read, and the rest is lost
                if counts:
                    self.chunks.append((pos, counts))
                    self.spans.append(None)
                else:
                    unindexed += 1
                if not set(counts) <= set(self.connections):
                    self._connections_in(pos)
                end = self._after_index(end)
            elif op == bytes([OP_CONNECTION]):
                _, data, _ = self._record(pos)
                self.add_connection(fields, data)
            pos = end
        messages = sum(n for _, counts in self.chunks for n in counts.values())
        lost = (
            f"; the last {size - pos:,} of {size:,} bytes (a record cut off) could not be"
            if pos < size
            else ""
        )
        skipped = f"; {unindexed} chunks without their index records were not read" if unindexed else ""
        return (
            "WARNING: the bag has no index (the recorder did not close it; `rosbag reindex` rebuilds it): "
            f"its records were scanned, {messages} messages in {len(self.chunks)} whole chunks read"
            f"{skipped}{lost}"
        )

    def _after_index(self, pos: int) -> int:
        """Return the position after the index data records that follow a chunk."""
        while pos + 8 <= len(self._map):
            try:
                fields, end = self._header(pos)
            except (ValueError, struct.error):
                return pos
            if fields.get("op") != bytes([OP_INDEX_DATA]):
                return pos
            pos = end
        return pos

    def _connections_in(self, chunk_pos: int) -> None:
        """Take the connection records inside a chunk."""
        records = self.chunk_records(chunk_pos)
        pos = 0
        while pos + 8 <= len(records):
            (header_len,) = struct.unpack_from("<I", records, pos)
            fields = record_fields(bytes(records[pos + 4 : pos + 4 + header_len]))
            (data_len,) = struct.unpack_from("<I", records, pos + 4 + header_len)
            start = pos + 8 + header_len
            if fields.get("op") == bytes([OP_CONNECTION]):
                self.add_connection(fields, bytes(records[start : start + data_len]))
            pos = start + data_len

    def chunk_records(self, chunk_pos: int) -> bytes | bytearray:
        """Return the uncompressed records of the chunk at `chunk_pos`."""
        fields, data, _ = self._record(chunk_pos)
        declared = struct.unpack("<I", fields["size"])[0] if "size" in fields else len(data)
        return inflate(
            fields.get("compression", b"none").decode(), data, declared, f"the chunk at offset {chunk_pos}"
        )

    def close(self) -> None:
        """Release the file mapping."""
        if hasattr(self, "_map") and not self._map.closed:
            self._map.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def _record(self, pos: int) -> tuple[dict[str, bytes], bytes, int]:
        """Return (header fields, data, next position) of the record at `pos`."""
        (header_len,) = struct.unpack_from("<I", self._map, pos)
        header = record_fields(self._map[pos + 4 : pos + 4 + header_len])
        (data_len,) = struct.unpack_from("<I", self._map, pos + 4 + header_len)
        start = pos + 8 + header_len
        if start + data_len > len(self._map):
            msg = f"record at offset {pos} runs past the end of the file"
            raise ValueError(msg)
        data = self._map[start : start + data_len]  # a copy: no view outlives the map
        release(self._map, start, data_len)  # and the file's pages are let go (RSS stays one chunk's)
        return header, data, start + data_len

    def _header(self, pos: int) -> tuple[dict[str, bytes], int]:
        """Return (header fields, next position) of the record at `pos`, skipping its data."""
        (header_len,) = struct.unpack_from("<I", self._map, pos)
        header = record_fields(self._map[pos + 4 : pos + 4 + header_len])
        (data_len,) = struct.unpack_from("<I", self._map, pos + 4 + header_len)
        end = pos + 8 + header_len + data_len
        if end > len(self._map):
            msg = f"record at offset {pos} runs past the end of the file"
            raise ValueError(msg)
        return header, end

    def _index_counts(self, chunk_pos: int) -> dict[int, int]:
        """Return messages per connection of a chunk, from the index data records that follow it."""
        fields, pos = self._header(chunk_pos)
        if fields.get("op") != bytes([OP_CHUNK]):
            msg = f"no chunk record at offset {chunk_pos}"
            raise ValueError(msg)
        counts: dict[int, int] = {}
        while pos < len(self._map):
            fields, after = self._header(pos)
            if fields.get("op") != bytes([OP_INDEX_DATA]):
                break
            conn = struct.unpack("<I", fields["conn"])[0]
            counts[conn] = counts.get(conn, 0) + struct.unpack("<I", fields["count"])[0]
            pos = after
        return counts

    def messages(self, ids: set[int]) -> Messages:
        """Return the raw messages of connections `ids` in log-time order."""
        parts = [self.messages_of_chunk(pos, counts, ids) for pos, counts in self.chunks if ids & set(counts)]
        return Messages.concat(parts).sorted_by_time()

    def messages_of_chunk(self, chunk_pos: int, counts: dict[int, int], ids: set[int]) -> Messages:
        """Return the raw messages of connections `ids` in one chunk, in index order."""
        try:
            return self._messages_of_chunk(chunk_pos, counts, ids)
        except (KeyError, IndexError, struct.error) as exc:  # a record that lacks a field: damage
            msg = (
                f"a damaged record in or after the chunk at offset {chunk_pos} ({type(exc).__name__}: {exc})"
            )
            raise ValueError(msg) from exc

    def _messages_of_chunk(self, chunk_pos: int, counts: dict[int, int], ids: set[int]) -> Messages:
        fields, data, pos = self._record(chunk_pos)
        if fields.get("op") != bytes([OP_CHUNK]):
            msg = f"no chunk record at offset {chunk_pos}"
            raise ValueError(msg)
        declared = struct.unpack("<I", fields["size"])[0] if "size" in fields else len(data)
        chunk = inflate(
            fields.get("compression", b"none").decode(), data, declared, f"the chunk at offset {chunk_pos}"
        )
        buffer = np.frombuffer(chunk, dtype=np.uint8)
        starts: list[Array] = []
        lengths: list[Array] = []
        times: list[Array] = []
        for _ in counts:  # one index data record per connection the chunk's index holds
            index_fields, index, pos = self._record(pos)
            if index_fields.get("op") != bytes([OP_INDEX_DATA]):
                msg = f"no index data record after the chunk at offset {chunk_pos}"
                raise ValueError(msg)
            conn = struct.unpack("<I", index_fields["conn"])[0]
            if conn not in ids:
                continue
            entries = np.frombuffer(index, dtype=INDEX_ENTRY)
            begin, length = _locate(buffer, entries["offset"].astype(np.int64), chunk_pos)
            starts.append(begin)
            lengths.append(length)
            times.append(entries["sec"].astype(np.int64) * 1_000_000_000 + entries["nsec"])
        release_all(self._map)  # the chunk, its index records, and what the kernel read around them
        if not starts:
            return Messages.concat([])
        start, length = np.concatenate(starts), np.concatenate(lengths)
        offsets = np.concatenate([[0], np.cumsum(length)[:-1]]).astype(np.int64)
        return Messages(gather(buffer, start, length), offsets, length, np.concatenate(times))


def _span(fields: dict[str, bytes]) -> tuple[int, int] | None:
    """Return the [start, end] log times in ns a chunk info record gives (None when it has none)."""
    if len(fields.get("start_time", b"")) != 8 or len(fields.get("end_time", b"")) != 8:
        return None
    (sec, nsec), (end_sec, end_nsec) = (struct.unpack("<II", fields[k]) for k in ("start_time", "end_time"))
    return sec * 1_000_000_000 + nsec, end_sec * 1_000_000_000 + end_nsec


def _u32(buffer: Array, at: Array) -> Array:
    """Return the little-endian uint32 values at byte offsets `at`."""
    return strided(buffer, "<u4")[at].astype(np.int64)


def _locate(buffer: Array, offsets: Array, chunk_pos: int) -> tuple[Array, Array]:
    """Return (data start, data length) of the message data records at `offsets` in a chunk."""
    if len(offsets) and (offsets.max() + 8 > len(buffer) or offsets.min() < 0):
        msg = f"an index entry of the chunk at offset {chunk_pos} points outside the chunk"
        raise ValueError(msg)
    header_len = _u32(buffer, offsets)
    length_at = offsets + 4 + header_len
    if len(offsets) and length_at.max() + 4 > len(buffer):
        msg = f"a message record in the chunk at offset {chunk_pos} is cut short"
        raise ValueError(msg)
    data_len = _u32(buffer, length_at)
    starts = length_at + 4
    if len(offsets) and (starts + data_len).max() > len(buffer):
        msg = f"a message in the chunk at offset {chunk_pos} runs past the chunk"
        raise ValueError(msg)
    return starts, data_len
