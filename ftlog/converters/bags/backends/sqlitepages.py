"""Read a ROS 2 bag's `messages` table straight from the SQLite file's pages, with numpy, in bulk.

Python's sqlite3 module makes a tuple and a bytes object per row (0.6 s per million messages);
the table's b-tree leaf pages hold the same rows as plain bytes. This reader walks the b-tree
from the table's root page (SQLite's file format, sqlite.org/fileformat2.html), reads its leaf
pages a block at a time and decodes every cell of a block at once: the varints, the record
header, the topic id, the log time and where the message bytes lie. Anything it does not expect
(an overflowing row, a NULL or text value, a page that is not of the table, a count that differs
from SQLite's own) raises `PagesUnavailable`, and the caller takes sqlite3's path instead.
"""

from __future__ import annotations

import os
import re
import sqlite3
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .gathers import strided

Array = np.ndarray[Any, Any]

MAGIC = b"SQLite format 3\x00"
LEAF, INTERIOR = 0x0D, 0x05  # table b-tree page types
COLUMNS = ("id", "topic_id", "timestamp", "data")  # rosbag2's messages table, in this order
BLOCK_BYTES = 8 << 20  # leaf pages read and decoded at once
MAX_DEPTH = 32


class PagesUnavailable(Exception):  # noqa: N818 - a signal to take sqlite3's path, not an error
    """The file is valid for SQLite but not in the shape this reader decodes."""


@dataclass
class Rows:
    """The rows of a block of leaf pages: message bytes stay in `buffer`, located by starts/lengths."""

    buffer: Array  # uint8, the block's pages back to back
    topic: Array  # int64 topic ids
    log_ns: Array  # int64
    starts: Array  # int64 offsets into buffer
    lengths: Array  # int64
    overflow: Array | None  # bool: the row's bytes go on past its page (read them by row id); None: none
    rowid: Array  # int64


@dataclass
class TopicStats:
    """What one pass over the table says of a topic."""

    count: int = 0
    first: int = 2**63 - 1
    last: int = -(2**63)
    late: bool = False  # a message logged before one stored ahead of it


def _columns_of(sql: str) -> tuple[str, ...]:
    """Return the column names of a CREATE TABLE statement (the first word of each definition)."""
    body = sql[sql.index("(") + 1 : sql.rindex(")")]
    return tuple(part.split()[0].strip('"`[]').lower() for part in body.split(",") if part.strip())


def varints(buffer: Array, at: Array) -> tuple[Array, Array]:
    """Decode the SQLite varints that start at offsets `at`; return their values and lengths.

    A table's varints are one to three bytes (a row's size, its id, a blob's type): those are
    decoded from one four-byte read each; longer ones byte by byte.
    """
    word = strided(buffer, ">u4")[at].astype(np.int64)
    b0 = word >> 24
    c0 = b0 >= 0x80
    if not c0.any():
        return b0, np.ones(len(at), np.int64)
    b1, b2 = (word >> 16) & 0xFF, (word >> 8) & 0xFF
    c1 = c0 & (b1 >= 0x80)
    if not c1.any():
        return np.where(c0, ((b0 & 0x7F) << 7) | b1, b0), 1 + c0
    if not np.any(c1 & (b2 >= 0x80)):
        two = ((b0 & 0x7F) << 7) | b1
        three = ((b0 & 0x7F) << 14) | ((b1 & 0x7F) << 7) | b2
        return np.where(c1, three, np.where(c0, two, b0)), 1 + c0 + c1
    value = b0 & 0x7F
    length = np.ones(len(at), np.int64)
    todo = np.flatnonzero(c0)
    for i in range(1, 9):
        if not len(todo):
            break
        more = buffer[at[todo] + i].astype(np.int64)
        if i == 8:  # the ninth byte gives all its 8 bits
            value[todo] = (value[todo] << 8) | more
            length[todo] = 9
            break
        value[todo] = (value[todo] << 7) | (more & 0x7F)
        length[todo] = i + 1
        todo = todo[more >= 0x80]
    return value, length


INT_SIZE = np.array([0, 1, 2, 3, 4, 6, 8, 8, 0, 0], np.int64)  # bytes of serial types 0..9 (7: a float)


def _integers(buffer: Array, at: Array, serial: Array) -> Array:
    """Decode the big-endian signed integers of serial types 1-6, 8 and 9 at `at`."""
    if not len(at):
        return np.zeros(0, np.int64)
    sizes = INT_SIZE[serial]
    if sizes.min() == sizes.max() == 8:  # rosbag2's log times: one gather, read as big-endian
        return strided(buffer, ">i8")[at].astype(np.int64)
    value = np.zeros(len(at), np.int64)
    for size in [int(sizes[0])] if sizes.min() == sizes.max() else np.unique(sizes).tolist():
        picked = np.flatnonzero(sizes == size)
        if size == 0:
            value[picked] = serial[picked] - 8  # 8: the constant 0, 9: the constant 1
            continue
        where = at[picked]
        v = buffer[where].astype(np.int64)
        v = np.where(v >= 0x80, v - 256, v)  # the first byte carries the sign
        for j in range(1, size):
            v = (v << 8) | buffer[where + j].astype(np.int64)
        value[picked] = v
    return value


@dataclass
class MessageTable:
    """The `messages` table of one ROS 2 sqlite3 file, read from its pages."""

    path: Path
    root: int
    expected: int  # rows SQLite counts: a walk that finds another number is not trusted
    page_size: int = 0
    usable: int = 0
    pages: int = 0
    leaves: list[int] = field(default_factory=list)

    @classmethod
    def open(cls, path: Path, db: sqlite3.Connection) -> MessageTable:
        """Check the file and the table's schema, and list the table's leaf pages in row-id order."""
        wal = Path(f"{path}-wal")
        if wal.exists() and wal.stat().st_size:
            raise PagesUnavailable("rows in a write-ahead log")
        query = "SELECT rootpage, sql FROM sqlite_master WHERE type = 'table' AND name = 'messages'"
        row = db.execute(query).fetchone()
        if not row or not isinstance(row[0], int) or not isinstance(row[1], str):
            raise PagesUnavailable("no messages table")
        primary = re.search(r"\bid\s+integer\s+primary\s+key\b", row[1], re.IGNORECASE)
        if _columns_of(row[1]) != COLUMNS or not primary:
            raise PagesUnavailable("a messages table of another shape")
        if re.search(r"without\s+rowid", row[1], re.IGNORECASE):
            raise PagesUnavailable("a table without row ids")
        table = cls(path, row[0], int(db.execute("SELECT COUNT(*) FROM messages").fetchone()[0]))
        with path.open("rb") as file:
            table._read_header(file.fileno())
            table.leaves = table._walk(file.fileno())
            if table._leaf_cells(file.fileno()) != table.expected:
                raise PagesUnavailable("leaf pages that hold another number of rows than SQLite counts")
        return table

    def _leaf_cells(self, fd: int) -> int:
        """Sum the cell counts of the leaf pages (eight bytes read from each)."""
        total = 0
        for number in self.leaves:
            if not 2 <= number <= self.pages:
                raise PagesUnavailable(f"a page number out of the file: {number}")
            head = os.pread(fd, 8, (number - 1) * self.page_size)
            if len(head) != 8 or head[0] != LEAF:
                raise PagesUnavailable(f"page {number} is not a leaf page where one belongs")
            total += int.from_bytes(head[3:5], "big")
        return total

    def _read_header(self, fd: int) -> None:
        head = os.pread(fd, 100, 0)
        if len(head) < 100 or head[:16] != MAGIC:
            raise PagesUnavailable("not an SQLite file")
        size = int.from_bytes(head[16:18], "big")
        self.page_size = 65536 if size == 1 else size
        if self.page_size < 512 or self.page_size & (self.page_size - 1):
            raise PagesUnavailable("an odd page size")
        self.usable = self.page_size - head[20]
        self.pages = os.fstat(fd).st_size // self.page_size

    def _page(self, fd: int, number: int) -> bytes:
        if not 2 <= number <= self.pages:
            raise PagesUnavailable(f"a page number out of the file: {number}")
        page = os.pread(fd, self.page_size, (number - 1) * self.page_size)
        if len(page) != self.page_size:
            raise PagesUnavailable("a short page")
        return page

    def _walk(self, fd: int) -> list[int]:
        """Return the leaf pages under the root, left to right, reading the interior pages only.

        A b-tree is balanced: the leftmost path gives its depth, and every child of the last
        interior level is a leaf (each one's type is checked when its block is decoded).
        """
        depth, number = 0, self.root
        while (page := self._page(fd, number))[0] == INTERIOR:
            depth, number = depth + 1, self._children(page, number)[0]
            if depth > MAX_DEPTH:
                raise PagesUnavailable("a b-tree deeper than SQLite makes")
        if page[0] != LEAF:
            raise PagesUnavailable(f"page {number} is not of a table b-tree")
        level, seen = [self.root], {self.root}
        for _ in range(depth):
            below: list[int] = []
            for parent in level:
                page = self._page(fd, parent)
                if page[0] != INTERIOR:
                    raise PagesUnavailable(f"page {parent} is not an interior page where one belongs")
                below.extend(self._children(page, parent))
            if seen.intersection(below) or len(set(below)) != len(below):
                raise PagesUnavailable("a page reached twice")
            seen.update(below)
            level = below
        return level

    def _children(self, page: bytes, number: int) -> list[int]:
        """Return the child page numbers of an interior page, left to right."""
        cells = int.from_bytes(page[3:5], "big")
        if 12 + 2 * cells > self.usable:
            raise PagesUnavailable(f"page {number}: a cell pointer array past its page")
        children = []
        for k in range(cells):
            at = int.from_bytes(page[12 + 2 * k : 14 + 2 * k], "big")
            if at + 4 > self.usable:
                raise PagesUnavailable(f"page {number}: a cell past its page")
            children.append(int.from_bytes(page[at : at + 4], "big"))
        children.append(int.from_bytes(page[8:12], "big"))
        return children

    def blocks(self) -> Iterator[Rows]:
        """Yield the table's rows a block of leaf pages (BLOCK_BYTES) at a time, in row-id order.

        `open` checked that the leaves hold as many rows as SQLite counts; each block's decode
        reads those same cell counts again.
        """
        per_block = max(1, BLOCK_BYTES // self.page_size)
        with self.path.open("rb") as file:
            fd = file.fileno()
            for first in range(0, len(self.leaves), per_block):
                yield self._decode(*self._read_pages(fd, self.leaves[first : first + per_block]))

    def _read_pages(self, fd: int, numbers: list[int]) -> tuple[Array, Array]:
        """Read the pages into one array; return it and where each page begins in it.

        Leaf pages lie mostly in order, between the pages of the table's other b-trees (its
        timestamp index): a span of the file at most twice the pages' size is read in one go.
        """
        low, high = min(numbers), max(numbers)
        if not 2 <= low <= high <= self.pages:
            raise PagesUnavailable("a page number out of the file")
        if high - low + 1 <= 2 * len(numbers):
            runs = [(low, high)]
            bases = (np.asarray(numbers, np.int64) - low) * self.page_size
        else:
            runs, run_start, previous = [], numbers[0], numbers[0]
            for number in [*numbers[1:], -1]:
                if number != previous + 1:
                    runs.append((run_start, previous))
                    run_start = number
                previous = number
            bases = np.arange(len(numbers), dtype=np.int64) * self.page_size
        total = sum(last - first + 1 for first, last in runs) * self.page_size
        buffer = np.empty(total + 16, np.uint8)
        buffer[-16:] = 0  # room for a varint read past the last byte of a damaged page
        view = memoryview(buffer)  # type: ignore[arg-type]
        filled = 0
        for first, last in runs:
            size = (last - first + 1) * self.page_size
            if os.preadv(fd, [view[filled : filled + size]], (first - 1) * self.page_size) != size:
                raise PagesUnavailable("a short page")
            filled += size
        return buffer, bases

    def _decode(self, buffer: Array, bases: Array) -> Rows:
        """Decode every cell of the leaf pages that begin at `bases` in `buffer`."""
        usable = self.usable
        if np.any(buffer[bases] != LEAF):
            raise PagesUnavailable("a leaf page changed type")
        u16 = strided(buffer, ">u2")
        cells = u16[bases + 3].astype(np.int64)
        if np.any(8 + 2 * cells > usable):
            raise PagesUnavailable("a cell pointer array past its page")
        page_of = np.repeat(bases, cells)
        k = np.arange(len(page_of)) - np.repeat(np.cumsum(cells) - cells, cells)
        pointer = page_of + 8 + 2 * k
        offset = u16[pointer].astype(np.int64)
        if np.any(offset < 8) or np.any(offset >= usable):
            raise PagesUnavailable("a cell outside its page")
        cell = page_of + offset
        payload, n1 = varints(buffer, cell)
        rowid, n2 = varints(buffer, cell + n1)
        record = cell + n1 + n2
        local = _local_sizes(payload, usable)
        overflow = local < payload
        if np.any(offset + n1 + n2 + local + 4 * overflow > usable):
            raise PagesUnavailable("a cell past its page")
        header, s_id, s_topic, s_time, s_data = _record_headers(buffer, record)
        if np.any(s_id != 0) or np.any(header > local):
            raise PagesUnavailable("a row id stored in its record, or a record header past its page")
        sizes = [serial_sizes(s) for s in (s_topic, s_time, s_data)]
        if np.any(header + sizes[0] + sizes[1] + sizes[2] != payload):
            raise PagesUnavailable("a record whose sizes do not add up")
        body = record + header
        at_time = body + sizes[0]
        starts = at_time + sizes[1]
        if np.any(header + sizes[0] + sizes[1] > local):
            raise PagesUnavailable("a row's log time past its page")
        # a damaged row (NULL or text where rosbag2 writes integers and blobs) reads as sqlite3's
        # careful path reads it: topic -1 (no topic), log time 0, no bytes
        topic = _integers_or(buffer, body, s_topic, -1)
        log_ns = _integers_or(buffer, at_time, s_time, 0)
        lengths = np.where((s_data >= 12) & (s_data % 2 == 0), sizes[2], 0)
        return Rows(buffer, topic, log_ns, starts, lengths, overflow if overflow.any() else None, rowid)


def _local_sizes(payload: Array, usable: int) -> Array:
    """Return how many bytes of each table leaf row lie on its page (the rest overflows)."""
    most = usable - 35
    if not np.any(payload > most):
        return payload
    least = (usable - 12) * 32 // 255 - 23
    spill = least + (payload - least) % (usable - 4)
    return np.where(payload <= most, payload, np.where(spill <= most, spill, least))


def serial_sizes(serial: Array) -> Array:
    """Return the bytes of each value of SQLite serial type `serial` (PagesUnavailable: reserved types)."""
    if np.any((serial == 10) | (serial == 11)):
        raise PagesUnavailable("a reserved serial type")
    small = INT_SIZE[np.minimum(serial, 9)]
    return np.where(serial >= 12, (serial - 12 - (serial % 2)) // 2, small)


INTEGER_TYPES = np.array([False, True, True, True, True, True, True, False, True, True])


def _integers_or(buffer: Array, at: Array, serial: Array, default: int) -> Array:
    """Decode the integers at `at`; a value of another type gives `default`."""
    integer = INTEGER_TYPES[np.minimum(serial, 9)] & (serial < 10)
    if integer.all():
        return _integers(buffer, at, serial)
    value = np.full(len(at), default, np.int64)
    value[integer] = _integers(buffer, at[integer], serial[integer])
    return value


def _record_headers(buffer: Array, record: Array) -> tuple[Array, Array, Array, Array, Array]:
    """Decode the record headers at `record`: their size and the serial types of the four columns.

    rosbag2's rows have a one-byte header size and one-byte serial types for the id, topic id
    and log time (all under 128): those are read as bytes, the blob's type as a varint.
    """
    word = strided(buffer, ">u4")[record].astype(np.int64)
    if not np.any(word & 0x80808080):
        header, s_id, s_topic, s_time = (word >> shift & 0xFF for shift in (24, 16, 8, 0))
        s_data, n = varints(buffer, record + 4)
        at = 4 + n
    else:  # the general way: every varint
        header, at = varints(buffer, record)
        serial = []
        for _ in COLUMNS:
            value, n = varints(buffer, record + at)
            serial.append(value)
            at = at + n
        s_id, s_topic, s_time, s_data = serial
    if np.any(at != header):
        raise PagesUnavailable("a record of another number of columns")
    return header, s_id, s_topic, s_time, s_data


def topic_stats(table: MessageTable) -> dict[int, TopicStats]:
    """Count each topic's rows, its first and last log time, and whether any is out of order."""
    stats: dict[int, TopicStats] = {}
    for rows in table.blocks():
        if not len(rows.topic):
            continue
        one = rows.topic[0] == rows.topic[-1] and rows.topic.min() == rows.topic.max()
        for topic_id in [int(rows.topic[0])] if one else np.unique(rows.topic).tolist():
            times = rows.log_ns if one else rows.log_ns[rows.topic == topic_id]
            entry = stats.setdefault(int(topic_id), TopicStats())
            ahead = np.maximum.accumulate(times)
            late = (entry.count > 0 and int(times[0]) < entry.last) or bool(np.any(times[1:] < ahead[:-1]))
            entry.late = entry.late or late
            entry.count += len(times)
            entry.first = min(entry.first, int(times.min()))
            entry.last = max(entry.last, int(ahead[-1]))
    return stats
