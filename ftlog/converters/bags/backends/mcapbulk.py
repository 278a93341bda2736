"""MCAP files read in bulk: the summary's chunk indexes and the message indexes give every offset."""

from __future__ import annotations

import json
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores
from rosbags.typesys.msg import normalize_msgtype

from ftlog.converters.bags.layout import Leaf, Messages, flat_leaves, leaves, spans_in_order
from ftlog.converters.bags.streams import Connection
from ftlog.converters.bags.typebook import TypeBook
from ftlog.core.progress import report

from .gathers import gather, strided
from .mcapfile import MESSAGE_HEADER, OP_MESSAGE, McapFile

Array = np.ndarray[Any, Any]
ENCODINGS = {"cdr": "cdr", "ros1": "ros1"}  # MCAP message encodings of ROS messages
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


class McapBulkRecording:
    """MCAP files (a standalone file, or the files of a ROS 2 bag), read in bulk.

    Channels of ROS messages (`ros1msg`/`ros2msg` schemas, `ros1`/`cdr` encodings) are decoded in
    bulk where their layout is fixed; `json` and `protobuf` channels one message at a time, their
    fields found in the first message (JSON) or the schema's descriptors (protobuf).
    """

    def __init__(self, paths: Sequence[Path], counts: dict[str, int] | None = None) -> None:
        self.files: list[McapFile] = []
        try:
            for path in paths:
                self.files.append(McapFile(path))
        except BaseException:
            self.close()
            raise
        self.read = 0
        self.encodings: dict[str, str] = {}  # msgtype -> 'ros1', 'cdr', 'json', 'protobuf'
        self._unreadable: dict[str, str] = {}  # msgtype -> why its schema could not be used
        self._decoders: dict[str, Callable[[bytes], Any]] = {}
        self._leaves: dict[str, list[Leaf]] = {}
        channels: dict[tuple[str, str], list[tuple[McapFile, int]]] = {}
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

    def _json_leaves(self, file: McapFile, channel: int) -> None:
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
        said += [f.scanned_note for f in self.files if f.scanned_note is not None]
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
    def _from_chunk(file: McapFile, index: Any, channel: int, offset: int) -> Messages:  # noqa: ANN401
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
