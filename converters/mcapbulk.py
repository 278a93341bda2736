"""MCAP files read in bulk: the summary's chunk indexes and the message indexes give every offset."""

from __future__ import annotations

import io
import json
import mmap
import struct
import zlib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
from mcap.reader import make_reader
from rosbags.typesys import Stores
from rosbags.typesys.msg import normalize_msgtype

from ftlog.progress import report

from .bagstreams import Connection
from .gathers import gather, strided
from .inflate import inflate, release_all
from .msglayout import Leaf, Messages, flat_leaves, leaves, spans_in_order
from .ros1bulk import BulkUnavailable
from .typebook import TypeBook

Array = np.ndarray[Any, Any]
OP_MESSAGE, OP_CHUNK, OP_MESSAGE_INDEX = 0x05, 0x06, 0x07
ENCODINGS = {"cdr": "cdr", "ros1": "ros1"}  # MCAP message encodings of ROS messages
INDEX_ENTRY = np.dtype([("log_time", "<u8"), ("offset", "<u8")])
MESSAGE_HEADER = 1 + 8 + 2 + 4 + 8 + 8  # opcode, length, channel, sequence, log time, publish time
NO_TIME = 2**63 - 1
# protobuf field types that are numbers (FieldDescriptor.TYPE_*): double, float, int64, uint64,
# int32, fixed64, fixed32, uint32, sfixed32, sfixed64, sint32, sint64.
PROTOBUF_NUMBERS = {1, 2, 3, 4, 5, 6, 7, 13, 15, 16, 17, 18}
PROTOBUF_MESSAGE = 11


def _protobuf_class(data: bytes, name: str) -> Any:  # noqa: ANN401 - a generated message class
    """Build the message class `name` from a serialized FileDescriptorSet (an MCAP protobuf schema)."""
    from google.protobuf import (  # type: ignore[import-untyped]  # noqa: PLC0415
        descriptor_pb2,
        descriptor_pool,
        message_factory,
    )

    files = descriptor_pb2.FileDescriptorSet.FromString(data)
    pool = descriptor_pool.DescriptorPool()
    for proto in files.file:
        pool.Add(proto)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def _protobuf_leaves(descriptor: Any, prefix: str = "") -> list[Leaf]:  # noqa: ANN401 - a protobuf Descriptor
    """Return the numeric, non-repeated fields of a protobuf message, nested ones as dotted paths."""
    found: list[Leaf] = []
    for field in descriptor.fields:
        repeated = field.is_repeated if hasattr(field, "is_repeated") else field.label == 3  # LABEL_REPEATED
        if repeated:
            continue
        if field.type == PROTOBUF_MESSAGE:
            found += _protobuf_leaves(field.message_type, f"{prefix}{field.name}.")
        elif field.type in PROTOBUF_NUMBERS:
            found.append(Leaf(prefix + field.name, "float64"))
    return found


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


class _File:
    """One MCAP file: its summary, and its chunks read on demand."""

    def __init__(self, path: Path) -> None:
        self.path = path
        with path.open("rb") as stream:
            summary = make_reader(_Bounded(stream, path.stat().st_size)).get_summary()  # type: ignore[arg-type]
            self._map = mmap.mmap(stream.fileno(), 0, access=mmap.ACCESS_READ)
        if summary is None or not summary.chunk_indexes:
            self._map.close()
            raise BulkUnavailable("the MCAP file has no summary with chunk indexes")
        self.summary = summary
        self.checked = 0  # chunks whose CRC was checked
        self.unchecked = 0  # chunks that carry none
        self.misnamed = 0  # chunk indexes whose channel map is not the message indexes that follow the chunk
        self.disagree: set[int] = set()  # those chunks, by offset
        self._indexes: dict[int, dict[int, int]] = {}

    def close(self) -> None:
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


class McapBulkRecording:
    """MCAP files (a standalone file, or the files of a ROS 2 bag), read in bulk.

    Channels of ROS messages (`ros1msg`/`ros2msg` schemas, `ros1`/`cdr` encodings) are decoded in
    bulk where their layout is fixed; `json` and `protobuf` channels one message at a time, their
    fields found in the first message (JSON) or the schema's descriptors (protobuf).
    """

    def __init__(self, paths: Sequence[Path], counts: dict[str, int] | None = None) -> None:
        self.files: list[_File] = []
        try:
            for path in paths:
                self.files.append(_File(path))
        except BaseException:
            self.close()
            raise
        self.read = 0
        self.encodings: dict[str, str] = {}  # msgtype -> 'ros1', 'cdr', 'json', 'protobuf'
        self._unreadable: dict[str, str] = {}  # msgtype -> why its schema could not be used
        self._decoders: dict[str, Callable[[bytes], Any]] = {}
        self._leaves: dict[str, list[Leaf]] = {}
        channels: dict[tuple[str, str], list[tuple[_File, int]]] = {}
        stats: dict[tuple[str, str], int] = {}
        types: dict[str, Any] = {}
        for file in self.files:
            summary = file.summary
            for channel in summary.channels.values():
                schema = summary.schemas.get(channel.schema_id)
                msgtype = self._type_of(schema, channel, types)
                key = (channel.topic, msgtype)
                channels.setdefault(key, []).append((file, channel.id))
                count = (
                    summary.statistics.channel_message_counts.get(channel.id, 0) if summary.statistics else 0
                )
                stats[key] = stats.get(key, 0) + count
        ros1 = "ros1" in self.encodings.values()
        self.encoding = "ros1" if ros1 else "cdr"
        self.types = TypeBook(Stores.ROS1_NOETIC if ros1 else Stores.LATEST)  # each schema its own store
        for msgtype, definition in types.items():
            self.types.add(msgtype, definition)
        self.types.check_all()
        self._channels = channels
        self.connections = [
            Connection(
                topic, msgtype, (counts or {}).get(topic, stats[(topic, msgtype)]), self.encodings[msgtype]
            )
            for topic, msgtype in channels
        ]
        for file, channel_id in (pair for pairs in channels.values() for pair in pairs):
            self._json_leaves(file, channel_id)

    def _type_of(self, schema: Any, channel: Any, types: dict[str, Any]) -> str:  # noqa: ANN401 - mcap records
        """Register the schema of a channel; return the message type name the streams go by."""
        encoding = str(channel.message_encoding)
        name = str(schema.name if schema is not None and schema.name else channel.topic)
        if encoding in ENCODINGS and schema is not None and schema.encoding in ("ros1msg", "ros2msg"):
            msgtype = normalize_msgtype(name)
            self.encodings[msgtype] = ENCODINGS[encoding]
            types.setdefault(msgtype, schema.data.decode(errors="replace"))
            return msgtype
        if encoding == "json":
            self.encodings[name] = "json"
            self._decoders[name] = json.loads
            return name
        if encoding == "protobuf" and schema is not None and schema.encoding == "protobuf":
            self.encodings[name] = "protobuf"
            try:
                message_class = _protobuf_class(schema.data, name)
            except Exception as exc:  # noqa: BLE001 - as above
                self._unreadable[name] = f"{type(exc).__name__}: {exc}"
                return name
            self._decoders[name] = message_class.FromString
            self._leaves[name] = _protobuf_leaves(message_class.DESCRIPTOR)
            return name
        self.encodings[name] = encoding or "unknown"
        self._unreadable[name] = f"message encoding {encoding!r} with schema encoding " + repr(
            schema.encoding if schema is not None else None
        )
        return name

    def _json_leaves(self, file: _File, channel: int) -> None:
        """Find the fields of a JSON channel from its first message."""
        key = next((t for (_, t), pairs in self._channels.items() if (file, channel) in pairs), None)
        if key is None or self.encodings.get(key) != "json" or key in self._leaves:
            return
        for index in file.summary.chunk_indexes:
            if channel in file.message_indexes(index):
                first = self._from_chunk(file, index, channel, file.message_indexes(index)[channel])
                if len(first):
                    try:
                        self._leaves[key] = flat_leaves(json.loads(first.raw(0)))
                    except ValueError as exc:
                        self._unreadable[key] = f"first message is not JSON ({exc})"
                    return

    def integrity_notes(self) -> list[str]:
        """Say when the chunks read carry no CRC (damage goes unseen), or their index named other channels."""
        misnamed = sum(f.misnamed for f in self.files)
        warning = (
            f"WARNING: {misnamed} chunk index records name other channels than the message indexes after "
            "their chunks; those chunks' own records were read instead"
        )
        said = [warning] if misnamed else []
        return said + self._crc_notes()

    def _crc_notes(self) -> list[str]:
        unchecked = sum(f.unchecked for f in self.files)
        if unchecked and not sum(f.checked for f in self.files):
            return [
                f"the MCAP file carries no chunk CRCs ({unchecked} chunks read): damaged bytes cannot be told"
            ]
        if unchecked:
            return [f"{unchecked} chunks carry no CRC; the others passed their CRC check"]
        return []

    @property
    def unreadable(self) -> dict[str, str]:
        """Return the message types that cannot be decoded, and why."""
        return {**self.types.unreadable, **self._unreadable}

    def fielddefs_of(self, msgtype: str) -> dict[str, Any]:
        """Return the field definitions `msgtype` is decoded with (KeyError: unknown)."""
        if msgtype in self._unreadable:
            raise KeyError(msgtype)
        return self.types.fielddefs(msgtype) if msgtype not in self._leaves else {}

    def leaves(self, msgtype: str) -> tuple[list[Leaf], bool]:
        """Return the leaves of a message type (KeyError when it cannot be read)."""
        if msgtype in self._unreadable:
            raise KeyError(msgtype)
        if msgtype in self._leaves:
            return self._leaves[msgtype], False
        return leaves(self.fielddefs_of(msgtype), msgtype)

    def encoding_of(self, msgtype: str) -> str:
        """Return how messages of `msgtype` are serialized."""
        return self.encodings.get(msgtype, self.encoding)

    def messages(self, topic: str, msgtype: str) -> Messages:
        """Return the raw messages of one topic and type in log-time order."""
        return Messages.concat(list(self.blocks(topic, msgtype))).sorted_by_time()

    def blocks(self, topic: str, msgtype: str) -> Iterator[Messages]:
        """Yield the raw messages of one topic and type, chunk by chunk."""
        for file, channel in self._channels.get((topic, msgtype), []):
            for index in file.summary.chunk_indexes:
                offset = file.message_indexes(index).get(channel)
                if int(index.chunk_start_offset) in file.disagree:
                    block = file.scanned(index, channel)
                elif offset is not None:
                    block = self._from_chunk(file, index, channel, offset)
                else:
                    continue
                self.read += len(block)
                report(len(block))
                yield block

    def in_order(self, topic: str, msgtype: str) -> bool:
        """Return whether the chunks holding the topic, file by file, never overlap in time (by the index)."""
        spans = [
            (int(index.message_start_time), int(index.message_end_time))
            for file, channel in self._channels.get((topic, msgtype), [])
            for index in file.summary.chunk_indexes
            if file.holds(index, channel)
        ]
        return spans_in_order(spans)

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
        lengths = strided(buffer, "<u8")[at + 1].astype(np.int64) - 22
        # The index lies outside the chunk's CRC: each entry must land on a message record of its
        # channel, and the record's own log time (inside the CRC) is the one taken.
        opcodes = buffer[at]
        channels = strided(buffer, "<u2")[at + 9]
        if len(at) and (np.any(opcodes != OP_MESSAGE) or np.any(channels != channel)):
            msg = (
                f"the message index of channel {channel} does not match the records of the chunk at offset "
                f"{index.chunk_start_offset} (a damaged index)"
            )
            raise ValueError(msg)
        log_times = strided(buffer, "<u8")[at + 15].astype(np.int64)
        same_times = np.array_equal(log_times, entries["log_time"].astype(np.int64))
        distinct = bool(np.all(np.diff(at) > 0)) or len(np.unique(at)) == len(at)  # in file order: no sort
        if not distinct or not same_times:
            msg = (
                f"the message index of channel {channel} lists a record twice or with another log time than "
                f"the record's, in the chunk at offset {index.chunk_start_offset} (a damaged index)"
            )
            raise ValueError(msg)
        starts = at + MESSAGE_HEADER
        if len(at) and ((starts + lengths).max() > len(buffer) or lengths.min() < 0):
            msg = f"a message in the chunk at offset {index.chunk_start_offset} runs past the chunk"
            raise ValueError(msg)
        offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
        return Messages(gather(buffer, starts, lengths), offsets, lengths, log_times)

    def deserializer(self, msgtype: str) -> Callable[[bytes], Any]:
        """Return a function that decodes one raw message of `msgtype`."""
        if msgtype in self._decoders:
            return self._decoders[msgtype]
        store = self.types.store(msgtype)
        if self.encoding_of(msgtype) == "ros1":
            return lambda raw: store.deserialize_ros1(raw, msgtype)
        return lambda raw: store.deserialize_cdr(raw, msgtype)

    def first_time(self, topic: str, msgtype: str) -> int:
        """Return the log time of the first message of a topic."""
        times = [
            int(block.log_ns.min())
            for file, channel in self._channels.get((topic, msgtype), [])
            for index in file.summary.chunk_indexes
            if int(index.chunk_start_offset) in file.disagree
            for block in [file.scanned(index, channel)]
            if len(block)
        ]
        times += [
            int(file.index(file.message_indexes(index)[channel])[1]["log_time"].min())
            for file, channel in self._channels.get((topic, msgtype), [])
            for index in file.summary.chunk_indexes
            if channel in file.message_indexes(index) and int(index.chunk_start_offset) not in file.disagree
        ]
        return min(times, default=NO_TIME)

    def close(self) -> None:
        """Release the files."""
        for file in self.files:
            file.close()
