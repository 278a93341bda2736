"""Inputs that hold the same samples (a bag and the lab's CSV export of it): a trial's signature, compared.

Only inputs of different formats are compared: a recording and an export of it. Two files of one
format holding the same samples are what the user gave (a copy kept on purpose, a test fixture).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ftlog.core.parts import Parts
from ftlog.core.schema import STAMP, Trial

Signature = tuple[str, list[float]]  # the format, and the numbers that tell the samples
# Printed exports round: values agree to this share of a channel's range (and 1 µs in time).
RANGE_SHARE = 1e-4
STAMP_NS = 1_000


def signature(trial: Trial | Parts) -> Signature:
    """Return what tells a trial's samples: their count, first stamp, duration, each F/T channel's stats.

    A trial given in parts (`ftlog.core.parts`) has its signature once its parts have passed.
    """
    if isinstance(trial, Parts):
        first = float("nan") if trial.first_stamp is None else float(trial.first_stamp)
        return trial.meta.source.format, [float(trial.samples), first, trial.duration, *trial.moments.stats()]
    wrench = trial.wrench.astype(np.float64)
    with np.errstate(over="ignore", invalid="ignore"):  # a damaged file's 1e300 N: told apart all the same
        stats = np.concatenate(
            [wrench.mean(axis=0), wrench.std(axis=0), wrench.min(axis=0), wrench.max(axis=0)]
        )
    stamp = float(trial[STAMP][0]) if STAMP in trial.columns and len(trial) else float("nan")
    return trial.meta.source.format, [float(len(trial)), stamp, float(trial.duration), *stats.tolist()]


def same_samples(first: Signature, second: Signature) -> bool:
    """Return True when two trials of different formats hold the same samples (float32, printed, rounded)."""
    (format_a, a), (format_b, b) = first, second
    if format_a == format_b or len(a) != len(b) or a[0] != b[0]:
        return False
    if not (np.isnan(a[1]) or np.isnan(b[1])) and abs(a[1] - b[1]) > STAMP_NS:
        return False
    if abs(a[2] - b[2]) > STAMP_NS / 1e9:
        return False
    stats_a, stats_b = np.array(a[3:]).reshape(4, 6), np.array(b[3:]).reshape(4, 6)
    scale = np.maximum(stats_a[3] - stats_a[2], np.abs(stats_a[0])) + 1e-9  # each channel's range
    return bool(np.all(np.abs(stats_a - stats_b) <= RANGE_SHARE * scale + 1e-9))


class Seen:
    """The trials taken so far in a run, by input, filed by their sample count (a copy has as many)."""

    def __init__(self) -> None:
        self._by_count: dict[float, list[tuple[str, Signature]]] = {}

    def add(self, source: str, signatures: Sequence[Signature]) -> None:
        """File the trials of one input."""
        for sig in signatures:
            self._by_count.setdefault(sig[1][0], []).append((source, sig))

    def copy_of(self, mine: Sequence[Signature]) -> str | None:
        """Return the input taken earlier that holds every trial of `mine` (None when one is new)."""
        first: str | None = None
        for sig in mine:
            alike = self._by_count.get(sig[1][0], [])
            match = next((source for source, other in alike if same_samples(sig, other)), None)
            if match is None:
                return None
            first = first or match
        return first


__all__ = ["Seen", "Signature", "same_samples", "signature"]
