"""Message layouts from embedded definitions: leaves decoded in bulk with numpy, one by one when variable."""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ftlog.converters.bags.backends.gathers import gather, strided

Array = np.ndarray[Any, Any]
# rosbags' Nodetype values: BASE 1, NAME 2, ARRAY 3, SEQUENCE 4.
BASE, NAME, ARRAY, SEQUENCE = 1, 2, 3, 4
PRIMITIVES = {
    "bool": "u1", "byte": "u1", "char": "u1", "int8": "i1", "uint8": "u1",
    "int16": "<i2", "uint16": "<u2", "int32": "<i4", "uint32": "<u4",
    "int64": "<i8", "uint64": "<u8", "float32": "<f4", "float64": "<f8",
}  # fmt: skip


@dataclass(frozen=True)
class Leaf:
    """One numeric or string field of a message, by dotted path ('wrench.force.x')."""

    path: str
    base: str  # a key of PRIMITIVES, or 'string'


@dataclass(frozen=True)
class Layout:
    """Where the leaves of one message sit in its bytes, valid for messages of this size."""

    size: int
    offsets: dict[str, tuple[int, str]]  # path -> (offset, numpy dtype)
    checks: tuple[tuple[int, int], ...]  # (offset of a uint32 string length, its value)


def leaves(fielddefs: dict[str, Any], msgtype: str, prefix: str = "") -> tuple[list[Leaf], bool]:
    """Return the leaves of a message type and whether it has a fixed shape (no sequences)."""
    found: list[Leaf] = []
    fixed = True
    _, fields = fielddefs[msgtype]
    for name, (node, detail) in fields:
        path = f"{prefix}{name}"
        if node == BASE:
            found.append(Leaf(path, detail[0]))
        elif node == NAME:
            inner, inner_fixed = leaves(fielddefs, detail, path + ".")
            found += inner
            fixed &= inner_fixed
        elif node == ARRAY:
            (sub_node, sub_detail), count = detail
            if sub_node == BASE:
                found += [Leaf(f"{path}.{i}", sub_detail[0]) for i in range(count)]
            else:
                for i in range(count):
                    inner, inner_fixed = leaves(fielddefs, sub_detail, f"{path}.{i}.")
                    found += inner
                    fixed &= inner_fixed
        else:
            fixed = False
    return found, fixed


def flat_leaves(value: Any, prefix: str = "") -> list[Leaf]:  # noqa: ANN401 - decoded JSON
    """Return the numeric leaves of a decoded JSON message (nested objects become dotted paths)."""
    if isinstance(value, dict):
        return [leaf for key, inner in value.items() for leaf in flat_leaves(inner, f"{prefix}{key}.")]
    if isinstance(value, bool) or not isinstance(value, int | float):
        return []
    return [Leaf(prefix.rstrip("."), "float64")]


def plan(fielddefs: dict[str, Any], msgtype: str, raw: bytes, encoding: str) -> Layout | None:
    """Lay out a fixed-shape message from one example; None when it cannot be done in bulk."""
    if encoding == "cdr":
        if len(raw) < 4 or raw[1] != 1:  # only little-endian CDR in bulk
            return None
        walker = _Walker(raw, 4, cdr=True)
    elif encoding == "ros1":
        walker = _Walker(raw, 0, cdr=False)
    else:
        return None
    try:
        ok = walker.message(fielddefs, msgtype, "")
    except (struct.error, IndexError):
        return None
    if not ok or walker.pos > len(raw) or len(raw) - walker.pos >= 8:
        return None
    return Layout(size=len(raw), offsets=walker.offsets, checks=tuple(walker.checks))


class _Walker:
    """Walks one serialized message, recording leaf offsets (CDR aligns to the field size)."""

    def __init__(self, raw: bytes, pos: int, *, cdr: bool) -> None:
        self.raw, self.pos, self.cdr, self.origin = raw, pos, cdr, pos
        self.offsets: dict[str, tuple[int, str]] = {}
        self.checks: list[tuple[int, int]] = []

    def align(self, size: int) -> None:
        if self.cdr and size > 1:
            self.pos += -(self.pos - self.origin) % size

    def base(self, path: str, base: str) -> None:
        if base == "string":
            self.align(4)
            (length,) = struct.unpack_from("<I", self.raw, self.pos)
            self.checks.append((self.pos, length))
            self.offsets[path] = (self.pos + 4, f"S{length}")
            self.pos += 4 + length
            return
        dtype = PRIMITIVES[base]
        size = np.dtype(dtype).itemsize
        self.align(size)
        self.offsets[path] = (self.pos, dtype)
        self.pos += size

    def message(self, fielddefs: dict[str, Any], msgtype: str, prefix: str) -> bool:
        _, fields = fielddefs[msgtype]
        for name, (node, detail) in fields:
            path = f"{prefix}{name}"
            if node == BASE:
                self.base(path, detail[0])
            elif node == NAME:
                if not self.message(fielddefs, detail, path + "."):
                    return False
            elif node == ARRAY:
                (sub_node, sub_detail), count = detail
                for i in range(count):
                    if sub_node == BASE:
                        self.base(f"{path}.{i}", sub_detail[0])
                    elif not self.message(fielddefs, sub_detail, f"{path}.{i}."):
                        return False
            else:
                return False
        return True


@dataclass(frozen=True)
class Messages:
    """Raw messages of one stream, back to back in one byte array (as Arrow keeps binary columns)."""

    data: Array  # uint8
    starts: Array  # int64, where each message begins in `data`
    lengths: Array  # int64
    log_ns: Array  # int64 log times

    def __len__(self) -> int:
        return len(self.starts)

    def raw(self, i: int) -> bytes:
        """Return message `i` as bytes."""
        start = int(self.starts[i])
        return self.data[start : start + int(self.lengths[i])].tobytes()

    @classmethod
    def from_list(cls, raws: Sequence[bytes], log_ns: Array) -> Messages:
        """Pack a list of raw messages."""
        lengths = np.fromiter(map(len, raws), dtype=np.int64, count=len(raws))
        starts = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64) if len(raws) else lengths
        data = np.frombuffer(b"".join(raws), dtype=np.uint8)
        return cls(data, starts, lengths, np.asarray(log_ns, dtype=np.int64))

    @classmethod
    def gathered(cls, buffer: Array, starts: Array, lengths: Array, log_ns: Array) -> Messages:
        """Copy the messages at starts/lengths of `buffer` back to back (the buffer can then go)."""
        data = gather(buffer, starts, lengths)
        return cls(data, np.cumsum(lengths) - lengths, lengths.astype(np.int64), log_ns.astype(np.int64))

    @classmethod
    def concat(cls, parts: Sequence[Messages]) -> Messages:
        """Join the messages of several chunks, in order."""
        if not parts:
            empty = np.zeros(0, np.int64)
            return cls(np.zeros(0, np.uint8), empty, empty, empty)
        if len(parts) == 1:  # nothing to join: no copy of the raw bytes
            return parts[0]
        shifts = np.cumsum([0] + [len(p.data) for p in parts[:-1]])
        return cls(
            np.concatenate([p.data for p in parts]),
            np.concatenate([p.starts + shift for p, shift in zip(parts, shifts, strict=True)]),
            np.concatenate([p.lengths for p in parts]),
            np.concatenate([p.log_ns for p in parts]),
        )

    def sorted_by_time(self) -> Messages:
        """Return the messages in log-time order (stable)."""
        if np.all(self.log_ns[1:] >= self.log_ns[:-1]):  # already in order: no sort
            return self
        order = np.argsort(self.log_ns, kind="stable")
        if not np.any(np.diff(order) < 0):
            return self
        return Messages(self.data, self.starts[order], self.lengths[order], self.log_ns[order])


def _rows(data: Array, starts: Array, size: int) -> Array:
    """Return the (n, size) byte matrix of the messages at `starts`, with bounded temporaries."""
    if not len(starts):
        return np.zeros((0, size), np.uint8)
    if len(data) % size == 0 and not np.any(starts % size):  # all messages of one size: whole rows
        rows: Array = data.reshape(-1, size)
        if len(starts) == len(rows) and np.all(np.diff(starts) == size):
            return rows
        picked: Array = rows[starts // size]
        return picked
    out = np.empty((len(starts), size), np.uint8)
    step = max(1, (1 << 20) // size)  # 1 M index entries at a time
    values = strided(data, np.dtype((np.void, size)))
    for first in range(0, len(starts), step):
        block = starts[first : first + step]
        out[first : first + len(block)] = values[block].view(np.uint8).reshape(len(block), size)
    return out


def decode_bulk(layout: Layout, messages: Messages, paths: Sequence[str]) -> tuple[dict[str, Array], Array]:
    """Decode `paths` of every message that fits `layout`; return values and the mask of those decoded."""
    fits = messages.lengths == layout.size
    buffer = _rows(messages.data, messages.starts[fits], layout.size)
    for offset, length in layout.checks:  # the same string lengths: the same layout
        seen = buffer[:, offset : offset + 4].copy().view("<u4")[:, 0]
        fits[np.flatnonzero(fits)[seen != length]] = False
        buffer = buffer[seen == length]
    fields = {p: layout.offsets[p] for p in paths}
    dtype = np.dtype(
        {"names": list(fields), "formats": [d for _, d in fields.values()],
         "offsets": [o for o, _ in fields.values()], "itemsize": layout.size}
    )  # fmt: skip
    records = np.ascontiguousarray(buffer).view(dtype)[:, 0] if len(buffer) else np.zeros(0, dtype)
    return {p: records[p] for p in fields}, fits


def extract(message: object, paths: Sequence[str]) -> list[Any]:
    """Return the values at dotted paths of a decoded message (rosbags dataclass, protobuf, JSON dict)."""
    out = []
    for path in paths:
        value: Any = message
        for part in path.split("."):
            if isinstance(value, dict):
                value = value[part]
            elif part.isdigit():
                value = value[int(part)]
            else:
                value = getattr(value, part)
        out.append(value)
    return out


@dataclass
class Decoded:
    """Columns of one stream: float64 per path (NaN where not decoded), and how it went."""

    columns: dict[str, Array]
    one_by_one: int  # messages decoded one at a time (variable layout)
    failed: Array  # mask of messages no decoder could read
    errors: list[str]
    slow: Array | None = None  # mask of the messages decoded one at a time, where known


MAX_EXPECTED = 1 << 24  # messages allocated up front at the most (address space, not memory, until used)


class _Columns:
    """Columns filled block by block into arrays allocated once (grown only past the expected size)."""

    def __init__(self, paths: Sequence[str], expected: int) -> None:
        self.size = min(max(0, expected), MAX_EXPECTED)  # an index's count is a hint, not a promise
        self.arrays = {p: np.empty(self.size) for p in paths}
        self.failed = np.zeros(self.size, dtype=bool)
        self.log = np.empty(self.size, dtype=np.int64)
        self.count = 0

    def add(self, columns: dict[str, Array], failed: Array, log: Array) -> None:
        end = self.count + len(log)
        if end > self.size:  # more messages than the index said: grow (rare), doubling
            self.size = max(end, 2 * self.size)
            self.arrays = {p: np.resize(v, self.size) for p, v in self.arrays.items()}
            self.failed, self.log = np.resize(self.failed, self.size), np.resize(self.log, self.size)
        for path, values in columns.items():
            self.arrays[path][self.count : end] = values
        self.failed[self.count : end] = failed
        self.log[self.count : end] = log
        self.count = end

    def done(self) -> tuple[dict[str, Array], Array, Array]:
        n = self.count
        return {p: v[:n] for p, v in self.arrays.items()}, self.failed[:n], self.log[:n]


def iter_decoded(
    fielddefs: dict[str, Any],
    msgtype: str,
    blocks: Iterable[Messages],
    paths: Sequence[str],
    encoding: str,
    deserialize: Callable[[bytes], object],
) -> Iterator[tuple[Decoded, Array, bytes]]:
    """Yield each non-empty block decoded: columns and log times in log-time order, and its first message.

    The layout is planned once, from the first message; a message that does not fit it is decoded
    on its own (counted in `one_by_one`).
    """
    layout: Layout | None = None
    planned = False
    errors: list[str] = []
    seen = 0
    for block in blocks:
        if not len(block):
            continue
        first = block.raw(0)
        if not planned:
            layout, planned = plan(fielddefs, msgtype, first, encoding), True
        ordered = block.sorted_by_time()
        errors_before = len(errors)
        part = _decode_block(layout, ordered, paths, deserialize, seen, errors)
        seen += len(ordered)
        part.errors = errors[errors_before:]
        yield part, ordered.log_ns, first


def decode_blocks(
    fielddefs: dict[str, Any],
    msgtype: str,
    blocks: Iterable[Messages],
    paths: Sequence[str],
    encoding: str,
    deserialize: Callable[[bytes], object],
    expected: int = 0,
) -> tuple[Decoded, Array, bytes | None]:
    """Decode blocks of messages (one chunk at a time, so memory follows the chunk size).

    `expected` (the index's count) sizes the columns once, so they are never joined at the end.
    Return the decoded columns in log-time order, the sorted log times and the first raw message
    (for its frame id).
    """
    first: bytes | None = None
    filled = _Columns(paths, expected)
    errors: list[str] = []
    one_by_one = 0
    for part, log, raw in iter_decoded(fielddefs, msgtype, blocks, paths, encoding, deserialize):
        first = raw if first is None else first
        filled.add(part.columns, part.failed, log)
        one_by_one += part.one_by_one
        errors += part.errors
    if first is None:
        empty = np.zeros(0)
        return Decoded(dict.fromkeys(paths, empty), 0, np.zeros(0, bool), []), np.zeros(0, np.int64), None
    out, bad, log = filled.done()
    if not np.all(log[1:] >= log[:-1]):  # chunks that overlap in time
        order = np.argsort(log, kind="stable")
        log, bad = log[order], bad[order]
        out = {p: v[order] for p, v in out.items()}
    return Decoded(out, one_by_one, bad, errors[:3]), log, first


def _decode_block(
    layout: Layout | None,
    messages: Messages,
    paths: Sequence[str],
    deserialize: Callable[[bytes], object],
    seen: int,
    errors: list[str],
) -> Decoded:
    n = len(messages)
    out = {p: np.full(n, np.nan) for p in paths}
    todo = np.ones(n, dtype=bool)
    if layout is not None:
        values, fits = decode_bulk(layout, messages, paths)
        for path in paths:
            if fits.all():
                out[path] = values[path].astype(np.float64)
            else:
                out[path][fits] = values[path]
        todo = ~fits
    failed = np.zeros(n, dtype=bool)
    for i in map(int, np.flatnonzero(todo)):
        try:
            row = extract(deserialize(messages.raw(i)), paths)
        except Exception as exc:  # noqa: BLE001 - a message no decoder reads is counted, not fatal
            failed[i] = True
            if len(errors) < 3:
                errors.append(f"message {seen + i}: {type(exc).__name__}: {exc}")
            continue
        for path, value in zip(paths, row, strict=True):
            out[path][i] = value
    return Decoded(out, int(todo.sum()), failed, errors, todo)


def spans_in_order(spans: Iterable[tuple[int, int]]) -> bool:
    """Return whether blocks spanning these [first, last] log times, in reading order, never overlap."""
    end = None
    for first, last in spans:
        if first > last or (end is not None and first < end):
            return False
        end = last
    return True
