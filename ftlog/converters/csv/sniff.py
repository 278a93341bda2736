"""Sniffing a delimited text file: delimiter, preamble, header row, sample rate and block layouts."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ftlog.errors import FormatError

HEAD_BYTES = 256 * 1024
DELIMITERS = (",", ";", "\t", "|")
_NUMBER = re.compile(r"\s*[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?\s*")
_RATE = re.compile(
    r"(?:freq(?:uency)?|rate|fs|sampl\w*)\D{0,12}?(\d+(?:\.\d+)?)\s*(k?hz)?|(\d+(?:\.\d+)?)\s*(k?hz)\b",
    re.IGNORECASE,
)
_PROSE_SPLIT = re.compile(r".*(?:-->|=>|:)\s*")


@dataclass
class Sniffed:
    """What the head of a text file says about its layout."""

    delimiter: str | None  # None: runs of white space
    header: list[str] | None  # None: no header row
    data_line: int  # index of the first data line
    width: int
    preamble: list[str] = field(default_factory=list)
    rate: float | None = None  # a sample rate stated in the preamble
    decimal: str = "."
    blocks: bool = False  # a label line before each block of numeric rows (UCI style)
    encoding: str = "utf-8-sig"


def read_head(path: Path) -> tuple[str, str]:
    """Return the first bytes of a file as text, or raise FormatError for binary files."""
    try:
        with path.open("rb") as stream:
            raw = stream.read(HEAD_BYTES)
    except OSError as exc:
        raise FormatError(f"{path}: cannot read ({exc.strerror})") from exc
    if not raw.strip():
        raise FormatError(f"{path}: the file is empty")
    if b"\0" in raw:
        raise FormatError(f"{path}: a binary file, not delimited text")
    encoding = _encoding(raw)
    text = raw.decode(encoding, errors="replace")
    if len(raw) == HEAD_BYTES and "\n" in text:
        text = text[: text.rindex("\n")]  # drop a partial last line
    return text, encoding


def _encoding(raw: bytes) -> str:
    """Return 'utf-8-sig' for UTF-8 text, else 'latin-1' (older lab PCs write that)."""
    try:
        raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        if exc.start < len(raw) - 4:  # not just a character cut at the end of the head
            return "latin-1"
    return "utf-8-sig"


def is_number(cell: str, decimal: str = ".") -> bool:
    """Return True when a cell holds one number."""
    if decimal != ".":
        cell = cell.replace(decimal, ".")
    return _NUMBER.fullmatch(cell) is not None


def split(line: str, delimiter: str | None) -> list[str]:
    """Split one line into cells."""
    if delimiter is None:
        return line.split()
    return line.split(delimiter)


def _numeric_share(cells: list[str], decimal: str) -> float:
    filled = [c for c in cells if c.strip()]
    if not filled:
        return 0.0
    return sum(is_number(c, decimal) for c in filled) / len(filled)


def _choose_delimiter(lines: list[str]) -> str | None:
    tail = lines[-min(len(lines), 50) :]
    best: tuple[int, str | None] = (0, None)
    for delimiter in DELIMITERS:
        counts = [line.count(delimiter) for line in tail]
        if counts and min(counts) > 0 and len(set(counts)) == 1 and counts[0] > best[0]:
            best = (counts[0], delimiter)
    if best[1] is not None:
        return best[1]
    for delimiter in DELIMITERS:  # ragged lines (empty trailing cells, a short last line)
        counts = [line.count(delimiter) for line in tail]
        if counts and sum(c > 0 for c in counts) >= 0.9 * len(counts):
            return delimiter
    return None


def sniff(path: Path) -> Sniffed:
    """Find the layout of a delimited text file from its head."""
    text, encoding = read_head(path)
    raw_lines = [line.rstrip("\r") for line in text.split("\n")]
    numbered = [(i, line) for i, line in enumerate(raw_lines) if line.strip()]
    lines = [line for _, line in numbered]
    if not lines:
        raise FormatError(f"{path}: the file is empty")
    if _is_blocks(lines):
        width = len(lines[1].split())
        return Sniffed(delimiter=None, header=None, data_line=0, width=width, blocks=True, encoding=encoding)
    delimiter = _choose_delimiter(lines)
    decimal = "," if delimiter == ";" and _uses_decimal_comma(lines) else "."
    first_data = next(
        (i for i, line in enumerate(lines) if _numeric_share(split(line, delimiter), decimal) >= 0.5),
        None,
    )
    if first_data is None:
        raise FormatError(f"{path}: no numeric rows found in the first {len(lines)} lines")
    width = len(split(lines[first_data], delimiter))
    header_cells: list[str] | None = None
    preamble = lines[:first_data]
    if preamble:
        candidate = split(preamble[-1], delimiter)
        if len(candidate) >= width - 1 and len(candidate) > 1:
            header_cells = [c.strip().strip('"').strip() for c in candidate]
            preamble = preamble[:-1]
            prose = _PROSE_SPLIT.match(header_cells[0])
            if prose:  # 'Freq 1000 --> Features: time' -> preamble 'Freq 1000', header 'time'
                preamble = [*preamble, header_cells[0][: prose.end()]]
                header_cells[0] = header_cells[0][prose.end() :].strip()
    rate = _stated_rate(" ".join(preamble))
    return Sniffed(
        delimiter=delimiter,
        header=header_cells,
        data_line=numbered[first_data][0],
        width=width,
        preamble=preamble,
        rate=rate,
        decimal=decimal,
        encoding=encoding,
    )


def _uses_decimal_comma(lines: list[str]) -> bool:
    sample = lines[-min(len(lines), 20) :]
    cells = [c.strip() for line in sample for c in line.split(";")]
    with_comma = sum(bool(re.fullmatch(r"[-+]?\d+,\d+", c)) for c in cells)
    with_point = sum(bool(re.fullmatch(r"[-+]?\d+\.\d+", c)) for c in cells)
    return with_comma > with_point


def _stated_rate(text: str) -> float | None:
    match = _RATE.search(text)
    if match is None:
        return None
    number = match.group(1) or match.group(3)
    unit = (match.group(2) or match.group(4) or "hz").lower()
    return float(number) * (1000.0 if unit == "khz" else 1.0)


def _is_blocks(lines: list[str]) -> bool:
    """Return True for UCI-style files: a one-word label line, then rows of numbers, repeated."""
    first = lines[0].split()
    if len(first) != 1 or is_number(first[0]) or len(lines) < 3:
        return False
    rows = lines[1:]
    labels = [line for line in rows if len(line.split()) == 1 and not is_number(line.strip())]
    numeric = [line for line in rows if all(is_number(c) for c in line.split())]
    widths = {len(line.split()) for line in numeric}
    return bool(numeric) and len(widths) == 1 and len(labels) + len(numeric) == len(rows) and widths.pop() > 1
