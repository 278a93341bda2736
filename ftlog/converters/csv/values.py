"""CSV column values in SI: numbers, units from options or headers, time bases, the pose and pose files."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ftlog.core.pose import yaw_from_matrix, yaw_from_quaternion
from ftlog.core.schema import (
    POSITION,
)
from ftlog.core.timebase import Timebase, from_index, from_values, looks_like_index
from ftlog.core.units import SI_NAMES, factor, quantity_of_unit
from ftlog.errors import FormatError, SchemaError

from .layout import (
    QUANTITY,
    describe_columns,
    group_columns,
    parse_column,
    split_unit,
)
from .plan import Plan, plan_pose, time_pair
from .sniff import sniff
from .table import floats, load_table

Array = np.ndarray[Any, Any]
# Time columns whose unit is known from the exporter that writes them.
TIME_UNITS = {"%time": "ns", "field.header.stamp": "ns", "__time": "s"}


def unit_factor(column: str, channel: str, units: dict[str, str]) -> tuple[float, str, str]:
    """Return (factor, unit, where from) for one channel column."""
    quantity = QUANTITY[channel]
    if quantity in units:
        return factor(quantity, units[quantity]), units[quantity], "option"
    _, written = split_unit(column)
    written = written or parse_column(column).unit  # yaw_deg: the unit is in the name
    if written:
        if quantity_of_unit(written) != quantity:
            raise SchemaError(
                f"column {column!r} says its unit is {written!r}, which is not a {quantity} "
                f"unit ftlog knows; pass --units {quantity}=UNIT to say what it is"
            )
        return factor(quantity, written), written, "header"
    return 1.0, SI_NAMES[quantity], "default"


@dataclass
class PoseSource:
    """A pose stream from a separate file (e.g. orientations next to a wrench file)."""

    name: str
    timebase: Timebase
    values: dict[str, Array]
    rows: int
    complete: int
    notes: list[str] = field(default_factory=list)  # what reading it decided (an angle in degrees)

    @classmethod
    def from_file(
        cls, path: Path, units: Mapping[str, str], columns: Sequence[str] | None = None
    ) -> PoseSource:
        """Read the pose columns and time of a separate pose file (named by `columns` when headerless)."""
        sniffed = sniff(path)
        table, names, malformed, _ = load_table(path, sniffed, columns, "--pose-columns")
        groups, _ = group_columns(names)
        candidates = [g for g in groups.values() if g.pose_channels()]
        if not candidates:
            raise FormatError(f"{path}: --pose-file has no pose columns; columns: {describe_columns(names)}")
        plan = Plan(wrench={}, wrench_group="")
        plan_pose(plan, path, names, groups, {}, None, table)
        time = next((g.channels["time"] for g in groups.values() if "time" in g.channels), None)
        if time is None:
            raise FormatError(f"{path}: --pose-file has no time column to align it with")
        timebase = time_of(table, time, dict(units), None, path)
        values = pose_values(table, plan, dict(units))
        complete = np.all([np.isfinite(v) for v in values.values()], axis=0)
        return cls(path.name, timebase, values, table.num_rows + malformed, int(complete.sum()), plan.notes)


def _raw_time(column: pa.ChunkedArray) -> tuple[Array, Array | None]:
    """Return a time column as numbers (int64 kept exact) and the mask of its empty cells."""
    if pa.types.is_timestamp(column.type):
        column = column.cast(pa.timestamp("ns")).cast(pa.int64())
    if pa.types.is_integer(column.type):
        missing = np.asarray(column.is_null().to_numpy(zero_copy_only=False), dtype=bool)
        if not missing.any():
            return np.asarray(column.to_numpy(), dtype=np.int64), None
        valid = column.drop_null()
        filler = valid[0].as_py() if len(valid) else 0  # keeps min() of the column as it is
        return np.asarray(column.fill_null(filler).to_numpy(), dtype=np.int64), missing
    return floats(column), None


def time_of(table: pa.Table, column: str, units: dict[str, str], rate: float | None, path: Path) -> Timebase:
    """Return the timebase of a time column: epochs, relative times, date-times or sample indices.

    `column` may be 'SEC+NSEC': whole seconds and a nanoseconds part, added exactly in int64 ns.
    """
    pair = time_pair(column, table.column_names)
    if pair is not None:
        return _time_of_pair(table, pair, path)
    raw, missing = _raw_time(table.column(column))
    unit, how = _time_unit(column, units)
    if pa.types.is_timestamp(table.column(column).type):
        unit, how = "ns", "date-time text"
    if unit is None and looks_like_index(raw[np.isfinite(raw.astype(np.float64))]):
        if rate is None:
            raise FormatError(
                f"{path}: time column {column!r} counts samples (0, 1, 2, …); "
                "pass --rate HZ (or --units time=UNIT if it is a time)"
            )
        timebase = from_index(raw, rate)
    else:
        timebase = from_values(raw, unit, name=column, how=how)
    if missing is not None:
        timebase.t[missing] = np.nan
    return timebase


def _time_of_pair(table: pa.Table, pair: tuple[str, str], path: Path) -> Timebase:
    sec, nsec = (_raw_time(table.column(c)) for c in pair)
    if sec[1] is not None or nsec[1] is not None:
        raise FormatError(f"{path}: time columns {pair[0]!r}+{pair[1]!r} have empty cells")
    whole, part = sec[0].astype(np.int64), nsec[0].astype(np.int64)
    if part.min(initial=0) < 0 or part.max(initial=0) >= 1_000_000_000:
        raise FormatError(f"{path}: {pair[1]!r} is not a nanoseconds part (values past 0..999999999)")
    stamp = whole * 1_000_000_000 + part
    timebase = from_values(stamp, "ns", name=f"{pair[0]}+{pair[1]}", how="seconds + nanoseconds")
    return Timebase(t=timebase.t, stamp_ns=stamp, note=timebase.note)


def _time_unit(column: str, units: dict[str, str]) -> tuple[str | None, str]:
    """Return the unit of a time column and where it comes from."""
    if "time" in units:
        return units["time"], "option"
    _, written = split_unit(column)
    if written:
        return written, "header"
    named = parse_column(column)
    if named.channel == "time" and named.unit:  # t_sec, time_ms, stamp_ns: the unit is in the name
        return named.unit, "its name"
    if column in TIME_UNITS:
        return TIME_UNITS[column], "exporter convention"
    return None, "guessed"


TWO_PI = 2 * np.pi + 1e-3  # rad: an orientation past this is in degrees, or its unit is off


def _angle(
    column: str, values: Array, units: dict[str, str], said: dict[str, str], notes: list[str]
) -> Array:
    """Return an orientation column in rad: degrees told from the name or the values, said in a note."""
    f, unit, origin = unit_factor(column, "Az", units)
    reach = float(np.nanmax(np.abs(values))) if np.isfinite(values).any() else 0.0
    if origin == "default" and TWO_PI < reach <= 360.5:
        f, unit, origin = float(np.pi / 180), "deg", "inferred: its values reach past 2π"
        notes.append(
            f"orientation column {column!r} read in degrees: its values reach {reach:.4g}, past ±2π rad "
            "(--units angle=rad overrides)"
        )
    elif reach * f > TWO_PI:
        notes.append(
            f"WARNING: orientation column {column!r} reaches {reach * f:.4g} rad, past ±2π: if it is in "
            "degrees, pass --units angle=deg"
        )
    said["angle"] = f"{unit} ({origin})"
    return values * f


def pose_values(
    table: pa.Table, plan: Plan, units: dict[str, str], applied: dict[str, str] | None = None
) -> dict[str, Array]:
    """Return Px Py Pz Az (those known) in SI from the planned pose columns.

    `applied` is told the unit each quantity was read in; a note on the angle's unit, when it
    was inferred or looks wrong, goes to the plan's notes.
    """
    out: dict[str, Array] = {}
    said = applied if applied is not None else {}
    for channel in POSITION:
        if channel in plan.pose:
            f, unit, origin = unit_factor(plan.pose[channel], channel, units)
            out[channel] = floats(table.column(plan.pose[channel])) * f
            said["length"] = f"{unit} ({origin})"
    cols = {k: floats(table.column(v)) for k, v in plan.pose.items() if k not in POSITION}
    if plan.orientation in ("Az", "rpy"):
        channel = "Az" if plan.orientation == "Az" else "yaw"
        out["Az"] = _angle(plan.pose[channel], cols[channel], units, said, plan.notes)
    elif plan.orientation == "quaternion":
        out["Az"] = yaw_from_quaternion(cols["qx"], cols["qy"], cols["qz"], cols["qw"])
    elif plan.orientation == "matrix":
        out["Az"] = yaw_from_matrix(cols["r11"], cols["r21"])
    return out
