"""Chosen trials compared: each channel of each overlaid at its contact onset, and two trials' difference."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import rerun as rr

from ftlog.core.schema import TIME, WRENCH, Trial
from ftlog.view.entities import COMPARE, COMPARE_DIFFERENCE, FORCE_COLORS, LABEL_COLORS, TORQUE_COLORS

STEP_NS = 1_000_000  # the difference's grid (1 ms): finer than any F/T rate ftlog reads


def trial_colors(trials: Sequence[Trial]) -> dict[str, tuple[int, int, int]]:
    """Return one colour per trial, in the order given (the same in every plot)."""
    return {t.meta.id: LABEL_COLORS[i % len(LABEL_COLORS)] for i, t in enumerate(trials)}


def _aligned_ns(trial: Trial) -> np.ndarray:
    """Return a trial's times in ns from its contact onset (its start when it has none)."""
    from ftlog.blueprints.overview import onset_of  # noqa: PLC0415 - the one rule the overview aligns by

    seconds = np.asarray(trial[TIME], dtype=float) - onset_of(trial)
    return np.asarray(np.round(seconds * 1e9), dtype=np.int64)


def difference(first: Trial, second: Trial) -> tuple[np.ndarray, np.ndarray]:
    """Return the times (ns from onset) both trials cover and `second - first` of the six channels there.

    Each trial is interpolated onto a common grid (1 ms), never extrapolated: only where both
    have samples.
    """
    a, b = _aligned_ns(first), _aligned_ns(second)
    low, high = max(a[0], b[0]), min(a[-1], b[-1])
    if high <= low:
        return np.zeros(0, dtype=np.int64), np.zeros((0, len(WRENCH)))
    grid = np.arange(low, high + 1, STEP_NS, dtype=np.int64)
    values = [np.interp(grid, b, second[c]) - np.interp(grid, a, first[c]) for c in WRENCH]
    return grid, np.column_stack(values)


def log_comparison(trials: Sequence[Trial], rec: rr.RecordingStream) -> None:
    """Log the compare view: per channel the trials overlaid at onset (a colour a trial); two's difference."""
    colors = trial_colors(trials)
    for trial in trials:
        index = [rr.TimeColumn("time", duration=_aligned_ns(trial).astype("timedelta64[ns]"))]
        for channel in WRENCH:
            entity = f"{COMPARE}/{channel}/{trial.meta.id}"
            rec.log(entity, rr.SeriesLines(colors=[colors[trial.meta.id]], names=[trial.meta.id], widths=1.2),
                    static=True)  # fmt: skip
            rec.send_columns(
                entity, indexes=index, columns=rr.Scalars.columns(scalars=np.asarray(trial[channel]))
            )
    if len(trials) == 2:
        grid, values = difference(trials[0], trials[1])
        index = [rr.TimeColumn("time", duration=grid.astype("timedelta64[ns]"))]
        for k, channel in enumerate(WRENCH):
            entity = f"{COMPARE_DIFFERENCE}/{channel}"
            color = (FORCE_COLORS + TORQUE_COLORS)[k]  # x red, y green, z blue, as the titles say
            rec.log(entity, rr.SeriesLines(names=[f"d{channel}"], colors=[color], widths=1.2), static=True)
            rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=values[:, k]))


__all__ = ["difference", "log_comparison", "trial_colors"]
