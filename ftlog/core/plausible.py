"""Plausibility of what a converter chose: a value implausible for its unit is a WARNING, never silence.

Every trial read from an input passes here (ftlog.inputs.read), whatever its format. Each check says
what looks wrong, by how much, and the option that fixes it; the notes start with "WARNING:",
so the command line prints them without -v.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from ftlog.core.schema import FORCE, POSITION, STAMP, TIME, TORQUE, Trial

# Bounds past which a value in SI is taken for a unit mistake (with what it would be).
MAX_POSITION = 5.0  # m: a robot's workspace; 300 "m" is 300 mm
MAX_FORCE = 5_000.0  # N: past any F/T sensor of a contact task (the FT-150 reads ±150 N)
MAX_TORQUE = 500.0  # N·m
MAX_DURATION = 366 * 86_400.0  # s: a trial of over a year is a time unit mistake
MIN_RATE, MAX_RATE = 1.0, 100_000.0  # Hz: F/T sensors sample between these; outside, the time unit is off
EPOCH_2000_NS = 946_684_800 * 10**9
EPOCH_2100_NS = 4_102_444_800 * 10**9


def _peak(trial: Trial, names: tuple[str, ...]) -> tuple[float, str]:
    """Return the largest |value| of some channels (NaN and infinity left out) and its channel."""
    best, where = 0.0, names[0]
    for name in names:
        values = np.asarray(trial[name], dtype=np.float64)
        if not len(values):
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN channel (no pose) is no news
            high, low = float(np.nanmax(values)), float(np.nanmin(values))  # two passes, no temporaries
        if not (np.isfinite(high) and np.isfinite(low)):
            finite = values[np.isfinite(values)]
            high, low = (float(finite.max()), float(finite.min())) if len(finite) else (0.0, 0.0)
        peak = max(high, -low)
        if peak > best:
            best, where = peak, name
    return best, where


def warnings_of(trial: Trial, samples: int | None = None) -> list[str]:
    """Return the WARNING notes for a trial whose values look wrong for their units, or degenerate.

    `samples`: the trial is the summary of a longer one (`ftlog.core.parts`) of this many samples.
    """
    found: list[str] = []
    n = len(trial) if samples is None else samples
    position, at = _peak(trial, POSITION)
    if position > MAX_POSITION:
        found.append(
            f"WARNING: the pose reaches |{at}| = {position:.4g} m, past a robot's reach "
            f"({MAX_POSITION:g} m): if it is in mm, pass --units length=mm ({position / 1e3:.4g} m)"
        )
    force, at = _peak(trial, FORCE)
    if force > MAX_FORCE:
        found.append(
            f"WARNING: |{at}| reaches {force:.4g} N, past any F/T sensor of a contact task: "
            "pass --units force=UNIT (mN, …) if it is not in N"
        )
    torque, at = _peak(trial, TORQUE)
    if torque > MAX_TORQUE:
        found.append(
            f"WARNING: |{at}| reaches {torque:.4g} N·m: pass --units torque=Nmm (or another) "
            "if it is not in N·m"
        )
    if n == 1:
        found.append("WARNING: the trial is a single sample (no duration): does its time column advance?")
    if n >= 2:
        t = np.asarray(trial[TIME], dtype=np.float64)
        span = float(t[-1] - t[0])
        if span <= 0:
            found.append(
                f"WARNING: the {n} samples span {span:g} s (the time does not advance): give the time "
                "column (--time-col) or --rate HZ"
            )
        elif span > MAX_DURATION:
            found.append(
                f"WARNING: the trial spans {span / 86_400:.4g} days: the time unit is likely wrong "
                "(pass --units time=ms, us or ns)"
            )
        else:
            rate = (n - 1) / span
            if not MIN_RATE <= rate <= MAX_RATE:
                found.append(
                    f"WARNING: {rate:.4g} samples a second, outside the {MIN_RATE:g}-{MAX_RATE:g} Hz of any "
                    "F/T sensor: the time unit is likely wrong (--units time=s, ms, us or ns, or --rate HZ)"
                )
        starts = [float(trial[name][0]) for name in (*FORCE, *TORQUE)]
        if all(np.isfinite(starts)) and all(
            bool(np.all(trial[name] == value)) for name, value in zip((*FORCE, *TORQUE), starts, strict=True)
        ):
            found.append(f"WARNING: all six F/T channels are constant over the {n} samples (a stuck sensor?)")
    if STAMP in trial and n:
        first = int(trial[STAMP][0])
        if not EPOCH_2000_NS <= first <= EPOCH_2100_NS and first > 10**15:
            found.append(
                f"WARNING: the first absolute stamp is {first} ns, not between 2000 and 2100: "
                "the time unit of the stamps is likely wrong (--units time=…)"
            )
    return found


def checked(trial: Trial, samples: int | None = None) -> Trial:
    """Return the trial with a WARNING note for each implausible value it holds (the same trial if none)."""
    found = [w for w in warnings_of(trial, samples) if w not in trial.meta.source.notes]
    if not found:
        return trial
    meta = trial.meta.replaced()
    meta.source.notes.extend(found)
    return trial.with_meta(meta)


def warnings_in(meta: dict[str, Any]) -> list[str]:
    """Return the WARNING notes of a trial's metadata as a dict (index rows, JSON)."""
    return [n for n in meta.get("source", {}).get("notes", []) if str(n).startswith("WARNING")]


__all__ = ["MAX_DURATION", "MAX_FORCE", "MAX_POSITION", "MAX_TORQUE", "checked", "warnings_in", "warnings_of"]
