"""MCAP files without a summary (the recorder crashed, or never wrote one): their records scanned instead."""

from __future__ import annotations

import mmap
import struct
from collections.abc import Callable
from dataclasses import dataclass

from mcap.records import Channel, ChunkIndex, Schema, Statistics
from mcap.summary import Summary

OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX = 0x02, 0x03, 0x04, 0x05, 0x06, 0x07
OP_DATA_END = 0x0F
Inflate = Callable[[ChunkIndex], bytes | bytearray]  # a chunk's records, CRC-checked
MAGIC = b"\x89MCAP0\r\n"


@dataclass
class Scanned:
    """What a scan of the records found: a summary made of them, and how far the file was whole."""

    summary: Summary
    whole_to: int  # the byte after the last whole record (the file's size when nothing is cut off)
    size: int
    loose: int  # messages outside chunks (not read by the bulk reader)
    closed: bool  # a footer was found: the file was closed, only its summary is missing

    def note(self) -> str:
        """Say what the scan read, and what a truncated file lost."""
        stats = self.summary.statistics
        chunks = len(self.summary.chunk_indexes)
        read = f"{stats.message_count if stats else 0} messages in {chunks} whole chunks"
        if self.closed and self.whole_to == self.size:
            return f"the MCAP file has no chunk index (no summary): its records were scanned ({read})"
        lost = self.size - self.whole_to
        return (
            f"WARNING: the MCAP file is truncated (no summary or footer: the recorder did not close it); its "
            f"records were scanned as `mcap recover` does: {read} read; the last {lost:,} of {self.size:,} "
            "bytes (a record cut off) could not be"
        )


def _text(data: bytes | bytearray | memoryview, at: int) -> tuple[str, int]:
    (size,) = struct.unpack_from("<I", data, at)
    return bytes(data[at + 4 : at + 4 + size]).decode(errors="replace"), at + 4 + size


def _record(op: int, body: bytes | bytearray | memoryview, summary: Summary) -> None:
    """Add a schema or channel record to the summary (the first of each id wins)."""
    if op == OP_SCHEMA:
        (schema_id,) = struct.unpack_from("<H", body, 0)
        name, at = _text(body, 2)
        encoding, at = _text(body, at)
        (size,) = struct.unpack_from("<I", body, at)
        data = bytes(body[at + 4 : at + 4 + size])
        summary.schemas.setdefault(schema_id, Schema(id=schema_id, name=name, encoding=encoding, data=data))
    elif op == OP_CHANNEL:
        channel_id, schema_id = struct.unpack_from("<HH", body, 0)
        topic, at = _text(body, 4)
        encoding, at = _text(body, at)
        channel = Channel(
            id=channel_id, schema_id=schema_id, topic=topic, message_encoding=encoding, metadata={}
        )
        summary.channels.setdefault(channel_id, channel)


def scan(data: bytes | bytearray | mmap.mmap, chunk_of: Inflate) -> Scanned:
    """Walk the records of an MCAP file from its start; `chunk_of` inflates a chunk (CRC-checked).

    Each whole chunk gets the index a summary would have given it, with the message index records
    written right after it (which count its messages); a chunk is inflated only to take the schemas
    and channels inside it that are not known yet, or to count a chunk that has no message indexes.
    """
    size = len(data)
    summary = Summary()
    counts: dict[int, int] = {}
    indexed: dict[int, dict[int, int]] = {}  # chunk offset -> messages per channel, by its message indexes
    times: list[int] = []
    events: list[ChunkIndex | tuple[int, bytes]] = []  # chunks and schema or channel records, in file order
    view = memoryview(data)
    try:
        at, loose, closed = _walk(view, events, indexed, times)
    finally:
        view.release()  # (a mapping cannot be closed while a view of it is held)
    for event in events:  # in file order, so that the first record of each id wins, as a reader's does
        if isinstance(event, tuple):
            _record(*event, summary)
            continue
        summary.chunk_indexes.append(event)
        listed = indexed.get(event.chunk_start_offset, {})
        unknown = not set(listed) <= set(summary.channels)
        if not listed or unknown:  # inflated only for the channels inside it, or to count it
            _inside(chunk_of(event), summary, counts if not listed else {})
        for channel, n in listed.items():
            counts[channel] = counts.get(channel, 0) + n
    summary.statistics = Statistics(
        message_count=sum(counts.values()), schema_count=len(summary.schemas),
        channel_count=len(summary.channels), attachment_count=0, metadata_count=0,
        chunk_count=len(summary.chunk_indexes),
        message_start_time=min(times, default=0), message_end_time=max(times, default=0),
        channel_message_counts=counts,
    )  # fmt: skip
    return Scanned(summary, at, size, loose, closed)


def _walk(
    view: memoryview,
    events: list[ChunkIndex | tuple[int, bytes]],
    indexed: dict[int, dict[int, int]],
    times: list[int],
) -> tuple[int, int, bool]:
    """Walk the records; return the byte after the last whole one, the loose messages, and if closed."""
    size = len(view)
    at, loose = len(MAGIC), 0
    index: ChunkIndex | None = None  # the chunk whose message index records may follow
    while at + 9 <= size:
        op = view[at]
        (length,) = struct.unpack_from("<Q", view, at + 1)
        if at + 9 + length > size:
            break
        with view[at + 9 : at + 9 + length] as body:
            if op == OP_CHUNK:
                index = _chunk_index(at, body)
                events.append(index)
                times += [index.message_start_time, index.message_end_time]
            elif op == OP_MESSAGE_INDEX and index is not None:
                channel, entries = struct.unpack_from("<HI", body, 0)
                index.message_index_offsets.setdefault(channel, at)
                listed = indexed.setdefault(index.chunk_start_offset, {})
                listed[channel] = listed.get(channel, 0) + entries // 16  # (log time, offset) per message
                index.message_index_length = at + 9 + length - (index.chunk_start_offset + index.chunk_length)
            else:
                index = None
                if op in (OP_SCHEMA, OP_CHANNEL):
                    events.append((op, bytes(body)))
                loose += op == OP_MESSAGE
        at += 9 + length
        if op == OP_FOOTER:
            return size, loose, True
    return at, loose, False


def _chunk_index(at: int, body: memoryview) -> ChunkIndex:
    """Return the index a summary would give the chunk record at `at` (its message indexes added after)."""
    start, end, raw_size = struct.unpack_from("<QQQ", body, 0)
    compression, rest = _text(body, 28)  # after start, end, uncompressed size and CRC
    (stored,) = struct.unpack_from("<Q", body, rest)
    return ChunkIndex(
        message_start_time=start, message_end_time=end, chunk_start_offset=at, chunk_length=9 + len(body),
        message_index_offsets={}, message_index_length=0, compression=compression, compressed_size=stored,
        uncompressed_size=raw_size,
    )  # fmt: skip


def _inside(chunk: bytes | bytearray, summary: Summary, counts: dict[int, int]) -> None:
    """Take the schemas and channels inside a chunk, and count its messages by channel."""
    at, end = 0, len(chunk)
    while at + 9 <= end:
        op = chunk[at]
        (length,) = struct.unpack_from("<Q", chunk, at + 1)
        if at + 9 + length > end:
            return  # the chunk's CRC passed: a writer's own mistake, read by the chunk reader as damage
        if op == OP_MESSAGE and length >= 2:
            (channel,) = struct.unpack_from("<H", chunk, at + 9)
            counts[channel] = counts.get(channel, 0) + 1
        elif op in (OP_SCHEMA, OP_CHANNEL):
            _record(op, memoryview(chunk)[at + 9 : at + 9 + length], summary)
        at += 9 + length


__all__ = ["Scanned", "scan"]
