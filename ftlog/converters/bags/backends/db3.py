"""ROS 2 sqlite3 files read from their own tables: the messages table's pages, or sqlite3's queries."""

from __future__ import annotations

import os
import sqlite3
import urllib.parse
from collections import Counter
from collections.abc import Iterator
from operator import itemgetter
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.typesys import Stores

from ftlog.converters.bags.layout import Messages, spans_in_order
from ftlog.converters.bags.recordings import NO_TIME, OneEncoding
from ftlog.converters.bags.streams import Connection
from ftlog.converters.bags.typebook import TypeBook
from ftlog.core.progress import report

from .ros1 import BulkUnavailable
from .sqlitepages import MessageTable, PagesUnavailable, Rows, TopicStats, topic_stats

Array = np.ndarray[Any, Any]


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


def sqlite_uri(path: Path) -> str:
    """Return the read-only URI of an SQLite file: the path's bytes escaped (a '#', '?' or '%' in a name).

    A file with rows in its write-ahead log (a recorder killed before its checkpoint, or one still
    writing) is read with its log; `immutable` would read the file alone, without those rows.
    """
    wal = Path(f"{path}-wal")
    log = wal.exists() and wal.stat().st_size > 0
    return f"file:{urllib.parse.quote(os.fsencode(path.resolve()))}?mode=ro" + ("" if log else "&immutable=1")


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
    """Yield the messages of one topic of a ROS 2 sqlite3 file in storage order, PAGE rows per query.

    Each query goes on from the last row id of the one before (the table's primary key: no sort),
    so row ids far apart cost nothing.
    """
    query = "SELECT id, timestamp, data FROM messages WHERE id > ? AND topic_id = ? ORDER BY id LIMIT ?"
    after = -(2**63)
    while rows := db.execute(query, (after, topic_id, PAGE)).fetchall():
        after = rows[-1][0]
        yield _packed(rows, 1)
        if len(rows) < PAGE:
            return


def _with_overflow(db: sqlite3.Connection, rows: Rows, picked: Array) -> Messages:
    """Return the picked rows of a block; those whose bytes overflow their page are read by row id."""
    starts, lengths = rows.starts[picked].tolist(), rows.lengths[picked].tolist()
    raws = [
        rows.buffer[start : start + length].tobytes() for start, length in zip(starts, lengths, strict=True)
    ]
    spilled = np.flatnonzero(rows.overflow[picked]) if rows.overflow is not None else np.zeros(0, np.int64)
    query = "SELECT data FROM messages WHERE id = ?"
    for k, rowid in zip(spilled.tolist(), rows.rowid[picked][spilled].tolist(), strict=True):
        found = db.execute(query, (rowid,)).fetchone()  # a row of a page or more: one query costs little
        raws[k] = _blob(found[0]) if found else b""
    return Messages.from_list(raws, rows.log_ns[picked])


class Db3Recording(OneEncoding):
    """ROS 2 .db3 files (a bag folder's, or a bare one) read from their own tables, without rosbags.

    Topics and types come from each file's `topics` table, definitions from `message_definitions`
    where the file has one (rosbags' built-in store otherwise). Messages are read from the
    `messages` table's pages in bulk (sqlitepages), or with sqlite3 queries where the pages are
    not in the shape that reader decodes.
    """

    encoding = "cdr"

    def __init__(self, paths: Path | list[Path], counts: dict[str, int] | None = None) -> None:
        """Open the files; `counts` (messages per topic, from a bag's metadata) is what the index claims."""
        self.paths = [paths] if isinstance(paths, Path) else list(paths)
        self.read = 0
        self.types = TypeBook(Stores.LATEST)
        self.dbs: list[sqlite3.Connection] = []
        self._ids: dict[tuple[str, str], list[tuple[sqlite3.Connection, int]]] = {}
        self._tables: dict[int, MessageTable | None] = {}  # by id(db)
        self._stats: dict[int, dict[int, TopicStats]] = {}
        claimed = counts or {}
        try:
            for path in self.paths:
                db = sqlite3.connect(sqlite_uri(path), uri=True)
                self.dbs.append(db)
                self._add(path, db)
        except BaseException:
            self.close()
            raise
        types_of = Counter(topic for topic, _ in self._ids)  # a topic of one type: the metadata's count
        needed = any(types_of[topic] > 1 or topic not in claimed for topic, _ in self._ids)
        totals = self._totals() if needed else {}
        self.connections = [
            Connection(
                topic,
                msgtype,
                claimed[topic] if types_of[topic] == 1 and topic in claimed else totals[key],
                "cdr",
            )
            for key in self._ids
            for topic, msgtype in [key]
        ]

    def _add(self, path: Path, db: sqlite3.Connection) -> None:
        tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not {"topics", "messages"} <= tables:
            raise BulkUnavailable(f"{path}: an SQLite file without the topics and messages of a ROS 2 bag")
        if "message_definitions" in tables:
            query = "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions"
            for msgtype, encoding, text in db.execute(query):
                self.types.add(str(msgtype), str(text), "idl" if "idl" in str(encoding) else "msg")
        for topic_id, name, msgtype in db.execute("SELECT id, name, type FROM topics"):
            if not isinstance(topic_id, int) or not isinstance(name, str) or not isinstance(msgtype, str):
                said = f"id {topic_id!r}, name {name!r}"
                raise BulkUnavailable(f"{path}: a topic row of the bag is damaged ({said})")
            key = (str(name), str(msgtype))
            self._ids.setdefault(key, []).append((db, int(topic_id)))
            self.types.add(str(msgtype), "")
        try:
            self._tables[id(db)] = MessageTable.open(path, db)
        except PagesUnavailable:
            self._tables[id(db)] = None

    def _stats_of(self, db: sqlite3.Connection) -> dict[int, TopicStats] | None:
        """Return a file's per-topic counts, spans and order, one pass over its pages (None: no pages)."""
        key = id(db)
        table = self._tables.get(key)
        if key not in self._stats and table is not None:
            try:
                self._stats[key] = topic_stats(table)
            except PagesUnavailable:
                self._tables[key] = None
        return self._stats.get(key)

    def _totals(self) -> dict[tuple[str, str], int]:
        """Count every topic's messages in the files (what a bag without metadata says of itself)."""
        counts: dict[int, dict[int, int]] = {}
        for db in self.dbs:
            stats = self._stats_of(db)
            if stats is not None:
                counts[id(db)] = {topic_id: entry.count for topic_id, entry in stats.items()}
            else:
                query = "SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id"
                counts[id(db)] = dict(db.execute(query).fetchall())
        return {key: sum(int(counts[id(db)].get(i, 0)) for db, i in ids) for key, ids in self._ids.items()}

    def _pages(self, db: sqlite3.Connection, topic_id: int) -> Iterator[Messages]:
        """Yield one topic's messages from the table's pages, a block at a time, in storage order.

        A page found damaged before the first block falls back to sqlite3's queries; after it,
        the file is damaged (the leaf pages' row counts matched SQLite's when it was opened).
        """
        table = self._tables[id(db)]
        assert table is not None
        given = False
        try:
            for rows in table.blocks():
                picked = rows.topic == topic_id
                if not picked.any():
                    continue
                if rows.overflow is not None and np.any(rows.overflow & picked):
                    block = _with_overflow(db, rows, picked)
                elif picked.all():
                    block = Messages.gathered(rows.buffer, rows.starts, rows.lengths, rows.log_ns)
                else:
                    block = Messages.gathered(
                        rows.buffer, rows.starts[picked], rows.lengths[picked], rows.log_ns[picked]
                    )
                given = True
                yield block
        except PagesUnavailable as error:
            if given:
                raise sqlite3.DatabaseError(f"the messages table's pages are damaged: {error}") from None
            self._tables[id(db)] = None
            yield from topic_pages(db, topic_id)

    def _reader(self, db: sqlite3.Connection, topic_id: int) -> Iterator[Messages]:
        """Yield one topic's messages of one file a block at a time: from its pages, or by queries."""
        if self._tables.get(id(db)) is not None:
            return self._pages(db, topic_id)
        return topic_pages(db, topic_id)

    def messages(self, topic: str, msgtype: str) -> Messages:
        """Return the raw messages of one topic and type in log-time order."""
        parts = []
        for db, topic_id in self._ids.get((topic, msgtype), []):
            if self._tables.get(id(db)) is not None:
                parts.append(Messages.concat(list(self._pages(db, topic_id))))
            else:
                parts.append(topic_messages(db, topic_id))
        messages = Messages.concat(parts).sorted_by_time()
        self.read += len(messages)
        report(len(messages))
        return messages

    def blocks(self, topic: str, msgtype: str) -> Iterator[Messages]:
        """Yield the raw messages of one topic and type a block at a time in storage order, file by file."""
        for db, topic_id in self._ids.get((topic, msgtype), []):
            for page in self._reader(db, topic_id):
                self.read += len(page)
                report(len(page))
                yield page

    def in_order(self, topic: str, msgtype: str) -> bool:
        """Return whether the topic's messages are stored in log-time order (one pass over its times)."""
        spans = []
        for db, topic_id in self._ids.get((topic, msgtype), []):
            stats = self._stats_of(db)
            if stats is not None:
                entry = stats.get(topic_id)
                if entry is None:
                    continue
                if entry.late:
                    return False
                spans.append((entry.first, entry.last))
                continue
            if db.execute(LATE, (topic_id,)).fetchone()[0]:
                return False
            query = "SELECT MIN(timestamp), MAX(timestamp) FROM messages WHERE topic_id = ?"
            first, last = db.execute(query, (topic_id,)).fetchone()
            if isinstance(first, int) and isinstance(last, int):
                spans.append((first, last))
        return spans_in_order(spans)

    def first_time(self, topic: str, msgtype: str) -> int:
        """Return the log time of the first message of a topic."""
        found: list[int] = []
        for db, topic_id in self._ids.get((topic, msgtype), []):
            stats = self._stats_of(db)
            if stats is not None:
                if topic_id in stats:
                    found.append(stats[topic_id].first)
                continue
            query = "SELECT MIN(timestamp) FROM messages WHERE topic_id = ?"
            first = db.execute(query, (topic_id,)).fetchone()[0]
            if isinstance(first, int):
                found.append(first)
        return min(found, default=NO_TIME)

    def close(self) -> None:
        """Release the files."""
        for db in self.dbs:
            db.close()
