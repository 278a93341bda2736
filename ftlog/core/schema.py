"""The common trial schema: column names and dtypes, trial metadata, and the validated Trial."""

from __future__ import annotations

import copy
import math
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from ftlog.errors import SchemaError

SCHEMA_VERSION = 1

FORCE = ("Fx", "Fy", "Fz")
TORQUE = ("Mx", "My", "Mz")
WRENCH = FORCE + TORQUE
POSITION = ("Px", "Py", "Pz")
POSE = (*POSITION, "Az")
TIME = "t"
COUNTER = "cont"
STAMP = "stamp_ns"
PHASE = "phase"

# Column order on disk and in DataFrames; stamp_ns and phase are present only when known.
COLUMNS = (TIME, COUNTER, STAMP, *WRENCH, *POSE, PHASE)
REQUIRED = (TIME, *WRENCH)
DTYPES: dict[str, np.dtype[Any]] = {
    TIME: np.dtype(np.float64),
    COUNTER: np.dtype(np.int64),
    STAMP: np.dtype(np.int64),
    PHASE: np.dtype(np.int8),
    **{name: np.dtype(np.float64) for name in (*WRENCH, *POSE)},
}
UNITS = {
    TIME: "s",
    STAMP: "ns",
    **dict.fromkeys(FORCE, "N"),
    **dict.fromkeys(TORQUE, "N·m"),
    **dict.fromkeys(POSITION, "m"),
    "Az": "rad",
    COUNTER: "",
    PHASE: "",
}
PHASES = {0: "non-contact", 1: "transient", 2: "steady"}

Array = npt.NDArray[Any]


@dataclass(frozen=True)
class Offset:
    """Commanded offset of the peg from the hole: x and y in m, angle about z in rad."""

    x: float = 0.0
    y: float = 0.0
    angle: float = 0.0


@dataclass
class Source:
    """Where a trial came from: file, format, and the streams used (topic or column group -> type)."""

    file: str = ""
    format: str = ""
    topics: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


@dataclass
class Counts:
    """What happened to every message or row read.

    Every item counted in `read` ends up as a written sample, `merged` into the samples (a pose
    message interpolated onto F/T times), or `dropped` under a reason.
    """

    read: dict[str, int] = field(default_factory=dict)
    written: int = 0
    merged: int = 0
    dropped: dict[str, int] = field(default_factory=dict)

    def balanced(self) -> bool:
        """Return True when every item read is accounted for."""
        return sum(self.read.values()) == self.written + self.merged + sum(self.dropped.values())


@dataclass
class TrialMeta:
    """Everything known about a trial besides its samples; stored in the Parquet key-value metadata."""

    id: str
    shape_sides: int | None = None
    offset: Offset | None = None
    clearance: float | None = None
    sensor_frame: str | None = None
    sample_rate: float | None = None
    source: Source = field(default_factory=Source)
    counts: Counts = field(default_factory=Counts)
    phase_boundaries: dict[str, float] = field(default_factory=dict)
    labels: dict[str, Any] = field(default_factory=dict)
    # Classifier outputs per task, in time order: {"t1": [{"time", "label", "confidence", "model"}, …]}
    predictions: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    user: dict[str, Any] = field(default_factory=dict)
    schema_version: int = SCHEMA_VERSION

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not self.id.strip():
            raise SchemaError(f"trial id must be a non-empty string, got {self.id!r}")
        if self.shape_sides is not None and (
            isinstance(self.shape_sides, bool)
            or not isinstance(self.shape_sides, int)
            or self.shape_sides < 3
        ):
            raise SchemaError(f"shape_sides must be an integer >= 3, got {self.shape_sides!r}")
        for name in ("clearance", "sample_rate"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0):
                raise SchemaError(f"{name} must be a finite number >= 0, got {value!r}")
        if self.offset is not None:
            for name in ("x", "y", "angle"):
                if not math.isfinite(getattr(self.offset, name)):
                    raise SchemaError(f"offset.{name} must be finite, got {self.offset!r}")
        if self.schema_version > SCHEMA_VERSION:
            raise SchemaError(
                f"schema version {self.schema_version} is newer than this ftlog's "
                f"({SCHEMA_VERSION}); upgrade ftlog to read it"
            )

    def to_dict(self) -> dict[str, Any]:
        """Return the metadata as plain JSON-ready data."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TrialMeta:
        """Build metadata from `to_dict` output; unknown keys go to `user`."""
        known = {f.name for f in fields(cls)}
        values = {k: v for k, v in data.items() if k in known}
        extra = {k: v for k, v in data.items() if k not in known}
        if values.get("offset") is not None:
            values["offset"] = Offset(**values["offset"])
        values["source"] = Source(**values.get("source", {}))
        values["counts"] = Counts(**values.get("counts", {}))
        if extra:
            values["user"] = {**values.get("user", {}), **extra}
        try:
            return cls(**values)
        except TypeError as exc:
            raise SchemaError(f"trial metadata does not fit the schema: {exc}") from exc

    def replaced(self, **changes: Any) -> TrialMeta:  # noqa: ANN401 - fields of many types
        """Return a deep copy with some fields changed (its containers are its own)."""
        return replace(copy.deepcopy(self), **changes)


class Trial:
    """One trial: columns of samples (read-only numpy arrays, SI units) and its metadata, validated."""

    __slots__ = ("_columns", "meta")

    def __init__(self, columns: Mapping[str, Array], meta: TrialMeta) -> None:
        """Validate `columns` against the schema; fill a missing counter and pose (NaN)."""
        self._columns = _validated(columns)
        self.meta = meta

    def __len__(self) -> int:
        return len(self._columns[TIME])

    def __getitem__(self, name: str) -> Array:
        try:
            return self._columns[name]
        except KeyError:
            raise KeyError(f"trial {self.meta.id!r} has no column {name!r}") from None

    def __contains__(self, name: object) -> bool:
        return name in self._columns

    def __iter__(self) -> Iterator[str]:
        return iter(self._columns)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Trial):
            return NotImplemented
        return (
            self.meta == other.meta
            and self.columns == other.columns
            and all(np.array_equal(self._columns[k], other[k], equal_nan=k in POSE) for k in self._columns)
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Trial(id={self.meta.id!r}, samples={len(self)}, columns={list(self._columns)})"

    @property
    def columns(self) -> tuple[str, ...]:
        """Return the column names in schema order."""
        return tuple(self._columns)

    @property
    def wrench(self) -> Array:
        """Return the (N, 6) array Fx Fy Fz Mx My Mz."""
        return np.column_stack([self._columns[k] for k in WRENCH])

    @property
    def duration(self) -> float:
        """Return the time from the first to the last sample, in s."""
        t = self._columns[TIME]
        return float(t[-1] - t[0]) if len(t) else 0.0

    @property
    def has_pose(self) -> bool:
        """Return True when any pose value is known."""
        return any(bool(np.isfinite(self._columns[k]).any()) for k in POSE)

    def to_dict(self) -> dict[str, Array]:
        """Return the columns (the arrays themselves, not copies)."""
        return dict(self._columns)

    def to_pandas(self) -> Any:  # noqa: ANN401 - pandas is typed loosely on purpose
        """Return the samples as a pandas DataFrame (metadata in `.attrs['ftlog']`)."""
        import pandas as pd  # noqa: PLC0415 - keep `import ftlog.core.schema` light

        frame = pd.DataFrame(self._columns, copy=False)
        frame.attrs["ftlog"] = self.meta.to_dict()
        return frame

    def rows(self, start: int, stop: int) -> Trial:
        """Return the rows start..stop-1 (views, no copies; a slice of a valid trial is valid unchecked)."""
        part = Trial.__new__(Trial)
        part._columns = {name: values[start:stop] for name, values in self._columns.items()}  # noqa: SLF001
        part.meta = self.meta
        return part

    def with_columns(self, **columns: Array) -> Trial:
        """Return a new trial with some columns added or replaced."""
        return Trial({**self._columns, **columns}, self.meta)

    def with_meta(self, meta: TrialMeta) -> Trial:
        """Return the same samples with other metadata."""
        return Trial(self._columns, meta)


def _validated(columns: Mapping[str, Array]) -> dict[str, Array]:
    unknown = [k for k in columns if k not in DTYPES]
    if unknown:
        raise SchemaError(f"unknown column {unknown[0]!r}; the schema has {', '.join(COLUMNS)}")
    for name in REQUIRED:
        if name not in columns:
            raise SchemaError(f"column {name!r} is missing; required: {', '.join(REQUIRED)}")
    arrays: dict[str, Array] = {}
    for name, values in columns.items():
        array = np.asarray(values)
        if array.ndim != 1:
            raise SchemaError(f"column {name!r} must be 1-D, got shape {array.shape}")
        if array.dtype != DTYPES[name]:
            raise SchemaError(f"column {name!r} has dtype {array.dtype}, expected {DTYPES[name]}")
        arrays[name] = array
    n = len(arrays[TIME])
    for name, array in arrays.items():
        if len(array) != n:
            raise SchemaError(f"column {name!r} has {len(array)} rows, column 't' has {n}")
    if COUNTER not in arrays:
        arrays[COUNTER] = np.arange(n, dtype=np.int64)
    for name in POSE:
        if name not in arrays:
            arrays[name] = np.broadcast_to(np.float64(np.nan), n)  # no pose: one NaN seen n times, no memory
    _check_values(arrays)
    frozen = {}
    for name in COLUMNS:
        if name in arrays:
            view = arrays[name].view()
            view.flags.writeable = False  # a Trial is a value: change it with with_columns
            frozen[name] = view
    return frozen


def _first(mask: Array) -> int:
    return int(np.flatnonzero(mask)[0])


def _check_values(arrays: dict[str, Array]) -> None:
    for name in (TIME, *WRENCH):
        bad = ~np.isfinite(arrays[name])
        if bad.any():
            row = _first(bad)
            raise SchemaError(f"column {name!r} has a non-finite value ({arrays[name][row]}) at row {row}")
    for name in POSE:
        bad = np.isinf(arrays[name])
        if bad.any():
            raise SchemaError(f"column {name!r} has an infinite value at row {_first(bad)}")
    t = arrays[TIME]
    back = np.diff(t) < 0
    if back.any():
        row = _first(back) + 1
        before, after = float(t[row - 1]), float(t[row])
        raise SchemaError(f"column 't' goes backwards at row {row} ({before!r} -> {after!r})")
    if STAMP in arrays:
        back = np.diff(arrays[STAMP]) < 0
        if back.any():
            raise SchemaError(f"column 'stamp_ns' goes backwards at row {_first(back) + 1}")
    if PHASE in arrays:
        bad = (arrays[PHASE] < 0) | (arrays[PHASE] > max(PHASES))
        if bad.any():
            row = _first(bad)
            raise SchemaError(
                f"column 'phase' has value {arrays[PHASE][row]} at row {row}; "
                f"allowed: {', '.join(f'{k} {v}' for k, v in PHASES.items())}"
            )
