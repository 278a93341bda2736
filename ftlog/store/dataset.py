"""Datasets on disk: one Parquet file per trial plus index.parquet, written atomically."""

from __future__ import annotations

import json
import os
import shutil
from collections import Counter
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ftlog.core.arrow import table_from_rows
from ftlog.core.names import safe_name
from ftlog.core.parts import Parts
from ftlog.core.schema import POSE, WRENCH, Trial
from ftlog.errors import DatasetError
from ftlog.store.journal import commit, dead_journals, journaled
from ftlog.store.recovery import STAGE, locked, remove_stale, stage_folder
from ftlog.store.trialfile import (
    INDEX,
    is_trial,
    open_checked,
    open_parquet,
    read_meta,
    read_trial,
    write_atomic,
    write_parts,
    write_trial,
)

SUFFIX = ".parquet"
RRD = ".rrd"  # the trial files of the rrd sink (a convert into X.rrd goes through a dataset of them)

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


def _inside(file: str) -> bool:
    """Return True for the name of a trial file directly inside a dataset folder (no path, not the index)."""
    return Path(file).name == file and file not in {"", ".", "..", INDEX} and file.endswith((SUFFIX, RRD))


def _holds(root: Path, row: dict[str, Any], size: int) -> bool:
    """Return True when the file a journal row names is in `root` as written: its size, a trial's metadata."""
    name = str(row.get("file"))
    if not _inside(name):
        return False
    path = root / name
    try:
        if not path.is_file() or path.stat().st_size != size:
            return False
        if path.suffix != SUFFIX:
            return True  # a Rerun recording of the rrd sink: its size says it
        meta = json.dumps(read_meta(path).to_dict(), allow_nan=False, sort_keys=True)
    except (OSError, DatasetError):
        return False
    return meta == row.get("meta")


def _read_index(path: Path, columns: Sequence[str] | None, rows: int | None) -> pa.Table:
    index = open_parquet(path, path)
    present = index.schema_arrow.names
    wanted = None if columns is None else [c for c in present if c in {"id", "file", *columns}]
    if rows is None:
        return index.read(columns=wanted)
    batches = index.iter_batches(batch_size=max(1, rows), columns=wanted)
    first = next(batches, None)
    return pa.Table.from_batches([first]) if first is not None else index.schema_arrow.empty_table()


def index_row(trial: Trial, file: str, samples: int | None = None) -> dict[str, Any]:
    """Return the index.parquet row that describes a trial stored in `file`.

    `samples`: the trial is the summary of one written in parts (`ftlog.core.parts`), of this many.
    """
    meta = trial.meta
    offset = meta.offset
    return {
        "id": meta.id,
        "file": file,
        "samples": len(trial) if samples is None else samples,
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


def check_index(table: pa.Table, where: str, fix: str) -> None:
    """Refuse, in one line, an index naming a file outside the dataset, an id twice, or one file twice.

    The one check of every index, a local index.parquet or the fragments of one at a URL.
    """
    missing = [name for name in ("id", "file") if name not in table.column_names]
    if missing:
        raise DatasetError(f"{where}: not an ftlog index (no {', '.join(missing)} column)")
    ids = table.column("id").to_pylist()
    if len(set(ids)) != len(ids):
        twice = sorted(str(i) for i, n in Counter(ids).items() if n > 1)
        raise DatasetError(f"{where}: the index lists trial {twice[0]!r} more than once; {fix}")
    files = [str(f) for f in table.column("file").to_pylist()]
    for trial_id, file in zip(ids, files, strict=True):
        if trial_id is None or not _inside(file):
            raise DatasetError(
                f"{where}: the index names {file!r}, not a trial file inside the dataset; {fix}"
            )
    shared = sorted(f for f, n in Counter(f.lower() for f in files).items() if n > 1)
    if shared:
        raise DatasetError(f"{where}: two trials of the index share the file {shared[0]!r}; {fix}")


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
            foreign = [name for name in strangers if not (name.endswith(SUFFIX) and is_trial(path / name))]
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
        """Finish or clean what crashed writers left (a writer's step, never a reader's); return what changed.

        Scratch of dead processes is removed; the rows of a dead process's commit journal whose
        files are in place are listed. No other file is ever adopted (see ftlog.store.journal).
        """
        if not self.root.is_dir() or not os.access(self.root, os.W_OK):
            return []
        with locked(self.root):
            changed = [f"listed {row['file']}" for row in self.adopt_journals()]
            changed += [f"removed {name}" for name in remove_stale(self.root)]
        return changed

    def adopt_journals(self, *, dry_run: bool = False) -> list[dict[str, Any]]:
        """List the rows of dead journals whose files still hold what the journal says (the lock is held)."""
        adopted: list[dict[str, Any]] = []
        for journal in dead_journals(self.root):
            listed = {str(r["id"]): r for r in self.index().to_pylist()}
            rows = [
                row
                for row, size in journaled(journal)
                if listed.get(str(row.get("id"))) != row and _holds(self.root, row, size)
            ]
            if not dry_run:
                if rows:
                    self._merge(rows)
                journal.unlink(missing_ok=True)
            adopted += rows
        return adopted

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
        if any(not (p.name.endswith(SUFFIX) and is_trial(p)) for p in visible):
            return False
        return bool(visible) or any(p.name.startswith((STAGE, ".ftlog-")) for p in entries)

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
        try:
            table = open_checked(path, lambda p: _read_index(p, columns, rows))
        except DatasetError as exc:
            raise DatasetError(
                f"{exc}; `ftlog repair {self.root}` rebuilds it from the trial files"
            ) from None
        try:
            table.validate(full=True)  # invalid UTF-8 and the like, found here rather than later
        except (pa.ArrowException, UnicodeDecodeError) as exc:
            raise DatasetError(
                f"{path}: a damaged index ({exc}); rebuild it with `ftlog repair {self.root}`"
            ) from None
        check_index(table, str(path), f"`ftlog repair {self.root}` rebuilds it from the trial files")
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
                f"{trial.meta.id!r}; `ftlog repair {self.root}` says what it would mend"
            )
        return trial

    def __getitem__(self, trial_id: str) -> Trial:
        index = self.index()
        ids = index.column("id").to_pylist()
        if trial_id not in ids:
            raise DatasetError(f"{self.root}: no trial {trial_id!r}")
        return self._read(trial_id, str(index.column("file")[ids.index(trial_id)]))

    def write(self, trials: Iterable[Trial]) -> list[dict[str, Any]]:
        """Write trials (replacing those with the same id) and update the index; return their rows.

        The files are written into a stage folder first, then committed under the lock with names
        that no other trial holds (see ftlog.store.journal).
        """
        stage = stage_folder(self.root)
        try:
            staging = Dataset(stage)
            staged = [(stage / row["file"], row) for row in (staging.write_file(t) for t in trials)]
            return self.commit(staged)
        finally:
            shutil.rmtree(stage, ignore_errors=True)

    def commit(self, staged: Sequence[tuple[Path, dict[str, Any]]]) -> list[dict[str, Any]]:
        """Move staged (file, index row) pairs into the dataset and list them; return the rows committed."""
        with locked(self.root):
            listed = {str(r["id"]): str(r["file"]) for r in self.index(columns=("file",)).to_pylist()}
            return commit(self.root, staged, listed, self._merge)

    def write_file(self, trial: Trial | Parts) -> dict[str, Any]:
        """Write one trial's file under its own name, not touching the index; return its index row.

        For a stage folder: files enter a dataset through `commit`. A trial in parts is written
        part by part (its id, which names the file, is its first part's).
        """
        if isinstance(trial, Parts):
            name = write_parts(trial, self.root, lambda meta: file_name(meta.id))
            return index_row(trial.summary, name, samples=trial.samples)
        name = file_name(trial.meta.id)
        write_trial(trial, self.root / name)
        return index_row(trial, name)

    def rewrite(self, trial: Trial, file: str) -> dict[str, Any]:
        """Write a listed trial again into the file the index names for it (a label); return its new row."""
        write_trial(trial, self.file_path(file))
        return index_row(trial, file)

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


__all__ = [
    "INDEX",
    "INDEX_SCHEMA",
    "RRD",
    "SUFFIX",
    "Dataset",
    "check_index",
    "file_name",
    "index_row",
    "read_meta",  # the trial file's own functions, from ftlog.store.trialfile
    "read_trial",
    "write_atomic",
    "write_trial",
]
