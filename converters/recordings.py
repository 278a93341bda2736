"""Open recordings behind one small interface: rosbags' AnyReader, or the bulk ROS 1 reader."""

from __future__ import annotations

import sqlite3
from collections import Counter
from collections.abc import Callable, Iterator
from operator import itemgetter
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from rosbags.typesys import Stores

from ftlog.progress import report

from .bagstreams import Connection
from .msglayout import Leaf, Messages, leaves, spans_in_order
from .ros1bulk import Bag1, BulkUnavailable
from .typebook import TypeBook

Array = np.ndarray[Any, Any]
NO_TIME = 2**63 - 1


def _blob(value: object) -> bytes:
    """Return a message row's data; a damaged row (NULL, text) gives no bytes, counted as undecodable."""
    return bytes(value) if isinstance(value, bytes | bytearray | memoryview) else b""


def _stamp(value: object) -> int:
    """Return a message row's log time; a damaged one (NULL, text) is 0."""
    return int(value) if isinstance(value, int) else 0


def _packed(rows: list[Any], at: int) -> Messages:
    """Pack query rows whose log time and data are columns `at` and `at + 1`."""
    try:  # columns picked in C, no Python call per row
        stamps = np.fromiter(map(itemgetter(at), rows), dtype=np.int64, count=len(rows))
        return Messages.from_list(list(map(itemgetter(at + 1), rows)), stamps)
    except (TypeError, ValueError, OverflowError):  # a damaged row (NULL, text): the careful way
        times = np.fromiter((_stamp(row[at]) for row in rows), dtype=np.int64, count=len(rows))
        return Messages.from_list([_blob(row[at + 1]) for row in rows], times)


def topic_messages(db: sqlite3.Connection, topic_id: int) -> Messages:
    """Return the messages of one topic of a ROS 2 sqlite3 file, with one query."""
    query = "SELECT timestamp, data FROM messages WHERE topic_id = ? ORDER BY timestamp"
    return _packed(db.execute(query, (topic_id,)).fetchall(), 0)


PAGE = 1 << 16  # messages per query when a topic is read a block at a time
LATE = (
    "SELECT COUNT(*) FROM (SELECT timestamp < MAX(timestamp) OVER (ORDER BY id ROWS BETWEEN UNBOUNDED "
    "PRECEDING AND 1 PRECEDING) AS late FROM messages WHERE topic_id = ?) WHERE late"
)


def topic_pages(db: sqlite3.Connection, topic_id: int) -> Iterator[Messages]:
    """Yield the messages of one topic of a ROS 2 sqlite3 file in storage order, PAGE row ids per query.

    Pages are ranges of the table's row ids (its primary key: no sort, no id fetched per row).
    """
    first, last = db.execute("SELECT MIN(id), MAX(id) FROM messages").fetchone()
    if not isinstance(first, int) or not isinstance(last, int):
        return
    query = "SELECT timestamp, data FROM messages WHERE id >= ? AND id < ? AND topic_id = ? ORDER BY id"
    for start in range(first, last + 1, PAGE):
        rows = db.execute(query, (start, start + PAGE, topic_id)).fetchall()
        if rows:
            yield _packed(rows, 0)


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


class _OneEncoding:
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


class Ros1BulkRecording(_OneEncoding):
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
        return [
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


class Db3Recording(_OneEncoding):
    """ROS 2 .db3 files (a bag folder's, or a bare one) read from their own tables, without rosbags.

    Topics and types come from each file's `topics` table, definitions from `message_definitions`
    where the file has one (rosbags' built-in store otherwise), messages from one query per topic.
    """

    encoding = "cdr"

    def __init__(self, paths: Path | list[Path], counts: dict[str, int] | None = None) -> None:
        """Open the files; `counts` (messages per topic, from a bag's metadata) is what the index claims."""
        self.paths = [paths] if isinstance(paths, Path) else list(paths)
        self.read = 0
        self.types = TypeBook(Stores.LATEST)
        self.dbs: list[sqlite3.Connection] = []
        self._ids: dict[tuple[str, str], list[tuple[sqlite3.Connection, int]]] = {}
        totals: dict[tuple[str, str], int] = {}
        try:
            for path in self.paths:
                db = sqlite3.connect(f"file:{path}?mode=ro&immutable=1", uri=True)
                self.dbs.append(db)
                self._add(path, db, totals)
        except BaseException:
            self.close()
            raise
        claimed = counts or {}
        types_of = Counter(topic for topic, _ in self._ids)  # a topic of one type: the metadata's count
        self.connections = [
            Connection(
                topic,
                msgtype,
                claimed.get(topic, totals[key]) if types_of[topic] == 1 else totals[key],
                "cdr",
            )
            for key in self._ids
            for topic, msgtype in [key]
        ]

    def _add(self, path: Path, db: sqlite3.Connection, totals: dict[tuple[str, str], int]) -> None:
        tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not {"topics", "messages"} <= tables:
            raise BulkUnavailable(f"{path}: an SQLite file without the topics and messages of a ROS 2 bag")
        if "message_definitions" in tables:
            query = "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
            for msgtype, encoding, text in db.execute(query):
                self.types.add(str(msgtype), str(text), "idl" if "idl" in str(encoding) else "msg")
        counts = dict(db.execute("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id").fetchall())
        for topic_id, name, msgtype in db.execute("SELECT id, name, type FROM topics"):
            key = (str(name), str(msgtype))
            self._ids.setdefault(key, []).append((db, int(topic_id)))
            totals[key] = totals.get(key, 0) + int(counts.get(topic_id, 0))
            self.types.add(str(msgtype), "")

    def messages(self, topic: str, msgtype: str) -> Messages:
        """Return the raw messages of one topic and type in log-time order."""
        parts = [topic_messages(db, topic_id) for db, topic_id in self._ids.get((topic, msgtype), [])]
        messages = Messages.concat(parts).sorted_by_time()
        self.read += len(messages)
        report(len(messages))
        return messages

    def blocks(self, topic: str, msgtype: str) -> Iterator[Messages]:
        """Yield the raw messages of one topic and type, PAGE at a time in storage order, file by file."""
        for db, topic_id in self._ids.get((topic, msgtype), []):
            for page in topic_pages(db, topic_id):
                self.read += len(page)
                report(len(page))
                yield page

    def in_order(self, topic: str, msgtype: str) -> bool:
        """Return whether the topic's messages are stored in log-time order (one query over its times)."""
        spans = []
        for db, topic_id in self._ids.get((topic, msgtype), []):
            if db.execute(LATE, (topic_id,)).fetchone()[0]:
                return False
            query = "SELECT MIN(timestamp), MAX(timestamp) FROM messages WHERE topic_id = ?"
            first, last = db.execute(query, (topic_id,)).fetchone()
            if isinstance(first, int) and isinstance(last, int):
                spans.append((first, last))
        return spans_in_order(spans)

    def first_time(self, topic: str, msgtype: str) -> int:
        """Return the log time of the first message of a topic."""
        found = [db.execute("SELECT MIN(timestamp) FROM messages WHERE topic_id = ?", (i,)).fetchone()[0]
                 for db, i in self._ids.get((topic, msgtype), [])]  # fmt: skip
        return min((int(f) for f in found if f is not None), default=NO_TIME)

    def close(self) -> None:
        """Release the files."""
        for db in self.dbs:
            db.close()
