"""Datasets on disk: one Parquet file per trial plus index.parquet, written atomically."""

from __future__ import annotations

import json
import os
import tempfile
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ftlog.arrow import table_from_columns, table_from_rows, to_numpy
from ftlog.errors import DatasetError, SchemaError
from ftlog.names import safe_name
from ftlog.recovery import locked, remove_stale, temp_prefix
from ftlog.schema import POSE, WRENCH, Trial, TrialMeta

META_KEY = b"ftlog"
INDEX = "index.parquet"
SUFFIX = ".parquet"
_UMASK = os.umask(0o22)
os.umask(_UMASK)

INDEX_SCHEMA = pa.schema(
    [
        ("id", pa.string()),
        ("file", pa.string()),
        ("samples", pa.int64()),
        ("duration", pa.float64()),
        ("sample_rate", pa.float64()),
        ("shape_sides", pa.int64()),
        ("offset_x", pa.float64()),
        ("offset_y", pa.float64()),
        ("offset_angle", pa.float64()),
        ("clearance", pa.float64()),
        ("has_pose", pa.bool_()),
        ("source_file", pa.string()),
        ("source_format", pa.string()),
        ("labels", pa.string()),
        ("meta", pa.string()),
        ("warnings", pa.int64()),  # notes that say WARNING (implausible values, …)
        *((f"{name}_{end}", pa.float64()) for name in (*WRENCH, *POSE) for end in ("min", "max")),
    ]
)  # the channel ranges let `info` sum up 10^5 trials from the index alone


def file_name(trial_id: str) -> str:
    """Return the file name of a trial: its id when that is a safe name, else a slug + hash."""
    return safe_name(trial_id) + SUFFIX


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


def write_atomic(table: pa.Table, path: Path) -> None:
    """Write a Parquet file under a temporary name in the same folder, then rename it."""
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(prefix=temp_prefix(path.name), suffix=".tmp", dir=path.parent)
        os.close(fd)
        pq.write_table(
            table, tmp, compression="lz4", use_dictionary=False, column_encoding=encodings(table.schema)
        )
        Path(tmp).chmod(0o666 & ~_UMASK)
        Path(tmp).replace(path)
    except BaseException:  # Ctrl-C included: no temporary file is left behind
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
        raise


def _is_trial(path: Path) -> bool:
    """Return True for a Parquet file that carries ftlog's trial metadata."""
    try:
        return META_KEY in (pq.read_schema(path).metadata or {})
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
    schema = _open(path, pq.read_schema)
    return _meta_of(schema, path)


def read_trial(path: Path | str, data: bytes | None = None) -> Trial:
    """Read one trial back from its Parquet file (or from its bytes, `path` naming them in messages)."""
    path = Path(path)
    table = _open(path, lambda p: pq.ParquetFile(p if data is None else pa.BufferReader(data)).read())
    meta = _meta_of(table.schema, path)
    columns = {name: to_numpy(table.column(name)) for name in table.column_names}
    try:
        return Trial(columns, meta)
    except SchemaError as exc:
        raise DatasetError(f"{path}: {exc}") from exc


def _read_index(path: Path, columns: Sequence[str] | None, rows: int | None) -> pa.Table:
    index = pq.ParquetFile(path)
    present = index.schema_arrow.names
    wanted = None if columns is None else [c for c in present if c in {"id", "file", *columns}]
    if rows is None:
        return index.read(columns=wanted)
    batches = index.iter_batches(batch_size=max(1, rows), columns=wanted)
    first = next(batches, None)
    return pa.Table.from_batches([first]) if first is not None else index.schema_arrow.empty_table()


def _open(path: Path, reader: Any) -> Any:  # noqa: ANN401 - pyarrow is untyped
    try:
        return reader(path)
    except FileNotFoundError:
        raise DatasetError(f"{path}: no such file") from None
    except (pa.ArrowException, OSError, UnicodeDecodeError) as exc:
        raise DatasetError(f"{path}: not a readable Parquet file ({exc})") from exc


def _meta_of(schema: pa.Schema, path: Path) -> TrialMeta:
    raw = (schema.metadata or {}).get(META_KEY)
    if raw is None:
        raise DatasetError(f"{path}: a Parquet file without ftlog metadata (not an ftlog trial)")
    try:
        return TrialMeta.from_dict(json.loads(raw))
    except (ValueError, SchemaError) as exc:
        raise DatasetError(f"{path}: damaged ftlog metadata ({exc})") from exc


def index_row(trial: Trial, file: str) -> dict[str, Any]:
    """Return the index.parquet row that describes a trial stored in `file`."""
    meta = trial.meta
    offset = meta.offset
    return {
        "id": meta.id,
        "file": file,
        "samples": len(trial),
        "duration": trial.duration,
        "sample_rate": meta.sample_rate,
        "shape_sides": meta.shape_sides,
        "offset_x": offset.x if offset else None,
        "offset_y": offset.y if offset else None,
        "offset_angle": offset.angle if offset else None,
        "clearance": meta.clearance,
        "has_pose": any(bool(np.isfinite(trial[k]).any()) for k in POSE),
        "source_file": meta.source.file,
        "source_format": meta.source.format,
        "labels": json.dumps(meta.labels, sort_keys=True),
        "meta": json.dumps(meta.to_dict(), allow_nan=False, sort_keys=True),
        "warnings": sum("WARNING" in note for note in meta.source.notes),
        **_ranges(trial),
    }


def _ranges(trial: Trial) -> dict[str, float | None]:
    """Return the min and max of every F/T and pose channel (None for a channel with no finite value)."""
    out: dict[str, float | None] = {}
    for name in (*WRENCH, *POSE):
        values = trial[name]
        finite = values[np.isfinite(values)]
        out[f"{name}_min"] = float(finite.min()) if len(finite) else None
        out[f"{name}_max"] = float(finite.max()) if len(finite) else None
    return out


class Dataset:
    """A folder of trials: `index.parquet` lists them, one Parquet file holds each."""

    def __init__(self, root: Path | str) -> None:
        self.root = Path(root)

    def __repr__(self) -> str:
        return f"Dataset({str(self.root)!r}, trials={len(self)})"

    @classmethod
    def create(cls, root: Path | str) -> Dataset:
        """Open a dataset for writing, making the folder; refuse a folder that holds other things."""
        path = Path(root)
        if path.exists() and not path.is_dir():
            raise DatasetError(f"{path} exists and is a file; the output must be a folder")
        if path.is_dir() and not (path / INDEX).exists():
            strangers = [p.name for p in path.iterdir() if not p.name.startswith(".")]
            foreign = [name for name in strangers if not (name.endswith(SUFFIX) and _is_trial(path / name))]
            if foreign:
                raise DatasetError(
                    f"{path} exists and is not an ftlog dataset (it holds {foreign[0]!r}); "
                    "choose a new or empty folder"
                )
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise DatasetError(f"{path}: cannot make the dataset folder ({exc.strerror})") from None
        if not os.access(path, os.W_OK | os.X_OK):
            raise DatasetError(f"{path}: the dataset folder is not writable")
        dataset = cls(path)
        dataset.recover()  # what an interrupted run left: its scratch entries, its unindexed trials
        return dataset

    def recover(self) -> list[str]:
        """Clean what crashed writers left and index the trial files they left out; return what changed."""
        if not self.root.is_dir() or not os.access(self.root, os.W_OK):
            return []
        with locked(self.root):
            changed = [f"removed {name}" for name in remove_stale(self.root)]
            listed = set(self.index(columns=("file",)).column("file").to_pylist())
            with os.scandir(self.root) as entries:
                names = [e.name for e in entries if e.name.endswith(SUFFIX) and e.name != INDEX]
            orphans = [self.root / name for name in sorted(names) if name not in listed]
            rows = []
            for path in orphans:
                try:
                    rows.append(index_row(read_trial(path), path.name))
                except DatasetError:
                    continue  # not a trial of ours: left as it is
            if rows:
                self._merge(rows)
                changed += [f"indexed {row['file']}" for row in rows]
        return changed

    @classmethod
    def is_interrupted(cls, root: Path | str) -> bool:
        """Return True for a folder a convert was killed in before its first index commit.

        It holds ftlog's scratch entries or trial files, and nothing else that is not hidden.
        """
        path = Path(root)
        if not path.is_dir() or (path / INDEX).exists():
            return False
        try:
            entries = list(path.iterdir())
        except OSError:
            return False
        visible = [p for p in entries if not p.name.startswith(".")]
        if any(not (p.name.endswith(SUFFIX) and _is_trial(p)) for p in visible):
            return False
        return bool(visible) or any(p.name.startswith((".stage-", ".ftlog-")) for p in entries)

    @classmethod
    def is_dataset(cls, root: Path | str) -> bool:
        """Return True when `root` is a dataset folder."""
        return (Path(root) / INDEX).is_file()

    def index(self, columns: Sequence[str] | None = None, rows: int | None = None) -> pa.Table:
        """Return the index table (one row per trial), empty for a new dataset.

        `columns` (with id and file always) and `rows` (the first ones) read part of a large index:
        the metadata column of 10^5 trials is most of its bytes.
        """
        path = self.root / INDEX
        if not path.exists():
            if not self.root.is_dir():
                raise DatasetError(f"{self.root}: no such dataset folder")
            return table_from_rows([], INDEX_SCHEMA)
        table = _open(path, lambda p: _read_index(p, columns, rows))
        try:
            table.validate(full=True)  # invalid UTF-8 and the like, found here rather than later
        except (pa.ArrowException, UnicodeDecodeError) as exc:
            raise DatasetError(
                f"{path}: a damaged index ({exc}); rebuild it with Dataset.reindex()"
            ) from None
        missing = [name for name in ("id", "file") if name not in table.column_names]
        if missing:
            raise DatasetError(f"{path}: not an ftlog index (no {', '.join(missing)} column)")
        ids = table.column("id").to_pylist()
        if len(set(ids)) != len(ids):
            twice = sorted(i for i, n in Counter(ids).items() if n > 1)
            raise DatasetError(f"{path}: the index lists trial {twice[0]!r} more than once; it is damaged")
        return table

    def ids(self) -> list[str]:
        """Return the trial ids in index order."""
        return [str(v) for v in self.index().column("id").to_pylist()]

    def __len__(self) -> int:
        return int(self.index().num_rows)

    def file_path(self, file: str) -> Path:
        """Return the path of a trial file the index names; refuse a name that leaves the folder."""
        if Path(file).name != file or file in {"", ".", "..", INDEX} or not file.endswith(SUFFIX):
            raise DatasetError(f"{self.root}: the index names {file!r}, not a trial file inside the dataset")
        return self.root / file

    def __iter__(self) -> Iterator[Trial]:
        index = self.index()
        for trial_id, file in zip(
            index.column("id").to_pylist(), index.column("file").to_pylist(), strict=True
        ):
            yield self._read(str(trial_id), str(file))

    def read_rows(self, rows: Iterable[dict[str, Any]]) -> Iterator[Trial]:
        """Yield the trials of some index rows (those a convert returned), without re-reading the index."""
        for row in rows:
            yield self._read(str(row["id"]), str(row["file"]))

    def _read(self, trial_id: str, file: str) -> Trial:
        """Read the trial an index row names, refusing a file that holds another trial."""
        trial = read_trial(self.file_path(file))
        if trial.meta.id != trial_id:
            raise DatasetError(
                f"{self.root}: the index says {file!r} holds trial {trial_id!r}, but it holds "
                f"{trial.meta.id!r}; run ftlog info on the folder to rebuild its index"
            )
        return trial

    def __getitem__(self, trial_id: str) -> Trial:
        index = self.index()
        ids = index.column("id").to_pylist()
        if trial_id not in ids:
            raise DatasetError(f"{self.root}: no trial {trial_id!r}")
        return self._read(trial_id, str(index.column("file")[ids.index(trial_id)]))

    def write(self, trials: Iterable[Trial]) -> list[dict[str, Any]]:
        """Write trials (replacing those with the same id) and update the index."""
        rows = [self.write_file(trial) for trial in trials]
        self.update_index(rows)
        return rows

    def write_file(self, trial: Trial) -> dict[str, Any]:
        """Write one trial's file without touching the index; return its index row."""
        name = file_name(trial.meta.id)
        write_trial(trial, self.root / name)
        return index_row(trial, name)

    def update_index(self, rows: Sequence[dict[str, Any]]) -> None:
        """Merge rows into index.parquet (same id replaces), atomically, under the commit lock."""
        with locked(self.root):
            self._merge(rows)

    def _merge(self, rows: Sequence[dict[str, Any]]) -> None:
        """Merge rows into the index as it is now (the caller holds the lock)."""
        old = self.index().to_pylist()
        new_ids = {row["id"] for row in rows}
        merged = [row for row in old if row["id"] not in new_ids] + list(rows)
        stale = {str(row["file"]) for row in old if row["id"] in new_ids} - {
            str(row["file"]) for row in merged
        }
        merged.sort(key=lambda row: str(row["id"]))
        write_atomic(table_from_rows(merged, INDEX_SCHEMA), self.root / INDEX)
        for name in stale:  # a trial's file under an older naming rule, replaced by the new one
            if Path(name).name == name and name.endswith(SUFFIX):
                (self.root / name).unlink(missing_ok=True)

    def reindex(self) -> int:
        """Rebuild index.parquet from the trial files' footers; return the number of trials."""
        with locked(self.root):
            rows = []
            for path in sorted(self.root.glob(f"*{SUFFIX}")):
                if path.name == INDEX:
                    continue
                rows.append(index_row(read_trial(path), path.name))
            write_atomic(table_from_rows(rows, INDEX_SCHEMA), self.root / INDEX)
        return len(rows)
