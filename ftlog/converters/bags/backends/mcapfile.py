"""One MCAP file read in place: its summary, chunks (CRC-checked, bounded) and message indexes."""

from __future__ import annotations

import io
import mmap
import struct
import zlib
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader

from ftlog.converters.bags.layout import Messages
from ftlog.errors import FormatError

from .inflate import inflate, release_all
from .mcapscan import scan
from .ros1 import BulkUnavailable

Array = np.ndarray[Any, Any]
OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX = 0x05, 0x06, 0x07
INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])
MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log time, publish time


class _Bounded:
    """A file whose reads never ask for more than it holds: a damaged length allocates nothing."""

    def __init__(self, stream: BinaryIO, size: int) -> None:
        self._stream, self._size = stream, size

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        return self._stream.seek(offset, whence)

    def tell(self) -> int:
        return self._stream.tell()

    def read(self, size: int = -1) -> bytes:
        left = max(0, self._size - self._stream.tell())
        return self._stream.read(left if size is None or size < 0 else min(size, left))


class McapFile:
    """One MCAP file: its summary, and its chunks read on demand."""

    def __init__(self, path: Path) -> None:
        self.path = path
        with path.open("rb") as stream:
            try:
                summary = make_reader(_Bounded(stream, path.stat().st_size)).get_summary()  # type: ignore[arg-type]
            except (
                McapError
            ):  # no footer or summary where they belong (a file cut off): its records are scanned
                summary = None
            self._map = mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ)
        self.checked = 0  # chunks whose CRC was checked
        self.unchecked = 0  # chunks that carry none
        self.misnamed = 0  # chunk indexes whose channel map is not the message indexes that follow the chunk
        self.disagree: set[int] = set()  # those chunks, by offset
        self._indexes: dict[int, dict[int, int]] = {}
        self.scanned_note: str | None = None  # how the records were found when there is no summary
        if summary is None or not summary.chunk_indexes:
            summary = self._scan(summary is None)
        self.summary = summary

    def _scan(self, no_summary: bool) -> Any:  # noqa: ANN401 - an mcap Summary
        """Return a summary made by walking the records (a recorder that crashed wrote none)."""
        try:
            found = scan(self._map, self.chunk)
        except BaseException:
            self._map.close()
            raise
        if not found.summary.chunk_indexes:
            self._map.close()
            if found.loose or not no_summary:  # messages outside chunks: the general reader takes them
                raise BulkUnavailable("the MCAP file has no chunks")
            raise FormatError(
                f"{self.path}: the MCAP file is truncated (no summary or footer) and holds no whole chunk: "
                f"nothing can be read of its {found.size:,} bytes"
            )
        if found.loose:
            self._map.close()
            raise BulkUnavailable("messages outside chunks")
        self.scanned_note = found.note()
        self.checked = self.unchecked = 0  # counted again as the chunks are read
        return found.summary

    def close(self) -> None:
        """Release the file's mapping."""
        self._map.close()

    def chunk(self, index: Any) -> bytes | bytearray:  # noqa: ANN401 - an mcap ChunkIndex
        """Return the uncompressed records of a chunk."""
        pos = index.chunk_start_offset
        if not 0 <= pos < len(self._map) or self._map[pos] != OP_CHUNK:
            msg = f"no chunk record at offset {pos}"
            raise ValueError(msg)
        body = pos + 9 + 8 + 8 + 8 + 4  # opcode, length, start, end, uncompressed size, crc
        (size,) = struct.unpack_from("<I", self._map, body)
        compression = self._map[body + 4 : body + 4 + size].decode()
        (length,) = struct.unpack_from("<Q", self._map, body + 4 + size)
        start = body + 12 + size
        if start + length > len(self._map):
            msg = f"the chunk at offset {pos} runs past the end of the file"
            raise ValueError(msg)
        data = self._map[start : start + length]  # a copy: the file's pages are let go below
        release_all(self._map)
        (crc,) = struct.unpack_from("<I", self._map, body - 4)
        (declared,) = struct.unpack_from("<Q", self._map, body - 12)
        chunk = inflate(compression, data, declared, f"the chunk at offset {pos}")
        if crc:
            self.checked += 1
            if zlib.crc32(chunk) != crc:
                msg = f"the chunk at offset {pos} fails its CRC check (its bytes are damaged)"
                raise ValueError(msg)
        else:
            self.unchecked += 1
        return chunk

    def message_indexes(self, index: Any) -> dict[int, int]:  # noqa: ANN401 - an mcap ChunkIndex
        """Return the offset of each message index record after a chunk, by the channel the record names.

        The chunk index's own map (channel -> offset) lies outside every CRC: a writer that got it
        wrong made ftlog skip whole chunks of a topic. The records themselves are read instead
        (and each is checked against the chunk's records when used); a map that disagrees is noted.
        """
        key = int(index.chunk_start_offset)
        if key in self._indexes:
            return self._indexes[key]
        at = key + int(index.chunk_length)
        end = min(at + int(index.message_index_length), len(self._map))
        found: dict[int, int] = {}
        while at + 15 <= end and self._map[at] == OP_MESSAGE_INDEX:
            (length,) = struct.unpack_from("<Q", self._map, at + 1)
            (channel,) = struct.unpack_from("<H", self._map, at + 9)
            found.setdefault(channel, at)
            at += 9 + length
        if not found and self.scanned_note is not None:  # a scanned chunk without message indexes
            self.disagree.add(key)  # its own records are read
        if not found and index.message_index_offsets:  # none where the index says: take its map
            found = {int(c): int(o) for c, o in index.message_index_offsets.items()}
        if found != {int(c): int(o) for c, o in index.message_index_offsets.items()}:
            self.misnamed += 1
            self.disagree.add(key)  # neither index is taken for it: its own records are read
        self._indexes[key] = found
        return found

    def holds(self, index: Any, channel: int) -> bool:  # noqa: ANN401 - an mcap ChunkIndex
        """Return whether a chunk may hold messages of `channel` (a chunk whose indexes disagree may)."""
        return channel in self.message_indexes(index) or int(index.chunk_start_offset) in self.disagree

    def scanned(self, index: Any, channel: int) -> Messages:  # noqa: ANN401 - an mcap ChunkIndex
        """Return the messages of `channel` in a chunk, found by walking its own records (CRC-checked)."""
        chunk = self.chunk(index)
        starts, lengths, logs = [], [], []
        at, end = 0, len(chunk)
        while at + 9 <= end:
            (length,) = struct.unpack_from("<Q", chunk, at + 1)
            body = at + 9
            if body + length > end:
                msg = f"a record runs past the end of the chunk at offset {index.chunk_start_offset}"
                raise ValueError(msg)
            if chunk[at] == OP_MESSAGE and length >= MESSAGE_HEADER - 9:
                (found,) = struct.unpack_from("<H", chunk, body)
                if found == channel:
                    starts.append(at + MESSAGE_HEADER)
                    lengths.append(length - (MESSAGE_HEADER - 9))
                    logs.append(struct.unpack_from("<Q", chunk, body + 6)[0])
            at = body + length
        buffer = np.frombuffer(chunk, dtype=np.uint8)
        as_int = np.array(starts, dtype=np.int64), np.array(lengths, dtype=np.int64)
        return Messages.gathered(buffer, *as_int, np.array(logs, dtype=np.int64))

    def index(self, offset: int) -> tuple[int, Array]:
        """Return (channel id, entries) of the message index record at `offset`."""
        if not 0 <= offset < len(self._map) - 15 or self._map[offset] != OP_MESSAGE_INDEX:
            msg = f"no message index record at offset {offset}"
            raise ValueError(msg)
        channel, size = struct.unpack_from("<HI", self._map, offset + 9)
        start = offset + 9 + 6
        entries = np.frombuffer(self._map[start : start + size], dtype=INDEX_ENTRY)  # a copy
        release_all(self._map)  # 16 bytes a message: not kept mapped
        return channel, entries


__all__ = ["INDEX_ENTRY", "MESSAGE_HEADER", "OP_CHUNK", "OP_MESSAGE", "OP_MESSAGE_INDEX", "McapFile"]
