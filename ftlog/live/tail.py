"""Recordings followed while they are written: MCAP files, ROS 2 bag folders (MCAP or sqlite3), CSV files.

Each follower reads what has landed, waits for more, and ends when the writer closes the
recording (an MCAP footer, a bag's metadata.yaml), after `idle` s without growth when given,
or on a stop. Records cut off by a writer killed mid-way are left for the next read.
"""

from __future__ import annotations

import sqlite3
import struct
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ftlog.converters.bags.backends.inflate import inflate
from ftlog.converters.options import ReadOptions
from ftlog.errors import FormatError, OptionsError
from ftlog.live.activebag import ActiveBagFollower
from ftlog.live.decode import Decoder
from ftlog.live.following import MOST_PER_BATCH, POLL_SECONDS, Following
from ftlog.live.samples import Batch, batch_of

MAGIC = b"\x89MCAP0\r\n"
OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x02, 0x03, 0x04, 0x05, 0x06
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
_MESSAGE = struct.Struct("<HIQQ")


class McapFollower(Following):
    """Follow an MCAP file as it is written, chunked or not, record by record."""

    def __init__(self, path: Path, **kwargs: Any) -> None:  # noqa: ANN401 - Following's
        super().__init__(path, **kwargs)
        self.decoder = Decoder()
        self.schemas: dict[int, tuple[str, str]] = {}  # id -> (name, encoding)
        self.channels: dict[int, tuple[str, str, bool]] = {}  # id -> (topic, msgtype, followed)
        self.closed = False

    def batches(self) -> Iterator[Batch]:
        """Yield the followed topic's samples as their records land."""
        with self.path.open("rb") as stream:
            yield from self._follow(stream)
        if not self.closed and not self._stop.is_set():
            self.tally.note(f"{self.path}: no footer: the writer has not closed it (or was killed)")

    def _follow(self, stream: Any) -> Iterator[Batch]:  # noqa: ANN401 - a binary file
        buffer = bytearray()
        at, started, heard = 0, False, time.monotonic()
        while not self._stop.is_set() and not self.closed:
            more = stream.read(1 << 20)
            if more:
                buffer += more
                heard = time.monotonic()
            if not started and len(buffer) >= len(MAGIC):
                if bytes(buffer[: len(MAGIC)]) != MAGIC:
                    raise FormatError(f"{self.path}: not an MCAP file (no MCAP magic at its start)")
                at, started = len(MAGIC), True
            stamps: list[int] = []
            rows: list[tuple[float, ...]] = []
            while started and at + 9 <= len(buffer) and len(rows) < MOST_PER_BATCH and not self.closed:
                op, length = buffer[at], _U64.unpack_from(buffer, at + 1)[0]
                if at + 9 + length > len(buffer):
                    break  # the rest of this record has not landed yet
                with memoryview(buffer) as view:
                    self._record(op, view[at + 9 : at + 9 + length], stamps, rows)
                at += 9 + length
            if at > 1 << 22:  # what was read goes: the buffer stays small however long the file
                del buffer[:at]
                at = 0
            if rows:
                yield batch_of(stamps, rows)
            elif not more:
                if self._idle_out(heard):
                    break
                time.sleep(POLL_SECONDS)

    def _record(self, op: int, body: memoryview, stamps: list[int], rows: list[tuple[float, ...]]) -> None:
        if op == OP_MESSAGE:
            channel, _seq, log, _pub = _MESSAGE.unpack_from(body)
            known = self.channels.get(channel)
            self.tally.read += 1
            if known is None:
                self.tally.malformed += 1
                self.tally.note(
                    f"{self.path}: messages of channel {channel}, which no Channel record defines"
                )
                return
            topic, msgtype, followed = known
            if not followed:
                self.tally.other[topic] = self.tally.other.get(topic, 0) + 1
                return
            sample = self.decoder.decode(msgtype, body[_MESSAGE.size :], log)
            if sample is None:
                self.tally.malformed += 1
                return
            stamps.append(sample[0])
            rows.append(sample[1])
        elif op == OP_CHUNK:
            self._chunk(body, stamps, rows)
        elif op == OP_SCHEMA:
            schema_id = _U16.unpack_from(body)[0]
            name, at = _text(body, 2)
            encoding, at = _text(body, at)
            size = _U32.unpack_from(body, at)[0]
            definition = bytes(body[at + 4 : at + 4 + size]).decode("utf-8", "replace")
            self.schemas[schema_id] = (name, encoding)
            self.decoder.add(name, definition, "ros1" if encoding == "ros1msg" else "cdr")
        elif op == OP_CHANNEL:
            channel, schema_id = struct.unpack_from("<HH", body)
            topic, at = _text(body, 4)
            name = self.schemas.get(schema_id, ("", ""))[0]
            if channel not in self.channels:
                self.channels[channel] = (topic, name, self._choose(topic, self.decoder.carries_wrench(name)))
        elif op == OP_FOOTER:  # the writer closed the file (its summary, if any, came before)
            self.closed = True

    def _chunk(self, body: memoryview, stamps: list[int], rows: list[tuple[float, ...]]) -> None:
        size = _U64.unpack_from(body, 16)[0]
        compression, at = _text(body, 28)
        length = _U64.unpack_from(body, at)[0]
        data = inflate(compression, bytes(body[at + 8 : at + 8 + length]), size, f"{self.path}: chunk")
        view, inner = memoryview(data), 0
        while inner + 9 <= len(view):
            op, record = view[inner], _U64.unpack_from(view, inner + 1)[0]
            self._record(op, view[inner + 9 : inner + 9 + record], stamps, rows)
            inner += 9 + record


def _text(body: memoryview, at: int) -> tuple[str, int]:
    size = _U32.unpack_from(body, at)[0]
    return bytes(body[at + 4 : at + 4 + size]).decode("utf-8", "replace"), at + 4 + size


class BagFolderFollower(Following):
    """Follow a ROS 2 bag folder being recorded: its MCAP files in turn, or its sqlite3 file in WAL mode.

    The recording is closed when its metadata.yaml is there (rosbag2 writes it at the end) and
    the last file has been read to its end.
    """

    def batches(self) -> Iterator[Batch]:
        """Yield the samples of each storage file as they land."""
        heard = time.monotonic()
        while not self._stop.is_set():
            files = sorted(self.path.glob("*.mcap")) or sorted(self.path.glob("*.db3"))
            if files:
                break
            if self._idle_out(heard):
                return
            time.sleep(0.05)
        if files[0].suffix == ".db3":
            yield from self._sqlite(files[0])
            return
        done: set[Path] = set()
        while not self._stop.is_set():
            todo = [f for f in sorted(self.path.glob("*.mcap"), key=_split_index) if f not in done]
            if not todo:
                if (self.path / "metadata.yaml").exists():
                    return
                if self._idle_out(heard):
                    return
                time.sleep(0.05)
                continue
            part = McapFollower(todo[0], topic=self.followed or self.topic, idle=self.idle)
            part.tally = self.tally
            part._stop = self._stop  # noqa: SLF001 - the same stop for every part
            yield from part.batches()
            self.followed = part.followed
            done.add(todo[0])
            heard = time.monotonic()

    def _sqlite(self, path: Path) -> Iterator[Batch]:
        """Poll a rosbag2 sqlite3 file's messages table by row id (it is read, never locked)."""
        decoder = Decoder()
        last, heard = 0, time.monotonic()
        topics: dict[int, tuple[str, str, bool]] = {}
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5)
        try:
            while not self._stop.is_set():
                try:
                    rows = db.execute(
                        "SELECT id, topic_id, timestamp, data FROM messages WHERE id > ? ORDER BY id LIMIT ?",
                        (last, MOST_PER_BATCH),
                    ).fetchall()
                except sqlite3.OperationalError as exc:  # the writer has not made its tables yet
                    if "no such table" not in str(exc):
                        raise FormatError(f"{path}: {exc}") from None
                    rows = []
                if any(r[1] not in topics for r in rows):
                    self._topics(db, decoder, topics)
                stamps: list[int] = []
                values: list[tuple[float, ...]] = []
                for row_id, topic_id, log, data in rows:
                    last = row_id
                    self.tally.read += 1
                    topic, msgtype, followed = topics.get(topic_id, (f"topic {topic_id}", "", False))
                    if not followed:
                        self.tally.other[topic] = self.tally.other.get(topic, 0) + 1
                        continue
                    sample = decoder.decode(msgtype, data, log)
                    if sample is None:
                        self.tally.malformed += 1
                        continue
                    stamps.append(sample[0])
                    values.append(sample[1])
                if values:
                    yield batch_of(stamps, values)
                if rows:
                    heard = time.monotonic()
                    continue
                if (self.path / "metadata.yaml").exists() or self._idle_out(heard):
                    return
                time.sleep(0.02)
        finally:
            db.close()

    def _topics(
        self, db: sqlite3.Connection, decoder: Decoder, topics: dict[int, tuple[str, str, bool]]
    ) -> None:
        """Read the topics table (and the message definitions, where the bag has them)."""
        definitions: dict[str, str] = {}
        try:
            query = "SELECT topic_type, encoded_message_definition FROM message_definitions"
            definitions = dict(db.execute(query).fetchall())
        except sqlite3.OperationalError:  # bags before rosbag2's schema 4: the built-in types
            pass
        for topic_id, name, msgtype in db.execute("SELECT id, name, type FROM topics"):
            if topic_id in topics:
                continue
            decoder.add(msgtype, definitions.get(msgtype, ""), "cdr")
            topics[topic_id] = (name, msgtype, self._choose(name, decoder.carries_wrench(msgtype)))


def _split_index(path: Path) -> tuple[int, str]:
    """Return the order of a bag's split files (name_0.mcap, name_1.mcap and on)."""
    tail = path.stem.rpartition("_")[2]
    return (int(tail) if tail.isdigit() else -1, path.name)


class CsvFollower(Following):
    """Follow a CSV file being appended to: each batch of complete new lines read by ftlog's CSV converter.

    The converter reads the header (and preamble), the file's first data row and the new lines,
    so that columns, units and times are those `ftlog convert` gives the finished file.
    """

    def __init__(self, path: Path, *, options: ReadOptions | None = None, **kwargs: Any) -> None:  # noqa: ANN401
        super().__init__(path, **kwargs)
        self.options = options or ReadOptions()

    def batches(self) -> Iterator[Batch]:
        """Yield the samples of the lines appended since the last read."""
        from ftlog.converters.csv.reader import converter  # noqa: PLC0415
        from ftlog.converters.csv.sniff import sniff  # noqa: PLC0415

        heard = time.monotonic()
        head: bytes | None = None  # the lines before the data, and the first data line
        offset = 0  # where the lines not read yet start
        first_done = False
        with tempfile.TemporaryDirectory(prefix="ftlog-follow-") as scratch, self.path.open("rb") as stream:
            part = Path(scratch) / ("part" + (self.path.suffix or ".csv"))
            while not self._stop.is_set():
                stream.seek(offset)
                landed = stream.read()
                complete = landed[: landed.rfind(b"\n") + 1]
                if head is None and complete.count(b"\n") >= 3:
                    sniffed = sniff(self.path)
                    lines = complete.splitlines(keepends=True)
                    head = b"".join(lines[: sniffed.data_line + 1])
                    offset = len(head)
                    complete = b"".join(lines[sniffed.data_line + 1 :])
                if head is None or not complete:
                    if self._idle_out(heard):
                        return
                    time.sleep(0.02)
                    continue
                heard = time.monotonic()
                part.write_bytes(head + complete)
                trials = list(converter.read(part, self.options))
                offset += len(complete)
                for trial in trials:
                    for note in trial.meta.source.notes:
                        self.tally.note(str(note).replace(str(part), str(self.path)))
                    rows = slice(0 if not first_done else 1, None)
                    first_done = True
                    stamps = (
                        trial["stamp_ns"][rows]
                        if "stamp_ns" in trial
                        else (trial["t"][rows] * 1e9).round().astype("int64")
                    )
                    self.tally.read += len(stamps)
                    if len(stamps):
                        yield Batch(stamp=stamps, wrench=trial.wrench[rows], landed=time.time())


Follower = McapFollower | BagFolderFollower | CsvFollower | ActiveBagFollower


def follower(
    path: Path, *, topic: str | None = None, idle: float | None = None, options: ReadOptions | None = None
) -> Follower:
    """Return the follower of a recording being written, by what it is."""
    if path.is_dir():
        return BagFolderFollower(path, topic=topic, idle=idle)
    if path.suffix == ".mcap":
        return McapFollower(path, topic=topic, idle=idle)
    if path.name.endswith((".bag.active", ".bag")):
        return ActiveBagFollower(path, topic=topic, idle=idle)
    if path.suffix in (".csv", ".tsv", ".txt"):
        return CsvFollower(path, topic=topic, idle=idle, options=options)
    raise OptionsError(
        f"--follow {path}: follows an .mcap file, a ROS 2 bag folder (MCAP or sqlite3), a ROS 1 "
        ".bag.active or a .csv file"
    )


__all__ = ["BagFolderFollower", "CsvFollower", "Follower", "McapFollower", "follower"]
