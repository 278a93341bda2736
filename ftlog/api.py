"""The Python entry points a notebook user reaches for: `ftlog.load` and `ftlog.save`."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ftlog.dataset import Dataset
from ftlog.inputs import read_all
from ftlog.meta import MetaSpec
from ftlog.options import ReadSpec
from ftlog.schema import Trial


def load(
    path: Path | str | Sequence[Path | str],
    *,
    format: str | None = None,  # noqa: A002 - the --format option
    meta: MetaSpec | None = None,
    **options: Any,  # noqa: ANN401 - the converter options, as keywords (column_map=…, wrench_topic=…)
) -> list[Trial]:
    """Load every trial at `path` (or several paths): a dataset, a trial file, any input or a folder of them.

    It reads exactly what `ftlog convert` reads, the same way (pose files paired, folders walked).
    """
    paths = [path] if isinstance(path, str | Path) else list(path)
    return read_all(paths, ReadSpec(format=format, options=options, meta=meta))


def save(trials: Trial | Iterable[Trial], path: Path | str) -> Dataset:
    """Write one trial or many into the dataset folder `path` (same ids are replaced)."""
    dataset = Dataset.create(path)
    dataset.write([trials] if isinstance(trials, Trial) else trials)
    return dataset


__all__ = ["load", "save"]
