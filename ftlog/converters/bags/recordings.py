"""Open recordings behind one small interface: rosbags' AnyReader, or the bulk ROS 1 reader."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from ftlog.converters.bags.backends.ros1 import Bag1
from ftlog.core.progress import report

from .layout import Leaf, Messages, leaves, spans_in_order
from .streams import Connection
from .typebook import TypeBook

Array = np.ndarray[Any, Any]
NO_TIME = 2**63 - 1


class Recording(Protocol):
    """What the bag converters need of an open file."""

    encoding: str  # how messages are serialized: 'ros1' or 'cdr'
    connections: list[Connection]
    read: int  # messages read so far, for error reports

    @property
    def unreadable(self) -> dict[str, str]:
        """Return message type -> why it cannot be decoded (its topics are left out)."""
        ...

    def fielddefs_of(self, msgtype: str) -> dict[str, Any]:
        """Return the field definitions `msgtype` is decoded with (KeyError: unknown)."""
        ...

    def messages(self, topic: str, msgtype: str) -> Messages:
        """Return the raw messages of one topic and type in log-time order."""
        ...

    def blocks(self, topic: str, msgtype: str) -> Iterator[Messages]:
        """Yield the raw messages of one topic and type a chunk at a time."""
        ...

    def deserializer(self, msgtype: str) -> Callable[[bytes], Any]:
        """Return a function that decodes one raw message of `msgtype`."""
        ...

    def leaves(self, msgtype: str) -> tuple[list[Leaf], bool]:
        """Return the fields of a message type and whether its shape is fixed (KeyError: unknown)."""
        ...

    def encoding_of(self, msgtype: str) -> str:
        """Return how messages of `msgtype` are serialized: 'ros1', 'cdr', 'json' or 'protobuf'."""
        ...

    def first_time(self, topic: str, msgtype: str) -> int:
        """Return the log time of the first message of a topic."""
        ...

    def in_order(self, topic: str, msgtype: str) -> bool:
        """Return whether `blocks` comes in log-time order, no block overlapping the next (by the index)."""
        ...

    def close(self) -> None:
        """Release the file."""
        ...

    def integrity_notes(self) -> list[str]:
        """Return what the reading found about the file's own checks (indexes, CRCs), as notes."""
        ...


class OneEncoding:
    """What the recordings whose messages share one encoding have in common: a type book per file."""

    encoding: str
    types: TypeBook

    @property
    def unreadable(self) -> dict[str, str]:
        """Return the message types that cannot be decoded, and why."""
        return self.types.unreadable

    def fielddefs_of(self, msgtype: str) -> dict[str, Any]:
        """Return the field definitions `msgtype` is decoded with (KeyError: unknown)."""
        return self.types.fielddefs(msgtype)

    def leaves(self, msgtype: str) -> tuple[list[Leaf], bool]:
        """Return the fields of a message type and whether its shape is fixed (KeyError: unknown)."""
        return leaves(self.fielddefs_of(msgtype), msgtype)

    def integrity_notes(self) -> list[str]:
        """Return what the reading found about the file's own checks (none to report by default)."""
        return []

    def deserializer(self, msgtype: str) -> Callable[[bytes], Any]:
        """Return a function that decodes one raw message of `msgtype` with its own definitions."""
        store = self.types.store(msgtype)
        if self.encoding == "ros1":
            return lambda raw: store.deserialize_ros1(raw, msgtype)
        return lambda raw: store.deserialize_cdr(raw, msgtype)

    def encoding_of(self, msgtype: str) -> str:  # noqa: ARG002 - one encoding for the whole file
        """Return how messages of `msgtype` are serialized."""
        return self.encoding


class Ros1BulkRecording(OneEncoding):
    """An indexed ROS 1 bag read chunk by chunk with numpy (see ros1bulk)."""

    encoding = "ros1"

    def __init__(self, path: Path) -> None:
        self.bag = Bag1(path)
        self.read = 0
        self.types = self.bag.types
        counts: dict[int, int] = {}
        for _, chunk_counts in self.bag.chunks:
            for conn, count in chunk_counts.items():
                counts[conn] = counts.get(conn, 0) + count
        self.connections = [
            Connection(c.topic, c.msgtype, counts.get(c.id, 0), "ros1") for c in self.bag.connections.values()
        ]

    def _ids(self, topic: str, msgtype: str) -> set[int]:
        return {c.id for c in self.bag.connections.values() if c.topic == topic and c.msgtype == msgtype}

    def integrity_notes(self) -> list[str]:
        """Say where a chunk's chunk-info record disagrees with the index the chunk itself carries."""
        off: dict[str, int] = {}
        for _, listed, held in self.bag.mismatches:
            for conn in set(listed) | set(held):
                topic = (
                    self.bag.connections[conn].topic if conn in self.bag.connections else f"connection {conn}"
                )
                off[topic] = off.get(topic, 0) + held.get(conn, 0) - listed.get(conn, 0)
        scanned = [self.bag.scanned_note] if self.bag.scanned_note is not None else []
        return scanned + [
            f"WARNING: the chunk infos of the bag list {abs(n)} {'fewer' if n > 0 else 'more'} messages on "
            f"{topic} than its chunks' own indexes hold (a damaged index): the chunks' indexes were read"
            for topic, n in off.items()
            if n
        ]

    def messages(self, topic: str, msgtype: str) -> Messages:
        """Return the raw messages of one topic and type in log-time order."""
        return Messages.concat(list(self.blocks(topic, msgtype))).sorted_by_time()

    def blocks(self, topic: str, msgtype: str) -> Iterator[Messages]:
        """Yield the raw messages of one topic and type, chunk by chunk."""
        ids = self._ids(topic, msgtype)
        for chunk_pos, counts in self.bag.chunks:
            if ids & set(counts):
                block = self.bag.messages_of_chunk(chunk_pos, counts, ids)
                self.read += len(block)
                report(len(block))
                yield block

    def in_order(self, topic: str, msgtype: str) -> bool:
        """Return whether the chunks holding the topic, in file order, never overlap in time (chunk infos)."""
        ids = self._ids(topic, msgtype)
        spans = [span for (_, counts), span in zip(self.bag.chunks, self.bag.spans, strict=True)
                 if ids & set(counts)]  # fmt: skip
        return None not in spans and spans_in_order(s for s in spans if s is not None)

    def first_time(self, topic: str, msgtype: str) -> int:
        """Return the log time of the first message of a topic (from the first chunk that has it)."""
        ids = self._ids(topic, msgtype)
        for chunk_pos, counts in self.bag.chunks:
            if ids & set(counts):
                log = self.bag.messages_of_chunk(chunk_pos, counts, ids).log_ns
                return int(log.min()) if len(log) else NO_TIME
        return NO_TIME

    def close(self) -> None:
        """Release the file."""
        self.bag.close()
