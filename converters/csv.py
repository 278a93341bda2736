"""CSV converter: the paper's layout, rostopic echo -p, PlotJuggler exports and lab CSVs, by sniffing."""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.csv as pacsv

from ftlog.errors import FormatError, OptionsError, SchemaError
from ftlog.pose import resample, yaw_from_matrix, yaw_from_quaternion
from ftlog.schema import (
    COUNTER,
    POSITION,
    STAMP,
    TIME,
    WRENCH,
    Counts,
    Source,
    Trial,
    TrialMeta,
)
from ftlog.timebase import Timebase, from_index, from_values, looks_like_index
from ftlog.units import SI_NAMES, factor, quantity_of_unit

from .csvlayout import (
    MAP_TARGETS,
    QUANTITY,
    Group,
    describe_columns,
    group_columns,
    pick_group,
    split_unit,
)
from .csvsniff import Sniffed, is_number, sniff
from .rowsel import add, count, kept, take

Array = np.ndarray[Any, Any]
BLOCK_COL = "__block"
# Time columns whose unit is known from the exporter that writes them.
_TIME_UNITS = {"%time": "ns", "field.header.stamp": "ns", "__time": "s"}
_MAX_NOTED = 8


@dataclass
class _Plan:
    """Which columns make the trial, decided from the header and options."""

    wrench: dict[str, str]
    wrench_group: str
    pose: dict[str, str] = field(default_factory=dict)
    orientation: str | None = None
    pose_group: str | None = None
    time: str | None = None
    cont: str | None = None
    frame: str | None = None
    trial: str | None = None
    notes: list[str] = field(default_factory=list)

    def needed(self) -> list[str]:
        cols = [*self.wrench.values(), *self.pose.values()]
        cols += [c for c in (self.time, self.cont, self.frame, self.trial) if c]
        return list(dict.fromkeys(cols))


class CsvConverter:
    """Delimited text files with F/T columns; the layout is found from the header."""

    name: str = "csv"
    suffixes: tuple[str, ...] = (".csv", ".tsv", ".txt", ".data", ".dat")

    def probe(self, path: Path) -> bool:
        """Return True for a text file with a consistent delimited or block layout."""
        if not path.is_file():
            return False
        try:
            sniff(path)
        except FormatError:
            return False
        return True

    def read(
        self,
        path: Path,
        *,
        column_map: Mapping[str, str] | None = None,
        time_col: str | None = None,
        rate: float | None = None,
        units: Mapping[str, str] | None = None,
        group: str | None = None,
        pose_group: str | None = None,
        pose_file: Path | None = None,
        trial_col: str | None = None,
        columns: Sequence[str] | None = None,
    ) -> Iterator[Trial]:
        """Yield the trials of a CSV file (several when a trial column or blocks split it)."""
        sniffed = sniff(path)
        table, names, malformed, labels = _load(path, sniffed, columns)
        column_map = dict(column_map or {})
        if time_col:
            column_map["t"] = time_col
        if sniffed.blocks:
            trial_col = BLOCK_COL
        plan = _plan(path, names, table, column_map, group, pose_group, trial_col)
        if sniffed.preamble:
            plan.notes.append("preamble: " + " | ".join(s.strip() for s in sniffed.preamble))
        rate = rate or sniffed.rate
        unused = [n for n in names if n not in plan.needed() and n != BLOCK_COL]
        if unused:
            plan.notes.append(f"columns not used: {describe_columns(unused, _MAX_NOTED)}")
        pose = _PoseSource.from_file(pose_file, units or {}) if pose_file else None
        builder = _Builder(path, table, plan, dict(units or {}), rate, malformed, pose)
        for trial in builder.trials():
            label = labels.get(trial.meta.user.get("block", -1))
            if label is not None:
                trial.meta.labels["class"] = label
            yield trial


converter = CsvConverter()


def _load(
    path: Path, sniffed: Sniffed, columns: Sequence[str] | None
) -> tuple[pa.Table, list[str], int, dict[int, str]]:
    """Read the whole table; return it, its column names, malformed rows and block labels."""
    if sniffed.header is None and not columns:
        raise FormatError(
            f"{path}: no header row ({sniffed.width} numeric columns); name them with "
            f"--columns, e.g. --columns {','.join(list(WRENCH)[: sniffed.width])}"
            + (" and give --rate HZ (there is no time column)" if sniffed.width <= 6 else "")
        )
    names = list(columns) if columns else _clean_names(sniffed.header or [])
    if columns and len(names) != sniffed.width:
        raise OptionsError(f"--columns names {len(names)} columns but {path} has {sniffed.width} per row")
    if sniffed.blocks:
        return _load_blocks(path, sniffed, names)
    if len(names) < sniffed.width:
        names += [f"column{i}" for i in range(len(names), sniffed.width)]
    bad_rows: list[str] = []

    def skip(row: Any) -> str:  # noqa: ANN401 - pyarrow passes its own row type
        bad_rows.append(row.text)
        return "skip"

    parse = pacsv.ParseOptions(
        delimiter=sniffed.delimiter or " ",
        invalid_row_handler=skip,
        ignore_empty_lines=True,
    )
    read = pacsv.ReadOptions(
        skip_rows=sniffed.data_line,
        column_names=names,
        block_size=16 << 20,
        encoding="utf8" if sniffed.encoding.startswith("utf") else sniffed.encoding,
    )
    convert = pacsv.ConvertOptions(decimal_point=sniffed.decimal, strings_can_be_null=True)
    if sniffed.delimiter is None:
        return _load_whitespace(path, sniffed, names)
    try:
        table = pacsv.read_csv(path, read_options=read, parse_options=parse, convert_options=convert)
    except pa.ArrowInvalid as exc:
        raise FormatError(f"{path}: unreadable CSV ({exc})") from exc
    empty = [n for n in names if not n.strip() or n.startswith("column")]
    for name in empty:  # a trailing delimiter makes an empty, nameless column
        if table.column(name).null_count == table.num_rows:
            table = table.drop_columns([name])
            names.remove(name)
    return table, names, len(bad_rows), {}


def _clean_names(header: list[str]) -> list[str]:
    names: list[str] = []
    seen: dict[str, int] = {}
    for i, raw in enumerate(header):
        name = raw.strip() or f"column{i}"
        if name in seen:
            seen[name] += 1
            name = f"{name}.{seen[name]}"
        else:
            seen[name] = 0
        names.append(name)
    return names


def _load_whitespace(
    path: Path, sniffed: Sniffed, names: list[str]
) -> tuple[pa.Table, list[str], int, dict[int, str]]:
    rows: list[list[float]] = []
    malformed = 0
    with path.open(encoding=sniffed.encoding, errors="replace") as stream:
        for i, line in enumerate(stream):
            if i < sniffed.data_line or not line.strip():
                continue
            cells = line.split()
            if len(cells) != len(names) or not all(is_number(c) for c in cells):
                malformed += 1
                continue
            rows.append([float(c) for c in cells])
    matrix = np.array(rows, dtype=np.float64).reshape(-1, len(names))
    table = pa.table({n: matrix[:, i] for i, n in enumerate(names)})
    return table, names, malformed, {}


def _load_blocks(
    path: Path, sniffed: Sniffed, names: list[str]
) -> tuple[pa.Table, list[str], int, dict[int, str]]:
    """Read a UCI-style file: each one-word line labels the block of numeric rows below it."""
    rows: list[list[float]] = []
    blocks: list[int] = []
    labels: dict[int, str] = {}
    malformed = 0
    block = -1
    with path.open(encoding=sniffed.encoding, errors="replace") as stream:
        for line in stream:
            cells = line.split()
            if not cells:
                continue
            if len(cells) == 1 and not is_number(cells[0]):
                block += 1
                labels[block] = cells[0]
            elif len(cells) == len(names) and block >= 0 and all(is_number(c) for c in cells):
                rows.append([float(c) for c in cells])
                blocks.append(block)
            else:
                malformed += 1
    matrix = np.array(rows, dtype=np.float64).reshape(-1, len(names))
    columns: dict[str, Any] = {n: matrix[:, i] for i, n in enumerate(names)}
    columns[BLOCK_COL] = np.array(blocks, dtype=np.int64)
    return pa.table(columns), [*names, BLOCK_COL], malformed, labels


def _plan(
    path: Path,
    names: list[str],
    table: pa.Table,
    column_map: dict[str, str],
    wanted: str | None,
    wanted_pose: str | None,
    trial_col: str | None,
) -> _Plan:
    """Decide which columns hold time, F/T, pose, counter and trial id."""
    for target, column in column_map.items():
        if target not in MAP_TARGETS:
            raise OptionsError(f"--map target {target!r} is not one of {', '.join(MAP_TARGETS)}")
        if column not in names:
            raise FormatError(
                f"{path}: --map {target}={column}: no such column; columns: {describe_columns(names)}"
            )
    groups, _ = group_columns([n for n in names if n not in column_map.values()])
    notes: list[str] = []
    mapped_wrench = {k: v for k, v in column_map.items() if k in WRENCH}
    if mapped_wrench:
        missing = [k for k in WRENCH if k not in mapped_wrench]
        if missing:
            raise OptionsError(f"--map gives some F/T channels but not {', '.join(missing)}")
        wrench, wrench_group = mapped_wrench, "--map"
    else:
        chosen = pick_group(groups, wanted, "F/T", names, str(path)) or _rank_wrench(
            path, groups, table, names, notes
        )
        if not chosen.has_wrench():
            raise _no_wrench(path, names, {chosen.name: chosen})
        wrench = {k: chosen.channels[k] for k in WRENCH}
        wrench_group = chosen.name
    plan = _Plan(wrench=wrench, wrench_group=wrench_group, notes=notes)
    _plan_pose(plan, path, names, groups, column_map, wanted_pose, table)
    home = groups.get(wrench_group, Group(wrench_group))
    anywhere = groups.get("", Group(""))
    plan.time = (
        column_map.get("t")
        or _header_stamp(home, table)
        or home.channels.get("time")
        or anywhere.channels.get("time")
    )
    if plan.time is None:
        plan.time = next(
            (g.channels[c] for g in groups.values() for c in ("time", "stamp") if c in g.channels), None
        )
    plan.cont = column_map.get("cont") or home.channels.get("cont") or anywhere.channels.get("cont")
    plan.frame = column_map.get("frame") or home.channels.get("frame")
    plan.trial = trial_col or column_map.get("trial") or anywhere.channels.get("trial")
    if trial_col and trial_col != BLOCK_COL and trial_col not in names:
        raise FormatError(
            f"{path}: --trial-col {trial_col!r}: no such column; columns: {describe_columns(names)}"
        )
    return plan


def _header_stamp(home: Group, table: pa.Table) -> str | None:
    """Return the stream's own header stamp column (e.g. field.header.stamp) where it is set."""
    stamp = home.channels.get("stamp")
    if stamp is None:
        return None
    column = table.column(stamp)
    if not (pa.types.is_integer(column.type) or pa.types.is_floating(column.type)):
        return None
    return stamp if pc.max(column).as_py() else None


def _no_wrench(path: Path, names: list[str], groups: dict[str, Group]) -> FormatError:
    partial = [g for g in groups.values() if any(c in g.channels for c in WRENCH)]
    hint = ""
    if partial:
        got = partial[0]
        have = [c for c in WRENCH if c in got.channels]
        missing = [c for c in WRENCH if c not in got.channels]
        hint = f"; group {got.name or '(unnamed)'!r} has {','.join(have)} but no {','.join(missing)}"
    pose_only = [g for g in groups.values() if g.pose_channels()]
    if pose_only and not partial:
        hint = (
            f"; it has pose columns ({','.join(pose_only[0].pose_channels())}): "
            "if it is the pose of an F/T file, pass it to that file's conversion "
            "with --pose-file"
        )
    return FormatError(
        f"{path}: no force/torque columns found{hint}; columns: {describe_columns(names)}; "
        "name them with --map Fx=COL,Fy=COL,Fz=COL,Mx=COL,My=COL,Mz=COL"
    )


def _rank_wrench(
    path: Path, groups: dict[str, Group], table: pa.Table, names: list[str], notes: list[str]
) -> Group:
    """Pick the F/T group: most samples, then largest force range, then first in the header."""
    complete = [g for g in groups.values() if g.has_wrench()]
    if not complete:
        raise _no_wrench(path, names, groups)
    if len(complete) == 1:
        return complete[0]

    def score(g: Group) -> tuple[int, float]:
        fx = table.column(g.channels["Fx"])
        count = len(fx) - fx.null_count
        magnitude = np.sqrt(sum(np.nan_to_num(_floats(table.column(g.channels[c]))) ** 2 for c in WRENCH[:3]))
        return count, float(np.ptp(magnitude)) if len(magnitude) else 0.0

    scores = [score(g) for g in complete]
    best = max(range(len(complete)), key=lambda i: (scores[i], -i))
    others = ", ".join(
        f"{g.name!r} ({s[0]} rows, force range {s[1]:.3g})"
        for i, (g, s) in enumerate(zip(complete, scores, strict=True))
        if i != best
    )
    notes.append(
        f"F/T group {complete[best].name!r} chosen ({scores[best][0]} rows, force range "
        f"{scores[best][1]:.3g}) over {others}: most rows, then largest force range, then "
        "first in the header; --group NAME picks another"
    )
    return complete[best]


def _plan_pose(
    plan: _Plan,
    path: Path,
    names: list[str],
    groups: dict[str, Group],
    column_map: dict[str, str],
    wanted: str | None,
    table: pa.Table,
) -> None:
    mapped = {
        k: v for k, v in column_map.items() if k not in WRENCH and k not in ("t", "cont", "frame", "trial")
    }
    if mapped:
        chosen = Group("--map", mapped)
    else:
        chosen_or_none = pick_group(groups, wanted, "pose", names, str(path))
        if chosen_or_none is None:
            candidates = [g for g in groups.values() if g.pose_channels()]
            if not candidates:
                return
            home = [g for g in candidates if g.name == plan.wrench_group]

            def completeness(g: Group) -> tuple[int, int]:
                present = len([c for c in POSITION if c in g.channels])
                column = table.column(g.channels[g.pose_channels()[0]])
                return present + (g.orientation() is not None), len(column) - column.null_count

            chosen_or_none = home[0] if home else max(candidates, key=completeness)
            if not home and len(candidates) > 1:
                plan.notes.append(
                    f"pose group {chosen_or_none.name!r} chosen over "
                    f"{', '.join(repr(g.name) for g in candidates if g is not chosen_or_none)}: "
                    "most complete, then most rows; --pose-group NAME picks another"
                )
        chosen = chosen_or_none
    kind = chosen.orientation()
    keep = [c for c in POSITION if c in chosen.channels]
    keep += {
        "Az": ["Az"],
        "quaternion": ["qx", "qy", "qz", "qw"],
        "rpy": ["yaw"],
        "matrix": ["r11", "r21"],
        None: [],
    }[kind]
    plan.pose = {c: chosen.channels[c] for c in keep}
    plan.orientation = kind
    plan.pose_group = chosen.name


def _floats(column: pa.ChunkedArray) -> Array:
    """Return a column as float64 with NaN for nulls; text that is no number becomes NaN."""
    if pa.types.is_floating(column.type) or pa.types.is_integer(column.type):
        return np.asarray(column.cast(pa.float64()).to_numpy(zero_copy_only=False))
    if pa.types.is_null(column.type):
        return np.full(len(column), np.nan)
    text = np.asarray(column.cast(pa.string()).to_numpy(zero_copy_only=False), dtype=object)
    out = np.full(len(text), np.nan)
    for i, cell in enumerate(text):
        if cell is not None and is_number(str(cell)):
            out[i] = float(str(cell))
    return out


def _unit_factor(column: str, channel: str, units: dict[str, str]) -> tuple[float, str, str]:
    """Return (factor, unit, where from) for one channel column."""
    quantity = QUANTITY[channel]
    if quantity in units:
        return factor(quantity, units[quantity]), units[quantity], "option"
    _, written = split_unit(column)
    if written:
        if quantity_of_unit(written) != quantity:
            raise SchemaError(
                f"column {column!r} says its unit is {written!r}, which is not a {quantity} "
                f"unit ftlog knows; pass --units {quantity}=UNIT to say what it is"
            )
        return factor(quantity, written), written, "header"
    return 1.0, SI_NAMES[quantity], "default"


@dataclass
class _PoseSource:
    """A pose stream from a separate file (e.g. orientations next to a wrench file)."""

    name: str
    timebase: Timebase
    values: dict[str, Array]
    rows: int
    complete: int

    @classmethod
    def from_file(cls, path: Path, units: Mapping[str, str]) -> _PoseSource:
        sniffed = sniff(path)
        table, names, malformed, _ = _load(path, sniffed, None)
        groups, _ = group_columns(names)
        candidates = [g for g in groups.values() if g.pose_channels()]
        if not candidates:
            raise FormatError(f"{path}: --pose-file has no pose columns; columns: {describe_columns(names)}")
        plan = _Plan(wrench={}, wrench_group="")
        _plan_pose(plan, path, names, groups, {}, None, table)
        time = next((g.channels["time"] for g in groups.values() if "time" in g.channels), None)
        if time is None:
            raise FormatError(f"{path}: --pose-file has no time column to align it with")
        timebase = _time_of(table, time, dict(units), None, path)
        values = _pose_values(table, plan, dict(units))
        complete = np.all([np.isfinite(v) for v in values.values()], axis=0)
        return cls(path.name, timebase, values, table.num_rows + malformed, int(complete.sum()))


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
    return _floats(column), None


def _time_of(table: pa.Table, column: str, units: dict[str, str], rate: float | None, path: Path) -> Timebase:
    """Return the timebase of a time column: epochs, relative times, date-times or sample indices."""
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


def _time_unit(column: str, units: dict[str, str]) -> tuple[str | None, str]:
    """Return the unit of a time column and where it comes from."""
    if "time" in units:
        return units["time"], "option"
    _, written = split_unit(column)
    if written:
        return written, "header"
    if column in _TIME_UNITS:
        return _TIME_UNITS[column], "exporter convention"
    return None, "guessed"


def _pose_values(table: pa.Table, plan: _Plan, units: dict[str, str]) -> dict[str, Array]:
    """Return Px Py Pz Az (those known) in SI from the planned pose columns."""
    out: dict[str, Array] = {}
    for channel in POSITION:
        if channel in plan.pose:
            f, _, _ = _unit_factor(plan.pose[channel], channel, units)
            out[channel] = _floats(table.column(plan.pose[channel])) * f
    cols = {k: _floats(table.column(v)) for k, v in plan.pose.items() if k not in POSITION}
    if plan.orientation == "Az":
        out["Az"] = cols["Az"] * _unit_factor(plan.pose["Az"], "Az", units)[0]
    elif plan.orientation == "rpy":
        out["Az"] = cols["yaw"] * _unit_factor(plan.pose["yaw"], "yaw", units)[0]
    elif plan.orientation == "quaternion":
        out["Az"] = yaw_from_quaternion(cols["qx"], cols["qy"], cols["qz"], cols["qw"])
    elif plan.orientation == "matrix":
        out["Az"] = yaw_from_matrix(cols["r11"], cols["r21"])
    return out


class _Builder:
    """Turns the loaded table and the plan into validated trials, counting every row."""

    def __init__(
        self,
        path: Path,
        table: pa.Table,
        plan: _Plan,
        units: dict[str, str],
        rate: float | None,
        malformed: int,
        pose_source: _PoseSource | None,
    ) -> None:
        self.path, self.table, self.plan, self.units = path, table, plan, units
        self.rate, self.malformed, self.pose_source = rate, malformed, pose_source
        self.applied: dict[str, str] = {}
        self.no_trial = 0

    def trials(self) -> Iterator[Trial]:
        wrench: list[Array] = []
        for channel in WRENCH:
            column = self.plan.wrench[channel]
            f, unit, origin = _unit_factor(column, channel, self.units)
            self.applied[QUANTITY[channel]] = f"{unit} ({origin})"
            values = _floats(self.table.column(column))
            wrench.append(values * f if f != 1.0 else values)
        pose = _pose_values(self.table, self.plan, self.units)
        for channel in pose:
            if self.plan.orientation in ("Az", "rpy") or channel in POSITION:
                column = self.plan.pose.get(channel) or self.plan.pose.get("yaw", "")
                _, unit, origin = _unit_factor(column, channel, self.units)
                self.applied[QUANTITY[channel]] = f"{unit} ({origin})"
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
        return _time_of(self.table, column, self.units, self.rate, self.path)

    def _trial_values(self) -> list[tuple[str | None, Array | None]]:
        """Return (trial value, its rows) per trial; rows None means every row."""
        if self.plan.trial is None:
            return [(None, None)]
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
        keep = kept(t, w, full, dropped, notes)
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
            cont = take(take(_floats(self.table.column(self.plan.cont)), rows), keep)
            if np.all(np.isfinite(cont)):
                columns[COUNTER] = cont.astype(np.int64)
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
            sample_rate=self.rate or _estimate_rate(columns[TIME]),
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
