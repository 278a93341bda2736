"""What a file or dataset holds: trials, rates, durations, channel ranges, topics and metadata."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ftlog.dataset import Dataset
from ftlog.errors import DatasetError
from ftlog.inputs import read_all
from ftlog.options import ReadSpec
from ftlog.schema import POSE, STAMP, WRENCH, Trial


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


def footer_ranges(paths: list[Path]) -> dict[str, list[float] | None]:
    """Return min and max of every F/T and pose channel over trial files, from their footers."""
    spans: dict[str, list[float]] = {}
    for path in paths:
        try:
            metadata = pq.ParquetFile(path).metadata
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


def describe_dataset(dataset: Dataset) -> dict[str, Any]:
    """Return a JSON-ready description of a dataset, from its index and footers (no samples read)."""
    rows = dataset.index().to_pylist()
    trials = []
    for row in rows:
        try:
            meta = json.loads(row["meta"])
        except (TypeError, ValueError):
            raise DatasetError(
                f"{dataset.root}: the index row of {row['id']!r} holds damaged metadata"
            ) from None
        trials.append(
            {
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
        )
    return {
        "kind": "dataset",
        "path": str(dataset.root),
        "trials": len(rows),
        "samples": sum(int(r["samples"]) for r in rows),
        "duration": sum(float(r["duration"]) for r in rows),
        "sample_rates": sorted({r["sample_rate"] for r in rows if r["sample_rate"]}),
        "shapes": {
            str(k or "unknown"): v
            for k, v in sorted(Counter(r["shape_sides"] for r in rows).items(), key=lambda kv: kv[0] or 1e9)
        },
        "formats": dict(Counter(str(r["source_format"]) for r in rows)),
        "ranges": footer_ranges([dataset.file_path(str(r["file"])) for r in rows]),
        "list": trials,
    }


def describe(path: Path | str, spec: ReadSpec | None = None) -> dict[str, Any]:
    """Describe a dataset folder (from its index), or any input ftlog reads (converted in memory)."""
    path = Path(path)
    if Dataset.is_interrupted(path):  # a convert killed before its first commit: repaired, then shown
        Dataset.create(path).update_index([])
    if Dataset.is_dataset(path):
        dataset = Dataset(path)
        repaired = dataset.recover()  # what an interrupted or crashed writer left, cleaned first
        described = describe_dataset(dataset)
        described["repaired"] = repaired
        return described
    trials = read_all([path], spec)
    return {
        "kind": "file" if path.is_file() else "inputs",
        "path": str(path),
        "format": trials[0].meta.source.format if trials else (spec.format if spec else None),
        "trials": len(trials),
        "samples": sum(len(t) for t in trials),
        "duration": sum(t.duration for t in trials),
        "list": [describe_trial(t) for t in trials],
    }
