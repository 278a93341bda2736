"""Streams read from a bag or MCAP into trials: time base, units, pose onto F/T times, splits, counts."""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ftlog.errors import FormatError, OptionsError
from ftlog.pose import resample, yaw_from_quaternion
from ftlog.schema import COUNTER, POSITION, STAMP, TIME, WRENCH, Counts, Source, Trial, TrialMeta
from ftlog.units import SI_NAMES, factor

from .bagstreams import Connection, Read, Stream, is_standard
from .csvlayout import QUATERNION
from .rowsel import add, kept, take

Array = np.ndarray[Any, Any]


@dataclass
class TrialParts:
    """What a bag converter hands to `build_trials`: the streams read and the file's facts."""

    path: Path
    format: str
    wrench: Read
    pose: Read | None
    connections: list[Connection]
    sensor_frame: str | None
    notes: list[str] = field(default_factory=list)


def build_trials(
    parts: TrialParts,
    *,
    time_source: str = "auto",
    split_gap: float | None = None,
    splits: Array | None = None,
    split_labels: Sequence[str] = (),
    units: Mapping[str, str] | None = None,
    reorder: bool = False,
) -> list[Trial]:
    """Turn decoded streams into trials: times, duplicates, order, pose onto F/T times, splits, counts.

    ROS messages are in SI units (REP 103); `units` ({'force': 'kN', …}) says otherwise for a
    custom message, and the F/T and position columns are scaled once here.
    """
    wrench = parts.wrench
    stamp, clock = wrench.stamps(time_source)
    notes = [f"time from {clock} of {wrench.stream.name}", *parts.notes]
    for r in (wrench, parts.pose):
        if r is not None and r.decoded.one_by_one:
            how = (
                f"({r.encoding})"
                if r.encoding in ("json", "protobuf")
                else "(variable layout), the rest in bulk"
            )
            count = f"{r.decoded.one_by_one} of {len(r.log_ns)}"
            notes.append(f"{r.stream.name}: {count} messages decoded one by one {how}")
    columns = wrench.decoded.columns
    values = [columns[wrench.stream.channels[c]] for c in WRENCH]
    failed = wrench.decoded.failed
    finite = np.ones(len(stamp), dtype=bool)
    for column in values:
        finite &= np.isfinite(column)
    dropped: dict[str, int] = {}
    add(dropped, "undecodable message", int(failed.sum()))
    add(dropped, "non-finite F/T value", int((~finite & ~failed).sum()))
    if wrench.decoded.errors:
        notes.append("undecodable: " + "; ".join(wrench.decoded.errors))
    where = f"{parts.path}: the {clock} of {wrench.stream.name}"
    keep = kept(stamp, values, finite, dropped, notes, noun="messages", reorder=reorder, where=where)
    kept_stamp = take(stamp, keep)
    if len(kept_stamp) == 0:
        raise FormatError(f"{parts.path}: no complete F/T message on {wrench.stream.name} ({dropped})")
    wrench_dropped = sum(dropped.values())
    pose: dict[str, Array] = {}
    pose_read, merged = 0, 0
    if parts.pose is not None and parts.pose.stream.topic == wrench.stream.topic:
        everything = np.arange(len(stamp)) if keep is None else keep
        pose = _pose_columns(parts.pose.stream, columns, everything)  # the same messages carry the pose
        notes.append(f"pose from the same messages ({parts.pose.stream.name})")
    elif parts.pose is not None:
        pose, merged, pose_dropped = _pose_onto(parts.pose, kept_stamp, time_source, notes)
        pose_read = len(parts.pose.log_ns)
        for reason, pose_count in pose_dropped.items():
            add(dropped, reason, pose_count)
    read_per_topic = {wrench.stream.topic: len(stamp)}
    if parts.pose is not None and pose_read:
        read_per_topic[parts.pose.stream.topic] = pose_read
    _warn_short(parts, read_per_topic, notes)
    applied = _scale(values, pose, dict(units or {}))
    custom = parts.wrench.stream.msgtype
    if not is_standard(custom) and not {"force", "torque"} <= set(units or {}):
        notes.append(
            f"F/T from {parts.wrench.stream.name}, a custom message type ({custom}): its units are "
            "assumed SI (N, N·m); pass --units force=…,torque=… if they are not"
        )
    segments = _segments(kept_stamp, split_gap, splits)
    stem = parts.path.stem if parts.path.is_file() else parts.path.name
    topics = {c.topic: c.msgtype for c in parts.connections}
    trials = []
    for index, (start, stop) in enumerate(segments):
        rows: Array | slice = slice(start, stop) if keep is None else keep[start:stop]
        t_ns = stamp[rows]
        cols: dict[str, Array] = {TIME: (t_ns - t_ns[0]).astype(np.float64) / 1e9, STAMP: t_ns}
        if wrench.stream.seq is not None and np.all(np.isfinite(columns[wrench.stream.seq][rows])):
            cols[COUNTER] = columns[wrench.stream.seq][rows].astype(np.int64)
        for channel, column in zip(WRENCH, values, strict=True):
            cols[channel] = np.ascontiguousarray(column[rows])
        for channel, column in pose.items():
            cols[channel] = np.ascontiguousarray(column[start:stop])
        # The file's dropped and pose messages are counted once, on the first trial.
        first = index == 0
        read = {wrench.stream.topic: len(t_ns) + (wrench_dropped if first else 0)}
        if first and pose_read:
            read[parts.pose.stream.topic if parts.pose else ""] = pose_read
        counts = Counts(read=read, written=len(t_ns), merged=merged if first else 0,
                        dropped=dict(dropped) if first else {})  # fmt: skip
        meta = TrialMeta(
            id=stem if len(segments) == 1 else f"{stem}-{index:03d}",
            sensor_frame=parts.sensor_frame,
            sample_rate=_rate(cols[TIME]),
            source=Source(
                file=str(parts.path), format=parts.format, topics=topics, units=applied, notes=list(notes)
            ),
            counts=counts,
        )
        meta.user["wrench_topic"] = wrench.stream.name
        if parts.pose is not None:
            meta.user["pose_topic"] = parts.pose.stream.name
        if index < len(split_labels):
            meta.user["marker"] = split_labels[index]
        trials.append(Trial(cols, meta))
    return trials


def _scale(values: list[Array], pose: dict[str, Array], units: dict[str, str]) -> dict[str, str]:
    """Scale F/T and position columns given in other units to SI, in place; return the units applied."""
    unknown = sorted(set(units) - {"force", "torque", "length"})
    if unknown:
        raise OptionsError(f"--units {', '.join(unknown)} does not apply to bags (force, torque, length do)")
    for i, quantity in enumerate(("force",) * 3 + ("torque",) * 3):
        if quantity in units:
            values[i] = values[i] * factor(quantity, units[quantity])
    for name in POSITION:
        if name in pose and "length" in units:
            pose[name] = pose[name] * factor("length", units["length"])
    return {
        q: f"{units[q]} (option)" if q in units else f"{SI_NAMES[q]} (assumed: ROS convention)"
        for q in ("force", "torque", "length")
    }


def _pose_columns(stream: Stream, columns: dict[str, Array], rows: Array | slice) -> dict[str, Array]:
    """Return Px Py Pz Az of the given rows of a stream's own columns."""
    channels = stream.channels
    out = {c: columns[channels[c]][rows] for c in POSITION if c in channels}
    if all(c in channels for c in QUATERNION):
        x, y, z, w = (columns[channels[c]][rows] for c in QUATERNION)
        out["Az"] = yaw_from_quaternion(x, y, z, w)
    elif "Az" in channels or "yaw" in channels:
        out["Az"] = columns[channels.get("Az") or channels["yaw"]][rows]
    return out


def _pose_onto(
    pose: Read, at_ns: Array, time_source: str, notes: list[str]
) -> tuple[dict[str, Array], int, dict[str, int]]:
    """Interpolate a pose stream onto F/T times (linear position, shortest-arc yaw), never past its ends."""
    stamp, clock = pose.stamps("log" if time_source == "log" else "auto")
    columns = pose.decoded.columns
    known = ~pose.decoded.failed
    out: dict[str, Array] = {}
    origin = at_ns[0]
    times = (stamp - origin).astype(np.float64) / 1e9
    at = (at_ns - origin).astype(np.float64) / 1e9
    own = _pose_columns(pose.stream, columns, np.flatnonzero(known))
    for channel, values in own.items():
        out[channel] = resample(times[known], values, at, angle=channel == "Az")
    notes.append(
        f"pose from {pose.stream.name} ({pose.stream.msgtype}, {clock}), interpolated onto F/T times"
    )
    dropped: dict[str, int] = {}
    add(dropped, f"undecodable pose message ({pose.stream.topic})", int(pose.decoded.failed.sum()))
    return out, int(known.sum()), dropped


def _warn_short(parts: TrialParts, read: dict[str, int], notes: list[str]) -> None:
    index: dict[str, int] = {}
    for connection in parts.connections:
        index[connection.topic] = index.get(connection.topic, 0) + connection.count
    for topic, count in read.items():
        if count < index.get(topic, 0):
            notes.append(
                f"WARNING: the index lists {index[topic]} messages on {topic} but {count} were read "
                "(a damaged file, or metadata that does not match its storage)"
            )


def _segments(stamp: Array, gap: float | None, splits: Array | None) -> list[tuple[int, int]]:
    """Return [start, stop) index ranges of the trials in one recording."""
    cuts: list[int] = []
    if gap is not None:
        cuts += list(np.flatnonzero(np.diff(stamp) > gap * 1e9) + 1)
    if splits is not None and len(splits):
        cuts += [int(i) for i in np.searchsorted(stamp, splits) if 0 < i < len(stamp)]
    bounds = [0, *sorted(set(cuts)), len(stamp)]
    return [(a, b) for a, b in itertools.pairwise(bounds) if b > a]


def _rate(t: Array) -> float | None:
    if len(t) < 2:
        return None
    step = float(np.median(np.diff(t)))
    return float(f"{1.0 / step:.4g}") if step > 0 else None
