"""The Python entry points a notebook user reaches for: `ftlog.load` and `ftlog.save`."""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ftlog.converters.options import ReadOptions
from ftlog.core.schema import Trial
from ftlog.errors import TrialWarning
from ftlog.inputs.meta import MetaSpec
from ftlog.inputs.read import read_all
from ftlog.inputs.spec import ReadSpec
from ftlog.store.dataset import Dataset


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
    trials = read_all(paths, ReadSpec(format=format, options=ReadOptions.of(options), meta=meta))
    for trial in trials:  # what the command line prints, Python says: once per trial
        said = [note for note in trial.meta.source.notes if "WARNING" in note]
        if said:
            more = f" (and {len(said) - 1} more WARNING notes)" if len(said) > 1 else ""
            warnings.warn(f"{trial.meta.id}: {said[0]}{more}", TrialWarning, stacklevel=2)
    return trials


def save(trials: Trial | Iterable[Trial], path: Path | str) -> Dataset:
    """Write one trial or many into the dataset folder `path` (same ids are replaced)."""
    dataset = Dataset.create(path)
    dataset.write([trials] if isinstance(trials, Trial) else trials)
    return dataset


__all__ = ["load", "save"]
