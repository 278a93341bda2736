"""The rest before contact: its rows, a sensor that zeroes itself, and a bias tared when the start is flat."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ftlog.core.schema import FORCE, TIME, Trial

Array = np.ndarray[Any, Any]
TARES = ("auto", "on", "off")
HEAD = 3  # samples: the force a trial starts with


@dataclass
class Rest:
    """A trial's force before contact, as the segmenters read it."""

    t: Array
    dev: Array  # the force's distance from its rest (N, per sample)
    rows: Array  # the pre-contact rows the rest and noise are read from
    flat: bool  # the force held still over at least half the first window
    head: float  # N: the force the rest starts at (after a sensor's own zeroing)
    tare: Array | None  # the bias subtracted (Fx, Fy, Fz), when one is taken
    zeroed: float | None  # s: where a sensor that zeroed itself came to rest


def _zeroing(t: Array, forces: Array, baseline: float, start_force: float, still: float) -> int:
    """Return the row after a plateau that drops toward zero within the first window (0: none).

    A sensor that zeroes itself a few samples in reads its bias first, then 0 N (within `still`
    N) for a few samples at least: the plateau is no contact, and the rest is read after it. A
    contact's force passing zero on its way does not stay there.
    """
    head = forces[:HEAD].mean(axis=0)
    moved = np.flatnonzero(np.linalg.norm(forces - head, axis=1) > start_force)
    if not len(moved) or moved[0] < 1 or t[moved[0]] >= t[0] + baseline:
        return 0
    step = int(moved[0]) + 1  # the sample after the drop: the zeroed sensor
    level = forces[step : step + HEAD].mean(axis=0)
    if len(forces) < step + HEAD or np.linalg.norm(level) > still:
        return 0  # no drop to zero: contact, or a press let go
    near = np.linalg.norm(forces[step:] - level, axis=1) <= start_force / 2
    held = int(np.argmin(near)) if not near.all() else len(near)
    return step if held >= HEAD else 0


def _drift(t: Array, forces: Array) -> float:
    """Return how far the force's trend moves over some rows (N, the least-squares line's rise)."""
    span = float(t[-1] - t[0])
    if span <= 0:
        return 0.0
    centred = t - t.mean()
    slope = (centred @ (forces - forces.mean(axis=0))) / float(centred @ centred)
    return float(np.linalg.norm(slope) * span)


def rest_of(
    trial: Trial,
    *,
    baseline: float,
    start_force: float,
    tare: str,
    max_bias: float,
    min_bias: float,
    still: float,
) -> Rest:
    """Read the rest: the first `baseline` s, cut short 3 samples before the force first moves.

    `tare` 'on' subtracts the rest's mean force; 'auto' does where the start is flat (5 samples
    or more whose force spreads and drifts under `still` N) and the mean is a sensor's bias (over
    `min_bias` N, up to `max_bias` N); 'off' never.
    """
    t = np.asarray(trial[TIME])
    forces = np.column_stack([np.asarray(trial[c]) for c in FORCE])
    start = _zeroing(t, forces, baseline, start_force, still)
    head = forces[start : start + HEAD].mean(axis=0)
    index = np.arange(len(t))
    moved = np.flatnonzero((np.linalg.norm(forces - head, axis=1) > start_force) & (index >= start))
    quiet = int(moved[0]) - HEAD if len(moved) else len(t)
    rows = np.flatnonzero((t < t[start] + baseline) & (index >= start) & (index < quiet))
    rest = forces[rows].mean(axis=0) if len(rows) else np.zeros(3)  # contact is a change from rest
    dev = np.linalg.norm(forces - rest, axis=1)
    if start:
        dev[:start] = dev[rows].mean() if len(rows) else 0.0  # the plateau before the zeroing: no contact
    flat = len(rows) >= 5 and float(dev[rows].std()) <= still and _drift(t[rows], forces[rows]) <= still
    bias = float(np.linalg.norm(rest))
    taken = len(rows) > 0 and (tare == "on" or (tare == "auto" and flat and min_bias < bias <= max_bias))
    zeroed = float(t[start]) if start else None
    return Rest(t, dev, rows, flat, float(np.linalg.norm(head)), rest if taken else None, zeroed)


__all__ = ["TARES", "Rest", "rest_of"]
