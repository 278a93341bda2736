"""Split recordings read as a stream: each trial is made as soon as its gap or marker closes it."""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ftlog.converters.options import ReadOptions
from ftlog.converters.rowsel import add
from ftlog.core.schema import STAMP, WRENCH, Trial
from ftlog.errors import FormatError

from .layout import Decoded, iter_decoded
from .recordings import Recording
from .streams import Connection, Read, Stream
from .trials import Pauses, TrialParts, iter_trials, marker_of, warn_short

Array = np.ndarray[Any, Any]
Rows = tuple[Decoded, Array]  # decoded rows of one stream and their log times
UNSTAMPED = "message without a header stamp (the stream's clock is its header stamps)"
STALE = "message stamped within an earlier trial but logged after it was written"
STALE_PART = (
    "message stamped within an earlier part of the trial but logged after that part was written "
    "(a recording this long is read in parts, in bounded memory)"
)


def _join(pieces: Sequence[Rows], paths: Sequence[str]) -> Rows:
    """Return the rows of several blocks as one."""
    if len(pieces) == 1:
        return pieces[0]
    if not pieces:
        empty = np.zeros(0)
        return Decoded(dict.fromkeys(paths, empty), 0, np.zeros(0, bool), []), np.zeros(0, np.int64)
    columns = {}
    for path in paths:  # a column at a time, each piece's freed as soon as it is joined
        columns[path] = np.concatenate([d.columns.pop(path) for d, _ in pieces])
    failed = np.concatenate([d.failed for d, _ in pieces])
    errors = [e for d, _ in pieces for e in d.errors][:3]
    one_by_one = sum(d.one_by_one for d, _ in pieces)
    return Decoded(columns, one_by_one, failed, errors), np.concatenate([log for _, log in pieces])


class _Blocks:
    """A stream's decoded blocks, pulled one at a time, checked to follow each other in log time."""

    def __init__(self, recording: Recording, stream: Stream, where: Path) -> None:
        self.stream, self.where = stream, where
        self.encoding = recording.encoding_of(stream.msgtype)
        self.paths = stream.paths()
        self._blocks = iter_decoded(
            recording.fielddefs_of(stream.msgtype), stream.msgtype,
            recording.blocks(stream.topic, stream.msgtype), self.paths, self.encoding,
            recording.deserializer(stream.msgtype),
        )  # fmt: skip
        self.last: int | None = None  # the latest log time pulled
        self.first_raw: bytes | None = None

    def pull(self) -> Rows | None:
        """Return the next block (None at the end)."""
        found = next(self._blocks, None)
        if found is None:
            return None
        decoded, log, raw = found
        if self.last is not None and log[0] < self.last:
            raise FormatError(
                f"{self.where}: the chunks of {self.stream.name} overlap in time although the file's index "
                "says they do not (a damaged index); nothing was written"
            )
        self.first_raw = raw if self.first_raw is None else self.first_raw
        self.last = int(log[-1])
        return decoded, log


@dataclass
class _PoseFeed:
    """A separate pose stream, handed out trial by trial: the messages logged before a boundary."""

    blocks: _Blocks
    held: list[Rows] = field(default_factory=list)
    done: bool = False
    lead: Rows | None = None  # the last decoded message handed out: lent to the next trial

    def until(self, boundary: int | None, *, trail: bool = False) -> Read:
        """Return the pose messages not handed out yet that were logged before `boundary` (None: all).

        The last decoded message handed to the trial before leads them, lent (`Read.lent`, counted
        once, by that trial): the pose sample before a trial's first row brackets it with the next.
        `trail` (a part of one trial): the first decoded message after them is lent too, so that the
        part's last rows are bracketed as they are in the whole trial.
        """
        while not self.done and (boundary is None or self.blocks.last is None or self.blocks.last < boundary):
            block = self.blocks.pull()
            if block is None:
                self.done = True
            else:
                self.held.append(block)
        taken, kept = [], []
        for rows in self.held:
            n = len(rows[1]) if boundary is None else int(np.searchsorted(rows[1], boundary, side="left"))
            if n:
                taken.append(_take(rows, slice(0, n)))
            if n < len(rows[1]):
                kept.append(_take(rows, slice(n, None)))
        self.held = kept
        lent = [] if self.lead is None else [self.lead]
        decoded, log = _join([*lent, *taken], self.blocks.paths)
        good = np.flatnonzero(~decoded.failed[len(lent) :])
        if len(good):
            last = len(lent) + int(good[-1])
            self.lead = _take((decoded, log), slice(last, last + 1), lead=False)
        after = self._next_good() if trail else None
        if after is not None:  # lent too: the other side of the bracket of the part's last rows
            decoded, log = _join([(decoded, log), after], self.blocks.paths)
        return Read(
            self.blocks.stream, log, decoded, self.blocks.encoding, lent=len(lent) + (after is not None)
        )

    def _next_good(self) -> Rows | None:
        """Return the first decoded message not handed out yet, left where it is (None when none is left)."""
        k = 0
        while True:
            while k < len(self.held):
                decoded, _ = self.held[k]
                good = np.flatnonzero(~decoded.failed)
                if len(good):
                    at = int(good[0])
                    return _take(self.held[k], slice(at, at + 1), lead=False)
                k += 1
            if self.done:
                return None
            block = self.blocks.pull()
            if block is None:
                self.done = True
            else:
                self.held.append(block)


@dataclass
class Recipe:
    """What every trial of a split recording shares: the file, its streams and options, the notes so far."""

    recording: Recording
    path: Path
    format: str
    connections: list[Connection]
    wrench: Stream
    pose: Stream | None
    notes: list[str]
    frame_of: Callable[[bytes], str | None]
    options: ReadOptions  # as given: split_gap, time_source, units, reorder
    splits: Array | None = None
    split_labels: Sequence[str] = ()
    part_rows: int | None = None  # one trial read in parts of this many rows (no split)


@dataclass
class _Segment:
    """The rows of a trial being gathered."""

    pieces: list[Rows] = field(default_factory=list)
    first_log: int | None = None  # log time of its first complete F/T message
    top: int = -(2**63)  # its latest F/T time
    dropped: dict[str, int] = field(default_factory=dict)
    boundary: int | None = None  # log time of the next trial's first message, once it ended
    closed_in: int = 0  # the block in which it ended

    def add(self, block: Rows, rows: Array, complete: Array, stamp: Array) -> None:
        """Add the rows a mask picks of a block."""
        if not rows.any():
            return
        self.pieces.append(_take(block, rows))
        done = rows & complete
        if done.any():
            if self.first_log is None:
                self.first_log = int(block[1][int(np.argmax(done))])
            self.top = max(self.top, int(stamp[done].max()))


class _Splitter:
    """Where a stream of F/T rows is cut: after a pause longer than the gap, and at each marker."""

    def __init__(self, recipe: Recipe) -> None:
        gap = recipe.options.split_gap
        self.gap_ns = None if gap is None else gap * 1e9
        self.markers = recipe.splits
        self.next_marker = 0
        self.top: int | None = None  # the latest F/T time so far
        self.envelope: int | None = None  # the latest log time so far
        self.part_rows = recipe.part_rows
        self.since = 0  # complete rows since the last part began

    def cuts(self, stamp: Array, log: Array, complete: Array) -> list[int]:
        """Return the rows of a block before which a new trial begins (at complete rows only)."""
        rows = np.flatnonzero(complete)
        if not len(rows):
            return []
        found: set[int] = set()
        if self.gap_ns is not None:
            times = stamp[rows]
            start = times[0] if self.top is None else self.top
            before = np.maximum.accumulate(np.concatenate([[start], times]))
            found.update(rows[(times - before[:-1]) > self.gap_ns].tolist())
            self.top = int(before[-1])
        if self.markers is not None:
            logs = log[rows]
            since = logs[0] if self.envelope is None else self.envelope
            envelope = np.maximum.accumulate(np.concatenate([[since], logs]))[1:]
            at = np.searchsorted(envelope, self.markers[self.next_marker :], side="left")
            at = at[at < len(envelope)]
            self.next_marker += len(at)
            found.update(rows[at].tolist())
            self.envelope = int(envelope[-1])
        if self.part_rows is not None:  # a part ends at a block's start, once it holds enough rows
            if self.since >= self.part_rows:
                found.add(int(rows[0]))
                self.since = 0
            self.since += len(rows)
        return sorted(found)


def split_trials(recipe: Recipe) -> Iterator[Trial]:
    """Yield the trials of a recording split by gap or markers, each made soon after it ends.

    Memory follows the longest trial (and a chunk or two), not the recording: the F/T stream is
    decoded chunk by chunk and cut at pauses and markers, and each trial, with the pose messages
    logged during it, is made by the same code as a whole recording's (`iter_trials`). A trial is
    made one chunk after it ends, so that a message logged late but stamped within it (a
    duplicate, a reordered one) still joins it; one logged later than that is counted as dropped.
    """
    wrench = _Blocks(recipe.recording, recipe.wrench, recipe.path)
    feed = (
        _PoseFeed(_Blocks(recipe.recording, recipe.pose, recipe.path))
        if recipe.pose is not None and recipe.pose.topic != recipe.wrench.topic
        else None
    )
    splitter = _Splitter(recipe)
    in_parts = recipe.part_rows is not None
    by_time = recipe.options.split_gap is not None or in_parts  # apart in time: a row goes by its stamp
    stale_reason = STALE_PART if in_parts else STALE
    clock: str | None = None
    current, pending = _Segment(), None
    made = 0
    written_top = None  # the latest F/T time in the trials already made
    read: dict[str, int] = {}

    origin: tuple[int, int] | None = None  # the next part's: the trial's first stamp, the part's first row
    pauses = Pauses()

    def make(segment: _Segment, number: int | None, *, more: bool = True) -> Trial:
        nonlocal origin
        if not in_parts:
            return _made(recipe, segment, wrench, feed, clock or "log", number, read)
        part = _made(recipe, segment, wrench, feed, clock or "log", None, read, origin, trail=more)
        t0 = int(part[STAMP][0]) if origin is None else origin[0]
        origin = (t0, (0 if origin is None else origin[1]) + len(part))
        pauses.add(np.asarray(part[STAMP]))
        if not more:  # what a whole trial says of itself, said by its last part
            pauses.note(part.meta.source.notes)
            warn_short(recipe.connections, read, part.meta.source.notes)
        return part

    for index, pulled in enumerate(iter(wrench.pull, None)):
        if clock is None:  # the first block decides the clock, as a whole recording's does
            _, named = Read(recipe.wrench, pulled[1], pulled[0]).stamps(recipe.options.time_source or "auto")
            clock = "header" if named == "header stamps" else "log"
        block, unstamped = _stamped(recipe.wrench, pulled, clock)
        add(current.dropped, UNSTAMPED, unstamped)
        decoded, log = block
        stamp, _ = Read(recipe.wrench, log, decoded).stamps(clock)
        complete = ~decoded.failed
        for channel in WRENCH:
            complete &= np.isfinite(decoded.columns[recipe.wrench.channels[channel]])
        start = 0
        for cut in [*splitter.cuts(stamp, log, complete), len(log)]:
            rows = np.zeros(len(log), dtype=bool)
            rows[start:cut] = True
            if by_time and written_top is not None:  # stamped within a trial already made: counted
                stale = rows & complete & (stamp <= written_top)
                add(current.dropped, stale_reason, int(stale.sum()))
                rows &= ~stale
            if by_time and pending is not None:  # stamped within the trial just ended: it joins that one
                late = rows & complete & (stamp <= pending.top)
                if late.any():
                    pending.pieces.append(_take(block, late))
                    rows &= ~late
            current.add(block, rows, complete, stamp)
            if cut == len(log) or current.first_log is None:
                start = cut
                continue  # the block's end, or nothing complete before the cut: no trial ends here
            current.boundary = int(log[cut])
            if pending is not None:
                yield make(pending, made)
                made, written_top = made + 1, pending.top
            current.closed_in, pending, current, start = index, current, _Segment(), cut
        if pending is not None and pending.closed_in < index:  # a chunk has gone by since it ended
            yield make(pending, made)
            made, written_top, pending = made + 1, pending.top, None
    if pending is not None:
        yield make(pending, made, more=current.first_log is not None)
        made += 1
    if current.first_log is None:
        if made == 0:
            raise FormatError(f"{recipe.path}: no complete F/T message on {recipe.wrench.name}")
        return
    last = make(current, made or None, more=False)
    if not in_parts:
        warn_short(recipe.connections, read, last.meta.source.notes)
    yield last


def _take(rows: Rows, index: Array | slice, *, lead: bool | None = None) -> Rows:
    """Return some rows of a block: a slice (views) or a mask.

    The block's decode errors go with the part that holds its first row (`lead` says otherwise),
    so that a block split between trials names them once.
    """
    decoded, log = rows
    first = (
        lead
        if lead is not None
        else (index.start in (None, 0) if isinstance(index, slice) else bool(len(index) and index[0]))
    )
    slow = decoded.slow[index] if decoded.slow is not None else None
    part = Decoded(
        {p: v[index] for p, v in decoded.columns.items()},
        int(slow.sum()) if slow is not None else (decoded.one_by_one if first else 0),
        decoded.failed[index],
        decoded.errors if first else [],
        slow,
    )
    return part, log[index]


def _stamped(stream: Stream, block: Rows, clock: str) -> tuple[Rows, int]:
    """Leave out the decodable messages without a header stamp when the clock is the header's."""
    decoded, _ = block
    if clock != "header" or stream.stamp is None:
        return block, 0
    sec = decoded.columns[stream.stamp[0]]
    keep = (np.isfinite(sec) & (sec > 0)) | decoded.failed
    if keep.all():
        return block, 0
    return _take(block, keep, lead=True), int((~keep).sum())


def _made(
    recipe: Recipe,
    segment: _Segment,
    wrench: _Blocks,
    feed: _PoseFeed | None,
    clock: str,
    number: int | None,
    read: dict[str, int],
    origin: tuple[int, int] | None = None,
    *,
    trail: bool = False,
) -> Trial:
    """Make a trial of the rows gathered, with the pose logged before `boundary` (the next trial's start).

    A part of one trial (`recipe.part_rows`) has its times from `origin`, and, when more parts
    follow (`trail`), the pose message after its rows to bracket its last ones.
    """
    decoded, log = _join(segment.pieces, wrench.paths)
    segment.pieces.clear()
    wrench_read = Read(recipe.wrench, log, decoded, wrench.encoding)
    pose: Read | None = None
    if feed is not None:
        pose = feed.until(segment.boundary, trail=trail)
    elif recipe.pose is not None:  # the same messages carry the pose
        pose = Read(recipe.pose, log, decoded, wrench.encoding)
    frame = recipe.frame_of(wrench.first_raw) if wrench.first_raw is not None else None
    notes = [*recipe.notes, *recipe.recording.integrity_notes()]
    parts = TrialParts(recipe.path, recipe.format, wrench_read, pose, recipe.connections, frame, notes,
                       segment.dropped)  # fmt: skip
    options = recipe.options.but(time_source=clock, split_gap=None)
    in_part = recipe.part_rows is not None
    (trial,) = iter_trials(parts, options, whole=False, origin=origin if in_part else None, beyond=trail)
    for topic, count in trial.meta.counts.read.items():
        read[topic] = read.get(topic, 0) + count
    meta = trial.meta
    if number is not None:
        meta.id = f"{meta.id}-{number:03d}"
    if recipe.splits is not None and segment.first_log is not None:
        meta.user["marker"] = marker_of(segment.first_log, recipe.splits, recipe.split_labels)
    return trial
