"""ftlog: force/torque recordings of robot contact tasks in one schema, for analysis and Rerun."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

__version__ = "0.1.0"

from ftlog.batch import ConvertReport, convert, read_trials
from ftlog.dataset import Dataset
from ftlog.errors import DatasetError, FormatError, FtlogError, OptionsError, SchemaError
from ftlog.meta import MetaSpec
from ftlog.schema import Counts, Offset, Source, Trial, TrialMeta


def load(path: Path | str, **options: Any) -> list[Trial]:  # noqa: ANN401
    """Load every trial at `path`: a dataset folder, a trial Parquet file, or any input."""
    path = Path(path)
    if Dataset.is_dataset(path):
        return list(Dataset(path))
    return read_trials(path, format=options.pop("format", None), options=options)


def __getattr__(name: str) -> Any:  # noqa: ANN401 - the lazily imported Rerun functions
    """Import the Rerun layer only when `ftlog.log_trial` or `ftlog.save_rrd` is asked for."""
    if name in ("log_trial", "save_rrd"):
        from ftlog import recording  # noqa: PLC0415 - rerun is slow to import

        return getattr(recording, name)
    msg = f"module 'ftlog' has no attribute {name!r}"
    raise AttributeError(msg)


def save(trials: Trial | Iterable[Trial], path: Path | str) -> Dataset:
    """Write one trial or many into the dataset folder `path` (same ids are replaced)."""
    dataset = Dataset.create(path)
    dataset.write([trials] if isinstance(trials, Trial) else trials)
    return dataset


__all__ = [
    "ConvertReport",
    "Counts",
    "Dataset",
    "DatasetError",
    "FormatError",
    "FtlogError",
    "MetaSpec",
    "Offset",
    "OptionsError",
    "SchemaError",
    "Source",
    "Trial",
    "TrialMeta",
    "__version__",
    "convert",
    "load",
    "save",
]
