"""Which columns make a CSV trial: the F/T group, the pose group, time, counter and trial columns."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from ftlog.core.schema import (
    POSITION,
    WRENCH,
)
from ftlog.errors import FormatError, OptionsError

from .layout import (
    MAP_TARGETS,
    Group,
    describe_columns,
    group_columns,
    pick_group,
)
from .table import BLOCK_COL, floats

Array = np.ndarray[Any, Any]
MAX_NOTED = 8


@dataclass
class Plan:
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
        """Return the columns the plan reads, each once."""
        cols = [*self.wrench.values(), *self.pose.values()]
        cols += [c for c in (self.time, self.cont, self.frame, self.trial) if c]
        return list(dict.fromkeys(cols))


def plan_columns(
    path: Path,
    names: list[str],
    table: pa.Table,
    column_map: dict[str, str],
    wanted: str | None,
    wanted_pose: str | None,
    trial_col: str | None,
) -> Plan:
    """Decide which columns hold time, F/T, pose, counter and trial id."""
    for target, column in column_map.items():
        if target not in MAP_TARGETS:
            raise OptionsError(f"--map target {target!r} is not one of {', '.join(MAP_TARGETS)}")
        if column not in names and not (target == "t" and time_pair(column, names)):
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
    plan = Plan(wrench=wrench, wrench_group=wrench_group, notes=notes)
    plan_pose(plan, path, names, groups, column_map, wanted_pose, table)
    home = groups.get(wrench_group, Group(wrench_group))
    anywhere = groups.get("", Group(""))
    plan.time = (
        column_map.get("t")
        or _header_stamp(home, table)
        or _find_time_pair(names, table)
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


_SECONDS = re.compile(r"^(?P<head>.*?)(?P<sep>[._/ -]?)(?P<word>secs|sec|seconds)$", re.IGNORECASE)
_NANOS = ("nsecs", "nsec", "nanosec", "nanosecs", "nanoseconds")


def time_pair(column: str, names: Sequence[str]) -> tuple[str, str] | None:
    """Return (seconds, nanoseconds) when `column` is 'SEC+NSEC' naming two columns of the table."""
    if column in names or "+" not in column:
        return None
    sec, _, nsec = column.partition("+")
    return (sec.strip(), nsec.strip()) if sec.strip() in names and nsec.strip() in names else None


def _find_time_pair(names: Sequence[str], table: pa.Table) -> str | None:
    """Return 'SEC+NSEC' for a seconds column beside its nanoseconds one (secs/nsecs, sec/nanosec, …)."""
    lowered = {n.lower(): n for n in names}
    for name in names:
        match = _SECONDS.match(name)
        if match is None or not (pa.types.is_integer(table.column(name).type)):
            continue
        for nanos in _NANOS:
            partner = lowered.get(f"{match['head']}{match['sep']}{nanos}".lower())
            if partner is not None and pa.types.is_integer(table.column(partner).type):
                return f"{name}+{partner}"
    return None


def _header_stamp(home: Group, table: pa.Table) -> str | None:
    """Return the stream's own header stamp column (e.g. field.header.stamp) where it is set."""
    stamp = home.channels.get("stamp")
    if stamp is None:
        return None
    column = table.column(stamp)
    if not (pa.types.is_integer(column.type) or pa.types.is_floating(column.type)):
        return None
    import pyarrow.compute as pc  # noqa: PLC0415 - 55 ms that a bag's conversion never needs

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
        magnitude = np.sqrt(sum(np.nan_to_num(floats(table.column(g.channels[c]))) ** 2 for c in WRENCH[:3]))
        return count, float(np.ptp(magnitude)) if len(magnitude) else 0.0

    scores = [score(g) for g in complete]
    best = max(range(len(complete)), key=lambda i: (scores[i], -i))
    others = ", ".join(
        f"{g.name!r} ({s[0]} rows, force range {s[1]:.3g})"
        for i, (g, s) in enumerate(zip(complete, scores, strict=True))
        if i != best
    )
    notes.append(
        f"{len(complete)} F/T groups (sensors) in the file: {complete[best].name!r} chosen "
        f"({scores[best][0]} rows, force range "
        f"{scores[best][1]:.3g}) over {others}: most rows, then largest force range, then "
        "first in the header; --group NAME picks another"
    )
    return complete[best]


def plan_pose(
    plan: Plan,
    path: Path,
    names: list[str],
    groups: dict[str, Group],
    column_map: dict[str, str],
    wanted: str | None,
    table: pa.Table,
) -> None:
    """Choose the pose columns (mapped ones first, else the best pose group) and their orientation."""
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
