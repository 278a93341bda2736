"""Message layouts from embedded definitions: leaves decoded in bulk with numpy, one by one when variable."""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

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


def decode_bulk(
    layout: Layout, raws: Sequence[bytes], paths: Sequence[str]
) -> tuple[dict[str, Array], Array]:
    """Decode `paths` of every message that fits `layout`; return values and the mask of those decoded."""
    sizes = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
    fits = sizes == layout.size
    chosen = raws if fits.all() else [r for r, f in zip(raws, fits, strict=True) if f]
    buffer = np.frombuffer(b"".join(chosen), dtype=np.uint8).reshape(-1, layout.size)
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
    """Return the values at dotted paths of a deserialized message (rosbags dataclasses)."""
    out = []
    for path in paths:
        value: Any = message
        for part in path.split("."):
            value = value[int(part)] if part.isdigit() else getattr(value, part)
        out.append(value)
    return out


@dataclass
class Decoded:
    """Columns of one stream: float64 per path (NaN where not decoded), and how it went."""

    columns: dict[str, Array]
    one_by_one: int  # messages decoded one at a time (variable layout)
    failed: Array  # mask of messages no decoder could read
    errors: list[str]


def decode(
    fielddefs: dict[str, Any],
    msgtype: str,
    raws: Sequence[bytes],
    paths: Sequence[str],
    encoding: str,
    deserialize: Callable[[bytes], object],
) -> Decoded:
    """Decode numeric `paths` of all messages: in bulk where the layout is fixed, else one by one."""
    n = len(raws)
    out = {p: np.full(n, np.nan) for p in paths}
    todo = np.ones(n, dtype=bool)
    layout = plan(fielddefs, msgtype, raws[0], encoding) if n else None
    if layout is not None:
        values, fits = decode_bulk(layout, raws, paths)
        for path in paths:
            out[path][fits] = values[path]
        todo = ~fits
    failed = np.zeros(n, dtype=bool)
    errors: list[str] = []
    for i in map(int, np.flatnonzero(todo)):
        try:
            row = extract(deserialize(raws[i]), paths)
        except Exception as exc:  # noqa: BLE001 - a message no decoder reads is counted, not fatal
            failed[i] = True
            if len(errors) < 3:
                errors.append(f"message {i}: {type(exc).__name__}: {exc}")
            continue
        for path, value in zip(paths, row, strict=True):
            out[path][i] = value
    return Decoded(out, int(todo.sum()), failed, errors)
