"""Arrow arrays built straight from numpy buffers and Python values: no pandas import on the way.

pyarrow imports pandas (a third of a second) the first time `pa.array` is called; a conversion
needs none of it, so the tables ftlog writes are made from buffers here.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import pyarrow as pa

from ftlog.core.names import is_utf8, printable


@contextmanager
def arrow_file(path: Path | str, mode: str = "rb") -> Iterator[str | BinaryIO]:
    """Yield what pyarrow should be given for a path: the path, or an open file when it is no UTF-8.

    pyarrow encodes a str path as UTF-8, so a file name of other bytes (Latin-1, kept by Python
    as surrogate escapes) fails there; Python's own open() takes it as it is.
    """
    text = str(path)
    if is_utf8(text):
        yield text
        return
    with Path(path).open(mode) as stream:
        yield stream  # type: ignore[misc]  # opened in a binary mode


def _validity(values: Sequence[Any]) -> tuple[pa.Buffer | None, np.ndarray[Any, Any]]:
    valid = np.fromiter((v is not None for v in values), dtype=bool, count=len(values))
    if valid.all():
        return None, valid
    return pa.py_buffer(np.packbits(valid, bitorder="little")), valid


def from_numpy(values: np.ndarray[Any, Any]) -> pa.Array:
    """Return a numeric numpy column as an Arrow array without copying (NaN stays NaN)."""
    if values.dtype.kind in "iuf":
        contiguous = np.ascontiguousarray(values)
        return pa.Array.from_buffers(pa.from_numpy_dtype(contiguous.dtype), len(contiguous),
                                     [None, pa.py_buffer(contiguous)])  # fmt: skip
    if values.dtype.kind == "b":
        bits = np.packbits(values.astype(bool), bitorder="little")
        return pa.Array.from_buffers(pa.bool_(), len(values), [None, pa.py_buffer(bits)])
    return pa.array(values)


_NUMERIC = {
    pa.float64(): np.float64, pa.float32(): np.float32, pa.int64(): np.int64, pa.int32(): np.int32,
    pa.int16(): np.int16, pa.int8(): np.int8, pa.uint8(): np.uint8,
}  # fmt: skip


def to_numpy(column: pa.ChunkedArray | pa.Array) -> np.ndarray[Any, Any]:
    """Return a numeric Arrow column as numpy: its own buffer (read-only) where it is one chunk, no nulls.

    pyarrow's own `to_numpy` imports pandas on first use; a column of another type or with nulls
    still goes that way.
    """
    chunks = column.chunks if isinstance(column, pa.ChunkedArray) else [column]
    parts = []
    for chunk in chunks:
        dtype = _NUMERIC.get(chunk.type)
        if dtype is None or chunk.null_count:
            parts.append(chunk.to_numpy(zero_copy_only=False))
            continue
        size = np.dtype(dtype).itemsize
        buffer = chunk.buffers()[1]
        parts.append(np.frombuffer(buffer, dtype=dtype, count=len(chunk), offset=chunk.offset * size))
    if not parts:
        return np.zeros(0, dtype=_NUMERIC.get(column.type, np.float64))
    return parts[0] if len(parts) == 1 else np.concatenate(parts)


def from_values(values: Sequence[Any], kind: pa.DataType) -> pa.Array:
    """Return Python values (None for null) of a string, float64, int64 or bool column."""
    n = len(values)
    validity, valid = _validity(values)
    if pa.types.is_string(kind):
        encoded = [printable(str(v)).encode("utf-8") if v is not None else b"" for v in values]
        offsets = np.zeros(n + 1, dtype=np.int32)
        np.cumsum([len(e) for e in encoded], out=offsets[1:])
        return pa.Array.from_buffers(
            pa.string(), n, [validity, pa.py_buffer(offsets), pa.py_buffer(b"".join(encoded))]
        )
    if pa.types.is_boolean(kind):
        bits = np.packbits(np.array([bool(v) for v in values], dtype=bool), bitorder="little")
        return pa.Array.from_buffers(kind, n, [validity, pa.py_buffer(bits)])
    dtype = np.float64 if pa.types.is_floating(kind) else np.int64
    data = np.array([v if ok else 0 for v, ok in zip(values, valid, strict=True)], dtype=dtype)
    return pa.Array.from_buffers(kind, n, [validity, pa.py_buffer(data)])


def table_from_rows(rows: Sequence[Mapping[str, Any]], schema: pa.Schema) -> pa.Table:
    """Return rows (dicts) as a table of `schema`."""
    return pa.Table.from_arrays([from_values([row.get(f.name) for row in rows], f.type) for f in schema],
                                schema=schema)  # fmt: skip


def table_from_columns(columns: Mapping[str, np.ndarray[Any, Any]]) -> pa.Table:
    """Return numpy columns as a table."""
    return pa.Table.from_arrays([from_numpy(v) for v in columns.values()], names=list(columns))


__all__ = ["from_numpy", "from_values", "table_from_columns", "table_from_rows", "to_numpy"]
