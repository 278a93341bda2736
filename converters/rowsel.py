"""Choosing the rows that become samples: complete ones, in time order, without exact duplicates."""

from __future__ import annotations

from typing import Any

import numpy as np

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


def kept(
    t: Array, columns: list[Array], full: Array, dropped: dict[str, int], notes: list[str], noun: str = "rows"
) -> Array | None:
    """Return the rows to keep, in time order, without exact duplicates; None for all rows as they are.

    Rows out of order are sorted (and said in `notes`); a row with the same time and the same
    values as the one before is dropped as a duplicate (and counted in `dropped`).
    """
    keep = None if full.all() else np.flatnonzero(full)
    kept_t = take(t, keep)
    if not np.all(kept_t[1:] >= kept_t[:-1]):
        order = np.argsort(kept_t, kind="stable")
        notes.append(f"{int(np.sum(np.diff(kept_t) < 0))} {noun} out of time order were sorted")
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
