"""MCAP files read in bulk: the summary's chunk indexes and the message indexes give every offset."""

from __future__ import annotations

import mmap
import struct
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from lz4.frame import decompress as lz4_decompress  # type: ignore[import-untyped]
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.msg import normalize_msgtype

from .bagstreams import Connection
from .msglayout import Messages, gather
from .ros1bulk import BulkUnavailable

Array = np.ndarray[Any, Any]
OP_CHUNK, OP_MESSAGE_INDEX = 0x06, 0x07
ENCODINGS = {"cdr": "cdr", "ros1": "ros1"}
INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])
MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log time, publish time
NO_TIME = 2**63 - 1


class _File:
    """One MCAP file: its summary, and its chunks read on demand."""

    def __init__(self, path: Path) -> None:
        self.path = path
        with path.open("rb") as stream:
            summary = make_reader(stream).get_summary()
            self._map = mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ)
        if summary is None or not summary.chunk_indexes:
            self._map.close()
            raise BulkUnavailable("the MCAP file has no summary with chunk indexes")
        self.summary = summary

    def close(self) -> None:
        self._map.close()

    def chunk(self, index: Any) -> bytes:  # noqa: ANN401 - an mcap ChunkIndex
        """Return the uncompressed records of a chunk."""
        pos = index.chunk_start_offset
        if self._map[pos] != OP_CHUNK:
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
        data = self._map[start : start + length]
        if compression == "":
            return data
        if compression == "zstd":
            import zstandard  # noqa: PLC0415 - only files that need it pay for the import

            return zstandard.ZstdDecompressor().decompress(data, max_output_size=index.uncompressed_size)
        if compression == "lz4":
            return bytes(lz4_decompress(data))
        msg = f"the chunk at offset {pos} has unknown compression {compression!r}"
        raise ValueError(msg)

    def index(self, offset: int) -> tuple[int, Array]:
        """Return (channel id, entries) of the message index record at `offset`."""
        if self._map[offset] != OP_MESSAGE_INDEX:
            msg = f"no message index record at offset {offset}"
            raise ValueError(msg)
        channel, size = struct.unpack_from("<HI", self._map, offset + 9)
        start = offset + 9 + 6
        return channel, np.frombuffer(self._map[start : start + size], dtype=INDEX_ENTRY)


class McapBulkRecording:
    """MCAP files of ROS messages (a standalone file, or the files of a ROS 2 bag), read in bulk."""

    def __init__(self, paths: Sequence[Path], counts: dict[str, int] | None = None) -> None:
        self.files: list[_File] = []
        try:
            for path in paths:
                self.files.append(_File(path))
        except BaseException:
            self.close()
            raise
        self.read = 0
        schemas = {}
        channels: dict[tuple[str, str], list[tuple[_File, int]]] = {}
        encodings: set[str] = set()
        stats: dict[tuple[str, str], int] = {}
        types: dict[str, Any] = {}
        for file in self.files:
            summary = file.summary
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                if schema is None or channel.message_encoding not in ENCODINGS:
                    raise BulkUnavailable(f"channel {channel.topic} is {channel.message_encoding!r}")
                msgtype = normalize_msgtype(schema.name)
                if schema.encoding in ("ros1msg", "ros2msg") and msgtype not in schemas:
                    types.update(get_types_from_msg(schema.data.decode(), msgtype))
                    schemas[msgtype] = schema.encoding
                key = (channel.topic, msgtype)
                channels.setdefault(key, []).append((file, channel.id))
                encodings.add(ENCODINGS[channel.message_encoding])
                count = (
                    summary.statistics.channel_message_counts.get(channel.id, 0) if summary.statistics else 0
                )
                stats[key] = stats.get(key, 0) + count
        if len(encodings) > 1:
            raise BulkUnavailable("mixed message encodings")
        self.encoding = encodings.pop() if encodings else "cdr"
        self.typestore = get_typestore(Stores.LATEST if self.encoding == "cdr" else Stores.ROS1_NOETIC)
        self.typestore.register(types)
        self.fielddefs: dict[str, Any] = self.typestore.fielddefs
        self._channels = channels
        self.connections = [
            Connection(topic, msgtype, (counts or {}).get(topic, stats[(topic, msgtype)]), self.encoding)
            for topic, msgtype in channels
        ]

    def messages(self, topic: str, msgtype: str) -> Messages:
        """Return the raw messages of one topic and type in log-time order."""
        parts = []
        for file, channel in self._channels.get((topic, msgtype), []):
            for index in file.summary.chunk_indexes:
                offset = index.message_index_offsets.get(channel)
                if offset is None:
                    continue
                parts.append(self._from_chunk(file, index, channel, offset))
        messages = Messages.concat(parts).sorted_by_time()
        self.read += len(messages)
        return messages

    @staticmethod
    def _from_chunk(file: _File, index: Any, channel: int, offset: int) -> Messages:  # noqa: ANN401
        found, entries = file.index(offset)
        if found != channel:
            msg = f"the message index at offset {offset} is for channel {found}, not {channel}"
            raise ValueError(msg)
        chunk = file.chunk(index)
        buffer = np.frombuffer(chunk, dtype=np.uint8)
        at = entries["offset"].astype(np.int64)
        if len(at) and (at.max() + MESSAGE_HEADER > len(buffer) or at.min() < 0):
            msg = f"a message index entry points outside the chunk at offset {index.chunk_start_offset}"
            raise ValueError(msg)
        lengths = buffer[(at + 1)[:, None] + np.arange(8)].copy().view("<u8")[:, 0].astype(np.int64) - 22
        starts = at + MESSAGE_HEADER
        if len(at) and ((starts + lengths).max() > len(buffer) or lengths.min() < 0):
            msg = f"a message in the chunk at offset {index.chunk_start_offset} runs past the chunk"
            raise ValueError(msg)
        offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
        return Messages(
            gather(buffer, starts, lengths), offsets, lengths, entries["log_time"].astype(np.int64)
        )

    def deserializer(self, msgtype: str) -> Callable[[bytes], Any]:
        """Return a function that decodes one raw message of `msgtype`."""
        store = self.typestore
        if self.encoding == "ros1":
            return lambda raw: store.deserialize_ros1(raw, msgtype)
        return lambda raw: store.deserialize_cdr(raw, msgtype)

    def first_time(self, topic: str, msgtype: str) -> int:
        """Return the log time of the first message of a topic."""
        times = [
            int(file.index(index.message_index_offsets[channel])[1]["log_time"].min())
            for file, channel in self._channels.get((topic, msgtype), [])
            for index in file.summary.chunk_indexes
            if channel in index.message_index_offsets
        ]
        return min(times, default=NO_TIME)

    def close(self) -> None:
        """Release the files."""
        for file in self.files:
            file.close()
