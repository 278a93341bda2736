"""One trial too long to hold, handed over in consecutive parts: its metadata and a summary kept as they pass.

A recording read whole as one trial of 16 M samples would take 1.7 GB of columns. A converter
that reads in parts yields a `Parts` instead: each part is a `Trial` of some consecutive rows
(times from the whole trial's start, counters running on), and a sink writes each one as it
comes. What the whole trial's metadata, index row and checks need is kept on the way, in
bounded memory: the counts summed, the notes of every part, the running F/T statistics, and a
summary — the rows that hold the first and last sample and every channel's extremes, from which
ranges, duration, plausibility and a layout come out as they would from the whole trial.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Callable, Iterable, Iterator
from typing import Any

import numpy as np

from ftlog.core.schema import PHASE, POSE, STAMP, TIME, WRENCH, Counts, Trial, TrialMeta
from ftlog.errors import BugError

Array = np.ndarray[Any, Any]
PART_ROWS = 500_000  # samples per part: 52 MB of columns, the size of one chunked trial of a split read


def part_rows() -> int:
    """Return the samples per part (PART_ROWS, read when asked, so that a test may set it small)."""
    return PART_ROWS


def extreme_rows(trial: Trial) -> Array:
    """Return the rows of a trial that hold its first and last sample and each channel's min and max."""
    n = len(trial)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    rows = {0, n - 1}
    for name in WRENCH:  # finite in every trial
        values = np.asarray(trial[name])
        rows.update((int(np.argmin(values)), int(np.argmax(values))))
    for name in POSE:
        values = np.asarray(trial[name])
        if np.isnan(values[0]) and np.isnan(values).all():  # no pose (a broadcast NaN: no memory)
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            rows.update((int(np.nanargmin(values)), int(np.nanargmax(values))))
    if PHASE in trial:
        phase = np.asarray(trial[PHASE])
        rows.update(int(np.argmax(phase == p)) for p in np.unique(phase))
    return np.array(sorted(rows), dtype=np.int64)


def rows_of(trial: Trial, rows: Array) -> Trial:
    """Return a trial of some of a trial's rows, by index (the same metadata); `Trial.rows` takes a slice."""
    return Trial({name: np.asarray(trial[name])[rows] for name in trial.columns}, trial.meta)


def joined(trials: Iterable[Trial], meta: TrialMeta | None = None) -> Trial:
    """Return the trial of consecutive parts' rows, with `meta` (the first part's when None)."""
    pieces = list(trials)
    if not pieces:
        raise BugError("no parts to join")
    columns = {name: np.concatenate([np.asarray(p[name]) for p in pieces]) for name in pieces[0].columns}
    return Trial(columns, meta or pieces[0].meta)


class Moments:
    """Running count, sum, sum of squares, min and max of the six F/T channels (a signature's numbers)."""

    def __init__(self) -> None:
        self.n = 0
        self.total = np.zeros(len(WRENCH))
        self.squares = np.zeros(len(WRENCH))
        self.low = np.full(len(WRENCH), np.inf)
        self.high = np.full(len(WRENCH), -np.inf)

    def add(self, trial: Trial) -> None:
        """Take in a part's F/T samples."""
        self.n += len(trial)
        with np.errstate(over="ignore", invalid="ignore"):
            for k, name in enumerate(WRENCH):
                values = np.asarray(trial[name], dtype=np.float64)
                self.total[k] += float(values.sum())
                self.squares[k] += float(np.dot(values, values))
                self.low[k] = min(self.low[k], float(values.min()))
                self.high[k] = max(self.high[k], float(values.max()))

    def stats(self) -> list[float]:
        """Return mean, std, min and max of each channel, as `signature` lists them."""
        n = max(self.n, 1)
        with np.errstate(over="ignore", invalid="ignore"):
            mean = self.total / n
            std = np.sqrt(np.maximum(self.squares / n - mean * mean, 0.0))
        return [*mean.tolist(), *std.tolist(), *self.low.tolist(), *self.high.tolist()]


def merged_meta(first: TrialMeta, later: TrialMeta) -> TrialMeta:
    """Return the metadata of two consecutive parts as one trial's: counts summed, every note once."""
    meta = copy.deepcopy(first)
    counts: Counts = meta.counts
    for topic, count in later.counts.read.items():
        counts.read[topic] = counts.read.get(topic, 0) + count
    for reason, count in later.counts.dropped.items():
        counts.dropped[reason] = counts.dropped.get(reason, 0) + count
    counts.written += later.counts.written
    counts.merged += later.counts.merged
    meta.source.notes += [n for n in later.source.notes if n not in meta.source.notes]
    for key, value in later.user.items():
        meta.user.setdefault(key, value)
    return meta


class Parts:
    """One trial as consecutive parts; iterate once. After the last part: `meta`, `summary`, `samples`."""

    def __init__(self, parts: Iterable[Trial], *, finish: Callable[[Parts], TrialMeta] | None = None) -> None:
        self._parts: Iterator[Trial] = iter(parts)
        self._finish = finish
        self._meta: TrialMeta | None = None
        self._summary: Trial | None = None
        self.samples = 0
        self.count = 0  # parts handed over
        self.moments = Moments()
        self.done = False
        self.first_stamp: int | None = None

    def __iter__(self) -> Iterator[Trial]:
        if self.count or self.done:
            raise BugError("the parts of a trial are handed over once")
        for part in self._parts:
            if not len(part):
                continue
            self.count += 1
            self.samples += len(part)
            self.moments.add(part)
            if self.first_stamp is None and STAMP in part:
                self.first_stamp = int(part[STAMP][0])
            self._meta = part.meta if self._meta is None else merged_meta(self._meta, part.meta)
            piece = rows_of(part, extreme_rows(part))
            both = piece if self._summary is None else joined([self._summary, piece])
            self._summary = rows_of(both, extreme_rows(both))
            yield part
        if self._meta is None:
            raise BugError("a trial of no parts")
        self.done = True
        if self._finish is not None:
            self._meta = self._finish(self)

    def map(
        self, change: Callable[[Trial], Trial], finish: Callable[[Parts], TrialMeta] | None = None
    ) -> Parts:
        """Change each part by `change` as it passes (and the whole metadata by `finish` at the end).

        The same Parts, its iterator wrapped: what it keeps of the parts is kept once, of the
        changed ones, however many layers (converter, input layer) change them.
        """
        if finish is not None:
            if self._finish is not None:
                raise BugError("a trial in parts is finished once")
            self._finish = finish
        return self.wrap(lambda parts: (change(p) for p in parts))

    def wrap(self, around: Callable[[Iterator[Trial]], Iterator[Trial]]) -> Parts:
        """Pass the parts, before any has passed, through `around` (which may check or translate errors)."""
        if self.count or self.done:
            raise BugError("parts are wrapped before any has passed")
        self._parts = around(self._parts)
        return self

    @property
    def meta(self) -> TrialMeta:
        """Return the whole trial's metadata (known once every part has passed)."""
        if not self.done or self._meta is None:
            raise BugError("a trial's metadata is known once its parts have passed")
        return self._meta

    @property
    def summary(self) -> Trial:
        """Return the rows that carry the first and last sample and every extreme, with the whole metadata."""
        if self._summary is None:
            raise BugError("no parts have passed")
        return self._summary.with_meta(self.meta)

    @property
    def duration(self) -> float:
        """Return the whole trial's time from its first to its last sample, in s."""
        t = np.asarray(self.summary[TIME])
        return float(t[-1] - t[0])


__all__ = ["PART_ROWS", "Moments", "Parts", "extreme_rows", "joined", "merged_meta", "part_rows", "rows_of"]
