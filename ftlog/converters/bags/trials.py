"""Streams read from a bag or MCAP into trials: time base, units, pose onto F/T times, splits, counts."""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ftlog.converters.csv.layout import QUATERNION
from ftlog.converters.options import ReadOptions
from ftlog.converters.rowsel import add, kept, take
from ftlog.core.pose import resample, yaw_from_quaternion
from ftlog.core.schema import COUNTER, POSITION, STAMP, TIME, WRENCH, Counts, Source, Trial, TrialMeta
from ftlog.core.units import SI_NAMES, factor
from ftlog.errors import FormatError, OptionsError

from .streams import Connection, Read, Stream, is_standard

Array = np.ndarray[Any, Any]


@dataclass
class TrialParts:
    """What a bag converter hands to `iter_trials`: the streams read and the file's facts."""

    path: Path
    format: str
    wrench: Read
    pose: Read | None
    connections: list[Connection]
    sensor_frame: str | None
    notes: list[str] = field(default_factory=list)
    dropped: dict[str, int] = field(default_factory=dict)  # rows left out before these streams (streaming)


def iter_trials(
    parts: TrialParts,
    options: ReadOptions,
    *,
    splits: Array | None = None,
    split_labels: Sequence[str] = (),
    whole: bool = True,
    origin: tuple[int, int] | None = None,
    beyond: bool = False,
) -> Iterator[Trial]:
    """Yield the trials of decoded streams one at a time: times, duplicates, order, pose, splits, counts.

    ROS messages are in SI units (REP 103); `units` ({'force': 'kN', …}) says otherwise for a
    custom message, and the F/T and position columns are scaled once here. `whole` is False for
    one trial's share of a recording read as a stream: what concerns the whole recording (pauses,
    the index's counts) is then said by the caller. `origin` (the first stamp and row of the whole
    trial) makes one part of a trial read in parts: its times and counter run on from there;
    `beyond`, the pose message after its last row brackets that row (more parts follow).
    """
    time_source, split_gap, units = options.time_source or "auto", options.split_gap, options.units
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
    dropped: dict[str, int] = dict(parts.dropped)
    add(dropped, "undecodable message", int(failed.sum()))
    add(dropped, "non-finite F/T value", int((~finite & ~failed).sum()))
    if wrench.decoded.errors:
        notes.append("undecodable: " + "; ".join(wrench.decoded.errors))
    where = f"{parts.path}: the {clock} of {wrench.stream.name}"
    keep = kept(stamp, values, finite, dropped, notes, noun="messages", reorder=options.reorder, where=where)
    kept_stamp = take(stamp, keep)
    if len(kept_stamp) == 0:
        raise FormatError(f"{parts.path}: no complete F/T message on {wrench.stream.name} ({dropped})")
    wrench_dropped = sum(dropped.values())
    kept_log = take(wrench.log_ns, keep)
    cuts = _marker_cuts(kept_log, splits)
    segments = _segments(kept_stamp, split_gap, cuts)
    if split_gap is None and splits is None and whole:
        _note_pauses(kept_stamp, notes)
    same = parts.pose is not None and parts.pose.stream.topic == wrench.stream.topic
    pose: dict[str, Array] = {}
    track: _PoseTrack | None = None
    if same and parts.pose is not None:
        everything = np.arange(len(stamp)) if keep is None else keep
        pose = _pose_columns(parts.pose.stream, columns, everything)  # the same messages carry the pose
        notes.append(f"pose from the same messages ({parts.pose.stream.name})")
    elif parts.pose is not None:
        track = _PoseTrack.of(parts.pose, time_source, notes)
        pose = track.onto(kept_stamp, segments, beyond=beyond)
    read_per_topic = {wrench.stream.topic: len(stamp)}
    if track is not None and parts.pose is not None:
        read_per_topic[parts.pose.stream.topic] = len(parts.pose.log_ns) - parts.pose.lent
    if whole:
        warn_short(parts.connections, read_per_topic, notes)
    applied = _scale(values, pose, dict(units or {}))
    custom = parts.wrench.stream.msgtype
    if not is_standard(custom) and not {"force", "torque"} <= set(units or {}):
        notes.append(
            f"F/T from {parts.wrench.stream.name}, a custom message type ({custom}): its units are "
            "assumed SI (N, N·m); pass --units force=…,torque=… if they are not"
        )
    stem = parts.path.stem if parts.path.is_file() else parts.path.name
    topics = {c.topic: c.msgtype for c in parts.connections}
    per_segment = track.counts(kept_stamp, segments) if track is not None else [0] * len(segments)
    if track is not None and parts.pose is not None:
        per_segment[0] -= parts.pose.lent  # counted by the trial that lent them
    for index, (start, stop) in enumerate(segments):
        rows: Array | slice = slice(start, stop) if keep is None else keep[start:stop]
        t_ns = stamp[rows]
        t0, row0 = (int(t_ns[0]), 0) if origin is None else origin
        cols: dict[str, Array] = {TIME: (t_ns - t0).astype(np.float64) / 1e9, STAMP: t_ns}
        if wrench.stream.seq is not None and np.all(np.isfinite(columns[wrench.stream.seq][rows])):
            cols[COUNTER] = columns[wrench.stream.seq][rows].astype(np.int64)
        elif origin is not None:
            cols[COUNTER] = np.arange(row0, row0 + len(t_ns), dtype=np.int64)
        for channel, column in zip(WRENCH, values, strict=True):
            cols[channel] = np.ascontiguousarray(column[rows])
        for channel, column in pose.items():
            cols[channel] = np.ascontiguousarray(column[start:stop])
        # Undecodable and dropped messages have no trial of their own: they are counted on the first.
        first = index == 0
        read = {wrench.stream.topic: len(t_ns) + (wrench_dropped if first else 0)}
        merged = per_segment[index]
        trial_dropped = dict(dropped) if first else {}
        if wrench.copy is not None:  # a republished copy: what it alone held is written, its others dropped
            copy_topic, copy_read, not_taken = wrench.copy
            from_copy = int(wrench.from_copy[rows].sum()) if wrench.from_copy is not None else 0
            read[wrench.stream.topic] -= from_copy
            read[copy_topic] = from_copy
            if first:
                taken = int(wrench.from_copy.sum()) if wrench.from_copy is not None else 0
                read[copy_topic] += copy_read - taken
                add(
                    trial_dropped,
                    f"a duplicate in the republished copy {copy_topic}",
                    copy_read - taken - not_taken,
                )
                add(trial_dropped, f"only in the copy {copy_topic}, of another message type", not_taken)
        if track is not None and parts.pose is not None:
            read[parts.pose.stream.topic] = merged + (track.failed if first else 0)
            if first:
                add(trial_dropped, f"undecodable pose message ({parts.pose.stream.topic})", track.failed)
        counts = Counts(read=read, written=len(t_ns), merged=merged, dropped=trial_dropped)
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
        if splits is not None:
            meta.user["marker"] = marker_of(kept_log[start], splits, split_labels)
        yield Trial(cols, meta)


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


POSE_GAP = 5.0  # pose periods: two pose messages further apart than this are not interpolated between


@dataclass
class _PoseTrack:
    """A pose stream as read: its stamps, its channels, which messages decoded."""

    stamp: Array
    values: dict[str, Array]
    known: Array
    max_gap: float  # ns: the longest step between pose messages that is interpolated across

    @classmethod
    def of(cls, pose: Read, time_source: str, notes: list[str]) -> _PoseTrack:
        stamp, clock = pose.stamps("log" if time_source == "log" else "auto")
        known = ~pose.decoded.failed
        values = _pose_columns(pose.stream, pose.decoded.columns, slice(None))
        steps = np.diff(np.sort(stamp[known]))
        period = float(np.median(steps[steps > 0])) if np.any(steps > 0) else np.inf
        notes.append(
            f"pose from {pose.stream.name} ({pose.stream.msgtype}, {clock}), interpolated onto F/T times "
            "within each trial, never across a split or a pause of the pose"
        )
        return cls(stamp.astype(np.int64), values, known, POSE_GAP * period)

    @property
    def failed(self) -> int:
        """Return the pose messages that could not be decoded."""
        return int((~self.known).sum())

    def onto(
        self, at_ns: Array, segments: list[tuple[int, int]], *, beyond: bool = False
    ) -> dict[str, Array]:
        """Return the pose at F/T times, each trial from its own span of pose messages.

        The span takes the last pose message before the trial's first F/T time too (when it
        comes after the previous trial's last one), so that the first row is interpolated from
        the two pose samples around it; never across a pause (the pose's longest step).
        """
        out = {channel: np.full(len(at_ns), np.nan) for channel in self.values}
        known = np.flatnonzero(self.known)
        known = known[np.argsort(self.stamp[known], kind="stable")]
        stamps = self.stamp[known]
        previous_end = np.iinfo(np.int64).min
        for start, stop in segments:
            low = int(np.searchsorted(stamps, at_ns[start], side="left"))
            if low > 0 and stamps[low - 1] > previous_end:
                low -= 1  # the pose sample just before the first row: the other side of its bracket
            high = int(np.searchsorted(stamps, at_ns[stop - 1], side="right")) + int(beyond)
            previous_end = int(at_ns[stop - 1])
            inside = np.zeros(len(self.stamp), dtype=bool)
            inside[known[low:high]] = True
            times = (self.stamp[inside] - at_ns[start]).astype(np.float64)
            at = (at_ns[start:stop] - at_ns[start]).astype(np.float64)
            for channel, values in self.values.items():
                out[channel][start:stop] = resample(times, values[inside], at, angle=channel == "Az",
                                                    max_gap=self.max_gap)  # fmt: skip
        return out

    def counts(self, at_ns: Array, segments: list[tuple[int, int]]) -> list[int]:
        """Return the decoded pose messages of each trial: those up to the next trial's first F/T time."""
        bounds = np.array([at_ns[start] for start, _ in segments[1:]], dtype=np.int64)
        which = np.searchsorted(bounds, self.stamp[self.known], side="right")
        return [int(n) for n in np.bincount(which, minlength=len(segments))]


def warn_short(connections: Sequence[Connection], read: dict[str, int], notes: list[str]) -> None:
    """Add a WARNING for each topic of which fewer messages were read than the index lists."""
    index: dict[str, int] = {}
    for connection in connections:
        index[connection.topic] = index.get(connection.topic, 0) + connection.count
    for topic, count in read.items():
        if count < index.get(topic, 0):
            notes.append(
                f"WARNING: the index lists {index[topic]} messages on {topic} but {count} were read "
                "(a damaged file, or metadata that does not match its storage)"
            )


PAUSE = 10.0  # sample periods: a step this much longer than the median one is a pause worth saying


def _note_pauses(stamp: Array, notes: list[str]) -> None:
    """Say, once, how often the F/T stream pauses for much longer than its period (and how to split)."""
    pauses = Pauses()
    pauses.add(stamp)
    pauses.note(notes)


class Pauses:
    """The F/T stream's pauses, taken in as its stamps come (the period is the first stamps' median step)."""

    def __init__(self) -> None:
        self.period: float | None = None
        self.count, self.longest = 0, 0.0
        self.last: int | None = None

    def add(self, stamp: Array) -> None:
        """Take in the next stamps of the stream."""
        if self.period is None:
            if len(stamp) < 3:
                return
            self.period = float(np.median(np.diff(stamp).astype(np.float64)))
        ahead = stamp if self.last is None else np.concatenate([[self.last], stamp])
        steps = np.diff(ahead).astype(np.float64)
        if len(stamp):
            self.last = int(stamp[-1])
        if self.period > 0:
            long = steps[steps > PAUSE * self.period]
            self.count += len(long)
            self.longest = max(self.longest, float(long.max()) if len(long) else 0.0)

    def note(self, notes: list[str]) -> None:
        """Add the note on the pauses found, if any."""
        if self.count and self.period:
            notes.append(
                f"the F/T stream pauses {self.count} times for over {PAUSE:g} times its period of "
                f"{self.period / 1e6:.3g} ms (the longest {self.longest / 1e9:.3g} s): --split-gap SECONDS "
                "makes a trial of each stretch"
            )


def _marker_cuts(log_ns: Array, markers: Array | None) -> list[int]:
    """Return where each marker cuts the F/T rows: before the first row logged at or after it.

    Markers carry log times only, so they are compared with the F/T messages' log times, not
    their header stamps (which may run on another clock).
    """
    if markers is None or not len(markers) or not len(log_ns):
        return []
    envelope = np.maximum.accumulate(log_ns)
    return [int(i) for i in np.searchsorted(envelope, markers, side="left")]


def marker_of(log_ns: int, markers: Array, labels: Sequence[str]) -> str:
    """Return the text of the last marker logged before a trial's first F/T message ('' when none)."""
    before = int(np.searchsorted(markers, log_ns, side="right"))
    return str(labels[before - 1]) if before > 0 and before - 1 < len(labels) else ""


def _segments(stamp: Array, gap: float | None, cuts: Sequence[int]) -> list[tuple[int, int]]:
    """Return [start, stop) index ranges of the trials in one recording: at pauses and at markers."""
    found: list[int] = [i for i in cuts if 0 < i < len(stamp)]
    if gap is not None:
        found += [int(i) for i in np.flatnonzero(np.diff(stamp) > gap * 1e9) + 1]
    bounds = [0, *sorted(set(found)), len(stamp)]
    return [(a, b) for a, b in itertools.pairwise(bounds) if b > a]


def _rate(t: Array) -> float | None:
    if len(t) < 2:
        return None
    step = float(np.median(np.diff(t)))
    return float(f"{1.0 / step:.4g}") if step > 0 else None
