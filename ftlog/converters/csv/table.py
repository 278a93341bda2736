"""CSV tables read whole with pyarrow: delimited, whitespace-separated and UCI-style blocks."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pacsv

from ftlog.core.arrow import arrow_file
from ftlog.core.schema import (
    WRENCH,
)
from ftlog.errors import FormatError, NeedsOptionsError, OptionsError

from .sniff import Sniffed, is_number

Array = np.ndarray[Any, Any]
BLOCK_COL = "__block"


def load_table(
    path: Path, sniffed: Sniffed, columns: Sequence[str] | None, option: str = "--columns"
) -> tuple[pa.Table, list[str], int, dict[int, str]]:
    """Read the whole table; return it, its column names, malformed rows and block labels."""
    if sniffed.header is None and not columns:
        hint = naming_hint(path, sniffed, option)
        error = NeedsOptionsError if sniffed.width >= len(WRENCH) else FormatError  # enough columns for F/T
        raise error(f"{path}: no header row ({sniffed.width} numeric columns); {hint}")
    names = list(columns) if columns else _clean_names(sniffed.header or [])
    if columns and len(names) != sniffed.width:
        raise OptionsError(f"{option} names {len(names)} columns but {path} has {sniffed.width} per row")
    if sniffed.blocks:
        return _load_blocks(path, sniffed, names)
    if len(names) < sniffed.width:
        names += [f"column{i}" for i in range(len(names), sniffed.width)]
    bad_rows: list[str] = []

    def skip(row: Any) -> str:  # noqa: ANN401 - pyarrow passes its own row type
        bad_rows.append(row.text)
        return "skip"

    parse = pacsv.ParseOptions(
        delimiter=sniffed.delimiter or " ",
        invalid_row_handler=skip,
        ignore_empty_lines=True,
    )
    read = pacsv.ReadOptions(
        skip_rows=sniffed.data_line,
        column_names=names,
        block_size=16 << 20,
        encoding="utf8" if sniffed.encoding.startswith("utf") else sniffed.encoding,
    )
    convert = pacsv.ConvertOptions(decimal_point=sniffed.decimal, strings_can_be_null=True)
    if sniffed.delimiter is None:
        return _load_whitespace(path, sniffed, names)
    try:
        with arrow_file(path) as source:
            table = pacsv.read_csv(source, read_options=read, parse_options=parse, convert_options=convert)
    except pa.ArrowInvalid as exc:
        raise FormatError(f"{path}: unreadable CSV ({exc})") from exc
    empty = [n for n in names if not n.strip() or n.startswith("column")]
    for name in empty:  # a trailing delimiter makes an empty, nameless column
        if table.column(name).null_count == table.num_rows:
            table = table.drop_columns([name])
            names.remove(name)
    return table, names, len(bad_rows), {}


def _first_row(path: Path, sniffed: Sniffed) -> list[str]:
    """Return the cells of the first data row (for hints), or [] when it cannot be read."""
    try:
        with path.open(encoding=sniffed.encoding, errors="replace") as stream:
            for k, line in enumerate(stream):
                if k >= sniffed.data_line and line.strip():
                    return line.strip().split(sniffed.delimiter) if sniffed.delimiter else line.split()
    except OSError:
        return []
    return []


def naming_hint(path: Path, sniffed: Sniffed, option: str = "--columns") -> str:
    """Return how to name the columns of a headerless file: as many names as it has columns.

    The first row decides the time: epoch seconds beside a nanoseconds part (sec, nsec), one
    time column (t), or none (then --rate).
    """
    width = sniffed.width
    cells = [c.strip() for c in _first_row(path, sniffed)]
    numbers = [float(c) if is_number(c) else math.nan for c in cells]
    names: list[str] = []
    time = ""
    if option == "--pose-columns":  # a pose file: time, position, then the orientation
        names = ["t", "x", "y", "z", "qx", "qy", "qz", "qw"] if width >= 8 else ["t", "x", "y", "z", "yaw"]
        names = names[:width] + [f"c{k + 1}" for k in range(len(names), width)]
        return f"name its {width} columns with {option}, e.g. {option} {','.join(names)}"
    if (
        width >= 8
        and len(numbers) >= 2
        and numbers[0] >= 1e8
        and 0 <= numbers[1] < 1e9
        and numbers[1] == int(numbers[1])
    ):
        names, time = ["sec", "nsec"], " --time-col sec+nsec"
    elif width >= 7:
        names = ["t"]
    names += list(WRENCH)[: max(0, width - len(names))]
    names += [f"c{k + 1}" for k in range(len(names), width)]
    rate = " and give --rate HZ (there is no time column)" if width <= 6 else ""
    return f"name its {width} columns with {option}, e.g. {option} {','.join(names)}{time}{rate}"


def _clean_names(header: list[str]) -> list[str]:
    names: list[str] = []
    seen: dict[str, int] = {}
    for i, raw in enumerate(header):
        name = raw.strip() or f"column{i}"
        if name in seen:
            seen[name] += 1
            name = f"{name}.{seen[name]}"
        else:
            seen[name] = 0
        names.append(name)
    return names


def _load_whitespace(
    path: Path, sniffed: Sniffed, names: list[str]
) -> tuple[pa.Table, list[str], int, dict[int, str]]:
    rows: list[list[float]] = []
    malformed = 0
    with path.open(encoding=sniffed.encoding, errors="replace") as stream:
        for i, line in enumerate(stream):
            if i < sniffed.data_line or not line.strip():
                continue
            cells = line.split()
            if len(cells) != len(names) or not all(is_number(c) for c in cells):
                malformed += 1
                continue
            rows.append([float(c) for c in cells])
    matrix = np.array(rows, dtype=np.float64).reshape(-1, len(names))
    table = pa.table({n: matrix[:, i] for i, n in enumerate(names)})
    return table, names, malformed, {}


def _load_blocks(
    path: Path, sniffed: Sniffed, names: list[str]
) -> tuple[pa.Table, list[str], int, dict[int, str]]:
    """Read a UCI-style file: each one-word line labels the block of numeric rows below it."""
    rows: list[list[float]] = []
    blocks: list[int] = []
    labels: dict[int, str] = {}
    malformed = 0
    block = -1
    with path.open(encoding=sniffed.encoding, errors="replace") as stream:
        for line in stream:
            cells = line.split()
            if not cells:
                continue
            if len(cells) == 1 and not is_number(cells[0]):
                block += 1
                labels[block] = cells[0]
            elif len(cells) == len(names) and block >= 0 and all(is_number(c) for c in cells):
                rows.append([float(c) for c in cells])
                blocks.append(block)
            else:
                malformed += 1
    matrix = np.array(rows, dtype=np.float64).reshape(-1, len(names))
    columns: dict[str, Any] = {n: matrix[:, i] for i, n in enumerate(names)}
    columns[BLOCK_COL] = np.array(blocks, dtype=np.int64)
    return pa.table(columns), [*names, BLOCK_COL], malformed, labels


def floats(column: pa.ChunkedArray) -> Array:
    """Return a column as float64 with NaN for nulls; text that is no number becomes NaN."""
    if pa.types.is_floating(column.type) or pa.types.is_integer(column.type):
        return np.asarray(column.cast(pa.float64()).to_numpy(zero_copy_only=False))
    if pa.types.is_null(column.type):
        return np.full(len(column), np.nan)
    text = np.asarray(column.cast(pa.string()).to_numpy(zero_copy_only=False), dtype=object)
    out = np.full(len(text), np.nan)
    for i, cell in enumerate(text):
        if cell is not None and is_number(str(cell)):
            out[i] = float(str(cell))
    return out
