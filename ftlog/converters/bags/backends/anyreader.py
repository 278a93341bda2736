"""Recordings that rosbags' AnyReader opens (unindexed ROS 1 bags, compressed ROS 2 bags): loaded on use."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.typesys import Stores, get_typestore

from ftlog.converters.bags.layout import Messages
from ftlog.converters.bags.recordings import NO_TIME, OneEncoding
from ftlog.converters.bags.streams import Connection
from ftlog.converters.bags.typebook import TypeBook
from ftlog.core.progress import report

REPORT_EVERY = 10_000  # messages between progress reports of the message-by-message reader


class _FileTypesReader(AnyReader):
    """rosbags' AnyReader with the type store left to ftlog: its connections, not its definitions.

    AnyReader registers every definition of a file into one store when it opens, and fails the
    whole file when one of them cannot be parsed or clashes; ftlog keeps them per type instead
    (TypeBook), so here the store is only what the readers need to open.
    """

    def _open(self) -> None:
        assert self.stack is not None
        for reader in self.readers:
            self.stack.enter_context(reader)
        self.connections = [c for reader in self.readers for c in reader.connections]
        self.typestore = get_typestore(Stores.EMPTY)


class RosbagsRecording(OneEncoding):
    """Any file rosbags' AnyReader opens: ROS 1 bags, ROS 2 bags, ROS MCAP files."""

    def __init__(self, path: Path) -> None:
        self.reader = _FileTypesReader([path], default_typestore=get_typestore(Stores.LATEST))
        self.reader.open()
        self.read = 0
        first = self.reader.connections[0] if self.reader.connections else None
        self.encoding = (
            "ros1" if first is not None and type(first.ext).__name__ == "ConnectionExtRosbag1" else "cdr"
        )
        self.types = TypeBook(Stores.ROS1_NOETIC if self.encoding == "ros1" else Stores.LATEST)
        for connection in self.reader.connections:
            fmt = connection.msgdef.format
            text = connection.msgdef.data if fmt != MessageDefinitionFormat.NONE else ""
            self.types.add(connection.msgtype, text, "idl" if fmt == MessageDefinitionFormat.IDL else "msg")
        self.connections = [
            Connection(c.topic, c.msgtype, c.msgcount, self.encoding) for c in self.reader.connections
        ]

    def _of(self, topic: str, msgtype: str) -> list[Any]:
        return [c for c in self.reader.connections if c.topic == topic and c.msgtype == msgtype]

    def messages(self, topic: str, msgtype: str) -> Messages:
        """Return the raw messages of one topic and type in log-time order."""
        raws: list[bytes] = []
        times: list[int] = []
        for _, timestamp, raw in self.reader.messages(connections=self._of(topic, msgtype)):
            raws.append(raw)
            times.append(timestamp)
            self.read += 1
            if self.read % REPORT_EVERY == 0:
                report(REPORT_EVERY)
        return Messages.from_list(raws, np.array(times, dtype=np.int64))

    def blocks(self, topic: str, msgtype: str) -> Iterator[Messages]:
        """Yield the raw messages of one topic and type (one block: rosbags reads message by message)."""
        yield self.messages(topic, msgtype)

    def in_order(self, topic: str, msgtype: str) -> bool:  # noqa: ARG002 - one block, merged by time
        """Return True: rosbags yields the messages in time order, as one block."""
        return True

    def first_time(self, topic: str, msgtype: str) -> int:
        """Return the log time of the first message of a topic."""
        firsts = [
            next((t for _, t, _ in self.reader.messages(connections=[c])), NO_TIME)
            for c in self._of(topic, msgtype)
        ]
        return min(firsts, default=NO_TIME)

    def close(self) -> None:
        """Release the file."""
        self.reader.close()


__all__ = ["RosbagsRecording"]
