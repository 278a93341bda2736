"""CSV rows into validated trials: split by trial column or block, timed, merged, every row counted."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ftlog.converters.rowsel import add, count, kept, take
from ftlog.core.pose import resample
from ftlog.core.schema import (
    COUNTER,
    STAMP,
    TIME,
    WRENCH,
    Counts,
    Source,
    Trial,
    TrialMeta,
)
from ftlog.core.timebase import Timebase, check_advances, from_index
from ftlog.errors import FormatError

from .layout import (
    QUANTITY,
    describe_columns,
)
from .plan import Plan
from .table import BLOCK_COL, floats
from .values import PoseSource, pose_values, time_of, unit_factor

Array = np.ndarray[Any, Any]


class TrialBuilder:
    """Turns the loaded table and the plan into validated trials, counting every row."""

    def __init__(
        self,
        path: Path,
        table: pa.Table,
        plan: Plan,
        units: dict[str, str],
        rate: float | None,
        malformed: int,
        pose_source: PoseSource | None,
        *,
        reorder: bool = False,
    ) -> None:
        self.path, self.table, self.plan, self.units = path, table, plan, units
        self.reorder = reorder
        self.rate, self.malformed, self.pose_source = rate, malformed, pose_source
        self.applied: dict[str, str] = {}
        self.no_trial = 0

    def trials(self) -> Iterator[Trial]:
        """Yield the trials of the table, one per trial-column value or block (or one)."""
        wrench: list[Array] = []
        for channel in WRENCH:
            column = self.plan.wrench[channel]
            f, unit, origin = unit_factor(column, channel, self.units)
            self.applied[QUANTITY[channel]] = f"{unit} ({origin})"
            values = floats(self.table.column(column))
            wrench.append(values * f if f != 1.0 else values)
        pose = pose_values(self.table, self.plan, self.units, self.applied)
        timebase = self._timebase(self.table.num_rows)
        first = True
        for value, rows in self._trial_values():
            yield self._trial(value, rows, wrench, pose, timebase, extra_dropped=first)
            first = False

    def _timebase(self, n: int) -> Timebase:
        column = self.plan.time
        if column is None:
            if self.rate is None:
                raise FormatError(
                    f"{self.path}: no time column found (columns: "
                    f"{describe_columns(self.table.column_names)}); pass --time-col NAME, "
                    "or --rate HZ for evenly spaced samples"
                )
            return from_index(np.arange(n, dtype=np.float64), self.rate)
        return time_of(self.table, column, self.units, self.rate, self.path)

    def _trial_values(self) -> list[tuple[str | None, Array | None]]:
        """Return (trial value, its rows) per trial; rows None means every row."""
        if self.plan.trial is None:
            return [(None, None)]
        import pyarrow.compute as pc  # noqa: PLC0415 - 55 ms that a bag's conversion never needs

        column = self.table.column(self.plan.trial).cast(pa.string())
        filled = pc.fill_null(pc.not_equal(column, ""), fill_value=False)
        known = np.asarray(filled.to_numpy(zero_copy_only=False), dtype=bool)
        self.no_trial = int((~known).sum())
        rows = np.flatnonzero(known)
        names, first, which = np.unique(
            np.asarray(column.to_numpy(zero_copy_only=False)[rows], dtype=str),
            return_index=True,
            return_inverse=True,
        )
        by_trial = np.argsort(which, kind="stable")  # rows grouped by trial, in file order within each
        groups = np.split(rows[by_trial], np.cumsum(np.bincount(which, minlength=len(names)))[:-1])
        return [(str(names[k]), groups[k]) for k in np.argsort(first)]  # trials in order of first appearance

    def _trial(
        self,
        value: str | None,
        rows: Array | None,
        wrench: list[Array],
        pose: dict[str, Array],
        timebase: Timebase,
        *,
        extra_dropped: bool,
    ) -> Trial:
        dropped: dict[str, int] = {}
        t = take(timebase.t, rows)
        w = [take(values, rows) for values in wrench]
        has_time = np.isfinite(t)
        full = has_time.copy()
        some = np.zeros(len(t), dtype=bool)
        for values in w:
            finite = np.isfinite(values)
            full &= finite
            some |= finite
        none = ~some
        pose_rows = {k: take(v, rows) for k, v in pose.items()}
        pose_ok = np.zeros(len(t), dtype=bool)
        for values in pose_rows.values():
            pose_ok |= np.isfinite(values)
        merged = none & pose_ok & has_time
        if self.plan.pose_group == self.plan.wrench_group:
            merged[:] = False
        count(dropped, "no time value", ~has_time)
        count(dropped, "no F/T values in the row", none & has_time & ~merged)
        count(dropped, "incomplete or unparseable F/T values", ~full & some & has_time)
        if extra_dropped:
            add(dropped, "malformed row (wrong number of cells)", self.malformed)
            add(dropped, "no trial id value", self.no_trial)
        notes = list(self.plan.notes)
        where = f"{self.path}: time column {self.plan.time!r}" if self.plan.time else f"{self.path}"
        if value is not None:
            where += f" (trial {value!r})"
        check_advances(t[full], where, reorder=self.reorder)
        keep = kept(t, w, full, dropped, notes, reorder=self.reorder, where=where)
        n_rows = len(t)
        if (len(t) if keep is None else len(keep)) == 0:
            raise FormatError(
                f"{self.path}: no complete F/T rows"
                + (f" for trial {value!r}" if value else "")
                + f" ({', '.join(f'{k}: {v}' for k, v in dropped.items())})"
            )
        kept_t = take(t, keep)
        columns: dict[str, Array] = {TIME: kept_t - kept_t[0]}
        if self.plan.cont:
            cont = take(take(floats(self.table.column(self.plan.cont)), rows), keep)
            if np.all(np.isfinite(cont)):
                columns[COUNTER] = cont.astype(np.int64)
        elif keep is not None and np.any(np.diff(keep) < 0):  # sorted: each sample keeps its file row
            columns[COUNTER] = take(np.arange(n_rows, dtype=np.int64) if rows is None else rows, keep)
        if timebase.stamp_ns is not None:
            columns[STAMP] = take(take(timebase.stamp_ns, rows), keep)
        for channel, values in zip(WRENCH, w, strict=True):
            columns[channel] = take(values, keep)
        columns.update(self._pose_at(pose_rows, t, keep, pose_ok, timebase, rows, notes))
        written = len(kept_t)
        read = {self.path.name: n_rows + (self.malformed + self.no_trial if extra_dropped else 0)}
        merged_count = int(merged.sum())
        if self.pose_source is not None:
            read[self.pose_source.name] = self.pose_source.rows
            merged_count += self.pose_source.complete
            add(
                dropped,
                f"incomplete pose row ({self.pose_source.name})",
                self.pose_source.rows - self.pose_source.complete,
            )
        counts = Counts(read=read, written=written, merged=merged_count, dropped=dropped)
        trial_id = self.path.stem if value is None else f"{self.path.stem}-{value}"
        if self.plan.trial == BLOCK_COL and value is not None:
            trial_id = f"{self.path.stem}-{int(value):03d}"
        notes.insert(0, timebase.note)
        if self.rate is not None and timebase.rate is None:
            notes.insert(
                1, f"the rate given ({self.rate:g} Hz) not used: the times come from the time column"
            )
        topics = {self.plan.wrench_group or "(columns)": "F/T columns"}
        if self.plan.pose_group is not None:
            topics[self.plan.pose_group or "(columns)"] = f"pose columns ({self.plan.orientation})"
        if self.pose_source is not None:
            topics[self.pose_source.name] = "pose file"
        frame = None
        if self.plan.frame:
            frames = self.table.column(self.plan.frame).cast(pa.string()).to_numpy(zero_copy_only=False)
            frame = next((str(f) for f in take(frames, rows) if f), None)
        meta = TrialMeta(
            id=trial_id,
            sensor_frame=frame,
            sample_rate=timebase.rate or _estimate_rate(columns[TIME]),
            source=Source(
                file=str(self.path), format="csv", topics=topics, units=dict(self.applied), notes=notes
            ),
            counts=counts,
        )
        if self.plan.trial == BLOCK_COL and value is not None:
            meta.user["block"] = int(value)
        return Trial(columns, meta)

    def _pose_at(
        self,
        pose_rows: dict[str, Array],
        t: Array,
        keep: Array | None,
        pose_ok: Array,
        timebase: Timebase,
        rows: Array | None,
        notes: list[str],
    ) -> dict[str, Array]:
        """Return the pose at the kept F/T samples: same rows, or interpolated (never past the ends)."""
        out: dict[str, Array] = {}
        if self.pose_source is not None:
            source = self.pose_source
            if (timebase.stamp_ns is None) != (source.timebase.stamp_ns is None):
                raise FormatError(
                    f"{self.path}: one of the F/T and --pose-file times is absolute and the "
                    "other relative; they cannot be aligned"
                )
            if timebase.stamp_ns is not None and source.timebase.stamp_ns is not None:
                at = (take(take(timebase.stamp_ns, rows), keep) - source.timebase.stamp_ns.min()) / 1e9
                times = (source.timebase.stamp_ns - source.timebase.stamp_ns.min()) / 1e9
            else:
                at, times = take(t, keep), source.timebase.t
                notes.append("F/T and pose file aligned on their relative times")
            for channel, values in source.values.items():
                out[channel] = resample(times, values, at, angle=channel == "Az")
            notes.append(f"pose ({', '.join(source.values)}) from {source.name}, interpolated onto F/T times")
            notes.extend(f"{source.name}: {note}" for note in source.notes)
            return out
        if not pose_rows:
            return out
        same_rows = self.plan.pose_group == self.plan.wrench_group
        for channel, values in pose_rows.items():
            if same_rows:
                out[channel] = take(values, keep)
            else:
                out[channel] = resample(t[pose_ok], values[pose_ok], take(t, keep), angle=channel == "Az")
        if not same_rows:
            notes.append(f"pose group {self.plan.pose_group!r} interpolated onto F/T times")
        return out


def _estimate_rate(t: Array) -> float | None:
    if len(t) < 2:
        return None
    step = float(np.median(np.diff(t)))
    return float(f"{1.0 / step:.4g}") if step > 0 else None
