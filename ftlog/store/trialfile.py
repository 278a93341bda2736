"""One Parquet file of a dataset (a trial, the index): written atomically with checksums, read back verified.

Every data page carries a CRC (Parquet's page checksum), verified on every read; the footer
carries a digest of the schema, the row count and ftlog's metadata. A flipped byte is an error
that names the file, never a changed value.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ftlog.core.arrow import arrow_file, table_from_columns, to_numpy
from ftlog.core.names import is_utf8
from ftlog.core.parts import Parts
from ftlog.core.schema import Trial, TrialMeta
from ftlog.errors import DatasetError, SchemaError
from ftlog.store.recovery import temp_prefix

INDEX = "index.parquet"  # a dataset's index, beside its trial files
META_KEY = b"ftlog"
CHECK_KEY = b"ftlog.check"  # the footer's digest (see `_digest`)
_UMASK = os.umask(0o22)
os.umask(_UMASK)
DAMAGED = "restore it from a copy, or remove it and convert its source again"


def encodings(schema: pa.Schema) -> dict[str, str]:
    """Return the Parquet encoding of each numeric column: floats byte-split, integers delta-coded.

    Sensor doubles split into byte planes compress well (the sign and exponent bytes barely
    change) and counters and nanosecond stamps are near-constant steps: with LZ4, a trial of
    1 M samples is written in 0.15 s to 46 MB, where plain ZSTD took 0.26 s to 54 MB.
    """
    chosen = {}
    for field in schema:
        if pa.types.is_floating(field.type):
            chosen[field.name] = "BYTE_STREAM_SPLIT"
        elif pa.types.is_int32(field.type) or pa.types.is_int64(field.type):
            chosen[field.name] = "DELTA_BINARY_PACKED"
    return chosen


OPTIONS = {"compression": "lz4", "use_dictionary": False}  # with `encodings`: ftlog's one way to write


@contextmanager
def _atomic(path: Path, named: Callable[[], Path] | None = None) -> Iterator[str]:
    """Yield a temporary name beside `path`, renamed to it (or to `named()`) when the block ends well."""
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=temp_prefix(path.name), suffix=".tmp", dir=path.parent)
        os.close(fd)
        yield tmp
        Path(tmp).chmod(0o666 & ~_UMASK)
        Path(tmp).replace(path if named is None else named())
    except BaseException:  # Ctrl-C included: no temporary file is left behind
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        raise


def write_atomic(table: pa.Table, path: Path) -> None:
    """Write a Parquet file under a temporary name in the same folder, then rename it."""
    with _atomic(path) as tmp:
        write_parquet(table, tmp, **OPTIONS, column_encoding=encodings(table.schema))


def write_parts(parts: Parts, folder: Path, name: Callable[[TrialMeta], str]) -> str:
    """Write a trial given in parts to one Parquet file in `folder`, a row group per part, atomically.

    Memory holds one part: the metadata, known once the last part has passed, goes into the
    footer at the end, with the digest of what the footer then says; the file is then given
    the name `name(meta)`, which is returned.
    """
    path = folder / "parts.parquet"  # the temporary name's stem
    with _atomic(path, lambda: folder / name(parts.meta)) as tmp, arrow_file(tmp, "wb") as sink:
        writer: pq.ParquetWriter | None = None
        try:
            for part in parts:
                table = table_from_columns(part.to_dict())
                if writer is None:
                    writer = pq.ParquetWriter(sink, table.schema, write_page_checksum=True, **OPTIONS,
                                              column_encoding=encodings(table.schema))  # fmt: skip
                elif not table.schema.equals(writer.schema):
                    raise SchemaError(f"{path}: a part of the trial has the columns {table.column_names}, "
                                      f"its first part {writer.schema.names}")  # fmt: skip
                writer.write_table(table, row_group_size=len(table))
            if writer is None:
                raise SchemaError(f"{path}: a trial of no parts")
            footer = {META_KEY: json.dumps(parts.meta.to_dict(), allow_nan=False, sort_keys=True).encode()}
            writer.add_key_value_metadata(
                {**footer, CHECK_KEY: _digest(writer.schema, parts.samples, footer)}
            )
        finally:
            if writer is not None:
                writer.close()
    return name(parts.meta)


def is_trial(path: Path) -> bool:
    """Return True for a Parquet file that carries ftlog's trial metadata."""
    try:
        with arrow_file(path) as source:
            return META_KEY in (
                pq.ParquetFile(source).metadata.metadata or {}
            )  # the footer (parts: at its end)
    except (pa.ArrowException, OSError, UnicodeDecodeError):
        return False


def trial_table(trial: Trial) -> pa.Table:
    """Return the trial as an Arrow table with its metadata in the key-value metadata."""
    arrays = trial.to_dict()
    table = table_from_columns(arrays)
    meta = json.dumps(trial.meta.to_dict(), allow_nan=False, sort_keys=True)
    return table.replace_schema_metadata({META_KEY: meta.encode()})


def write_trial(trial: Trial, path: Path | str) -> None:
    """Write one trial to a Parquet file, atomically."""
    write_atomic(trial_table(trial), Path(path))


def read_meta(path: Path | str) -> TrialMeta:
    """Read a trial's metadata from its Parquet footer, without its samples."""
    path = Path(path)
    opened = open_checked(path, lambda p: open_parquet(p, p))
    return _meta_of(opened.metadata.metadata, path)


def read_trial(path: Path | str, data: bytes | None = None) -> Trial:
    """Read one trial back from its Parquet file (or from its bytes, `path` naming them in messages)."""
    path = Path(path)
    opened = open_checked(path, lambda p: open_parquet(p if data is None else pa.BufferReader(data), p))
    meta = _meta_of(opened.metadata.metadata, path)
    table = open_checked(path, lambda _: opened.read())
    columns = {name: to_numpy(table.column(name)) for name in table.column_names}
    try:
        return Trial(columns, meta)
    except SchemaError as exc:
        raise DatasetError(f"{path}: {exc}") from exc


def open_checked(path: Path, reader: Any) -> Any:  # noqa: ANN401 - pyarrow is untyped
    """Return `reader(path)`; a missing, unreadable or damaged file is a DatasetError naming it."""
    try:
        return reader(path)
    except FileNotFoundError:
        raise DatasetError(f"{path}: no such file") from None
    except (pa.ArrowException, OSError, UnicodeDecodeError) as exc:
        said = " ".join(str(exc).split())  # pyarrow's messages run over several lines
        if "checksum" in said.lower():
            raise DatasetError(f"{path}: damaged: a page does not match its checksum; {DAMAGED}") from None
        raise DatasetError(f"{path}: not a readable Parquet file ({said})") from None


def _meta_of(footer: dict[bytes, bytes] | None, path: Path) -> TrialMeta:
    """Return the trial metadata of a footer's key-value pairs (verified against its digest)."""
    raw = (footer or {}).get(META_KEY)
    if raw is None:
        raise DatasetError(f"{path}: a Parquet file without ftlog metadata (not an ftlog trial)")
    try:
        return TrialMeta.from_dict(json.loads(raw))
    except (ValueError, TypeError, KeyError, AttributeError, SchemaError) as exc:
        raise DatasetError(f"{path}: damaged ftlog metadata ({type(exc).__name__}: {exc})") from None


def _digest(schema: pa.Schema, rows: int, footer: dict[bytes, bytes] | None) -> bytes:
    """Return the digest of what a footer says: column names and types, row count, its key-value pairs."""
    h = hashlib.sha256(str(rows).encode())
    for field in schema:
        h.update(f"\0{field.name}\0{field.type}".encode())
    for key, value in sorted((footer or {}).items()):
        if key != CHECK_KEY and not key.startswith(b"ARROW:"):
            h.update(b"\0" + key + b"\0" + value)
    return h.hexdigest()[:32].encode()


def checked(table: pa.Table) -> pa.Table:
    """Return the table with its footer digest in the key-value metadata."""
    meta = {k: v for k, v in (table.schema.metadata or {}).items() if k != CHECK_KEY}
    table = table.replace_schema_metadata(meta)
    return table.replace_schema_metadata({**meta, CHECK_KEY: _digest(table.schema, table.num_rows, meta)})


def write_parquet(table: pa.Table, where: Any, **options: Any) -> None:  # noqa: ANN401 - a path or a stream
    """Write a table with page checksums and the footer's digest (ftlog's one way to write Parquet)."""
    if isinstance(where, str | Path):
        with arrow_file(where, "wb") as sink:
            pq.write_table(checked(table), sink, write_page_checksum=True, **options)
        return
    pq.write_table(checked(table), where, write_page_checksum=True, **options)


def open_parquet(source: Any, name: object) -> pq.ParquetFile:  # noqa: ANN401 - a path or a buffer
    """Open a Parquet file whose pages are verified as read, its footer checked against its digest."""
    if isinstance(source, str | Path) and not is_utf8(str(source)):
        source = pa.PythonFile(Path(source).open("rb"), mode="r")  # noqa: SIM115 - the ParquetFile owns it
    opened = pq.ParquetFile(source, page_checksum_verification=True)
    footer = opened.metadata.metadata  # the raw key-value pairs: what ftlog reads its metadata from
    stored = (footer or {}).get(CHECK_KEY)
    if stored is not None and stored != _digest(opened.schema_arrow, opened.metadata.num_rows, footer):
        raise DatasetError(
            f"{name}: damaged: its footer does not match its checksum (a flipped byte, or a rewrite by "
            f"another tool that kept ftlog's metadata); {DAMAGED}"
        )
    return opened


__all__ = [
    "CHECK_KEY",
    "META_KEY",
    "checked",
    "encodings",
    "is_trial",
    "open_checked",
    "open_parquet",
    "read_meta",
    "read_trial",
    "trial_table",
    "write_atomic",
    "write_parquet",
    "write_parts",
    "write_trial",
]
