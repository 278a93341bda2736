"""Choosing the rows that become samples: complete ones, in time order, without exact duplicates."""

from __future__ import annotations

import bisect
from typing import Any

import numpy as np

from ftlog.errors import FormatError

Array = np.ndarray[Any, Any]


def take(values: Array, index: Array | None) -> Array:
    """Return values[index]; None stands for every row (no copy)."""
    return values if index is None else values[index]


def add(dropped: dict[str, int], reason: str, count: int) -> None:
    """Count `count` items dropped for `reason` (nothing for zero)."""
    if count:
        dropped[reason] = dropped.get(reason, 0) + count


def count(dropped: dict[str, int], reason: str, mask: Array) -> None:
    """Count the True items of `mask` as dropped for `reason`."""
    add(dropped, reason, int(np.sum(mask)))


MAX_MOVED = 0.05  # share of rows a sort may move before it needs --reorder …
MIN_MOVED = 3  # … unless they are this few


def rows_moved(t: Array) -> int:
    """Return the fewest rows a sort must move: all but the longest run already in time order.

    One late row counts 1 (not every row it shifts past), a swap 2, and a column that wraps (a
    nanoseconds part) most of its rows. Rows no earlier than all before and no later than all
    after are in every such run, so the exact search looks only at the others.
    """
    if len(t) < 2:
        return 0
    before = np.concatenate([[-np.inf], np.maximum.accumulate(t)[:-1]])
    after = np.concatenate([np.minimum.accumulate(t[::-1])[::-1][1:], [np.inf]])
    disturbed = t[(t < before) | (t > after)]
    tails: list[float] = []  # tails[k]: the smallest last value of an ordered run of length k + 1
    for value in disturbed.tolist():
        at = bisect.bisect_right(tails, value)
        if at == len(tails):
            tails.append(value)
        else:
            tails[at] = value
    return len(disturbed) - len(tails)


def kept(
    t: Array,
    columns: list[Array],
    full: Array,
    dropped: dict[str, int],
    notes: list[str],
    noun: str = "rows",
    *,
    reorder: bool = False,
    where: str = "the time",
) -> Array | None:
    """Return the rows to keep, in time order, without exact duplicates; None for all rows as they are.

    Rows out of order are sorted and the rows moved are counted exactly in `notes`; a sort that
    moves more than MAX_MOVED of them is refused (a time that is no time) unless `reorder`. A row
    with the same time and values as the one before is dropped as a duplicate (counted in `dropped`).
    """
    keep = None if full.all() else np.flatnonzero(full)
    kept_t = take(t, keep)
    if not np.all(kept_t[1:] >= kept_t[:-1]):
        order = np.argsort(kept_t, kind="stable")
        moved = rows_moved(kept_t)
        if moved > max(MIN_MOVED, MAX_MOVED * len(order)) and not reorder:
            raise FormatError(
                f"{where}: putting the {noun} in time order would move {moved} of {len(order)} {noun}; "
                "that is no time that advances (pick another column, e.g. --time-col SEC+NSEC) "
                "— pass --reorder to sort anyway"
            )
        notes.append(f"{moved} of {len(order)} {noun} moved to put them in time order (sorted)")
        keep = order if keep is None else keep[order]
        kept_t = t[keep]
    same_t = np.flatnonzero(kept_t[1:] == kept_t[:-1])
    if len(same_t):
        index = np.arange(len(t)) if keep is None else keep
        same = np.ones(len(same_t), dtype=bool)
        for values in columns:
            same &= values[index[same_t + 1]] == values[index[same_t]]
        duplicate = np.zeros(len(index), dtype=bool)
        duplicate[same_t[same] + 1] = True
        singular = noun.removesuffix("s")
        count(dropped, f"duplicate {singular} (same time and values)", duplicate)
        if duplicate.any():
            keep = index[~duplicate]
    return keep
