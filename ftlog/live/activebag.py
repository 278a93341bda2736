"""A ROS 1 bag followed while `rosbag record` writes it (`NAME.bag.active`, no index yet), record by record.

The recorder writes each chunk once it is full, then its index data; at the end it writes the
connection and chunk-info records and renames the file to NAME.bag. The follower reads whole
records as they land (a chunk's connections and messages inside it) and ends at the first
chunk-info record, or when the file was renamed and nothing more comes.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from rosbags.typesys.msg import normalize_msgtype

from ftlog.converters.bags.backends.inflate import inflate
from ftlog.converters.bags.backends.ros1 import record_fields
from ftlog.errors import FormatError
from ftlog.live.decode import Decoder
from ftlog.live.following import MOST_PER_BATCH, POLL_SECONDS, Following
from ftlog.live.samples import Batch, batch_of

VERSION = b"#ROSBAG V2.0\n"
OP_MESSAGE, OP_CHUNK, OP_CONNECTION, OP_CHUNK_INFO = 0x02, 0x05, 0x07, 0x06
_U32 = struct.Struct("<I")


class ActiveBagFollower(Following):
    """Follow a ROS 1 bag being recorded."""

    def __init__(self, path: Path, **kwargs: Any) -> None:  # noqa: ANN401 - Following's
        super().__init__(path, **kwargs)
        self.decoder = Decoder()
        self.connections: dict[int, tuple[str, str, bool]] = {}  # conn -> (topic, msgtype, followed)
        self.closed = False

    def batches(self) -> Iterator[Batch]:
        """Yield the followed topic's samples as each chunk lands."""
        with self.path.open("rb") as stream:
            buffer, at, heard = bytearray(), 0, time.monotonic()
            while not self._stop.is_set() and not self.closed:
                more = stream.read(1 << 20)
                if more:
                    buffer += more
                    heard = time.monotonic()
                if at == 0 and len(buffer) >= len(VERSION):
                    if bytes(buffer[: len(VERSION)]) != VERSION:
                        raise FormatError(
                            f"{self.path}: not a ROS 1 bag (no '#ROSBAG V2.0' line at its start)"
                        )
                    at = len(VERSION)
                stamps: list[int] = []
                rows: list[tuple[float, ...]] = []
                while at and len(rows) < MOST_PER_BATCH and not self.closed:
                    record = _record(buffer, at)
                    if record is None:
                        break  # the rest has not landed yet
                    fields, data, at = record
                    self._take(fields, data, stamps, rows)
                if rows:
                    yield batch_of(stamps, rows)
                elif not more:
                    if not self.path.exists() or self._idle_out(heard):
                        break  # renamed to .bag, or nothing written for --idle s
                    time.sleep(POLL_SECONDS)
        if not self.closed and not self._stop.is_set():
            self.tally.note(
                f"{self.path}: no chunk info at its end: the recorder did not close it (or was killed)"
            )

    def _take(
        self, fields: dict[str, bytes], data: bytes, stamps: list[int], rows: list[tuple[float, ...]]
    ) -> None:
        op = fields.get("op", b"\x00")[0]
        if op == OP_CHUNK:
            size = _U32.unpack(fields.get("size", b"\x00\x00\x00\x00"))[0]
            compression = fields.get("compression", b"none").decode()
            inner = inflate(compression, data, size, f"{self.path}: chunk")
            at = 0
            while (record := _record(inner, at)) is not None:
                inner_fields, inner_data, at = record
                self._take(inner_fields, inner_data, stamps, rows)
        elif op == OP_CONNECTION:
            conn = _U32.unpack(fields["conn"])[0]
            if conn not in self.connections:
                info = record_fields(data)
                msgtype = normalize_msgtype(info["type"].decode())
                self.decoder.add(msgtype, info.get("message_definition", b"").decode(), "ros1")
                topic = fields["topic"].decode()
                self.connections[conn] = (
                    topic,
                    msgtype,
                    self._choose(topic, self.decoder.carries_wrench(msgtype)),
                )
        elif op == OP_MESSAGE:
            self.tally.read += 1
            known = self.connections.get(_U32.unpack(fields["conn"])[0])
            if known is None or not known[2]:
                topic = known[0] if known else "a connection not defined"
                self.tally.other[topic] = self.tally.other.get(topic, 0) + 1
                return
            sec, nsec = struct.unpack("<II", fields["time"])
            sample = self.decoder.decode(known[1], data, sec * 1_000_000_000 + nsec)
            if sample is None:
                self.tally.malformed += 1
                return
            stamps.append(sample[0])
            rows.append(sample[1])
        elif op == OP_CHUNK_INFO:
            self.closed = True


def _record(buffer: bytes | bytearray | memoryview, at: int) -> tuple[dict[str, bytes], bytes, int] | None:
    """Return one whole record at `at` (its header fields, its data, where the next starts), or None."""
    if at + 4 > len(buffer):
        return None
    head = _U32.unpack_from(buffer, at)[0]
    if at + 8 + head > len(buffer):
        return None
    size = _U32.unpack_from(buffer, at + 4 + head)[0]
    end = at + 8 + head + size
    if end > len(buffer):
        return None
    return record_fields(bytes(buffer[at + 4 : at + 4 + head])), bytes(buffer[at + 8 + head : end]), end


__all__ = ["ActiveBagFollower"]
