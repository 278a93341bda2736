"""Phases and predictions while a push happens: the offline segmenter and classifier, run on what has landed.

The threshold segmenter decides each boundary from samples up to a bounded horizon after it
(onset: `hold_on` s; settling: `settle_window` + `settle_hold` s; loss: `loss_hold` s), so a
boundary it finds on the samples so far is the one it finds on the whole recording. Online
phases are those boundaries, said as soon as they are found: their latency is that horizon
plus the time between two looks (`every`, or twenty times what a look costs when that is more).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ftlog.analysis.segment import ThresholdSegmenter
from ftlog.core.schema import PHASES, TIME, WRENCH, Trial, TrialMeta
from ftlog.core.vocab import CONTACT_AT_START
from ftlog.errors import FtlogError

if TYPE_CHECKING:
    from ftlog.analysis.classify import Model

Array = np.ndarray[Any, Any]
LIVE_ID = "live"
KEEP_AFTER_SETTLING = 5.0  # s kept (besides the push's start) while a settled push goes on


@dataclass(frozen=True)
class PhaseChange:
    """A phase that begins at `at` (s from the stream's first sample), found when `decided` had landed."""

    phase: int
    at: float
    decided: float

    @property
    def name(self) -> str:
        """Return the phase's name."""
        return PHASES[self.phase]

    @property
    def latency(self) -> float:
        """Return how long after the boundary it was said (s of stream time)."""
        return self.decided - self.at


@dataclass(frozen=True)
class Prediction:
    """A classifier's answer for one push: its window's first and last sample, label, confidence."""

    task: str
    start: float
    time: float
    label: str
    confidence: float
    decided: float


class OnlinePhases:
    """Contact phases of a live stream, push after push (a push ends at contact loss)."""

    def __init__(self, segmenter: ThresholdSegmenter | None = None, *, every: float = 0.02) -> None:
        self.segmenter = segmenter or ThresholdSegmenter()
        self.every = every
        self.changes: list[PhaseChange] = []
        self._t: list[Array] = []
        self._w: list[Array] = []
        self._looked = -np.inf
        self._gap = every  # s of stream between two looks: `every`, more when a look is costly
        self._said: dict[str, float] = {}  # boundaries of the current push said so far
        self.push = 0
        self.cost = 0.0  # s of CPU spent segmenting

    def looks(self, t: Array, wrench: Array) -> Iterator[list[PhaseChange]]:
        """Take samples (t in s from the stream's start); yield the changes found at each look.

        A batch longer than `every` (a backlog) is looked at every `every` s of it, so that each
        change is said where it could first be decided, as it would have been live; whatever
        else decides on what has landed (a prediction) does so between two yields.
        """
        t = np.asarray(t, dtype=np.float64)
        wrench = np.asarray(wrench, dtype=np.float64)
        while len(t):
            cut = int(np.searchsorted(t, max(self._looked, float(t[0])) + self._gap, side="right"))
            cut = max(cut, 1)
            self._t.append(t[:cut])
            self._w.append(wrench[:cut])
            t, wrench = t[cut:], wrench[cut:]
            if self._t[-1][-1] - self._looked >= self._gap:
                yield self._look()

    def finish(self) -> list[PhaseChange]:
        """Look once more at what landed last (the stream ended)."""
        self._looked = -np.inf
        return self._look() if self._t else []

    def trial(self) -> Trial | None:
        """Return the current push's samples as a trial (None before any)."""
        if not self._t:
            return None
        if len(self._t) > 1:
            self._t, self._w = [np.concatenate(self._t)], [np.concatenate(self._w)]
        t, w = self._t[0], self._w[0]
        columns = {TIME: t, **{name: np.ascontiguousarray(w[:, k]) for k, name in enumerate(WRENCH)}}
        rate = 1.0 / float(np.median(np.diff(t))) if len(t) > 2 and t[-1] > t[0] else None
        meta = TrialMeta(id=LIVE_ID, sample_rate=rate, phase_boundaries=dict(self._said))
        return Trial(columns, meta)

    def _look(self) -> list[PhaseChange]:
        began = time.process_time()
        trial = self.trial()
        assert trial is not None  # called with samples only
        t = trial[TIME]
        self._looked = float(t[-1])
        if len(t) < 3:
            return []
        result = self.segmenter.fit(trial).predict()
        found: list[PhaseChange] = []
        now = float(t[-1])
        if result.status == CONTACT_AT_START and "contact" not in self._said:
            self._said["contact"] = float(t[0])
            found.append(PhaseChange(1, float(t[0]), now))
        for name, phase in (("contact", 1), ("settled", 2), ("loss", 0)):
            at = getattr(result, name)
            if at is not None and name not in self._said:
                self._said[name] = float(at)
                found.append(PhaseChange(phase, float(at), now))
        self.changes += found
        if "loss" in self._said:  # the push is over: the next starts at its loss
            keep = t >= self._said["loss"]
            self._t, self._w = [t[keep]], [trial.wrench[keep]]
            self._said = {}
            self.push += 1
        elif "settled" in self._said and now - self._said["settled"] > 2 * KEEP_AFTER_SETTLING:
            # A long steady push: its start (rest, noise, onset) and the last seconds are all that
            # loss needs; the middle goes, so memory stays flat however long it lasts.
            keep = (t <= self._said["contact"] + 1.0) | (t >= now - KEEP_AFTER_SETTLING)
            self._t, self._w = [t[keep]], [trial.wrench[keep]]
        spent = time.process_time() - began
        self.cost += spent
        # Looks take at most about a twentieth of the time: at 7 kHz a long push is a large buffer.
        self._gap = max(self.every, 20 * spent)
        return found

    def latencies(self) -> dict[str, list[float]]:
        """Return the latency of each change said, by phase name."""
        out: dict[str, list[float]] = {}
        for change in self.changes:
            out.setdefault(change.name, []).append(change.latency)
        return out


class OnlinePredictor:
    """The paper's loop: a push's prediction as soon as its feature window has landed, once a push."""

    def __init__(self, model: Model) -> None:
        self.model = model
        self.made: list[Prediction] = []
        self.refused: str | None = None
        self._push = -1

    def unmade(self, phases: OnlinePhases) -> str | None:
        """Return a note when the last push ended before its window was in (no prediction is made up)."""
        if self.refused is not None or phases.push == self._push or phases.trial() is None:
            return None
        p = self.model.params
        since = "its contact onset" if p.relative_to == "contact" else "its start"
        return (f"no {self.model.task} prediction for the last push: it ended before samples {p.l}..{p.u} "
                f"(from {since}) were in")  # fmt: skip

    def look(self, phases: OnlinePhases) -> Prediction | None:
        """Return the current push's prediction when its window is complete (once), else None."""
        from ftlog.analysis.features import window  # noqa: PLC0415

        if self.refused is not None or phases.push == self._push:
            return None
        if self.model.params.relative_to == "contact" and "contact" not in phases._said:  # noqa: SLF001
            return None
        trial = phases.trial()
        if trial is None:
            return None
        start, stop = window(trial, self.model.params)
        if stop > len(trial):
            return None
        try:
            ((label, confidence),) = self.model.predict([trial])
        except FtlogError as exc:  # a model trained at another rate: said once, no prediction made up
            self.refused = f"WARNING: no predictions: {exc}"
            return None
        t = trial[TIME]
        made = Prediction(
            self.model.task, float(t[start]), float(t[stop - 1]), label, confidence, float(t[-1])
        )
        self.made.append(made)
        self._push = phases.push
        return made


__all__ = ["OnlinePhases", "OnlinePredictor", "PhaseChange", "Prediction"]
