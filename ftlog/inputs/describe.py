"""What a file or dataset holds: trials, rates, durations, channel ranges, topics and metadata."""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from ftlog.core.arrow import to_numpy
from ftlog.core.names import without_userinfo
from ftlog.core.schema import POSE, STAMP, WRENCH, Trial
from ftlog.errors import DatasetError
from ftlog.inputs.read import read_all
from ftlog.inputs.spec import ReadSpec
from ftlog.store.dataset import INDEX_SCHEMA, Dataset
from ftlog.store.remote import RemoteDataset, is_url
from ftlog.store.repair import unlisted_names


def describe_trial(trial: Trial) -> dict[str, Any]:
    """Return a JSON-ready description of one trial."""
    ranges: dict[str, list[float] | None] = {}
    for name in (*WRENCH, *POSE):
        values = trial[name]
        finite = values[np.isfinite(values)]
        ranges[name] = [float(finite.min()), float(finite.max())] if len(finite) else None
    meta = trial.meta.to_dict()
    out: dict[str, Any] = {
        "id": trial.meta.id,
        "samples": len(trial),
        "duration": trial.duration,
        "sample_rate": trial.meta.sample_rate,
        "columns": list(trial.columns),
        "ranges": ranges,
        "has_pose": trial.has_pose,
        "meta": meta,
    }
    if STAMP in trial and len(trial):
        out["start_ns"] = int(trial[STAMP][0])
    return out


def footer_ranges(paths: Sequence[Path | str], fs: Any = None) -> dict[str, list[float] | None]:  # noqa: ANN401
    """Return min and max of every F/T and pose channel over trial files (on `fs` if given), from footers."""
    spans: dict[str, list[float]] = {}
    for path in paths:
        try:
            metadata = pq.ParquetFile(fs.open(path, "rb") if fs is not None else path).metadata
        except (OSError, pa.ArrowInvalid) as exc:
            raise DatasetError(f"{path}: a trial file of the dataset is missing or damaged ({exc})") from None
        names = metadata.schema.names
        for group in range(metadata.num_row_groups):
            for name in (*WRENCH, *POSE):
                if name not in names:
                    continue
                stats = metadata.row_group(group).column(names.index(name)).statistics
                if stats is None or not stats.has_min_max:
                    continue
                low, high = float(stats.min), float(stats.max)
                if name in spans:
                    spans[name] = [min(spans[name][0], low), max(spans[name][1], high)]
                else:
                    spans[name] = [low, high]
    return {name: spans.get(name) for name in (*WRENCH, *POSE)}


def describe_dataset(dataset: Dataset | RemoteDataset, listed: int | None = None) -> dict[str, Any]:
    """Return a JSON-ready description of a dataset, from its index (no samples read).

    The sums, counts and channel ranges are computed over every trial on the index's columns;
    `list` holds the first `listed` trials (all when None), and `warned` counts the trials whose
    notes carry a WARNING. Only rows of an index written before it held channel ranges are
    looked up in their files' footers.
    """
    table = dataset.index(columns=[c for c in INDEX_SCHEMA.names if c not in ("meta", "labels")])
    shown = dataset.index(rows=listed) if listed is not None else dataset.index()
    trials = [_listed(dataset, row) for row in shown.to_pylist()]
    rates = pc.unique(pc.drop_null(table.column("sample_rate"))).to_pylist()
    shapes = Counter(dict(zip(*_counts(table.column("shape_sides")), strict=True)))
    formats = dict(zip(*_counts(pc.cast(table.column("source_format"), pa.string())), strict=True))
    return {
        "kind": "dataset",
        "path": str(dataset.root),
        "trials": table.num_rows,
        "samples": int(pc.sum(table.column("samples")).as_py() or 0),
        "duration": float(pc.sum(table.column("duration")).as_py() or 0.0),
        "sample_rates": sorted(r for r in rates if r),
        "shapes": {str(k or "unknown"): v for k, v in sorted(shapes.items(), key=lambda kv: kv[0] or 1e9)},
        "formats": {str(k): v for k, v in formats.items()},
        "ranges": _index_ranges(dataset, table),
        "warned": _warned(dataset, table),
        "list": trials,
    }


def _warned(dataset: Dataset | RemoteDataset, table: pa.Table) -> int:
    """Return how many trials carry a WARNING note: from the index, or the metadata of an older index."""
    if "warnings" in table.column_names and not table.column("warnings").null_count:
        return int(np.count_nonzero(to_numpy(table.column("warnings")) > 0))  # pc.greater(…, 0) loads pandas
    metas = dataset.index(columns=("meta",)).column("meta")
    return int(pc.sum(pc.match_substring(metas, "WARNING")).as_py() or 0) if len(metas) else 0


def _counts(column: pa.ChunkedArray) -> tuple[list[Any], list[int]]:
    counted = pc.value_counts(column.combine_chunks()) if len(column) else pa.array([], pa.struct([]))
    if not len(counted):
        return [], []
    return counted.field("values").to_pylist(), counted.field("counts").to_pylist()


def _listed(dataset: Dataset | RemoteDataset, row: dict[str, Any]) -> dict[str, Any]:
    try:
        meta = json.loads(row["meta"])
    except (TypeError, ValueError):
        raise DatasetError(
            f"{dataset.root}: the index row of {row['id']!r} holds damaged metadata; "
            f"`ftlog repair {dataset.root}` rebuilds the index from the trial files"
        ) from None
    return {
        "id": row["id"],
        "file": row["file"],
        "samples": row["samples"],
        "duration": row["duration"],
        "sample_rate": row["sample_rate"],
        "shape_sides": row["shape_sides"],
        "has_pose": row["has_pose"],
        "offset": meta.get("offset"),
        "labels": json.loads(row["labels"]),
        "source": row["source_file"],
        "format": row["source_format"],
        "dropped": meta.get("counts", {}).get("dropped", {}),
        "notes": meta.get("source", {}).get("notes", []),
    }


def _index_ranges(dataset: Dataset | RemoteDataset, table: pa.Table) -> dict[str, list[float] | None]:
    """Return every channel's min and max over the trials: the index's columns, footers for old rows."""
    names = [f"{c}_{end}" for c in (*WRENCH, *POSE) for end in ("min", "max")]
    if not set(names) <= set(table.column_names):
        old = table
    else:  # a row without Fx's range was indexed before the index held ranges (or has no finite Fx)
        known = pc.is_valid(table.column(f"{WRENCH[0]}_min"))
        old = table.filter(pc.invert(known))
        table = table.filter(known)
    spans: dict[str, list[float]] = {}
    if table.num_rows and set(names) <= set(table.column_names):
        for c in (*WRENCH, *POSE):
            low, high = pc.min(table.column(f"{c}_min")).as_py(), pc.max(table.column(f"{c}_max")).as_py()
            if low is not None and high is not None:
                spans[c] = [float(low), float(high)]
    if old.num_rows:
        for c, span in footer_ranges(
            [dataset.file_path(str(f)) for f in old.column("file").to_pylist()]
        ).items():
            if span is not None:
                spans[c] = [min(span[0], spans[c][0]), max(span[1], spans[c][1])] if c in spans else span
    return {c: spans.get(c) for c in (*WRENCH, *POSE)}


def describe(path: Path | str, spec: ReadSpec | None = None, listed: int | None = None) -> dict[str, Any]:
    """Describe a dataset folder (from its index; `listed` trials in its list), or any input ftlog reads."""
    if is_url(path) and RemoteDataset.is_dataset(str(path)):
        remote = describe_dataset(RemoteDataset(str(path)), listed)
        remote["unlisted"] = []
        return remote
    if is_url(path):
        trials = read_all([path], spec)
        return _described(without_userinfo(str(path)), "inputs", trials, spec)
    path = Path(path)
    if Dataset.is_dataset(path) or Dataset.is_interrupted(path):  # read as it is: a read writes nothing
        dataset = Dataset(path)
        described = describe_dataset(dataset, listed)
        described["unlisted"] = unlisted_names(dataset)  # for `ftlog repair` to look at, never adopted here
        return described
    trials = read_all([path], spec)
    return _described(str(path), "file" if path.is_file() else "inputs", trials, spec)


def _described(path: str, kind: str, trials: list[Trial], spec: ReadSpec | None) -> dict[str, Any]:
    return {
        "kind": kind,
        "path": path,
        "format": trials[0].meta.source.format if trials else (spec.format if spec else None),
        "trials": len(trials),
        "samples": sum(len(t) for t in trials),
        "duration": sum(t.duration for t in trials),
        "list": [describe_trial(t) for t in trials],
    }
