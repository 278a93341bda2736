"""Time columns made sane: units guessed from magnitude, epochs to int64 ns, sample indices to seconds."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ftlog.core.units import factor
from ftlog.errors import FormatError

Array = npt.NDArray[Any]
NS_PER_UNIT = {"s": 1_000_000_000, "ms": 1_000_000, "us": 1_000, "ns": 1}
# Epoch magnitudes (2001..2286) by unit: a value above the bound is an epoch in that unit.
_EPOCH_BOUNDS = (("ns", 1e18), ("us", 1e15), ("ms", 1e12), ("s", 1e9))


@dataclass(frozen=True)
class Timebase:
    """How a raw time column was read: `t` in s from the first sample, `stamp_ns` when absolute."""

    t: Array
    stamp_ns: Array | None
    note: str
    rate: float | None = None  # Hz: the rate given, for times made from sample indices


def guess_epoch_unit(values: Array) -> str | None:
    """Return 's', 'ms', 'us' or 'ns' when the values look like Unix epoch times, else None."""
    finite = values[np.isfinite(values.astype(np.float64))]
    if len(finite) == 0:
        return None
    first = float(np.abs(finite).min())
    for unit, bound in _EPOCH_BOUNDS:
        if first >= bound and first < bound * 10:
            return unit
    return None


def looks_like_index(values: Array) -> bool:
    """Return True when the values count samples: whole numbers, almost all steps exactly 1."""
    as_float = values.astype(np.float64)
    if len(as_float) < 2 or not np.all(np.isfinite(as_float)):
        return False
    if not np.all(as_float == np.round(as_float)):
        return False
    steps = np.diff(as_float)
    return bool(np.mean(steps == 1.0) > 0.99) and as_float[0] < 1e6


MAX_STALLED = 0.5  # share of steps that may go back or stand still in a column still taken for time


def check_advances(values: Array, where: str, *, reorder: bool = False) -> None:
    """Refuse a time column that does not advance: constant, or going back or stalling at most steps.

    Rows out of order (their times all distinct: sorted, they advance) are said so, with --reorder;
    with `reorder` they pass, to be sorted by the caller.
    """
    as_float = values.astype(np.float64)
    finite = as_float[np.isfinite(as_float)]
    if len(finite) < 2:
        return
    if finite.min() == finite.max():
        raise FormatError(
            f"{where} does not advance: all {len(finite)} rows hold the same time; give the column "
            "that does (--time-col NAME, or SEC+NSEC for seconds and nanoseconds), or --rate HZ"
        )
    steps = np.diff(values[np.isfinite(as_float)])
    stalled = int(np.sum(steps <= 0))
    if stalled > MAX_STALLED * len(steps):
        distinct = len(np.unique(finite)) == len(finite)
        if distinct and reorder:
            return
        if distinct:
            raise FormatError(
                f"{where} goes back at {stalled} of {len(steps)} steps, but its times are all distinct: the "
                "rows are out of order; pass --reorder to sort them by time"
            )
        raise FormatError(
            f"{where} does not advance: it goes back or stands still at {stalled} of {len(steps)} steps "
            "(a part that wraps, such as nanoseconds? give --time-col SEC+NSEC, or --rate HZ)"
        )


def from_index(values: Array, rate: float) -> Timebase:
    """Return the time of sample-index values at `rate` Hz."""
    index = values.astype(np.float64)
    t = (index - index.min()) / rate
    return Timebase(t=t, stamp_ns=None, note=f"sample index at {rate:g} Hz", rate=rate)


def from_values(values: Array, unit: str | None, *, name: str, how: str = "given") -> Timebase:
    """Read a time column of `unit` (guessed when None): absolute epochs give stamp_ns too.

    `how` says where the unit came from, for the note ('option', 'header', …).
    """
    epoch = guess_epoch_unit(values)
    warning = None
    if unit is None and epoch is not None:
        unit, how = epoch, "guessed from magnitude"
    elif unit is None:
        unit, how, warning = unit_from_steps(values, name)
    key = unit.lower().replace("µ", "u")
    factor("time", unit)  # raises on an unknown unit
    if key == "sec":
        key = "s"
    stamp = None
    if epoch is not None:
        stamp = to_ns(values, key)
        t = (stamp - stamp.min()).astype(np.float64) / 1e9
        kind = "epoch "
    else:
        seconds = values.astype(np.float64) * factor("time", unit)
        t = seconds - seconds.min()
        kind = ""
    names = {"s": "seconds", "ms": "milliseconds", "us": "microseconds", "ns": "nanoseconds"}
    note = f"time column {name!r} read as {kind}{names.get(key, key)} ({how}"
    note += "; --units time=UNIT overrides)" if how.startswith(("guessed", "assumed", "inferred")) else ")"
    if warning is not None:
        note = f"{warning}; {note}"
    return Timebase(t=t, stamp_ns=stamp, note=note)


SENSOR_RATES = (10.0, 10_000.0)  # Hz: what an F/T sensor samples at
SHORTEST, LONGEST = 0.1, 3600.0  # s: a push lasts seconds to minutes, not milliseconds nor hours
STEP_UNITS = (("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9))


def unit_from_steps(values: Array, name: str) -> tuple[str, str, str | None]:
    """Return the unit a time column without one is read in, why, and a WARNING when none is plausible.

    Seconds when their steps give a sensor's rate (10 Hz-10 kHz) over at most an hour; else the
    first of ms, us and ns that gives one over 0.1 s to an hour, said in the note.
    """
    finite = np.sort(values[np.isfinite(values.astype(np.float64))].astype(np.float64))
    steps = np.diff(finite)
    steps = steps[steps > 0]
    if len(steps) == 0:
        return "s", "assumed", None
    step, span = float(np.median(steps)), float(finite[-1] - finite[0])
    low, high = SENSOR_RATES
    plausible = [  # seconds at a sensor's rate stand however short; another unit must make a push
        (u, f)
        for u, f in STEP_UNITS
        if low <= 1 / (step * f) <= high and (u == "s" or span * f >= SHORTEST) and span * f <= LONGEST
    ]
    rate_s = 1 / step
    if plausible and plausible[0][0] == "s":
        return "s", "assumed: its steps give a sensor's rate in seconds", None
    if plausible:
        unit, f = plausible[0]
        why = f"inferred from its steps: {rate_s:.4g} Hz over {span:.4g} s in seconds"
        why += f", {rate_s / f:.4g} Hz in {unit}"
        return unit, why, None
    return (
        "s",
        "assumed",
        (
            f"WARNING: time column {name!r}: its steps give {rate_s:.4g} Hz over {span:.4g} s in seconds, "
            f"and no unit makes them an F/T sensor's {low:g}-{high:g} Hz over {SHORTEST:g} s to an hour; "
            "pass --units time=ms (or s, us, ns), or --rate HZ"
        ),
    )


def to_ns(values: Array, unit: str) -> Array:
    """Return absolute times as int64 ns, exactly for integer inputs."""
    per = NS_PER_UNIT.get(unit)
    if per is None:
        raise FormatError(f"time unit {unit!r} cannot be an absolute time")
    if np.issubdtype(values.dtype, np.integer):
        return values.astype(np.int64) * per
    return np.round(values.astype(np.float64) * per).astype(np.int64)
